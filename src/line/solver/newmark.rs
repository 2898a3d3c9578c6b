//! The implicit dynamic step: Newmark parameters, the predictor/corrector of one step on the
//! lumped mass, and the lumped mass itself.

use crate::line::assembly::Constraints;
use crate::line::model::BeamModel;
use crate::line::sparse::SparseTangent;

/// Newmark parameters of the implicit dynamic step (β = 1/4, γ = 1/2: average acceleration,
/// no numerical dissipation; γ > 1/2 damps high frequencies) with mass-proportional damping
/// C = α_M M on the lumped mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    pub mass_damping: f64,
}

/// Newmark step data: with the predictor q̃ = qₙ + Δt vₙ + Δt² (½ − β) aₙ,
/// a = (q − q̃)/(β Δt²), v = vₙ + Δt ((1 − γ) aₙ + γ a).
pub(super) struct DynamicStep {
    dt: f64,
    beta: f64,
    gamma: f64,
    mass_damping: f64,
    predictor: Vec<f64>,
    v_old: Vec<f64>,
    a_old: Vec<f64>,
}

impl DynamicStep {
    pub(super) fn new(d: &Dynamics, q: &[f64], v: &[f64], a: &[f64]) -> DynamicStep {
        let dt = d.dt;
        let predictor = (0..q.len())
            .map(|i| q[i] + dt * v[i] + dt * dt * (0.5 - d.beta) * a[i])
            .collect();
        DynamicStep {
            dt,
            beta: d.beta,
            gamma: d.gamma,
            mass_damping: d.mass_damping,
            predictor,
            v_old: v.to_vec(),
            a_old: a.to_vec(),
        }
    }

    pub(super) fn update(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let a: Vec<f64> = (0..q.len())
            .map(|i| (q[i] - self.predictor[i]) / (self.beta * self.dt * self.dt))
            .collect();
        let v = (0..q.len())
            .map(|i| {
                self.v_old[i] + self.dt * ((1.0 - self.gamma) * self.a_old[i] + self.gamma * a[i])
            })
            .collect();
        (v, a)
    }

    /// Inertia and damping force M (a + α_M v) with a, v from the Newmark update.
    pub(super) fn inertial_force(&self, q: &[f64], mass: &[f64]) -> Vec<f64> {
        let (v, a) = self.update(q);
        (0..q.len())
            .map(|i| mass[i] * (a[i] + self.mass_damping * v[i]))
            .collect()
    }

    /// Potential whose gradient is the inertial force (for the line search):
    /// ½ m (q − q̃)²/(β Δt²) + α_M m (γ/(2βΔt)) (q − q̃)² + α_M m v* q (v* the explicit part).
    pub(super) fn kinetic_potential(&self, q: &[f64], mass: &[f64]) -> f64 {
        let c = 1.0 / (self.beta * self.dt * self.dt);
        let cv = self.gamma / (self.beta * self.dt);
        (0..q.len())
            .map(|i| {
                let d = q[i] - self.predictor[i];
                let v_explicit = self.v_old[i] + self.dt * (1.0 - self.gamma) * self.a_old[i];
                mass[i]
                    * (0.5 * c * d * d + self.mass_damping * (0.5 * cv * d * d + v_explicit * q[i]))
            })
            .sum()
    }

    /// K ← K + (1/(βΔt²) + α_M γ/(βΔt)) M: the derivative of the inertial force.
    pub(super) fn add_to_tangent(
        &self,
        tangent: &mut SparseTangent,
        mass: &[f64],
        cons: &Constraints,
    ) {
        let c = 1.0 / (self.beta * self.dt * self.dt)
            + self.mass_damping * self.gamma / (self.beta * self.dt);
        for (d, &m) in mass.iter().enumerate() {
            if let Some(i) = cons.free(d) {
                let k = tangent.position(i, i).expect("diagonal in pattern");
                tangent.add(k, c * m);
            }
        }
    }
}

/// Lumped mass per DOF: ρ A l̄ at each node (half of each adjacent segment), ρ J l₀ for each
/// segment's twist; clamp DOFs carry a tiny mass so the dynamic tangent stays regular.
pub(super) fn lumped_mass(model: &BeamModel) -> Vec<f64> {
    let mut m = vec![0.0; model.dofs];
    for block in &model.fibers {
        let (sec, density) = (block.section, block.material.density);
        for s in block.segments.clone() {
            let seg = &model.segments[s];
            let half = 0.5 * density * sec.area() * seg.rest_length;
            for n in seg.nodes {
                for c in 0..3 {
                    m[model.node_dof[n] + c] += half;
                }
            }
            m[model.twist_dof[s]] += density * sec.polar_moment() * seg.rest_length;
        }
    }
    m
}
