//! The shared machinery of the single-fiber tests in the line representation: the fiber in its
//! own axes as a beam model, stepping the implicit solver with or without damage, the history
//! rows, and the summary keys of a failure.
//!
//! The fiber is first expressed in its own axes (x along the chord from its first to its last
//! point, y the transverse direction of bending and of the cantilever load, z = x × y), so the
//! supports are constraints on coordinate DOFs; results are invariant to this rotation.

use super::record::{Phase, Recorder};
use crate::bridge::case::{Case, Representation};
use crate::bridge::convert::to_line::{beam_model, failure_laws};
use crate::bridge::geometry::{Fiber, FiberSet};
use crate::bridge::output::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::line::contact::segment_segment::ContactSettings;
use crate::line::damage::{advance_observed, Damage, FailureLaw, ReleaseSettings, StrainWeights};
use crate::line::model::{BeamModel, BeamState};
use crate::line::solver::{NewtonSettings, Solver};
use crate::math::vector::{cross, dot, norm, perpendicular, sub, unit};

/// A single fiber in its own axes as a beam model, with the case's solver settings and failure
/// laws; the chord runs along +x from the origin.
pub struct LineFiber {
    pub model: BeamModel,
    pub state: BeamState,
    pub settings: NewtonSettings,
    pub failure: Option<(Vec<FailureLaw>, StrainWeights)>,
    /// Chord length from the first to the last node (m).
    pub chord: f64,
    /// Arc length of the fiber (m).
    pub length: f64,
}

/// The beam model of the case's single fiber; `damage_allowed` says whether the test runs with
/// `[damage]` (the displacement-controlled tests do).
pub fn line_fiber(
    case: &Case,
    fibers: &FiberSet,
    damage_allowed: bool,
) -> Result<LineFiber, StudyError> {
    if fibers.fibers.len() != 1 {
        return Err(StudyError::Input(format!(
            "the {} test acts on a single fiber, the geometry has {}",
            case.test.kind,
            fibers.fibers.len()
        )));
    }
    let set = FiberSet {
        fibers: vec![to_fiber_axes(&fibers.fibers[0])],
    };
    let (model, state) = beam_model(&case.material, &set)?;
    let failure = failure_laws(case.damage.as_ref(), &case.material, &set)?;
    if failure.is_some() && !damage_allowed {
        return Err(StudyError::Input(format!(
            "[damage] runs with the displacement-controlled tests `tension` and `three_point_bending`, not `{}`",
            case.test.kind
        )));
    }
    let chord =
        model.position(&state, model.fibers[0].nodes.end - 1)[0] - model.position(&state, 0)[0];
    Ok(LineFiber {
        settings: newton_settings(case),
        length: set.fibers[0].length(),
        model,
        state,
        failure,
        chord,
    })
}

/// The summary keys every single-fiber line test reports: `segments`, `length_m`, `radius_m`.
pub fn fiber_summary(fiber: &LineFiber, out: &mut StudyOutput) {
    out.count("segments", fiber.model.segments.len());
    out.set("length_m", fiber.length);
    out.set("radius_m", fiber.model.fibers[0].section.radius);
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

/// Steps λ = k/steps, k = 1..steps, recording one history row (and one frame) per step with
/// `measure` returning (displacement, rotation, reaction force, reaction moment). With damage
/// the rows have three more columns: `broken` (broken segments), `dynamic` (1 for the time steps
/// of a dynamic release after a break, 0 for static rows) and `kinetic_energy_j`.
pub fn run_steps(
    solver: &mut Solver,
    steps: usize,
    failure: Failure,
    recorder: &mut Recorder,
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
    let x0: Vec<[f64; 3]> = (0..solver.model.node_dof.len())
        .map(|n| solver.model.position(&solver.state, n))
        .collect();
    let m = measure(solver);
    let mut row = vec![0.0, 0.0, m[0], m[1], m[2], m[3], 0.0, 0.0];
    if damage.is_some() {
        row.extend([0.0, 0.0, 0.0]);
    }
    history.push(row);
    recorder.line(solver)?;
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
                    let mut frame = Ok(());
                    let release = ReleaseSettings::for_model(&solver.model);
                    let r = advance_observed(solver, d, target, Some(&release), &mut |s, step| {
                        let m = measure(s);
                        let energy = s.internal_forces().energy;
                        release_rows.push((s.lambda, m, energy, *step));
                        recorder.progress(Phase::DynamicRelease, release_rows.len(), 0);
                        if frame.is_ok() {
                            frame = recorder.line(s);
                        }
                    })
                    .map_err(solver_error)?;
                    frame?;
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
            check_physical(solver, &x0, k)?;
            let mut row = history_row(&history, lambda, m, energy, iterations);
            if let Some(broken) = broken {
                row.extend([broken, 0.0, 0.0]);
            }
            history.push(row);
            recorder.line(solver)?;
            if (target - lambda).abs() <= 1e-12 {
                break;
            }
        }
        recorder.progress(Phase::LoadStep, k, steps);
    }
    Ok(Stepped {
        history,
        damage,
        equivalent_strain,
    })
}

/// Largest axial strain magnitude of an intact segment in a converged state (100 %).
pub const MAX_STRAIN: f64 = 1.0;

/// Largest displacement of a node in a converged state, in lengths of the longest fiber.
pub const MAX_DISPLACEMENT: f64 = 100.0;

/// An error when the converged state of load step `k` is not physical: an intact segment
/// strained beyond ±[`MAX_STRAIN`], or a node moved from `x0` by more than [`MAX_DISPLACEMENT`]
/// fiber lengths (the load is absurd for the fiber; `study::run_case` names the load key).
pub fn check_physical(solver: &Solver, x0: &[[f64; 3]], k: usize) -> Result<(), StudyError> {
    let (model, state) = (&solver.model, &solver.state);
    let unphysical = |what: String| {
        StudyError::Unphysical(format!(
            "the converged state of load step {k} is not physical: {what}"
        ))
    };
    if let Some((s, e)) = (0..model.segments.len())
        .filter(|&s| model.integrity[s] >= 1.0)
        .map(|s| (s, model.strain(state, s)))
        .find(|(_, e)| !(e.abs() <= MAX_STRAIN))
    {
        return Err(unphysical(format!(
            "segment {s} has an axial strain of {e:.3e} (beyond ±{MAX_STRAIN}, i.e. 100 %)"
        )));
    }
    let length = model
        .fibers
        .iter()
        .map(|f| {
            f.segments
                .clone()
                .map(|s| model.segments[s].rest_length)
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    for (n, p0) in x0.iter().enumerate() {
        let d = norm(sub(model.position(state, n), *p0));
        if !(d <= MAX_DISPLACEMENT * length) {
            return Err(unphysical(format!(
                "node {n} moved {d:.3e} m (displacement), more than {MAX_DISPLACEMENT} × the \
                 fiber length {length:.3e} m"
            )));
        }
    }
    Ok(())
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
/// `dissipated_energy_j`, `damping_energy_j` (dissipated by dynamic releases), the energy books
/// `external_work_j` ([`Damage::external_work`]), `elastic_energy_j` (final U) and
/// `energy_balance_error` ((W_ext − U − dissipated − damping)/W_ext), `breaks`,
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
    // The energy books: W_ext = U + dissipated + damping.
    let work = damage.external_work();
    let elastic = solver.internal_forces().energy;
    out.set("external_work_j", work);
    out.set("elastic_energy_j", elastic);
    out.set(
        "energy_balance_error",
        (work - elastic - damage.dissipated_energy(&solver.model) - damage.damping_energy()) / work,
    );
    out.count("breaks", damage.breaks());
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

pub fn node_dofs(model: &BeamModel, n: usize) -> [usize; 3] {
    let d = model.node_dof[n];
    [d, d + 1, d + 2]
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

/// The case's `[contact]` settings (the contact studies require the table when they check).
pub fn contact_settings(case: &Case) -> Result<ContactSettings, StudyError> {
    case.contact.ok_or_else(|| {
        StudyError::Input(format!(
            "the {} test needs a [contact] table",
            case.test.kind
        ))
    })
}

/// The first fiber of the geometry: its radius and material are the test fiber's.
pub fn first_fiber<'a>(case: &Case, fibers: &'a FiberSet) -> Result<&'a Fiber, StudyError> {
    fibers.fibers.first().ok_or_else(|| {
        StudyError::Input(format!(
            "the {} test needs a fiber in [geometry]",
            case.test.kind
        ))
    })
}

/// Net generalised force (reaction, N) on node `n`: ∇E at its three position DOFs.
pub fn node_force(gradient: &[f64], model: &BeamModel, n: usize) -> [f64; 3] {
    node_dofs(model, n).map(|d| gradient[d])
}

/// An error unless the case runs as lines (the studies built on the beam solver alone).
pub fn require_line(case: &Case) -> Result<(), StudyError> {
    if case.representation != Representation::Line {
        return Err(StudyError::Input(format!(
            "the {} test runs with representation = \"line\"",
            case.test.kind
        )));
    }
    Ok(())
}
