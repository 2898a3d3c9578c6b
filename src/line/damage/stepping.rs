//! Staggered stepping of a damaged structure: load steps cut back to the onset, damage updates
//! and re-equilibration at fixed load, gradual stiffness changes, and the dynamic fallback.

use super::release::{release, ReleaseRow, ReleaseSettings};
use super::state::{Damage, ONSET_TOLERANCE};
use crate::line::solver::{Checkpoint, SolveError, Solver};

/// The staggered damage iteration at fixed load stops when no D changes by more than this.
const DAMAGE_TOLERANCE: f64 = 1e-9;
/// A quasi-static load step's books may miss by this fraction of the work so far before the
/// step is cut back ([`settle_at_target`]).
const BOOKS_TOLERANCE: f64 = 1e-4;
/// Staggered iterations per load step before the step is reported as not converging.
const MAX_STAGGERED: usize = 2000;

/// What a damaged load step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamageStep {
    pub lambda: f64,
    /// Newton iterations of the step, all staggered re-solves included.
    pub iterations: usize,
    /// Elastic energy at the end of the step (J).
    pub energy: f64,
    /// Broken segments after the step.
    pub breaks: usize,
}

/// Advances `solver` toward load factor `target` with damage and returns at `target` or, earlier,
/// where a segment reaches onset (the step is cut back there by regula falsi, and the state
/// returned before the damage grows, so the caller records the peak; the next call starts with
/// the damage update). At `target` the damage has been updated and the equilibrium re-solved
/// until D is stationary (a snap-back is absorbed there). A break the quasi-static path cannot
/// follow is released dynamically with the model's default [`ReleaseSettings`].
pub fn advance(
    solver: &mut Solver,
    damage: &mut Damage,
    target: f64,
) -> Result<DamageStep, SolveError> {
    let release = ReleaseSettings::for_model(&solver.model);
    advance_observed(solver, damage, target, Some(&release), &mut |_, _| {})
}

/// [`advance`] with the dynamic release given: `Some(settings)`, or `None`: no fallback (the
/// staggered fixed point jumps at fixed load; a failing Newton solve is an error); `observer` is
/// called after every time step of a dynamic release.
pub fn advance_observed(
    solver: &mut Solver,
    damage: &mut Damage,
    target: f64,
    release: Option<&ReleaseSettings>,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<DamageStep, SolveError> {
    // A segment left at onset by the previous call (its row recorded) starts damaging here.
    let mut iterations = stagger(solver, damage, release, observer)?;
    book_work(solver, damage);
    // Regula falsi on the onset index in λ between the last state below onset (`low`) and the
    // last trial above it (`high`).
    // (The saved point includes the committed friction, so a trial past onset leaves no trace.)
    let mut low = (
        solver.checkpoint(),
        damage.largest_onset_index(&solver.model, &solver.state),
    );
    let mut high: Option<(f64, f64)> = None;
    let mut trial = target;
    let mut located = false;
    for _ in 0..=4 * solver.settings.max_step_cuts {
        iterations += solver.solve_to(trial)?.iterations;
        let index = damage.largest_onset_index(&solver.model, &solver.state);
        if index > 1.0 + ONSET_TOLERANCE {
            high = Some((solver.lambda, index));
            solver.restore(&low.0);
        } else if trial == target || index >= 1.0 {
            located = true; // at the target, or the onset located within the tolerance
            break;
        } else {
            low = (solver.checkpoint(), index);
        }
        // Aim at the middle of the accepted band [1, 1 + tolerance].
        let (lambda_high, index_high) = high.expect("a cut has an upper bracket");
        let aim = 1.0 + 0.5 * ONSET_TOLERANCE;
        let lambda_low = solver.lambda;
        let fraction = ((aim - low.1) / (index_high - low.1)).clamp(0.0, 1.0);
        trial = lambda_low + (lambda_high - lambda_low) * fraction;
    }
    if !located {
        // The bracket did not close (a strongly nonlinear index): accept the overshoot.
        let (lambda_high, _) = high.expect("a cut has an upper bracket");
        iterations += solver.solve_to(lambda_high)?.iterations;
    }
    if trial == target {
        iterations += settle_at_target(solver, damage, &low.0, release, observer)?;
    } else if !damage.softening() {
        // Cut back to an onset with nothing softening: an elastic equilibrium, admissible (a
        // brittle cut next drops the force at this displacement).
        book_work(solver, damage);
    }
    Ok(DamageStep {
        lambda: solver.lambda,
        iterations,
        energy: solver.internal_forces().energy,
        breaks: damage.breaks(),
    })
}

/// The staggered updates at the load step's target, where the solver stands (`low`: the last
/// settled state of the step, before it). The books of the step, its work by the trapezoid
/// against the change of U + dissipated + damping, close only to the trapezoid's quadrature
/// error on a curved force path (exponential softening, a cut reached inside the step: the
/// force falls to zero somewhere between `low` and the target, and ½ f_low Δq counts work the
/// cut structure never took). While a quasi-static step (no dynamic release in it) in which the
/// damage moved misses by more than `BOOKS_TOLERANCE` of the work so far, and each halving at
/// least halves the miss, it is cut back to the middle of [λ_low, λ] (D, κ and the state
/// restored), at most `max_step_cuts` times, and returns there; the caller's next call goes on
/// toward the target.
fn settle_at_target(
    solver: &mut Solver,
    damage: &mut Damage,
    low: &Checkpoint,
    release: Option<&ReleaseSettings>,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<usize, SolveError> {
    let (mut iterations, mut cuts) = (0, 0);
    let mut last_miss = f64::INFINITY;
    loop {
        let (saved, saved_damage) = (solver.checkpoint(), damage.clone());
        let saved_integrity = solver.model.integrity.clone();
        iterations += stagger(solver, damage, release, observer)?;
        // Only a quasi-static step in which the damage moved has a curved force path.
        let softened = damage.damping_energy() == saved_damage.damping_energy()
            && damage.damage != saved_damage.damage;
        let (load, balance) = books(solver, damage);
        let miss = match &damage.settled {
            Some((last, last_balance)) if softened => {
                (load_work(last, &load) - (balance - last_balance)).abs()
            }
            _ => 0.0,
        };
        // A miss that halving does not shrink (as h² at a cut, h³ on a smooth path) is not
        // the quadrature's (e.g. frictional dissipation, outside these books): keep the step.
        if miss <= BOOKS_TOLERANCE * damage.external_work.abs()
            || miss > 0.5 * last_miss
            || cuts == solver.settings.max_step_cuts
        {
            book_work(solver, damage);
            return Ok(iterations);
        }
        last_miss = miss;
        solver.restore(&saved);
        *damage = saved_damage;
        solver.model.integrity = saved_integrity;
        let lambda = solver.lambda;
        solver.restore(low);
        let middle = 0.5 * (solver.lambda + lambda);
        iterations += solver.solve_to(middle)?.iterations;
        cuts += 1;
    }
}

/// Adds to the external work the trapezoid from the last settled state to this one: a state
/// after the staggered updates, where D is stationary and every softening segment sits on its
/// envelope (an admissible state of the quasi-static path). The intermediate states of a step
/// are not admissible (a Newton solve holds D fixed, so past onset it overloads the softening
/// segment above σ(κ), and a cut-back to an onset while a segment softens returns such a state;
/// a cut-back with nothing softening is elastic and booked): integrating through
/// them would count as work the load an algorithmic overshoot that the staggered relaxation
/// then drops, which is no dissipation of the law.
fn book_work(solver: &Solver, damage: &mut Damage) {
    let (load, balance) = books(solver, damage);
    if let Some((last, _)) = &damage.settled {
        damage.external_work += load_work(last, &load);
    }
    damage.settled = Some((load, balance));
}

/// The books at the solver's current state: the (generalised coordinate, generalised force)
/// pairs through which the loads do work — every prescribed DOF with its reaction ∂E/∂q (E the
/// structure's energy, contact and springs included), then every dead force λ F at its DOF —
/// and U + dissipated + damping (J).
fn books(solver: &Solver, damage: &Damage) -> (Vec<(f64, f64)>, f64) {
    let forces = solver.internal_forces();
    let q = &solver.state.q;
    let loading = &solver.loading;
    let load = loading
        .prescribed
        .iter()
        .map(|&(d, _)| (q[d], forces.gradient[d]))
        .chain(
            loading
                .forces
                .iter()
                .map(|&(d, f)| (q[d], solver.lambda * f)),
        )
        .collect();
    let balance = forces.energy + damage.dissipated_energy(&solver.model) + damage.damping_energy();
    (load, balance)
}

/// Work of the loads between two converged states `a` → `b` of [`books`]: the trapezoid
/// Σ ½ (f_a + f_b)(q_b − q_a).
fn load_work(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&(qa, fa), &(qb, fb))| 0.5 * (fa + fb) * (qb - qa))
        .sum()
}

/// Staggered damage updates and re-equilibration at the current load until D is stationary.
/// A change the quasi-static path cannot follow (an unstable softening fixed point, or Newton
/// failing to reach the new equilibrium) is released dynamically when `release` is given.
fn stagger(
    solver: &mut Solver,
    damage: &mut Damage,
    settings: Option<&ReleaseSettings>,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<usize, SolveError> {
    let mut iterations = 0;
    damage.commit_history();
    for _ in 0..MAX_STAGGERED {
        let (change, integrity) = damage.update(&solver.model, &solver.state);
        if change.largest_change <= DAMAGE_TOLERANCE && change.breaks == 0 {
            return Ok(iterations);
        }
        if change.breaks > 0 {
            solver.cut_contact(&damage.broken); // the pieces touch as separate fibers
        }
        if let (true, Some(settings)) = (change.unstable, settings) {
            iterations += release(solver, damage, integrity, settings, observer)?.iterations;
            damage.commit_history();
            continue;
        }
        let before_energy = solver.internal_forces().energy;
        // With a dynamic fallback, a change that Newton cannot absorb in a few halvings of the
        // integrity step is released dynamically rather than crept through.
        let halvings = match settings {
            Some(_) => solver.settings.max_step_cuts.min(2),
            None => solver.settings.max_step_cuts,
        };
        match (
            blend_integrity(solver, integrity.clone(), halvings),
            settings,
        ) {
            (Ok(it), _) => {
                iterations += it;
                if change.brittle_breaks > 0 {
                    // At fixed load the structure's energy drop through the cut is dissipated.
                    damage.released += before_energy - solver.internal_forces().energy;
                }
            }
            (Err(_), Some(settings)) => {
                iterations += release(solver, damage, integrity, settings, observer)?.iterations;
                damage.commit_history();
            }
            (Err(e), None) => return Err(e),
        }
    }
    Err(SolveError {
        lambda: solver.lambda,
        message: format!(
            "the damage did not settle in {MAX_STAGGERED} staggered iterations at this load; raise `test.steps`"
        ),
    })
}

/// Moves the model's integrity to `target` and re-solves equilibrium, in halving sub-steps of
/// the integrity when Newton cannot absorb the change at once.
fn blend_integrity(
    solver: &mut Solver,
    target: Vec<f64>,
    max_halvings: usize,
) -> Result<usize, SolveError> {
    let start = solver.model.integrity.clone();
    let (mut done, mut step) = (0.0f64, 1.0f64);
    let mut iterations = 0;
    let mut halvings = 0;
    while done < 1.0 {
        let t = (done + step).min(1.0);
        solver.model.integrity = start
            .iter()
            .zip(&target)
            .map(|(a, b)| a + t * (b - a))
            .collect();
        // Loose pieces move far after a cut: allow more iterations than a load step.
        let settings = solver.settings;
        solver.settings.max_iterations = 4 * settings.max_iterations;
        let result = solver.equilibrate();
        solver.settings = settings;
        match result {
            Ok(report) => {
                iterations += report.iterations;
                done = t;
                step *= 2.0;
            }
            Err(e) => {
                halvings += 1;
                if halvings > max_halvings {
                    return Err(SolveError {
                        lambda: solver.lambda,
                        message: format!(
                            "{}; after a damage change it failed {} times: raise `test.steps` or `line.max_step_cuts`",
                            e.message, halvings
                        ),
                    });
                }
                step *= 0.5;
            }
        }
    }
    Ok(iterations)
}
