//! Implicit dynamic steps of the solver (Newmark, lumped mass, Rayleigh damping; the
//! coefficients in [`super::newmark`]) on the same Newton iteration as the static steps.

use super::newmark::{AxialDashpot, DynamicStep, Dynamics};
use super::newton::{LineSearch, Newton};
use super::settings::{SolveError, StepReport};
use super::system::Solver;

impl Solver {
    /// One implicit dynamic step of size `dyn.dt` to load factor λ (Newmark), the axial
    /// dashpots (if β_K > 0) those of the current state.
    pub fn dynamic_step(
        &mut self,
        lambda: f64,
        dynamics: &Dynamics,
    ) -> Result<StepReport, SolveError> {
        let dashpots = if dynamics.axial_damping > 0.0 {
            self.axial_dashpots()
        } else {
            Vec::new()
        };
        self.dynamic_step_with(lambda, dynamics, dashpots)
    }

    /// [`Solver::dynamic_step`] with the given axial dashpots (held over a step that is
    /// repeated, so that its damping work is booked with the C it ran with).
    pub fn dynamic_step_with(
        &mut self,
        lambda: f64,
        dynamics: &Dynamics,
        dashpots: Vec<AxialDashpot>,
    ) -> Result<StepReport, SolveError> {
        let step = DynamicStep::new(
            dynamics,
            dashpots,
            &self.state.q,
            &self.velocity,
            &self.acceleration,
        );
        let saved = self.state.clone();
        // The inertial force M (q − q̃)/(β Δt²) carries the round-off of the positions amplified
        // by 1/Δt²: below that floor the residual cannot fall (short steps, e.g. through a
        // break); the static floor stays the lower bound.
        let static_floor = self.force_floor;
        let c = 1.0 / (dynamics.beta * dynamics.dt * dynamics.dt)
            + dynamics.mass_damping * dynamics.gamma / (dynamics.beta * dynamics.dt);
        let inertial_roundoff = (0..self.model.dofs)
            .map(|d| (c * self.lumped_mass[d] * self.state.q[d] * self.scale[d]).powi(2))
            .sum::<f64>()
            .sqrt()
            * 64.0
            * f64::EPSILON;
        self.force_floor = static_floor.max(inertial_roundoff);
        let outcome = self.newton(lambda, Some(&step), LineSearch::ResidualOrPotential);
        self.force_floor = static_floor;
        match outcome {
            Newton::Converged(it, kind) => {
                let (v, a) = step.update(&self.state.q);
                self.velocity = v;
                self.acceleration = a;
                for &d in self
                    .loading
                    .fixed
                    .iter()
                    .chain(self.loading.prescribed.iter().map(|p| &p.0))
                {
                    self.acceleration[d] = 0.0;
                }
                self.lambda = lambda;
                self.commit_contact(lambda);
                self.update_references();
                let energy = self.internal_forces().energy;
                Ok(StepReport {
                    lambda,
                    iterations: it,
                    cuts: 0,
                    energy,
                    factorization: kind,
                })
            }
            Newton::Failed(why) | Newton::Exhausted(why) => {
                self.state = saved;
                Err(SolveError {
                    lambda,
                    message: format!("dynamic step did not converge ({why}); reduce the time step"),
                })
            }
        }
    }

    /// The segments' axial dashpots at the current state (see [`AxialDashpot`]), of the elastic
    /// stiffness E A / l of every segment, damaged or not: C then changes from step to step only
    /// with the segments' directions, so the damping work Δt v̄ᵀ C v̄ books the release exactly.
    /// (Scaled by the integrity, C falls with the softening from one step to the next, and the
    /// books of short snap-backs missed by 0.5–1.8 %; a softening segment's dashpot slows the
    /// crack's opening, and its work is damping.)
    pub fn axial_dashpots(&self) -> Vec<AxialDashpot> {
        let model = &self.model;
        model
            .fibers
            .iter()
            .flat_map(|block| block.segments.clone().map(move |s| (block, s)))
            .map(|(block, s)| {
                let seg = &model.segments[s];
                let [a, b] = seg.nodes;
                let (xa, xb) = (
                    model.position(&self.state, a),
                    model.position(&self.state, b),
                );
                let axis: [f64; 3] = std::array::from_fn(|c| xb[c] - xa[c]);
                let length = axis.iter().map(|x| x * x).sum::<f64>().sqrt();
                AxialDashpot {
                    dofs: [model.node_dof[a], model.node_dof[b]],
                    direction: axis.map(|x| x / length),
                    stiffness: block.material.youngs_modulus * block.section.area()
                        / seg.rest_length,
                }
            })
            .collect()
    }

    /// Kinetic energy ½ vᵀ M v (J).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self
            .velocity
            .iter()
            .zip(&self.lumped_mass)
            .map(|(v, m)| m * v * v)
            .sum::<f64>()
    }

    /// Starts a dynamic phase from rest at the current state and load factor: v = 0 and the
    /// consistent acceleration a = M⁻¹ (λF − ∇E) on the free DOFs (0 on the constrained ones).
    pub fn start_dynamics(&mut self) {
        self.apply_constraints(self.lambda);
        let gradient = self.internal_forces().gradient;
        let external = self.external(self.lambda);
        let cons = &self.assembler.constraints;
        self.velocity = vec![0.0; self.model.dofs];
        self.acceleration = (0..self.model.dofs)
            .map(|d| match cons.free(d) {
                Some(_) if self.lumped_mass[d] > 0.0 => {
                    (external[d] - gradient[d]) / self.lumped_mass[d]
                }
                _ => 0.0,
            })
            .collect();
    }

    /// Stops all motion: v = a = 0 (the next dynamic step starts from rest).
    pub fn halt(&mut self) {
        self.velocity = vec![0.0; self.model.dofs];
        self.acceleration = vec![0.0; self.model.dofs];
    }

    /// Velocities of the last dynamic step (m/s, rad/s).
    pub fn velocity(&self) -> &[f64] {
        &self.velocity
    }

    /// Lumped mass of each DOF (kg; kg·m² for twists).
    pub fn lumped_mass(&self) -> &[f64] {
        &self.lumped_mass
    }

    /// Sets initial velocities (m/s, rad/s) for a dynamic run.
    pub fn set_velocity(&mut self, v: Vec<f64>) {
        self.velocity = v;
    }
}
