//! All-angle line-integral contact between two beam segments (penalty method).
//!
//! Segment a runs from `xa0` to `xa1` (radius `ra`), segment b from `xb0` to `xb1` (radius `rb`).
//! Along a, at parameter s ∈ [0, 1], the closest point on the *line* of b has parameter
//! t(s) = (x_a(s) − xb0)·e_b / |e_b|², and the gap is g(s) = |x_a(s) − x_b(t(s))| − (ra + rb).
//!
//! **Penalty law** (traction per unit length, N/m), quadratically regularised over a gap ḡ so that
//! p and dp/dg are continuous (Meier, Popp & Wall 2016):
//! ```text
//! p(g) = k_n (ḡ/2 − g)            g < 0
//! p(g) = k_n (ḡ − g)² / (2 ḡ)      0 ≤ g < ḡ
//! p(g) = 0                         g ≥ ḡ
//! ```
//! with energy density ψ(g) = ∫_g^∞ p dγ (J/m). ḡ = 0 gives the plain law p = k_n ⟨−g⟩.
//!
//! **Energy of a pair**, symmetric in a and b (integrate along each segment, project onto the
//! other, average):
//! ```text
//! Π = ½ ∫_a ψ(g_ab(s)) w_b(t(s)) dℓ_a + ½ ∫_b ψ(g_ba(t)) w_a(s(t)) dℓ_b
//! ```
//! dℓ is current arc length. `w_b` is a partition-of-unity weight over the segments of fiber b:
//! w_b(t) = S(t L_b) − S((t − 1) L_b), S a C²-smooth step from 0 to 1 over [−δ, δ] (δ = half the
//! radius sum). For collinear neighbouring segments the weights sum to exactly 1, so a contact at
//! a shared node is counted once, and moving the contact across the node is smooth; the
//! projection onto the *line* of b (not the clamped segment) keeps the gap smooth.
//!
//! **All-angle quadrature.** The integrand vanishes outside the interval where g < ḡ (a
//! quadratic inequality in s, solved analytically) and w_b > 0 (linear in s). Gauss–Legendre
//! points are placed on that active interval only, split further where the law changes branch
//! (g = 0) and where the blending ramps begin and end. A crossing contact (short active zone)
//! thus gets the same resolution as a parallel line contact (active zone = whole segment), and
//! the total force changes smoothly from the point-like crossing limit (∝ 1/sin θ) to the line
//! load p(g) L.
//!
//! The force is −∂Π/∂X and the tangent ∂²Π/∂X² with respect to the 12 node coordinates
//! X = (xa0, xa1, xb0, xb1), exact (including the motion of the quadrature interval, its break
//! points and the blending weights); the tangent is the derivative of the force actually
//! returned. **Closed form** ([`pair_contact`], [`GramChain`]): a side's energy depends on its
//! nodes only through the six Gram invariants of r = x0 − y0, e_x, e_y, so it is differentiated
//! over those 6 scalars and mapped to the nodes by the hand-written chain rule in plain f64: the
//! break points are found in plain values and only the kept ones are differentiated
//! ([`Break`], second-order [`crate::math::ad::Dual`] over the 6 invariants), each Gauss point
//! by hand over its piece's variables ([`side_energy`]). Every value (energy, gap, weights) follows the operations of the
//! 12-coordinate AD evaluation, which is kept as the test oracle (`oracle`, tests only).

use crate::math::ad::{constant_nodes, Dual, Real};
use crate::math::quadrature::gauss_rule;
use crate::math::vector::{dot, lerp, scale, sub, values, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The `[contact]` table of a case file. All quantities SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSettings {
    /// k_n: penalty stiffness per unit length of contact, N/m² (traction N/m per m of overlap).
    pub penalty_stiffness: f64,
    /// ḡ: regularisation gap, m. The law is quadratic for 0 ≤ g < ḡ; 0 = plain linear penalty.
    pub regularisation_gap: f64,
    /// μ_s: static Coulomb coefficient (onset of slip from stick), dimensionless.
    pub mu_static: f64,
    /// μ_k: kinetic Coulomb coefficient (during slip), dimensionless, ≤ μ_s.
    pub mu_kinetic: f64,
    /// k_t: tangential stick stiffness per unit length, N/m² (traction N/m per m of elastic slip).
    pub stick_stiffness: f64,
    /// Gauss points per piece of the active contact interval (1..=32).
    pub gauss_points: usize,
    /// Segments of the same fiber this many positions apart or closer are never in contact
    /// (1 = only the neighbours that share a node).
    pub excluded_neighbours: usize,
    /// Broad-phase margin, m: pairs whose capsules are closer than this are candidates.
    pub search_margin: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            penalty_stiffness: 1.0e9,
            regularisation_gap: 1.0e-7,
            mu_static: 0.2,
            mu_kinetic: 0.2,
            stick_stiffness: 1.0e9,
            gauss_points: 6,
            excluded_neighbours: 1,
            search_margin: 1.0e-6,
        }
    }
}

/// A contact setting that is out of range: the key and how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSettingsError {
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for ContactSettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "contact.{}: {}", self.field, self.message)
    }
}

impl std::error::Error for ContactSettingsError {}

impl ContactSettings {
    /// Checks every key; the error names the key and the accepted range.
    pub fn validate(&self) -> Result<(), ContactSettingsError> {
        let err = |field, message: &str| {
            Err(ContactSettingsError {
                field,
                message: message.to_string(),
            })
        };
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(self.penalty_stiffness.is_finite() && self.penalty_stiffness > 0.0) {
            return err("penalty_stiffness", "must be a positive number (N/m^2)");
        }
        if !finite_nonneg(self.regularisation_gap) {
            return err("regularisation_gap", "must be >= 0 (m)");
        }
        if !finite_nonneg(self.mu_static) {
            return err("mu_static", "must be >= 0");
        }
        if !finite_nonneg(self.mu_kinetic) || self.mu_kinetic > self.mu_static {
            return err("mu_kinetic", "must be >= 0 and <= mu_static");
        }
        if !finite_nonneg(self.stick_stiffness) {
            return err("stick_stiffness", "must be >= 0 (N/m^2)");
        }
        if self.mu_static > 0.0 && self.stick_stiffness == 0.0 {
            return err(
                "stick_stiffness",
                "must be > 0 when friction (mu_static) is on",
            );
        }
        if !(1..=32).contains(&self.gauss_points) {
            return err("gauss_points", "must be between 1 and 32");
        }
        if !finite_nonneg(self.search_margin) {
            return err("search_margin", "must be >= 0 (m)");
        }
        Ok(())
    }

    /// The normal penalty law of these settings.
    pub fn law(&self) -> PenaltyLaw {
        PenaltyLaw {
            stiffness: self.penalty_stiffness,
            regularisation_gap: self.regularisation_gap,
        }
    }
}

/// The regularised penalty law p(g) (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenaltyLaw {
    /// k_n, N/m².
    pub stiffness: f64,
    /// ḡ, m.
    pub regularisation_gap: f64,
}

impl PenaltyLaw {
    /// Traction per unit length p(g) (N/m) and its slope dp/dg and second derivative.
    pub fn traction(&self, g: f64) -> (f64, f64, f64) {
        let (k, gb) = (self.stiffness, self.regularisation_gap);
        if g >= gb {
            (0.0, 0.0, 0.0)
        } else if g >= 0.0 {
            (
                k * (gb - g).powi(2) / (2.0 * gb),
                -k * (gb - g) / gb,
                k / gb,
            )
        } else {
            (k * (0.5 * gb - g), -k, 0.0)
        }
    }

    /// Energy per unit length ψ(g) = ∫_g^∞ p dγ (J/m).
    pub fn energy(&self, g: f64) -> f64 {
        let (k, gb) = (self.stiffness, self.regularisation_gap);
        if g >= gb {
            0.0
        } else if g >= 0.0 {
            k * (gb - g).powi(3) / (6.0 * gb)
        } else {
            k * gb * gb / 6.0 - 0.5 * k * gb * g + 0.5 * k * g * g
        }
    }

    /// ψ(g) for any [`Real`] gap (ψ' = −p, ψ'' = −p').
    pub fn energy_of<T: Real>(&self, g: T) -> T {
        let (p, dp, _) = self.traction(g.val());
        g.apply(self.energy(g.val()), -p, -dp)
    }

    /// p(g) for any [`Real`] gap.
    pub fn traction_of<T: Real>(&self, g: T) -> T {
        let (p, dp, d2p) = self.traction(g.val());
        g.apply(p, dp, d2p)
    }
}

/// Which segment a quadrature point integrates along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// Along a, projected onto b.
    AOnB,
    /// Along b, projected onto a.
    BOnA,
}

/// One quadrature point of a pair contact, in any [`Real`] scalar.
#[derive(Debug, Clone, Copy)]
pub struct QuadraturePoint<T> {
    pub side: Side,
    /// Parameter along segment a, in [0, 1] for `AOnB`; slightly beyond for `BOnA` (blend zone).
    pub s_a: T,
    /// Parameter along segment b.
    pub s_b: T,
    /// g, m.
    pub gap: T,
    /// Unit normal pointing from b towards a.
    pub normal: Vec3<T>,
    /// Quadrature weight, m (arc length × blend × ½ for the two-sided average).
    pub weight: T,
    /// p(g), N/m.
    pub traction: T,
    /// ψ(g), J/m.
    pub energy_density: T,
}

/// A quadrature point as plain numbers, for friction, output and plots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    pub side: Side,
    pub s_a: f64,
    pub s_b: f64,
    /// Point on the axis of a.
    pub on_a: [f64; 3],
    /// Point on the axis of b.
    pub on_b: [f64; 3],
    pub gap: f64,
    pub normal: [f64; 3],
    pub weight: f64,
    pub traction: f64,
}

/// Half-width δ of the partition-of-unity ramp at segment ends, m.
pub fn blend_half_width(radius_sum: f64) -> f64 {
    0.5 * radius_sum
}

/// C²-smooth step S(u) from 0 (u ≤ −δ) to 1 (u ≥ δ), quintic smoothstep of x = (u + δ) / 2δ:
/// S = x³(6x² − 15x + 10), with S′(u) and S″(u).
fn smooth_step_derivatives(u: f64, delta: f64) -> (f64, f64, f64) {
    let x = (u + delta) / (2.0 * delta);
    if x <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if x >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let c = 1.0 / (2.0 * delta);
    let f = x * x * x * (x * (6.0 * x - 15.0) + 10.0);
    let df = 30.0 * x * x * (x - 1.0) * (x - 1.0) * c;
    let d2f = 60.0 * x * (x - 1.0) * (2.0 * x - 1.0) * c * c;
    (f, df, d2f)
}

/// [`smooth_step_derivatives`] for any [`Real`] argument.
fn smooth_step<T: Real>(u: T, delta: f64) -> T {
    let (f, df, d2f) = smooth_step_derivatives(u.val(), delta);
    if df == 0.0 && d2f == 0.0 {
        return T::cst(f);
    }
    u.apply(f, df, d2f)
}

/// Partition-of-unity weight of a segment of length `len` at the point with line parameter `t`.
fn blend_weight<T: Real>(t: T, len: T, delta: f64) -> T {
    let u = t * len;
    smooth_step(u, delta) - smooth_step(u - len, delta)
}

/// Roots of A s² + B s + C (stable form), sorted by value; `None` if there is no real pair.
fn quadratic_roots<T: Real>(a: T, b: T, c: T) -> Option<(T, T)> {
    if a.val() == 0.0 {
        if b.val() == 0.0 {
            return None;
        }
        let r = -c / b;
        return Some((r, r));
    }
    let disc = b * b - a * c * 4.0;
    if disc.val() <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = if b.val() >= 0.0 {
        -(b + sq) * 0.5
    } else {
        (sq - b) * 0.5
    };
    let (r1, r2) = (q / a, c / q);
    Some(if r1.val() <= r2.val() {
        (r1, r2)
    } else {
        (r2, r1)
    })
}

/// What a quadrature evaluation must provide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Gap, weight and energy density only (normal and traction left zero): the energy path.
    Energy,
    /// Everything, including the normal and the traction.
    All,
}

/// The line that a quadrature side projects onto: the axis `y0 → y1` of the other segment (or of
/// a rigid cylinder), with partition-of-unity blending at its ends if `blended`, else infinite.
pub(crate) struct Axis<T> {
    pub y0: Vec3<T>,
    pub y1: Vec3<T>,
    pub blended: bool,
}

/// The scalars that one quadrature side needs, in any [`Real`] scalar: lengths `lx` = |e_x|,
/// `ly` = |e_y|, the projection t(s) = t0 + t1 s onto the line of y, and the squared axis distance
/// |d(s)|² = qa s² + qb s + qc (d(s) = d0 + d1 s, d0 = r − t0 e_y, d1 = e_x − t1 e_y,
/// r = x0 − y0, e_x = x1 − x0, e_y = y1 − y0).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SideGeometry<T> {
    pub lx: T,
    pub ly: T,
    pub t0: T,
    pub t1: T,
    pub qa: T,
    pub qb: T,
    pub qc: T,
}

/// [`SideGeometry`] of segment `x0 → x1` against the line `y0 → y1`, with d0 and d1; `None` for a
/// degenerate (zero-length) segment.
pub(crate) fn side_geometry<T: Real>(
    x0: Vec3<T>,
    x1: Vec3<T>,
    y0: Vec3<T>,
    y1: Vec3<T>,
) -> Option<(SideGeometry<T>, Vec3<T>, Vec3<T>)> {
    let ex = sub(x1, x0);
    let ey = sub(y1, y0);
    let ly2 = dot(ey, ey);
    if ly2.val() <= 0.0 || dot(ex, ex).val() <= 0.0 {
        return None;
    }
    let (lx, ly) = (dot(ex, ex).sqrt(), ly2.sqrt());
    let rel = sub(x0, y0);
    let t0 = dot(rel, ey) / ly2;
    let t1 = dot(ex, ey) / ly2;
    let d0 = sub(rel, scale(ey, t0));
    let d1 = sub(ex, scale(ey, t1));
    let (qa, qb, qc) = (dot(d1, d1), dot(d0, d1) * 2.0, dot(d0, d0));
    let geometry = SideGeometry {
        lx,
        ly,
        t0,
        t1,
        qa,
        qb,
        qc,
    };
    Some((geometry, d0, d1))
}

/// One Gauss point of a side: parameter s along the integration segment, t on the other line,
/// axis distance, gap and quadrature weight (arc length × blend × share × Gauss weight).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GaussPoint<T> {
    pub s: T,
    pub t: T,
    pub dist: T,
    pub gap: T,
    pub weight: T,
}

/// Where a break point of a side's quadrature comes from (its formula in the side geometry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Break {
    /// A fixed parameter (the segment ends 0 and 1).
    Fixed(f64),
    /// Root `k` (0 lower, 1 upper) of |d(s)|² = (R + ḡ)²: the ends of the law's reach.
    Reach(usize),
    /// Root `k` of |d(s)|² = R²: the law's branch change at g = 0.
    Touch(usize),
    /// The parameter where the projection reaches t = t_b: s = (t_b − t0) / t1 (blend ramps).
    Ramp(f64),
}

impl Break {
    /// The break point's parameter s in any [`Real`] scalar (differentiated through the
    /// geometry); the roots of A s² + B s + C by [`quadratic_roots`].
    fn at<T: Real>(self, g: &SideGeometry<T>, radius_sum: f64, law: &PenaltyLaw) -> T {
        let root = |c: f64, k: usize| {
            let (r1, r2) = quadratic_roots(g.qa, g.qb, g.qc - c * c)
                .expect("a root that existed in plain values");
            if k == 0 {
                r1
            } else {
                r2
            }
        };
        match self {
            Break::Fixed(v) => T::cst(v),
            Break::Reach(k) => root(radius_sum + law.regularisation_gap, k),
            Break::Touch(k) => root(radius_sum, k),
            Break::Ramp(tb) => (-g.t0 + tb) / g.t1,
        }
    }
}

/// The pieces of one side's quadrature (module doc: active interval, break points, blending):
/// `m` ordered break points, the ends of `m − 1` pieces, each with its value and its formula;
/// `None` if the side has no active interval. `blended` says whether the other line has
/// partition-of-unity ramps at its ends (a segment) or is infinite.
#[allow(clippy::type_complexity)]
pub(crate) fn side_breaks<T: Real>(
    geometry: &SideGeometry<T>,
    blended: bool,
    radius_sum: f64,
    law: &PenaltyLaw,
) -> Option<([(T, Break); 8], usize)> {
    let SideGeometry {
        ly,
        t0,
        t1,
        qa,
        qb,
        qc,
        ..
    } = *geometry;
    let reach = radius_sum + law.regularisation_gap;
    let delta = blend_half_width(radius_sum);
    let later = |a: (T, Break), b: (T, Break)| if b.0.val() > a.0.val() { b } else { a };
    let earlier = |a: (T, Break), b: (T, Break)| if b.0.val() < a.0.val() { b } else { a };

    // Active interval: |d(s)| < reach and the blend weight of y is nonzero.
    let mut lo = (T::cst(0.0), Break::Fixed(0.0));
    let mut hi = (T::cst(1.0), Break::Fixed(1.0));
    let c_reach = qc - reach * reach;
    if qa.val() == 0.0 && qb.val() == 0.0 {
        if c_reach.val() >= 0.0 {
            return None;
        }
    } else {
        let (r1, r2) = quadratic_roots(qa, qb, c_reach)?;
        lo = later(lo, (r1, Break::Reach(0)));
        hi = earlier(hi, (r2, Break::Reach(1)));
    }
    let dt = delta / ly.val();
    if blended {
        // The blend weight of the other segment is nonzero for t ∈ (−δ/L, 1 + δ/L).
        if t1.val() == 0.0 {
            if t0.val() <= -dt || t0.val() >= 1.0 + dt {
                return None;
            }
        } else {
            let b1 = ((-t0 - dt) / t1, Break::Ramp(-dt));
            let b2 = ((-t0 + (1.0 + dt)) / t1, Break::Ramp(1.0 + dt));
            let (b1, b2) = if b1.0.val() <= b2.0.val() {
                (b1, b2)
            } else {
                (b2, b1)
            };
            lo = later(lo, b1);
            hi = earlier(hi, b2);
        }
    }
    if hi.0.val() <= lo.0.val() {
        return None;
    }

    // Break points inside the interval: law branch change g = 0 and the blend ramp ends. A break
    // point is only used where it is well conditioned (two distinct roots; a ramp crossed within
    // fewer than 50 segment lengths) -- otherwise the integrand is smooth there anyway, and the
    // break point's ill-conditioned derivative would only add round-off. At most 8 points, kept
    // on the stack: in order of creation, then stably sorted by value and deduplicated (the
    // first of equal values is kept).
    let mut breaks = [lo; 8];
    let mut n = 1;
    let mut push = |b: (T, Break)| {
        if b.0.val() >= lo.0.val() && b.0.val() <= hi.0.val() {
            breaks[n] = b;
            n += 1;
        }
    };
    if let Some((r1, r2)) = quadratic_roots(qa, qb, qc - radius_sum * radius_sum) {
        if r2.val() - r1.val() > 1e-6 {
            push((r1, Break::Touch(0)));
            push((r2, Break::Touch(1)));
        }
    }
    if blended && t1.val().abs() > dt / 50.0 {
        for tb in [-dt, dt, 1.0 - dt, 1.0 + dt] {
            push(((-t0 + tb) / t1, Break::Ramp(tb)));
        }
    }
    push(hi);
    for i in 1..n {
        let mut j = i;
        while j > 0 && breaks[j - 1].0.val().total_cmp(&breaks[j].0.val()).is_gt() {
            breaks.swap(j - 1, j);
            j -= 1;
        }
    }
    let mut m = 1;
    for i in 1..n {
        if breaks[i].0.val() != breaks[m - 1].0.val() {
            breaks[m] = breaks[i];
            m += 1;
        }
    }
    Some((breaks, m))
}

/// Squared-distance floor: a tiny floor on |d| keeps the normal defined if the two axes intersect.
fn distance_floor(radius_sum: f64) -> f64 {
    (1e-9 * radius_sum).powi(2)
}

/// The Gauss points of one side (pieces from [`side_breaks`]), handed to `visit` in order;
/// `share` is the weight factor of this side (½ for the two-sided pair average, 1 for a rigid
/// obstacle), `blended` whether the other line has partition-of-unity ramps at its ends.
#[allow(clippy::too_many_arguments)]
pub(crate) fn side_quadrature<T: Real>(
    geometry: &SideGeometry<T>,
    blended: bool,
    radius_sum: f64,
    share: f64,
    law: &PenaltyLaw,
    rule: &[(f64, f64)],
    mut visit: impl FnMut(&GaussPoint<T>),
) {
    let Some((breaks, m)) = side_breaks(geometry, blended, radius_sum, law) else {
        return;
    };
    let breaks = breaks.map(|b| b.0);
    let SideGeometry {
        lx,
        ly,
        t0,
        t1,
        qa,
        qb,
        qc,
    } = *geometry;
    let delta = blend_half_width(radius_sum);
    let floor = distance_floor(radius_sum);
    for piece in breaks[..m].windows(2) {
        let span = piece[1] - piece[0];
        let length = lx * span;
        for &(xi, omega) in rule {
            let s = piece[0] + span * xi;
            let t = t0 + t1 * s;
            // |d(s)|² = qa s² + qb s + qc (cheaper than forming d when only the energy is needed).
            let dist = ((qa * s + qb) * s + qc + floor).sqrt();
            let gap = dist - radius_sum;
            let blend = if blended {
                blend_weight(t, ly, delta)
            } else {
                T::cst(1.0)
            };
            let weight = length * blend * (share * omega);
            visit(&GaussPoint {
                s,
                t,
                dist,
                gap,
                weight,
            });
        }
    }
}

/// Variables of one piece's integrand in [`side_energy`]: z = (lx, ly, t0, t1, qa, qb, qc, b0, b1).
const PIECE_VARS: usize = 9;

/// Energy of one blended side over the pieces between the break points `found` (from
/// [`side_breaks`] in plain values), E = share Σ_pieces Σ_q ω_q lx (b1 − b0) B(t_q) ψ(g_q), with its
/// gradient and (for M = 6) Hessian over the six invariants of `geometry`, and the number of
/// Gauss points; each term's value is also added to `total` (in the order of [`side_quadrature`],
/// whose `law.energy_of(gap) * weight` it reproduces bit for bit).
///
/// Hand-derived per Gauss point over the 9 piece variables z = (lx, ly, t0, t1, qa, qb, qc, b0,
/// b1), with s = b0 + (b1 − b0) ξ, t = t0 + t1 s, u = ly t, v = u − ly, D = qa s² + qb s + qc:
/// ```text
/// T = K B Ψ,   K = share ω lx (b1 − b0),   B = S(u) − S(v),   Ψ = ψ(√D − R)
/// Ψ_D = −p / (2√D),   Ψ_DD = −p′ / (4D) + p / (4D√D)
/// ∇T = BΨ ∇K + KΨ (S′(u) ∇u − S′(v) ∇v) + KB Ψ_D ∇D
/// ∇²T = Σ_ab M_ab ∇w_a ∇w_bᵀ + BΨ ∇²K + KΨ (S′(u) − S′(v)) ∇²u + KB Ψ_D ∇²D,
///       w = (K, u, v, D),  M = [[0, ΨS′u, −ΨS′v, BΨ_D], [·, KΨS″u, 0, KS′uΨ_D],
///                              [·, ·, −KΨS″v, −KS′vΨ_D], [·, ·, ·, KBΨ_DD]]
/// ```
/// (∇²v = ∇²u; ∇²K, ∇²u, ∇²D have the few bilinear entries written out below). Each piece's
/// sums over z are then mapped to the invariants by the chain rule through z's own derivatives
/// (the piece ends b0, b1 are the break points of [`side_breaks`], found in plain values and
/// differentiated through their formula).
#[allow(clippy::needless_range_loop)] // (variable, invariant) index arithmetic
fn side_energy<const M: usize>(
    found: &[(Plain, Break)],
    geometry: &SideGeometry<Dual<6, M>>,
    radius_sum: f64,
    share: f64,
    law: &PenaltyLaw,
    rule: &[(f64, f64)],
    total: &mut f64,
) -> (Dual<6, M>, usize) {
    let mut energy = Dual::<6, M>::cst(0.0);
    let g = geometry;
    let (lx, ly, t0, t1, qa, qb, qc) = (g.lx.v, g.ly.v, g.t0.v, g.t1.v, g.qa.v, g.qb.v, g.qc.v);
    let delta = blend_half_width(radius_sum);
    let floor = distance_floor(radius_sum);
    let second = M > 0;
    let mut count = 0;
    // The shared variables z_0..7 = (lx, ly, t0, t1, qa, qb, qc) are chained once per side; the
    // piece ends z_7, z_8 = (b0, b1) per piece.
    let shared = [&g.lx, &g.ly, &g.t0, &g.t1, &g.qa, &g.qb, &g.qc];
    let mut shared_grad = [0.0; 7];
    let mut shared_hess = [[0.0; 7]; 7];
    let mut start = found[0].1.at(geometry, radius_sum, law);
    for (_, formula) in &found[1..] {
        let end = formula.at(geometry, radius_sum, law);
        let (b0, b1) = (start.v, end.v);
        let span = b1 - b0;
        let length = lx * span;
        let mut grad = [0.0; PIECE_VARS];
        let mut hess = [[0.0; PIECE_VARS]; PIECE_VARS];
        for &(xi, omega) in rule {
            let s = b0 + span * xi;
            let t = t0 + t1 * s;
            let d2 = (qa * s + qb) * s + qc + floor;
            let dist = d2.sqrt();
            let gap = dist - radius_sum;
            let u = t * ly;
            let (su, dsu, d2su) = smooth_step_derivatives(u, delta);
            let (sv, dsv, d2sv) = smooth_step_derivatives(u - ly, delta);
            let blend = su - sv;
            let c = share * omega;
            let weight = length * blend * c;
            let psi = law.energy(gap);
            energy.v += psi * weight;
            *total += psi * weight;
            count += 1;
            let (p, dp, _) = law.traction(gap);
            let psi_d = -p / (2.0 * dist);
            let k = c * length;
            // Gradients of the intermediate variables w = (K, u, v, D) over z.
            let (a0, a1) = (1.0 - xi, xi);
            let dd = 2.0 * qa * s + qb;
            let grad_k = [c * span, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -c * lx, c * lx];
            let grad_u = [
                0.0,
                t,
                ly,
                ly * s,
                0.0,
                0.0,
                0.0,
                ly * t1 * a0,
                ly * t1 * a1,
            ];
            let grad_d = [0.0, 0.0, 0.0, 0.0, s * s, s, 1.0, dd * a0, dd * a1];
            let (bp, kp, kb) = (blend * psi, k * psi, k * blend);
            for i in 0..PIECE_VARS {
                grad[i] += bp * grad_k[i]
                    + kp * (dsu * grad_u[i] - dsv * (grad_u[i] - if i == 1 { 1.0 } else { 0.0 }))
                    + kb * psi_d * grad_d[i];
            }
            if !second {
                continue;
            }
            let psi_dd = (-dp / d2 + p / (d2 * dist)) * 0.25;
            // With ∇v = ∇u − e_ly the form over w = (K, u, v, D) is one over (K, u, D),
            // M′ = [[0, M_Ku + M_Kv, M_KD], [·, M_uu + M_vv, M_uD + M_vD], [·, ·, M_DD]], less
            // c e_lyᵀ + e_ly cᵀ − M_vv e_ly e_lyᵀ with c = M_Kv ∇K + M_vv ∇u + M_vD ∇D.
            let (m_kv, m_vv, m_vd) = (-psi * dsv, -kp * d2sv, -k * dsv * psi_d);
            let m_ku = psi * dsu + m_kv;
            let m_kd = blend * psi_d;
            let m_uu = kp * d2su + m_vv;
            let m_ud = k * dsu * psi_d + m_vd;
            let m = [
                [0.0, m_ku, m_kd],
                [m_ku, m_uu, m_ud],
                [m_kd, m_ud, kb * psi_dd],
            ];
            // Nonzeros: ∇K at lx, b0, b1; ∇u at ly, t0, t1, b0, b1; ∇D at qa, qb, qc, b0, b1.
            let w = [&grad_k, &grad_u, &grad_d];
            let row = |i: usize| -> [f64; 3] {
                match i {
                    0 => m[0].map(|x| x * w[0][0]),
                    1..=3 => m[1].map(|x| x * w[1][i]),
                    4..=6 => m[2].map(|x| x * w[2][i]),
                    _ => std::array::from_fn(|b| {
                        m[0][b] * w[0][i] + m[1][b] * w[1][i] + m[2][b] * w[2][i]
                    }),
                }
            };
            for i in 0..PIECE_VARS {
                let r = row(i);
                for j in i..PIECE_VARS {
                    hess[i][j] += match j {
                        0 => r[0] * w[0][0],
                        1..=3 => r[1] * w[1][j],
                        4..=6 => r[2] * w[2][j],
                        _ => r[0] * w[0][j] + r[1] * w[1][j] + r[2] * w[2][j],
                    };
                }
            }
            let cv: [f64; PIECE_VARS] =
                std::array::from_fn(|i| m_kv * grad_k[i] + m_vv * grad_u[i] + m_vd * grad_d[i]);
            hess[0][1] -= cv[0];
            hess[1][1] -= 2.0 * cv[1] - m_vv;
            for j in 2..PIECE_VARS {
                hess[1][j] -= cv[j];
            }
            // Bilinear parts: ∇²K (lx, b0/b1), ∇²u (ly with t0, t1, b; t1 with b), ∇²D (qa, qb
            // with b; b with b).
            let hu = kp * (dsu - dsv);
            let hd = kb * psi_d;
            hess[0][7] -= bp * c;
            hess[0][8] += bp * c;
            hess[1][2] += hu;
            hess[1][3] += hu * s;
            hess[1][7] += hu * t1 * a0;
            hess[1][8] += hu * t1 * a1;
            hess[3][7] += hu * ly * a0;
            hess[3][8] += hu * ly * a1;
            hess[4][7] += hd * 2.0 * s * a0;
            hess[4][8] += hd * 2.0 * s * a1;
            hess[5][7] += hd * a0;
            hess[5][8] += hd * a1;
            hess[7][7] += hd * 2.0 * qa * a0 * a0;
            hess[7][8] += hd * 2.0 * qa * a0 * a1;
            hess[8][8] += hd * 2.0 * qa * a1 * a1;
        }
        // Chain rule z → invariants: E_p = Σ_i E_i z_i,p ; E_pq = Σ_ij E_ij z_i,p z_j,q +
        // Σ_i E_i z_i,pq. The end rows here, with y_k = Σ_{i shared} E_ik z_i + ½ Σ_{l end}
        // E_kl z_l so that Σ_k (z_k y_kᵀ + y_k z_kᵀ) holds the shared–end and end–end terms.
        for i in 0..7 {
            shared_grad[i] += grad[i];
            for j in i..7 {
                shared_hess[i][j] += hess[i][j];
            }
        }
        let ends = [&start, &end];
        for (z, &gk) in ends.iter().zip(&grad[7..]) {
            add_chained_gradient(&mut energy, gk, z);
        }
        if second {
            let mut y = [[0.0; 6]; 2];
            for (e, ye) in y.iter_mut().enumerate() {
                let k = 7 + e;
                for (i, zi) in shared.iter().enumerate() {
                    for a in 0..6 {
                        ye[a] += hess[i][k] * zi.g[a];
                    }
                }
                for (l, zl) in ends.iter().enumerate() {
                    let h = 0.5 * hess[k.min(7 + l)][k.max(7 + l)];
                    for a in 0..6 {
                        ye[a] += h * zl.g[a];
                    }
                }
            }
            for a in 0..M {
                for b in a..M {
                    for (z, ye) in ends.iter().zip(&y) {
                        energy.h[a][b] += z.g[a] * ye[b] + ye[a] * z.g[b];
                    }
                }
            }
        }
        start = end;
    }
    for (z, &gi) in shared.iter().zip(&shared_grad) {
        add_chained_gradient(&mut energy, gi, z);
    }
    if second {
        // hj[i][a] = Σ_j E_ij z_j,a over the shared variables.
        let mut hj = [[0.0; 6]; 7];
        for (i, row) in hj.iter_mut().enumerate() {
            for (j, zj) in shared.iter().enumerate() {
                let hij = shared_hess[i.min(j)][i.max(j)];
                for a in 0..6 {
                    row[a] += hij * zj.g[a];
                }
            }
        }
        for a in 0..M {
            for b in a..M {
                energy.h[a][b] += (0..7).map(|i| shared[i].g[a] * hj[i][b]).sum::<f64>();
            }
        }
    }
    (energy, count)
}

/// energy += e ∇z (value untouched): the first-order chain-rule term of one variable z.
fn add_chained_gradient<const M: usize>(energy: &mut Dual<6, M>, e: f64, z: &Dual<6, M>) {
    for a in 0..6 {
        energy.g[a] += e * z.g[a];
    }
    for a in 0..M {
        for b in a..M {
            energy.h[a][b] += e * z.h[a][b];
        }
    }
}

/// Quadrature points integrating along segment `x0 → x1`, projected onto `axis`; `share` is the
/// weight factor of this side (½ for the two-sided pair average, 1 for a rigid obstacle).
#[allow(clippy::too_many_arguments)]
pub(crate) fn side_points<T: Real>(
    side: Side,
    x0: Vec3<T>,
    x1: Vec3<T>,
    axis: &Axis<T>,
    radius_sum: f64,
    share: f64,
    law: &PenaltyLaw,
    rule: &[(f64, f64)],
    need: Need,
    out: &mut Vec<QuadraturePoint<T>>,
) {
    let Some((geometry, d0, d1)) = side_geometry(x0, x1, axis.y0, axis.y1) else {
        return;
    };
    let visit = |p: &GaussPoint<T>| {
        let (s_a, s_b) = match side {
            Side::AOnB => (p.s, p.t),
            Side::BOnA => (p.t, p.s),
        };
        let (normal, traction) = match need {
            Need::Energy => ([T::cst(0.0); 3], T::cst(0.0)),
            Need::All => {
                let sign = if side == Side::AOnB { 1.0 } else { -1.0 };
                let d: Vec3<T> = std::array::from_fn(|c| d0[c] + d1[c] * p.s);
                (scale(d, T::cst(sign) / p.dist), law.traction_of(p.gap))
            }
        };
        out.push(QuadraturePoint {
            side,
            s_a,
            s_b,
            gap: p.gap,
            normal,
            weight: p.weight,
            traction,
            energy_density: law.energy_of(p.gap),
        });
    };
    side_quadrature(&geometry, axis.blended, radius_sum, share, law, rule, visit);
}

/// All quadrature points of the pair with nodes `[xa0, xa1, xb0, xb1]` and radii `[ra, rb]`.
pub fn quadrature_points<T: Real>(
    nodes: &[Vec3<T>],
    radii: [f64; 2],
    settings: &ContactSettings,
    need: Need,
) -> Vec<QuadraturePoint<T>> {
    let law = settings.law();
    let rule = gauss_rule(settings.gauss_points);
    let r = radii[0] + radii[1];
    let mut out = Vec::new();
    let [xa0, xa1, xb0, xb1] = [nodes[0], nodes[1], nodes[2], nodes[3]];
    let axis = |y0, y1| Axis {
        y0,
        y1,
        blended: true,
    };
    side_points(
        Side::AOnB,
        xa0,
        xa1,
        &axis(xb0, xb1),
        r,
        0.5,
        &law,
        &rule,
        need,
        &mut out,
    );
    side_points(
        Side::BOnA,
        xb0,
        xb1,
        &axis(xa0, xa1),
        r,
        0.5,
        &law,
        &rule,
        need,
        &mut out,
    );
    out
}

/// The pair's quadrature points as plain numbers (positions on both axes, gap, normal, weight).
pub fn contact_points(
    nodes: &[[f64; 3]; 4],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> Vec<ContactPoint> {
    let x = constant_nodes::<f64>(nodes);
    quadrature_points(&x, radii, settings, Need::All)
        .into_iter()
        .map(|q| ContactPoint {
            side: q.side,
            s_a: q.s_a,
            s_b: q.s_b,
            on_a: values(lerp(x[0], x[1], q.s_a)),
            on_b: values(lerp(x[2], x[3], q.s_b)),
            gap: q.gap,
            normal: q.normal,
            weight: q.weight,
            traction: q.traction,
        })
        .collect()
}

/// Energy, force and tangent of one segment pair; DOF order (xa0, xa1, xb0, xb1) × (x, y, z).
#[derive(Debug, Clone, PartialEq)]
pub struct PairResponse {
    /// Π, J.
    pub energy: f64,
    /// −∂Π/∂X, N.
    pub force: [f64; 12],
    /// ∂²Π/∂X², N/m (symmetric).
    pub tangent: [[f64; 12]; 12],
}

/// A value without derivatives that rounds like a [`Dual`] (a/b as a·(1/b)): plain values of
/// the closed-form kernels are bit-identical to those of the differentiated oracle.
pub(crate) type Plain = Dual<0, 0>;

/// Invariant m = v_a · v_b of the side vectors v = (r, e_x, e_y): (a, b) = `GRAM[m]`, i.e.
/// p = (r·r, r·e_x, r·e_y, e_x·e_x, e_x·e_y, e_y·e_y).
const GRAM: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// ∂v_i/∂x_n (times the 3×3 identity) for the side nodes n = (x0, x1, y0, y1) and the vectors
/// r = x0 − y0, e_x = x1 − x0, e_y = y1 − y0.
const INCIDENCE: [[f64; 3]; 4] = [
    [1.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [-1.0, 0.0, -1.0],
    [0.0, 0.0, 1.0],
];

/// Chain rule from the six Gram invariants p of one side to the 12 node coordinates of the pair.
///
/// A side's energy depends on its nodes only through p (translation and rotation invariance:
/// t0 = p₂/p₅, t1 = p₄/p₅, qa = p₃ − p₄²/p₅, qb = 2(p₁ − p₂ p₄/p₅), qc = p₀ − p₂²/p₅,
/// |e_x| = √p₃, |e_y| = √p₅). With p_m = v_a·v_b:
/// ```text
/// ∂E/∂v_i      = Σ_m E_m (δ_ia v_b + δ_ib v_a)
/// ∂²E/∂v_i∂v_j = Σ_mn E_mn ∂p_m/∂v_i ∂p_n/∂v_jᵀ + Σ_m E_m (δ_ia δ_jb + δ_ib δ_ja) I
/// ∂/∂x_n       = Σ_i INCIDENCE[n][i] ∂/∂v_i
/// ```
/// (the Gram-matrix form of the chain rule, e.g. Wriggers, *Computational Contact Mechanics*,
/// 2006, §4 for the vector derivatives of projections).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GramChain {
    /// v = (r, e_x, e_y), m.
    pub v: [Vec3; 3],
    /// Pair node (0..4) of each side node (x0, x1, y0, y1).
    pub nodes: [usize; 4],
}

#[allow(clippy::needless_range_loop)] // (node, component) index arithmetic
impl GramChain {
    pub fn new(x: [Vec3; 4], nodes: [usize; 4]) -> GramChain {
        GramChain {
            v: [sub(x[0], x[2]), sub(x[1], x[0]), sub(x[3], x[2])],
            nodes,
        }
    }

    /// The invariants p.
    pub fn invariants(&self) -> [f64; 6] {
        GRAM.map(|(a, b)| dot(self.v[a], self.v[b]))
    }

    /// ∂E/∂v_i from the invariant gradient `g`.
    fn vector_gradient(&self, g: &[f64; 6]) -> [Vec3; 3] {
        let mut out = [[0.0; 3]; 3];
        for (m, &(a, b)) in GRAM.iter().enumerate() {
            for c in 0..3 {
                out[a][c] += g[m] * self.v[b][c];
                out[b][c] += g[m] * self.v[a][c];
            }
        }
        out
    }

    /// Adds `factor` × ∂E/∂X (pair DOF order) to `out`.
    pub fn add_gradient(&self, g: &[f64; 6], factor: f64, out: &mut [f64; 12]) {
        let gv = self.vector_gradient(g);
        for (n, inc) in INCIDENCE.iter().enumerate() {
            for (i, &a) in inc.iter().enumerate() {
                if a != 0.0 {
                    for c in 0..3 {
                        out[3 * self.nodes[n] + c] += factor * a * gv[i][c];
                    }
                }
            }
        }
    }

    /// ∂E/∂X (pair DOF order).
    pub fn gradient(&self, g: &[f64; 6]) -> [f64; 12] {
        let mut out = [0.0; 12];
        self.add_gradient(g, 1.0, &mut out);
        out
    }

    /// Adds ∂²E/∂X² (pair DOF order) from the invariant gradient `g` and Hessian `h`.
    pub fn add_hessian(&self, g: &[f64; 6], h: &[[f64; 6]; 6], out: &mut [[f64; 12]; 12]) {
        // j[3i + c][m] = ∂p_m/∂(v_i)_c.
        let mut j = [[0.0; 6]; 9];
        for (m, &(a, b)) in GRAM.iter().enumerate() {
            for c in 0..3 {
                j[3 * a + c][m] += self.v[b][c];
                j[3 * b + c][m] += self.v[a][c];
            }
        }
        let mut jh = [[0.0; 6]; 9];
        for (row, jr) in jh.iter_mut().zip(&j) {
            for (m, x) in row.iter_mut().enumerate() {
                *x = (0..6).map(|k| jr[k] * h[k][m]).sum();
            }
        }
        let mut hv = [[0.0; 9]; 9];
        for r in 0..9 {
            for s in r..9 {
                let v: f64 = (0..6).map(|m| jh[r][m] * j[s][m]).sum();
                hv[r][s] = v;
                hv[s][r] = v;
            }
        }
        for (m, &(a, b)) in GRAM.iter().enumerate() {
            for c in 0..3 {
                hv[3 * a + c][3 * b + c] += g[m];
                hv[3 * b + c][3 * a + c] += g[m];
            }
        }
        for (n, inc_n) in INCIDENCE.iter().enumerate() {
            for (i, &a) in inc_n.iter().enumerate() {
                if a == 0.0 {
                    continue;
                }
                for (n2, inc_m) in INCIDENCE.iter().enumerate() {
                    for (i2, &b) in inc_m.iter().enumerate() {
                        if b == 0.0 {
                            continue;
                        }
                        let f = a * b;
                        for c in 0..3 {
                            let row = &mut out[3 * self.nodes[n] + c];
                            for d in 0..3 {
                                row[3 * self.nodes[n2] + d] += f * hv[3 * i + c][3 * i2 + d];
                            }
                        }
                    }
                }
            }
        }
    }
}

/// [`SideGeometry`] as functions of the invariants p (variables 0..6, [`GramChain`]), with the
/// values of the plain evaluation `plain` (so that every value is that of the node-coordinate
/// evaluation: qc = |d0|² is not recomputed from p₀ − p₂²/p₅, which cancels).
fn gram_geometry<const M: usize>(
    plain: &SideGeometry<Plain>,
    p: [f64; 6],
) -> SideGeometry<Dual<6, M>> {
    let [c, b1, b2, a11, a12, a22]: [Dual<6, M>; 6] = std::array::from_fn(|k| Dual::var(p[k], k));
    let with = |mut d: Dual<6, M>, v: Plain| {
        d.v = v.v;
        d
    };
    let inv = a22.recip();
    let (t0, t1) = (with(b2 * inv, plain.t0), with(a12 * inv, plain.t1));
    SideGeometry {
        lx: with(a11.sqrt(), plain.lx),
        ly: with(a22.sqrt(), plain.ly),
        t0,
        t1,
        qa: with(a11 - a12 * t1, plain.qa),
        qb: with((b1 - b2 * t1) * 2.0, plain.qb),
        qc: with(c - b2 * t0, plain.qc),
    }
}

/// One side of a pair for the closed-form kernels: plain geometry, d0 and d1, chain rule.
pub(crate) struct PairSide {
    pub side: Side,
    pub plain: SideGeometry<Plain>,
    pub d0: Vec3,
    pub d1: Vec3,
    pub chain: GramChain,
}

/// The two sides (along a onto b, along b onto a) of the pair with nodes `x` = [xa0, xa1, xb0,
/// xb1]; `None` for a degenerate side.
pub(crate) fn pair_sides(x: &[[f64; 3]; 4]) -> [Option<PairSide>; 2] {
    let make = |side, n: [usize; 4]| {
        let p = |k: usize| x[n[k]].map(Plain::cst);
        let (plain, d0, d1) = side_geometry(p(0), p(1), p(2), p(3))?;
        Some(PairSide {
            side,
            plain,
            d0: values(d0),
            d1: values(d1),
            chain: GramChain::new(n.map(|k| x[k]), n),
        })
    };
    [
        make(Side::AOnB, [0, 1, 2, 3]),
        make(Side::BOnA, [2, 3, 0, 1]),
    ]
}

/// The node coordinates relative to xa0 (the variables of the AD oracle, whose rounding the
/// closed form reproduces).
fn relative_nodes(nodes: &[[f64; 3]; 4]) -> [[f64; 3]; 4] {
    std::array::from_fn(|k| {
        if k == 0 {
            [0.0; 3]
        } else {
            std::array::from_fn(|c| nodes[k][c] - nodes[0][c])
        }
    })
}

/// The pair energy Π (value), each side's energy as a function of its invariants (value,
/// gradient and, for M = 6, Hessian), and the number of Gauss points.
fn pair_gram_energy<const M: usize>(
    sides: &[Option<PairSide>; 2],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> (f64, [Option<Dual<6, M>>; 2], usize) {
    let law = settings.law();
    let rule = gauss_rule(settings.gauss_points);
    let r = radii[0] + radii[1];
    let mut energy = 0.0;
    let mut count = 0;
    let parts = sides.each_ref().map(|side| {
        let side = side.as_ref()?;
        // Found in plain values first: most candidate pairs have no active interval.
        let (breaks, m) = side_breaks(&side.plain, true, r, &law)?;
        let geometry = gram_geometry::<M>(&side.plain, side.chain.invariants());
        let (e, n) = side_energy(&breaks[..m], &geometry, r, 0.5, &law, &rule, &mut energy);
        count += n;
        Some(e)
    });
    (energy, parts, count)
}

/// Energy, force and consistent tangent of a segment pair; `None` if the pair is not in contact.
///
/// Closed form: each side's energy is differentiated with respect to its six Gram invariants
/// ([`GramChain`]; by hand per Gauss point in [`side_energy`], through the quadrature interval,
/// its break points, the blending weights and the law), then mapped to the
/// 12 node coordinates by the chain rule of [`GramChain`] in plain f64 on stack arrays. The
/// 12-variable AD evaluation of the same energy is kept as the test oracle.
pub fn pair_contact(
    nodes: &[[f64; 3]; 4],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> Option<PairResponse> {
    let sides = pair_sides(&relative_nodes(nodes));
    let (energy, parts, count) = pair_gram_energy::<6>(&sides, radii, settings);
    if count == 0 {
        return None;
    }
    let mut force = [0.0; 12];
    let mut tangent = [[0.0; 12]; 12];
    for (side, e) in sides.iter().zip(&parts) {
        if let (Some(side), Some(e)) = (side, e) {
            side.chain.add_gradient(&e.g, -1.0, &mut force);
            side.chain.add_hessian(&e.g, &e.hessian(), &mut tangent);
        }
    }
    // Exactly symmetric (the node contraction sums the two triangles in different orders).
    for i in 1..12 {
        let (upper, lower) = tangent.split_at_mut(i);
        for (j, row) in upper.iter().enumerate() {
            lower[0][j] = row[i];
        }
    }
    Some(PairResponse {
        energy,
        force,
        tangent,
    })
}

/// Energy and force of a segment pair without the tangent (first order over the invariants):
/// bit-identical to those of [`pair_contact`]; `None` if the pair is not in contact.
pub fn pair_contact_force(
    nodes: &[[f64; 3]; 4],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> Option<(f64, [f64; 12])> {
    let sides = pair_sides(&relative_nodes(nodes));
    let (energy, parts, count) = pair_gram_energy::<0>(&sides, radii, settings);
    if count == 0 {
        return None;
    }
    let mut force = [0.0; 12];
    for (side, e) in sides.iter().zip(&parts) {
        if let (Some(side), Some(e)) = (side, e) {
            side.chain.add_gradient(&e.g, -1.0, &mut force);
        }
    }
    Some((energy, force))
}

/// First derivatives of one quadrature point over the six Gram invariants p of its side
/// ([`GramChain`]), for the friction Jacobian: ∂X = Σ_m (·)_m ∂p_m/∂X (the side's
/// [`SideJacobian`]), plus the node-linear part of the normal.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PointDerivatives {
    /// Side of the point (0: along a, 1: along b).
    pub side: usize,
    /// ∂s/∂p (integration parameter), ∂t/∂p (projection), ∂W/∂p, ∂p(g)/∂p.
    pub s: [f64; 6],
    pub t: [f64; 6],
    pub weight: [f64; 6],
    pub traction: [f64; 6],
    /// ∂n_c/∂p_m (through the invariants).
    pub normal: [[f64; 6]; 3],
    /// The node-linear part of the normal: ∂n_c/∂(x_k)_c = `normal_node[k]` for the side nodes
    /// k = (x0, x1, y0, y1), beside the invariant part.
    pub normal_node: [f64; 4],
}

/// ∂p_m/∂X of one side (pair DOF order) and the pair nodes of its side nodes (x0, x1, y0, y1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SideJacobian {
    pub nodes: [usize; 4],
    pub dp: [[f64; 12]; 6],
}

/// The pair's quadrature points (plain values, bit-identical to the AD evaluation
/// [`quadrature_points`] on seeded nodes `x`, absolute as the friction oracle seeds them) with
/// their first derivatives over their side's invariants ([`PointDerivatives`]) and the sides'
/// Jacobians. The normal n = ±d/|d| is differentiated by hand:
/// ```text
/// ∂d = ∂r − t0 ∂e_y − e_y ∂t0 + s (∂e_x − t1 ∂e_y − e_y ∂t1) + d1 ∂s,   d = d0 + d1 s
/// ∂n = ρ ∂d − d (±1/|d|²) ∂|d|,   ρ = ±1/|d|
/// ```
/// whose ∂r, ∂e terms are node-linear (`normal_node`) and the rest goes through the invariants.
#[allow(clippy::type_complexity)]
pub(crate) fn friction_points(
    x: &[[f64; 3]; 4],
    radii: [f64; 2],
    settings: &ContactSettings,
) -> (
    Vec<QuadraturePoint<Plain>>,
    Vec<PointDerivatives>,
    [Option<SideJacobian>; 2],
) {
    let law = settings.law();
    let rule = gauss_rule(settings.gauss_points);
    let r = radii[0] + radii[1];
    // Room for 3 pieces per side without growing.
    let mut points = Vec::with_capacity(6 * rule.len());
    let mut derivatives = Vec::with_capacity(6 * rule.len());
    let mut jacobians = [None, None];
    for (index, side) in pair_sides(x).iter().enumerate() {
        let Some(side) = side else { continue };
        let geometry = gram_geometry::<0>(&side.plain, side.chain.invariants());
        let chain = &side.chain;
        let (t0, t1) = (side.plain.t0.v, side.plain.t1.v);
        let ey = chain.v[2];
        let sign = if side.side == Side::AOnB { 1.0 } else { -1.0 };
        let before = points.len();
        side_quadrature(&geometry, true, r, 0.5, &law, &rule, |p| {
            let (s, t, dist) = (p.s.v, p.t.v, p.dist.v);
            let (traction, dtraction, _) = law.traction(p.gap.v);
            let rho = dist.recip() * sign;
            let d: Vec3 = std::array::from_fn(|c| side.d0[c] + side.d1[c] * s);
            let ddist = -sign / (dist * dist);
            let normal = std::array::from_fn(|c| {
                std::array::from_fn(|m| {
                    let dd =
                        side.d1[c] * p.s.g[m] - ey[c] * (geometry.t0.g[m] + s * geometry.t1.g[m]);
                    rho * dd + d[c] * ddist * p.dist.g[m]
                })
            });
            let normal_node =
                INCIDENCE.map(|inc| rho * (inc[0] - t0 * inc[2] + s * (inc[1] - t1 * inc[2])));
            let (s_a, s_b) = match side.side {
                Side::AOnB => (s, t),
                Side::BOnA => (t, s),
            };
            points.push(QuadraturePoint {
                side: side.side,
                s_a: Plain::cst(s_a),
                s_b: Plain::cst(s_b),
                gap: Plain::cst(p.gap.v),
                normal: d.map(|dc| Plain::cst(dc * rho)),
                weight: Plain::cst(p.weight.v),
                traction: Plain::cst(traction),
                energy_density: Plain::cst(law.energy(p.gap.v)),
            });
            derivatives.push(PointDerivatives {
                side: index,
                s: p.s.g,
                t: p.t.g,
                weight: p.weight.g,
                traction: p.dist.g.map(|g| dtraction * g),
                normal,
                normal_node,
            });
        });
        if points.len() > before {
            let mut dp = [[0.0; 12]; 6];
            for (m, row) in dp.iter_mut().enumerate() {
                let mut unit = [0.0; 6];
                unit[m] = 1.0;
                *row = chain.gradient(&unit);
            }
            jacobians[index] = Some(SideJacobian {
                nodes: chain.nodes,
                dp,
            });
        }
    }
    (points, derivatives, jacobians)
}

/// The 12-variable AD evaluation of the pair (the test oracle of the closed-form kernels).
#[cfg(test)]
pub(crate) mod oracle {
    use super::*;
    use crate::math::ad::{constant_nodes, seed_nodes, Dual2};

    /// Contact energy Π of a pair (J).
    pub fn pair_energy<T: Real>(
        nodes: &[Vec3<T>],
        radii: [f64; 2],
        settings: &ContactSettings,
    ) -> T {
        quadrature_points(nodes, radii, settings, Need::Energy)
            .iter()
            .fold(T::cst(0.0), |e, q| e + q.energy_density * q.weight)
    }

    /// Energy, force and tangent by forward AD over the 9 node coordinates relative to xa0.
    pub fn pair_contact_ad(
        nodes: &[[f64; 3]; 4],
        radii: [f64; 2],
        settings: &ContactSettings,
    ) -> Option<PairResponse> {
        let plain = constant_nodes::<f64>(nodes);
        if quadrature_points(&plain, radii, settings, Need::Energy).is_empty() {
            return None;
        }
        // Translation invariance: Π depends on X only through u = (xa1, xb0, xb1) − xa0, so
        // differentiate with respect to these 9 variables and map back (∂/∂xa0 = −Σ ∂/∂u).
        let rel: [[f64; 3]; 3] =
            std::array::from_fn(|k| std::array::from_fn(|c| nodes[k + 1][c] - nodes[0][c]));
        let u = seed_nodes::<9, 9>(&rel);
        let x = [[Dual2::<9>::cst(0.0); 3], u[0], u[1], u[2]];
        let e: Dual2<9> = pair_energy(&x, radii, settings);
        let (g, h) = (e.g, e.hessian());
        // coef(k, m) = ∂u_m/∂x_k (node k of the pair, relative node m).
        let coef = |k: usize, m: usize| {
            if k == 0 {
                -1.0
            } else if k == m + 1 {
                1.0
            } else {
                0.0
            }
        };
        let force = std::array::from_fn(|i| {
            let (k, c) = (i / 3, i % 3);
            -(0..3).map(|m| coef(k, m) * g[3 * m + c]).sum::<f64>()
        });
        let tangent = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let (k, c, l, d) = (i / 3, i % 3, j / 3, j % 3);
                let mut v = 0.0;
                for m in 0..3 {
                    for n in 0..3 {
                        v += coef(k, m) * coef(l, n) * h[3 * m + c][3 * n + d];
                    }
                }
                v
            })
        });
        Some(PairResponse {
            energy: e.v,
            force,
            tangent,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::oracle::{pair_contact_ad, pair_energy};
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub fn settings() -> ContactSettings {
        ContactSettings {
            penalty_stiffness: 2.0e3,
            regularisation_gap: 0.02,
            gauss_points: 6,
            ..Default::default()
        }
    }

    /// `settings()` with friction (μ = 0.3, stick stiffness 1e5 N/m²), shared by the friction,
    /// obstacle and assembly tests.
    pub fn friction_settings() -> ContactSettings {
        ContactSettings {
            mu_static: 0.3,
            mu_kinetic: 0.3,
            stick_stiffness: 1.0e5,
            ..settings()
        }
    }

    fn flat(nodes: &[[f64; 3]; 4]) -> [f64; 12] {
        std::array::from_fn(|i| nodes[i / 3][i % 3])
    }

    fn unflat(x: &[f64; 12]) -> [[f64; 3]; 4] {
        std::array::from_fn(|k| [x[3 * k], x[3 * k + 1], x[3 * k + 2]])
    }

    /// Central differences of the energy (force) and of the force (tangent), max-norm relative.
    pub fn check_fd(nodes: &[[f64; 3]; 4], radii: [f64; 2], s: &ContactSettings) -> (f64, f64) {
        let r = pair_contact(nodes, radii, s).expect("configuration must be in contact");
        let x = flat(nodes);
        let h = 1e-6;
        let (mut ef, mut et) = (0.0f64, 0.0f64);
        let fmax = r.force.iter().fold(0.0f64, |m, f| m.max(f.abs()));
        let kmax = r
            .tangent
            .iter()
            .flatten()
            .fold(0.0f64, |m, f| m.max(f.abs()));
        for i in 0..12 {
            let (mut xp, mut xm) = (x, x);
            xp[i] += h;
            xm[i] -= h;
            let ep = pair_energy(&constant_nodes::<f64>(&unflat(&xp)), radii, s);
            let em = pair_energy(&constant_nodes::<f64>(&unflat(&xm)), radii, s);
            ef = ef.max((-(ep - em) / (2.0 * h) - r.force[i]).abs() / fmax);
            let fp = pair_contact(&unflat(&xp), radii, s).map_or([0.0; 12], |r| r.force);
            let fm = pair_contact(&unflat(&xm), radii, s).map_or([0.0; 12], |r| r.force);
            for j in 0..12 {
                let fd = -(fp[j] - fm[j]) / (2.0 * h);
                et = et.max((fd - r.tangent[j][i]).abs() / kmax);
            }
        }
        (ef, et)
    }

    /// Segment of length `len` centred at `c`, direction at angle `theta` in the xy plane.
    fn seg(c: [f64; 3], theta: f64, len: f64) -> [[f64; 3]; 2] {
        let d = [theta.cos() * 0.5 * len, theta.sin() * 0.5 * len, 0.0];
        [
            [c[0] - d[0], c[1] - d[1], c[2] - d[2]],
            [c[0] + d[0], c[1] + d[1], c[2] + d[2]],
        ]
    }

    /// A random rotation (unit quaternion) and translation applied to the four nodes.
    pub fn random_rigid_motion(nodes: &[[f64; 3]; 4], rng: &mut ChaCha8Rng) -> [[f64; 3]; 4] {
        let q: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let [w, x, y, z] = q.map(|v| v / n);
        let rot = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let shift: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-2.0..2.0));
        nodes.map(|p| {
            std::array::from_fn(|r| shift[r] + (0..3).map(|c| rot[r][c] * p[c]).sum::<f64>())
        })
    }

    /// Random touching pairs: crossed, (nearly) parallel, and near the segment ends (blend
    /// zones), rigidly moved in space. Kind k = case % 3.
    pub fn random_pair(case: usize, rng: &mut ChaCha8Rng) -> [[f64; 3]; 4] {
        let [a0, a1] = seg([0.0, 0.0, 0.0], 0.0, 1.0);
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let (theta, along, len): (f64, f64, f64) = match case % 3 {
            0 => (
                rng.gen_range(0.5..1.57),
                rng.gen_range(-0.3..0.3),
                rng.gen_range(0.6..1.4),
            ),
            1 => (
                rng.gen_range(0.0..0.02),
                rng.gen_range(-0.3..0.3),
                rng.gen_range(0.6..1.4),
            ),
            // Near an end of a (crossing) or overlapping its end zone (parallel-ish).
            _ => {
                if rng.gen_bool(0.5) {
                    (
                        rng.gen_range(0.3..1.57),
                        side * rng.gen_range(0.35..0.65),
                        1.0,
                    )
                } else {
                    (
                        rng.gen_range(0.0..0.1),
                        side * rng.gen_range(0.85..1.15),
                        1.0,
                    )
                }
            }
        };
        let depth = rng.gen_range(-0.015..0.04);
        let c = [along, rng.gen_range(-0.05..0.05), 0.17 - depth];
        let [b0, b1] = seg(c, theta, len);
        let tilt = rng.gen_range(-0.05..0.05);
        let nodes = [
            a0,
            a1,
            [b0[0], b0[1], b0[2] - tilt],
            [b1[0], b1[1], b1[2] + tilt],
        ];
        random_rigid_motion(&nodes, rng)
    }

    fn max_abs<'a>(v: impl IntoIterator<Item = &'a f64>) -> f64 {
        v.into_iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    #[test]
    fn closed_form_matches_the_ad_oracle_on_random_pairs() {
        let s = settings();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let radii = [0.1, 0.07];
        let mut tested = [0usize; 3];
        for case in 0..600 {
            let nodes = random_pair(case, &mut rng);
            let ad = pair_contact_ad(&nodes, radii, &s);
            let cf = pair_contact(&nodes, radii, &s);
            assert_eq!(ad.is_some(), cf.is_some(), "case {case}");
            let (Some(ad), Some(cf)) = (ad, cf) else {
                continue;
            };
            // The energy value follows the oracle's operations exactly.
            assert_eq!(ad.energy, cf.energy, "case {case}");
            let fmax = max_abs(&ad.force);
            let ef = max_abs(&std::array::from_fn::<f64, 12, _>(|i| {
                cf.force[i] - ad.force[i]
            }));
            assert!(ef <= 1e-10 * fmax, "case {case}: force {ef} of {fmax}");
            let kmax = max_abs(ad.tangent.iter().flatten());
            for i in 0..12 {
                for j in 0..12 {
                    let e = (cf.tangent[i][j] - ad.tangent[i][j]).abs();
                    assert!(e <= 1e-10 * kmax, "case {case} K[{i}][{j}]: {e} of {kmax}");
                    assert_eq!(cf.tangent[i][j], cf.tangent[j][i]);
                }
            }
            // The force-only kernel returns the same numbers, bit for bit.
            let (energy, force) = pair_contact_force(&nodes, radii, &s).unwrap();
            assert_eq!((energy, force), (cf.energy, cf.force), "case {case}");
            tested[case % 3] += 1;
        }
        assert!(tested.iter().all(|&n| n > 100), "{tested:?}");
    }

    /// Near the segment ends a break point of the quadrature can switch on or off within the
    /// difference step (the conditioning thresholds in [`side_quadrature`]), which makes the
    /// discrete energy jump by its quadrature error; there central differences say nothing. Such
    /// configurations show up as a force that disagrees with the energy's differences, and are
    /// skipped (a few %); everywhere else the closed-form tangent must match.
    #[test]
    fn closed_form_tangent_matches_finite_differences_near_the_segment_ends() {
        let s = settings();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let radii = [0.1, 0.07];
        let (mut tested, mut skipped) = (0, 0);
        for case in 0..150 {
            let nodes = random_pair(3 * case + 2, &mut rng);
            if pair_contact(&nodes, radii, &s).is_none() {
                continue;
            }
            let (ef, et) = check_fd(&nodes, radii, &s);
            if ef >= 1e-6 {
                skipped += 1;
                continue;
            }
            assert!(et < 1e-5, "case {case}: tangent error {et}");
            tested += 1;
        }
        assert!(
            tested > 80 && skipped * 10 < tested,
            "{tested} tested, {skipped} skipped"
        );
    }

    #[test]
    fn penalty_law_is_c1_and_energy_consistent() {
        let law = settings().law();
        let gb = law.regularisation_gap;
        for g in [-0.01, 0.0, 1e-9, 0.5 * gb, gb * 0.999, gb, 0.05] {
            let h = 1e-7;
            let dpsi = (law.energy(g + h) - law.energy(g - h)) / (2.0 * h);
            assert!((dpsi + law.traction(g).0).abs() < 1e-5, "g={g}");
            let dp = (law.traction(g + h).0 - law.traction(g - h).0) / (2.0 * h);
            assert!(
                (dp - law.traction(g).1).abs() < 1e-3 * law.stiffness,
                "g={g}"
            );
        }
        assert_eq!(law.traction(gb).0, 0.0);
        let plain = PenaltyLaw {
            stiffness: 5.0,
            regularisation_gap: 0.0,
        };
        assert_eq!(plain.traction(-0.1).0, 0.5);
        assert_eq!(plain.traction(0.1).0, 0.0);
    }

    #[test]
    fn tangent_matches_finite_differences_random_configurations() {
        let s = settings();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let radii = [0.1, 0.07];
        let mut tested = 0;
        // Crossing (large angles), skewed, near-parallel: angle sampled from a wide range.
        for case in 0..60 {
            let theta: f64 = match case % 3 {
                0 => rng.gen_range(0.8..1.57),
                1 => rng.gen_range(0.2..0.8),
                _ => rng.gen_range(0.002..0.05),
            };
            let [a0, a1] = seg([0.0, 0.0, 0.0], 0.0, 1.0);
            let off = [rng.gen_range(-0.3..0.3), rng.gen_range(-0.2..0.2)];
            let depth = rng.gen_range(-0.015..0.04); // overlap incl. regularisation band
            let c = [off[0], off[1] * theta.sin(), 0.17 - depth];
            let [b0, b1] = seg(c, theta, rng.gen_range(0.6..1.4));
            // Small random out-of-plane tilt of b.
            let tilt = rng.gen_range(-0.05..0.05);
            let nodes = [
                a0,
                a1,
                [b0[0], b0[1], b0[2] - tilt],
                [b1[0], b1[1], b1[2] + tilt],
            ];
            if pair_contact(&nodes, radii, &s).is_none() {
                continue;
            }
            let (ef, et) = check_fd(&nodes, radii, &s);
            assert!(ef < 1e-6, "case {case} theta {theta}: force error {ef}");
            assert!(et < 1e-5, "case {case} theta {theta}: tangent error {et}");
            tested += 1;
        }
        assert!(tested > 40, "only {tested} configurations in contact");
    }

    /// Total force on segment b along the normal direction z.
    fn normal_force_on_b(nodes: &[[f64; 3]; 4], radii: [f64; 2], s: &ContactSettings) -> f64 {
        pair_contact(nodes, radii, s).map_or(0.0, |r| r.force[8] + r.force[11])
    }

    /// ∫ p(g(u)) n_z du with g(u) = sqrt(d0² + (u sin θ)²) − R for two infinite crossing lines.
    fn crossing_reference(law: &PenaltyLaw, d0: f64, r: f64, theta: f64) -> f64 {
        let reach = r + law.regularisation_gap;
        let umax = (reach * reach - d0 * d0).sqrt() / theta.sin();
        let n = 200_000;
        let h = 2.0 * umax / n as f64;
        (0..=n)
            .map(|i| {
                let u = -umax + i as f64 * h;
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let dist = ((d0 * d0) + (u * theta.sin()).powi(2)).sqrt();
                w * law.traction(dist - r).0 * d0 / dist
            })
            .sum::<f64>()
            * h
            / 3.0
    }

    #[test]
    fn crossing_cylinders_give_the_integral_of_the_law_over_the_overlap() {
        let s = settings();
        let radii = [0.1, 0.1];
        let r = 0.2;
        for depth in [0.002, 0.01, 0.03] {
            for theta in [std::f64::consts::FRAC_PI_2, 1.0, 0.6] {
                let [a0, a1] = seg([0.0; 3], 0.0, 2.0);
                let [b0, b1] = seg([0.0, 0.0, r - depth], theta, 2.0);
                let nodes = [a0, a1, b0, b1];
                let f = normal_force_on_b(&nodes, radii, &s);
                let reference = crossing_reference(&s.law(), r - depth, r, theta);
                let rel = (f - reference).abs() / reference;
                assert!(
                    rel < 2e-3,
                    "depth {depth} theta {theta}: {f} vs {reference} ({rel})"
                );
            }
        }
    }

    #[test]
    fn parallel_chains_carry_a_uniform_line_load() {
        // Two straight chains of 8 segments, nodes staggered: interior nodes carry p(g) h.
        let s = settings();
        let (h, n) = (0.5, 8usize);
        let radii = [0.1, 0.1];
        let gap = -0.01;
        let za = 0.2 + gap;
        let node_a = |i: usize| [i as f64 * h, 0.0, za];
        let node_b = |i: usize| [i as f64 * h + 0.37 * h, 0.0, 0.0];
        let mut fa = vec![0.0; n + 1];
        for i in 0..n {
            for j in 0..n {
                let nodes = [node_a(i), node_a(i + 1), node_b(j), node_b(j + 1)];
                if let Some(r) = pair_contact(&nodes, radii, &s) {
                    fa[i] += r.force[2];
                    fa[i + 1] += r.force[5];
                }
            }
        }
        let expected = s.law().traction(gap).0 * h;
        for (i, f) in fa.iter().enumerate().take(n - 2).skip(2) {
            let rel = (f - expected).abs() / expected;
            assert!(rel < 1e-6, "node {i}: {f} vs {expected}");
        }
    }

    #[test]
    fn crossing_angle_sweep_is_smooth() {
        // Same penetration at the closest point, angle 90° → 0°: the total force grows like
        // 1/sin θ and saturates at the line load; its second difference stays bounded.
        let s = settings();
        let radii = [0.1, 0.1];
        let depth = 0.01;
        let steps = 180;
        let forces: Vec<f64> = (0..=steps)
            .map(|k| {
                let theta = std::f64::consts::FRAC_PI_2 * (1.0 - k as f64 / steps as f64);
                let [a0, a1] = seg([0.0; 3], 0.0, 1.0);
                let [b0, b1] = seg([0.0, 0.0, 0.2 - depth], theta, 1.0);
                normal_force_on_b(&[a0, a1, b0, b1], radii, &s)
            })
            .collect();
        let fmax = forces.iter().cloned().fold(0.0, f64::max);
        assert!(forces.iter().all(|f| *f > 0.0));
        let line_load = s.law().traction(-depth).0;
        // Parallel limit: the line load, less the smooth end ramps (±δ = ±0.1) of both segments:
        // p L (1 − 0.3125 δ / L) with ∫ of the quintic ramp.
        let parallel = line_load * (1.0 - 0.3125 * 0.1);
        assert!(
            (forces[steps] - parallel).abs() < 1e-9 * parallel,
            "{} vs {parallel}",
            forces[steps]
        );
        for k in 1..steps {
            let d2 = (forces[k + 1] - 2.0 * forces[k] + forces[k - 1]).abs();
            assert!(d2 < 5e-3 * fmax, "jump at step {k}: {d2} vs {fmax}");
        }
    }

    #[test]
    fn contact_at_a_shared_node_is_not_double_counted() {
        // Fiber b = two collinear segments meeting at x = 0; a crosses exactly there and slides.
        let s = settings();
        let radii = [0.1, 0.1];
        let total = |x: f64| {
            let [a0, a1] = seg([x, 0.0, 0.19], std::f64::consts::FRAC_PI_2, 1.0);
            let b = [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
            (0..2)
                .map(|j| normal_force_on_b(&[a0, a1, b[j], b[j + 1]], radii, &s))
                .sum::<f64>()
        };
        let far = total(-0.5);
        for x in [-0.1, -0.05, -0.02, 0.0, 0.013, 0.05, 0.1, 0.15] {
            let rel = (total(x) - far).abs() / far.abs();
            assert!(rel < 1e-6, "x {x}: {} vs {far}", total(x));
        }
    }

    #[test]
    fn settings_reject_bad_values_naming_the_key() {
        let s = ContactSettings {
            mu_kinetic: 0.5,
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "mu_kinetic");
        let s = ContactSettings {
            penalty_stiffness: f64::NAN,
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "penalty_stiffness");
        let e: Result<ContactSettings, _> = toml::from_str("penalty_stifness = 1.0");
        assert!(e.is_err());
        let ok: ContactSettings = toml::from_str("gauss_points = 8").unwrap();
        assert_eq!(ok.gauss_points, 8);
        assert!(ok.validate().is_ok());
    }
}
