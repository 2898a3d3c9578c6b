//! The implicit dynamic step: Newmark parameters, the predictor/corrector of one step on the
//! lumped mass, and the lumped mass itself.

use crate::line::assembly::Constraints;
use crate::line::model::BeamModel;
use crate::line::sparse::SparseTangent;

/// Newmark parameters of the implicit dynamic step (β = 1/4, γ = 1/2: average acceleration,
/// no numerical dissipation; γ > 1/2 damps high frequencies) with Rayleigh damping
/// C = α_M M + β_K K_axial: mass-proportional on the lumped mass, and stiffness-proportional on
/// the segments' axial stiffness ([`AxialDashpot`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    /// α_M (1/s).
    pub mass_damping: f64,
    /// β_K (s): a mode ω of the axial stiffness has the damping ratio β_K ω / 2.
    pub axial_damping: f64,
}

/// One segment's axial dashpot of the stiffness-proportional damping: the force
/// β_K (E A / l) (e · (v_b − v_a)) e on node b (its opposite on node a), e the segment direction
/// at the start of the step. With C constant over a step, average acceleration dissipates exactly
/// Δt v̄ᵀ C v̄ in it (v̄ the mean velocity of the step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxialDashpot {
    /// x DOFs of the segment's nodes a, b (y, z follow).
    pub dofs: [usize; 2],
    /// e (unit).
    pub direction: [f64; 3],
    /// E A / l (N/m).
    pub stiffness: f64,
}

impl AxialDashpot {
    /// The axial relative velocity e · (v_b − v_a) (m/s).
    fn rate(&self, v: &[f64]) -> f64 {
        let [a, b] = self.dofs;
        (0..3)
            .map(|c| self.direction[c] * (v[b + c] - v[a + c]))
            .sum()
    }

    /// Adds `factor` × (E A / l) (e · (v_b − v_a)) e to node b of `out`, its opposite to a.
    fn add_force(&self, v: &[f64], factor: f64, out: &mut [f64]) {
        let f = factor * self.stiffness * self.rate(v);
        let [a, b] = self.dofs;
        for c in 0..3 {
            out[b + c] += f * self.direction[c];
            out[a + c] -= f * self.direction[c];
        }
    }
}

/// The power vᵀ C_axial v = β_K Σ (E A / l) (e · (v_b − v_a))² of the axial dashpots at the
/// velocities `v` (W).
pub fn axial_damping_power(dashpots: &[AxialDashpot], axial_damping: f64, v: &[f64]) -> f64 {
    axial_damping
        * dashpots
            .iter()
            .map(|d| d.stiffness * d.rate(v).powi(2))
            .sum::<f64>()
}

/// Newmark step data: with the predictor q̃ = qₙ + Δt vₙ + Δt² (½ − β) aₙ,
/// a = (q − q̃)/(β Δt²), v = vₙ + Δt ((1 − γ) aₙ + γ a).
pub(super) struct DynamicStep {
    dt: f64,
    beta: f64,
    gamma: f64,
    mass_damping: f64,
    axial_damping: f64,
    dashpots: Vec<AxialDashpot>,
    predictor: Vec<f64>,
    v_old: Vec<f64>,
    a_old: Vec<f64>,
}

impl DynamicStep {
    pub(super) fn new(
        d: &Dynamics,
        dashpots: Vec<AxialDashpot>,
        q: &[f64],
        v: &[f64],
        a: &[f64],
    ) -> DynamicStep {
        let dt = d.dt;
        let predictor = (0..q.len())
            .map(|i| q[i] + dt * v[i] + dt * dt * (0.5 - d.beta) * a[i])
            .collect();
        DynamicStep {
            dt,
            beta: d.beta,
            gamma: d.gamma,
            mass_damping: d.mass_damping,
            axial_damping: d.axial_damping,
            dashpots,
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

    /// Inertia and damping force M (a + α_M v) + β_K K_axial v with a, v from the Newmark update.
    pub(super) fn inertial_force(&self, q: &[f64], mass: &[f64]) -> Vec<f64> {
        let (v, a) = self.update(q);
        let mut force: Vec<f64> = (0..q.len())
            .map(|i| mass[i] * (a[i] + self.mass_damping * v[i]))
            .collect();
        for dashpot in &self.dashpots {
            dashpot.add_force(&v, self.axial_damping, &mut force);
        }
        force
    }

    /// Potential whose gradient is the inertial force (for the line search):
    /// ½ m (q − q̃)²/(β Δt²) + α_M m (γ/(2βΔt)) (q − q̃)² + α_M m v* q, and for the dashpots
    /// (γ/(2βΔt)) dᵀ C d + (C v*)ᵀ q with d = q − q̃ (v* the explicit part of v).
    pub(super) fn kinetic_potential(&self, q: &[f64], mass: &[f64]) -> f64 {
        let c = 1.0 / (self.beta * self.dt * self.dt);
        let cv = self.gamma / (self.beta * self.dt);
        let d: Vec<f64> = (0..q.len()).map(|i| q[i] - self.predictor[i]).collect();
        let v_explicit: Vec<f64> = (0..q.len())
            .map(|i| self.v_old[i] + self.dt * (1.0 - self.gamma) * self.a_old[i])
            .collect();
        let inertia: f64 = (0..q.len())
            .map(|i| {
                mass[i]
                    * (0.5 * c * d[i] * d[i]
                        + self.mass_damping * (0.5 * cv * d[i] * d[i] + v_explicit[i] * q[i]))
            })
            .sum();
        let dashpots: f64 = self
            .dashpots
            .iter()
            .map(|p| {
                let (rate_d, rate_v) = (p.rate(&d), p.rate(&v_explicit));
                let q_along: f64 = (0..3)
                    .map(|k| p.direction[k] * (q[p.dofs[1] + k] - q[p.dofs[0] + k]))
                    .sum();
                self.axial_damping * p.stiffness * (0.5 * cv * rate_d * rate_d + rate_v * q_along)
            })
            .sum();
        inertia + dashpots
    }

    /// K ← K + (1/(βΔt²) + α_M γ/(βΔt)) M + (γ/(βΔt)) β_K K_axial: the derivative of the
    /// inertial force.
    pub(super) fn add_to_tangent(
        &self,
        tangent: &mut SparseTangent,
        mass: &[f64],
        cons: &Constraints,
    ) {
        let cv = self.gamma / (self.beta * self.dt);
        let c = 1.0 / (self.beta * self.dt * self.dt) + self.mass_damping * cv;
        for (d, &m) in mass.iter().enumerate() {
            if let Some(i) = cons.free(d) {
                let k = tangent.position(i, i).expect("diagonal in pattern");
                tangent.add(k, c * m);
            }
        }
        for p in &self.dashpots {
            let k = cv * self.axial_damping * p.stiffness;
            for (na, sa) in [(p.dofs[0], -1.0), (p.dofs[1], 1.0)] {
                for (nb, sb) in [(p.dofs[0], -1.0), (p.dofs[1], 1.0)] {
                    for r in 0..3 {
                        for col in 0..3 {
                            if let (Some(i), Some(j)) = (cons.free(na + r), cons.free(nb + col)) {
                                let at = tangent.position(i, j).expect("segment block in pattern");
                                tangent.add(at, sa * sb * k * p.direction[r] * p.direction[col]);
                            }
                        }
                    }
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Three nodes (DOFs 0–8), two oblique dashpots, node 0's x held: the inertial force is the
    /// gradient of `kinetic_potential`, and `add_to_tangent` adds its derivative (central
    /// differences).
    #[test]
    fn inertial_force_potential_and_tangent_agree_with_finite_differences() {
        let n = 9;
        let dashpots = vec![
            AxialDashpot {
                dofs: [0, 3],
                direction: [0.6, 0.8, 0.0],
                stiffness: 2.0e3,
            },
            AxialDashpot {
                dofs: [3, 6],
                direction: [0.0, 0.28, 0.96],
                stiffness: 5.0e2,
            },
        ];
        let dynamics = Dynamics {
            dt: 1e-3,
            beta: 0.25,
            gamma: 0.5,
            mass_damping: 3.0,
            axial_damping: 2e-3,
        };
        let q0: Vec<f64> = (0..n)
            .map(|i| 0.1 * i as f64 - 0.05 * (i % 3) as f64)
            .collect();
        let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.07 * i as f64).collect();
        let a: Vec<f64> = (0..n).map(|i| 0.02 * (i * i) as f64 - 1.0).collect();
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
        let step = DynamicStep::new(&dynamics, dashpots, &q0, &v, &a);
        let q: Vec<f64> = q0
            .iter()
            .enumerate()
            .map(|(i, x)| x + 1e-3 * (i as f64 - 4.0))
            .collect();
        let force = step.inertial_force(&q, &mass);
        let h = 1e-6;
        let shifted = |k: usize, d: f64| {
            let mut p = q.clone();
            p[k] += d;
            p
        };
        for k in 0..n {
            let fd = (step.kinetic_potential(&shifted(k, h), &mass)
                - step.kinetic_potential(&shifted(k, -h), &mass))
                / (2.0 * h);
            assert!(
                (fd - force[k]).abs() < 1e-6 * force[k].abs().max(1.0),
                "{k}: {fd} vs {}",
                force[k]
            );
        }
        let cons = Constraints::new(n, &[0]);
        let entries = (0..n - 1)
            .flat_map(|i| (0..n - 1).map(move |j| (i, j)))
            .collect();
        let mut tangent = SparseTangent::new(n - 1, entries);
        step.add_to_tangent(&mut tangent, &mass, &cons);
        for col in 1..n {
            let (fp, fm) = (
                step.inertial_force(&shifted(col, h), &mass),
                step.inertial_force(&shifted(col, -h), &mass),
            );
            for row in 1..n {
                let fd = (fp[row] - fm[row]) / (2.0 * h);
                let k = tangent.position(row - 1, col - 1).unwrap();
                let exact = tangent.values[k];
                assert!(
                    (fd - exact).abs() < 1e-6 * exact.abs().max(1.0),
                    "({row}, {col}): {fd} vs {exact}"
                );
            }
        }
    }
}
