//! The geometrically exact beam kernels: axial strain, material frames, the unified deformation
//! angle and the energies of a segment and of a joint, with exact gradients and Hessians.
//!
//! Kinematics (discrete Kirchhoff rod). A segment with edge e = x₁ − x₀ has tangent t = e/|e|
//! and a material frame (t, d₁, d₂). The frame is stored as one twist angle θ about t relative to
//! a reference director u: u is the last converged director parallel-transported onto the current
//! tangent, so the frame is an exact function of (e, θ) without small-angle shortcuts:
//!
//!   u  = P(t_ref → t) u_ref = u_ref − (u_ref·t)/(1 + t_ref·t) (t_ref + t)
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
//!
//! Derivatives, in closed form on plain `f64` stack arrays: [`stretch`] by hand; a segment's frame
//! with its first and second derivatives in (e, θ) by [`FrameJet::segment`]; the joint energy's
//! gradient and Hessian in its 8 inputs by [`joint_jet`], the chain rule through the four
//! invariants (c, s) of Q, which are bilinear in the two frames. The forward-AD evaluation of the
//! same energy (`Dual2<8>` over the joint inputs, `unified_angle_disjoint`) is the test oracle.

use crate::math::ad::Real;
use crate::math::vector::{add, constant, cross, dot, dot_const, norm, scale, sub, Vec3};

/// Tangent and first director of a segment at the last converged state (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub t: [f64; 3],
    pub u: [f64; 3],
}

/// A material frame (t, d₁, d₂) in the scalar type `T` (`f64`, or duals for derivatives).
pub type Frame<T> = [Vec3<T>; 3];

/// Parallel transport of `u_ref` (⊥ `t_ref`) onto the tangent `t`: the rotation about t_ref × t
/// that takes t_ref to t, in its rational form
///
///   u = u_ref − σ (t_ref + t),   σ = (u_ref·t) / (1 + t_ref·t).
pub fn transport<T: Real>(t: Vec3<T>, reference: &Reference) -> Vec3<T> {
    let sigma = dot_const(t, reference.u) * (dot_const(t, reference.t) + 1.0).recip();
    sub(
        constant(reference.u),
        scale(add(constant(reference.t), t), sigma),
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

/// A segment's material frame (t, d₁, d₂) with its derivatives in the segment's 4 inputs
/// x = (e₀, e₁, e₂, θ): `value[i]` is frame vector i, `first[i][p]` = ∂`value[i]`/∂x_p and
/// `second[i][p][q]` = ∂²`value[i]`/∂x_p∂x_q (symmetric, both triangles; zero unless asked for).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameJet {
    pub value: [Vec3; 3],
    pub first: [[Vec3; 4]; 3],
    pub second: [[[Vec3; 4]; 4]; 3],
}

impl FrameJet {
    pub const ZERO: FrameJet = FrameJet {
        value: [[0.0; 3]; 3],
        first: [[[0.0; 3]; 4]; 3],
        second: [[[[0.0; 3]; 4]; 4]; 3],
    };

    /// The frame of a segment with edge `e` and twist `theta` (values as [`material_frame`]),
    /// its first derivatives and, with `second`, its second derivatives, in closed form:
    ///
    ///   ∂t/∂e_k = (ê_k − t t_k)/ℓ,  ∂²t/∂e_k∂e_l = (3 t t_k t_l − ê_l t_k − ê_k t_l − δ_kl t)/ℓ²,
    ///   u = u_ref − σ s,  s = t_ref + t,  σ = (u_ref·t)/(1 + t_ref·t),  ∇σ = (u_ref − σ t_ref)/(1 + t_ref·t),
    ///   δu = −(∇σ·δt) s − σ δt,
    ///   δ²u = (∇σ·δt₁ t_ref·δt₂ + t_ref·δt₁ ∇σ·δt₂)/(1 + t_ref·t) s − ∇σ·δt₁ δt₂ − ∇σ·δt₂ δt₁
    ///         − (∇σ·δ²t) s − σ δ²t,
    ///   w = t × u,  d₁ = cos θ u + sin θ w,  d₂ = cos θ w − sin θ u,
    ///   ∂d₁/∂θ = d₂,  ∂d₂/∂θ = −d₁.
    pub fn segment(&mut self, e: Vec3, theta: f64, reference: &Reference, second: bool) {
        let (t_ref, u_ref) = (reference.t, reference.u);
        let inv_len = dot(e, e).sqrt().recip();
        let t = scale(e, inv_len);
        let inv_d = (dot(t, t_ref) + 1.0).recip();
        let sigma = dot(t, u_ref) * inv_d;
        let s = add(t_ref, t);
        let u = sub(u_ref, scale(s, sigma));
        let w = cross(t, u);
        let (sin, cos) = theta.sin_cos();
        let d1 = add(scale(u, cos), scale(w, sin));
        let d2 = sub(scale(w, cos), scale(u, sin));
        self.value = [t, d1, d2];
        let grad_sigma = scale(sub(u_ref, scale(t_ref, sigma)), inv_d);
        // δu for a change δt of the tangent
        let du_of = |dt: Vec3| sub(scale(s, -dot(grad_sigma, dt)), scale(dt, sigma));
        let dt: [Vec3; 3] =
            std::array::from_fn(|k| std::array::from_fn(|i| (delta(i, k) - t[i] * t[k]) * inv_len));
        let du = dt.map(du_of);
        let dw: [Vec3; 3] = std::array::from_fn(|k| add(cross(dt[k], u), cross(t, du[k])));
        for k in 0..3 {
            self.first[0][k] = dt[k];
            self.first[1][k] = add(scale(du[k], cos), scale(dw[k], sin));
            self.first[2][k] = sub(scale(dw[k], cos), scale(du[k], sin));
        }
        self.first[0][3] = [0.0; 3];
        self.first[1][3] = d2;
        self.first[2][3] = scale(d1, -1.0);
        if !second {
            return;
        }
        let inv_len2 = inv_len * inv_len;
        for k in 0..3 {
            for l in k..3 {
                let ddt: Vec3 = std::array::from_fn(|i| {
                    (3.0 * t[i] * t[k] * t[l]
                        - delta(i, l) * t[k]
                        - delta(i, k) * t[l]
                        - delta(k, l) * t[i])
                        * inv_len2
                });
                let (gk, gl) = (dot(grad_sigma, dt[k]), dot(grad_sigma, dt[l]));
                let hess_sigma = -(gk * dot(t_ref, dt[l]) + dot(t_ref, dt[k]) * gl) * inv_d;
                let ddu = add(
                    sub(
                        scale(s, -hess_sigma),
                        add(scale(dt[l], gk), scale(dt[k], gl)),
                    ),
                    du_of(ddt),
                );
                let ddw = add(
                    add(cross(ddt, u), cross(t, ddu)),
                    add(cross(dt[k], du[l]), cross(dt[l], du[k])),
                );
                let dd = [
                    ddt,
                    add(scale(ddu, cos), scale(ddw, sin)),
                    sub(scale(ddw, cos), scale(ddu, sin)),
                ];
                for i in 0..3 {
                    self.second[i][k][l] = dd[i];
                    self.second[i][l][k] = dd[i];
                }
            }
            // ∂²d₁/∂e_k∂θ = ∂d₂/∂e_k, ∂²d₂/∂e_k∂θ = −∂d₁/∂e_k
            let mixed = [[0.0; 3], self.first[2][k], scale(self.first[1][k], -1.0)];
            for i in 0..3 {
                self.second[i][k][3] = mixed[i];
                self.second[i][3][k] = mixed[i];
            }
        }
        self.second[0][3][3] = [0.0; 3];
        self.second[1][3][3] = scale(d1, -1.0);
        self.second[2][3][3] = scale(d2, -1.0);
    }

    /// The frame of a clamp: its tangent fixed, twisted by `theta` about it (values as
    /// [`material_frame`]); only the twist input 3 has derivatives.
    pub fn clamp_frame(&mut self, theta: f64, reference: &Reference) {
        let [t, d1, d2] = material_frame(reference.t, theta, reference);
        *self = FrameJet::ZERO;
        self.value = [t, d1, d2];
        self.first[1][3] = d2;
        self.first[2][3] = scale(d1, -1.0);
        self.second[1][3][3] = scale(d1, -1.0);
        self.second[2][3][3] = scale(d2, -1.0);
    }
}

fn delta(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        0.0
    }
}

/// Coefficients a_n = 2ⁿ (n!)² / (2n+1)! of the series f = Σ a_n xⁿ, x = 1 − c
/// (a₀ = 1, a_{n+1} = a_n (n+1)/(2n+3)); 24 terms reach round-off for x < 0.1.
const ANGLE_SERIES: [f64; 24] = {
    let mut a = [0.0; 24];
    a[0] = 1.0;
    let mut n = 0;
    while n < 23 {
        a[n + 1] = a[n] * (n as f64 + 1.0) / (2.0 * n as f64 + 3.0);
        n += 1;
    }
    a
};

/// f(c) = acos(c)/√(1 − c²) with f' and f'', smooth through c = 1 (zero rotation): there the
/// power series [`ANGLE_SERIES`] in x = 1 − c, evaluated with its derivatives by Horner's rule.
fn angle_over_sine(c: f64) -> (f64, f64, f64) {
    let x = 1.0 - c;
    if x < 0.1 {
        // p, p′ and p″/2 by Horner's rule
        let (mut f, mut df_dx, mut half_d2f_dx2) = (0.0, 0.0, 0.0);
        for &a in ANGLE_SERIES.iter().rev() {
            half_d2f_dx2 = half_d2f_dx2 * x + df_dx;
            df_dx = df_dx * x + f;
            f = f * x + a;
        }
        (f, -df_dx, 2.0 * half_d2f_dx2)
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
/// with the products Q_ij = a_i · b_j formed block-wise (the AD oracle of [`joint_jet`]).
#[cfg(test)]
pub fn unified_angle_disjoint(
    a: &Frame<crate::math::ad::Dual2<4>>,
    b: &Frame<crate::math::ad::Dual2<4>>,
) -> Vec3<crate::math::ad::Dual2<8>> {
    use crate::math::ad::Dual2;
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

/// A joint's energy with its gradient and (when asked for) Hessian in the joint's 8 inputs
/// (eₐ, θₐ, e_b, θ_b).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointJet {
    pub energy: f64,
    pub gradient: [f64; 8],
    pub hessian: [[f64; 8]; 8],
}

/// The joint energy κ W_j(φ) of frames `a` (inputs 0–3) and `b` (inputs 4–7), κ the joint's
/// integrity, and its exact derivatives by the chain rule through the four invariants
/// y = (c, s) of Q = R_aᵀ R_b, Q_ij = a_i·b_j:
///
///   c = (tr Q − 1)/2,  s = axial(Q − Qᵀ)/2,  φ = f(c) s,
///   W_s = f m,  W_c = f′ m·s,  m = κ K (φ − φ⁰),
///   W_ss = κ f² K,  W_cs = f′ (κ f K s + m),  W_cc = κ f′² sᵀK s + f″ m·s,
///
/// and, since y is linear in Q, Σ_k W_y_k ∇²y_k = ∇²Z with Z = Σ_ij M_ij Q_ij = W_y·y + const,
/// M = ½ W_c I + ½ skew(W_s), skew(w) v = w × v:
///
///   ∇W = ∇Z,  ∇²W = Jᵀ W_yy J + ∇²Z,  J = ∂y/∂x,
///   ∂²Z/∂xₐ² = Σ_i ∂²a_i · B_i,  ∂²Z/∂x_b² = Σ_j A_j · ∂²b_j,  ∂²Z/∂xₐ∂x_b = Σ_ij M_ij ∂a_i · ∂b_j,
///   B_i = Σ_j M_ij b_j,  A_j = Σ_i M_ij a_i.
///
/// Plain `f64` on stack arrays; the values (φ, energy) are those of [`unified_angle`] and
/// [`JointLaw::energy`]. `hessian` is zero unless `tangent`.
pub fn joint_jet(
    law: &JointLaw,
    integrity: f64,
    a: &FrameJet,
    b: &FrameJet,
    tangent: bool,
) -> JointJet {
    let (av, bv) = (&a.value, &b.value);
    let q: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| dot(av[i], bv[j])));
    let c = (q[0][0] + q[1][1] + q[2][2] + -1.0) * 0.5;
    let half_skew = [
        (q[2][1] - q[1][2]) * 0.5,
        (q[0][2] - q[2][0]) * 0.5,
        (q[1][0] - q[0][1]) * 0.5,
    ];
    let (f, df, d2f) = angle_over_sine(c);
    let phi = half_skew.map(|sk| sk * f);
    let energy = law.energy(&phi) * integrity;
    let stiffness = [
        integrity * law.twist_stiffness,
        integrity * law.bend_stiffness,
        integrity * law.bend_stiffness,
    ];
    let moment: [f64; 3] = std::array::from_fn(|k| stiffness[k] * (phi[k] - law.rest_angle[k]));
    let w_s = moment.map(|m| m * f);
    let w_c = df * dot(moment, half_skew);
    // M_ij with Σ_ij M_ij Q_ij = W_c c + W_s·s (up to a constant)
    let m = [
        [0.5 * w_c, -0.5 * w_s[2], 0.5 * w_s[1]],
        [0.5 * w_s[2], 0.5 * w_c, -0.5 * w_s[0]],
        [-0.5 * w_s[1], 0.5 * w_s[0], 0.5 * w_c],
    ];
    let weighted_b: [Vec3; 3] = std::array::from_fn(|i| combine(&m[i], bv));
    let weighted_a: [Vec3; 3] = std::array::from_fn(|j| combine(&[m[0][j], m[1][j], m[2][j]], av));
    let mut jet = JointJet {
        energy,
        gradient: [0.0; 8],
        hessian: [[0.0; 8]; 8],
    };
    for p in 0..4 {
        jet.gradient[p] = dot(a.first[0][p], weighted_b[0])
            + dot(a.first[1][p], weighted_b[1])
            + dot(a.first[2][p], weighted_b[2]);
        jet.gradient[4 + p] = dot(weighted_a[0], b.first[0][p])
            + dot(weighted_a[1], b.first[1][p])
            + dot(weighted_a[2], b.first[2][p]);
    }
    if !tangent {
        return jet;
    }
    // J = ∂(c, s)/∂x through ∂Q_ij = ∂a_i·b_j + a_i·∂b_j; jac[x] = ∂y/∂x
    let mut jac = [[0.0; 4]; 8];
    for p in 0..4 {
        let da: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| dot(a.first[i][p], bv[j])));
        let db: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| dot(av[i], b.first[j][p])));
        for (col, dq) in [(p, da), (4 + p, db)] {
            jac[col] = [
                (dq[0][0] + dq[1][1] + dq[2][2]) * 0.5,
                (dq[2][1] - dq[1][2]) * 0.5,
                (dq[0][2] - dq[2][0]) * 0.5,
                (dq[1][0] - dq[0][1]) * 0.5,
            ];
        }
    }
    let w_cc = df * df * dot(half_skew, [0, 1, 2].map(|k| stiffness[k] * half_skew[k]))
        + d2f * dot(moment, half_skew);
    let w_cs: [f64; 3] =
        std::array::from_fn(|k| df * (f * stiffness[k] * half_skew[k] + moment[k]));
    let w_ss = stiffness.map(|k| f * f * k);
    // Jᵀ W_yy J, W_yy = [[W_cc, W_csᵀ], [W_cs, diag W_ss]]
    let w_jac: [[f64; 4]; 8] = jac.map(|j| {
        [
            w_cc * j[0] + w_cs[0] * j[1] + w_cs[1] * j[2] + w_cs[2] * j[3],
            w_cs[0] * j[0] + w_ss[0] * j[1],
            w_cs[1] * j[0] + w_ss[1] * j[2],
            w_cs[2] * j[0] + w_ss[2] * j[3],
        ]
    });
    let h = &mut jet.hessian;
    for r in 0..8 {
        for col in r..8 {
            let (j, w) = (&jac[r], &w_jac[col]);
            h[r][col] = j[0] * w[0] + j[1] * w[1] + j[2] * w[2] + j[3] * w[3];
        }
    }
    // ∇²Z
    for p in 0..4 {
        for qq in p..4 {
            let (sa, sb) = (&a.second, &b.second);
            h[p][qq] += dot(sa[0][p][qq], weighted_b[0])
                + dot(sa[1][p][qq], weighted_b[1])
                + dot(sa[2][p][qq], weighted_b[2]);
            h[4 + p][4 + qq] += dot(weighted_a[0], sb[0][p][qq])
                + dot(weighted_a[1], sb[1][p][qq])
                + dot(weighted_a[2], sb[2][p][qq]);
        }
    }
    for qq in 0..4 {
        let bq = [b.first[0][qq], b.first[1][qq], b.first[2][qq]];
        let weighted_db: [Vec3; 3] = std::array::from_fn(|i| combine(&m[i], &bq));
        for p in 0..4 {
            h[p][4 + qq] += dot(a.first[0][p], weighted_db[0])
                + dot(a.first[1][p], weighted_db[1])
                + dot(a.first[2][p], weighted_db[2]);
        }
    }
    for r in 0..8 {
        for col in 0..r {
            h[r][col] = h[col][r];
        }
    }
    jet
}

/// Σ_j w_j v_j.
fn combine(w: &[f64; 3], v: &[Vec3; 3]) -> Vec3 {
    std::array::from_fn(|c| w[0] * v[0][c] + w[1] * v[1][c] + w[2] * v[2][c])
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
