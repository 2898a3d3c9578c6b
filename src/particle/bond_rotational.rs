//! The bond law of LAMMPS `bond_style bpm/rotational` (22 Jul 2025), term by term, with its
//! quirks: every elastic term is built in the body frame of end b (the larger LAMMPS tag), the
//! bond-aligned frame is the shortest arc from ẑ (degenerate for a bond along −ẑ), and the
//! damping is evaluated in the lab frame. Source: the LAMMPS documentation of the bond style,
//! <https://docs.lammps.org/bond_bpm_rotational.html> (normal law, break criterion, smoothing,
//! and the damping in one line) and the papers it cites (Wang 2009; Wang & Mora 2009; Wang,
//! Alonso-Marroquin & Guo 2015); the shear, bending and twisting kinematics and the damping terms
//! are written out here as LAMMPS 22 Jul 2025 update 4 computes them, checked against that build
//! on the 31 two-body states of `tests/data/bpm_rotational_twobody_lammps22Jul2025.json`.
//!
//! With k_r = EA/L, k_s = 12EI/L³, k_b = EI/L, k_t = GJ/L a chain of these bonds is a cubic
//! Hermite (Euler–Bernoulli) beam at small strain: shear force k_s(δ − L(θ_a + θ_b)/2), end
//! moments (L/2)·shear ± k_b(θ_a − θ_b).

use super::bond::{BondEnd, BondLoads, BondMeasures};
use crate::math::vector::*;

/// Elastic stiffnesses of a rotational bond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalStiffness {
    /// k_r (N/m), normal.
    pub normal: f64,
    /// k_s (N/m), shear.
    pub shear: f64,
    /// k_t (N·m/rad), twisting.
    pub twisting: f64,
    /// k_b (N·m/rad), bending.
    pub bending: f64,
}

/// Damping coefficients γ_n, γ_s (N·s/m), γ_r (N·m·s/m, LAMMPS's rolling units) and γ_t
/// (N·m·s, as implemented).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RotationalDamping {
    pub normal: f64,
    pub sliding: f64,
    pub rolling: f64,
    pub twisting: f64,
}

/// atan2(y, x), fast for the small angles of a loaded bond: for x > 0 and |y| ≤ x/64 the
/// Taylor series atan t = t − t³/3 + t⁵/5 − t⁷/7 + t⁹/9 − t¹¹/11, t = y/x (truncation
/// ≤ t¹²/13 < 1.4e-23 relative, far below the last bit; the result is within 2 ulp of libm's);
/// libm's `atan2` otherwise. Same angle as LAMMPS's arccos forms (see below), ~10× cheaper.
#[inline]
pub fn atan2_small(y: f64, x: f64) -> f64 {
    if x > 0.0 && y.abs() <= x * (1.0 / 64.0) {
        let t = y / x;
        let t2 = t * t;
        t * (1.0
            + t2 * (-1.0 / 3.0
                + t2 * (1.0 / 5.0 + t2 * (-1.0 / 7.0 + t2 * (1.0 / 9.0 + t2 * (-1.0 / 11.0))))))
    } else {
        y.atan2(x)
    }
}

/// Elastic loads of a rotational bond with rest vector `rest` = x_a − x_b at creation (lab
/// frame, all orientations the identity then).
pub fn rotational_elastic(
    a: &BondEnd,
    b: &BondEnd,
    rest: Vec3,
    k: &RotationalStiffness,
) -> (BondLoads, BondMeasures) {
    let r0 = norm(rest);
    let r_lab = sub(a.x, b.x);
    let r = norm(r_lab);
    // Current bond vector seen by b.
    let rb = rotation_matrix(b.q);
    let rho = mat_t_vec(&rb, r_lab);
    let rho_hat = scale(rho, 1.0 / r);

    // 1. Normal force F_r = k_r (r − r0) along ρ̂.
    let f_r = k.normal * (r - r0);

    // 2. Shear from the change of bond direction relative to b.
    // γ = arccos(r̂₀·ρ̂), evaluated as atan2(|r₀ × ρ|, r₀·ρ): the same angle, without the
    // √ε round-off of arccos near 0 that would put a noise floor on static equilibria.
    let rest_x_rho = cross(rest, rho);
    let rest_x_rho_len = norm(rest_x_rho);
    let gamma = atan2_small(rest_x_rho_len, dot(rest, rho));
    let s_hat = unit_or_zero(cross(rho, cross(rho, rest)));
    // unit_or_zero(rest × ρ) with the length already at hand (same bits).
    let t_hat = if rest_x_rho_len > 0.0 {
        scale(rest_x_rho, 1.0 / rest_x_rho_len)
    } else {
        [0.0; 3]
    };
    let mut f_s = scale(s_hat, k.shear * r * gamma);
    let mut t_s = scale(t_hat, 0.5 * k.shear * r * r * gamma);

    // 3. Relative rotation of a w.r.t. b in the bond-aligned frame m (ẑ → ρ̂, shortest arc).
    let (px, py, pz) = (rho_hat[0], rho_hat[1], rho_hat[2]);
    let m_w = ((1.0 + pz) * 0.5).max(0.0).sqrt();
    let lateral = (px * px + py * py).sqrt();
    let m = if lateral > 0.0 {
        let kk = ((1.0 - pz) * 0.5).max(0.0).sqrt() / lateral;
        [m_w, -py * kk, px * kk, 0.0]
    } else {
        // Quirk: the zero quaternion for ρ̂ = −ẑ; every rotation term below then vanishes.
        [m_w, 0.0, 0.0, 0.0]
    };
    let q_rel = qmul(qconj(b.q), a.q);
    let [w, x, y, z] = qmul(qmul(qconj(m), q_rel), m);
    let wz = w * w + z * z;
    let xy = x * x + y * y;
    // ψ = 2 arccos(w/√(w²+z²)) and θ = arccos(w² − x² − y² + z²), written with atan2 (equal
    // for a unit quaternion, well conditioned at small angles).
    let psi = if z == 0.0 || wz == 0.0 {
        0.0
    } else {
        (2.0 * atan2_small(z.abs(), w)).copysign(z)
    };
    let theta = 2.0 * atan2_small(xy.sqrt(), wz.sqrt());
    let (cos_phi, sin_phi) = if xy == 0.0 {
        (0.0, 0.0)
    } else if wz == 0.0 {
        (y / xy.sqrt(), -x / xy.sqrt())
    } else {
        let d = (wz * xy).sqrt();
        ((x * z + w * y) / d, (y * z - w * x) / d)
    };
    let t_bend_m = [
        -k.bending * theta * sin_phi,
        k.bending * theta * cos_phi,
        0.0,
    ];
    let t_twist_m = [0.0, 0.0, k.twisting * psi];
    let f_s2_m = scale([cos_phi, sin_phi, 0.0], -0.5 * k.shear * r * theta);
    let t_s2_m = scale([sin_phi, -cos_phi, 0.0], 0.25 * k.shear * r * r * theta);
    let rm = rotation_matrix(m);
    add_to(&mut f_s, mat_vec(&rm, f_s2_m));
    add_to(&mut t_s, mat_vec(&rm, t_s2_m));
    let t_bend = mat_vec(&rm, t_bend_m);
    let t_twist = mat_vec(&rm, t_twist_m);

    // 4. Back to the lab frame with R(q_b).
    let force_b = mat_vec(&rb, add(scale(rho_hat, f_r), f_s));
    let torque_b = mat_vec(&rb, add(add(t_s, t_twist), t_bend));
    let torque_a = mat_vec(&rb, sub(sub(t_s, t_twist), t_bend));
    let shear = norm(f_s);
    let measures = BondMeasures {
        normal_force: f_r,
        shear_force: shear,
        bending_torque: norm(t_bend),
        twisting_torque: norm(t_twist),
        energy: 0.5 * f_r * f_r / k.normal
            + if k.shear > 0.0 {
                0.5 * shear * shear / k.shear
            } else {
                0.0
            }
            + 0.5 * k.bending * theta * theta
            + 0.5 * k.twisting * psi * psi,
    };
    (
        BondLoads {
            force_a: neg(force_b),
            torque_a,
            force_b,
            torque_b,
        },
        measures,
    )
}

/// Damping loads of a rotational bond (lab frame): normal, sliding, rolling and twisting.
pub fn rotational_damping(a: &BondEnd, b: &BondEnd, g: &RotationalDamping) -> BondLoads {
    let r_vec = sub(a.x, b.x);
    let r_hat = scale(r_vec, 1.0 / norm(r_vec));
    let dv = sub(a.v, b.v);
    let mut force_b = scale(r_hat, g.normal * dot(dv, r_hat));
    let tangential = |v: Vec3| sub(v, scale(r_hat, dot(v, r_hat)));
    let slip = sub(
        sub(tangential(a.v), tangential(b.v)),
        cross(scale(add(a.omega, b.omega), 0.5), r_vec),
    );
    let d = scale(slip, g.sliding);
    add_to(&mut force_b, d);
    let t_slide = scale(cross(r_vec, d), 0.5);
    let dw = sub(a.omega, b.omega);
    let t_roll = scale(cross(r_vec, cross(dw, r_hat)), 0.5 * g.rolling);
    let t_twist = scale(r_hat, 0.5 * g.twisting * dot(dw, r_hat));
    BondLoads {
        force_a: neg(force_b),
        torque_a: sub(sub(t_slide, t_roll), t_twist),
        force_b,
        torque_b: add(add(t_slide, t_roll), t_twist),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atan2_small_is_libm_atan2_to_two_ulp() {
        let mut worst: f64 = 0.0;
        for k in 0..20000 {
            // Ratios from 1e-12 to 1/32 (both sides of the series' range), both signs, x scaled.
            let t =
                10f64.powf(-12.0 + 10.5 * k as f64 / 20000.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
            for x in [1e-6, 0.37, 1.0, 250.0] {
                let (got, want) = (atan2_small(t * x, x), (t * x).atan2(x));
                worst = worst.max((got - want).abs() / (want.abs() * f64::EPSILON));
            }
        }
        assert!(worst <= 2.0, "{worst} ulp");
        for (y, x) in [
            (1.0, -1.0),
            (0.0, -2.0),
            (3.0, 0.0),
            (-1.0, 0.5),
            (0.0, 0.0),
        ] {
            assert_eq!(atan2_small(y, x), f64::atan2(y, x));
        }
    }

    /// At small deformation the law derives from its energy: F = −∂E/∂x, T = −∂E/∂φ (central
    /// differences; the non-conservative part of the LAMMPS law is second order).
    #[test]
    fn loads_are_energy_gradients_at_small_strain() {
        let k = RotationalStiffness {
            normal: 1000.0,
            shear: 300.0,
            twisting: 20.0,
            bending: 50.0,
        };
        let rest = [-0.6, 0.8, 0.0];
        let eps = 1e-3;
        let a0 = BondEnd {
            x: [-0.6 + 0.3 * eps, 0.8 - 0.2 * eps, 0.5 * eps],
            q: from_rotation_vector([0.4 * eps, -0.7 * eps, 0.2 * eps]),
            v: [0.0; 3],
            omega: [0.0; 3],
        };
        let b0 = BondEnd {
            x: [0.1 * eps, 0.2 * eps, -0.3 * eps],
            q: from_rotation_vector([-0.5 * eps, 0.3 * eps, 0.6 * eps]),
            v: [0.0; 3],
            omega: [0.0; 3],
        };
        let (loads, _) = rotational_elastic(&a0, &b0, rest, &k);
        let h = 1e-7;
        let energy = |a: &BondEnd, b: &BondEnd| rotational_elastic(a, b, rest, &k).1.energy;
        for c in 0..3 {
            let mut d = [0.0; 3];
            d[c] = h;
            let shift = |e: &BondEnd, s: f64| BondEnd {
                x: add(e.x, scale(d, s)),
                ..*e
            };
            let turn = |e: &BondEnd, s: f64| BondEnd {
                q: qmul(from_rotation_vector(scale(d, s)), e.q),
                ..*e
            };
            let fd = [
                -(energy(&shift(&a0, 1.0), &b0) - energy(&shift(&a0, -1.0), &b0)) / (2.0 * h),
                -(energy(&turn(&a0, 1.0), &b0) - energy(&turn(&a0, -1.0), &b0)) / (2.0 * h),
                -(energy(&a0, &shift(&b0, 1.0)) - energy(&a0, &shift(&b0, -1.0))) / (2.0 * h),
                -(energy(&a0, &turn(&b0, 1.0)) - energy(&a0, &turn(&b0, -1.0))) / (2.0 * h),
            ];
            let got = [
                loads.force_a[c],
                loads.torque_a[c],
                loads.force_b[c],
                loads.torque_b[c],
            ];
            for (g, f) in got.iter().zip(&fd) {
                // load scale: k_r r0 ε
                assert!(
                    (g - f).abs() < 1e-2 * 1000.0 * eps,
                    "component {c}: {g} vs −∂E = {f}"
                );
            }
        }
    }
}
