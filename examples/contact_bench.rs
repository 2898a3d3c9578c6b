//! Contact benchmarks (run: `cargo run --release --example contact_bench -- broad`).
//!
//! `broad`: candidate pairs of 10^4 and 10^5 random capsules, dense cell list vs parry `Bvh`.
//! `sweep`: total normal force of two crossing segments vs crossing angle at a fixed penetration.
//! `solve`: a bundle of 37 chains in frictional contact (sliding, non-symmetric tangent from the
//! contact kernels plus a simple SPD chain stiffness): sparse LU vs BiCGSTAB preconditioned by
//! the Cholesky factor of the frictionless tangent.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::matrix_free::bicgstab::{bicgstab, bicgstab_scratch, BicgParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus};
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Col, Par, Side};
use fibermech::line::contact::assembly::{assemble_contact, ContactState, Triplets};
use fibermech::line::contact::broad_phase::{candidate_pairs, cell_list_pairs, ContactSegment};
use fibermech::line::contact::friction::FrictionHistory;
use fibermech::line::contact::segment_segment::{pair_contact, ContactSettings};
use fibermech::line::sparse::LltPrecond;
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
            piece: 0,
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

/// 37 fibers on a hexagonal lattice (spacing 1.98 r, i.e. 0.02 r overlap), slightly twisted so
/// they cross at small angles, `segments` segments of length 4 r each (r = 1).
fn bundle(segments: usize) -> (Vec<[f64; 3]>, Vec<ContactSegment>) {
    let mut centres = vec![[0.0, 0.0]];
    for ring in 1..=3i32 {
        let dirs = [
            (1.0, 0.0),
            (0.5, 0.866_025_403_784_438_6),
            (-0.5, 0.866_025_403_784_438_6),
        ];
        let corner = |k: i32| {
            let k = k.rem_euclid(6) as usize;
            let (dx, dy) = dirs[k % 3];
            let sgn = if k < 3 { 1.0 } else { -1.0 };
            [sgn * dx * ring as f64, sgn * dy * ring as f64]
        };
        for side in 0..6 {
            let (a, b) = (corner(side), corner(side + 1));
            for step in 0..ring {
                let f = step as f64 / ring as f64;
                centres.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
            }
        }
    }
    let spacing = 1.98;
    let (mut x, mut segs) = (Vec::new(), Vec::new());
    for (f, c) in centres.iter().enumerate() {
        let base = x.len();
        for k in 0..=segments {
            let z = 4.0 * k as f64;
            let twist = 0.002 * z; // small twist: neighbours cross at small angles
            let (cx, cy) = (c[0] * spacing, c[1] * spacing);
            x.push([
                cx * twist.cos() - cy * twist.sin(),
                cx * twist.sin() + cy * twist.cos(),
                z,
            ]);
        }
        for k in 0..segments {
            segs.push(ContactSegment {
                nodes: [base + k, base + k + 1],
                radius: 1.0,
                fiber: f,
                index: k,
                piece: 0,
            });
        }
    }
    (x, segs)
}

/// Simple SPD chain stiffness: axial springs along each segment, isotropic springs between
/// second neighbours (bending-like), and a diagonal mass/dt² term.
fn chain_triplets(x: &[[f64; 3]], segs: &[ContactSegment]) -> Vec<Triplet<usize, usize, f64>> {
    let mut t = Vec::new();
    let mut spring = |i: usize, j: usize, k: [[f64; 3]; 3]| {
        for (r, row) in k.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                t.push(Triplet::new(3 * i + r, 3 * i + c, v));
                t.push(Triplet::new(3 * j + r, 3 * j + c, v));
                t.push(Triplet::new(3 * i + r, 3 * j + c, -v));
                t.push(Triplet::new(3 * j + r, 3 * i + c, -v));
            }
        }
    };
    for (n, s) in segs.iter().enumerate() {
        let (p, q) = (x[s.nodes[0]], x[s.nodes[1]]);
        let d: [f64; 3] = std::array::from_fn(|c| q[c] - p[c]);
        let l2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let axial = 1e6;
        spring(
            s.nodes[0],
            s.nodes[1],
            std::array::from_fn(|r| std::array::from_fn(|c| axial * d[r] * d[c] / l2)),
        );
        if n + 1 < segs.len() && segs[n + 1].fiber == s.fiber {
            let bend = 1e4;
            spring(
                s.nodes[0],
                segs[n + 1].nodes[1],
                std::array::from_fn(|r| std::array::from_fn(|c| if r == c { bend } else { 0.0 })),
            );
        }
    }
    for i in 0..3 * x.len() {
        t.push(Triplet::new(i, i, 1e4)); // exceeds the geometric softening p W / |d| of contact
    }
    t
}

fn solve() {
    faer::set_global_parallelism(Par::Seq);
    println!("| fibers x segments | DOF | contacts | nnz | LU symbolic | LU numeric | LU solve | LLT symbolic | LLT numeric | BiCGSTAB | iterations | rel. residual LU / BiCGSTAB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let sizes: Vec<usize> = std::env::args()
        .skip(2)
        .filter_map(|a| a.parse().ok())
        .collect();
    let shift: f64 = std::env::var("FIBER_SHIFT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.01);
    for segments in if sizes.is_empty() { vec![100] } else { sizes } {
        let (x, segs) = bundle(segments);
        let n = 3 * x.len();
        let settings = ContactSettings {
            penalty_stiffness: 1e5,
            regularisation_gap: 0.01,
            mu_static: 0.3,
            mu_kinetic: 0.3,
            stick_stiffness: 1e5,
            search_margin: 0.05,
            ..Default::default()
        };
        let pairs = candidate_pairs(
            &x,
            &segs,
            settings.search_margin,
            settings.excluded_neighbours,
        );
        // Committed state: every fiber shifted axially by a different amount -> sliding friction
        // (FIBER_SHIFT=1e-7 gives a stick-dominated state instead).
        let x_n: Vec<[f64; 3]> = x
            .iter()
            .enumerate()
            .map(|(i, p)| [p[0], p[1], p[2] - shift * ((i / (segments + 1)) % 5) as f64])
            .collect();
        let history = FrictionHistory::default();
        let assemble = |s: &ContactSettings| {
            let state = ContactState {
                positions: &x,
                committed_positions: &x_n,
                segments: &segs,
                pairs: &pairs,
                obstacles: &[],
                committed_obstacles: &[],
                obstacle_settings: &[],
                history: &history,
                settings: s,
            };
            let mut blocks = Triplets::default();
            let assembly = assemble_contact(&state, &|k| 3 * k, n, &mut |b| blocks.add(b)).unwrap();
            (assembly, blocks)
        };
        let t = Instant::now();
        let (frictional_assembly, frictional) = assemble(&settings);
        let t_assembly = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let (_, frictionless) = assemble(&ContactSettings {
            mu_static: 0.0,
            mu_kinetic: 0.0,
            ..settings
        });
        let t_normal = t.elapsed().as_secs_f64() * 1e3;
        let chain = chain_triplets(&x, &segs);
        let to_matrix = |contact: &[(usize, usize, f64)]| {
            let mut t = chain.clone();
            t.extend(contact.iter().map(|&(r, c, v)| Triplet::new(r, c, v)));
            SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap()
        };
        let k = to_matrix(&frictional.stiffness);
        let k0 = to_matrix(&frictionless.stiffness);
        let rhs = Col::<f64>::from_fn(n, |i| ((i * 7919) % 13) as f64 - 6.0);
        let residual = |sol: &Col<f64>| {
            let mut r = Col::<f64>::zeros(n);
            faer::sparse::linalg::matmul::sparse_dense_matmul(
                r.as_mat_mut(),
                faer::Accum::Replace,
                k.as_ref(),
                sol.as_mat(),
                1.0,
                Par::Seq,
            );
            (&r - &rhs).norm_l2() / rhs.norm_l2()
        };
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let sym_lu = SymbolicLu::try_new(k.symbolic()).unwrap();
        let t_lu_sym = ms(t);
        let t = Instant::now();
        let lu = Lu::try_new_with_symbolic(sym_lu, k.as_ref()).unwrap();
        let t_lu_num = ms(t);
        let t = Instant::now();
        let x_lu = lu.solve(&rhs);
        let t_lu_solve = ms(t);

        let t = Instant::now();
        let sym_llt = SymbolicLlt::try_new(k0.symbolic(), Side::Lower).unwrap();
        let t_llt_sym = ms(t);
        let t = Instant::now();
        let llt = Llt::try_new_with_symbolic(sym_llt, k0.as_ref(), Side::Lower)
            .expect("frictionless tangent must be SPD");
        let t_llt_num = ms(t);
        let t = Instant::now();
        let mut x_it = Col::<f64>::zeros(n);
        let precond = LltPrecond(&llt);
        let mut mem = MemBuffer::new(bicgstab_scratch(
            IdentityPrecond { dim: n },
            &precond,
            &k,
            1,
            Par::Seq,
        ));
        let info = bicgstab(
            x_it.as_mat_mut(),
            IdentityPrecond { dim: n },
            &precond,
            &k,
            rhs.as_mat(),
            // NB: faer 0.24 leaves the residual uninitialised with `InitialGuessStatus::Zero`; start from
            // an explicit zero vector instead.
            BicgParams {
                initial_guess: InitialGuessStatus::MaybeNonZero,
                rel_tolerance: 1e-10,
                max_iters: 200,
                ..Default::default()
            },
            |_| {},
            Par::Seq,
            MemStack::new(&mut mem),
        )
        .expect("BiCGSTAB must converge");
        let t_bicg = ms(t);

        // Variant: precondition with the Cholesky factor of the blocks' `preconditioner` (normal
        // tangent + symmetric part of the friction tangent of sticking contacts).
        let ks = to_matrix(&frictional.preconditioner);
        let sym_variant = match Llt::try_new_with_symbolic(
            SymbolicLlt::try_new(ks.symbolic(), Side::Lower).unwrap(),
            ks.as_ref(),
            Side::Lower,
        ) {
            Ok(llt_s) => {
                let t = Instant::now();
                let mut x_s = Col::<f64>::zeros(n);
                let pre = LltPrecond(&llt_s);
                let mut mem = MemBuffer::new(bicgstab_scratch(
                    IdentityPrecond { dim: n },
                    &pre,
                    &k,
                    1,
                    Par::Seq,
                ));
                let info = bicgstab(
                    x_s.as_mat_mut(),
                    IdentityPrecond { dim: n },
                    &pre,
                    &k,
                    rhs.as_mat(),
                    BicgParams {
                        initial_guess: InitialGuessStatus::MaybeNonZero,
                        rel_tolerance: 1e-10,
                        max_iters: 200,
                        ..Default::default()
                    },
                    |_| {},
                    Par::Seq,
                    MemStack::new(&mut mem),
                );
                match info {
                    Ok(info) => format!(
                        "{:.1} ms, {} iterations, residual {:.1e}",
                        ms(t),
                        info.iter_count,
                        residual(&x_s)
                    ),
                    Err(e) => format!("no convergence ({e:?})"),
                }
            }
            Err(e) => format!("symmetric part not SPD ({e:?})"),
        };
        eprintln!("BiCGSTAB preconditioned by the Cholesky of the stick-aware preconditioner tangent: {sym_variant}");
        eprintln!("assembly of {} candidate pairs: {t_assembly:.1} ms with friction, {t_normal:.1} ms without", pairs.len());
        println!(
            "| 37 x {segments} | {n} | {} | {} | {t_lu_sym:.1} | {t_lu_num:.1} | {t_lu_solve:.1} | {t_llt_sym:.1} | {t_llt_num:.1} | {t_bicg:.1} | {} | {:.1e} / {:.1e} |",
            frictional_assembly.active_contacts,
            k.compute_nnz(),
            info.iter_count,
            residual(&x_lu),
            residual(&x_it)
        );
    }
}

/// Crossing angle sweep 90° → 0° at fixed penetration 0.01 (radii 0.1, segments of length 1,
/// k_n = 2e3 N/m², ḡ = 0.02 m): total normal force vs the infinite-line crossing integral
/// ∫ p(g(u)) n_z du and the line load p(g) L.
fn sweep() {
    let s = ContactSettings {
        penalty_stiffness: 2e3,
        regularisation_gap: 0.02,
        ..Default::default()
    };
    let law = s.law();
    let (r, depth) = (0.2, 0.01);
    let force = |theta: f64| {
        let (c, sn) = (0.5 * theta.cos(), 0.5 * theta.sin());
        let nodes = [
            [-0.5, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [-c, -sn, r - depth],
            [c, sn, r - depth],
        ];
        pair_contact(&nodes, [0.1, 0.1], &s).map_or(0.0, |res| res.force[8] + res.force[11])
    };
    let crossing = |theta: f64| {
        let d0 = r - depth;
        let reach = r + law.regularisation_gap;
        let umax = (reach * reach - d0 * d0).sqrt() / theta.sin();
        let n = 20_000;
        let h = 2.0 * umax / n as f64;
        (0..n)
            .map(|i| {
                let u = -umax + (i as f64 + 0.5) * h;
                let dist = (d0 * d0 + (u * theta.sin()).powi(2)).sqrt();
                law.traction(dist - r).0 * d0 / dist * h
            })
            .sum::<f64>()
    };
    println!("| angle (deg) | total normal force (N) | infinite-line crossing integral (N) | line load p L (N) |");
    println!("|---|---|---|---|");
    for deg in [
        90.0, 60.0, 45.0, 30.0, 20.0, 15.0, 10.0, 7.5, 5.0, 3.0, 2.0, 1.0, 0.5, 0.0f64,
    ] {
        let th = deg.to_radians();
        let cross = if deg > 0.0 {
            format!("{:.4}", crossing(th))
        } else {
            "-".into()
        };
        println!(
            "| {deg} | {:.4} | {cross} | {:.4} |",
            force(th),
            law.traction(-depth).0
        );
    }
    let steps = 900;
    let f: Vec<f64> = (0..=steps)
        .map(|k| force(std::f64::consts::FRAC_PI_2 * (1.0 - k as f64 / steps as f64)))
        .collect();
    let fmax = f.iter().cloned().fold(0.0, f64::max);
    let d2 = (1..steps)
        .map(|k| (f[k + 1] - 2.0 * f[k] + f[k - 1]).abs())
        .fold(0.0, f64::max);
    let d1 = (0..steps)
        .map(|k| (f[k + 1] - f[k]).abs())
        .fold(0.0, f64::max);
    println!("\n{steps} steps of 0.1 deg: max |first difference| / max force = {:.2e}, max |second difference| / max force = {:.2e}", d1 / fmax, d2 / fmax);
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "broad".into());
    match what.as_str() {
        "broad" => broad(),
        "solve" => solve(),
        "sweep" => sweep(),
        other => eprintln!("unknown benchmark `{other}` (broad | solve | sweep)"),
    }
}
