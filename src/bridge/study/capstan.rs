//! `[test] kind = "capstan"`: a fiber over a fixed rigid cylinder, sliding under a pull,
//! against the belt (Euler–Eytelwein) law T_out / T_in = e^{μ θ}. Line representation, with
//! friction from `[contact]`.

use super::record::{Phase, Recorder};
use super::line_steps::{
    contact_settings, first_fiber, newton_settings, node_dofs, node_force, require_line,
    solver_error,
};
use super::{check_steps, require_contact, Study, TestKeys};
use crate::bridge::case::{check_memory, non_negative, positive, Case, CaseError};
use crate::bridge::memory::{geometry_bytes, line_bytes};
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::{Fiber, FiberSet};
use crate::bridge::output::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::line::contact::interaction::Contact;
use crate::line::contact::segment_obstacle::Obstacle;
use crate::line::solver::{Loading, Solver};
use crate::math::vector::norm;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

/// `[test] kind = "capstan"`: the fiber (radius and material of the first `[geometry]` fiber)
/// is built by the study: a straight input lead, an arc (a helix of `pitch` for θ > π) on the
/// cylinder of `cylinder_radius` about the z axis, a straight output lead. Friction from `[contact]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capstan {
    /// R (m), radius of the rigid cylinder (axis z through the origin).
    pub cylinder_radius: f64,
    /// θ (rad), wrap angle of the fiber on the cylinder, 0 < θ ≤ 4π.
    pub wrap_angle: f64,
    /// Rise along the cylinder axis per turn (m); needed (> 2.5 fiber radii) when θ > π so the
    /// fiber does not overlap itself; default 0.
    #[serde(default)]
    pub pitch: f64,
    /// Length of each straight lead (m).
    pub lead_length: f64,
    /// Segments of each lead.
    pub lead_segments: usize,
    /// Segments of the wrapped arc.
    pub arc_segments: usize,
    /// k_s (N/m), spring holding the input end along its lead: T_in = k_s u_in.
    pub input_stiffness: f64,
    /// Displacement (m) of the output end along its lead, ramped over the steps.
    pub pull: f64,
    pub steps: usize,
}

impl TestKeys for Capstan {
    const KIND: &'static str = "capstan";
    const TABLES: &'static [&'static str] = &["line", "contact"];
    const LOAD: &'static str = "test.pull";
}

impl Study for Capstan {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_keys(path, self)?;
        require_contact(case, path)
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
        run_capstan(case, self, fibers, recorder)
    }
}

/// The capstan keys: finite, in range, and a pitch that keeps the turns apart.
fn check_keys(path: &Path, c: &Capstan) -> Result<(), CaseError> {
    positive(path, "test.cylinder_radius", c.cylinder_radius)?;
    positive(path, "test.wrap_angle", c.wrap_angle)?;
    positive(path, "test.lead_length", c.lead_length)?;
    positive(path, "test.input_stiffness", c.input_stiffness)?;
    positive(path, "test.pull", c.pull)?;
    if c.wrap_angle > 4.0 * std::f64::consts::PI {
        return Err(CaseError::new(
            path,
            "test.wrap_angle",
            format!("must be at most 4 pi rad, got {}", c.wrap_angle),
        ));
    }
    non_negative(path, "test.pitch", c.pitch, " (m per turn)")?;
    for (key, n) in [
        ("test.lead_segments", c.lead_segments),
        ("test.arc_segments", c.arc_segments),
    ] {
        if n == 0 {
            return Err(CaseError::new(path, key, "must be at least 1".into()));
        }
    }
    let segments = 2.0 * c.lead_segments as f64 + c.arc_segments as f64;
    let key = if c.arc_segments >= c.lead_segments {
        "test.arc_segments"
    } else {
        "test.lead_segments"
    };
    check_memory(
        path,
        key,
        geometry_bytes(segments + 1.0) + line_bytes(segments),
        &format!("{segments:.2e} segments as beams"),
    )
}

/// Largest relative difference between the input end's motion over the last load step and its
/// full-slip value before the study refuses the state as not sliding.
const FULL_SLIP_TOLERANCE: f64 = 0.1;

/// An error unless the fiber slides over the whole wrap at the last step (the tension ratio means
/// the belt law only then). In full slip the pulled end's increment δ splits into the input end's
/// motion δu and the stretch of the fiber, whose tension follows T(φ) = T_in e^{μφ} along the
/// wrap: δ = δu (1 + k_s C), C = (L_lead (1 + e^{μθ}) + a (e^{μθ} − 1)/μ) / (E A). So the input
/// end must move by δ/(1 + k_s C) over the last step, measured as δT_in / k_s; a fiber still
/// sticking moves it less, one still settling onto the cylinder (a pull too small against the
/// bending of the wrap) more.
fn check_full_slip(
    t: &Capstan,
    history: &History,
    a: f64,
    mu: f64,
    axial_stiffness: f64,
) -> Result<(), StudyError> {
    let growth = (mu * t.wrap_angle).exp();
    let wrap = if mu > 0.0 {
        a * (growth - 1.0) / mu
    } else {
        a * t.wrap_angle
    };
    let compliance = (t.lead_length * (1.0 + growth) + wrap) / axial_stiffness;
    let full_slip = 1.0 / (1.0 + t.input_stiffness * compliance);
    let tension = history.column("tension_in_n").expect("capstan history");
    let n = tension.len();
    let moved = (tension[n - 1] - tension[n - 2]) / t.input_stiffness;
    let fraction = moved / (t.pull / t.steps as f64);
    if (fraction / full_slip - 1.0).abs() > FULL_SLIP_TOLERANCE {
        return Err(StudyError::Input(format!(
            "the fiber did not slide in full slip over the wrap: over the last step the input end \
             moved {fraction:.3} of the pull increment, full slip moves {full_slip:.3}; the tension \
             ratio is meaningful only in full slip: increase test.pull (or test.steps)"
        )));
    }
    Ok(())
}

/// The capstan centerline on a cylinder of axis z through the origin, wrap radius `a`
/// (cylinder + fiber radius + the regularisation gap, so the fiber starts exactly unloaded),
/// rise `b` = pitch / 2π per radian: P(φ) = (a cos φ, a sin φ, b (φ − φ₀)) for φ from
/// φ₀ = −π/2 to φ₀ + θ, with straight leads of length `lead` along the end tangents.
/// Returns the points and the unit tangents at the two arc ends.
fn capstan_centerline(t: &Capstan, a: f64) -> (Vec<[f64; 3]>, [f64; 3], [f64; 3]) {
    let b = t.pitch / (2.0 * PI);
    let phi0 = -0.5 * PI;
    let point = |phi: f64| [a * phi.cos(), a * phi.sin(), b * (phi - phi0)];
    let tangent = |phi: f64| {
        let v = [-a * phi.sin(), a * phi.cos(), b];
        let l = norm(v);
        v.map(|c| c / l)
    };
    let (t0, t1) = (tangent(phi0), tangent(phi0 + t.wrap_angle));
    let (p0, p1) = (point(phi0), point(phi0 + t.wrap_angle));
    let n = t.lead_segments as f64;
    let mut points = Vec::new();
    for k in 0..t.lead_segments {
        let s = t.lead_length * (1.0 - k as f64 / n);
        points.push([0, 1, 2].map(|i| p0[i] - s * t0[i]));
    }
    for k in 0..=t.arc_segments {
        points.push(point(
            phi0 + t.wrap_angle * k as f64 / t.arc_segments as f64,
        ));
    }
    for k in 1..=t.lead_segments {
        let s = t.lead_length * k as f64 / n;
        points.push([0, 1, 2].map(|i| p1[i] + s * t1[i]));
    }
    (points, t0, t1)
}

/// The capstan: a fiber over a fixed rigid cylinder. The input end is held along its lead by a
/// spring k_s (its other two coordinates fixed), the output end is moved by `pull` along its lead
/// tangent. Once the whole wrap slides, the tension rises along the contact as dT/ds = μ_k p with
/// p = T/a, so T_out / T_in = e^{μ_k θ} (θ the wrap angle; on a helix of rise b per radian the
/// exact belt value is e^{μ θ a/√(a² + b²)}). T_in and T_out are the magnitudes of the reaction
/// forces at the two end nodes (the spring force at the input), measured at the last step.
fn run_capstan(
    case: &Case,
    t: &Capstan,
    fibers: &FiberSet,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let settings = contact_settings(case)?;
    if !case.obstacle.is_empty() {
        return Err(StudyError::Input(
            "the capstan test builds its cylinder from test.cylinder_radius: remove the \
             [[obstacle]] tables"
                .into(),
        ));
    }
    let template = first_fiber(case, fibers)?;
    let r = template.radius;
    if t.wrap_angle > PI && t.pitch < 2.5 * r {
        return Err(StudyError::Input(format!(
            "test.pitch: a wrap angle above pi needs a pitch of at least 2.5 fiber radii \
             ({:.3e} m) so the turns and leads do not overlap, got {:.3e} m",
            2.5 * r,
            t.pitch
        )));
    }
    let a = t.cylinder_radius + r + settings.regularisation_gap;
    let (points, _, t_out) = capstan_centerline(t, a);
    let set = FiberSet {
        fibers: vec![Fiber {
            points,
            radius: r,
            material: template.material.clone(),
            twist: 0.0,
        }],
    };
    let (model, state) = beam_model(&case.material, &set)?;
    let last = model.fibers[0].nodes.end - 1;
    let [ix, iy, iz] = node_dofs(&model, 0);
    let out_dofs = node_dofs(&model, last);
    let loading = Loading {
        fixed: vec![iy, iz, model.twist_dof[0]],
        prescribed: (0..3).map(|i| (out_dofs[i], t.pull * t_out[i])).collect(),
        forces: vec![],
        springs: vec![(ix, t.input_stiffness)],
        ..Loading::default()
    };
    let cylinder = Obstacle::Cylinder {
        point: [0.0, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
        radius: t.cylinder_radius,
        length: None,
    };
    let mu = settings.mu_kinetic;
    let contact = Contact::new(&model, &state, settings, vec![(cylinder, [0.0; 3])]);
    let x0 = state.q[ix];
    let (section, youngs_modulus) = (
        model.fibers[0].section,
        model.fibers[0].material.youngs_modulus,
    );
    let mut out = StudyOutput::default();
    out.count("segments", model.segments.len());
    out.set("radius_m", model.fibers[0].section.radius);
    let mut solver =
        Solver::new(model, state, loading, newton_settings(case)).with_contact(contact);
    let mut columns = HISTORY_COLUMNS.to_vec();
    columns.extend(["tension_in_n", "tension_out_n", "tension_ratio"]);
    let mut history = History::new(&columns);
    // Support forces on the end nodes: at the input the spring k_s u_in along x and the y, z
    // reactions; at the output the reactions of the prescribed node.
    let k_s = t.input_stiffness;
    let tensions = |s: &Solver| {
        let g = s.internal_forces().gradient;
        let input = [k_s * (s.state.q[ix] - x0), g[iy], g[iz]];
        (norm(input), norm(node_force(&g, &s.model, last)))
    };
    history.push(vec![0.0; columns.len()]);
    let (mut t_in, mut t_out_n) = (0.0, 0.0);
    recorder.line(&solver)?;
    for k in 1..=t.steps {
        let report = solver
            .solve_to(k as f64 / t.steps as f64)
            .map_err(solver_error)?;
        (t_in, t_out_n) = tensions(&solver);
        let ratio = if t_in > 0.0 { t_out_n / t_in } else { 0.0 };
        if !(t_in.is_finite() && t_out_n.is_finite()) {
            return Err(StudyError::Solver(format!(
                "non-finite tension at step {k}"
            )));
        }
        history.push(vec![
            k as f64,
            report.lambda,
            report.lambda * t.pull,
            0.0,
            t_out_n,
            0.0,
            report.energy,
            report.iterations as f64,
            t_in,
            t_out_n,
            ratio,
        ]);
        recorder.line(&solver)?;
        recorder.progress(Phase::LoadStep, k, t.steps);
    }
    let u_in = solver.state.q[ix] - x0;
    if !(t_in > 0.0 && u_in > 0.0) {
        return Err(StudyError::Solver(format!(
            "the fiber did not slide (input end moved {u_in:.3e} m, T_in = {t_in:.3e} N): \
             increase test.pull"
        )));
    }
    check_full_slip(t, &history, a, mu, youngs_modulus * section.area())?;
    let ei = youngs_modulus * section.second_moment();
    out.set("tension_in_n", t_in);
    out.set("tension_out_n", t_out_n);
    out.set("tension_ratio", t_out_n / t_in);
    out.set("expected_ratio", (mu * t.wrap_angle).exp());
    out.set("wrap_angle_rad", t.wrap_angle);
    out.set("mu", mu);
    out.set("cylinder_radius_m", t.cylinder_radius);
    out.set("input_displacement_m", u_in);
    // EI / (a² T_in): the size of the bending correction relative to the belt tension.
    out.set("bending_parameter", ei / (a * a * t_in));
    out.count("newton_iterations", solver.iterations);
    out.history = history;
    Ok(out)
}
