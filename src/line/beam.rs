//! The geometrically exact beam kernels: axial strain, material frames, the unified deformation
//! angle and the energies of a segment and of a joint, with exact gradients and Hessians.
//!
//! Kinematics (discrete Kirchhoff rod). A segment with edge e = x₁ − x₀ has tangent t = e/|e|
//! and a material frame (t, d₁, d₂). The frame is stored as one twist angle θ about t relative to
//! a reference director u: u is the last converged director parallel-transported onto the current
//! tangent, so the frame is an exact function of (e, θ) without small-angle shortcuts:
//!
//!   u  = P(t_ref → t) u_ref = u_ref + k × u_ref + k × (k × u_ref) / (1 + t_ref·t),  k = t_ref × t
//!   d₁ = cos θ u + sin θ (t × u),   d₂ = t × d₁.
//!
//! Unified deformation angle at a joint between frames R_a = [t_a d₁ₐ d₂ₐ] and R_b: the rotation
//! vector of the relative rotation Q = R_aᵀ R_b, in R_a's material components,
//!
//!   φ = log(Q) = f(c) · axial(Q − Qᵀ)/2,   c = (tr Q − 1)/2 = cos|φ|,   f(c) = acos c / √(1 − c²),
//!
//! φ₀ (along t) is twist, (φ₁, φ₂) is bending. Every angular distortion enters the model through
//! this one angle. Energies (hyperelastic, strain based):
//!
//!   segment: W_s = ½ E A l₀ ε²,  ε = |e|/l₀ − 1
//!   joint:   W_j = ½ [G J (φ₀ − φ₀⁰)² + E I ((φ₁ − φ₁⁰)² + (φ₂ − φ₂⁰)²)] / l̄,
//!
//! with φ⁰ the angle of the stress-free reference and l̄ the joint's Voronoi length. Moments
//! M_t = G J (φ₀ − φ₀⁰)/l̄, M_b = E I (φ_b − φ_b⁰)/l̄.

use crate::math::ad::{Dual2, Real};
use crate::math::vector::{
    add, constant, cross, cross_const, dot, dot_const, norm, scale, sub, Vec3,
};

/// Tangent and first director of a segment at the last converged state (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub t: [f64; 3],
    pub u: [f64; 3],
}

/// A material frame (t, d₁, d₂) in the scalar type `T` (`f64`, or duals for derivatives).
pub type Frame<T> = [Vec3<T>; 3];

/// Parallel transport of `u_ref` (⊥ `t_ref`) onto the tangent `t`: the rotation about t_ref × t
/// that takes t_ref to t.
pub fn transport<T: Real>(t: Vec3<T>, reference: &Reference) -> Vec3<T> {
    // k = t_ref × t = −(t × t_ref)
    let k = scale(cross_const(t, reference.t), T::cst(-1.0));
    let c = dot_const(t, reference.t);
    let k_u = cross_const(k, reference.u);
    let k_k_u = cross(k, k_u);
    add(
        add(constant(reference.u), k_u),
        scale(k_k_u, (c + 1.0).recip()),
    )
}

/// Material frame of a segment with edge vector `e` and twist `theta` about its tangent.
pub fn material_frame<T: Real>(e: Vec3<T>, theta: T, reference: &Reference) -> Frame<T> {
    let inv_len = dot(e, e).sqrt().recip();
    let t = scale(e, inv_len);
    let u = transport(t, reference);
    let w = cross(t, u);
    let (cos, sin) = (theta.cos(), theta.sin());
    let d1 = add(scale(u, cos), scale(w, sin));
    let d2 = sub(scale(w, cos), scale(u, sin));
    [t, d1, d2]
}

/// f(c) = acos(c)/√(1 − c²) with f' and f'', smooth through c = 1 (zero rotation): a power series
/// in x = 1 − c there, f = Σ 2ⁿ (n!)² / (2n+1)! xⁿ.
fn angle_over_sine(c: f64) -> (f64, f64, f64) {
    let x = 1.0 - c;
    if x < 0.1 {
        let (mut f, mut df_dx, mut d2f_dx2) = (0.0, 0.0, 0.0);
        let mut a = 1.0; // a_n
        let mut xn = 1.0; // xⁿ
        let (mut xn1, mut xn2) = (0.0, 0.0); // xⁿ⁻¹, xⁿ⁻²
        for n in 0..24 {
            let nf = n as f64;
            f += a * xn;
            df_dx += a * nf * xn1;
            d2f_dx2 += a * nf * (nf - 1.0) * xn2;
            xn2 = xn1;
            xn1 = xn;
            xn *= x;
            a *= 2.0 * (nf + 1.0) * (nf + 1.0) / ((2.0 * nf + 2.0) * (2.0 * nf + 3.0));
        }
        (f, -df_dx, d2f_dx2)
    } else {
        let s2 = 1.0 - c * c;
        let f = c.acos() / s2.sqrt();
        let df = (c * f - 1.0) / s2;
        let d2f = (f + 3.0 * c * df) / s2;
        (f, df, d2f)
    }
}

/// The unified deformation angle φ = log(R_aᵀ R_b) in R_a's material components (twist, bend₁, bend₂).
pub fn unified_angle<T: Real>(a: &Frame<T>, b: &Frame<T>) -> Vec3<T> {
    log_of_relative_rotation(|i, j| dot(a[i], b[j]))
}

/// The unified angle of two frames that depend on disjoint inputs (a on inputs 0–3, b on 4–7),
/// with the products Q_ij = a_i · b_j formed block-wise.
pub fn unified_angle_disjoint(a: &Frame<Dual2<4>>, b: &Frame<Dual2<4>>) -> Vec3<Dual2<8>> {
    log_of_relative_rotation(|i, j| {
        let (ai, bj) = (&a[i], &b[j]);
        let mut q = Dual2::<8>::cst(0.0);
        for k in 0..3 {
            q.add_disjoint_product(&ai[k], &bj[k]);
        }
        q
    })
}

/// φ = f(c) · axial(Q − Qᵀ)/2 from the entries Q_ij = q(i, j) of the relative rotation.
fn log_of_relative_rotation<T: Real>(q: impl Fn(usize, usize) -> T) -> Vec3<T> {
    let trace = q(0, 0) + q(1, 1) + q(2, 2);
    let c = (trace + -1.0) * 0.5;
    let (f0, f1, f2) = angle_over_sine(c.val());
    let f = c.apply(f0, f1, f2);
    let half_skew = [
        (q(2, 1) - q(1, 2)) * 0.5,
        (q(0, 2) - q(2, 0)) * 0.5,
        (q(1, 0) - q(0, 1)) * 0.5,
    ];
    scale(half_skew, f)
}

/// Stiffnesses and rest angle of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLaw {
    /// G J / l̄ (N·m/rad).
    pub twist_stiffness: f64,
    /// E I / l̄ (N·m/rad).
    pub bend_stiffness: f64,
    /// φ⁰ of the stress-free state (rad, material components).
    pub rest_angle: [f64; 3],
}

impl JointLaw {
    /// W_j = ½ Σ k_c (φ_c − φ_c⁰)², k = (k_t, k_b, k_b).
    pub fn energy<T: Real>(&self, phi: &Vec3<T>) -> T {
        let k = [
            self.twist_stiffness,
            self.bend_stiffness,
            self.bend_stiffness,
        ];
        let mut w = T::cst(0.0);
        for c in 0..3 {
            let d = phi[c] + -self.rest_angle[c];
            w = w + (d * d) * (0.5 * k[c]);
        }
        w
    }

    /// Moment (M_t, M_b1, M_b2) in material components (N·m).
    pub fn moment(&self, phi: [f64; 3]) -> [f64; 3] {
        let k = [
            self.twist_stiffness,
            self.bend_stiffness,
            self.bend_stiffness,
        ];
        [0, 1, 2].map(|c| k[c] * (phi[c] - self.rest_angle[c]))
    }
}

/// Plain-value frame (no derivatives).
pub fn frame_value(e: [f64; 3], theta: f64, reference: &Reference) -> [[f64; 3]; 3] {
    material_frame(e, theta, reference)
}

/// Plain-value unified angle between two frames given as plain vectors.
pub fn angle_value(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [f64; 3] {
    unified_angle(a, b)
}

/// Axial segment energy W = ½ E A l₀ ε², with gradient and Hessian with respect to the edge e.
pub fn stretch(
    e: [f64; 3],
    rest_length: f64,
    axial_stiffness: f64,
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let len = norm(e);
    let strain = len / rest_length - 1.0;
    let t = e.map(|c| c / len);
    let force = axial_stiffness * strain; // N = E A ε
    let energy = 0.5 * axial_stiffness * rest_length * strain * strain;
    let grad = t.map(|c| force * c);
    let mut hess = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let delta = if i == j { 1.0 } else { 0.0 };
            hess[i][j] =
                axial_stiffness / rest_length * t[i] * t[j] + force / len * (delta - t[i] * t[j]);
        }
    }
    (energy, grad, hess)
}

/// Parallel transport of a plain director (used to carry references forward).
pub fn transport_value(t: [f64; 3], reference: &Reference) -> [f64; 3] {
    transport(t, reference)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(axis: [f64; 3], angle: f64, v: [f64; 3]) -> [f64; 3] {
        let k = crate::math::vector::unit(axis);
        let (s, c) = angle.sin_cos();
        let kv = cross(k, v);
        let kd = dot(k, v);
        [0, 1, 2].map(|i| v[i] * c + kv[i] * s + k[i] * kd * (1.0 - c))
    }

    #[test]
    fn unified_angle_of_pure_twist_and_pure_bend() {
        let r = Reference {
            t: [1.0, 0.0, 0.0],
            u: [0.0, 1.0, 0.0],
        };
        let a = frame_value([1.0, 0.0, 0.0], 0.0, &r);
        // pure twist 0.3 rad
        let b = frame_value([1.0, 0.0, 0.0], 0.3, &r);
        let phi = angle_value(&a, &b);
        assert!((phi[0] - 0.3).abs() < 1e-14 && phi[1].abs() < 1e-14 && phi[2].abs() < 1e-14);
        // pure bend: tangent turned by 1.2 rad about z (= d2 of frame a): no twist
        let e = rot([0.0, 0.0, 1.0], 1.2, [1.0, 0.0, 0.0]);
        let b = frame_value(e, 0.0, &r);
        let phi = angle_value(&a, &b);
        assert!(phi[0].abs() < 1e-14, "{phi:?}");
        assert!(
            (phi[2] - 1.2).abs() < 1e-13 && phi[1].abs() < 1e-14,
            "{phi:?}"
        );
        // a rigid rotation of both frames leaves φ unchanged (objectivity)
        let rr = |v: [f64; 3]| rot([0.3, -0.5, 0.8], 2.1, v);
        let (ar, br) = (a.map(rr), b.map(rr));
        let phi_r = angle_value(&ar, &br);
        for c in 0..3 {
            assert!((phi_r[c] - phi[c]).abs() < 1e-13);
        }
    }

    #[test]
    fn angle_over_sine_is_smooth_across_the_series_switch() {
        for c in [0.9 - 1e-9, 0.9 + 1e-9, 0.5, 0.999, 1.0] {
            let (f, df, d2f) = angle_over_sine(c);
            let h = 1e-5;
            let fd = (angle_over_sine(c + h).0 - angle_over_sine(c - h).0) / (2.0 * h);
            let fd2 = (angle_over_sine(c + h).1 - angle_over_sine(c - h).1) / (2.0 * h);
            if c < 1.0 - h {
                assert!(
                    (df - fd).abs() < 1e-6 * df.abs().max(1.0),
                    "{c}: {df} vs {fd}"
                );
                assert!(
                    (d2f - fd2).abs() < 1e-5 * d2f.abs().max(1.0),
                    "{c}: {d2f} vs {fd2}"
                );
            }
            assert!(
                (f - if c < 1.0 {
                    c.acos() / (1.0 - c * c).sqrt()
                } else {
                    1.0
                })
                .abs()
                    < 1e-12
            );
        }
    }

    #[test]
    fn stretch_gradient_and_hessian_match_finite_differences() {
        let e = [0.3, -0.2, 1.1];
        let (l0, ea) = (0.9, 7.0);
        let (_, g, h) = stretch(e, l0, ea);
        let step = 1e-6;
        for i in 0..3 {
            let mut ep = e;
            let mut em = e;
            ep[i] += step;
            em[i] -= step;
            let (wp, gp, _) = stretch(ep, l0, ea);
            let (wm, gm, _) = stretch(em, l0, ea);
            assert!((g[i] - (wp - wm) / (2.0 * step)).abs() < 1e-7);
            for j in 0..3 {
                assert!((h[j][i] - (gp[j] - gm[j]) / (2.0 * step)).abs() < 1e-6);
            }
        }
    }
}
