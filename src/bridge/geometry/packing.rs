//! Cross-section packings: fiber centres in an elliptical (or circular) yarn section.
//!
//! The section is the ellipse (x/a)² + (y/b)² ≤ 1. A packing places one disc of radius rᵢ per
//! fiber, every disc inside the section and no two discs closer than their contact distance
//! (rᵢ + rⱼ, or more for twisted yarns, see [`random`]).
//!
//! - [`hexagonal`]: the N sites of a triangular lattice nearest the centre (in the section's
//!   elliptical norm; the lattice centred on a site, a bond or a triangle, whichever leaves the
//!   most room), with the lattice spacing as large as the section allows, so the fibers spread
//!   over the whole section. N = 1, 7, 19, 37, … give complete hexagonal shells.
//! - [`random`]: random centres, then overlap removal (pairs pushed apart, discs pushed back
//!   into the section) until no pair and no disc violates its constraint; reaches packing
//!   fractions up to about 0.8 (random close packing of discs is about 0.82).

use rand::Rng;
use std::collections::HashMap;

/// The yarn section: an ellipse with semi-axes `a` (along x) and `b` (along y), in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    pub a: f64,
    pub b: f64,
}

impl Section {
    /// The section of area `area` (m²) and aspect ratio b/a.
    pub fn with_area(area: f64, aspect_ratio: f64) -> Section {
        let a = (area / (std::f64::consts::PI * aspect_ratio)).sqrt();
        Section {
            a,
            b: aspect_ratio * a,
        }
    }

    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.a * self.b
    }

    /// The nearest boundary point to `p` and the signed clearance: the distance from `p` to the
    /// boundary, positive inside, negative outside. (Eberly, "Distance from a point to an
    /// ellipse": bisection on the Lagrange-multiplier root, exact to round-off.)
    pub fn nearest_boundary_point(&self, p: [f64; 2]) -> ([f64; 2], f64) {
        // Work in the first quadrant with the major axis along the first coordinate.
        let swap = self.b > self.a;
        let (e0, e1) = if swap {
            (self.b, self.a)
        } else {
            (self.a, self.b)
        };
        let (q0, q1) = if swap { (p[1], p[0]) } else { (p[0], p[1]) };
        let (y0, y1) = (q0.abs(), q1.abs());
        let (x0, x1) = nearest_point_first_quadrant(e0, e1, y0, y1);
        let (x0, x1) = (x0.copysign(q0), x1.copysign(q1));
        let distance = ((x0 - q0).powi(2) + (x1 - q1).powi(2)).sqrt();
        let inside = (q0 / e0).powi(2) + (q1 / e1).powi(2) <= 1.0;
        let point = if swap { [x1, x0] } else { [x0, x1] };
        (point, if inside { distance } else { -distance })
    }

    /// Signed clearance of `p` (see [`Section::nearest_boundary_point`]).
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        self.nearest_boundary_point(p).1
    }

    /// Does the disc of radius `r` at `p` lie inside the section?
    pub fn holds_disc(&self, p: [f64; 2], r: f64) -> bool {
        self.holds_deep_inside(p, r) || self.clearance(p) >= r
    }

    /// A cheap sufficient test for [`Section::holds_disc`]: the clearance is at least
    /// (1 − q) min(a, b), q the point's elliptical norm (the section contains the scaled section
    /// qE grown by (1 − q) min(a, b)).
    fn holds_deep_inside(&self, p: [f64; 2], r: f64) -> bool {
        let q = ((p[0] / self.a).powi(2) + (p[1] / self.b).powi(2)).sqrt();
        (1.0 - q) * self.a.min(self.b) >= r
    }

    /// Unit outward normal at a boundary point.
    fn normal(&self, q: [f64; 2]) -> [f64; 2] {
        let n = [q[0] / (self.a * self.a), q[1] / (self.b * self.b)];
        let len = n[0].hypot(n[1]);
        [n[0] / len, n[1] / len]
    }
}

/// Nearest point on the ellipse (x/e0)² + (y/e1)² = 1, e0 ≥ e1 > 0, to (y0, y1) with y0, y1 ≥ 0.
fn nearest_point_first_quadrant(e0: f64, e1: f64, y0: f64, y1: f64) -> (f64, f64) {
    if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (y0 / e0, y1 / e1);
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return (y0, y1);
            }
            let r0 = (e0 / e1).powi(2);
            let s = ellipse_root(r0, z0, z1, g);
            (r0 * y0 / (s + r0), y1 / (s + 1.0))
        } else {
            (0.0, e1)
        }
    } else {
        let numer0 = e0 * y0;
        let denom0 = e0 * e0 - e1 * e1;
        if numer0 < denom0 {
            let xde0 = numer0 / denom0;
            (e0 * xde0, e1 * (1.0 - xde0 * xde0).max(0.0).sqrt())
        } else {
            (e0, 0.0)
        }
    }
}

/// Root s of (r0 z0/(s + r0))² + (z1/(s + 1))² = 1 by bisection (Eberly).
fn ellipse_root(r0: f64, z0: f64, z1: f64, g: f64) -> f64 {
    let n0 = r0 * z0;
    let mut s0 = z1 - 1.0;
    let mut s1 = if g < 0.0 { 0.0 } else { n0.hypot(z1) - 1.0 };
    let mut s = 0.0;
    for _ in 0..1100 {
        s = 0.5 * (s0 + s1);
        if s == s0 || s == s1 {
            break;
        }
        let g = (n0 / (s + r0)).powi(2) + (z1 / (s + 1.0)).powi(2) - 1.0;
        if g > 0.0 {
            s0 = s;
        } else if g < 0.0 {
            s1 = s;
        } else {
            break;
        }
    }
    s
}

/// Why a packing could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum PackingError {
    /// The lattice does not fit: the largest packing fraction it reaches for these fibers.
    Hexagonal { max_packing_fraction: f64 },
    /// Overlap removal did not converge in `tries` random starts.
    Random { tries: usize },
}

/// All pairs (i < j) of points closer than `cutoff`, by a dense uniform grid of cell size
/// `cutoff` over the points' bounding box, filled by counting sort (linear in the number of
/// points). Sorted, so callers see the same order every time.
pub fn close_pairs(centres: &[[f64; 2]], cutoff: f64) -> Vec<(usize, usize)> {
    let Some(first) = centres.first() else {
        return Vec::new();
    };
    let (mut lo, mut hi) = (*first, *first);
    for p in centres {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let cells = |c: usize| ((hi[c] - lo[c]) / cutoff).floor() as usize + 1;
    let (nx, ny) = (cells(0), cells(1));
    let cell_of = |p: &[f64; 2]| {
        let ix = (((p[0] - lo[0]) / cutoff) as usize).min(nx - 1);
        let iy = (((p[1] - lo[1]) / cutoff) as usize).min(ny - 1);
        (ix, iy)
    };
    // Counting sort: start[c]..start[c + 1] indexes the points of cell c in `order`.
    let mut start = vec![0usize; nx * ny + 1];
    for p in centres {
        let (ix, iy) = cell_of(p);
        start[iy * nx + ix + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut order = vec![0usize; centres.len()];
    for (i, p) in centres.iter().enumerate() {
        let (ix, iy) = cell_of(p);
        order[fill[iy * nx + ix]] = i;
        fill[iy * nx + ix] += 1;
    }
    let mut pairs = Vec::new();
    for (i, p) in centres.iter().enumerate() {
        let (ix, iy) = cell_of(p);
        for jy in iy.saturating_sub(1)..(iy + 2).min(ny) {
            for jx in ix.saturating_sub(1)..(ix + 2).min(nx) {
                let c = jy * nx + jx;
                for &j in &order[start[c]..start[c + 1]] {
                    if j > i && distance(p, &centres[j]) < cutoff {
                        pairs.push((i, j));
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

pub fn distance(p: &[f64; 2], q: &[f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

/// Lattice points the packing may be centred on, in units of the spacing: a site, the midpoint
/// of a bond, the centroid of a triangle (best for N = 7, 19, …; 2; 3, 12, … fibers).
const LATTICE_CENTRES: [[f64; 2]; 3] = [[0.0, 0.0], [0.5, 0.0], [0.5, 0.288_675_134_594_812_9]];

/// Hexagonal packing of discs with radii `radii` (one per fiber, in the order of the sites from
/// the centre outwards) in `section`. The lattice spacing d is the largest with every disc in
/// the section; it must be at least rᵢ + rⱼ for every pair of lattice neighbours. Of the three
/// lattice centrings the one with the most room (largest d over the spacing needed) is used.
pub fn hexagonal(radii: &[f64], section: Section) -> Result<Vec<[f64; 2]>, PackingError> {
    let lattices: Vec<(Vec<Site>, f64)> = LATTICE_CENTRES
        .iter()
        .map(|centre| {
            let sites = lattice_sites(radii.len(), section.b / section.a, *centre);
            let needed = neighbour_spacing(&sites, radii);
            (sites, needed)
        })
        .collect();
    let room = |d: f64, needed: f64| {
        if needed > 0.0 {
            d / needed
        } else {
            f64::INFINITY
        }
    };
    let best = lattices
        .iter()
        .filter_map(|(sites, needed)| {
            fitting_spacing(sites, radii, section).map(|d| (room(d, *needed), d, sites))
        })
        .max_by(|x, y| x.0.total_cmp(&y.0));
    if let Some((room, d, sites)) = best {
        if room >= 1.0 - 1e-12 {
            return Ok(sites.iter().map(|s| [d * s.x, d * s.y]).collect());
        }
    }
    let max_packing_fraction = lattices
        .iter()
        .map(|(sites, needed)| largest_fraction(sites, *needed, radii, section))
        .fold(0.0, f64::max);
    Err(PackingError::Hexagonal {
        max_packing_fraction,
    })
}

/// The largest packing fraction at which the lattice fits a section of this shape: grow the
/// section (lower the fraction, which scales as 1/area) until the lattice fits, then bisect.
fn largest_fraction(sites: &[Site], needed: f64, radii: &[f64], section: Section) -> f64 {
    let scaled = |scale: f64| Section {
        a: section.a * scale,
        b: section.b * scale,
    };
    let fits =
        |scale: f64| fitting_spacing(sites, radii, scaled(scale)).is_some_and(|d| d >= needed);
    let mut larger = 2.0;
    while !fits(larger) {
        larger *= 2.0;
    }
    let scale = bisect(larger, 1.0, 60, fits);
    let fiber_area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    fiber_area / scaled(scale).area()
}

/// A site of the unit triangular lattice: position and lattice indices (i, j), x = i + j/2,
/// y = j √3/2.
struct Site {
    x: f64,
    y: f64,
    index: (i64, i64),
}

/// The `n` lattice sites with the smallest elliptical norm x² + (y/aspect)² about `centre`
/// (positions relative to it), ties by angle.
fn lattice_sites(n: usize, aspect: f64, centre: [f64; 2]) -> Vec<Site> {
    let h = 3f64.sqrt() / 2.0;
    // The n-th site lies near the ellipse of area n·h (one site per h of area).
    let mut reach = (n as f64 * h / (std::f64::consts::PI * aspect)).sqrt() + 2.0;
    loop {
        let (rx, ry) = (reach, reach * aspect);
        let jmax = (ry / h).ceil() as i64 + 1;
        let mut sites = Vec::new();
        for j in -jmax..=jmax {
            let imax = (rx + jmax as f64).ceil() as i64 + 1;
            for i in -imax..=imax {
                let (x, y) = (
                    i as f64 + 0.5 * j as f64 - centre[0],
                    h * j as f64 - centre[1],
                );
                if (x / rx).powi(2) + (y / ry).powi(2) <= 1.0 {
                    sites.push(Site {
                        x,
                        y,
                        index: (i, j),
                    });
                }
            }
        }
        if sites.len() >= n {
            let norm = |s: &Site| {
                let q = s.x * s.x + (s.y / aspect).powi(2);
                (q * 1e9).round()
            };
            sites.sort_by(|s, t| {
                norm(s)
                    .total_cmp(&norm(t))
                    .then(s.y.atan2(s.x).total_cmp(&t.y.atan2(t.x)))
            });
            sites.truncate(n);
            return sites;
        }
        reach *= 1.5;
    }
}

/// The largest lattice spacing d with every disc (centre d·site, radius rᵢ) inside the section,
/// or `None` if a disc does not fit even at the centre. Each disc's admissible spacings form an
/// interval [0, dᵢ] (the clearance is concave along a ray), so bisection finds the intersection.
fn fitting_spacing(sites: &[Site], radii: &[f64], section: Section) -> Option<f64> {
    let fits = |d: f64| {
        sites
            .iter()
            .zip(radii)
            .all(|(s, &r)| section.holds_disc([d * s.x, d * s.y], r))
    };
    if !fits(0.0) {
        return None;
    }
    if sites.len() == 1 {
        return Some(0.0); // one disc: any spacing; 0 puts it at the centre
    }
    // At 2 max(a, b) every site but the centre (|site| ≥ 1/2 … 1) is outside or on the edge.
    Some(bisect(0.0, 2.0 * section.a.max(section.b), 60, fits))
}

/// Bisection between `pass`, where `passes` holds, and `fail`, where it does not (either order):
/// the passing end after `iterations` halvings.
pub fn bisect(
    mut pass: f64,
    mut fail: f64,
    iterations: usize,
    passes: impl Fn(f64) -> bool,
) -> f64 {
    for _ in 0..iterations {
        let mid = 0.5 * (pass + fail);
        if passes(mid) {
            pass = mid;
        } else {
            fail = mid;
        }
    }
    pass
}

/// The spacing that keeps lattice neighbours apart: max (rᵢ + rⱼ) over neighbouring sites.
fn neighbour_spacing(sites: &[Site], radii: &[f64]) -> f64 {
    let by_index: HashMap<(i64, i64), usize> = sites
        .iter()
        .enumerate()
        .map(|(k, s)| (s.index, k))
        .collect();
    let mut needed: f64 = 0.0;
    for (k, s) in sites.iter().enumerate() {
        let (i, j) = s.index;
        for n in [(i + 1, j), (i, j + 1), (i - 1, j + 1)] {
            if let Some(&m) = by_index.get(&n) {
                needed = needed.max(radii[k] + radii[m]);
            }
        }
    }
    needed
}

/// Random starts tried before the random packing gives up.
pub const RANDOM_TRIES: usize = 5;
/// Overlap-removal sweeps per random start.
const RANDOM_SWEEPS: usize = 2000;
/// Constraints are enforced with contact distances grown by this factor, and a sweep whose
/// largest relative correction is below `CONVERGED` ends the relaxation: the final packing keeps
/// a positive gap (about 1e-4 of the contact distance), checked exactly before it is returned.
const INFLATION: f64 = 1.0 + 1e-4;
const CONVERGED: f64 = 1e-5;
/// Each push moves a pair past contact by this factor of the overlap (successive
/// over-relaxation): 1.8 needs 5–20× fewer sweeps than 1 near jamming.
const OVERRELAXATION: f64 = 1.8;

/// The contact distance of two discs in the section of a yarn with twist rate τ (rad/m):
/// (rᵢ + rⱼ) √(1 + τ² ρ²), ρ = min(ρᵢ, ρⱼ) the smaller distance from the yarn axis.
///
/// Two helices with the same twist whose section centres are D apart come no closer in 3-D
/// than D / √(1 + τ² ρ²) (the distance of one helix from the other's tangent line), so this
/// in-section distance keeps twisted fibers apart. For τ = 0 it is rᵢ + rⱼ.
pub fn twisted_contact_distance(ri: f64, rj: f64, ci: &[f64; 2], cj: &[f64; 2], twist: f64) -> f64 {
    let rho = ci[0].hypot(ci[1]).min(cj[0].hypot(cj[1]));
    (ri + rj) * (1.0 + (twist * rho).powi(2)).sqrt()
}

/// Random packing of discs with radii `radii` in `section` for a yarn of twist rate `twist`
/// (rad/m): pairs are kept [`twisted_contact_distance`] apart.
///
/// Start: centres uniform in the section. Each sweep pushes every too-close pair apart
/// symmetrically (over-relaxed, [`OVERRELAXATION`]) and moves every disc that pokes out of the section
/// back inside, touching the boundary; the packing is done when a sweep's largest correction is
/// below `CONVERGED` and an exact check of every constraint passes. A start that does not converge in `RANDOM_SWEEPS` sweeps is redrawn, up to
/// [`RANDOM_TRIES`] times.
pub fn random<R: Rng>(
    radii: &[f64],
    section: Section,
    twist: f64,
    rng: &mut R,
) -> Result<Vec<[f64; 2]>, PackingError> {
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    // No centre gets farther from the axis than the section's half-width plus a radius.
    let rho_max = section.a.max(section.b) + r_max;
    let cutoff = 2.0 * r_max * (1.0 + (twist * rho_max).powi(2)).sqrt() * INFLATION;
    for _ in 0..RANDOM_TRIES {
        let mut centres: Vec<[f64; 2]> = radii.iter().map(|_| uniform_in(section, rng)).collect();
        for _ in 0..RANDOM_SWEEPS {
            let mut worst: f64 = 0.0;
            for (i, j) in close_pairs(&centres, cutoff) {
                let (ci, cj) = (centres[i], centres[j]);
                let target =
                    twisted_contact_distance(radii[i], radii[j], &ci, &cj, twist) * INFLATION;
                let d = distance(&ci, &cj);
                if d < target {
                    worst = worst.max((target - d) / target);
                    let dir = if d > 0.0 {
                        [(cj[0] - ci[0]) / d, (cj[1] - ci[1]) / d]
                    } else {
                        [1.0, 0.0]
                    };
                    let push = 0.5 * OVERRELAXATION * (target - d);
                    centres[i] = [ci[0] - push * dir[0], ci[1] - push * dir[1]];
                    centres[j] = [cj[0] + push * dir[0], cj[1] + push * dir[1]];
                }
            }
            for (c, &r) in centres.iter_mut().zip(radii) {
                let target = r * INFLATION;
                if section.holds_deep_inside(*c, target) {
                    continue;
                }
                let (q, clearance) = section.nearest_boundary_point(*c);
                if clearance < target {
                    worst = worst.max((target - clearance) / target);
                    let n = section.normal(q);
                    *c = [q[0] - target * n[0], q[1] - target * n[1]];
                }
            }
            if worst < CONVERGED && is_packed(&centres, radii, section, twist, cutoff) {
                return Ok(centres);
            }
        }
    }
    Err(PackingError::Random {
        tries: RANDOM_TRIES,
    })
}

/// Every disc inside the section and every pair at least its contact distance apart (exact).
fn is_packed(
    centres: &[[f64; 2]],
    radii: &[f64],
    section: Section,
    twist: f64,
    cutoff: f64,
) -> bool {
    centres
        .iter()
        .zip(radii)
        .all(|(c, &r)| section.holds_disc(*c, r))
        && close_pairs(centres, cutoff).into_iter().all(|(i, j)| {
            let (ci, cj) = (&centres[i], &centres[j]);
            distance(ci, cj) >= twisted_contact_distance(radii[i], radii[j], ci, cj, twist)
        })
}

/// A point uniform in the section (rejection from the bounding box).
fn uniform_in<R: Rng>(section: Section, rng: &mut R) -> [f64; 2] {
    loop {
        let p = [
            section.a * rng.gen_range(-1.0..1.0),
            section.b * rng.gen_range(-1.0..1.0),
        ];
        if (p[0] / section.a).powi(2) + (p[1] / section.b).powi(2) <= 1.0 {
            return p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn ellipse_clearance_matches_circle_and_brute_force() {
        let circle = Section { a: 2.0, b: 2.0 };
        assert!((circle.clearance([0.5, 0.7]) - (2.0 - 0.5f64.hypot(0.7))).abs() < 1e-12);
        assert!((circle.clearance([3.0, 0.0]) + 1.0).abs() < 1e-12);
        let e = Section { a: 1.0, b: 3.0 };
        for p in [
            [0.3, 0.2],
            [0.0, 0.0],
            [0.9, 0.1],
            [1.5, -2.5],
            [-0.2, 2.9],
            [0.5, 0.0],
        ] {
            // Brute force over a fine parametrisation of the boundary.
            let brute = (0..200_000)
                .map(|k| {
                    let t = k as f64 / 200_000.0 * std::f64::consts::TAU;
                    distance(&p, &[e.a * t.cos(), e.b * t.sin()])
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                (e.clearance(p).abs() - brute).abs() < 1e-8,
                "{p:?}: {} vs {brute}",
                e.clearance(p)
            );
        }
        assert!(e.clearance([0.3, 0.2]) > 0.0 && e.clearance([1.5, -2.5]) < 0.0);
        // The quick inside test never accepts a disc the exact clearance rejects.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20_000 {
            let p = [rng.gen_range(-1.2..1.2), rng.gen_range(-3.5..3.5)];
            let r = rng.gen_range(0.0..1.0);
            assert_eq!(e.holds_disc(p, r), e.clearance(p) >= r, "{p:?}, r = {r}");
        }
    }

    #[test]
    fn hexagonal_shells_fill_a_circle_at_contact_when_full() {
        // 7 fibers at the largest fraction 7/9: ring at 2r, section radius 3r.
        let r = 1.0;
        let radii = vec![r; 7];
        let s = Section::with_area(7.0 * std::f64::consts::PI / (7.0 / 9.0), 1.0);
        let c = hexagonal(&radii, s).unwrap();
        for p in &c[1..] {
            assert!((p[0].hypot(p[1]) - 2.0).abs() < 1e-9);
        }
        // Largest fractions: 7 about a site (7/9), 3 about a triangle (3/(1 + 2/√3)²), 2 about
        // a bond (1/2), 1 (1).
        for (n, limit) in [
            (7, 7.0 / 9.0),
            (3, 3.0 / (1.0 + 2.0 / 3f64.sqrt()).powi(2)),
            (2, 0.5),
            (1, 1.0),
        ] {
            let radii = vec![r; n];
            let area = n as f64 * std::f64::consts::PI;
            let s = Section::with_area(area / (limit * (1.0 - 1e-9)), 1.0);
            let c = hexagonal(&radii, s).unwrap();
            assert!(c
                .iter()
                .all(|p| p[0].is_finite() && s.clearance(*p) >= r * (1.0 - 1e-9)));
            if n < 2 {
                continue;
            }
            match hexagonal(&radii, Section::with_area(area / (limit * 1.01), 1.0)) {
                Err(PackingError::Hexagonal {
                    max_packing_fraction,
                }) => assert!((max_packing_fraction - limit).abs() < 1e-9, "{n}"),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn random_packing_has_no_overlap_and_stays_inside() {
        let radii: Vec<f64> = (0..60)
            .map(|k| if k % 3 == 0 { 1.5 } else { 1.0 })
            .collect();
        let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let s = Section::with_area(area / 0.6, 0.5);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let c = random(&radii, s, 0.0, &mut rng).unwrap();
        for (p, r) in c.iter().zip(&radii) {
            assert!(s.clearance(*p) >= *r);
        }
        for i in 0..c.len() {
            for j in i + 1..c.len() {
                assert!(distance(&c[i], &c[j]) >= radii[i] + radii[j]);
            }
        }
    }
}
