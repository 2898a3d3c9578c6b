//! Heat through the line representation: segments are constant-volume rods between nodes
//! ([`crate::conduction::rod_conductance`], G = k π r₀² l₀ / l², the particle bond law), and two
//! fibers in contact conduct through the contact zone that the line contact finds.
//!
//! **Contact zone.** For a pair of segments the line contact's quadrature
//! ([`segment_segment::contact_points`]) places Gauss points on the part of each axis whose gap
//! g = d − (r_a + r_b) is negative, i.e. along the zone, weighted by arc length, the partition-
//! of-unity blend over segment ends and ½ per side. A zone is a connected set of touching segment
//! pairs of two fibers. Two areas are computed for a zone:
//! - line area A_l = ∫ 2 b(s) ds (the two-sided quadrature average), with the contact half-width
//!   b = √(R* δ(s)), δ = −g the local penetration and R* = r_a r_b / (r_a + r_b): the Hertz
//!   relation between approach and contact size (the particle law's a = √(R* δ)) applied across
//!   the two parallel axes. Exact in this model for parallel fibers: A_l = 2 √(R* δ) ℓ.
//! - point area A_p = π δ_max √(r_a r_b) / sin θ: the Hertz contact of two cylinders crossing
//!   at angle θ for an approach δ_max (the deepest penetration, from the exact axis-to-axis
//!   distance). The gap between the surfaces is h = A x² + B y² with, for equal radii r,
//!   A B = sin²θ / (4 r²); Hertz's contact area for the approach δ is π a b = π R_e δ with the
//!   equivalent radius R_e = 1 / (2 √(A B)) = r / sin θ (Johnson, *Contact Mechanics*, §4.2:
//!   exact for the circular contact at θ = 90°, the usual equivalent-radius approximation for
//!   the ellipse); √(r_a r_b) replaces r for unequal radii.
//!
//! For two straight cylinders crossing at any angle the strip integral is A_l = √2 A_p (equal or
//! unequal radii), so ρ = A_l / (√2 A_p) measures how far a zone runs along the fibers beyond a
//! straight crossing: ρ ≈ 1 for a crossing, ρ ≫ 1 for a contact along curved or parallel fibers
//! (a helix around its core: A_p is finite but the zone runs the whole length), ρ → 0 for
//! parallel fibers (A_p = ∞). The zone area is
//! - A_c = min(A_p, A_l) for ρ ≤ 2: a crossing is a Hertz point; a short near-parallel zone,
//!   cut by the fibers' ends, is the strip that is there;
//! - A_c = A_l for ρ ≥ 4: a line contact;
//! - linear in ρ between (from A_p at ρ = 2 to A_l at ρ = 4), so A_c is continuous.
//!
//! The zone conducts G = h A_c (`contact_conductance` h, W/(m²·K)) or G = 2 k_c a with the
//! equivalent radius a = √(A_c/π) (`heat radius` law), shared among node pairs in proportion to
//! ∫ 2 b ds over the part of the zone nearest to each node of either fiber (lumped, as a sphere
//! contact joins the nearest spheres; the nearest node may belong to a neighbouring segment, since
//! the contact's blend reaches past the segment ends). Linear shares N_i(s_a) N_j(s_b) would join
//! a node of one fiber to one a segment further along the other and let heat bypass the rods:
//! two parallel single-segment fibers would conduct hot end to cold end.

use crate::conduction::{ContactLaw, Link};
use crate::line::contact::broad_phase::{axis_distance, candidate_pairs, ContactSegment};
use crate::line::contact::segment_segment::{contact_points, ContactSettings};
use std::f64::consts::PI;

/// Contact half-width b = √(R* δ) (m) of two parallel cylinders of radii `r_a`, `r_b` (m) at a
/// penetration δ (m, > 0 when the surfaces overlap); 0 without penetration.
pub fn contact_half_width(r_a: f64, r_b: f64, penetration: f64) -> f64 {
    (r_a * r_b / (r_a + r_b) * penetration.max(0.0)).sqrt()
}

/// Hertz contact area (m²) of two cylinders of radii `r_a`, `r_b` crossing at an angle with
/// sine `sin_angle`, approached by `penetration` δ: A_p = π δ √(r_a r_b) / sin θ (∞ when
/// parallel).
pub fn crossing_contact_area(r_a: f64, r_b: f64, penetration: f64, sin_angle: f64) -> f64 {
    if sin_angle <= 0.0 {
        return f64::INFINITY;
    }
    PI * penetration.max(0.0) * (r_a * r_b).sqrt() / sin_angle
}

/// Area A_c (m²) of a zone with Hertz point area `point` (A_p) and strip area `line` (A_l), by
/// the ratio ρ = A_l / (√2 A_p) (module doc): min(A_p, A_l) for ρ ≤ 2, A_l for ρ ≥ 4, linear
/// between.
pub fn zone_area(point: f64, line: f64) -> f64 {
    let ratio = line / (std::f64::consts::SQRT_2 * point);
    if ratio <= 2.0 {
        point.min(line)
    } else if ratio >= 4.0 {
        line
    } else {
        point + (line - point) * (ratio - 2.0) / 2.0
    }
}

/// The contact of one segment pair: its line area ∫ 2 b ds (m²), the shares of that area on
/// node pairs, its deepest penetration (m) and the sine of the angle between the axes. A share
/// (o_a, o_b, A) belongs to the nodes nearest to where it lies: o = round(s), s the point's line
/// parameter on each segment, an offset from the segment's first node along its fiber (the
/// partition-of-unity blend lets a segment pair's quadrature reach up to δ = (r_a + r_b)/2 past
/// the segment ends, onto the neighbouring segments' nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct PairZone {
    pub line_area: f64,
    pub shares: Vec<(i64, i64, f64)>,
    pub penetration: f64,
    pub sin_angle: f64,
}

/// The contact zone of the segments with nodes `x` = [a0, a1, b0, b1] and radii [r_a, r_b];
/// `None` when the surfaces do not overlap.
pub fn pair_zone(
    x: &[[f64; 3]; 4],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> Option<PairZone> {
    let mut shares: Vec<(i64, i64, f64)> = Vec::new();
    for p in contact_points(x, radii, settings) {
        if p.gap >= 0.0 {
            continue;
        }
        let da = 2.0 * contact_half_width(radii[0], radii[1], -p.gap) * p.weight;
        // Lumped onto the nearest node of each fiber, as a sphere contact joins the nearest
        // spheres: linear shares N_i(s_a) N_j(s_b) would join a node of one fiber to a node one
        // segment away on the other, a bypass of the rods between them.
        let key = (p.s_a.round() as i64, p.s_b.round() as i64);
        match shares.iter_mut().find(|s| (s.0, s.1) == key) {
            Some(s) => s.2 += da,
            None => shares.push((key.0, key.1, da)),
        }
    }
    let line_area: f64 = shares.iter().map(|s| s.2).sum();
    if line_area <= 0.0 {
        return None;
    }
    let segments = [
        ContactSegment {
            nodes: [0, 1],
            radius: radii[0],
            fiber: 0,
            index: 0,
            piece: 0,
        },
        ContactSegment {
            nodes: [2, 3],
            radius: radii[1],
            fiber: 1,
            index: 0,
            piece: 0,
        },
    ];
    let penetration = radii[0] + radii[1] - axis_distance(x, &segments[0], &segments[1]);
    let (ea, eb) = (sub(x[1], x[0]), sub(x[3], x[2]));
    let c = cross(ea, eb);
    let sin_angle = (dot(c, c) / (dot(ea, ea) * dot(eb, eb))).sqrt();
    Some(PairZone {
        line_area,
        shares,
        penetration,
        sin_angle,
    })
}

/// Contact conduction of a set of line segments at node positions `x`: every zone (touching
/// segment pairs of two fibers, connected through neighbouring segments) with its area A_c and
/// the links that carry its conductance.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactConduction {
    /// Node-to-node links of all zones (W/K).
    pub links: Vec<Link>,
    /// Area A_c of each zone (m²).
    pub zone_area: Vec<f64>,
    /// Conductance of each zone (W/K).
    pub zone_conductance: Vec<f64>,
    /// Whether each zone conducts as a point (A_p < A_l) rather than a line.
    pub zone_is_point: Vec<bool>,
}

/// The contact zones between different fibers of `segments` (node positions `x`) and their
/// conductances under `law`.
pub fn contact_conduction(
    x: &[[f64; 3]],
    segments: &[ContactSegment],
    settings: &ContactSettings,
    law: ContactLaw,
) -> ContactConduction {
    let mut out = ContactConduction::default();
    if law == ContactLaw::Insulating {
        return out;
    }
    // The node range of each fiber (its nodes are consecutive along it).
    let fibers = segments.iter().map(|s| s.fiber + 1).max().unwrap_or(0);
    let mut node_range = vec![(usize::MAX, 0usize); fibers];
    for s in segments {
        let r = &mut node_range[s.fiber];
        r.0 = r.0.min(s.nodes[0].min(s.nodes[1]));
        r.1 = r.1.max(s.nodes[0].max(s.nodes[1]));
    }
    let reach = segments.iter().map(|s| s.radius).fold(0.0, f64::max);
    // Touching pairs of different fibers (same-fiber neighbours excluded as in the contact).
    let mut touching: Vec<(usize, usize, PairZone)> =
        candidate_pairs(x, segments, 1e-9 * reach, settings.excluded_neighbours)
            .into_iter()
            .filter_map(|(i, j)| {
                let (a, b) = (&segments[i], &segments[j]);
                if a.fiber == b.fiber {
                    return None;
                }
                let nodes = [x[a.nodes[0]], x[a.nodes[1]], x[b.nodes[0]], x[b.nodes[1]]];
                pair_zone(&nodes, [a.radius, b.radius], settings).map(|z| (i, j, z))
            })
            .collect();
    // Zones: union of touching pairs of the same two fibers whose segments are neighbours.
    touching.sort_by_key(|&(i, j, _)| {
        let (a, b) = (&segments[i], &segments[j]);
        (a.fiber, b.fiber, a.index, b.index)
    });
    let mut parent: Vec<usize> = (0..touching.len()).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    for p in 0..touching.len() {
        let (a, b) = (&segments[touching[p].0], &segments[touching[p].1]);
        for q in p + 1..touching.len() {
            let (c, d) = (&segments[touching[q].0], &segments[touching[q].1]);
            if (c.fiber, d.fiber) != (a.fiber, b.fiber) || c.index > a.index + 1 {
                break;
            }
            if c.index.abs_diff(a.index) <= 1 && d.index.abs_diff(b.index) <= 1 {
                let (rp, rq) = (root(&mut parent, p), root(&mut parent, q));
                parent[rq.max(rp)] = rq.min(rp);
            }
        }
    }
    let mut zone_of = vec![usize::MAX; touching.len()];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for p in 0..touching.len() {
        let r = root(&mut parent, p);
        if zone_of[r] == usize::MAX {
            zone_of[r] = members.len();
            members.push(Vec::new());
        }
        members[zone_of[r]].push(p);
    }
    for zone in &members {
        let line_area: f64 = zone.iter().map(|&p| touching[p].2.line_area).sum();
        let deepest = zone
            .iter()
            .copied()
            .max_by(|&p, &q| {
                touching[p]
                    .2
                    .penetration
                    .total_cmp(&touching[q].2.penetration)
            })
            .unwrap_or(zone[0]);
        let (i, j, z) = &touching[deepest];
        let point_area = crossing_contact_area(
            segments[*i].radius,
            segments[*j].radius,
            z.penetration,
            z.sin_angle,
        );
        let area = zone_area(point_area, line_area);
        let g = law.conductance((area / PI).sqrt());
        out.zone_area.push(area);
        out.zone_conductance.push(g);
        out.zone_is_point.push(area == point_area);
        for &p in zone {
            let (i, j, z) = &touching[p];
            let (a, b) = (&segments[*i], &segments[*j]);
            for &(oa, ob, share) in &z.shares {
                let link = Link {
                    i: node_at(a, oa, &node_range),
                    j: node_at(b, ob, &node_range),
                    g: g * share / line_area,
                };
                if link.g > 0.0 {
                    out.links.push(link);
                }
            }
        }
    }
    out
}

/// The node `offset` places from the first node of segment `s` along its fiber, within the
/// fiber's nodes.
fn node_at(s: &ContactSegment, offset: i64, node_range: &[(usize, usize)]) -> usize {
    let (first, last) = node_range[s.fiber];
    (s.nodes[0] as i64 + offset).clamp(first as i64, last as i64) as usize
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(gauss_points: usize) -> ContactSettings {
        ContactSettings {
            gauss_points,
            ..ContactSettings::default()
        }
    }

    /// Parallel cylinders overlapping by δ along their common length ℓ: A_l = 2 √(R* δ) ℓ
    /// (penetration constant along the zone, so the quadrature is exact up to the blend ramps,
    /// which sum to one over the two segments of each fiber).
    #[test]
    fn parallel_zone_is_a_strip_of_the_hertz_half_width() {
        let (r, delta, l) = (1e-3, 1e-5, 0.1);
        // Fiber a: two segments along x; fiber b: two segments above it, offset 2r − δ.
        let d = 2.0 * r - delta;
        let x = vec![
            [0.0, 0.0, 0.0],
            [l / 2.0, 0.0, 0.0],
            [l, 0.0, 0.0],
            [0.0, 0.0, d],
            [l / 2.0, 0.0, d],
            [l, 0.0, d],
        ];
        let seg = |nodes, fiber, index| ContactSegment {
            nodes,
            radius: r,
            fiber,
            index,
            piece: 0,
        };
        let segments = [
            seg([0, 1], 0, 0),
            seg([1, 2], 0, 1),
            seg([3, 4], 1, 0),
            seg([4, 5], 1, 1),
        ];
        let c = contact_conduction(&x, &segments, &settings(6), ContactLaw::Area { h: 2.0 });
        assert_eq!(c.zone_area.len(), 1);
        assert!(!c.zone_is_point[0]);
        // The ramp at the free fiber ends (half-width r) takes part of the end; the interior of
        // the strip is exact: compare with the ramp-free length ℓ − (ramp loss), bounded by 2r.
        let exact = 2.0 * contact_half_width(r, r, delta) * l;
        assert!(
            (c.zone_area[0] / exact - 1.0).abs() < 2.0 * r / l,
            "{} vs {exact}",
            c.zone_area[0]
        );
        let total: f64 = c.links.iter().map(|k| k.g).sum();
        assert!((total - 2.0 * c.zone_area[0]).abs() < 1e-12 * total);
    }

    /// Two equal cylinders crossing at 90° (mid-segment): a point contact of Hertz area π r δ,
    /// and the line integral converges to √2 π r δ as the Gauss points are refined.
    #[test]
    fn crossing_zone_is_a_hertz_point() {
        let (r, delta) = (1e-3, 1e-7);
        let d = 2.0 * r - delta;
        let x = [
            [-0.05, 0.0, 0.0],
            [0.05, 0.0, 0.0],
            [0.0, -0.05, d],
            [0.0, 0.05, d],
        ];
        let z = pair_zone(&x, [r, r], &settings(32)).unwrap();
        assert!(
            (z.penetration - delta).abs() < 1e-9 * delta,
            "{}",
            z.penetration
        );
        assert!((z.sin_angle - 1.0).abs() < 1e-15);
        let point = crossing_contact_area(r, r, z.penetration, z.sin_angle);
        assert!((point / (PI * r * delta) - 1.0).abs() < 1e-9);
        let line = std::f64::consts::SQRT_2 * PI * r * delta;
        assert!(
            (z.line_area / line - 1.0).abs() < 1e-3,
            "{} vs {line}",
            z.line_area
        );
        let segments = [
            ContactSegment {
                nodes: [0, 1],
                radius: r,
                fiber: 0,
                index: 0,
                piece: 0,
            },
            ContactSegment {
                nodes: [2, 3],
                radius: r,
                fiber: 1,
                index: 0,
                piece: 0,
            },
        ];
        let c = contact_conduction(&x, &segments, &settings(6), ContactLaw::Radius { k: 3.0 });
        assert!(c.zone_is_point[0]);
        let a = (c.zone_area[0] / PI).sqrt();
        assert!((c.zone_conductance[0] - 6.0 * a).abs() < 1e-15 * c.zone_conductance[0]);
        // Crossing at mid-segment: the symmetric zone is split evenly between the node pairs on
        // either side of s = 1/2, and the links carry the whole zone.
        let total: f64 = c.links.iter().map(|l| l.g).sum();
        assert!((total / c.zone_conductance[0] - 1.0).abs() < 1e-12);
    }

    /// The zone area is continuous in the strip/point ratio and picks the point for a crossing
    /// (ρ = 1), the strip along parallel fibers (A_p = ∞) and along long curved contacts.
    #[test]
    fn zone_area_switches_continuously_from_point_to_line() {
        let p = 1.0;
        let s2 = std::f64::consts::SQRT_2;
        assert_eq!(zone_area(p, s2 * p), p);
        assert_eq!(zone_area(f64::INFINITY, 3.0), 3.0);
        assert_eq!(zone_area(p, 100.0), 100.0);
        assert_eq!(zone_area(p, 0.5), 0.5);
        for ratio in [2.0, 4.0] {
            let (below, above) = (
                zone_area(p, s2 * p * (ratio - 1e-12)),
                zone_area(p, s2 * p * (ratio + 1e-12)),
            );
            assert!((below - above).abs() < 1e-9, "{ratio}: {below} vs {above}");
        }
    }

    #[test]
    fn half_width_follows_the_hertz_relation() {
        assert_eq!(contact_half_width(1.0, 1.0, -0.1), 0.0);
        assert!((contact_half_width(1.0, 3.0, 0.04) - (0.75f64 * 0.04).sqrt()).abs() < 1e-16);
        assert_eq!(crossing_contact_area(1.0, 1.0, 0.1, 0.0), f64::INFINITY);
    }
}
