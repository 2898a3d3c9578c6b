//! Interpenetration check of a fiber set: which fibers overlap at the start, how deep, and where.
//!
//! Each centerline segment is a capsule (the segment swept by a sphere of the fiber radius). Two
//! segments overlap when their distance d is below the sum of the radii; the depth is
//! `r_a + r_b − d`. A depth of at most [`OVERLAP_TOLERANCE`] × min(r_a, r_b) counts as touching,
//! not overlapping (fibers packed at contact, chords of finely sampled helices).
//!
//! Segments of one fiber closer than 2 (r_a + r_b) along its arc are neighbours, not contacts:
//! consecutive segments share a node, and a fiber cannot fold back on itself within a few radii.
//!
//! Broad phase: a bounding-volume hierarchy over the capsules' boxes (parry `Bvh`), whose
//! traversal cost grows with the number of segments and of box-overlapping pairs, never with all
//! pairs. Narrow phase: exact segment–segment closest points (Ericson), in parallel.

use super::FiberSet;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::Vector;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use parry3d_f64::query::details::closest_points_segment_segment_with_locations_nD;
use parry3d_f64::shape::Segment;
use rayon::prelude::*;

/// Overlap depths up to this fraction of the smaller radius are accepted as contact.
pub const OVERLAP_TOLERANCE: f64 = 1e-3;

/// Two fibers that interpenetrate: the deepest pair of segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlap {
    pub fiber_a: usize,
    pub segment_a: usize,
    pub fiber_b: usize,
    pub segment_b: usize,
    /// Midpoint between the two closest centerline points (m).
    pub point: [f64; 3],
    /// r_a + r_b − distance (m), > 0.
    pub depth: f64,
}

/// One centerline segment in scaled coordinates (lengths divided by the smallest radius, so
/// the geometric tolerances of the queries apply to numbers of order one).
struct Capsule {
    fiber: usize,
    segment: usize,
    a: Vector,
    b: Vector,
    radius: f64,
    /// Arc length at the segment's start and end.
    arc: [f64; 2],
}

/// The deepest overlap of the set, or `None` when no two fibers overlap by more than
/// [`OVERLAP_TOLERANCE`] of the smaller radius. The result does not depend on the thread count.
/// For a set that passed [`FiberSet::validate`] (radii > 0, finite points); `None` otherwise.
pub fn worst_overlap(set: &FiberSet) -> Option<Overlap> {
    worst_overlap_beyond(set, OVERLAP_TOLERANCE)
}

/// [`worst_overlap`] with depths up to `tolerance` × the smaller radius accepted as contact (a
/// deformed state read back, with the contact penetrations of its solve).
pub fn worst_overlap_beyond(set: &FiberSet, tolerance: f64) -> Option<Overlap> {
    let scale = set
        .fibers
        .iter()
        .map(|f| f.radius)
        .fold(f64::INFINITY, f64::min);
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let origin = Vector::from(set.fibers.first()?.points.first().copied()?);
    let to_local = |p: &[f64; 3]| (Vector::from(*p) - origin) / scale;
    let mut capsules = Vec::with_capacity(set.point_count());
    for (fiber, f) in set.fibers.iter().enumerate() {
        let mut arc = 0.0;
        for (segment, w) in f.points.windows(2).enumerate() {
            let (a, b) = (to_local(&w[0]), to_local(&w[1]));
            let next = arc + (b - a).length();
            capsules.push(Capsule {
                fiber,
                segment,
                a,
                b,
                radius: f.radius / scale,
                arc: [arc, next],
            });
            arc = next;
        }
    }
    if capsules.len() < 2 {
        return None;
    }
    let boxes: Vec<Aabb> = capsules
        .iter()
        .map(|c| Aabb::new(c.a.min(c.b), c.a.max(c.b)).loosened(c.radius))
        .collect();
    let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &boxes);
    let mut pairs = Vec::new();
    bvh.traverse_bvtt_single_tree::<false>(&mut BvhWorkspace::default(), &mut |i, j| {
        pairs.push((i.min(j) as usize, i.max(j) as usize))
    });
    let (depth, i, j, midpoint) = pairs
        .par_iter()
        .filter_map(|&(i, j)| {
            capsule_overlap(&capsules[i], &capsules[j], tolerance)
                .map(|(depth, mid)| (depth, i, j, mid))
        })
        // Deepest first; equal depths resolve to the lowest pair, on any thread count.
        .max_by(|x, y| x.0.total_cmp(&y.0).then((y.1, y.2).cmp(&(x.1, x.2))))?;
    let (ca, cb) = (&capsules[i], &capsules[j]);
    let p = origin + midpoint * scale;
    Some(Overlap {
        fiber_a: ca.fiber,
        segment_a: ca.segment,
        fiber_b: cb.fiber,
        segment_b: cb.segment,
        point: [p.x, p.y, p.z],
        depth: depth * scale,
    })
}

/// Depth and midpoint of the closest points of two capsules that overlap deeper than the tolerance.
fn capsule_overlap(a: &Capsule, b: &Capsule, tolerance: f64) -> Option<(f64, Vector)> {
    let reach = a.radius + b.radius;
    if a.fiber == b.fiber {
        let gap = (b.arc[0] - a.arc[1]).max(a.arc[0] - b.arc[1]);
        if gap < 2.0 * reach {
            return None;
        }
    }
    let (la, lb) = closest_points_segment_segment_with_locations_nD((&a.a, &a.b), (&b.a, &b.b));
    let pa = Segment::new(a.a, a.b).point_at(&la);
    let pb = Segment::new(b.a, b.b).point_at(&lb);
    let depth = reach - (pa - pb).length();
    (depth > tolerance * a.radius.min(b.radius)).then_some((depth, (pa + pb) * 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::geometry::{straight_fiber, Fiber};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn set(fibers: Vec<Fiber>) -> FiberSet {
        FiberSet { fibers }
    }

    #[test]
    fn parallel_and_crossing_fibers() {
        let r = 2.6e-6;
        let along_x =
            |y: f64, z: f64| straight_fiber(1e-4, r, [1.0, 0.0, 0.0], [0.0, y, z], 20, "A");
        // At contact: no overlap.
        assert!(worst_overlap(&set(vec![along_x(0.0, 0.0), along_x(2.0 * r, 0.0)])).is_none());
        // 0.1 r too close.
        let o = worst_overlap(&set(vec![along_x(0.0, 0.0), along_x(1.9 * r, 0.0)])).unwrap();
        assert!((o.depth - 0.1 * r).abs() < 1e-12 * r);
        assert_eq!((o.fiber_a, o.fiber_b), (0, 1));
        assert!((o.point[1] - 0.95 * r).abs() < 1e-12 * r);
        // Crossing at right angles 1.5 r apart, above x = 3e-5: depth 0.5 r at the crossing.
        let across = straight_fiber(1e-4, r, [0.0, 1.0, 0.0], [3e-5, -5e-5, 1.5 * r], 7, "A");
        let o = worst_overlap(&set(vec![along_x(0.0, 0.0), across])).unwrap();
        assert!((o.depth - 0.5 * r).abs() < 1e-12 * r);
        for (p, e) in o.point.iter().zip([3e-5, 0.0, 0.75 * r]) {
            assert!((p - e).abs() < 1e-12, "{:?}", o.point);
        }
    }

    #[test]
    fn a_fiber_overlaps_itself_only_where_it_folds_back() {
        // Finely cut straight fiber (segments of r/10): neighbours never count.
        let r = 1e-3;
        assert!(worst_overlap(&set(vec![straight_fiber(
            0.1,
            r,
            [0.0, 0.0, 1.0],
            [0.0; 3],
            1000,
            "A"
        )]))
        .is_none());
        // A coil of radius 10 r whose turns are 1.5 r apart (pitch < 2 r) touches itself.
        let coil = |pitch: f64| Fiber {
            points: (0..=400)
                .map(|k| {
                    let t = k as f64 / 100.0 * std::f64::consts::TAU;
                    [
                        10.0 * r * t.cos(),
                        10.0 * r * t.sin(),
                        pitch * t / std::f64::consts::TAU,
                    ]
                })
                .collect(),
            radius: r,
            material: "A".into(),
            twist: 0.0,
        };
        let o = worst_overlap(&set(vec![coil(1.5 * r)])).unwrap();
        assert_eq!((o.fiber_a, o.fiber_b), (0, 0));
        assert!((o.depth - 0.5 * r).abs() < 0.01 * r, "{}", o.depth);
        assert!(worst_overlap(&set(vec![coil(2.1 * r)])).is_none());
    }

    #[test]
    fn matches_all_pairs_on_random_segments() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let fibers: Vec<Fiber> = (0..150)
            .map(|_| {
                let o = [
                    rng.gen_range(0.0..1.0),
                    rng.gen_range(0.0..1.0),
                    rng.gen_range(0.0..1.0),
                ];
                let d = [
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ];
                straight_fiber(0.2, rng.gen_range(0.005..0.02), d, o, 3, "A")
            })
            .collect();
        let s = set(fibers);
        // Brute force over every pair of segments of different fibers.
        let mut deepest = 0.0;
        let mut pair = (0, 0);
        for (i, a) in s.fibers.iter().enumerate() {
            for (j, b) in s.fibers.iter().enumerate().skip(i + 1) {
                for sa in a.points.windows(2) {
                    for sb in b.points.windows(2) {
                        let (la, lb) = closest_points_segment_segment_with_locations_nD(
                            (&Vector::from(sa[0]), &Vector::from(sa[1])),
                            (&Vector::from(sb[0]), &Vector::from(sb[1])),
                        );
                        let pa = Segment::new(sa[0].into(), sa[1].into()).point_at(&la);
                        let pb = Segment::new(sb[0].into(), sb[1].into()).point_at(&lb);
                        let depth = a.radius + b.radius - (pa - pb).length();
                        if depth > deepest {
                            deepest = depth;
                            pair = (i, j);
                        }
                    }
                }
            }
        }
        let o = worst_overlap(&s).unwrap();
        assert_eq!((o.fiber_a, o.fiber_b), pair);
        assert!((o.depth - deepest).abs() < 1e-12);
    }

    #[test]
    fn result_does_not_depend_on_the_thread_count() {
        // Many equally deep overlaps: a bundle of parallel fibers all 1.8 r apart.
        let r = 1e-3;
        let fibers: Vec<Fiber> = (0..60)
            .map(|k| {
                let origin = [0.0, 1.8 * r * (k % 6) as f64, 1.8 * r * (k / 6) as f64];
                straight_fiber(0.1, r, [1.0, 0.0, 0.0], origin, 25, "A")
            })
            .collect();
        let s = set(fibers);
        let serial = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| worst_overlap(&s));
        let parallel = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| worst_overlap(&s));
        assert_eq!(serial, parallel);
        let o = serial.unwrap();
        assert!((o.depth - 0.2 * r).abs() < 1e-12);
    }
}
