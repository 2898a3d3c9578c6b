//! Yarn tension on either representation: the fiber ends near the lowest and highest z of a yarn
//! (any fiber set along z) are gripped and the upper grip is pulled along z.
//! - line: every fiber is a beam; fibers touch through line-integral contact with path-integral
//!   friction (`[contact]`);
//! - particle: every fiber is a chain of bonded spheres (`[particle]`); spheres of different
//!   fibers touch through the granular spring–dashpot–slider of `[particle.contact]`, its
//!   Coulomb friction read quasi-statically (the history slid by the contact points' relative
//!   displacement since the last converged step, `particle::granular::static_contact`); each
//!   load step is solved to static equilibrium (`ParticleSystem::solve_static`).
//!
//! Outputs per fiber (both representations): radial position ρ (mean distance of its centerline from the yarn axis),
//! fiber/yarn length ratio (arc length over axial extent, 1/cos α for a helix) and axial tension
//! N = E A ε (mean over its segments). The yarn modulus is the slope of the grip force over the
//! fiber area crossing the mid-plane against the yarn strain; it is compared with the ideal
//! helical-yarn estimate E_f cos²α_s (α_s the surface helix angle, from the largest length ratio).

use super::record::{Phase, Recorder};
use super::line_steps::{
    newton_settings, record_failure, require_line, run_steps, strain_force_slope,
};
use super::{check_steps, check_strain, Study, TestKeys};
use crate::bridge::case::{non_negative, positive, Case, CaseError, Representation};
use crate::bridge::convert::particle_model::build_chain_model;
use crate::bridge::convert::to_line::{beam_model, failure_laws};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::line::contact::interaction::Contact;
use crate::line::model::{BeamModel, BeamState};
use crate::line::solver::{AxisPull, Loading, Solver};
use crate::line::sparse::PhaseTimes;
use crate::math::vector::{add, norm, sub};
use crate::particle::relax::RelaxOptions;
use crate::particle::state::Constraint;
use crate::particle::system::{BondLaw, ParticleSystem};
use serde::Deserialize;
use serde_json::json;
use std::path::Path;

/// `[test] kind = "yarn_tension"`: the fiber ends within `grip_length` of the lowest and the highest
/// z are gripped (positions and end twist held); the upper grip moves by `strain` × the yarn
/// length along z in `steps` steps.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YarnTension {
    /// Final engineering strain of the yarn (−).
    pub strain: f64,
    pub steps: usize,
    /// Stiffness (N/m) of the weak springs that hold fiber pieces gripped at neither end (stretch
    /// breaking) to their place until contact engages; default 1e-6 E A / L. The force they carry
    /// is reported as `holding_force_n`.
    #[serde(default)]
    pub holding_stiffness: Option<f64>,
    /// `"pinned"` (default: end positions and end twist held, the fiber end free to turn) or
    /// `"clamped"` (end positions and end frames held). A piece held at one end only is always
    /// clamped there.
    #[serde(default)]
    pub grips: GripKind,
    /// q (N/m, default 0): lateral compaction, a line load per unit fiber length pushing every
    /// fiber toward the yarn axis (fixed direction, perpendicular to the axis). Ramped from 0 to
    /// q with the grips held before the stretch, then held constant while the yarn is stretched.
    #[serde(default)]
    pub lateral_load: f64,
}

/// How the yarn grips hold the fiber ends.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripKind {
    #[default]
    Pinned,
    Clamped,
}

impl TestKeys for YarnTension {
    const KIND: &'static str = "yarn_tension";
    const TABLES: &'static [&'static str] = &["line", "contact", "damage", "particle"];
    const LOAD: &'static str = "test.strain";
}

impl Study for YarnTension {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        if case.representation == Representation::Particle {
            self.check_particle(case, path)?;
        }
        if let Some(k) = self.holding_stiffness {
            positive(path, "test.holding_stiffness", k)?;
        }
        non_negative(
            path,
            "test.lateral_load",
            self.lateral_load,
            " (N per m of fiber, toward the yarn axis)",
        )?;
        check_strain(path, "test.strain", self.strain)
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        match case.representation {
            Representation::Line => {
                require_line(case)?;
                yarn_tension_with_times(case, fibers, self, recorder).map(|(out, _)| out)
            }
            Representation::Particle => particle_yarn_tension(case, fibers, self, recorder),
        }
    }
}

impl YarnTension {
    /// What the particle yarn tension does not run: the lateral compaction and the holding
    /// springs of pieces gripped at neither end (stretch-broken yarns) are built for lines only.
    fn check_particle(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        let only_line = |field: &str, what: &str| {
            CaseError::new(
                path,
                field,
                format!(
                    "{what} is built for representation = \"line\" only; the particle \
                     yarn_tension has none: remove it or use representation = \"line\""
                ),
            )
        };
        if self.lateral_load != 0.0 {
            return Err(only_line("test.lateral_load", "the lateral compaction"));
        }
        if self.holding_stiffness.is_some() {
            return Err(only_line(
                "test.holding_stiffness",
                "holding pieces gripped at neither end",
            ));
        }
        let fibers = case.fibers();
        if let Ok(yarn) = YarnGeometry::of(fibers) {
            let floating = fibers
                .fibers
                .iter()
                .filter(|f| {
                    let ends = [f.points[0][2], f.points[f.points.len() - 1][2]];
                    yarn.held_ends(&ends).iter().all(Option::is_none)
                })
                .count();
            if floating > 0 {
                return Err(CaseError::new(
                    path,
                    "geometry",
                    format!(
                        "{floating} fiber pieces reach neither end of the yarn (stretch-broken \
                         pieces): the particle yarn_tension grips every fiber and has no holding \
                         springs for them; use representation = \"line\""
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A yarn along z as both representations see it: its extent, grip depth and axis, and the
/// fiber geometry the summary reports.
struct YarnGeometry {
    z_min: f64,
    z_max: f64,
    /// Grip depth: the largest fiber radius (m).
    grip: f64,
    /// (x, y) of the yarn axis: parallel to z through the centroid of all centerline points.
    axis: [f64; 2],
    /// Fiber area crossing the mid-plane (m²).
    area: f64,
    /// Mean distance of each fiber's centerline from the yarn axis (m).
    radial: Vec<f64>,
    /// Each fiber's arc length over its axial extent.
    length_ratio: Vec<f64>,
}

impl YarnGeometry {
    fn of(fibers: &FiberSet) -> Result<YarnGeometry, StudyError> {
        let (z_min, z_max) = fibers
            .fibers
            .iter()
            .flat_map(|f| f.points.iter().map(|p| p[2]))
            .fold((f64::MAX, f64::MIN), |(a, b), z| (a.min(z), b.max(z)));
        if !(z_max - z_min > 0.0) {
            return Err(StudyError::Input(
                "yarn_tension pulls along z: the fibers have no extent along z".into(),
            ));
        }
        let grip = fibers.fibers.iter().map(|f| f.radius).fold(0.0, f64::max);
        let (cx, cy) = {
            let pts: Vec<&[f64; 3]> = fibers.fibers.iter().flat_map(|f| f.points.iter()).collect();
            (
                pts.iter().map(|p| p[0]).sum::<f64>() / pts.len() as f64,
                pts.iter().map(|p| p[1]).sum::<f64>() / pts.len() as f64,
            )
        };
        let z_mid = 0.5 * (z_min + z_max);
        let mut area = 0.0;
        let mut radial = Vec::new();
        let mut length_ratio = Vec::new();
        for f in &fibers.fibers {
            let (lo, hi) = f
                .points
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[2]), b.max(p[2])));
            if lo <= z_mid && hi >= z_mid {
                area += std::f64::consts::PI * f.radius * f.radius;
            }
            radial.push(
                f.points
                    .iter()
                    .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
                    .sum::<f64>()
                    / f.points.len() as f64,
            );
            length_ratio.push(f.length() / (hi - lo));
        }
        Ok(YarnGeometry {
            z_min,
            z_max,
            grip,
            axis: [cx, cy],
            area,
            radial,
            length_ratio,
        })
    }

    fn length(&self) -> f64 {
        self.z_max - self.z_min
    }

    /// For a fiber with end heights `ends` (first, last): for each end, `Some(top)` when the end
    /// is gripped (within the grip depth of the lowest or the highest z), else `None`.
    fn held_ends(&self, ends: &[f64; 2]) -> [Option<bool>; 2] {
        ends.map(|z| {
            if z - self.z_min <= self.grip {
                Some(false)
            } else if self.z_max - z <= self.grip {
                Some(true)
            } else {
                None
            }
        })
    }

    /// α_s = acos(1 / largest length ratio).
    fn surface_angle(&self) -> f64 {
        self.length_ratio
            .iter()
            .fold(1.0f64, |m, &r| m.max(r))
            .recip()
            .acos()
    }

    /// The summary keys both representations report, from the yarn modulus (Pa), the grip
    /// forces and strains of the history rows (row 0 the unloaded state) and E_f.
    fn summarize(
        &self,
        out: &mut StudyOutput,
        modulus: f64,
        strains: &[f64],
        forces: &[f64],
        e_f: f64,
        lateral_load: f64,
    ) {
        let last = forces.len() - 1;
        let surface_angle = self.surface_angle();
        out.set("yarn_force_n", forces[last]);
        out.set("yarn_modulus_pa", modulus);
        out.set(
            "secant_modulus_pa",
            (forces[last] - forces[0]) / (strains[last] * self.area),
        );
        out.set("fiber_area_m2", self.area);
        out.set("yarn_length_m", self.length());
        out.set("surface_helix_angle_rad", surface_angle);
        out.set(
            "modulus_ratio_to_cos2_estimate",
            modulus / (e_f * surface_angle.cos().powi(2)),
        );
        out.set("lateral_load_n_per_m", lateral_load);
    }

    /// The per-fiber entries of the summary, with each fiber's mean axial tension (N).
    fn per_fiber(&self, tension: &[f64]) -> serde_json::Value {
        let fibers: Vec<_> = tension
            .iter()
            .enumerate()
            .map(|(f, t)| {
                json!({"radius_position_m": self.radial[f], "length_ratio": self.length_ratio[f], "tension_n": t})
            })
            .collect();
        fibers.into()
    }
}

/// Strain of the modulus probe, as a fraction of `test.strain`.
const PROBE: f64 = 1e-4;

/// The particle yarn tension. Every fiber is a chain of bonded spheres; a fiber end within the
/// grip depth of the lowest (highest) z is the lower (upper) grip: its sphere's position held
/// (the upper one moved along z by λ × strain × length), and its rotation about z held
/// (`grips = "pinned"`) or all its rotations (`"clamped"`, and a fiber gripped at one end only).
/// Each load step starts from the extrapolation of the last two equilibria and is solved to
/// static equilibrium; contact histories are then committed (`commit_friction`). The grip force
/// is the sum of the z reactions of the upper grip spheres, the torque their moment about the
/// yarn axis. `yarn_modulus_pa`: the grip-force change of a static solve to 10⁻⁴ of
/// `test.strain` from the unloaded state (friction sticking at such small slips), undone, over
/// the fiber area crossing the mid-plane — like the line model's, independent of `steps`.
fn particle_yarn_tension(
    case: &Case,
    fibers: &FiberSet,
    test: &YarnTension,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    if case.particle.bond_model == BondLaw::Spring {
        return Err(StudyError::Input(
            "particle.bond_model = \"spring\" carries no bending, so a gripped helix is a \
             mechanism: use bond_model = \"rotational\" for yarn_tension"
                .into(),
        ));
    }
    let yarn = YarnGeometry::of(fibers)?;
    let length = yarn.length();
    let mut model = build_chain_model(&case.material, &case.particle, fibers, false)?;
    let sys = &mut model.system;
    let [cx, cy] = yarn.axis;
    let mut top = Vec::new();
    for range in &model.fiber_ranges {
        let ends = [range.start, range.end - 1];
        let z = ends.map(|i| sys.particles.position[i][2]);
        let held = yarn.held_ends(&z);
        let count = held.iter().flatten().count();
        if count == 0 {
            return Err(StudyError::Input(
                "yarn_tension: a fiber reaches neither end of the yarn (checked before the run)"
                    .into(),
            ));
        }
        let clamp = test.grips == GripKind::Clamped || count == 1;
        for (&i, held) in ends.iter().zip(held) {
            let Some(is_top) = held else { continue };
            let rotation = if clamp {
                Constraint::AXES.to_vec()
            } else {
                vec![[0.0, 0.0, 1.0]]
            };
            let c = Constraint {
                fixed_translation: Constraint::AXES.to_vec(),
                fixed_rotation: rotation,
                ..Constraint::default()
            };
            sys.constrain(&[i], c);
            if is_top {
                top.push(i);
            }
        }
    }
    if top.is_empty() {
        return Err(StudyError::Input(
            "yarn_tension: no fiber reaches the upper end of the yarn to be gripped".into(),
        ));
    }
    let e_f = fibers
        .fibers
        .iter()
        .map(|f| case.material(&f.material).expect("validated geometry").youngs_modulus)
        .fold(0.0, f64::max);
    let options = |fraction: f64| RelaxOptions {
        tolerance: case.particle.equilibrium_tolerance,
        force_scale: e_f * yarn.area * (test.strain * fraction).abs(),
        length_scale: model.spacing.iter().cloned().fold(f64::MAX, f64::min),
        max_steps: case.particle.max_relaxation_steps,
    };
    let x0 = sys.particles.position.clone();
    let pull = |sys: &mut ParticleSystem, lambda: f64| {
        for &i in &top {
            sys.particles.position[i] = add(x0[i], [0.0, 0.0, lambda * test.strain * length]);
        }
    };
    let measure = |sys: &ParticleSystem| {
        let p = &sys.particles;
        let force: f64 = top.iter().map(|&i| -p.force[i][2]).sum();
        let torque: f64 = top
            .iter()
            .map(|&i| {
                let (x, f) = (p.position[i], p.force[i]);
                -((x[0] - cx) * f[1] - (x[1] - cy) * f[0])
            })
            .sum();
        [force, torque]
    };
    if sys.contacts.is_some() {
        sys.hold_friction_reference();
    }
    sys.compute_forces(false);
    let unloaded = measure(sys);
    // The modulus probe, on a copy of the unloaded system.
    let modulus = {
        let mut probe = sys.clone();
        pull(&mut probe, PROBE);
        probe.solve_static(&options(PROBE)).map_err(|e| {
            StudyError::Solver(format!(
                "yarn_tension: the modulus probe (strain {:e}): {e}",
                PROBE * test.strain
            ))
        })?;
        (measure(&probe)[0] - unloaded[0]) / (PROBE * test.strain * yarn.area)
    };
    let mut history = History::new(&HISTORY_COLUMNS);
    history.push(vec![0.0, 0.0, 0.0, 0.0, unloaded[0], unloaded[1], sys.bond_energy, 0.0]);
    let (mut strains, mut forces) = (vec![0.0], vec![unloaded[0]]);
    let mut relaxation_steps = 0;
    let mut previous = x0.clone();
    recorder.particles(sys)?;
    for step in 1..=test.steps {
        let lambda = step as f64 / test.steps as f64;
        // Predictor: extrapolate the free particles from the last two equilibria.
        let current = sys.particles.position.clone();
        for (x, (c, p)) in sys.particles.position.iter_mut().zip(current.iter().zip(&previous)) {
            *x = add(*c, sub(*c, *p));
        }
        previous = current;
        pull(sys, lambda);
        let report = sys
            .solve_static(&options(1.0 / test.steps as f64))
            .map_err(|m| StudyError::Solver(format!("load step {step}/{}: {m}", test.steps)))?;
        sys.commit_friction();
        relaxation_steps += report.steps;
        let [force, torque] = measure(sys);
        if !(force.is_finite() && torque.is_finite() && sys.bond_energy.is_finite()) {
            return Err(StudyError::Solver(format!(
                "load step {step}/{}: non-finite state",
                test.steps
            )));
        }
        let u = lambda * test.strain * length;
        history.push(vec![
            step as f64,
            lambda,
            u,
            0.0,
            force,
            torque,
            sys.bond_energy,
            report.steps as f64,
        ]);
        strains.push(u / length);
        forces.push(force);
        recorder.particles(sys)?;
        recorder.progress(Phase::LoadStep, step, test.steps);
    }
    let mut out = StudyOutput::default();
    yarn.summarize(&mut out, modulus, &strains, &forces, e_f, test.lateral_load);
    // The line keys that are zero here by construction: no holding springs, no compaction, every
    // fiber gripped.
    out.set("holding_force_n", 0.0);
    out.count("compaction_iterations", 0);
    out.count("floating_pieces", 0);
    let p = &sys.particles;
    let (pairs, overlap) = sys.contacts.as_ref().map_or((0, None), |c| {
        let overlap = c
            .list
            .pairs
            .iter()
            .map(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                p.radius[i] + p.radius[j] - norm(sub(p.position[i], p.position[j]))
            })
            .reduce(f64::max);
        (c.list.pairs.len(), overlap)
    });
    out.count("contact_pairs", pairs);
    out.count("active_contacts", sys.active_contacts());
    if let Some(overlap) = overlap {
        out.set("largest_overlap_m", overlap);
    }
    let mut tension = vec![0.0; model.fiber_ranges.len()];
    let mut bonds = vec![0usize; model.fiber_ranges.len()];
    for k in 0..sys.bonds.len() {
        let f = p.fiber[sys.bonds.pair[k][0]];
        tension[f] += sys.bond_tension(k);
        bonds[f] += 1;
    }
    for (t, n) in tension.iter_mut().zip(&bonds) {
        *t /= (*n).max(1) as f64;
    }
    out.summary.insert("fibers".into(), yarn.per_fiber(&tension));
    out.count("particles", p.len());
    out.count("bonds", sys.bonds.len());
    out.count("relaxation_steps", relaxation_steps);
    out.history = history;
    Ok(out)
}

/// The yarn's initial tangent stiffness dF/dε (N): the linear response
/// ([`Solver::linear_response`], one solve with the tangent of the unloaded or compacted state,
/// friction sticking) to 10⁻⁴ of the test strain, read with `measure` (the grip force is entry 2)
/// and undone, so the yarn modulus does not depend on how the test is stepped. (A Newton solve to
/// the probe costs as many iterations as a load step with friction: stick/slip switching at tiny
/// slips.)
fn initial_tangent_stiffness(
    solver: &mut Solver,
    test: &YarnTension,
    measure: &dyn Fn(&Solver) -> [f64; 4],
) -> Result<f64, StudyError> {
    let probe = 1e-4;
    let saved = solver.checkpoint();
    let unloaded = measure(solver)[2];
    solver.linear_response(probe).map_err(|e| {
        StudyError::Solver(format!("yarn_tension: the modulus probe (strain {:e}): {e}", probe * test.strain))
    })?;
    let probed = measure(solver)[2];
    solver.restore(&saved);
    Ok((probed - unloaded) / (probe * test.strain))
}

/// The yarn tension study, also returning the solver's phase times.
pub fn yarn_tension_with_times(
    case: &Case,
    fibers: &FiberSet,
    test: &YarnTension,
    recorder: &mut Recorder,
) -> Result<(StudyOutput, PhaseTimes), StudyError> {
    let (mut model, state) = beam_model(&case.material, fibers)?;
    let yarn = YarnGeometry::of(fibers)?;
    let length = yarn.length();
    let [cx, cy] = yarn.axis;
    let mut loading = Loading::default();
    let mut top_nodes = Vec::new();
    let mut floating = 0usize;
    let reference = &model.fibers[0];
    let hold = test
        .holding_stiffness
        .unwrap_or(1e-6 * reference.material.youngs_modulus * reference.section.area() / length);
    // Grips hold the end positions. A pinned grip also holds the end segment's twist; a clamped
    // grip holds the end frame through a clamp joint. A piece held at only one end is clamped
    // there whatever the grip kind (otherwise it would pivot freely about that end).
    let mut clamps = Vec::new();
    for (f, block) in model.fibers.iter().enumerate() {
        let (first, last) = (block.nodes.start, block.nodes.end - 1);
        let z = |n: usize| model.position(&state, n)[2];
        let held: Vec<(usize, bool)> = [first, last]
            .into_iter()
            .zip(yarn.held_ends(&[z(first), z(last)]))
            .filter_map(|(n, top)| top.map(|top| (n, top)))
            .collect();
        let clamp = test.grips == GripKind::Clamped || held.len() == 1;
        for &(node, top) in &held {
            let d = model.node_dof[node];
            loading.fixed.extend([d, d + 1]);
            if top {
                loading.prescribed.push((d + 2, test.strain * length));
                top_nodes.push(node);
            } else {
                loading.fixed.push(d + 2);
            }
            let seg = if node == first {
                block.segments.start
            } else {
                block.segments.end - 1
            };
            if clamp {
                clamps.push((f, node == first));
            } else {
                loading.fixed.push(model.twist_dof[seg]);
            }
        }
        let gripped = !held.is_empty();
        if !gripped {
            floating += 1;
            for n in block.nodes.clone() {
                let d = model.node_dof[n];
                loading
                    .springs
                    .extend([(d, hold), (d + 1, hold), (d + 2, hold)]);
            }
            for s in block.segments.clone() {
                loading.springs.push((
                    model.twist_dof[s],
                    hold * block.section.radius * block.section.radius,
                ));
            }
        }
    }
    if top_nodes.is_empty() {
        return Err(StudyError::Input(
            "yarn_tension: no fiber reaches the upper end of the yarn to be gripped".into(),
        ));
    }
    let area = yarn.area;
    for (f, at_start) in clamps {
        model.clamp(&state, f, at_start);
    }
    // Stage 1 (only with a lateral load): the compaction is ramped from 0 to q with the grips
    // held (the grip displacement is prescribed as 0); stage 2 stretches the compacted yarn with
    // the compaction held.
    let staged = test.lateral_load > 0.0;
    let stretch = Loading {
        axis_pulls: if staged {
            lateral_compaction(&model, &state, [cx, cy], test.lateral_load, false)
        } else {
            Vec::new()
        },
        ..loading.clone()
    };
    let compaction = Loading {
        prescribed: loading.prescribed.iter().map(|&(d, _)| (d, 0.0)).collect(),
        axis_pulls: lateral_compaction(&model, &state, [cx, cy], test.lateral_load, true),
        ..loading
    };
    let first = if staged { compaction } else { stretch.clone() };
    let mut solver = Solver::new(model, state, first, newton_settings(case));
    if let Some(settings) = &case.contact {
        let mut settings = settings.clone();
        if staged {
            (settings.mu_static, settings.mu_kinetic) = (0.0, 0.0);
        }
        let contact = Contact::new(&solver.model, &solver.state, settings, Vec::new());
        solver = solver.with_contact(contact);
    }
    let mut compaction_iterations = 0;
    if staged {
        for k in 1..=test.steps {
            let report = solver.solve_to(k as f64 / test.steps as f64).map_err(|e| {
                StudyError::Solver(format!(
                    "yarn_tension compaction (test.lateral_load = {} N/m): {e}",
                    test.lateral_load
                ))
            })?;
            compaction_iterations += report.iterations;
            recorder.progress(Phase::Compaction, k, test.steps);
        }
        solver
            .start_stage(stretch)
            .map_err(|e| StudyError::Solver(e.to_string()))?;
        if let Some(settings) = &case.contact {
            let contact = Contact::new(&solver.model, &solver.state, settings.clone(), Vec::new());
            solver = solver.with_contact(contact);
        }
    }
    let failure = failure_laws(case.damage.as_ref(), &case.material, fibers)?;
    let measure = |s: &Solver| {
        let g = s.internal_forces().gradient;
        let force: f64 = top_nodes.iter().map(|&n| g[s.model.node_dof[n] + 2]).sum();
        let torque: f64 = top_nodes
            .iter()
            .map(|&n| {
                let (p, d) = (s.model.position(&s.state, n), s.model.node_dof[n]);
                (p[0] - cx) * g[d + 1] - (p[1] - cy) * g[d]
            })
            .sum();
        [s.lambda * test.strain * length, 0.0, force, torque]
    };
    let modulus = initial_tangent_stiffness(&mut solver, test, &measure)? / area;
    let stepped = run_steps(&mut solver, test.steps, failure.as_ref(), recorder, &measure)?;
    let (strains, forces, _) = strain_force_slope(&stepped, length);
    let e_f = solver.model.fibers[0].material.youngs_modulus;
    let mut out = StudyOutput::default();
    yarn.summarize(&mut out, modulus, &strains, &forces, e_f, test.lateral_load);
    out.set("holding_force_n", solver.spring_force());
    out.count("compaction_iterations", compaction_iterations);
    out.count("floating_pieces", floating);
    out.count(
        "contact_pairs",
        solver.contact().map_or(0, |c| c.pair_count()),
    );
    out.count(
        "active_contacts",
        solver.contact().map_or(0, |c| c.active_contacts()),
    );
    // Absent when no segment pair is within reach of contact (the largest overlap is then −∞).
    if let Some(overlap) = solver
        .contact()
        .map(|c| c.largest_overlap(&solver.model, &solver.state))
        .filter(|o| o.is_finite())
    {
        out.set("largest_overlap_m", overlap);
    }
    out.count("newton_iterations", solver.iterations);
    let tension: Vec<f64> = solver
        .model
        .fibers
        .iter()
        .map(|block| {
            let ea = block.material.youngs_modulus * block.section.area();
            let n = block.segments.len() as f64;
            block.segments.clone().map(|s| ea * solver.model.strain(&solver.state, s)).sum::<f64>() / n
        })
        .collect();
    out.summary.insert("fibers".into(), yarn.per_fiber(&tension));
    // Damage: strength over the fiber area crossing the mid-plane, strain of the yarn.
    record_failure(&mut out, &solver, &stepped, &|peak, force| {
        (force / area, strains[peak])
    });
    out.history = stepped.history;
    Ok((out, solver.times()))
}

/// The lateral compaction of a yarn: a line load q (N per m of fiber) pulling every fiber toward
/// the yarn axis, the line through `axis` = (x, y) parallel to z. Lumped on the nodes: node i is
/// pulled by q l̄ᵢ (l̄ᵢ half the rest length of its segments, so a fiber's resultant is q × its
/// length) toward the axis along its current radial direction (`AxisPull`; within half a fiber
/// radius of the axis, where a fiber straddles the axis and the inward direction is lost, the
/// pull falls linearly to 0). Its potential is measured from the nodes' positions in `state`.
/// `ramped`: scaled by the load factor.
pub fn lateral_compaction(
    model: &BeamModel,
    state: &BeamState,
    axis: [f64; 2],
    q: f64,
    ramped: bool,
) -> Vec<AxisPull> {
    let mut voronoi = vec![0.0; model.node_dof.len()];
    for seg in &model.segments {
        for n in seg.nodes {
            voronoi[n] += 0.5 * seg.rest_length;
        }
    }
    let mut pulls = Vec::new();
    for block in &model.fibers {
        for n in block.nodes.clone() {
            let d = model.node_dof[n];
            let p = model.position(state, n);
            pulls.push(AxisPull {
                dofs: [d, d + 1],
                axis,
                force: q * voronoi[n],
                core: 0.5 * block.section.radius,
                rest_distance: (p[0] - axis[0]).hypot(p[1] - axis[1]),
                ramped,
            });
        }
    }
    pulls
}
