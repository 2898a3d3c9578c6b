//! Loads and constraints of a solve, ramped with the load factor λ: held and prescribed DOFs,
//! dead forces, weak holding springs, and pulls toward an axis.

/// Loads and constraints, each ramped with the load factor λ ∈ [0, 1].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loading {
    /// DOFs held at their initial value.
    pub fixed: Vec<usize>,
    /// DOFs moved by λ·Δ from their initial value (m or rad).
    pub prescribed: Vec<(usize, f64)>,
    /// Generalised forces λ·F on free DOFs (N or N·m), fixed in direction.
    pub forces: Vec<(usize, f64)>,
    /// Weak springs k (N/m) holding DOFs to their initial value, W = ½ k (q − q₀)²: a documented
    /// regularisation for pieces held by nothing else (e.g. stretch-broken fiber pieces before
    /// contact engages); studies report the force they carry.
    pub springs: Vec<(usize, f64)>,
    /// Forces of constant magnitude pulling nodes toward an axis parallel to z (a lateral
    /// compaction, e.g. of a yarn by a binder), see `AxisPull`.
    pub axis_pulls: Vec<AxisPull>,
}

/// A force of magnitude f pulling the node with position DOFs (x, y) = `dofs` toward the line
/// through `axis` parallel to z, scaled by s = λ when `ramped` (a load of the current stage) or
/// s = 1 (a load held from an earlier stage, see `Solver::start_stage`). Potential, with ρ the
/// node's distance from the axis and a = `core` (m):
/// V = s f (φ(ρ) − φ(ρ₀)), φ = ρ − a/2 for ρ ≥ a (force s f toward the axis along the current
/// radial direction), φ = ρ²/(2a) inside the core (a linear pull, 0 on the axis, where no
/// direction exists); ρ₀ = `rest_distance`, so V is minus the work the pull has done since the
/// node was at ρ₀. V is convex and C¹; tangent s f (I − ρ̂ρ̂ᵀ)/ρ outside, s f I/a inside. Because the pull turns
/// with a node that moves around the axis, it never pushes a fiber off a contact (a dead load
/// of fixed direction would: a cylinder pressed onto a cylinder by a fixed force is unstable).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPull {
    pub dofs: [usize; 2],
    pub axis: [f64; 2],
    pub force: f64,
    pub core: f64,
    pub rest_distance: f64,
    pub ramped: bool,
}

impl AxisPull {
    /// (V, ∇V, ∇²V) over (x, y) at the DOF values `q` and load factor λ.
    pub fn terms(&self, q: &[f64], lambda: f64) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let f = if self.ramped { lambda } else { 1.0 } * self.force;
        let d = [
            q[self.dofs[0]] - self.axis[0],
            q[self.dofs[1]] - self.axis[1],
        ];
        let rho = d[0].hypot(d[1]);
        let a = self.core;
        let phi = |rho: f64| {
            if rho < a {
                0.5 * rho * rho / a
            } else {
                rho - 0.5 * a
            }
        };
        let energy = f * (phi(rho) - phi(self.rest_distance));
        if rho < a {
            let k = f / a;
            return (energy, [k * d[0], k * d[1]], [[k, 0.0], [0.0, k]]);
        }
        let u = [d[0] / rho, d[1] / rho];
        let h = |i: usize, j: usize| f * (if i == j { 1.0 } else { 0.0 } - u[i] * u[j]) / rho;
        (
            energy,
            [f * u[0], f * u[1]],
            [[h(0, 0), h(0, 1)], [h(1, 0), h(1, 1)]],
        )
    }
}
