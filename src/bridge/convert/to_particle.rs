//! Fiber geometry → particle chains: each fiber becomes a chain of spheres placed at equal
//! arc-length spacing along its centerline, neighbours joined by bonds.
//!
//! This is the geometric part of the conversion (where the spheres are and which pairs are
//! bonded); bond stiffnesses and conductances are set by the particle model from the material.

use crate::bridge::geometry::{Fiber, FiberSet};

/// Spheres and bonds made from a `FiberSet`, in flat arrays indexed by particle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChainNetwork {
    /// Sphere centres (m).
    pub positions: Vec<[f64; 3]>,
    /// Sphere radius (m): half the spacing unless a diameter was given.
    pub radii: Vec<f64>,
    /// Index of the fiber each sphere comes from.
    pub fiber: Vec<usize>,
    /// Bonded pairs (i, j) with i < j, consecutive spheres of one fiber.
    pub bonds: Vec<[usize; 2]>,
    /// For each fiber, the range of its particle indices.
    pub fiber_ranges: Vec<std::ops::Range<usize>>,
}

/// Points at equal arc-length spacing along a polyline: `n + 1` points from the first to the last
/// centerline point with n = max(1, round(L / spacing)), so both ends are kept exactly.
pub fn resample(fiber: &Fiber, spacing: f64) -> Vec<[f64; 3]> {
    let length = fiber.length();
    let n = ((length / spacing).round() as usize).max(1);
    let mut out = Vec::with_capacity(n + 1);
    let mut seg = 0usize;
    let mut seg_start = 0.0; // arc length at the start of segment `seg`
    let pts = &fiber.points;
    for k in 0..=n {
        let s = length * k as f64 / n as f64;
        loop {
            let l = seg_length(pts, seg);
            if s <= seg_start + l || seg + 2 >= pts.len() {
                let u = ((s - seg_start) / l).clamp(0.0, 1.0);
                let (a, b) = (pts[seg], pts[seg + 1]);
                out.push([
                    a[0] + u * (b[0] - a[0]),
                    a[1] + u * (b[1] - a[1]),
                    a[2] + u * (b[2] - a[2]),
                ]);
                break;
            }
            seg_start += l;
            seg += 1;
        }
    }
    out
}

fn seg_length(pts: &[[f64; 3]], k: usize) -> f64 {
    let (a, b) = (pts[k], pts[k + 1]);
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

/// Converts every fiber into a chain of spheres. `spacing`: sphere spacing l₀ (m), `None` for the
/// fiber diameter 2r; `diameter`: sphere diameter (m), `None` for the spacing (touching spheres).
pub fn fibers_to_chains(
    set: &FiberSet,
    spacing: Option<f64>,
    diameter: Option<f64>,
) -> ChainNetwork {
    let mut net = ChainNetwork::default();
    for (f, fiber) in set.fibers.iter().enumerate() {
        let l0 = spacing.unwrap_or(2.0 * fiber.radius);
        let points = resample(fiber, l0);
        let start = net.positions.len();
        let actual_spacing = fiber.length() / (points.len() - 1) as f64;
        let radius = 0.5 * diameter.unwrap_or(actual_spacing);
        for (k, p) in points.into_iter().enumerate() {
            if k > 0 {
                let i = net.positions.len();
                net.bonds.push([i - 1, i]);
            }
            net.positions.push(p);
            net.radii.push(radius);
            net.fiber.push(f);
        }
        net.fiber_ranges.push(start..net.positions.len());
    }
    net
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::geometry::straight_fiber;

    #[test]
    fn resampling_keeps_ends_and_spacing() {
        let mut fiber = straight_fiber(1.0, 0.05, [1.0, 0.0, 0.0], [0.0; 3], 3, "A");
        fiber.points[1][1] = 0.0; // still straight, unequal input segments below
        fiber.points[1][0] = 0.1;
        let pts = resample(&fiber, 0.1);
        assert_eq!(pts.len(), 11);
        for (k, p) in pts.iter().enumerate() {
            assert!((p[0] - 0.1 * k as f64).abs() < 1e-12, "{k}: {p:?}");
        }
        let net = fibers_to_chains(
            &FiberSet {
                fibers: vec![fiber.clone(), fiber],
            },
            Some(0.25),
            None,
        );
        assert_eq!(net.positions.len(), 10); // round(1/0.25)+1 = 5 per fiber
        assert_eq!(net.bonds.len(), 8);
        assert_eq!(net.fiber_ranges[1], 5..10);
        assert!((net.radii[0] - 0.125).abs() < 1e-15);
    }
}
