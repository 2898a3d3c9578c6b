//! The implicit solver: quasi-static Newton–Raphson with load/displacement stepping, a line
//! search, convergence on both the residual-force and the energy norm, and automatic step cutting;
//! and an implicit dynamic step (Newmark, lumped mass, Rayleigh damping) on the same machinery.
//!
//! Static equilibrium at load factor λ: r(q) = ∇E(q) − λ F = 0 on the free DOFs, with constrained
//! DOFs held at q₀ + λ Δ. Newton: K δ = −r, K = ∇²E (sparse, factorized by faer), q ← q + α δ
//! with α from a backtracking line search on ‖r‖ and the potential Π = E − λ F·q.
//! Converged when ‖r‖ ≤ max(tol_f (‖λF‖ + ‖reactions‖), 1e-12 max EA) and
//! |δ·r| ≤ tol_e max(|δ₁·r₁|, E) (δ₁ the first correction of the step, E the elastic energy; or δ
//! at the round-off of the positions);
//! angular residuals are scaled by 1/l̄ (moment → force) in the norms.

pub mod loading;
pub mod newmark;
pub mod newton;

pub use loading::{AxisPull, Loading};
pub use newmark::Dynamics;
pub use newton::{NewtonSettings, SolveError, StepError, StepReport};

use super::assembly::{BeamAssembler, Constraints, Evaluation};
use super::beam::{self, Reference};
use super::contact::friction::FrictionHistory;
use super::contact::interaction::Contact;
use super::model::{BeamModel, BeamState};
use super::sparse::{Factorization, PhaseTimes, SparseTangent};
use crate::math::vector::{norm, sub};
use newmark::{lumped_mass, DynamicStep};

/// A saved point of a solve to return to: the state, load factor, secant predictor, velocity and
/// acceleration, and the committed contact (friction history).
#[derive(Clone, Debug)]
pub struct Checkpoint {
    state: BeamState,
    lambda: f64,
    last_increment: Option<(Vec<f64>, f64)>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    contact: Option<Contact>,
}

/// The model, its state and loads, and the cached sparse tangent.
pub struct Solver {
    pub model: BeamModel,
    pub state: BeamState,
    pub loading: Loading,
    pub settings: NewtonSettings,
    assembler: BeamAssembler,
    tangent: SparseTangent,
    initial: Vec<f64>,
    /// Current load factor.
    pub lambda: f64,
    /// Scale of each DOF's residual in the norms: 1 for positions, 1/l̄ for angles.
    scale: Vec<f64>,
    /// Absolute residual below which forces are round-off: 1e-12 max(E A) (N).
    force_floor: f64,
    /// Corrections below this are round-off of the positions: 1e-13 × the mean segment length (m).
    position_roundoff: f64,
    /// Total Newton iterations so far.
    pub iterations: usize,
    /// Fiber–fiber and obstacle contact, if any.
    contact: Option<Contact>,
    /// Friction history and touching-pair count of the last accepted evaluation (committed when
    /// the step converges).
    trial_history: Option<(FrictionHistory, usize)>,
    /// Last converged increment (Δq, Δλ), for the secant predictor.
    last_increment: Option<(Vec<f64>, f64)>,
    /// Velocity and acceleration for dynamic steps.
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    lumped_mass: Vec<f64>,
}

/// Converged-iteration outcome.
enum Newton {
    Converged(usize, Factorization),
    Failed(String),
}

impl Solver {
    pub fn new(
        model: BeamModel,
        state: BeamState,
        loading: Loading,
        settings: NewtonSettings,
    ) -> Solver {
        let mut constrained: Vec<usize> = loading.fixed.clone();
        constrained.extend(loading.prescribed.iter().map(|p| p.0));
        // Clamp twist DOFs without a clamp joint carry nothing: hold them.
        for f in 0..model.fibers.len() {
            for end in 0..2 {
                constrained.push(model.clamp_dof(f, end));
            }
        }
        let constraints = Constraints::new(model.dofs, &constrained);
        let (assembler, tangent) = BeamAssembler::new(&model, constraints, &[]);
        let mean_length =
            model.segments.iter().map(|s| s.rest_length).sum::<f64>() / model.segments.len() as f64;
        let mut scale = vec![1.0; model.dofs];
        for &d in &model.twist_dof {
            scale[d] = 1.0 / mean_length;
        }
        for f in 0..model.fibers.len() {
            for end in 0..2 {
                scale[model.clamp_dof(f, end)] = 1.0 / mean_length;
            }
        }
        let position_roundoff = 1e-13 * mean_length;
        let force_floor = 1e-12
            * model
                .fibers
                .iter()
                .map(|b| b.material.youngs_modulus * b.section.area())
                .fold(0.0, f64::max);
        let lumped_mass = lumped_mass(&model);
        let initial = state.q.clone();
        let n = model.dofs;
        Solver {
            model,
            state,
            loading,
            settings,
            assembler,
            tangent,
            initial,
            lambda: 0.0,
            scale,
            force_floor,
            position_roundoff,
            iterations: 0,
            last_increment: None,
            contact: None,
            trial_history: None,
            velocity: vec![0.0; n],
            acceleration: vec![0.0; n],
            lumped_mass,
        }
    }

    /// Attaches contact (fiber–fiber, obstacles); the tangent becomes non-symmetric with friction.
    pub fn with_contact(mut self, contact: Contact) -> Solver {
        self.contact = Some(contact);
        self.refresh_contact_pairs(true);
        self
    }

    /// The attached contact, if any.
    pub fn contact(&self) -> Option<&Contact> {
        self.contact.as_ref()
    }

    /// Saves the current point of the solve (see [`Checkpoint`]).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            state: self.state.clone(),
            lambda: self.lambda,
            last_increment: self.last_increment.clone(),
            velocity: self.velocity.clone(),
            acceleration: self.acceleration.clone(),
            contact: self.contact.clone(),
        }
    }

    /// Returns to a saved point: state, load factor, predictor, velocity, acceleration and
    /// committed friction (the contact pairs are found again at the next solve).
    pub fn restore(&mut self, saved: &Checkpoint) {
        self.state = saved.state.clone();
        self.lambda = saved.lambda;
        self.last_increment = saved.last_increment.clone();
        self.velocity = saved.velocity.clone();
        self.acceleration = saved.acceleration.clone();
        if let (Some(contact), Some(from)) = (self.contact.as_mut(), saved.contact.as_ref()) {
            contact.restore_commit(from);
        }
    }

    /// Makes contact follow cut segments (`broken[s]`; see [`Contact::set_cuts`]) and rebuilds
    /// the candidate pairs and the tangent pattern.
    pub fn cut_contact(&mut self, broken: &[bool]) {
        if let Some(contact) = self.contact.as_mut() {
            contact.set_cuts(&self.model, broken);
            self.refresh_contact_pairs(true);
        }
    }

    /// Finds the candidate contact pairs at the current state and rebuilds the tangent pattern
    /// (and so the symbolic factorization) when they changed.
    fn refresh_contact_pairs(&mut self, force: bool) {
        let Some(contact) = self.contact.as_mut() else {
            return;
        };
        let t = std::time::Instant::now();
        let changed = contact.update_pairs(&self.model, &self.state);
        self.tangent.times.broad_phase += t.elapsed().as_secs_f64();
        if changed || force {
            let extra = contact.pattern(&self.model);
            let times = self.tangent.times;
            let (assembler, tangent) =
                BeamAssembler::new(&self.model, self.assembler.constraints.clone(), &extra);
            self.assembler = assembler;
            self.tangent = tangent;
            self.tangent.times = times;
            self.tangent.symmetric = !contact.has_friction();
            let cons = &self.assembler.constraints;
            let mut blocks = vec![0; cons.free_count];
            for (f, block) in self.model.fibers.iter().enumerate() {
                for d in block.dofs.clone() {
                    if let Some(i) = cons.free(d) {
                        blocks[i] = f;
                    }
                }
            }
            self.tangent.set_blocks(&blocks);
        }
    }

    /// Energy and generalised internal force (beam + contact) at load factor λ, refilling the
    /// tangent. Contact forces act on the nodes like loads: they enter with a minus sign, their
    /// stiffness −∂f/∂x is added to the tangent.
    fn evaluate_all(
        &mut self,
        lambda: f64,
    ) -> Result<(Evaluation, Option<(FrictionHistory, usize)>), StepError> {
        let t = std::time::Instant::now();
        let mut eval = self
            .assembler
            .evaluate(&self.model, &self.state, Some(&mut self.tangent));
        self.add_springs(&mut eval, true);
        self.add_axis_pulls(&mut eval, lambda, true)?;
        let mut history = None;
        if let Some(contact) = &self.contact {
            let tc = std::time::Instant::now();
            let c = contact
                .evaluate(&self.model, &self.state, lambda)
                .map_err(StepError::Contact)?;
            self.tangent.times.contact += tc.elapsed().as_secs_f64();
            eval.energy += c.energy + c.stick_energy;
            eval.gradient
                .iter_mut()
                .zip(&c.force)
                .for_each(|(g, f)| *g -= f);
            // With friction the symmetric part (normal contact + stick springs) also goes to the
            // companion that preconditions the non-symmetric solve.
            if contact.has_friction() {
                self.tangent.split_companion();
            }
            let cons = &self.assembler.constraints;
            for (&(r, col, v), &(_, _, v_sym)) in c.triplets.iter().zip(&c.preconditioner_triplets)
            {
                if let (Some(i), Some(j)) = (cons.free(r), cons.free(col)) {
                    let k = self
                        .tangent
                        .position(i, j)
                        .ok_or(StepError::ContactOutsidePattern)?;
                    self.tangent.add_split(k, v, v_sym);
                }
            }
            history = Some((c.trial_history, c.active_contacts));
        }
        self.tangent.times.assembly += t.elapsed().as_secs_f64();
        Ok((eval, history))
    }

    /// Holding-spring energy, added into `gradient`; returns (energy, |force| sum).
    fn spring_terms(&self, gradient: &mut [f64]) -> (f64, f64) {
        let (mut energy, mut force) = (0.0, 0.0);
        for &(d, k) in &self.loading.springs {
            let u = self.state.q[d] - self.initial[d];
            energy += 0.5 * k * u * u;
            gradient[d] += k * u;
            force += (k * u).abs();
        }
        (energy, force)
    }

    fn add_springs(&mut self, eval: &mut Evaluation, tangent: bool) {
        let (energy, _) = self.spring_terms(&mut eval.gradient);
        eval.energy += energy;
        if tangent {
            for &(d, k) in &self.loading.springs {
                if let Some(i) = self.assembler.constraints.free(d) {
                    let p = self.tangent.position(i, i).expect("diagonal in pattern");
                    self.tangent.values[p] += k;
                }
            }
        }
    }

    /// Adds the axis-pull potential, its gradient and (with `tangent`) its Hessian at load
    /// factor λ (see `AxisPull`).
    fn add_axis_pulls(
        &mut self,
        eval: &mut Evaluation,
        lambda: f64,
        tangent: bool,
    ) -> Result<(), StepError> {
        for pull in &self.loading.axis_pulls {
            let (energy, gradient, hessian) = pull.terms(&self.state.q, lambda);
            eval.energy += energy;
            for (&d, g) in pull.dofs.iter().zip(gradient) {
                eval.gradient[d] += g;
            }
            if !tangent {
                continue;
            }
            let cons = &self.assembler.constraints;
            for (a, &da) in pull.dofs.iter().enumerate() {
                for (b, &db) in pull.dofs.iter().enumerate() {
                    if let (Some(i), Some(j)) = (cons.free(da), cons.free(db)) {
                        let k = self
                            .tangent
                            .position(i, j)
                            .ok_or(StepError::AxisPullOutsidePattern)?;
                        self.tangent.add(k, hessian[a][b]);
                    }
                }
            }
        }
        Ok(())
    }

    /// Total force (N, sum of magnitudes) carried by the holding springs.
    pub fn spring_force(&self) -> f64 {
        let mut scratch = vec![0.0; self.model.dofs];
        self.spring_terms(&mut scratch).1
    }

    /// Commits the contact state (friction history, positions) of a converged step.
    fn commit_contact(&mut self, lambda: f64) {
        if let Some(contact) = self.contact.as_mut() {
            let history = self.trial_history.take().unwrap_or_default();
            contact.commit(&self.model, &self.state, lambda, history);
        }
    }

    /// Phase timings of assembly, factorization and solve so far.
    pub fn times(&self) -> PhaseTimes {
        self.tangent.times
    }

    /// Nonzeros of the tangent.
    pub fn tangent_nonzeros(&self) -> usize {
        self.tangent.nnz()
    }

    /// Number of free DOFs.
    pub fn free_dofs(&self) -> usize {
        self.assembler.constraints.free_count
    }

    /// Internal generalised forces ∇E at the current state (all DOFs; at constrained DOFs these
    /// are the reactions).
    pub fn internal_forces(&self) -> Evaluation {
        let mut eval = self.assembler.evaluate(&self.model, &self.state, None);
        let (energy, _) = self.spring_terms(&mut eval.gradient);
        eval.energy += energy;
        for pull in &self.loading.axis_pulls {
            let (energy, gradient, _) = pull.terms(&self.state.q, self.lambda);
            eval.energy += energy;
            for (&d, g) in pull.dofs.iter().zip(gradient) {
                eval.gradient[d] += g;
            }
        }
        if let Some(contact) = &self.contact {
            if let Ok(c) = contact.evaluate(&self.model, &self.state, self.lambda) {
                eval.energy += c.energy + c.stick_energy;
                eval.gradient
                    .iter_mut()
                    .zip(&c.force)
                    .for_each(|(g, f)| *g -= f);
            }
        }
        eval
    }

    fn apply_constraints(&mut self, lambda: f64) {
        for &d in &self.loading.fixed {
            self.state.q[d] = self.initial[d];
        }
        for &(d, delta) in &self.loading.prescribed {
            self.state.q[d] = self.initial[d] + lambda * delta;
        }
    }

    fn external(&self, lambda: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.model.dofs];
        for &(d, v) in &self.loading.forces {
            f[d] += lambda * v;
        }
        f
    }

    /// Starts a new loading stage from the current converged state: it becomes the reference
    /// (λ = 0; fixed DOFs are held and prescribed DOFs moved by λ·Δ from their current values,
    /// holding springs act from the current positions), `loading` replaces the old loads, the
    /// friction history is kept, the secant predictor is reset and obstacles stay where the
    /// last stage left them. `loading` must constrain the same DOFs as before (the tangent
    /// pattern is built for them); axis pulls of the finished stage that must stay on are
    /// passed with `ramped = false`.
    pub fn start_stage(&mut self, loading: Loading) -> Result<(), StepError> {
        let constrained = |l: &Loading| {
            let mut d: Vec<usize> = l.fixed.clone();
            d.extend(l.prescribed.iter().map(|p| p.0));
            d.sort_unstable();
            d.dedup();
            d
        };
        if constrained(&loading) != constrained(&self.loading) {
            return Err(StepError::StageChangesConstraints);
        }
        self.loading = loading;
        self.initial = self.state.q.clone();
        self.lambda = 0.0;
        self.last_increment = None;
        if let Some(contact) = self.contact.as_mut() {
            contact.start_stage();
        }
        Ok(())
    }

    /// Carries the reference directors forward to the current tangents (the frames do not change).
    fn update_references(&mut self) {
        for s in 0..self.model.segments.len() {
            let [a, b] = self.model.segments[s].nodes;
            let e = sub(
                self.model.position(&self.state, b),
                self.model.position(&self.state, a),
            );
            let l = norm(e);
            let t = e.map(|c| c / l);
            let u = beam::transport_value(t, &self.state.refs[s]);
            self.state.refs[s] = Reference { t, u };
        }
    }

    /// Advances the load factor to `target` with step cutting; returns the step report.
    /// Each increment starts from a secant predictor: the last converged increment scaled to
    /// the new load increment (q ← q + (Δλ/Δλ_prev) Δq_prev), which keeps Newton in its
    /// quadratic range through large rotations of slender fibers.
    pub fn solve_to(&mut self, target: f64) -> Result<StepReport, SolveError> {
        let mut increment = target - self.lambda;
        let mut cuts = 0;
        let mut iterations = 0;
        let mut factorization = Factorization::Cholesky;
        while (target - self.lambda).abs() > 1e-14 * target.abs().max(1.0) {
            let step = if increment.abs() > (target - self.lambda).abs() {
                target - self.lambda
            } else {
                increment
            };
            let saved = self.state.clone();
            let lambda = self.lambda + step;
            if let Some((dq, dl)) = &self.last_increment {
                let ratio = step / dl;
                for (q, d) in self.state.q.iter_mut().zip(dq) {
                    *q += ratio * d;
                }
            } else if self.tangent_predictor(lambda).is_err() {
                // no predictor: Newton starts from the prescribed motion alone
                self.state = saved.clone();
            }
            match self.newton(lambda, None) {
                Newton::Converged(it, kind) => {
                    iterations += it;
                    factorization = kind;
                    let dq: Vec<f64> = self
                        .state
                        .q
                        .iter()
                        .zip(&saved.q)
                        .map(|(a, b)| a - b)
                        .collect();
                    self.last_increment = Some((dq, step));
                    self.lambda = lambda;
                    self.commit_contact(lambda);
                    self.update_references();
                    increment = (2.0 * step)
                        .abs()
                        .min((target - self.lambda).abs().max(step.abs()))
                        * step.signum();
                }
                Newton::Failed(why) => {
                    self.state = saved;
                    cuts += 1;
                    if cuts > self.settings.max_step_cuts {
                        return Err(SolveError {
                            lambda,
                            message: format!(
                                "Newton did not converge after {} step cuts ({why}); the load may exceed what the structure carries (e.g. beyond a limit point) or the steps are too large: raise `test.steps` or `line.max_step_cuts`",
                                self.settings.max_step_cuts
                            ),
                        });
                    }
                    increment = 0.5 * step;
                }
            }
        }
        let energy = self.internal_forces().energy;
        Ok(StepReport {
            lambda: self.lambda,
            iterations,
            cuts,
            energy,
            factorization,
        })
    }

    /// Predictor for a step without a secant history: with the tangent K at the converged state
    /// and the residual r once the constrained DOFs have moved to load factor λ,
    /// q_free ← q_free − K⁻¹ r. For a linear structure this is the solution (the prescribed
    /// motion spread over the free DOFs); without it the segments next to the moved DOFs take
    /// all of the motion, and with short segments the first Newton tangents are indefinite
    /// (measured: a 7-fiber yarn, 500 segments, 0.5 % stretch in one step: 26 s with two LU
    /// solves without, 1.8 s with the predictor).
    fn tangent_predictor(&mut self, lambda: f64) -> Result<(), StepError> {
        self.refresh_contact_pairs(false);
        self.evaluate_all(self.lambda)?;
        self.apply_constraints(lambda);
        let eval = self.internal_forces();
        let neg: Vec<f64> = self
            .residual(&eval, &self.external(lambda), None)
            .iter()
            .map(|v| -v)
            .collect();
        let (delta, _) = self.tangent.solve(&neg).map_err(StepError::LinearSolve)?;
        let cons = &self.assembler.constraints;
        for d in 0..self.model.dofs {
            if let Some(i) = cons.free(d) {
                self.state.q[d] += delta[i];
            }
        }
        Ok(())
    }

    /// Re-solves static equilibrium at the current load factor (after the model changed, e.g.
    /// damaged stiffnesses), commits the friction there and drops the secant predictor; on failure
    /// the state is left as it was.
    pub fn equilibrate(&mut self) -> Result<StepReport, SolveError> {
        let saved = self.state.clone();
        match self.newton(self.lambda, None) {
            Newton::Converged(iterations, factorization) => {
                self.commit_contact(self.lambda);
                self.update_references();
                // The last load increment no longer predicts the changed model's response.
                self.last_increment = None;
                Ok(StepReport {
                    lambda: self.lambda,
                    iterations,
                    cuts: 0,
                    energy: self.internal_forces().energy,
                    factorization,
                })
            }
            Newton::Failed(why) => {
                self.state = saved;
                Err(SolveError {
                    lambda: self.lambda,
                    message: format!(
                        "equilibrium after a stiffness change did not converge ({why})"
                    ),
                })
            }
        }
    }

    /// Residual on free DOFs (static: ∇E − λF; dynamic adds inertia and damping).
    fn residual(&self, eval: &Evaluation, external: &[f64], inertia: Option<&[f64]>) -> Vec<f64> {
        let cons = &self.assembler.constraints;
        let mut r = vec![0.0; cons.free_count];
        for d in 0..self.model.dofs {
            if let Some(i) = cons.free(d) {
                r[i] = eval.gradient[d] - external[d] + inertia.map_or(0.0, |m| m[d]);
            }
        }
        r
    }

    fn scaled_norm(&self, r: &[f64]) -> f64 {
        let cons = &self.assembler.constraints;
        let mut s = 0.0;
        for d in 0..self.model.dofs {
            if let Some(i) = cons.free(d) {
                s += (r[i] * self.scale[d]).powi(2);
            }
        }
        s.sqrt()
    }

    /// Reference force: ‖λF‖ + ‖reactions‖ (scaled).
    fn reference_force(&self, eval: &Evaluation, external: &[f64]) -> f64 {
        let cons = &self.assembler.constraints;
        let (mut fe, mut fr) = (0.0, 0.0);
        for d in 0..self.model.dofs {
            let s = self.scale[d];
            if cons.free(d).is_some() {
                fe += (external[d] * s).powi(2);
            } else {
                fr += (eval.gradient[d] * s).powi(2);
            }
        }
        fe.sqrt() + fr.sqrt()
    }

    /// Newton iterations at load factor λ. `dynamic`: (Newmark coefficients, predictor) for a
    /// dynamic step, whose residual adds M a + C v.
    fn newton(&mut self, lambda: f64, dynamic: Option<&DynamicStep>) -> Newton {
        self.apply_constraints(lambda);
        let external = self.external(lambda);
        let cons = self.assembler.constraints.clone();
        let free_dofs: Vec<usize> = (0..self.model.dofs)
            .filter(|&d| cons.free(d).is_some())
            .collect();
        let mut first_energy_norm: Option<f64> = None;
        self.refresh_contact_pairs(false);
        let (mut eval, mut history) = match self.evaluate_all(lambda) {
            Ok(x) => x,
            Err(e) => return Newton::Failed(e.to_string()),
        };
        for it in 1..=self.settings.max_iterations {
            let inertia = dynamic.map(|d| d.inertial_force(&self.state.q, &self.lumped_mass));
            if let Some(d) = dynamic {
                d.add_to_tangent(&mut self.tangent, &self.lumped_mass, &cons);
            }
            let r = self.residual(&eval, &external, inertia.as_deref());
            if r.iter().any(|v| !v.is_finite()) {
                return Newton::Failed("non-finite residual".into());
            }
            let neg: Vec<f64> = r.iter().map(|v| -v).collect();
            let (delta, k) = match self.tangent.solve(&neg) {
                Ok(x) => x,
                Err(e) => return Newton::Failed(e.to_string()),
            };
            self.iterations += 1;
            let energy_norm = delta.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>().abs();
            let first = *first_energy_norm.get_or_insert(energy_norm.max(f64::MIN_POSITIVE));
            // Line search: halve α until the residual or the potential decreases.
            let r0 = self.scaled_norm(&r);
            let pot0 = eval.energy - dot_full(&external, &self.state.q)
                + dynamic.map_or(0.0, |d| {
                    d.kinetic_potential(&self.state.q, &self.lumped_mass)
                });
            let base = self.state.q.clone();
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..8 {
                for (k, &d) in free_dofs.iter().enumerate() {
                    self.state.q[d] = base[d] + alpha * delta[k];
                }
                let (trial, trial_history) = match self.evaluate_all(lambda) {
                    Ok(x) => x,
                    Err(e) => return Newton::Failed(e.to_string()),
                };
                let inertia = dynamic.map(|d| d.inertial_force(&self.state.q, &self.lumped_mass));
                let rt = self.residual(&trial, &external, inertia.as_deref());
                let pot = trial.energy - dot_full(&external, &self.state.q)
                    + dynamic.map_or(0.0, |d| {
                        d.kinetic_potential(&self.state.q, &self.lumped_mass)
                    });
                let rn = self.scaled_norm(&rt);
                if rn.is_finite() && pot.is_finite() && (rn <= r0 || pot <= pot0) {
                    accepted = Some((trial, rn, trial_history));
                    break;
                }
                alpha *= 0.5;
            }
            let Some((trial, rn, trial_history)) = accepted else {
                // Already in equilibrium to round-off: no step can decrease the residual.
                let limit = (self.settings.force_tolerance
                    * self.reference_force(&eval, &external))
                .max(self.force_floor);
                if r0 <= limit {
                    for &d in &free_dofs {
                        self.state.q[d] = base[d];
                    }
                    self.trial_history = history;
                    return Newton::Converged(it, k);
                }
                return Newton::Failed(
                    "the line search found no decrease of residual or energy".into(),
                );
            };
            eval = trial;
            history = trial_history;
            let force_limit = (self.settings.force_tolerance
                * self.reference_force(&eval, &external))
            .max(self.force_floor);
            let converged_force = rn <= force_limit;
            let largest = free_dofs
                .iter()
                .zip(&delta)
                .fold(0.0f64, |m, (&d, v)| m.max((v / self.scale[d]).abs()));
            let roundoff = largest * alpha <= self.position_roundoff;
            let energy_scale = first.max(eval.energy.abs());
            let converged_energy =
                energy_norm * alpha <= self.settings.energy_tolerance * energy_scale || roundoff;
            if std::env::var_os("FIBERMECH_DEBUG").is_some() {
                eprintln!("it {it} ({k:?}): |r| {rn:.3e} (limit {force_limit:.3e}) energy {:.3e} (first {first:.3e}) alpha {alpha}", energy_norm * alpha);
            }
            if converged_force && converged_energy {
                self.trial_history = history;
                return Newton::Converged(it, k);
            }
        }
        Newton::Failed(format!(
            "no convergence in {} Newton iterations",
            self.settings.max_iterations
        ))
    }

    /// One implicit dynamic step of size `dyn.dt` to load factor λ (Newmark).
    pub fn dynamic_step(
        &mut self,
        lambda: f64,
        dynamics: &Dynamics,
    ) -> Result<StepReport, SolveError> {
        let step = DynamicStep::new(dynamics, &self.state.q, &self.velocity, &self.acceleration);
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
        let outcome = self.newton(lambda, Some(&step));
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
            Newton::Failed(why) => {
                self.state = saved;
                Err(SolveError {
                    lambda,
                    message: format!("dynamic step did not converge ({why}); reduce the time step"),
                })
            }
        }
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

fn dot_full(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
