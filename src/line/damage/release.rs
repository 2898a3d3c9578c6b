//! Dynamic release of a break: the implicit-dynamic fallback of the damage stepping.
//!
//! Under displacement control a break can release more elastic energy than the crack dissipates
//! (snap-back: the staggered fixed point κ = ε_eq(κ) at fixed load is unstable), or move the loose
//! pieces so far that Newton cannot reach the new static equilibrium. The quasi-static path then
//! has no solution to follow. Instead the structure is released dynamically at the fixed grip
//! displacement (load factor λ held): Newmark steps (average acceleration, β = ¼, γ = ½, no
//! numerical dissipation) on the lumped mass with Rayleigh damping C = α_M M + β_K K_axial (the
//! segments' axial dashpots, [`crate::line::solver::AxialDashpot`]). The damage is implicit in
//! each time step: the step is repeated with the damage its end state gives (the staggered fixed
//! point κ = ε_eq(κ) of that state) until D is stationary, so a softening segment never rides its
//! old, stiffer secant through a step (with the damage updated after each step, the books of
//! short snap-backs missed by 6–14 %). A step whose cohesive damage grows by more than
//! `max_damage_increment`, or whose fixed point does not settle, is repeated with half the time
//! step (the softening is resolved in time; the step grows back afterwards). Once the
//! kinetic energy has fallen below `settle_fraction` of its peak and the damage stopped growing,
//! each step starts from rest and the time step doubles after every step (the mass term fades:
//! pseudo-transient continuation toward the static solution), and static equilibrium is tried
//! every 4 steps until it converges.
//!
//! Why the axial dashpots: average acceleration disperses the unloading wave of a crack, and its
//! ringing front lifts the stress ahead of it above the level it came from; in a uniform bar,
//! every segment at the onset when the crack opens, that overshoot (0.03 %) damaged the grip
//! segment too (+0.67 % dissipation at 20 segments). β_K = l/c (the shortest segment's axial
//! transit time) damps a segment's highest axial mode (ω ≈ 2c/l) critically and the slowest
//! (ω₁ = πc/(2L)) by ζ₁ = π l/(4L) only, and its work is booked like the rest of the damping.
//!
//! Energy: with the grips held the external work is zero, and per time step
//! Δ(K + U) = −Δt v̄ᵀ C v̄ + (the stiffness drop of the damage update), v̄ = (vₙ + vₙ₊₁)/2 (exact for
//! a linear system with average acceleration). The damping term is summed into
//! [`super::state::Damage::damping_energy`], together with the drop of K + U while settling and
//! in the final static solve; the damage update's drop is the cohesive dissipation
//! A l_e Δg(κ) (to first order in the step) or, for a brittle cut, the elastic energy the cut
//! segment held (added to the brittle released energy). So W_ext = U + D_damage + D_damping.
//!
//! Default settings come from the slowest axial mode of the longest fiber held at one end,
//! T₁ = 4 L/c, c = √(E/ρ): Δt = T₁/40 and α_M = 2ω₁ = 4π/T₁ (critical damping of that mode;
//! a mode ω has the damping ratio ζ = α_M/(2ω), so faster modes ring longer but carry little of a
//! tensile release).

use super::state::Damage;
use crate::line::model::BeamModel;
use crate::line::solver::{axial_damping_power, Dynamics, SolveError, Solver};

/// A release step's damage counts as stationary when one more update changes no D by more.
const STATIONARY_DAMAGE: f64 = 1e-9;
/// Repetitions of a release step with updated damage before the step is halved.
const MAX_IMPLICIT_REPEATS: usize = 30;

/// Settings of a dynamic release.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseSettings {
    /// Nominal (largest) time step Δt (s).
    pub time_step: f64,
    /// α_M (1/s): damping C = α_M M + β_K K_axial.
    pub mass_damping: f64,
    /// β_K (s): the axial dashpots' share of the damping (see
    /// [`crate::line::solver::AxialDashpot`]).
    pub axial_damping: f64,
    /// Largest growth of a cohesive D in one time step; larger steps are halved.
    pub max_damage_increment: f64,
    /// The static solve is tried once the kinetic energy is below this fraction of its peak.
    pub settle_fraction: f64,
    /// Time steps before the release is reported as not settling.
    pub max_steps: usize,
}

impl ReleaseSettings {
    /// Defaults from the slowest axial mode T₁ = 4 L/c of the longest fiber (module doc).
    pub fn for_model(model: &BeamModel) -> ReleaseSettings {
        let period = model
            .fibers
            .iter()
            .map(|block| {
                let length: f64 = block
                    .segments
                    .clone()
                    .map(|s| model.segments[s].rest_length)
                    .sum();
                let speed = (block.material.youngs_modulus / block.material.density).sqrt();
                4.0 * length / speed
            })
            .fold(0.0, f64::max);
        // The shortest axial transit time l/c of a segment: β_K = l/c damps a segment's highest
        // axial mode (ω ≈ 2c/l) critically.
        let transit = model
            .fibers
            .iter()
            .flat_map(|block| {
                let speed = (block.material.youngs_modulus / block.material.density).sqrt();
                block
                    .segments
                    .clone()
                    .map(move |s| model.segments[s].rest_length / speed)
            })
            .fold(f64::INFINITY, f64::min);
        ReleaseSettings {
            time_step: period / 40.0,
            mass_damping: 4.0 * std::f64::consts::PI / period,
            axial_damping: transit,
            max_damage_increment: 0.02,
            settle_fraction: 1e-3,
            max_steps: 20_000,
        }
    }
}

/// One time step of a release, for the history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseRow {
    /// Time since the release started (s).
    pub time: f64,
    /// Kinetic energy ½ vᵀ M v (J).
    pub kinetic_energy: f64,
    /// Newton iterations of the step.
    pub iterations: usize,
    /// Broken segments after the step.
    pub breaks: usize,
    /// Largest equivalent strain over the segments (−).
    pub equivalent_strain: f64,
}

/// What a release did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseReport {
    pub steps: usize,
    /// Newton iterations, the final static solve included.
    pub iterations: usize,
    /// Duration of the release (s).
    pub duration: f64,
    /// Energy dissipated by the damping (J).
    pub damping_energy: f64,
    pub peak_kinetic_energy: f64,
}

/// Releases the structure dynamically at the current load factor with the damage moved to
/// `integrity`, until it settles in static equilibrium (module doc). The dissipated energy is
/// added to `damage`; `observer` sees every accepted time step.
pub fn release(
    solver: &mut Solver,
    damage: &mut Damage,
    integrity: Vec<f64>,
    settings: &ReleaseSettings,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<ReleaseReport, SolveError> {
    solver.model.integrity = integrity;
    solver.start_dynamics();
    let lambda = solver.lambda;
    let smallest_step = settings.time_step * 0.5f64.powi(2 * solver.settings.max_step_cuts as i32);
    let mut report = ReleaseReport {
        steps: 0,
        iterations: 0,
        duration: 0.0,
        damping_energy: 0.0,
        peak_kinetic_energy: 0.0,
    };
    let mut dt = settings.time_step;
    let mut next_static_try = 0;
    // Settling: once the damage has stopped growing and the motion has decayed, every step starts
    // from rest (v = a = 0) and the time step doubles after each: the steps are then proximal
    // static steps whose mass term fades (pseudo-transient continuation), and the static solve
    // converges from where they lead. Their energy drop counts as damping.
    let mut settling = false;
    'steps: while report.steps < settings.max_steps {
        let saved = solver.checkpoint();
        let saved_damage = damage.clone();
        let saved_integrity = solver.model.integrity.clone();
        let v_old = solver.velocity().to_vec();
        let moving_before = solver.internal_forces().energy + solver.kinetic_energy();
        let dynamics = Dynamics {
            dt,
            beta: 0.25,
            gamma: 0.5,
            mass_damping: settings.mass_damping,
            axial_damping: settings.axial_damping,
        };
        let dashpots = solver.axial_dashpots();
        // The damage is implicit in the step: the step is repeated with the damage its end
        // state gives until that damage is stationary (the staggered fixed point ε_eq(κ) = κ at
        // the end of the step), so a softening segment never rides its old, stiffer secant
        // through the step.
        damage.commit_history();
        let mut repeats = 0;
        let (step, change, new_integrity) = loop {
            let step = match solver.dynamic_step_with(lambda, &dynamics, dashpots.clone()) {
                Ok(step) => step,
                Err(_) if dt > smallest_step => {
                    solver.restore(&saved);
                    *damage = saved_damage;
                    solver.model.integrity = saved_integrity;
                    dt *= 0.5;
                    continue 'steps;
                }
                Err(e) => {
                    return Err(SolveError {
                        lambda,
                        message: format!("dynamic release after a break: {}", e.message),
                    })
                }
            };
            let (change, new_integrity) = damage.update(&solver.model, &solver.state);
            repeats += 1;
            if change.largest_change <= STATIONARY_DAMAGE
                || change.breaks > 0
                || repeats == MAX_IMPLICIT_REPEATS
            {
                break (step, change, new_integrity);
            }
            solver.restore(&saved);
            solver.model.integrity = new_integrity;
        };
        let step_change = damage
            .damage
            .iter()
            .zip(&saved_damage.damage)
            .fold(0.0f64, |m, (d, d0)| m.max((d - d0).abs()));
        let unsettled = change.largest_change > STATIONARY_DAMAGE && change.breaks == 0;
        if (step_change > settings.max_damage_increment || unsettled) && dt > smallest_step {
            solver.restore(&saved);
            *damage = saved_damage;
            solver.model.integrity = saved_integrity;
            dt *= 0.5;
            continue;
        }
        report.steps += 1;
        report.iterations += step.iterations;
        report.duration += dt;
        let damped = if settling {
            moving_before - solver.internal_forces().energy
        } else {
            // Δt v̄ᵀ C v̄, v̄ the mean velocity of the step.
            let mean: Vec<f64> = solver
                .velocity()
                .iter()
                .zip(&v_old)
                .map(|(v, w)| 0.5 * (v + w))
                .collect();
            dt * (settings.mass_damping
                * mean
                    .iter()
                    .zip(solver.lumped_mass())
                    .map(|(v, m)| m * v * v)
                    .sum::<f64>()
                + axial_damping_power(&dashpots, settings.axial_damping, &mean))
        };
        report.damping_energy += damped;
        damage.damped += damped;
        if change.breaks > 0 {
            solver.cut_contact(&damage.broken);
        }
        let before = solver.internal_forces().energy;
        solver.model.integrity = new_integrity;
        if change.brittle_breaks > 0 {
            damage.released += before - solver.internal_forces().energy;
        }
        let kinetic = solver.kinetic_energy();
        report.peak_kinetic_energy = report.peak_kinetic_energy.max(kinetic);
        let equivalent_strain = (0..solver.model.segments.len())
            .map(|s| {
                damage
                    .drive(&solver.model, &solver.state, s)
                    .equivalent_strain
            })
            .fold(0.0, f64::max);
        observer(
            solver,
            &ReleaseRow {
                time: report.duration,
                kinetic_energy: kinetic,
                iterations: step.iterations,
                breaks: damage.breaks(),
                equivalent_strain,
            },
        );
        if std::env::var_os("FIBERMECH_DEBUG").is_some() {
            eprintln!(
                "release step {}: t {:.3e} s, dt {dt:.3e} s, kinetic {kinetic:.3e} J (peak {:.3e}), breaks {}",
                report.steps, report.duration, report.peak_kinetic_energy, damage.breaks()
            );
        }
        let growing = step_change > 0.0 || change.breaks > 0;
        settling = !growing
            && (settling || kinetic <= settings.settle_fraction * report.peak_kinetic_energy);
        if settling {
            // Settling (see above): the kinetic energy left is damped.
            solver.halt();
            report.damping_energy += kinetic;
            damage.damped += kinetic;
            dt *= 2.0;
        } else if step_change < 0.5 * settings.max_damage_increment {
            dt = (2.0 * dt).min(settings.time_step);
        }
        if settling && report.steps >= next_static_try {
            let potential = solver.internal_forces().energy;
            let saved = solver.checkpoint();
            // A static solve from a settled state converges quickly, or not at all yet.
            let newton = solver.settings;
            solver.settings.max_iterations = newton.max_iterations.min(10);
            let result = solver.equilibrate();
            solver.settings = newton;
            match result {
                Ok(r) => {
                    report.iterations += r.iterations;
                    let settled = potential - r.energy;
                    report.damping_energy += settled;
                    damage.damped += settled;
                    return Ok(report);
                }
                Err(_) => {
                    solver.restore(&saved);
                    next_static_try = report.steps + 4;
                }
            }
        }
    }
    Err(SolveError {
        lambda,
        message: format!(
            "the dynamic release after a break did not settle in {} time steps of up to {:.3e} s",
            settings.max_steps, settings.time_step
        ),
    })
}
