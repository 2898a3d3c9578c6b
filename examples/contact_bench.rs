//! Contact benchmarks (run: `cargo run --release --example contact_bench -- broad`).
//!
//! `broad`: candidate pairs of 10^4 and 10^5 random capsules, dense cell list vs parry `Bvh`.

use fibermech::line::broad_phase::{cell_list_pairs, ContactSegment};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// `n` unit segments (radius 0.05) with random centres and orientations in a cube of edge `size`.
fn random_capsules(n: usize, size: f64, seed: u64) -> (Vec<[f64; 3]>, Vec<ContactSegment>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(2 * n);
    let mut segs = Vec::with_capacity(n);
    for i in 0..n {
        let c: [f64; 3] = std::array::from_fn(|_| rng.gen_range(0.0..size));
        let d: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        x.push(std::array::from_fn(|k| c[k] - 0.5 * d[k] / l));
        x.push(std::array::from_fn(|k| c[k] + 0.5 * d[k] / l));
        segs.push(ContactSegment {
            nodes: [2 * i, 2 * i + 1],
            radius: 0.05,
            fiber: i,
            index: 0,
        });
    }
    (x, segs)
}

fn boxes(x: &[[f64; 3]], segs: &[ContactSegment]) -> Vec<[[f64; 3]; 2]> {
    segs.iter()
        .map(|s| {
            let (p, q) = (x[s.nodes[0]], x[s.nodes[1]]);
            [
                std::array::from_fn(|c| p[c].min(q[c]) - s.radius),
                std::array::from_fn(|c| p[c].max(q[c]) + s.radius),
            ]
        })
        .collect()
}

fn best_ms(reps: usize, mut f: impl FnMut() -> usize) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut count = 0;
    for _ in 0..reps {
        let t = Instant::now();
        count = f();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
    }
    (best, count)
}

fn broad() {
    println!("| capsules | box | AABB pairs | cell list (ms) | Bvh build + traverse (ms) | Bvh traverse only (ms) |");
    println!("|---|---|---|---|---|---|");
    for (n, size) in [
        (10_000usize, 34.0 / 10f64.powf(1.0 / 3.0)),
        (100_000, 34.0),
        (10_000, 73.7 / 10f64.powf(1.0 / 3.0)),
        (100_000, 73.7),
    ] {
        let (x, segs) = random_capsules(n, size, 1);
        let b = boxes(&x, &segs);
        let (t_cell, n_cell) = best_ms(5, || cell_list_pairs(&b).len());
        let aabbs: Vec<Aabb> = b
            .iter()
            .map(|q| {
                Aabb::new(
                    Vector::new(q[0][0], q[0][1], q[0][2]),
                    Vector::new(q[1][0], q[1][1], q[1][2]),
                )
            })
            .collect();
        let (t_bvh, n_bvh) = best_ms(5, || {
            let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs);
            let mut ws = BvhWorkspace::default();
            let mut pairs = Vec::new();
            bvh.traverse_bvtt_single_tree::<false>(&mut ws, &mut |i, j| {
                pairs.push((i.min(j), i.max(j)))
            });
            pairs.sort_unstable();
            pairs.len()
        });
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs);
        let (t_trav, _) = best_ms(5, || {
            let mut ws = BvhWorkspace::default();
            let mut pairs = Vec::new();
            bvh.traverse_bvtt_single_tree::<false>(&mut ws, &mut |i, j| {
                pairs.push((i.min(j), i.max(j)))
            });
            pairs.sort_unstable();
            pairs.len()
        });
        assert_eq!(n_cell, n_bvh, "cell list and Bvh must find the same pairs");
        println!("| {n} | {size:.1} | {n_cell} | {t_cell:.1} | {t_bvh:.1} | {t_trav:.1} |");
    }
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "broad".into());
    match what.as_str() {
        "broad" => broad(),
        other => eprintln!("unknown benchmark `{other}` (broad)"),
    }
}
