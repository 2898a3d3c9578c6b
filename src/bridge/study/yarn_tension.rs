//! Yarn tension with the line solver: every fiber of a yarn (any fiber set along z) is a beam,
//! fibers touch through line-integral contact with path-integral friction (`[contact]`), the
//! fiber ends near the lowest and highest z are gripped, and the upper grip is pulled along z.
//!
//! Outputs per fiber: radial position ρ (mean distance of its centerline from the yarn axis),
//! fiber/yarn length ratio (arc length over axial extent, 1/cos α for a helix) and axial tension
//! N = E A ε (mean over its segments). The yarn modulus is the slope of the grip force over the
//! fiber area crossing the mid-plane against the yarn strain; it is compared with the ideal
//! helical-yarn estimate E_f cos²α_s (α_s the surface helix angle, from the largest length ratio).

use super::record::{Phase, Recorder};
use super::line_steps::{
    newton_settings, record_failure, require_line, run_steps, strain_force_slope,
};
use super::{check_steps, check_strain, Study, TestKeys};
use crate::bridge::case::{non_negative, positive, Case, CaseError};
use crate::bridge::convert::to_line::{beam_model, failure_laws};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::line::contact::interaction::Contact;
use crate::line::model::{BeamModel, BeamState};
use crate::line::solver::{AxisPull, Loading, Solver};
use crate::line::sparse::PhaseTimes;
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
    const TABLES: &'static [&'static str] = &["line", "contact", "damage"];
    const LOAD: &'static str = "test.strain";
}

impl Study for YarnTension {
    fn check(&self, _case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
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
        require_line(case)?;
        yarn_tension_with_times(case, fibers, self, recorder).map(|(out, _)| out)
    }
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
    let (z_min, z_max) = fibers
        .fibers
        .iter()
        .flat_map(|f| f.points.iter().map(|p| p[2]))
        .fold((f64::MAX, f64::MIN), |(a, b), z| (a.min(z), b.max(z)));
    let length = z_max - z_min;
    if !(length > 0.0) {
        return Err(StudyError::Input(
            "yarn_tension pulls along z: the fibers have no extent along z".into(),
        ));
    }
    let grip = fibers.fibers.iter().map(|f| f.radius).fold(0.0, f64::max);
    // The yarn axis: parallel to z through the centroid of all centerline points.
    let (cx, cy) = {
        let pts: Vec<&[f64; 3]> = fibers.fibers.iter().flat_map(|f| f.points.iter()).collect();
        (
            pts.iter().map(|p| p[0]).sum::<f64>() / pts.len() as f64,
            pts.iter().map(|p| p[1]).sum::<f64>() / pts.len() as f64,
        )
    };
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
            .filter_map(|n| {
                if z(n) - z_min <= grip {
                    Some((n, false))
                } else if z_max - z(n) <= grip {
                    Some((n, true))
                } else {
                    None
                }
            })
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
    // Fiber area crossing the mid-plane, and each fiber's geometry before loading.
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
    let last = forces.len() - 1;
    let secant_modulus = (forces[last] - forces[0]) / (strains[last] * area);
    let e_f = solver.model.fibers[0].material.youngs_modulus;
    let surface_angle = length_ratio
        .iter()
        .fold(1.0f64, |m, &r| m.max(r))
        .recip()
        .acos();
    let mut out = StudyOutput::default();
    out.set("yarn_force_n", *forces.last().unwrap());
    out.set("yarn_modulus_pa", modulus);
    out.set("secant_modulus_pa", secant_modulus);
    out.set("fiber_area_m2", area);
    out.set("yarn_length_m", length);
    out.set("surface_helix_angle_rad", surface_angle);
    out.set(
        "modulus_ratio_to_cos2_estimate",
        modulus / (e_f * surface_angle.cos().powi(2)),
    );
    out.set("holding_force_n", solver.spring_force());
    out.set("lateral_load_n_per_m", test.lateral_load);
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
    let per_fiber: Vec<_> = solver
        .model
        .fibers
        .iter()
        .enumerate()
        .map(|(f, block)| {
            let ea = block.material.youngs_modulus * block.section.area();
            let n = block.segments.len() as f64;
            let tension = block.segments.clone().map(|s| ea * solver.model.strain(&solver.state, s)).sum::<f64>() / n;
            json!({"radius_position_m": radial[f], "length_ratio": length_ratio[f], "tension_n": tension})
        })
        .collect();
    out.summary.insert("fibers".into(), per_fiber.into());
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
