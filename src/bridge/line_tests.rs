//! The mechanical tests of a single fiber in the line representation: tension, three-point
//! bending, torsion and the cantilever, each a small function that sets supports and loads on the
//! beam model, steps the implicit solver, and records the history and the summary keys.
//!
//! The fiber is first expressed in its own axes (x along the chord from its first to its last
//! point, y the transverse direction of bending and of the cantilever load, z = x × y), so the
//! supports are constraints on coordinate DOFs; results are invariant to this rotation.

use super::geometry::{Fiber, FiberSet};
use super::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use super::to_line::{beam_model, failure_laws};
use crate::case::{Case, TestSpec};
use crate::line::damage::{advance_observed, Damage, FailureLaw, ReleaseSettings, StrainWeights};
use crate::line::model::{BeamModel, BeamState};
use crate::line::solver::{Loading, NewtonSettings, Solver};
use crate::math::vector::{cross, dot, perpendicular, sub, unit};

/// Runs the case's mechanical test on its (single) fiber with the line solver.
pub fn run_line_test(
    case: &Case,
    fibers: &FiberSet,
    progress: &dyn Fn(usize, usize),
) -> Result<StudyOutput, StudyError> {
    if fibers.fibers.len() != 1 {
        return Err(StudyError::Input(format!(
            "the {} test acts on a single fiber, the geometry has {}",
            case.test.name(),
            fibers.fibers.len()
        )));
    }
    let fiber = to_fiber_axes(&fibers.fibers[0]);
    let settings = newton_settings(case);
    let set = FiberSet {
        fibers: vec![fiber],
    };
    let (model, state) = beam_model(case, &set)?;
    let failure = failure_laws(case, &set)?;
    let failure = failure.as_ref();
    if failure.is_some()
        && !matches!(
            case.test,
            TestSpec::Tension { .. } | TestSpec::ThreePointBending { .. }
        )
    {
        return Err(StudyError::Input(format!(
            "[damage] runs with the displacement-controlled tests `tension` and `three_point_bending`, not `{}`",
            case.test.name()
        )));
    }
    let length = set.fibers[0].length();
    let chord =
        model.position(&state, model.fibers[0].nodes.end - 1)[0] - model.position(&state, 0)[0];
    let section = model.fibers[0].section;
    let mut out = StudyOutput::default();
    out.summary.insert("case".into(), case.name.clone().into());
    out.summary.insert("representation".into(), "line".into());
    out.summary.insert("test".into(), case.test.name().into());
    out.set("segments", model.segments.len() as f64);
    out.set("length_m", length);
    out.set("radius_m", section.radius);
    match case.test {
        TestSpec::Tension { strain, steps } => tension(
            model, state, settings, strain, chord, steps, failure, &mut out, progress,
        )?,
        TestSpec::ThreePointBending { deflection, steps } => three_point_bending(
            model, state, settings, deflection, chord, steps, failure, &mut out, progress,
        )?,
        TestSpec::Torsion { twist, steps } => torsion(
            model, state, settings, twist, chord, steps, &mut out, progress,
        )?,
        TestSpec::Cantilever { tip_force, steps } => {
            cantilever(model, state, settings, tip_force, steps, &mut out, progress)?
        }
        TestSpec::Conductivity(_)
        | TestSpec::YarnTension(_)
        | TestSpec::Capstan(_)
        | TestSpec::ContactPress(_) => {
            return Err(StudyError::Input(format!(
                "`{}` is not a single-fiber test",
                case.test.name()
            )))
        }
    }
    Ok(out)
}

/// The Newton settings of a case's `[line]` table.
pub fn newton_settings(case: &Case) -> NewtonSettings {
    NewtonSettings {
        force_tolerance: case.line.force_tolerance,
        energy_tolerance: case.line.energy_tolerance,
        max_iterations: case.line.max_iterations,
        max_step_cuts: case.line.max_step_cuts,
    }
}

/// Rotates a fiber so its chord lies along +x from the origin.
pub(crate) fn to_fiber_axes(fiber: &Fiber) -> Fiber {
    let p0 = fiber.points[0];
    let ex = unit(sub(*fiber.points.last().unwrap(), p0));
    let ey = perpendicular(ex);
    let ez = cross(ex, ey);
    let points = fiber
        .points
        .iter()
        .map(|p| {
            let r = sub(*p, p0);
            [dot(r, ex), dot(r, ey), dot(r, ez)]
        })
        .collect();
    Fiber {
        points,
        ..fiber.clone()
    }
}

pub fn solver_error(e: crate::line::solver::SolveError) -> StudyError {
    StudyError::Solver(e.to_string())
}

/// Failure laws and equivalent-strain weights of a damage run.
pub type Failure<'a> = Option<&'a (Vec<FailureLaw>, StrainWeights)>;

/// A stepped test: its history, and with damage the final damage state and the largest
/// equivalent strain of every history row.
pub struct Stepped {
    pub history: History,
    pub damage: Option<Damage>,
    pub equivalent_strain: Vec<f64>,
}

/// Steps λ = k/steps, k = 1..steps, recording one history row per step with `measure`
/// returning (displacement, rotation, reaction force, reaction moment). With damage the rows
/// have three more columns: `broken` (broken segments), `dynamic` (1 for the time steps of a
/// dynamic release after a break, 0 for static rows) and `kinetic_energy_j`.
pub fn run_steps(
    solver: &mut Solver,
    steps: usize,
    failure: Failure,
    progress: &dyn Fn(usize, usize),
    measure: &dyn Fn(&Solver) -> [f64; 4],
) -> Result<Stepped, StudyError> {
    let mut damage = match failure {
        Some((laws, weights)) => Some(
            Damage::new(&solver.model, laws, *weights)
                .map_err(|e| StudyError::Input(e.to_string()))?,
        ),
        None => None,
    };
    let mut columns = HISTORY_COLUMNS.to_vec();
    if damage.is_some() {
        columns.extend(["broken", "dynamic", "kinetic_energy_j"]);
    }
    let mut history = History::new(&columns);
    let mut equivalent_strain = vec![0.0];
    let m = measure(solver);
    let mut row = vec![0.0, 0.0, m[0], m[1], m[2], m[3], 0.0, 0.0];
    if damage.is_some() {
        row.extend([0.0, 0.0, 0.0]);
    }
    history.push(row);
    for k in 1..=steps {
        let target = k as f64 / steps as f64;
        loop {
            let (lambda, energy, iterations, broken) = match damage.as_mut() {
                None => {
                    let r = solver.solve_to(target).map_err(solver_error)?;
                    (r.lambda, r.energy, r.iterations, None)
                }
                Some(d) => {
                    // One row per time step of a dynamic release after a break.
                    let mut release_rows = Vec::new();
                    let release = ReleaseSettings::for_model(&solver.model);
                    let r = advance_observed(solver, d, target, Some(&release), &mut |s, step| {
                        let m = measure(s);
                        let energy = s.internal_forces().energy;
                        release_rows.push((s.lambda, m, energy, *step));
                    })
                    .map_err(solver_error)?;
                    for (lambda, m, energy, step) in release_rows {
                        if m.iter()
                            .chain([&energy, &step.kinetic_energy])
                            .any(|v| !v.is_finite())
                        {
                            return Err(StudyError::Solver(format!(
                                "non-finite result in a dynamic release at step {k}"
                            )));
                        }
                        let mut row = history_row(&history, lambda, m, energy, step.iterations);
                        row.extend([step.breaks as f64, 1.0, step.kinetic_energy]);
                        history.push(row);
                        equivalent_strain.push(step.equivalent_strain);
                    }
                    let largest = (0..solver.model.segments.len())
                        .map(|s| d.drive(&solver.model, &solver.state, s).equivalent_strain)
                        .fold(0.0, f64::max);
                    equivalent_strain.push(largest);
                    (r.lambda, r.energy, r.iterations, Some(r.breaks as f64))
                }
            };
            let m = measure(solver);
            if m.iter().chain([&energy]).any(|v| !v.is_finite()) {
                return Err(StudyError::Solver(format!("non-finite result at step {k}")));
            }
            let mut row = history_row(&history, lambda, m, energy, iterations);
            if let Some(broken) = broken {
                row.extend([broken, 0.0, 0.0]);
            }
            history.push(row);
            if (target - lambda).abs() <= 1e-12 {
                break;
            }
        }
        progress(k, steps);
    }
    Ok(Stepped {
        history,
        damage,
        equivalent_strain,
    })
}

/// The standard history columns of a row: step, load factor, the four measured values, energy and
/// Newton iterations.
fn history_row(
    history: &History,
    lambda: f64,
    m: [f64; 4],
    energy: f64,
    iterations: usize,
) -> Vec<f64> {
    let mut row = vec![history.rows.len() as f64, lambda];
    row.extend(m);
    row.extend([energy, iterations as f64]);
    row
}

/// Whether each history row is a static equilibrium (not a time step of a dynamic release).
fn static_rows(history: &History) -> Vec<bool> {
    match history.column("dynamic") {
        Some(dynamic) => dynamic.iter().map(|&d| d == 0.0).collect(),
        None => vec![true; history.rows.len()],
    }
}

/// The static row of the largest |force|.
fn static_peak(history: &History, forces: &[f64]) -> usize {
    let rows = static_rows(history);
    (0..forces.len())
        .filter(|&k| rows[k])
        .max_by(|&a, &b| forces[a].abs().total_cmp(&forces[b].abs()))
        .unwrap_or(0)
}

/// Summary keys and the fiber-state file of a damage run: `peak_force_n`, `strength_pa`,
/// `failure_strain` (from `strength_and_strain(peak row)`; the peak over static rows),
/// `dissipated_energy_j`, `damping_energy_j` (dissipated by dynamic releases), `breaks`,
/// `first_break_strain` (the strain of the row before the first break).
pub fn record_failure(
    out: &mut StudyOutput,
    solver: &Solver,
    stepped: &Stepped,
    strength_and_strain: &dyn Fn(usize, f64) -> (f64, f64),
) {
    let Some(damage) = &stepped.damage else {
        return;
    };
    let forces = stepped.history.column("reaction_force_n").unwrap();
    let peak = static_peak(&stepped.history, &forces);
    let (strength, strain) = strength_and_strain(peak, forces[peak].abs());
    out.set("peak_force_n", forces[peak].abs());
    out.set("strength_pa", strength);
    out.set("failure_strain", strain);
    out.set(
        "dissipated_energy_j",
        damage.dissipated_energy(&solver.model),
    );
    out.set("damping_energy_j", damage.damping_energy());
    out.set("breaks", damage.breaks() as f64);
    // The strain (as `failure_strain`) of the last row before the first break.
    let broken = stepped.history.column("broken").unwrap();
    if let Some(k) = broken.iter().position(|&b| b > 0.0) {
        out.set("first_break_strain", strength_and_strain(k - 1, 0.0).1);
    }
    out.files.push((
        "fiber_state.csv".into(),
        fiber_state_csv(&solver.model, &solver.state, damage),
    ));
}

/// Per segment: fiber, segment, end points (m, in the test's fiber axes), damage D, broken (0/1).
fn fiber_state_csv(model: &BeamModel, state: &BeamState, damage: &Damage) -> String {
    let mut text = String::from("fiber,segment,x0,y0,z0,x1,y1,z1,damage,broken\n");
    for (s, seg) in model.segments.iter().enumerate() {
        let [a, b] = seg.nodes.map(|n| model.position(state, n));
        text.push_str(&format!(
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{}\n",
            seg.fiber,
            s,
            a[0],
            a[1],
            a[2],
            b[0],
            b[1],
            b[2],
            damage.damage[s],
            u8::from(damage.broken[s])
        ));
    }
    text
}

/// Least-squares slope through the origin of y against x.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    let sxx: f64 = x.iter().map(|a| a * a).sum();
    sxy / sxx
}

fn node_dofs(model: &BeamModel, n: usize) -> [usize; 3] {
    let d = model.node_dof[n];
    [d, d + 1, d + 2]
}

#[allow(clippy::too_many_arguments)]
fn tension(
    model: BeamModel,
    state: BeamState,
    settings: NewtonSettings,
    strain: f64,
    chord: f64,
    steps: usize,
    failure: Failure,
    out: &mut StudyOutput,
    progress: &dyn Fn(usize, usize),
) -> Result<(), StudyError> {
    let last = model.fibers[0].nodes.end - 1;
    let [ax, ay, az] = node_dofs(&model, last);
    let area = model.fibers[0].section.area();
    let mut fixed = node_dofs(&model, 0).to_vec();
    fixed.extend([ay, az, model.twist_dof[0]]);
    let loading = Loading {
        fixed,
        prescribed: vec![(ax, strain * chord)],
        forces: vec![],
        springs: vec![],
        ..Loading::default()
    };
    let mut solver = Solver::new(model, state, loading, settings);
    let stepped = run_steps(&mut solver, steps, failure, progress, &|s| {
        let f = s.internal_forces().gradient[ax];
        [s.state.q[ax] - chord, 0.0, f, 0.0]
    })?;
    let (strains, forces, stiffness) = strain_force_slope(&stepped, chord);
    out.set("youngs_modulus_pa", stiffness / area);
    record_failure(out, &solver, &stepped, &|peak, force| {
        (force / area, strains[peak])
    });
    out.set("reaction_force_n", *forces.last().unwrap());
    out.set("final_strain", *strains.last().unwrap());
    out.set("newton_iterations", solver.iterations as f64);
    out.history = stepped.history;
    Ok(())
}

/// Strains (displacement / `length`), reaction forces, and the least-squares slope of force
/// against strain over the elastic rows (with damage: the static rows up to the largest force).
pub(crate) fn strain_force_slope(stepped: &Stepped, length: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let strains: Vec<f64> = stepped
        .history
        .column("displacement_m")
        .unwrap()
        .iter()
        .map(|u| u / length)
        .collect();
    let forces = stepped.history.column("reaction_force_n").unwrap();
    let elastic = if stepped.damage.is_some() {
        1 + static_peak(&stepped.history, &forces)
    } else {
        forces.len()
    };
    let rows = static_rows(&stepped.history);
    let (x, y): (Vec<f64>, Vec<f64>) = (0..elastic)
        .filter(|&k| rows[k])
        .map(|k| (strains[k], forces[k]))
        .unzip();
    let stiffness = slope(&x, &y);
    (strains, forces, stiffness)
}

#[allow(clippy::too_many_arguments)]
fn three_point_bending(
    model: BeamModel,
    state: BeamState,
    settings: NewtonSettings,
    deflection: f64,
    span: f64,
    steps: usize,
    failure: Failure,
    out: &mut StudyOutput,
    progress: &dyn Fn(usize, usize),
) -> Result<(), StudyError> {
    let n_seg = model.segments.len();
    if n_seg % 2 != 0 {
        return Err(StudyError::Input(format!(
            "three_point_bending needs a node at the centre: `geometry.segments` must be even, got {n_seg}"
        )));
    }
    let last = model.fibers[0].nodes.end - 1;
    let centre = n_seg / 2;
    let [_, cy, _] = node_dofs(&model, centre);
    let [_, ly, lz] = node_dofs(&model, last);
    let mut fixed = node_dofs(&model, 0).to_vec(); // pinned
    fixed.extend([ly, lz, model.twist_dof[0]]); // roller: slides along x; rotation free at both ends
    let make = |delta: f64| {
        let loading = Loading {
            fixed: fixed.clone(),
            prescribed: vec![(cy, delta)],
            forces: vec![],
            springs: vec![],
            ..Loading::default()
        };
        Solver::new(model.clone(), state.clone(), loading, settings)
    };
    // Small-deflection stiffness from a probe in the linear range (δ = 1e-3 L: the geometric
    // nonlinearity is O(δ²/L²) = 1e-6 there).
    let probe = 1e-3 * span;
    let mut probe_solver = make(probe);
    probe_solver.solve_to(1.0).map_err(solver_error)?;
    let stiffness = probe_solver.internal_forces().gradient[cy] / probe;
    let y0 = state.q[cy];
    let mut solver = make(deflection);
    let stepped = run_steps(&mut solver, steps, failure, progress, &|s| {
        [
            s.state.q[cy] - y0,
            0.0,
            s.internal_forces().gradient[cy],
            0.0,
        ]
    })?;
    out.set("bending_stiffness_n_per_m", stiffness);
    out.set(
        "reaction_force_n",
        *stepped
            .history
            .column("reaction_force_n")
            .unwrap()
            .last()
            .unwrap(),
    );
    out.set("deflection_m", deflection);
    out.set("newton_iterations", solver.iterations as f64);
    // Flexural strength: the surface stress E ε_eq at the peak force.
    let modulus = solver.model.fibers[0].material.youngs_modulus;
    record_failure(out, &solver, &stepped, &|peak, _| {
        let strain = stepped.equivalent_strain[peak];
        (modulus * strain, strain)
    });
    out.history = stepped.history;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn torsion(
    mut model: BeamModel,
    state: BeamState,
    settings: NewtonSettings,
    twist: f64,
    length: f64,
    steps: usize,
    out: &mut StudyOutput,
    progress: &dyn Fn(usize, usize),
) -> Result<(), StudyError> {
    let last = model.fibers[0].nodes.end - 1;
    model.clamp(&state, 0, true);
    model.clamp(&state, 0, false);
    let end_clamp = model.clamp_dof(0, 1);
    let mut fixed = node_dofs(&model, 0).to_vec();
    fixed.extend(node_dofs(&model, last));
    let polar = model.fibers[0].section.polar_moment();
    let loading = Loading {
        fixed,
        prescribed: vec![(end_clamp, twist)],
        forces: vec![],
        springs: vec![],
        ..Loading::default()
    };
    let theta0 = state.q[end_clamp];
    let mut solver = Solver::new(model, state, loading, settings);
    let history = run_steps(&mut solver, steps, None, progress, &|s| {
        [
            0.0,
            s.state.q[end_clamp] - theta0,
            0.0,
            s.internal_forces().gradient[end_clamp],
        ]
    })?
    .history;
    let k = slope(
        &history.column("rotation_rad").unwrap(),
        &history.column("reaction_moment_nm").unwrap(),
    );
    out.set("torsional_stiffness_nm_per_rad", k);
    out.set("shear_modulus_pa", k * length / polar);
    out.set(
        "reaction_moment_nm",
        *history
            .column("reaction_moment_nm")
            .unwrap()
            .last()
            .unwrap(),
    );
    out.set("newton_iterations", solver.iterations as f64);
    out.history = history;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cantilever(
    mut model: BeamModel,
    state: BeamState,
    settings: NewtonSettings,
    tip_force: f64,
    steps: usize,
    out: &mut StudyOutput,
    progress: &dyn Fn(usize, usize),
) -> Result<(), StudyError> {
    let last = model.fibers[0].nodes.end - 1;
    let last_seg = model.fibers[0].segments.end - 1;
    model.clamp(&state, 0, true);
    let [tx, ty, _] = node_dofs(&model, last);
    let [_, ry, _] = node_dofs(&model, 0);
    let (x0, y0) = (state.q[tx], state.q[ty]);
    let loading = Loading {
        fixed: node_dofs(&model, 0).to_vec(),
        prescribed: vec![],
        forces: vec![(ty, tip_force)],
        springs: vec![],
        ..Loading::default()
    };
    let mut solver = Solver::new(model, state, loading, settings);
    let history = run_steps(&mut solver, steps, None, progress, &|s| {
        let t = s.model.frame(&s.state, last_seg)[0];
        let joint = s.model.fibers[0].joints.last().unwrap();
        let moment = joint.law.moment(s.model.joint_angle(&s.state, 0, joint));
        let bending = (moment[1] * moment[1] + moment[2] * moment[2]).sqrt();
        [
            s.state.q[ty] - y0,
            t[1].atan2(t[0]),
            s.internal_forces().gradient[ry],
            bending,
        ]
    })?
    .history;
    out.set("tip_deflection_m", solver.state.q[ty] - y0);
    out.set("tip_axial_displacement_m", solver.state.q[tx] - x0);
    out.set(
        "tip_rotation_rad",
        *history.column("rotation_rad").unwrap().last().unwrap(),
    );
    out.set("newton_iterations", solver.iterations as f64);
    out.history = history;
    Ok(())
}
