//! The bond law of LAMMPS `bond_style bpm/rotational` (22 Jul 2025), term by term, with its
//! quirks: every elastic term is built in the body frame of end b (the larger LAMMPS tag), the
//! bond-aligned frame is the shortest arc from ẑ (degenerate for a bond along −ẑ), and the
//! damping is evaluated in the lab frame. Here the elastic terms are those same vectors rotated
//! into the lab frame (one quaternion product and one rotation instead of two rotation matrices
//! and three quaternion products; [`rotational_elastic`]). Source: the LAMMPS documentation of the bond style,
//! <https://docs.lammps.org/bond_bpm_rotational.html> (normal law, break criterion, smoothing,
//! and the damping in one line) and the papers it cites (Wang 2009; Wang & Mora 2009; Wang,
//! Alonso-Marroquin & Guo 2015); the shear, bending and twisting kinematics and the damping terms
//! are written out here as LAMMPS 22 Jul 2025 update 4 computes them, checked against that build
//! on the 31 two-body states of `tests/data/bpm_rotational_twobody_lammps22Jul2025.json`.
//!
//! With k_r = EA/L, k_s = 12EI/L³, k_b = EI/L, k_t = GJ/L a chain of these bonds is a cubic
//! Hermite (Euler–Bernoulli) beam at small strain: shear force k_s(δ − L(θ_a + θ_b)/2), end
//! moments (L/2)·shear ± k_b(θ_a − θ_b).

use super::bond::{BondAxis, BondEnd, BondLoads, BondMeasures};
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
#[inline(always)]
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
/// frame, all orientations the identity then), for the current bond `axis` = x_a − x_b.
///
/// LAMMPS builds every term in the body frame of b and in a bond-aligned frame m (the shortest
/// arc from ẑ to the bond direction ρ̂ seen by b). Rotated into the lab frame the same terms are
/// (r = |x_a − x_b|, r̂ the bond direction, ê = R(q_b) R(m) ẑ the image of m's ẑ, = r̂ except in
/// the degenerate case of [`bond_frame_axis`]):
/// - normal: F_r = k_r (r − r₀) along r̂;
/// - shear from the change of bond direction relative to b: r₀' = R(q_b) r₀, n = r₀' × r,
///   γ = atan2(|n|, r₀'·r) (LAMMPS's arccos(r̂₀·ρ̂), without its √ε round-off at small angles),
///   t̂ = n/|n|, ŝ = t̂ × r̂ (LAMMPS's unit(ρ × (ρ × r₀))): F_s = k_s r γ ŝ, T_s = ½ k_s r² γ t̂;
/// - relative rotation q_a ⊗ q_b* = [w, v] (lab; LAMMPS's m* q_b* q_a m = [w, R(q_b m)ᵀ v]):
///   z = ê·v, v_⊥ = v − z ê, twist ψ = 2 atan2(|z|, w) sign z, bend θ = 2 atan2(|v_⊥|, √(w² +
///   z²)); the bending plane (m's [cos φ, sin φ, 0] and [sin φ, −cos φ, 0]) e₁ = (z v_⊥ + w v ×
///   ê)/d, e₂ = (z v × ê − w v_⊥)/d, d = √((w² + z²)|v_⊥|²) (for w = z = 0: z = 0, w = 1);
///   F_s += −½ k_s r θ e₁, T_s += ¼ k_s r² θ e₂, T_bend = −k_b θ e₂, T_twist = k_t ψ ê;
/// - loads: F_b = F_r r̂ + F_s, F_a = −F_b, T_b = T_s + T_twist + T_bend, T_a = T_s − T_twist −
///   T_bend.
#[inline(always)]
pub fn rotational_elastic(
    a: &BondEnd,
    b: &BondEnd,
    axis: &BondAxis,
    rest: Vec3,
    k: &RotationalStiffness,
) -> (BondLoads, BondMeasures) {
    let (r_vec, r, r_hat) = (axis.vector, axis.length, axis.unit);

    // 1. Normal force.
    let f_r = k.normal * (r - norm(rest));

    // 2. Shear from the change of bond direction relative to b.
    let rest_lab = rotate(b.q, rest);
    let n = cross(rest_lab, r_vec);
    let n_len = norm(n);
    let gamma = atan2_small(n_len, dot(rest_lab, r_vec));
    let t_hat = if n_len > 0.0 {
        scale(n, 1.0 / n_len)
    } else {
        [0.0; 3]
    };
    let shear_rate = k.shear * r * gamma;
    let mut f_s = scale(cross(t_hat, r_hat), shear_rate);
    let mut t_s = scale(t_hat, 0.5 * shear_rate * r);

    // 3. Twist and bending from the relative rotation of a w.r.t. b.
    let [w, vx, vy, vz] = qmul(a.q, qconj(b.q));
    let v = [vx, vy, vz];
    let (psi, theta, e, e1, e2) = match bond_frame_axis(b.q, axis) {
        None => (0.0, 0.0, [0.0; 3], [0.0; 3], [0.0; 3]),
        Some(e) => {
            let z = dot(e, v);
            let v_perp = sub(v, scale(e, z));
            let wz = w * w + z * z;
            let xy = dot(v_perp, v_perp);
            let psi = if z == 0.0 || wz == 0.0 {
                0.0
            } else {
                (2.0 * atan2_small(z.abs(), w)).copysign(z)
            };
            let theta = 2.0 * atan2_small(xy.sqrt(), wz.sqrt());
            let (e1, e2) = if xy == 0.0 {
                ([0.0; 3], [0.0; 3])
            } else {
                let (z, w, d) = if wz == 0.0 {
                    (0.0, 1.0, xy.sqrt())
                } else {
                    (z, w, (wz * xy).sqrt())
                };
                let v_x_e = cross(v, e);
                let inv_d = 1.0 / d;
                (
                    scale(add(scale(v_perp, z), scale(v_x_e, w)), inv_d),
                    scale(sub(scale(v_x_e, z), scale(v_perp, w)), inv_d),
                )
            };
            (psi, theta, e, e1, e2)
        }
    };
    add_to(&mut f_s, scale(e1, -0.5 * k.shear * r * theta));
    add_to(&mut t_s, scale(e2, 0.25 * k.shear * r * r * theta));
    let bending = k.bending * theta;
    let twisting = k.twisting * psi;
    let t_bend = scale(e2, -bending);
    let t_twist = scale(e, twisting);

    // 4. Loads on both ends.
    let force_b = add(scale(r_hat, f_r), f_s);
    let torque_b = add(add(t_s, t_twist), t_bend);
    let torque_a = sub(sub(t_s, t_twist), t_bend);
    let shear = norm(f_s);
    let measures = BondMeasures {
        normal_force: f_r,
        shear_force: shear,
        bending_torque: bending.abs(),
        twisting_torque: twisting.abs(),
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

/// The lab-frame image ê of the ẑ axis of LAMMPS's bond-aligned frame m, the shortest arc from
/// ẑ to ρ̂ = R(q_b)ᵀ r̂: r̂ itself, except where that arc is undefined, ρ̂_x = ρ̂_y = 0 exactly.
/// There LAMMPS's m is a multiple of the identity, so ê = R(q_b) ẑ, when ρ̂_z > −1, and the zero
/// quaternion when ρ̂_z ≤ −1 (`None`; quirk: a bond exactly along −ẑ of b has no twist or
/// bending terms). ρ̂ is only formed (as LAMMPS does) when r̂ is within 10⁻⁹ of ±R(q_b) ẑ.
#[inline(always)]
pub fn bond_frame_axis(q_b: Quat, axis: &BondAxis) -> Option<Vec3> {
    let [w, x, y, z] = q_b;
    let b_z = [
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    ];
    if dot(b_z, axis.unit).abs() < 1.0 - 1e-9 {
        return Some(axis.unit);
    }
    let rho = mat_t_vec(&rotation_matrix(q_b), axis.vector);
    let inv_r = 1.0 / axis.length;
    let (px, py, pz) = (rho[0] * inv_r, rho[1] * inv_r, rho[2] * inv_r);
    if px * px + py * py > 0.0 {
        Some(axis.unit)
    } else if 1.0 + pz > 0.0 {
        Some(b_z)
    } else {
        None
    }
}

/// Damping loads of a rotational bond (lab frame), with r = x_a − x_b = `axis`:
/// normal F = γ_n ((v_a − v_b)·r̂) r̂, sliding F = γ_s ((v_a − v_b)_t − ½(ω_a + ω_b) × r) with
/// T = ½ r × F on each end, rolling T = ±½ γ_r r × ((ω_a − ω_b) × r̂), twisting
/// T = ±½ γ_t ((ω_a − ω_b)·r̂) r̂; the force on b, −F on a.
#[inline(always)]
pub fn rotational_damping(
    a: &BondEnd,
    b: &BondEnd,
    axis: &BondAxis,
    g: &RotationalDamping,
) -> BondLoads {
    let (r_vec, r_hat) = (axis.vector, axis.unit);
    let dv = sub(a.v, b.v);
    let dv_n = dot(dv, r_hat);
    let mut force_b = scale(r_hat, g.normal * dv_n);
    let slip = sub(
        sub(dv, scale(r_hat, dv_n)),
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

    #[test]
    fn bond_frame_axis_is_the_bond_but_where_lammps_frame_degenerates() {
        let at = |x: Vec3| BondEnd {
            x,
            q: IDENTITY,
            v: [0.0; 3],
            omega: [0.0; 3],
        };
        let axis = |x: Vec3| BondAxis::between(&at(x), &at([0.0; 3]));
        let oblique = axis([-0.6, 0.8, 0.3]);
        let turned = from_rotation_vector([0.1, -0.2, 0.3]);
        assert_eq!(bond_frame_axis(turned, &oblique), Some(oblique.unit));
        // Along −ẑ of b (also after b turned about its ẑ): LAMMPS's zero quaternion.
        let down = axis([0.0, 0.0, -1.0]);
        assert_eq!(bond_frame_axis(IDENTITY, &down), None);
        assert_eq!(
            bond_frame_axis(from_rotation_vector([0.0, 0.0, 0.4]), &down),
            None
        );
        // Along +ẑ of b: m is the identity, its ẑ is b's.
        let up = axis([0.0, 0.0, 2.0]);
        assert_eq!(bond_frame_axis(IDENTITY, &up), Some([0.0, 0.0, 1.0]));
        // Near −ẑ but not on it: the bond.
        let near = axis([1e-6, 0.0, -1.0]);
        assert_eq!(bond_frame_axis(IDENTITY, &near), Some(near.unit));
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
        let elastic =
            |a: &BondEnd, b: &BondEnd| rotational_elastic(a, b, &BondAxis::between(a, b), rest, &k);
        let (loads, _) = elastic(&a0, &b0);
        let h = 1e-7;
        let energy = |a: &BondEnd, b: &BondEnd| elastic(a, b).1.energy;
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
