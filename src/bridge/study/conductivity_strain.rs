//! Conductivity while straining (`[test] kind = "conductivity"` with `strain_rate` and
//! `duration`): the fibers are stretched along the conductivity axis at the engineering strain
//! rate ε̇ while the two end regions are held at T_hot and T_cold; the heat starts from T_cold
//! everywhere but the hot end, so the run follows the approach to steady state of a network
//! whose rod conductances G = k̂ l₀ / l² fall as the rods stretch (constant-volume rods).
//!
//! - Particles: explicit dynamics and heat in one loop. The hot-end spheres are frozen, the
//!   cold-end spheres move along the axis at v = ε̇ L₀ (rotations held), and every sphere starts
//!   with the homogeneous velocity field ε̇ (s − s_hot) so the stretch is uniform from the first
//!   step (no elastic wave). Each step is one velocity-Verlet step of the bonds and one forward-
//!   Euler heat step on the current bond lengths, with Δt the smaller of the two stability
//!   limits (`particle.timestep`, `heat.timestep` or half of each estimate), shortened to
//!   divide `duration` evenly.
//! - Lines: quasi-static strain steps with implicit heat steps. The hot-end nodes are held, the
//!   cold-end nodes moved along the axis by ε̇ t L₀ (transverse held, end twists held); each heat
//!   step Δt (at most `test.timestep`, default τ/50, shortened to divide `duration` evenly) solves the beams to equilibrium at ε̇ t and then
//!   takes one backward-Euler step of the network at the new segment lengths.
//!
//! Contact links (with a contact law) keep the conductance of the undeformed configuration;
//! the rods are updated every step. The history records k(t) = Q_cold L₀ / (A_ref ΔT) (the heat
//! reaching the cold end, nominal) and the strain ε(t) = ε̇ t. Summary: the conductivity
//! study's keys at the end of the run (`conductivity_w_per_mk` from the mean end flux,
//! `steps_to_steady_state` / `time_to_steady_state_s` at the first step whose end fluxes balance
//! to `flux_tolerance`, left out when they never do), plus `final_strain`,
//! `steady_conductivity_w_per_mk` (the direct steady state of the final configuration: k (1+ε)⁻²
//! for a single fiber), `duration_s` and `strain_rate_per_s`.

use super::conductivity::{report, Conductivity, Solution, ThermalModel};

use super::conductivity::{distance, heat_error, rod_links};
use super::line_steps::{newton_settings, solver_error};
use super::record::{Phase, Recorder};
use crate::bridge::case::{Case, Representation};
use crate::bridge::convert::particle_model::build_chain_model;
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::conduction::{ConductanceNetwork, HeatError, ImplicitStepper, Link, TransientResult};
use crate::line::solver::{Loading, Solver};
use crate::particle::state::Constraint;
use std::time::Instant;

/// Runs the strained conductivity test on the case's representation.
pub(super) fn run(
    test: &Conductivity,
    case: &Case,
    fibers: &FiberSet,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let rate = test.strain_rate.unwrap_or(0.0);
    let duration = test.duration.unwrap_or(0.0);
    let mut heat = case.heat.clone();
    if case.representation == Representation::Particle {
        // One set of spheres for heat and mechanics.
        heat.spacing = heat
            .spacing
            .or(case.particle.sphere_spacing)
            .or_else(|| fibers.fibers.first().map(|f| 2.0 * f.radius));
    }
    let model = ThermalModel::build(
        test,
        case.representation,
        &heat,
        case.contact,
        &case.material,
        fibers,
    )?;
    let start = Instant::now();
    let mut rows = Vec::new();
    let (temperature, dt, positions) = match case.representation {
        Representation::Particle => {
            particle_loop(test, case, fibers, &model, &heat, recorder, &mut rows)?
        }
        Representation::Line => line_loop(test, case, fibers, &model, recorder, &mut rows)?,
    };
    let seconds = start.elapsed().as_secs_f64();
    let last = *rows.last().ok_or_else(|| {
        StudyError::Input("test.duration: shorter than one time step; lengthen the run".into())
    })?;
    let balanced = rows.iter().find(|r: &&Row| {
        TransientResult::balanced(r.step, r.out_of_hot, r.into_cold, test.flux_tolerance).is_some()
    });
    let solution = Solution {
        temperature,
        heat_out_of_hot: last.out_of_hot,
        heat_into_cold: last.into_cold,
        steps: balanced.map_or(0, |r| r.step),
        timestep: dt,
        floating: 0,
        seconds,
        history: Vec::new(),
    };
    let mut out = report(test, case.representation, &model, &solution);
    if balanced.is_none() {
        out.summary.remove("steps_to_steady_state");
        out.summary.remove("time_to_steady_state_s");
    }
    // The direct steady state of the final configuration.
    let final_network = model.network_at(&positions).map_err(heat_error)?;
    let mut steady = model.temperature.clone();
    final_network
        .steady_state(&mut steady, &model.capacity, &model.fixed)
        .map_err(heat_error)?;
    let (q_hot, q_cold) =
        crate::conduction::end_fluxes(&final_network, &steady, &model.hot, &model.cold);
    let to_k = model.length / (model.reference_area * (test.t_hot - test.t_cold));
    out.set(
        "steady_conductivity_w_per_mk",
        0.5 * (q_hot + q_cold) * to_k,
    );
    out.set("final_strain", last.strain);
    out.set("duration_s", duration);
    out.set("strain_rate_per_s", rate);
    out.history = History::new(&[
        "step",
        "time_s",
        "strain",
        "heat_out_of_hot_w",
        "heat_into_cold_w",
        "conductivity_w_per_mk",
    ]);
    let every = case.heat.history_every.max(1);
    for (k, r) in rows.iter().enumerate() {
        if k % every == 0 || k + 1 == rows.len() {
            out.history.push(vec![
                r.step as f64,
                r.time,
                r.strain,
                r.out_of_hot,
                r.into_cold,
                r.into_cold * to_k,
            ]);
        }
    }
    Ok(out)
}

/// One recorded state of a strained run.
#[derive(Debug, Clone, Copy)]
struct Row {
    step: usize,
    time: f64,
    strain: f64,
    out_of_hot: f64,
    into_cold: f64,
}

impl Row {
    /// The state after `step` at `time`, strain ε̇ t, end fluxes (out of hot, into cold).
    fn new(step: usize, time: f64, rate: f64, (out_of_hot, into_cold): (f64, f64)) -> Row {
        Row {
            step,
            time,
            strain: rate * time,
            out_of_hot,
            into_cold,
        }
    }
}

impl ThermalModel {
    /// The network with every rod at its length in `positions` (contacts as built).
    pub(crate) fn network_at(
        &self,
        positions: &[[f64; 3]],
    ) -> Result<ConductanceNetwork, HeatError> {
        let mut links = rod_links(
            &self.rod_pairs,
            &self.rest_length,
            &self.rod_khat,
            positions,
        );
        links.extend(
            self.links[self.bonds..]
                .iter()
                .zip(&self.conductance[self.bonds..])
                .map(|(&[i, j], &g)| Link { i, j, g }),
        );
        ConductanceNetwork::new(self.network.len(), &links)
    }

    /// Equal steps to cover `duration` with steps no longer than `dt` (at least one).
    fn steps_for(duration: f64, dt: f64) -> usize {
        ((duration / dt).ceil() as usize).max(1)
    }
}

/// Explicit dynamics and explicit heat in one loop; returns the final temperatures, the time
/// step and the final positions.
#[allow(clippy::type_complexity)]
fn particle_loop(
    test: &Conductivity,
    case: &Case,
    fibers: &FiberSet,
    model: &ThermalModel,
    heat: &crate::bridge::case::HeatSettings,
    recorder: &Recorder,
    rows: &mut Vec<Row>,
) -> Result<(Vec<f64>, f64, Vec<[f64; 3]>), StudyError> {
    let rate = test.strain_rate.unwrap_or(0.0);
    let duration = test.duration.unwrap_or(0.0);
    let mut settings = case.particle.clone();
    settings.sphere_spacing = heat.spacing;
    let mut chain = build_chain_model(&case.material, &settings, fibers, false)?;
    let sys = &mut chain.system;
    if sys.particles.len() != model.network.len()
        || sys
            .particles
            .position
            .iter()
            .zip(&model.reference)
            .any(|(p, q)| distance(p, q) > 1e-9 * model.length)
    {
        return Err(StudyError::Input(
            "heat.spacing: the fibers' lengths do not divide into the same spheres for heat and \
             bonds; give particle.sphere_spacing instead"
                .into(),
        ));
    }
    let axis = model.axis;
    let mut direction = [0.0; 3];
    direction[axis] = 1.0;
    let hot_face = model
        .hot
        .iter()
        .map(|&i| model.reference[i][axis])
        .fold(f64::NEG_INFINITY, f64::max);
    let speed = rate * model.length;
    sys.constrain(&model.hot, Constraint::frozen());
    sys.constrain(
        &model.cold,
        Constraint {
            velocity: [
                direction[0] * speed,
                direction[1] * speed,
                direction[2] * speed,
            ],
            ..Constraint::frozen()
        },
    );
    for (i, v) in sys.particles.velocity.iter_mut().enumerate() {
        let s = (model.reference[i][axis] - hot_face).clamp(0.0, model.length);
        v[axis] = rate * s;
    }
    sys.damping = settings.damping;
    let mechanical = settings.timestep.unwrap_or(0.5 * sys.stable_timestep());
    let thermal_limit = model.network.stable_timestep(&model.capacity, &model.fixed);
    let thermal = heat.timestep.unwrap_or(0.5 * thermal_limit);
    if thermal > thermal_limit {
        return Err(StudyError::Input(format!(
            "heat.timestep: {thermal:e} s exceeds the stability limit {thermal_limit:e} s; use a \
             smaller step or leave it out"
        )));
    }
    let limit = mechanical.min(thermal);
    if !(limit.is_finite() && limit > 0.0) {
        return Err(StudyError::Input(
            "the strained particle run has no finite time step: the network has no bond".into(),
        ));
    }
    // Equal steps that end at `duration`, none above the limit.
    let steps = ThermalModel::steps_for(duration, limit);
    let dt = duration / steps as f64;
    sys.dt = dt;
    sys.setup();
    if steps > heat.max_steps {
        return Err(StudyError::Input(format!(
            "test.duration: {steps} steps of {dt:e} s exceed heat.max_steps = {}; shorten the \
             run or raise heat.max_steps",
            heat.max_steps
        )));
    }
    let mut temperature = model.temperature.clone();
    let mut q = vec![0.0; temperature.len()];
    for step in 1..=steps {
        sys.verlet_step();
        let network = model
            .network_at(&sys.particles.position)
            .map_err(heat_error)?;
        network.explicit_step(&mut temperature, &model.capacity, &model.fixed, dt, &mut q);
        let out_of_hot = -model.hot.iter().map(|&i| q[i]).sum::<f64>();
        let into_cold = model.cold.iter().map(|&i| q[i]).sum::<f64>();
        if !(out_of_hot.is_finite() && into_cold.is_finite()) {
            return Err(StudyError::Solver(format!(
                "the strained particle run diverged at step {step}"
            )));
        }
        let time = step as f64 * dt;
        rows.push(Row::new(step, time, rate, (out_of_hot, into_cold)));
        if step % heat.history_every.max(1) == 0 {
            recorder.progress(Phase::HeatStep, step, steps);
        }
    }
    Ok((temperature, dt, sys.particles.position.clone()))
}

/// Quasi-static line steps with an implicit heat step after each; returns the final
/// temperatures, the time step and the final node positions.
#[allow(clippy::type_complexity)]
fn line_loop(
    test: &Conductivity,
    case: &Case,
    fibers: &FiberSet,
    model: &ThermalModel,
    recorder: &Recorder,
    rows: &mut Vec<Row>,
) -> Result<(Vec<f64>, f64, Vec<[f64; 3]>), StudyError> {
    let rate = test.strain_rate.unwrap_or(0.0);
    let duration = test.duration.unwrap_or(0.0);
    let (beams, state) = beam_model(&case.material, fibers)?;
    let axis = model.axis;
    let mut loading = Loading::default();
    let is_hot: Vec<bool> = (0..model.network.len())
        .map(|i| model.hot.contains(&i))
        .collect();
    let is_cold: Vec<bool> = (0..model.network.len())
        .map(|i| model.cold.contains(&i))
        .collect();
    for (f, block) in beams.fibers.iter().enumerate() {
        let held = |group: &[bool]| block.nodes.clone().any(|n| group[n]);
        if !(held(&is_hot) && held(&is_cold)) {
            return Err(StudyError::Input(format!(
                "test.strain_rate: fiber {f} does not reach both end regions; a strained run \
                 holds every fiber by its two ends (raise test.end_length or trim the fiber set)"
            )));
        }
        for n in block.nodes.clone() {
            let d = beams.node_dof[n];
            if is_hot[n] {
                loading.fixed.extend([d, d + 1, d + 2]);
            } else if is_cold[n] {
                for c in 0..3 {
                    if c == axis {
                        loading
                            .prescribed
                            .push((d + c, rate * duration * model.length));
                    } else {
                        loading.fixed.push(d + c);
                    }
                }
            }
        }
        loading.fixed.push(beams.twist_dof[block.segments.start]);
        loading.fixed.push(beams.twist_dof[block.segments.end - 1]);
    }
    let mut solver = Solver::new(beams, state, loading, newton_settings(case));
    let steps = ThermalModel::steps_for(duration, model.implicit_timestep(test));
    let dt = duration / steps as f64;
    if steps > case.heat.max_steps {
        return Err(StudyError::Input(format!(
            "test.timestep: {steps} steps of {dt:e} s exceed the step limit {}; use a larger \
             test.timestep",
            case.heat.max_steps
        )));
    }
    let mut temperature = model.temperature.clone();
    let mut positions = model.reference.clone();
    for step in 1..=steps {
        let time = step as f64 * dt;
        solver
            .solve_to(step as f64 / steps as f64)
            .map_err(solver_error)?;
        positions = crate::line::contact::assembly::node_positions(&solver.model, &solver.state);
        let network = model.network_at(&positions).map_err(heat_error)?;
        ImplicitStepper::new(&network, &temperature, &model.capacity, &model.fixed, dt)
            .and_then(|s| s.step(&mut temperature))
            .map_err(heat_error)?;
        let (out_of_hot, into_cold) =
            crate::conduction::end_fluxes(&network, &temperature, &model.hot, &model.cold);
        rows.push(Row::new(step, time, rate, (out_of_hot, into_cold)));
        recorder.progress(Phase::HeatStep, step, steps);
    }
    Ok((temperature, dt, positions))
}
