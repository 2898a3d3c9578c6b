//! Reference solutions of the inextensible Euler–Bernoulli elastica, for validating the beam solver.
//!
//! **Cantilever** clamped at s = 0, dead load F in the fixed transverse direction +y at the tip
//! s = L. With θ(s) the slope angle from the undeformed axis x and s normalised by L, the moment
//! about the section at s is EI θ' = F (x_tip − x(s)), so
//!
//!   θ'' = −α cos θ,   θ(0) = 0,   θ'(1) = 0,   x' = cos θ,   y' = sin θ,   α = F L²/EI.
//!
//! Solved by shooting on the root curvature θ'(0) ∈ [0, α] (θ'(1) < 0 at 0, > 0 at α), each
//! trial integrated by classical RK4, the bracket closed by the Illinois method. Small loads give
//! the linear results δ_y/L = α/3, δ_x/L = α²/15, θ_tip = α/2.
//!
//! **Three-point bending** of a beam of length L, pinned at one end and on a frictionless roller
//! at the other (the roller end slides inwards as the beam deflects), central load F: by
//! symmetry each half is a cantilever of length L/2, clamped at mid-span (zero slope there) and
//! loaded at its support by the reaction F/2, which stays perpendicular to the original axis
//! (the roller is frictionless). So α_half = (F/2)(L/2)²/EI = F L²/(8 EI), the centre
//! deflection is δ = (L/2) δ_y(α_half) and the roller travels L δ_x(α_half). Small deflections
//! give the linear F = 48 EI δ / L³.
//!
//! Independent reference: `validation/reference/elastica.py` (scipy `solve_bvp` and the
//! elliptic-integral quadrature, which agree to 1e-12); the tests assert its numbers to 1e-8.

use std::fmt;

/// Tip of a cantilever elastica, lengths over L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticaTip {
    /// Transverse tip deflection δ_y / L, along the load.
    pub deflection_ratio: f64,
    /// Axial shortening of the tip's projection δ_x / L = 1 − x_tip / L.
    pub shortening_ratio: f64,
    /// Slope angle at the tip θ(L) (rad).
    pub tip_angle: f64,
}

/// Three-point bending elastica at a prescribed centre deflection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreePointBending {
    /// Central load in units of EI/L²: F L² / EI.
    pub force_ratio: f64,
    /// Inward travel of the roller support over L.
    pub roller_travel_ratio: f64,
    /// Slope angle of the beam at the supports (rad).
    pub support_angle: f64,
}

/// An elastica input out of range: the argument and the admissible range.
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticaError {
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for ElasticaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for ElasticaError {}

/// The cantilever elastica for the load parameter α = F L²/EI (any sign: a negative load
/// deflects towards −y).
pub fn elastica_cantilever(alpha: f64) -> Result<ElasticaTip, ElasticaError> {
    if !alpha.is_finite() {
        return Err(ElasticaError {
            field: "alpha",
            message: format!("the load parameter F L²/EI must be finite, got {alpha}"),
        });
    }
    let a = alpha.abs();
    if a == 0.0 {
        return Ok(ElasticaTip {
            deflection_ratio: 0.0,
            shortening_ratio: 0.0,
            tip_angle: 0.0,
        });
    }
    let steps = rk4_steps(a);
    let tip_curvature = |root_curvature: f64| integrate(a, root_curvature, steps)[1];
    let root = bracketed_root(tip_curvature, 0.0, a, 1e-15 * a);
    let [theta, _, x, y] = integrate(a, root, steps);
    Ok(ElasticaTip {
        deflection_ratio: y.copysign(alpha),
        shortening_ratio: 1.0 - x,
        tip_angle: theta.copysign(alpha),
    })
}

/// The three-point-bending elastica at the centre deflection `deflection_ratio` = δ/L, |δ/L| <
/// 1/2 (each half-beam, of length L/2, can deflect at most L/2).
pub fn elastica_three_point(deflection_ratio: f64) -> Result<ThreePointBending, ElasticaError> {
    let d = deflection_ratio.abs();
    if d.is_nan() || d >= 0.5 {
        return Err(ElasticaError {
            field: "deflection_ratio",
            message: format!(
                "the centre deflection over the length must be finite with |δ/L| < 0.5, got \
                 {deflection_ratio}"
            ),
        });
    }
    if d == 0.0 {
        return Ok(ThreePointBending {
            force_ratio: 0.0,
            roller_travel_ratio: 0.0,
            support_angle: 0.0,
        });
    }
    // Half-beam: a cantilever of length L/2, so δ/L = δ_y(α_half) / 2.
    let half_deflection =
        |a: f64| elastica_cantilever(a).map_or(f64::NAN, |t| 0.5 * t.deflection_ratio) - d;
    let mut upper = 12.0 * d + 1.0; // twice the linear estimate α_half = 6 δ/L, plus one
    while half_deflection(upper) < 0.0 {
        upper *= 2.0;
    }
    let alpha_half = bracketed_root(half_deflection, 0.0, upper, 1e-15 * upper);
    let tip = elastica_cantilever(alpha_half)?;
    Ok(ThreePointBending {
        force_ratio: (8.0 * alpha_half).copysign(deflection_ratio),
        roller_travel_ratio: tip.shortening_ratio,
        support_angle: tip.tip_angle.copysign(deflection_ratio),
    })
}

/// RK4 steps over the unit length: the curvature varies on the scale 1/√α, so the step shrinks
/// as α grows; the global error (h⁴ times the solution's fourth derivative) stays near 1e-12.
fn rk4_steps(alpha: f64) -> usize {
    (4000.0 * (alpha / 10.0).sqrt().max(1.0)).ceil() as usize
}

/// State [θ, θ', x, y] at s = 1 for θ(0) = 0, θ'(0) = `root_curvature`, by RK4.
fn integrate(alpha: f64, root_curvature: f64, steps: usize) -> [f64; 4] {
    let rate = |z: [f64; 4]| {
        let (sin, cos) = z[0].sin_cos();
        [z[1], -alpha * cos, cos, sin]
    };
    let h = 1.0 / steps as f64;
    let mut z = [0.0, root_curvature, 0.0, 0.0];
    let add = |z: [f64; 4], k: [f64; 4], f: f64| std::array::from_fn(|i| z[i] + f * k[i]);
    for _ in 0..steps {
        let k1 = rate(z);
        let k2 = rate(add(z, k1, 0.5 * h));
        let k3 = rate(add(z, k2, 0.5 * h));
        let k4 = rate(add(z, k3, h));
        z = std::array::from_fn(|i| z[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    z
}

/// Root of `f` on [lo, hi] with f(lo) < 0 < f(hi) (or the reverse), by the Illinois variant of
/// regula falsi, to an interval width `tolerance`.
fn bracketed_root(f: impl Fn(f64) -> f64, lo: f64, hi: f64, tolerance: f64) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f(a), f(b));
    let mut side = 0;
    for _ in 0..200 {
        if fa == 0.0 {
            return a;
        }
        if fb == 0.0 || (b - a).abs() <= tolerance {
            return b;
        }
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = f(c);
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// validation/reference/elastica.py: α, δ_y/L, δ_x/L, θ_tip (scipy solve_bvp and quadrature).
    const CANTILEVER: [[f64; 4]; 5] = [
        [1.0, 0.301720773800, 0.056433236283, 0.461351949712],
        [2.0, 0.493457480397, 0.160641720825, 0.781749831557],
        [3.0, 0.603253441130, 0.254420184564, 0.986016946711],
        [5.0, 0.713791523612, 0.387628360724, 1.215368117612],
        [10.0, 0.810609024880, 0.554995597754, 1.430285538804],
    ];

    /// validation/reference/elastica.py: δ/L, F L²/EI, roller travel / L, support angle.
    const THREE_POINT: [[f64; 4]; 4] = [
        [0.05, 2.424976310432, 0.006020704620, 0.150306824939],
        [0.10, 5.007138486292, 0.024337867153, 0.302490590301],
        [0.20, 11.544345971987, 0.101882831542, 0.621173400939],
        [0.30, 23.691577833719, 0.251171236973, 0.979659483720],
    ];

    #[test]
    fn cantilever_matches_the_scipy_reference() {
        for [alpha, dy, dx, angle] in CANTILEVER {
            let tip = elastica_cantilever(alpha).unwrap();
            assert!(
                (tip.deflection_ratio - dy).abs() < 1e-8,
                "α = {alpha}: {tip:?}"
            );
            assert!(
                (tip.shortening_ratio - dx).abs() < 1e-8,
                "α = {alpha}: {tip:?}"
            );
            assert!((tip.tip_angle - angle).abs() < 1e-8, "α = {alpha}: {tip:?}");
            // First integral θ'² = 2α (sin θ_tip − sin θ) gives x_tip = √(2 sin θ_tip / α).
            let x_tip = (2.0 * tip.tip_angle.sin() / alpha).sqrt();
            assert!((1.0 - tip.shortening_ratio - x_tip).abs() < 1e-10);
        }
        // Bisshopp & Drucker (1945), α = 1: δ_y/L = 0.3017, δ_x/L = 0.0564.
        let tip = elastica_cantilever(1.0).unwrap();
        assert!((tip.deflection_ratio - 0.3017).abs() < 1e-4);
        assert!((tip.shortening_ratio - 0.0564).abs() < 1e-4);
    }

    #[test]
    fn small_loads_give_the_linear_beam() {
        let alpha = 1e-4;
        let tip = elastica_cantilever(alpha).unwrap();
        assert!((tip.deflection_ratio / (alpha / 3.0) - 1.0).abs() < 1e-7);
        assert!((tip.shortening_ratio / (alpha * alpha / 15.0) - 1.0).abs() < 1e-4);
        assert!((tip.tip_angle / (alpha / 2.0) - 1.0).abs() < 1e-7);
        let mirrored = elastica_cantilever(-2.0).unwrap();
        let tip = elastica_cantilever(2.0).unwrap();
        assert_eq!(mirrored.deflection_ratio, -tip.deflection_ratio);
        assert_eq!(mirrored.shortening_ratio, tip.shortening_ratio);
        let bend = elastica_three_point(1e-4).unwrap();
        assert!((bend.force_ratio / (48.0 * 1e-4) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn three_point_bending_matches_the_scipy_reference() {
        for [d, force, travel, angle] in THREE_POINT {
            let b = elastica_three_point(d).unwrap();
            assert!(
                (b.force_ratio / force - 1.0).abs() < 1e-8,
                "δ/L = {d}: {b:?}"
            );
            assert!(
                (b.roller_travel_ratio - travel).abs() < 1e-8,
                "δ/L = {d}: {b:?}"
            );
            assert!((b.support_angle - angle).abs() < 1e-8, "δ/L = {d}: {b:?}");
        }
    }

    #[test]
    fn out_of_range_inputs_are_errors() {
        assert_eq!(elastica_cantilever(f64::NAN).unwrap_err().field, "alpha");
        assert_eq!(
            elastica_three_point(0.5).unwrap_err().field,
            "deflection_ratio"
        );
        assert_eq!(
            elastica_three_point(f64::INFINITY).unwrap_err().field,
            "deflection_ratio"
        );
    }
}
