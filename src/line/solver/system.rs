//! The solver's data: the model, its state and loads, the cached sparse tangent, the contact and
//! the dynamic state; building it, evaluating forces and tangents, and the loading stages. The
//! Newton iteration is in [`super::newton`], the dynamic steps in [`super::dynamic`].

use super::loading::Loading;
use super::newmark::lumped_mass;
use super::settings::{NewtonSettings, StepError};
use crate::line::assembly::{BeamAssembler, Constraints, Evaluation};
use crate::line::beam::{self, Reference};
use crate::line::contact::assembly::{ContactAssembly, LocalTangent};
use crate::line::contact::friction::TrialFriction;
use crate::line::contact::interaction::Contact;
use crate::line::model::{BeamModel, BeamState};
use crate::line::sparse::{PhaseTimes, SparseTangent};
use crate::math::vector::{norm, sub};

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
    pub(super) assembler: BeamAssembler,
    pub(super) tangent: SparseTangent,
    pub(super) initial: Vec<f64>,
    /// Current load factor.
    pub lambda: f64,
    /// Scale of each DOF's residual in the norms: 1 for positions, 1/l̄ for angles.
    pub(super) scale: Vec<f64>,
    /// Absolute residual below which forces are round-off: 1e-12 max(E A) (N).
    pub(super) force_floor: f64,
    /// Corrections below this are round-off of the positions: 1e-13 × the mean segment length (m).
    pub(super) position_roundoff: f64,
    /// Total Newton iterations so far.
    pub iterations: usize,
    /// Fiber–fiber and obstacle contact, if any.
    pub(super) contact: Option<Contact>,
    /// Friction history and touching-pair count of the last accepted evaluation (committed when
    /// the step converges).
    pub(super) trial_history: Option<(TrialFriction, usize)>,
    /// Last converged increment (Δq, Δλ), for the secant predictor.
    pub(super) last_increment: Option<(Vec<f64>, f64)>,
    /// Velocity and acceleration for dynamic steps.
    pub(super) velocity: Vec<f64>,
    pub(super) acceleration: Vec<f64>,
    pub(super) lumped_mass: Vec<f64>,
}

/// What Newton can resolve in double precision: (position round-off, force floor).
///
/// Coordinates carry a round-off of ε|x|, which a segment of length l turns into a strain error
/// ε|x|/l and a force error E A ε|x|/l per node; the residual norm over n nodes then cannot fall
/// below ≈ E A ε (|x|/l_min) √n. The floors are 10⁻¹³ l_mean and 10⁻¹² E A, raised to these
/// round-off levels (×4 and ×32 for the sums) when a model is fine or far from the origin (1000
/// segments of 1 µm at 1 mm from it: 5 × 10⁻¹⁰ E A). The ×32 (it was ×8) is measured: a 2 × 2
/// plain-weave cell of thick lumped fibers pressed by platens stalls at 1.0–1.9 × the ×8 level
/// whatever the contact stiffness (10⁸–10¹⁰ N/m²), with Newton corrections of 10⁻¹⁹ m.
fn roundoff_floors(model: &BeamModel, state: &BeamState, mean_length: f64) -> (f64, f64) {
    let extent = model
        .node_dof
        .iter()
        .flat_map(|&d| state.q[d..d + 3].iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let shortest = model
        .segments
        .iter()
        .map(|s| s.rest_length)
        .fold(f64::INFINITY, f64::min);
    let stiffest = model
        .fibers
        .iter()
        .map(|b| b.material.youngs_modulus * b.section.area())
        .fold(0.0, f64::max);
    let nodes = model.node_dof.len() as f64;
    let position = (1e-13 * mean_length).max(4.0 * f64::EPSILON * extent);
    let force =
        (1e-12 * stiffest).max(32.0 * f64::EPSILON * stiffest * (extent / shortest) * nodes.sqrt());
    (position, force)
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
        let (position_roundoff, force_floor) = roundoff_floors(&model, &state, mean_length);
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
    pub(super) fn refresh_contact_pairs(&mut self, force: bool) {
        let Some(contact) = self.contact.as_mut() else {
            return;
        };
        let t = std::time::Instant::now();
        let changed = contact.update_pairs(&self.model, &self.state);
        self.tangent.times.broad_phase += t.elapsed().as_secs_f64();
        self.tangent.times.pair_searches += 1;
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
    pub(super) fn evaluate_all(
        &mut self,
        lambda: f64,
    ) -> Result<(Evaluation, Option<(TrialFriction, usize)>), StepError> {
        let t = std::time::Instant::now();
        let mut eval = self
            .assembler
            .evaluate(&self.model, &self.state, Some(&mut self.tangent));
        self.add_springs(&mut eval, true);
        self.add_axis_pulls(&mut eval, lambda, true)?;
        let mut history = None;
        if let Some(contact) = &self.contact {
            // With friction the symmetric part (normal contact + stick springs) also goes to the
            // companion that preconditions the non-symmetric solve.
            if contact.has_friction() {
                self.tangent.split_companion();
            }
            let tc = std::time::Instant::now();
            let (cons, tangent) = (&self.assembler.constraints, &mut self.tangent);
            let mut outside_pattern = false;
            let mut add_block = |block: LocalTangent| {
                let free: [Option<usize>; 12] =
                    std::array::from_fn(|k| block.dofs.get(k).and_then(|&d| cons.free(d)));
                let free = &free[..block.dofs.len()];
                outside_pattern |=
                    !tangent.add_dense_block(free, block.stiffness, block.preconditioner);
            };
            let c = contact
                .evaluate(&self.model, &self.state, lambda, &mut add_block)
                .map_err(StepError::Contact)?;
            if outside_pattern {
                return Err(StepError::ContactOutsidePattern);
            }
            self.tangent.times.contact += tc.elapsed().as_secs_f64();
            add_contact(&mut eval, &c);
            history = Some((c.trial, c.active_contacts));
        }
        self.tangent.times.assembly += t.elapsed().as_secs_f64();
        self.tangent.times.tangent_assemblies += 1;
        Ok((eval, history))
    }

    /// [`Solver::evaluate_all`] without the tangent (which keeps its values): the same energy,
    /// force and trial friction states.
    pub(super) fn evaluate_forces(
        &self,
        lambda: f64,
    ) -> Result<(Evaluation, Option<(TrialFriction, usize)>), StepError> {
        let mut eval = self.beam_forces(lambda);
        let mut history = None;
        if let Some(contact) = &self.contact {
            let c = contact
                .evaluate_forces(&self.model, &self.state, lambda)
                .map_err(StepError::Contact)?;
            add_contact(&mut eval, &c);
            history = Some((c.trial, c.active_contacts));
        }
        Ok((eval, history))
    }

    /// Holding-spring energy, added into `gradient`; returns (energy, |force| sum).
    pub(super) fn spring_terms(&self, gradient: &mut [f64]) -> (f64, f64) {
        let (mut energy, mut force) = (0.0, 0.0);
        for &(d, k) in &self.loading.springs {
            let u = self.state.q[d] - self.initial[d];
            energy += 0.5 * k * u * u;
            gradient[d] += k * u;
            force += (k * u).abs();
        }
        (energy, force)
    }

    pub(super) fn add_springs(&mut self, eval: &mut Evaluation, tangent: bool) {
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
    pub(super) fn add_axis_pulls(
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
    pub(super) fn commit_contact(&mut self, lambda: f64) {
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
        let mut eval = self.beam_forces(self.lambda);
        if let Some(contact) = &self.contact {
            if let Ok(c) = contact.evaluate_forces(&self.model, &self.state, self.lambda) {
                add_contact(&mut eval, &c);
            }
        }
        eval
    }

    /// Beam, holding-spring and axis-pull energy and force at load factor λ (no tangent).
    fn beam_forces(&self, lambda: f64) -> Evaluation {
        let mut eval = self.assembler.evaluate(&self.model, &self.state, None);
        let (energy, _) = self.spring_terms(&mut eval.gradient);
        eval.energy += energy;
        for pull in &self.loading.axis_pulls {
            let (energy, gradient, _) = pull.terms(&self.state.q, lambda);
            eval.energy += energy;
            for (&d, g) in pull.dofs.iter().zip(gradient) {
                eval.gradient[d] += g;
            }
        }
        eval
    }

    pub(super) fn apply_constraints(&mut self, lambda: f64) {
        for &d in &self.loading.fixed {
            self.state.q[d] = self.initial[d];
        }
        for &(d, delta) in &self.loading.prescribed {
            self.state.q[d] = self.initial[d] + lambda * delta;
        }
    }

    pub(super) fn external(&self, lambda: f64) -> Vec<f64> {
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

    /// [`Solver::start_stage`], with the obstacles moving by `motion` (m, one translation per
    /// obstacle, ramped with λ) over the new stage.
    pub fn start_stage_moving_obstacles(
        &mut self,
        loading: Loading,
        motion: &[[f64; 3]],
    ) -> Result<(), StepError> {
        self.start_stage(loading)?;
        if let Some(contact) = self.contact.as_mut() {
            contact.set_obstacle_motion(motion);
        }
        Ok(())
    }

    /// Carries the reference directors forward to the current tangents (the frames do not change).
    pub(super) fn update_references(&mut self) {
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
}

/// Adds a contact assembly to an evaluation: its energies, and its forces, which act on the
/// nodes like loads (minus sign in ∇E).
fn add_contact(eval: &mut Evaluation, c: &ContactAssembly) {
    eval.energy += c.energy + c.stick_energy;
    eval.gradient
        .iter_mut()
        .zip(&c.force)
        .for_each(|(g, f)| *g -= f);
}
