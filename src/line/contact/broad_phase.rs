//! Broad phase: candidate segment pairs whose capsules come within a margin.
//!
//! Each segment is a capsule (its axis, radius r). Pairs are candidates when their AABBs, grown
//! by r + margin/2, overlap, and then when the exact axis-to-axis distance (parry3d
//! segment–segment closest points) is below r_i + r_j + margin. Segments of the same piece of a
//! fiber whose positions along the fiber differ by at most `excluded_neighbours` are never paired
//! (1 = the neighbours sharing a node); the pieces of a fiber cut by damage are separate fibers
//! for this rule, so the two sides of a cut touch like any two fibers.
//!
//! Search structure: a dense uniform cell list (counting sort of the AABB min corners into a grid
//! whose cell is the largest AABB edge, then a 27-cell stencil), which is linear in the number
//! of segments and measured faster than a rebuilt parry `Bvh` (see notes/contact.md and
//! `examples/contact_bench.rs`). The grid is coarsened if it would exceed 8 cells per segment,
//! so a few long segments in a large box cannot blow up memory.

use parry3d_f64::math::Vector;
use parry3d_f64::query::details::closest_points_segment_segment_with_locations;
use parry3d_f64::shape::Segment;
use rayon::prelude::*;

/// One beam segment as seen by contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSegment {
    /// Node indices (into the node position array) of the two ends.
    pub nodes: [usize; 2],
    /// Fiber radius, m.
    pub radius: f64,
    /// Which fiber the segment belongs to.
    pub fiber: usize,
    /// Position along its fiber (0, 1, 2, ...).
    pub index: usize,
    /// Which piece of its fiber (0 for an uncut fiber; the count of cuts before it along the fiber).
    pub piece: usize,
}

/// True if the two segments are the same or near neighbours on one piece of a fiber.
pub fn excluded(a: &ContactSegment, b: &ContactSegment, excluded_neighbours: usize) -> bool {
    a.fiber == b.fiber && a.piece == b.piece && a.index.abs_diff(b.index) <= excluded_neighbours
}

/// Axis-to-axis distance of two segments (m).
pub fn axis_distance(x: &[[f64; 3]], a: &ContactSegment, b: &ContactSegment) -> f64 {
    // parry's segment–segment query uses absolute tolerances: work in coordinates relative to
    // the first node, scaled by the longer segment, so micrometre fibers are handled like metre ones.
    let o = x[a.nodes[0]];
    let len = |s: &ContactSegment| {
        let (p, q) = (x[s.nodes[0]], x[s.nodes[1]]);
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    let unit = len(a).max(len(b)).max(f64::MIN_POSITIVE);
    let v = |n: usize| {
        Vector::new(
            (x[n][0] - o[0]) / unit,
            (x[n][1] - o[1]) / unit,
            (x[n][2] - o[2]) / unit,
        )
    };
    let sa = Segment::new(v(a.nodes[0]), v(a.nodes[1]));
    let sb = Segment::new(v(b.nodes[0]), v(b.nodes[1]));
    let (la, lb) =
        closest_points_segment_segment_with_locations(&parry3d_f64::math::Pose::IDENTITY, &sa, &sb);
    unit * (sa.point_at(&la) - sb.point_at(&lb)).length()
}

/// Grown AABB (min, max corners) of each capsule.
fn capsule_boxes(x: &[[f64; 3]], segments: &[ContactSegment], margin: f64) -> Vec<[[f64; 3]; 2]> {
    segments
        .iter()
        .map(|s| {
            let (p, q) = (x[s.nodes[0]], x[s.nodes[1]]);
            let grow = s.radius + 0.5 * margin;
            [
                std::array::from_fn(|c| p[c].min(q[c]) - grow),
                std::array::from_fn(|c| p[c].max(q[c]) + grow),
            ]
        })
        .collect()
}

fn boxes_overlap(a: &[[f64; 3]; 2], b: &[[f64; 3]; 2]) -> bool {
    (0..3).all(|c| a[0][c] <= b[1][c] && b[0][c] <= a[1][c])
}

/// Candidate pairs (i < j, sorted) of segments whose capsules are closer than `margin`.
///
/// `x` holds the node positions, m. The result does not depend on the number of threads.
pub fn candidate_pairs(
    x: &[[f64; 3]],
    segments: &[ContactSegment],
    margin: f64,
    excluded_neighbours: usize,
) -> Vec<(usize, usize)> {
    if segments.len() < 2 {
        return Vec::new();
    }
    let boxes = capsule_boxes(x, segments, margin);
    let mut pairs = cell_list_pairs(&boxes);
    pairs.retain(|&(i, j)| {
        let (a, b) = (&segments[i], &segments[j]);
        !excluded(a, b, excluded_neighbours)
            && axis_distance(x, a, b) < a.radius + b.radius + margin
    });
    pairs
}

/// All pairs of overlapping boxes (i < j, sorted) with a dense uniform cell list.
pub fn cell_list_pairs(boxes: &[[[f64; 3]; 2]]) -> Vec<(usize, usize)> {
    let n = boxes.len();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut edge = 0.0f64;
    for b in boxes {
        for c in 0..3 {
            lo[c] = lo[c].min(b[0][c]);
            hi[c] = hi[c].max(b[1][c]);
            edge = edge.max(b[1][c] - b[0][c]);
        }
    }
    // Cell edge >= the largest box edge, so overlapping boxes have min corners in adjacent cells.
    let mut cell = edge.max(f64::MIN_POSITIVE);
    let dims = |cell: f64| -> [usize; 3] {
        std::array::from_fn(|c| (((hi[c] - lo[c]) / cell).floor() as usize + 1).max(1))
    };
    while dims(cell).iter().map(|&d| d as f64).product::<f64>() > 8.0 * n as f64 + 27.0 {
        cell *= 1.5;
    }
    let dim = dims(cell);
    let cell_of = |b: &[[f64; 3]; 2]| -> [usize; 3] {
        std::array::from_fn(|c| (((b[0][c] - lo[c]) / cell) as usize).min(dim[c] - 1))
    };
    let flat = |k: [usize; 3]| (k[2] * dim[1] + k[1]) * dim[0] + k[0];

    // Counting sort of boxes into cells.
    let keys: Vec<usize> = boxes.iter().map(|b| flat(cell_of(b))).collect();
    let ncell = dim[0] * dim[1] * dim[2];
    let mut start = vec![0usize; ncell + 1];
    for &k in &keys {
        start[k + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut order = vec![0usize; n];
    for (i, &k) in keys.iter().enumerate() {
        order[fill[k]] = i;
        fill[k] += 1;
    }

    // Each box looks at the boxes of the 27 surrounding cells with a larger index.
    let mut pairs: Vec<(usize, usize)> = (0..n)
        .into_par_iter()
        .flat_map_iter(|r| {
            // Visit boxes in cell order: neighbouring boxes are then close in memory.
            let i = order[r];
            let k = cell_of(&boxes[i]);
            let mut found = Vec::new();
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let q = [k[0] as i64 + dx, k[1] as i64 + dy, k[2] as i64 + dz];
                        if (0..3).any(|c| q[c] < 0 || q[c] >= dim[c] as i64) {
                            continue;
                        }
                        let f = flat([q[0] as usize, q[1] as usize, q[2] as usize]);
                        for &j in &order[start[f]..start[f + 1]] {
                            if j > i && boxes_overlap(&boxes[i], &boxes[j]) {
                                found.push((i, j));
                            }
                        }
                    }
                }
            }
            found.sort_unstable();
            found
        })
        .collect();
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random straight fibers of `per_fiber` segments in a box of edge `size`.
    fn random_fibers(
        fibers: usize,
        per_fiber: usize,
        seg_len: f64,
        radius: f64,
        size: f64,
        seed: u64,
    ) -> (Vec<[f64; 3]>, Vec<ContactSegment>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut x, mut segs) = (Vec::new(), Vec::new());
        for f in 0..fibers {
            let p: [f64; 3] = std::array::from_fn(|_| rng.gen_range(0.0..size));
            let d: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let n = crate::math::vector::norm(d);
            let base = x.len();
            for k in 0..=per_fiber {
                x.push(std::array::from_fn(|c| {
                    p[c] + d[c] / n * seg_len * k as f64
                }));
            }
            for k in 0..per_fiber {
                segs.push(ContactSegment {
                    nodes: [base + k, base + k + 1],
                    radius,
                    fiber: f,
                    index: k,
                    piece: 0,
                });
            }
        }
        (x, segs)
    }

    #[test]
    fn cell_list_finds_exactly_the_brute_force_pairs() {
        let (x, segs) = random_fibers(100, 5, 1.0, 0.05, 6.0, 3);
        let margin = 0.1;
        let pairs = candidate_pairs(&x, &segs, margin, 1);
        let mut brute = Vec::new();
        for i in 0..segs.len() {
            for j in i + 1..segs.len() {
                let (a, b) = (&segs[i], &segs[j]);
                if !excluded(a, b, 1) && axis_distance(&x, a, b) < a.radius + b.radius + margin {
                    brute.push((i, j));
                }
            }
        }
        assert!(brute.len() > 20, "test too sparse: {}", brute.len());
        assert_eq!(pairs, brute);
    }

    #[test]
    fn neighbours_on_the_same_fiber_are_excluded() {
        // One zig-zag fiber folded back on itself: segments 0 and 2 touch, 0 and 1 share a node.
        let x = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.085, 0.0],
            [0.0, 0.085, 0.0],
        ];
        let segs: Vec<ContactSegment> = (0..3)
            .map(|k| ContactSegment {
                nodes: [k, k + 1],
                radius: 0.04,
                fiber: 0,
                index: k,
                piece: 0,
            })
            .collect();
        assert_eq!(candidate_pairs(&x, &segs, 0.01, 1), vec![(0, 2)]);
        assert!(candidate_pairs(&x, &segs, 0.01, 2).is_empty());
    }
}
