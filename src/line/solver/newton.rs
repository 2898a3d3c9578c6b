//! Quasi-static Newton–Raphson: load stepping with step cuts and a secant (or tangent)
//! predictor, the iteration with its backtracking line search, and the convergence tests on the
//! residual-force and the energy norm (module doc of [`super`]).

use super::newmark::DynamicStep;
use super::settings::{SolveError, StepError, StepReport};
use super::system::Solver;
use crate::line::assembly::Evaluation;
use crate::line::sparse::{Factorization, LinearSolveError, BICGSTAB_TOLERANCE};

/// The loosest relative tolerance of an iterative linear solve in a Newton iteration
/// ([`forcing_term`]).
const LOOSEST_FORCING: f64 = 1e-3;

/// How close to its force limit an attempt that ran out of iterations must have come to be
/// resumed rather than restarted from the step's start (`Newton::Exhausted`): within two
/// orders of magnitude, in the basin of the solution it approached. The touching 37-fiber
/// yarn's 0.5 % frictional step (`bench yarn --fibers 37 --segments 200`) ends its first 30
/// iterations at 3.6e-8 N against 7.2e-10 N and the resumed attempt converges in 4 (34
/// iterations in all, 53 when the retry started again from the step's start). An attempt that
/// only crawled (the damaged yarn of `damage_contact_yarn_tension_im7` at α = 1/4–1/2, |r| ≈
/// 6e-5 N against 6e-12 N) is restarted as before, where the restart converges.
const RESUMABLE_RESIDUAL: f64 = 100.0;

/// What a Newton line search accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum LineSearch {
    /// A step that lowers the residual or the potential.
    ResidualOrPotential,
    /// A step that lowers the residual (frictional solves whose first attempt failed, see
    /// [`Solver::solve_to`]).
    Residual,
}

/// Converged-iteration outcome.
pub(super) enum Newton {
    Converged(usize, Factorization),
    Failed(String),
    /// The iteration limit was reached with the state at an accepted iterate whose residual is
    /// within [`RESUMABLE_RESIDUAL`] times the force limit: near the solution, a better start
    /// for another attempt.
    Exhausted(String),
}

impl Solver {
    /// Advances the load factor to `target` with step cutting; returns the step report.
    /// Each increment starts from a secant predictor: the last converged increment scaled to
    /// the new load increment (q ← q + (Δλ/Δλ_prev) Δq_prev), which keeps Newton in its
    /// quadratic range through large rotations of slender fibers.
    pub fn solve_to(&mut self, target: f64) -> Result<StepReport, SolveError> {
        let mut increment = target - self.lambda;
        let mut cuts = 0;
        let mut iterations = 0;
        let mut factorization = Factorization::Cholesky;
        let frictional = self.contact.as_ref().is_some_and(|c| c.has_friction());
        let mut search = LineSearch::ResidualOrPotential;
        // The step's start, kept while an attempt resumes from where an exhausted one stopped.
        let mut resumed = None;
        while (target - self.lambda).abs() > 1e-14 * target.abs().max(1.0) {
            let step = if increment.abs() > (target - self.lambda).abs() {
                target - self.lambda
            } else {
                increment
            };
            let lambda = self.lambda + step;
            let resuming = resumed.is_some();
            let saved = resumed.take().unwrap_or_else(|| self.state.clone());
            // A resumed attempt starts from the exhausted one's last iterate: no predictor.
            if !resuming {
                if let Some((dq, dl)) = &self.last_increment {
                    let ratio = step / dl;
                    for (q, d) in self.state.q.iter_mut().zip(dq) {
                        *q += ratio * d;
                    }
                } else if self.tangent_predictor(lambda).is_err() {
                    // no predictor: Newton starts from the prescribed motion alone
                    self.state = saved.clone();
                }
            }
            match self.newton(lambda, None, search) {
                Newton::Converged(it, kind) => {
                    search = LineSearch::ResidualOrPotential;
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
                // With friction the forces have no potential, so a lower "energy" is no sign
                // of progress: steps accepted on it can let stick/slip switching cycle at
                // |r| ≈ 1e-6 N until the iteration limit (issue 11 item 4). Such a step is
                // tried once more with the residual alone deciding (the merit function ½|r|²,
                // Dennis & Schnabel 1996, §6.5) before it is cut. The potential stays first: far
                // from equilibrium it is the better guide (a twisted yarn pulled 1 % in one step
                // crawls at α ≤ 1/8 on the residual alone).
                // An attempt that ran out of iterations while the residual still fell is resumed
                // from where it stopped (Newton's start is free: the friction's trial state is
                // returned from the committed one at any iterate); if that fails too, the step's
                // start is tried once more with the residual alone before the step is cut.
                Newton::Exhausted(_) if frictional && search == LineSearch::ResidualOrPotential => {
                    search = LineSearch::Residual;
                    resumed = Some(saved);
                }
                Newton::Failed(_) | Newton::Exhausted(_) if resuming => {
                    self.state = saved;
                }
                Newton::Failed(_) if frictional && search == LineSearch::ResidualOrPotential => {
                    self.state = saved;
                    search = LineSearch::Residual;
                }
                Newton::Failed(why) | Newton::Exhausted(why) => {
                    self.state = saved;
                    search = LineSearch::ResidualOrPotential;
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

    /// Moves to load factor λ along the tangent of the current converged state, without Newton
    /// iterations: the first-order response q(λ) = q − K⁻¹ r(λ) of [`Solver::tangent_predictor`]
    /// (exact for a linear structure; friction as the stick tangent of the committed state). For
    /// probes of an initial stiffness: restore a checkpoint afterwards.
    pub fn linear_response(&mut self, lambda: f64) -> Result<(), SolveError> {
        self.tangent_predictor(lambda).map_err(|e| SolveError {
            lambda,
            message: format!("the linear response: {e}"),
        })?;
        self.lambda = lambda;
        Ok(())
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
        self.tangent.set_iterative_tolerance(BICGSTAB_TOLERANCE);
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
        match self.newton(self.lambda, None, LineSearch::ResidualOrPotential) {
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
            Newton::Failed(why) | Newton::Exhausted(why) => {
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
    pub(super) fn residual(
        &self,
        eval: &Evaluation,
        external: &[f64],
        inertia: Option<&[f64]>,
    ) -> Vec<f64> {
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

    /// The force criterion's limit on the scaled residual: the force tolerance times the
    /// reference force, at least the round-off floor.
    fn force_limit(&self, eval: &Evaluation, external: &[f64]) -> f64 {
        (self.settings.force_tolerance * self.reference_force(eval, external)).max(self.force_floor)
    }

    /// The residual that rounding the state to doubles leaves, measured on the tangent: the
    /// scaled norm of the RMS response of K to independent roundings of ±ε|qⱼ|/2 (half a unit
    /// in the last place of each free unknown, at most; [`SparseTangent::rounding_response`]).
    /// Where the line search finds no decrease, a residual below it is equilibrium to
    /// round-off, whatever the estimated [`Solver::force_floor`] (a lumped 3-D cell of thick
    /// straight fibers stalls at 5.4e-8 N: 0.4 of this floor, 1.3e-7 N, and 1.45 × the estimate).
    ///
    /// [`SparseTangent::rounding_response`]: crate::line::sparse::SparseTangent::rounding_response
    fn rounding_floor(&self, free_dofs: &[usize], q: &[f64]) -> f64 {
        let rounding: Vec<f64> = free_dofs
            .iter()
            .map(|&d| 0.5 * f64::EPSILON * q[d].abs())
            .collect();
        let response = self.tangent.rounding_response(&rounding);
        free_dofs
            .iter()
            .zip(&response)
            .map(|(&d, y)| (y * self.scale[d]).powi(2))
            .sum::<f64>()
            .sqrt()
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
    pub(super) fn newton(
        &mut self,
        lambda: f64,
        dynamic: Option<&DynamicStep>,
        search: LineSearch,
    ) -> Newton {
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
        let mut previous_residual: Option<f64> = None;
        // The residual at the last accepted iterate (for `Exhausted`).
        let mut last_residual = None;
        let mut levenberg = None;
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
            let r0 = self.scaled_norm(&r);
            self.tangent
                .set_iterative_tolerance(forcing_term(r0, previous_residual));
            previous_residual = Some(r0);
            let (delta, k) = match self.linear_step(&neg, &mut levenberg) {
                Ok(x) => x,
                Err(e) => return Newton::Failed(e.to_string()),
            };
            self.iterations += 1;
            let energy_norm = delta.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>().abs();
            let first = *first_energy_norm.get_or_insert(energy_norm.max(f64::MIN_POSITIVE));
            // Line search: halve α until the residual (or, unless `search` says otherwise, the
            // potential) decreases.
            let pot0 = eval.energy - dot_full(&external, &self.state.q)
                + dynamic.map_or(0.0, |d| {
                    d.kinetic_potential(&self.state.q, &self.lumped_mass)
                });
            let base = self.state.q.clone();
            // A step that already meets both criteria at its start (the energy one as it is
            // judged below at α = 1) most likely ends the solve: the tangent at its trial state
            // would go unused, so the trials are evaluated without it, and the tangent is filled
            // only if the solve goes on.
            let likely_last = energy_norm
                <= self.settings.energy_tolerance * first.max(eval.energy.abs())
                && r0 <= self.force_limit(&eval, &external);
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..8 {
                for (k, &d) in free_dofs.iter().enumerate() {
                    self.state.q[d] = base[d] + alpha * delta[k];
                }
                // A trial that takes a node beyond the reach of the candidate pairs is judged
                // with the pairs found at the trial itself (and the tangent pattern with them):
                // judged with the old list, a trial that moves fibers into each other unseen
                // lowers the potential and is accepted, and the next search finds the
                // penetrations (measured on the 4 × 4 weave press: |r| 1.8e-3 → 3.5e-2 N,
                // notes/weave.md). The accepted trial's pairs are then never stale.
                if self
                    .contact
                    .as_ref()
                    .is_some_and(|c| c.pairs_stale(&self.model, &self.state))
                {
                    self.refresh_contact_pairs(false);
                }
                let trial = if likely_last {
                    self.evaluate_forces(lambda)
                } else {
                    self.evaluate_all(lambda)
                };
                let (trial, trial_history) = match trial {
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
                let lower = rn <= r0 || (search == LineSearch::ResidualOrPotential && pot <= pot0);
                if rn.is_finite() && pot.is_finite() && lower {
                    accepted = Some((trial, rn, trial_history));
                    break;
                }
                alpha *= 0.5;
            }
            let Some((trial, rn, trial_history)) = accepted else {
                // Already in equilibrium to round-off: no step can decrease the residual.
                let limit = self.force_limit(&eval, &external);
                if r0 <= limit || r0 <= self.rounding_floor(&free_dofs, &base) {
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
            last_residual = Some(rn);
            let force_limit = self.force_limit(&eval, &external);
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
                eprintln!("it {it} ({k:?}): |r| {rn:.3e} (limit {force_limit:.3e}) energy {:.3e} (first {first:.3e}) alpha {alpha} dq {:.3e} (roundoff {:.3e})", energy_norm * alpha, largest * alpha, self.position_roundoff);
            }
            if converged_force && converged_energy {
                self.trial_history = history;
                return Newton::Converged(it, k);
            }
            if likely_last {
                (eval, history) = match self.evaluate_all(lambda) {
                    Ok(x) => x,
                    Err(e) => return Newton::Failed(e.to_string()),
                };
            }
        }
        let why = format!(
            "no convergence in {} Newton iterations",
            self.settings.max_iterations
        );
        let limit = self.force_limit(&eval, &external);
        match last_residual {
            Some(last) if last <= RESUMABLE_RESIDUAL * limit => Newton::Exhausted(why),
            _ => Newton::Failed(why),
        }
    }
}

impl Solver {
    /// The correction of a Newton iteration: K δ = −r (`neg`), or, when no method solves the
    /// contact-coupled tangent K (indefinite: fibers pushed sideways with nothing yet holding
    /// them, a fiber's block not positive definite), the Levenberg–Marquardt step
    /// (K + α |diag K|) δ = −r: a large enough multiple of a positive diagonal makes the matrix
    /// positive definite and δ a descent direction of the potential (Nocedal & Wright, Numerical
    /// Optimization, 2nd ed. 2006, §3.4, modified Newton; Moré, Lecture Notes in Mathematics 630,
    /// 1978, for the schedule). `levenberg` holds the shift of the last step: each shifted step
    /// is followed by one with α/10 (down to [`LEVENBERG_MIN`], then the tangent itself), a
    /// shifted solve that does not converge by one with 100 α (up to 1). Only the step changes:
    /// Newton converges on the unshifted residual, and its line search judges each step.
    fn linear_step(
        &mut self,
        neg: &[f64],
        levenberg: &mut Option<f64>,
    ) -> Result<(Vec<f64>, Factorization), LinearSolveError> {
        let lowered = levenberg.map(|alpha| alpha / LEVENBERG_FACTOR);
        if let Some(alpha) = lowered.filter(|&alpha| alpha >= LEVENBERG_MIN) {
            if let Some(step) = self.shifted_step(neg, alpha, levenberg) {
                return Ok(step);
            }
        }
        *levenberg = None;
        match self.tangent.solve(neg) {
            Err(e) => self.shifted_step(neg, LEVENBERG_FIRST, levenberg).ok_or(e),
            solved => solved,
        }
    }

    /// The shifted solve for the smallest α = `from` · 100ᵏ ≤ 1 that converges, noted in
    /// `levenberg`.
    fn shifted_step(
        &mut self,
        neg: &[f64],
        from: f64,
        levenberg: &mut Option<f64>,
    ) -> Option<(Vec<f64>, Factorization)> {
        let mut alpha = from;
        while alpha <= 1.0 {
            if let Some(step) = self.tangent.solve_shifted(neg, alpha) {
                *levenberg = Some(alpha);
                return Some(step);
            }
            alpha *= LEVENBERG_FACTOR * LEVENBERG_FACTOR;
        }
        None
    }
}

/// The Levenberg–Marquardt shift (relative to |diag K|) of the first shifted step of a Newton
/// solve ([`Solver::linear_step`]), the factor it falls by after each shifted step, and the
/// smallest before the unshifted tangent is solved again.
const LEVENBERG_FIRST: f64 = 1e-4;
const LEVENBERG_FACTOR: f64 = 10.0;
const LEVENBERG_MIN: f64 = 1e-10;

fn dot_full(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The inexact-Newton forcing term η (Eisenstat & Walker 1996, choice 2 with γ = 0.9, α = 2):
/// the iterative linear solve of an iteration stops at ‖K δ + r‖ ≤ η ‖r‖ with
/// η = 0.9 (‖r_k‖/‖r_{k−1}‖)², at most `LOOSEST_FORCING` (the first iteration of a solve uses it)
/// and at least the solver's own tolerance; Newton then still converges superlinearly, and the
/// solve spends no iterations on digits the next residual discards.
fn forcing_term(residual: f64, previous: Option<f64>) -> f64 {
    match previous {
        Some(p) if p > 0.0 => (0.9 * (residual / p).powi(2)).min(LOOSEST_FORCING),
        _ => LOOSEST_FORCING,
    }
}

#[cfg(test)]
mod tests {
    use super::{forcing_term, LOOSEST_FORCING};

    /// η = 0.9 (‖r_k‖/‖r_{k−1}‖)², capped at the loosest tolerance (first iteration, or a residual
    /// that did not fall).
    #[test]
    fn forcing_term_follows_the_residual_decrease() {
        assert_eq!(forcing_term(1.0, None), LOOSEST_FORCING);
        assert_eq!(forcing_term(2.0, Some(1.0)), LOOSEST_FORCING);
        assert!((forcing_term(1e-3, Some(1e-1)) - 0.9e-4).abs() < 1e-18);
        assert!((forcing_term(1e-9, Some(1e-3)) - 0.9e-12).abs() < 1e-26);
    }
}
