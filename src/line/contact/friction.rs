//! Path-integral Coulomb friction at the contact quadrature points (elastic stick + return mapping).
//!
//! At each quadrature point of [`crate::line::contact::segment_segment`] (integration segment i at parameter s,
//! other segment o at parameter t, normal n, weight W, normal traction p) the tangential slip
//! of i relative to o is integrated along the path of the contact point:
//! ```text
//! Δu    = [x_i(s) − xⁿ_i(s)] − [x_o(t) − xⁿ_o(t)]        (relative motion since the last commit)
//! e*    = transport(eⁿ)  = (I − n nᵀ) eⁿ, rescaled to |eⁿ| (committed elastic slip, new frame)
//! e_tr  = e* + (I − n nᵀ) Δu                              (trial elastic slip, m)
//! t_tr  = k_t e_tr                                        (trial tangential traction, N/m)
//! stick if |t_tr| ≤ μ p, μ = μ_s from stick, μ_k while sliding:   e = e_tr
//! slip otherwise (return mapping onto the cone):          e = (μ_k p / k_t) e_tr / |e_tr|
//! ```
//! The force on the material point of i is −k_t e W (and the opposite on o), spread to the nodes
//! with the linear shape functions. Its tangent −∂f/∂X (non-symmetric in slip, and coupled to the
//! normal traction through p) is exact at fixed committed state: the quadrature points' first
//! derivatives (s, t, W, p, n, including the motion of the quadrature interval) come in closed
//! form over the six invariants of their side from
//! [`crate::line::contact::segment_segment::friction_points`], the return mapping is
//! differentiated by hand ([`return_mapping_jacobian`]). The former all-AD evaluation is kept
//! as the test oracle.
//!
//! **History.** A [`FrictionHistory`] stores, per quadrature point of the last converged step,
//! the integration fiber, the other fiber, the position along the integration fiber
//! (σ = segment index + s), the contact point position and the elastic slip. A new quadrature
//! point takes the committed state of the nearest stored point of the same fiber pair within one
//! segment along the fiber and within one radius sum in space, so the history follows the contact
//! as it slides, including across nodes onto the neighbouring segment; a point with no match
//! starts from zero elastic slip (a new contact). The solver keeps the committed history, passes
//! it to every Newton iteration, and replaces it with the trial history once a step converges.

use crate::line::contact::broad_phase::ContactSegment;
use crate::line::contact::segment_segment::{
    friction_points, quadrature_points, ContactSettings, Need, Plain, PointDerivatives,
    QuadraturePoint, Side, SideJacobian,
};
use crate::math::ad::{constant_nodes, Real};
use crate::math::vector::{dot, lerp, mat_vec, scale, sub, values, Vec3};
use std::collections::BTreeMap;

/// Committed (or trial) friction state at one contact quadrature point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionPoint {
    /// σ: position along the integration fiber, segment index + s.
    pub sigma: f64,
    /// Contact point on the integration axis, m.
    pub position: [f64; 3],
    /// e: elastic slip of the integration fiber relative to the other, m.
    pub elastic_slip: [f64; 3],
    /// Whether the point was sliding (then the kinetic coefficient applies).
    pub sliding: bool,
}

/// What a fiber is in contact with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Partner {
    /// Another fiber (or another part of the same fiber), by fiber id.
    Fiber(usize),
    /// A rigid obstacle, by its index in the obstacle list.
    Obstacle(usize),
}

/// History key: (integration fiber, partner).
pub type FrictionKey = (usize, Partner);

/// Friction states of all contact points, keyed by (integration fiber, partner).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrictionHistory {
    points: BTreeMap<FrictionKey, Vec<FrictionPoint>>,
}

impl FrictionHistory {
    /// Number of stored points.
    pub fn len(&self) -> usize {
        self.points.values().map(Vec::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds points of the fiber pair `key`; call [`Self::finish`] after the last insertion.
    pub fn extend(&mut self, key: FrictionKey, points: impl IntoIterator<Item = FrictionPoint>) {
        self.points.entry(key).or_default().extend(points);
    }

    /// Sorts every fiber pair's points by σ, ready for look-up.
    pub fn finish(&mut self) {
        for v in self.points.values_mut() {
            v.sort_by(|a, b| a.sigma.total_cmp(&b.sigma));
        }
    }

    /// The committed state nearest to `position` for fiber pair `key`, within one segment
    /// along the fiber (|Δσ| ≤ 1) and `reach` in space.
    pub fn lookup(
        &self,
        key: FrictionKey,
        sigma: f64,
        position: [f64; 3],
        reach: f64,
    ) -> Option<&FrictionPoint> {
        let pts = self.points.get(&key)?;
        let first = pts.partition_point(|p| p.sigma < sigma - 1.0);
        pts[first..]
            .iter()
            .take_while(|p| p.sigma <= sigma + 1.0)
            .map(|p| {
                let d: f64 = (0..3).map(|c| (p.position[c] - position[c]).powi(2)).sum();
                (d, p)
            })
            .filter(|(d, _)| *d <= reach * reach)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, p)| p)
    }

    /// All stored points, in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&FrictionKey, &FrictionPoint)> {
        self.points
            .iter()
            .flat_map(|(k, v)| v.iter().map(move |p| (k, p)))
    }
}

/// Friction force, tangent and trial state of one segment pair; DOF order (xa0, xa1, xb0, xb1).
#[derive(Debug, Clone, PartialEq)]
pub struct PairFriction {
    /// Friction forces on the 12 node coordinates, N.
    pub force: [f64; 12],
    /// −∂force/∂X, N/m (non-symmetric).
    pub tangent: [[f64; 12]; 12],
    /// Elastic energy stored in the stick springs, ½ k_t |e|² W summed, J.
    pub stick_energy: f64,
    /// Trial states: key and point.
    pub trial: Vec<(FrictionKey, FrictionPoint)>,
}

/// Coulomb return mapping at one quadrature point (module doc): from the committed state (or a
/// fresh contact), the normal n, the relative displacement Δu since the commit and the normal
/// traction p, the new elastic slip e (m) and whether the point slides.
pub fn return_mapping<T: Real>(
    committed: Option<&FrictionPoint>,
    n: Vec3<T>,
    du: Vec3<T>,
    traction: T,
    settings: &ContactSettings,
) -> (Vec3<T>, bool) {
    let kt = settings.stick_stiffness;
    let tangential = |v: Vec3<T>| sub(v, scale(n, dot(n, v)));
    let (e_old, was_sliding) = committed.map_or(([0.0; 3], false), |p| (p.elastic_slip, p.sliding));
    // Transport the committed slip into the current tangent plane, keeping its length.
    let e_old_len = dot(e_old, e_old).sqrt();
    let mut e_star = tangential(e_old.map(T::cst));
    let e_star_len = dot(e_star, e_star).sqrt();
    if e_star_len.val() > 0.0 {
        e_star = scale(e_star, T::cst(e_old_len) / e_star_len);
    }
    let slip_increment = tangential(du);
    let e_trial: Vec3<T> = std::array::from_fn(|c| e_star[c] + slip_increment[c]);
    let cap_mu = if was_sliding {
        settings.mu_kinetic
    } else {
        settings.mu_static
    };
    let trial_len = dot(e_trial, e_trial).sqrt();
    let sliding = kt * trial_len.val() > cap_mu * traction.val();
    if sliding && trial_len.val() > 0.0 {
        (
            scale(e_trial, traction * (settings.mu_kinetic / kt) / trial_len),
            true,
        )
    } else {
        (e_trial, sliding)
    }
}

/// Friction of the pair `segments = [a, b]` with current nodes `x` and committed nodes `x_n`
/// (both `[xa0, xa1, xb0, xb1]`); `None` if not in contact or friction is off (μ_s = 0).
///
/// Values on plain numbers; the Jacobian in closed form: the quadrature points' first derivatives
/// over the side's invariants ([`friction_points`]), the return mapping's partial derivatives
/// ([`return_mapping_jacobian`]), gathered per side ([`point_friction_tangent`]) and spread to
/// the nodes once.
pub fn pair_friction(
    x: &[[f64; 3]; 4],
    x_n: &[[f64; 3]; 4],
    segments: [&ContactSegment; 2],
    history: &FrictionHistory,
    settings: &ContactSettings,
) -> Option<PairFriction> {
    if settings.mu_static == 0.0 {
        return None;
    }
    let radii = [segments[0].radius, segments[1].radius];
    let (points, derivatives, jacobians) = friction_points(x, radii, settings);
    if points.is_empty() {
        return None;
    }
    // Values on plain numbers (bit-identical to the AD oracle), the Jacobian by hand per point,
    // its part through the invariants gathered per side and spread once.
    let mut tangent = [[0.0; 12]; 12];
    let mut gathered = [SideTangent::ZERO; 2];
    let (force, stick_energy, trial) = friction_terms(
        &points,
        &constant_nodes::<Plain>(x),
        x_n,
        segments,
        history,
        settings,
        |k, committed, du, e, sliding| {
            let (point, derivative) = (&points[k], &derivatives[k]);
            let n = values(point.normal);
            let jacobian =
                return_mapping_jacobian(committed, n, du, point.traction.v, sliding, settings);
            if let Some(side) = &jacobians[derivative.side] {
                point_friction_tangent(
                    point,
                    derivative,
                    side.nodes,
                    [x, x_n],
                    e,
                    jacobian,
                    settings,
                    &mut gathered[derivative.side],
                );
            }
        },
    );
    for (side, gathered) in jacobians.iter().zip(&gathered) {
        if let Some(side) = side {
            gathered.spread(side, &mut tangent);
        }
    }
    Some(PairFriction {
        force: force.map(|f| f.v),
        tangent,
        stick_energy,
        trial,
    })
}

/// Partial derivatives of the return mapping e(n, Δu, p) ([`return_mapping`]) at fixed committed
/// state: (∂e/∂n, ∂e/∂Δu, ∂e/∂p). With P = I − n nᵀ, ẽ = P eⁿ, ℓ = |ẽ|, e* = |eⁿ| ẽ/ℓ,
/// e_tr = e* + P Δu, m = |e_tr|, ê = e_tr/m:
/// ```text
/// ∂ẽ/∂n      = −(n·eⁿ) I − n eⁿᵀ            ∂e*/∂ẽ = (|eⁿ|/ℓ)(I − ẽẽᵀ/ℓ²)   (ℓ > 0; else e* = ẽ)
/// ∂e_tr/∂n   = ∂e*/∂ẽ ∂ẽ/∂n − (n·Δu) I − n Δuᵀ,   ∂e_tr/∂Δu = P
/// stick:  e = e_tr
/// slip:   e = (μ_k p/k_t) ê:  ∂e/∂e_tr = (μ_k p/(k_t m))(I − ê êᵀ),  ∂e/∂p = (μ_k/k_t) ê
/// ```
/// (Simo & Hughes, *Computational Inelasticity*, 1998, §2.7 for the radial return; Wriggers 2006,
/// §5.2 for the frictional contact form.)
#[allow(clippy::needless_range_loop)]
/// `sliding` is the slip flag that [`return_mapping`] returned for these arguments.
pub fn return_mapping_jacobian(
    committed: Option<&FrictionPoint>,
    n: Vec3,
    du: Vec3,
    traction: f64,
    sliding: bool,
    settings: &ContactSettings,
) -> ([[f64; 3]; 3], [[f64; 3]; 3], Vec3) {
    let kt = settings.stick_stiffness;
    let e_old = committed.map_or([0.0; 3], |p| p.elastic_slip);
    let eye = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let ne = dot(n, e_old);
    let nu = dot(n, du);
    let e_tilde = sub(e_old, scale(n, ne));
    let l = dot(e_tilde, e_tilde).sqrt();
    let l_old = dot(e_old, e_old).sqrt();
    // ∂ẽ/∂n, then ∂e*/∂n and e*.
    let mut de_tilde = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            de_tilde[i][j] = -ne * eye(i, j) - n[i] * e_old[j];
        }
    }
    let (e_star, de_star) = if l > 0.0 {
        let f = l_old / l;
        let u = scale(e_tilde, 1.0 / l);
        // (I − u uᵀ) A = A − u (uᵀ A).
        let mut ut_a = [0.0; 3];
        for j in 0..3 {
            ut_a[j] = u[0] * de_tilde[0][j] + u[1] * de_tilde[1][j] + u[2] * de_tilde[2][j];
        }
        let mut d = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = f * (de_tilde[i][j] - u[i] * ut_a[j]);
            }
        }
        (scale(e_tilde, f), d)
    } else {
        (e_tilde, de_tilde)
    };
    let e_trial: Vec3 = std::array::from_fn(|c| e_star[c] + du[c] - n[c] * nu);
    let mut a_n = [[0.0; 3]; 3];
    let mut a_du = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a_n[i][j] = de_star[i][j] - nu * eye(i, j) - n[i] * du[j];
            a_du[i][j] = eye(i, j) - n[i] * n[j];
        }
    }
    let mut a_p = [0.0; 3];
    let m = dot(e_trial, e_trial).sqrt();
    if sliding && m > 0.0 {
        let hat = scale(e_trial, 1.0 / m);
        let f = settings.mu_kinetic * traction / (kt * m);
        // R A = f (A − ê (êᵀ A)).
        for a in [&mut a_n, &mut a_du] {
            let mut ht_a = [0.0; 3];
            for j in 0..3 {
                ht_a[j] = hat[0] * a[0][j] + hat[1] * a[1][j] + hat[2] * a[2][j];
            }
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] = f * (a[i][j] - hat[i] * ht_a[j]);
                }
            }
        }
        a_p = scale(hat, settings.mu_kinetic / kt);
    }
    (a_n, a_du, a_p)
}

/// Gathers −∂F/∂X of one quadrature point's friction force into its side's [`SideTangent`]: the
/// part through the side's invariants p (row (j, c), column m; times ∂p_m/∂X when spread) and the
/// node-linear part. With the integration segment i at s, the other o at t, f = −k_t W e
/// and F = c_j f, c = (1−s, s, −(1−t), −t) on the side nodes j = (i0, i1, o0, o1):
/// ```text
/// ∂Δu = [(1−s) I, s I, −(1−t) I, −t I] + (e_i − eⁿ_i) ∂sᵀ − (e_o − eⁿ_o) ∂tᵀ   (e = segment vectors)
/// ∂e  = ∂e/∂n ∂n + ∂e/∂Δu ∂Δu + ∂e/∂p ∂pᵀ           ([`return_mapping_jacobian`])
/// ∂f  = −k_t (e ∂Wᵀ + W ∂e),    ∂F_j = c_j ∂f + f ∂c_jᵀ,   ∂c = (−∂s, ∂s, ∂t, −∂t)
/// ```
/// ∂s, ∂t, ∂W, ∂p and ∂n come from [`friction_points`] (over the invariants; ∂n and ∂Δu also have
/// node-linear parts, `normal_node` and c).
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn point_friction_tangent(
    q: &QuadraturePoint<Plain>,
    dq: &PointDerivatives,
    nodes: [usize; 4],
    [x, x_n]: [&[[f64; 3]; 4]; 2],
    e: Vec3,
    (a_n, a_du, a_p): ([[f64; 3]; 3], [[f64; 3]; 3], Vec3),
    settings: &ContactSettings,
    side: &mut SideTangent,
) {
    let kt = settings.stick_stiffness;
    let (s, t) = match q.side {
        Side::AOnB => (q.s_a.v, q.s_b.v),
        Side::BOnA => (q.s_b.v, q.s_a.v),
    };
    let (ni, no) = (nodes[0], nodes[2]);
    let seg = |x: &[[f64; 3]; 4], k: usize| sub(x[k + 1], x[k]);
    let (ei, eo) = (sub(seg(x, ni), seg(x_n, ni)), sub(seg(x, no), seg(x_n, no)));
    let w = q.weight.v;
    let coef = [1.0 - s, s, t - 1.0, -t];
    // ∂f through the invariants: α[c][m].
    let (ai, ao) = (mat_vec(&a_du, ei), mat_vec(&a_du, eo));
    let mut alpha = [[0.0; 6]; 3];
    for c in 0..3 {
        let row = &mut alpha[c];
        for d in 0..3 {
            let a = a_n[c][d];
            for m in 0..6 {
                row[m] += a * dq.normal[d][m];
            }
        }
        let (e_c, ai_c, ao_c, ap_c) = (e[c], ai[c], ao[c], a_p[c]);
        for m in 0..6 {
            row[m] = -kt
                * (e_c * dq.weight[m]
                    + w * (row[m] + ai_c * dq.s[m] - ao_c * dq.t[m] + ap_c * dq.traction[m]));
        }
    }
    let f = scale(e, -kt * w);
    // Row (j, c) over m: c_j α[c] + f_c ∂c_j, as flat rows of 18 (c, m) for the inner loops.
    let alpha_flat: [f64; 18] = std::array::from_fn(|i| alpha[i / 6][i % 6]);
    let f_ds: [f64; 18] = std::array::from_fn(|i| f[i / 6] * dq.s[i % 6]);
    let f_dt: [f64; 18] = std::array::from_fn(|i| f[i / 6] * dq.t[i % 6]);
    let dcoef = [(-1.0, &f_ds), (1.0, &f_ds), (1.0, &f_dt), (-1.0, &f_dt)];
    for (j, gathered) in side.through_invariants.iter_mut().enumerate() {
        let (sign, f_dc) = dcoef[j];
        let cj = coef[j];
        for i in 0..18 {
            gathered[i] += cj * alpha_flat[i] + sign * f_dc[i];
        }
    }
    // Node-linear part: ∂f_c/∂(x_k)_d = −k_t W (a_n[c][d] normal_node[k] + a_du[c][d] c_k), in
    // side-node order: the rows of c over (k, d), then c_j times them for each j.
    let mut rows = [[0.0; 12]; 3];
    for (c, row) in rows.iter_mut().enumerate() {
        for k in 0..4 {
            let (nk, ck) = (-kt * w * dq.normal_node[k], -kt * w * coef[k]);
            for d in 0..3 {
                row[3 * k + d] = a_n[c][d] * nk + a_du[c][d] * ck;
            }
        }
    }
    for j in 0..4 {
        let cj = coef[j];
        for (c, row) in rows.iter().enumerate() {
            let out = &mut side.node_linear[3 * j + c];
            for i in 0..12 {
                out[i] += cj * row[i];
            }
        }
    }
}

/// The friction Jacobian of one side being gathered ([`point_friction_tangent`]): rows (side
/// node j, component c) by invariant m, and the node-linear part in side-node order.
#[derive(Debug, Clone, Copy)]
struct SideTangent {
    /// Row (j, c), column m, flat as 6 c + m per side node j.
    through_invariants: [[f64; 18]; 4],
    node_linear: [[f64; 12]; 12],
}

impl SideTangent {
    const ZERO: SideTangent = SideTangent {
        through_invariants: [[0.0; 18]; 4],
        node_linear: [[0.0; 12]; 12],
    };

    /// tangent −= the gathered −∂F/∂X, mapped to the pair nodes of the side.
    fn spread(&self, side: &SideJacobian, tangent: &mut [[f64; 12]; 12]) {
        for j in 0..4 {
            for c in 0..3 {
                let row = &mut tangent[3 * side.nodes[j] + c];
                for (m, dp) in side.dp.iter().enumerate() {
                    let a = self.through_invariants[j][6 * c + m];
                    for k in 0..12 {
                        row[k] -= a * dp[k];
                    }
                }
                let local = &self.node_linear[3 * j + c];
                for k in 0..4 {
                    for d in 0..3 {
                        row[3 * side.nodes[k] + d] -= local[3 * k + d];
                    }
                }
            }
        }
    }
}

/// Friction force, stick energy and trial states of a pair, without the tangent (plain values,
/// bit-identical to those of [`pair_friction`]); `None` as for [`pair_friction`].
pub fn pair_friction_force(
    x: &[[f64; 3]; 4],
    x_n: &[[f64; 3]; 4],
    segments: [&ContactSegment; 2],
    history: &FrictionHistory,
    settings: &ContactSettings,
) -> Option<FrictionForce> {
    if settings.mu_static == 0.0 {
        return None;
    }
    let radii = [segments[0].radius, segments[1].radius];
    let xp = constant_nodes::<Plain>(x);
    let points = quadrature_points(&xp, radii, settings, Need::All);
    if points.is_empty() {
        return None;
    }
    let (force, stick_energy, trial) = friction_terms(
        &points,
        &xp,
        x_n,
        segments,
        history,
        settings,
        |_, _, _, _, _| {},
    );
    Some(FrictionForce {
        force: force.map(|f| f.v),
        stick_energy,
        trial,
    })
}

/// Friction force without tangent ([`pair_friction_force`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionForce {
    /// N.
    pub force: [f64; 12],
    /// J.
    pub stick_energy: f64,
    pub trial: Vec<(FrictionKey, FrictionPoint)>,
}

/// The friction forces (in the scalar type of the quadrature points and nodes `xd`), stick
/// energy and trial states at the quadrature points `points` of a pair (module doc).
/// `each(k, committed, Δu, e, sliding)` is called for point k with its committed state, relative
/// displacement, new elastic slip and slip flag (plain values).
#[allow(clippy::too_many_arguments)]
fn friction_terms<T: Real>(
    points: &[QuadraturePoint<T>],
    xd: &[Vec3<T>],
    x_n: &[[f64; 3]; 4],
    segments: [&ContactSegment; 2],
    history: &FrictionHistory,
    settings: &ContactSettings,
    mut each: impl FnMut(usize, Option<&FrictionPoint>, Vec3, Vec3, bool),
) -> ([T; 12], f64, Vec<(FrictionKey, FrictionPoint)>) {
    let xn = constant_nodes::<T>(x_n);
    let reach = segments[0].radius + segments[1].radius;
    let kt = settings.stick_stiffness;
    let mut force = [T::cst(0.0); 12];
    let mut stick_energy = 0.0;
    let mut trial = Vec::with_capacity(points.len());
    for (k, q) in points.iter().enumerate() {
        // Integration segment i (nodes ni) at s, other segment o (nodes no) at t.
        let (ni, no, s, t, seg_i, seg_o) = match q.side {
            Side::AOnB => (0, 2, q.s_a, q.s_b, segments[0], segments[1]),
            Side::BOnA => (2, 0, q.s_b, q.s_a, segments[1], segments[0]),
        };
        let on_i = lerp(xd[ni], xd[ni + 1], s);
        let on_o = lerp(xd[no], xd[no + 1], t);
        let du = sub(
            sub(on_i, lerp(xn[ni], xn[ni + 1], s)),
            sub(on_o, lerp(xn[no], xn[no + 1], t)),
        );
        let key = (seg_i.fiber, Partner::Fiber(seg_o.fiber));
        let sigma = seg_i.index as f64 + s.val();
        let committed = history.lookup(key, sigma, values(on_i), reach);
        let (e, sliding) = return_mapping(committed, q.normal, du, q.traction, settings);
        each(k, committed, values(du), values(e), sliding);
        // Force on the material point of i: −k_t e W; opposite on o.
        let f = scale(e, q.weight * (-kt));
        for c in 0..3 {
            force[3 * ni + c] = force[3 * ni + c] - f[c] * (s - 1.0);
            force[3 * (ni + 1) + c] = force[3 * (ni + 1) + c] + f[c] * s;
            force[3 * no + c] = force[3 * no + c] + f[c] * (t - 1.0);
            force[3 * (no + 1) + c] = force[3 * (no + 1) + c] - f[c] * t;
        }
        let ev = values(e);
        stick_energy += 0.5 * kt * dot(ev, ev) * q.weight.val();
        trial.push((
            key,
            FrictionPoint {
                sigma,
                position: values(on_i),
                elastic_slip: ev,
                sliding,
            },
        ));
    }
    (force, stick_energy, trial)
}

/// The 12-variable AD evaluation of the pair friction (the test oracle of [`pair_friction`]).
#[cfg(test)]
pub(crate) fn pair_friction_ad(
    x: &[[f64; 3]; 4],
    x_n: &[[f64; 3]; 4],
    segments: [&ContactSegment; 2],
    history: &FrictionHistory,
    settings: &ContactSettings,
) -> Option<PairFriction> {
    let radii = [segments[0].radius, segments[1].radius];
    let xd = crate::math::ad::seed_nodes::<12, 0>(x);
    let points = quadrature_points(&xd, radii, settings, Need::All);
    if settings.mu_static == 0.0 || points.is_empty() {
        return None;
    }
    let (force, stick_energy, trial) = friction_terms(
        &points,
        &xd,
        x_n,
        segments,
        history,
        settings,
        |_, _, _, _, _| {},
    );
    Some(PairFriction {
        force: force.map(|f| f.v),
        tangent: std::array::from_fn(|i| force[i].g.map(|g| -g)),
        stick_energy,
        trial,
    })
}

/// The trial friction states of one contact assembly, in pair order: the history to commit when
/// the step converges (sorted for look-up only then, [`TrialFriction::into_history`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrialFriction(Vec<(FrictionKey, FrictionPoint)>);

impl TrialFriction {
    pub fn new(points: Vec<(FrictionKey, FrictionPoint)>) -> TrialFriction {
        TrialFriction(points)
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn into_history(self) -> FrictionHistory {
        history_from_trial(self.0)
    }
}

/// Collects trial points into a history ready for look-up.
pub fn history_from_trial(
    trial: impl IntoIterator<Item = (FrictionKey, FrictionPoint)>,
) -> FrictionHistory {
    let mut h = FrictionHistory::default();
    for (key, p) in trial {
        h.extend(key, [p]);
    }
    h.finish();
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> ContactSettings {
        crate::line::contact::segment_segment::tests::friction_settings()
    }

    fn segs() -> [ContactSegment; 2] {
        [
            ContactSegment {
                nodes: [0, 1],
                radius: 0.1,
                fiber: 0,
                index: 0,
                piece: 0,
            },
            ContactSegment {
                nodes: [2, 3],
                radius: 0.1,
                fiber: 1,
                index: 0,
                piece: 0,
            },
        ]
    }

    /// a along x at z = 0, b at angle `theta` in a plane z = 0.19 (overlap 0.01), shifted by `sh`.
    fn config(theta: f64, sh: [f64; 2]) -> [[f64; 3]; 4] {
        let (c, s) = (theta.cos() * 0.5, theta.sin() * 0.5);
        [
            [-0.5, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [sh[0] - c, sh[1] - s, 0.19],
            [sh[0] + c, sh[1] + s, 0.19],
        ]
    }

    fn fd_error(
        x: &[[f64; 3]; 4],
        x_n: &[[f64; 3]; 4],
        h: &FrictionHistory,
        s: &ContactSettings,
    ) -> f64 {
        let [a, b] = segs();
        let r = pair_friction(x, x_n, [&a, &b], h, s).unwrap();
        let kmax = r
            .tangent
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let step = 1e-7;
        let mut err = 0.0f64;
        for i in 0..12 {
            let (mut xp, mut xm) = (*x, *x);
            xp[i / 3][i % 3] += step;
            xm[i / 3][i % 3] -= step;
            let fp = pair_friction(&xp, x_n, [&a, &b], h, s).unwrap().force;
            let fm = pair_friction(&xm, x_n, [&a, &b], h, s).unwrap().force;
            for j in 0..12 {
                let fd = -(fp[j] - fm[j]) / (2.0 * step);
                err = err.max((fd - r.tangent[j][i]).abs() / kmax);
            }
        }
        err
    }

    /// History after one committed step from `x0` to `x1`.
    fn history_after(
        x0: &[[f64; 3]; 4],
        x1: &[[f64; 3]; 4],
        s: &ContactSettings,
    ) -> FrictionHistory {
        let [a, b] = segs();
        let r = pair_friction(x1, x0, [&a, &b], &FrictionHistory::default(), s).unwrap();
        history_from_trial(r.trial)
    }

    #[test]
    fn tangent_matches_finite_differences_in_stick_and_slip() {
        let s = settings();
        for theta in [1.4, 0.7, 0.05] {
            let x0 = config(theta, [0.0, 0.0]);
            let x1 = config(theta, [1e-6, 2e-6]);
            let h = history_after(&x0, &x1, &s);
            // Stick: a further tiny tangential move.
            let x2 = config(theta, [3e-6, 1e-6]);
            let [a, b] = segs();
            let r = pair_friction(&x2, &x1, [&a, &b], &h, &s).unwrap();
            // Points at the rim of the patch (p → 0) always slide; the core sticks.
            let sliding = r.trial.iter().filter(|(_, p)| p.sliding).count();
            assert!(
                4 * sliding < r.trial.len(),
                "theta {theta}: {sliding} of {} slide",
                r.trial.len()
            );
            let e = fd_error(&x2, &x1, &h, &s);
            assert!(e < 1e-5, "stick theta {theta}: {e}");
            // Slip: a large move.
            let x3 = config(theta, [0.02, -0.01]);
            let r = pair_friction(&x3, &x1, [&a, &b], &h, &s).unwrap();
            assert!(
                r.trial.iter().all(|(_, p)| p.sliding),
                "theta {theta}: expected slip"
            );
            let e = fd_error(&x3, &x1, &h, &s);
            assert!(e < 1e-5, "slip theta {theta}: {e}");
        }
    }

    #[test]
    fn return_mapping_jacobian_matches_finite_differences() {
        let s = settings();
        let n0 = crate::math::vector::unit([0.2, -0.3, 1.0]);
        let committed = FrictionPoint {
            sigma: 0.0,
            position: [0.0; 3],
            elastic_slip: [1e-6, -2e-6, 0.3e-6],
            sliding: false,
        };
        // Stick (small Δu), slip (large Δu), and a fresh contact.
        for (c, du, p) in [
            (Some(&committed), [1e-7, 2e-7, -1e-7], 1.0),
            (Some(&committed), [3e-5, -1e-5, 2e-6], 1.0),
            (None, [4e-5, 1e-5, 0.0], 0.5),
        ] {
            let (_, sliding) = return_mapping(c, n0, du, p, &s);
            let (a_n, a_du, a_p) = return_mapping_jacobian(c, n0, du, p, sliding, &s);
            let e = |n: Vec3, du: Vec3, p: f64| return_mapping(c, n, du, p, &s).0;
            let scale_e = 1e-6;
            let n_max = a_n.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in 0..3 {
                let h = 1e-7;
                let (mut np, mut nm) = (n0, n0);
                np[j] += h;
                nm[j] -= h;
                let (mut dp, mut dm) = (du, du);
                dp[j] += 1e-12;
                dm[j] -= 1e-12;
                for i in 0..3 {
                    let fd_n = (e(np, du, p)[i] - e(nm, du, p)[i]) / (2.0 * h);
                    assert!(
                        (fd_n - a_n[i][j]).abs() < 1e-6 * n_max,
                        "n {i}{j}: {fd_n} vs {}",
                        a_n[i][j]
                    );
                    let fd_u = (e(n0, dp, p)[i] - e(n0, dm, p)[i]) / 2e-12;
                    assert!(
                        (fd_u - a_du[i][j]).abs() < 1e-5,
                        "du {i}{j}: {fd_u} vs {}",
                        a_du[i][j]
                    );
                }
            }
            for i in 0..3 {
                let fd_p = (e(n0, du, p + 1e-6)[i] - e(n0, du, p - 1e-6)[i]) / 2e-6;
                assert!(
                    (fd_p - a_p[i]).abs() < 1e-6 * scale_e,
                    "p {i}: {fd_p} vs {}",
                    a_p[i]
                );
            }
        }
    }

    /// The closed-form friction (and its force-only kernel) against the AD oracle.
    fn check_oracle(x: &[[f64; 3]; 4], x_n: &[[f64; 3]; 4], h: &FrictionHistory, what: &str) {
        let s = settings();
        let [a, b] = segs();
        let ad = pair_friction_ad(x, x_n, [&a, &b], h, &s).unwrap();
        let cf = pair_friction(x, x_n, [&a, &b], h, &s).unwrap();
        assert_eq!(ad.force, cf.force, "{what}");
        assert_eq!(ad.trial, cf.trial, "{what}");
        assert_eq!(ad.stick_energy, cf.stick_energy, "{what}");
        let kmax = ad
            .tangent
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..12 {
            for j in 0..12 {
                let e = (cf.tangent[i][j] - ad.tangent[i][j]).abs();
                assert!(e <= 1e-10 * kmax, "{what} K[{i}][{j}]: {e} of {kmax}");
            }
        }
        let fo = pair_friction_force(x, x_n, [&a, &b], h, &s).unwrap();
        assert_eq!(
            (fo.force, fo.stick_energy, fo.trial),
            (cf.force, cf.stick_energy, cf.trial),
            "{what}"
        );
    }

    #[test]
    fn closed_form_matches_the_ad_oracle_in_stick_and_slip() {
        let s = settings();
        for theta in [1.4, 0.7, 0.05, 0.0] {
            let x0 = config(theta, [0.0, 0.0]);
            let x1 = config(theta, [1e-6, 2e-6]);
            let h = history_after(&x0, &x1, &s);
            check_oracle(&x1, &x0, &FrictionHistory::default(), "fresh");
            check_oracle(&config(theta, [3e-6, 1e-6]), &x1, &h, "stick");
            check_oracle(&config(theta, [0.02, -0.01]), &x1, &h, "slip");
        }
        // Random pairs (crossed, parallel, blend zones), moved rigidly, sliding or sticking.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut tested = 0;
        for case in 0..300 {
            let x = crate::line::contact::segment_segment::tests::random_pair(case, &mut rng);
            let size = if case % 2 == 0 { 1e-6 } else { 3e-2 };
            let x_n = x.map(|p| p.map(|c| c + rng.gen_range(-size..size)));
            let [a, b] = segs();
            let Some(r) = pair_friction_ad(&x, &x_n, [&a, &b], &FrictionHistory::default(), &s)
            else {
                continue;
            };
            let h = history_from_trial(r.trial);
            let x2 = x.map(|p| p.map(|c| c + rng.gen_range(-size..size)));
            if pair_friction_ad(&x2, &x, [&a, &b], &h, &s).is_none() {
                continue;
            }
            check_oracle(&x2, &x, &h, &format!("random case {case}"));
            tested += 1;
        }
        assert!(tested > 150, "only {tested}");
    }

    /// Drives b along `path` (in-plane shifts), committing every step; returns the work done on
    /// b by friction and the total normal force.
    fn drive(path: &[[f64; 2]], theta: f64, s: &ContactSettings) -> (f64, Vec<[f64; 3]>) {
        let [a, b] = segs();
        let mut h = FrictionHistory::default();
        let mut work = 0.0;
        let mut forces = Vec::new();
        for w in path.windows(2) {
            let (x0, x1) = (config(theta, w[0]), config(theta, w[1]));
            let r = pair_friction(&x1, &x0, [&a, &b], &h, s).unwrap();
            let fb: [f64; 3] = std::array::from_fn(|c| r.force[6 + c] + r.force[9 + c]);
            work += fb[0] * (w[1][0] - w[0][0]) + fb[1] * (w[1][1] - w[0][1]);
            forces.push(fb);
            h = history_from_trial(r.trial);
        }
        (work, forces)
    }

    fn square_loop(side: f64, steps_per_edge: usize) -> Vec<[f64; 2]> {
        let corners = [
            [0.0, 0.0],
            [side, 0.0],
            [side, side],
            [0.0, side],
            [0.0, 0.0],
        ];
        let mut p = vec![[0.0, 0.0]];
        for c in corners.windows(2) {
            for k in 1..=steps_per_edge {
                let f = k as f64 / steps_per_edge as f64;
                p.push([
                    c[0][0] + f * (c[1][0] - c[0][0]),
                    c[0][1] + f * (c[1][1] - c[0][1]),
                ]);
            }
        }
        p
    }

    /// Σ p W over the quadrature points: the total normal traction that the Coulomb cones see
    /// (slightly above the net normal force, whose normals tilt across the patch).
    fn normal_force(theta: f64, s: &ContactSettings) -> f64 {
        crate::line::contact::segment_segment::contact_points(
            &config(theta, [0.0, 0.0]),
            [0.1, 0.1],
            s,
        )
        .iter()
        .map(|q| q.traction * q.weight)
        .sum()
    }

    #[test]
    fn a_closed_slip_cycle_dissipates_mu_times_normal_force_times_path() {
        let s = settings();
        let theta = std::f64::consts::FRAC_PI_2;
        let side = 0.02;
        let (work, _) = drive(&square_loop(side, 200), theta, &s);
        let dissipated = -work;
        let expected = s.mu_kinetic * normal_force(theta, &s) * 4.0 * side;
        assert!(dissipated > 0.0);
        // Elastic stick phases at the corners make it slightly less than μ P × path.
        let rel = (dissipated - expected) / expected;
        assert!(
            rel < 0.0 && rel > -0.1,
            "dissipated {dissipated} vs μ P L {expected}"
        );
    }

    #[test]
    fn a_small_closed_cycle_in_stick_stores_and_returns_energy() {
        let s = settings();
        let theta = 1.0;
        let (work, _) = drive(&square_loop(1e-5, 50), theta, &s);
        let (work_big, _) = drive(&square_loop(0.02, 50), theta, &s);
        // No slip: the spring returns its energy; only the O(Δx²) backward-Euler dissipation
        // remains, far below what slip on the same path would dissipate. Never a gain.
        let slip_work = s.mu_kinetic * normal_force(theta, &s) * 4e-5;
        assert!(
            work <= 0.0 && -work < 1e-2 * slip_work,
            "{work} vs {slip_work}"
        );
        assert!(work_big < 0.0);
    }

    #[test]
    fn static_coefficient_gives_a_breakaway_peak() {
        let mut s = settings();
        s.mu_static = 0.5;
        s.mu_kinetic = 0.3;
        let theta = std::f64::consts::FRAC_PI_2;
        let path: Vec<[f64; 2]> = (0..=400).map(|k| [k as f64 * 5e-5, 0.0]).collect();
        let (_, forces) = drive(&path, theta, &s);
        let p = normal_force(theta, &s);
        let peak = forces.iter().map(|f| -f[0]).fold(0.0, f64::max);
        let last = -forces.last().unwrap()[0];
        // Low-pressure rim points break away first, so the peak lies between μk P and μs P.
        assert!(
            peak > 0.35 * p && peak <= 0.5 * p,
            "peak {peak} vs μs P {}",
            0.5 * p
        );
        assert!(
            (last - 0.3 * p).abs() < 0.01 * p,
            "sliding {last} vs μk P {}",
            0.3 * p
        );
    }

    #[test]
    fn history_moves_to_the_next_segment_across_a_node() {
        // b = two collinear segments of fiber 1 along y; a (fiber 0, along x) slides along y
        // across b's node at y = 0: the kinetic friction force stays μ P throughout.
        let s = settings();
        let a = ContactSegment {
            nodes: [0, 1],
            radius: 0.1,
            fiber: 0,
            index: 0,
            piece: 0,
        };
        let b: Vec<ContactSegment> = (0..2)
            .map(|k| ContactSegment {
                nodes: [2 + k, 3 + k],
                radius: 0.1,
                fiber: 1,
                index: k,
                piece: 0,
            })
            .collect();
        let xb = [[0.0, -1.0, 0.19], [0.0, 0.0, 0.19], [0.0, 1.0, 0.19]];
        let xa = |y: f64| [[-0.5, y, 0.0], [0.5, y, 0.0]];
        let mut h = FrictionHistory::default();
        let mut steady = Vec::new();
        for k in 0..300 {
            let (y0, y1) = (-0.3 + 0.002 * k as f64, -0.3 + 0.002 * (k + 1) as f64);
            let mut fy = 0.0;
            let mut trial = Vec::new();
            for j in 0..2 {
                let x1 = [xa(y1)[0], xa(y1)[1], xb[j], xb[j + 1]];
                let x0 = [xa(y0)[0], xa(y0)[1], xb[j], xb[j + 1]];
                if let Some(r) = pair_friction(&x1, &x0, [&a, &b[j]], &h, &s) {
                    fy += r.force[1] + r.force[4];
                    trial.extend(r.trial);
                }
            }
            h = history_from_trial(trial);
            if k > 20 {
                steady.push(-fy);
            }
        }
        // Steady sliding force, constant while the patch crosses the node (y = 0) ...
        let f0 = steady[0];
        for (k, f) in steady.iter().enumerate() {
            assert!((f - f0).abs() < 1e-3 * f0, "step {}: {f} vs {f0}", k + 21);
        }
        // ... and close to μ Σ p W (less by the tilt of the normals across the patch).
        let mu_p = s.mu_kinetic * normal_force(std::f64::consts::FRAC_PI_2, &s);
        assert!(f0 < mu_p && f0 > 0.97 * mu_p, "{f0} vs {mu_p}");
    }
}
