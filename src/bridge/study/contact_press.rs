//! `[test] kind = "contact_press"`: two straight fibers crossing at an angle, pressed
//! together; the total normal force against the integral of the penalty law over their overlap.
//! Line representation, penalty law from `[contact]`.

use super::record::{Phase, Recorder};
use super::line_steps::{
    contact_settings, first_fiber, newton_settings, node_dofs, require_line, solver_error,
    to_fiber_axes,
};
use super::{check_steps, require_contact, Study, TestKeys};
use crate::bridge::case::{non_negative, positive, Case, CaseError};
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::{Fiber, FiberSet};
use crate::bridge::output::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::line::contact::segment_segment::{blend_half_width, PenaltyLaw};
use crate::math::quadrature::gauss_legendre;
use crate::line::contact::interaction::Contact;
use crate::line::solver::{Loading, Solver};
use serde::Deserialize;
use std::path::Path;

/// `[test] kind = "contact_press"`: fiber A is the first `[geometry]` fiber (straight), fiber B
/// a copy turned by `crossing_angle` about the normal through A's midpoint, placed at axis
/// distance 2r + `initial_gap` above it. Both fibers' nodes are held (B's moved down by
/// `approach`), so the penetration is known exactly.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPress {
    /// Angle between the fibers (rad), 0 (parallel) … π/2 (crossed).
    pub crossing_angle: f64,
    /// Total approach of fiber B toward A (m), > 0.
    pub approach: f64,
    /// Initial surface gap (m), ≥ 0; default 0.
    #[serde(default)]
    pub initial_gap: f64,
    pub steps: usize,
}

impl TestKeys for ContactPress {
    const KIND: &'static str = "contact_press";
    const TABLES: &'static [&'static str] = &["line", "contact"];
    const LOAD: &'static str = "test.approach";
}

impl Study for ContactPress {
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
        run_contact_press(case, self, fibers, recorder)
    }
}

/// The contact-press keys: angle in [0, π/2], approach > 0, gap ≥ 0.
fn check_keys(path: &Path, c: &ContactPress) -> Result<(), CaseError> {
    if !(c.crossing_angle.is_finite()
        && (0.0..=std::f64::consts::FRAC_PI_2).contains(&c.crossing_angle))
    {
        return Err(CaseError::new(
            path,
            "test.crossing_angle",
            format!(
                "must lie in [0, pi/2] rad (0 parallel, pi/2 crossed), got {}",
                c.crossing_angle
            ),
        ));
    }
    positive(path, "test.approach", c.approach)?;
    non_negative(path, "test.initial_gap", c.initial_gap, " (m)")?;
    Ok(())
}

/// Total normal force (N) between two straight infinite fibers of radius r whose axes cross at
/// `angle` (> 0) at the axis distance `d`: with ρ(u) = √(d² + u² sin²α) the distance from the
/// point u (along fiber A, from the crossing) to the axis of B and g = ρ − 2r,
/// F = ∫ p(g(u)) d/ρ(u) du over g < ḡ (= −∂/∂d of the contact energy ∫ ψ(g) du).
/// Gauss–Legendre on the two branches of the law (g < 0 and 0 ≤ g < ḡ), where the
/// integrand is smooth, so the rule is exact to round-off.
pub fn crossing_normal_force(law: &PenaltyLaw, radius: f64, d: f64, angle: f64) -> f64 {
    let sum = 2.0 * radius;
    let s = angle.sin();
    let reach = |g: f64| ((sum + g).powi(2) - d * d).max(0.0).sqrt() / s;
    let (u0, u1) = (reach(0.0), reach(law.regularisation_gap));
    let rule = gauss_legendre(24);
    let piece = |lo: f64, hi: f64| {
        rule.iter()
            .map(|&(x, w)| {
                let u = lo + (hi - lo) * x;
                let rho = (d * d + u * u * s * s).sqrt();
                w * (hi - lo) * law.traction(rho - sum).0 * d / rho
            })
            .sum::<f64>()
    };
    2.0 * (piece(0.0, u0) + piece(u0, u1))
}

/// Total normal force (N) between two parallel fibers of length L at uniform gap g, lying one
/// over the other with aligned ends: p(g) L (1 − 0.3125 δ/L), the 0.3125 δ being the integral of
/// the smooth contact ramps (half-width δ = r) at the free ends (notes/contact.md).
pub fn parallel_normal_force(law: &PenaltyLaw, radius: f64, length: f64, gap: f64) -> f64 {
    let delta = blend_half_width(2.0 * radius);
    law.traction(gap).0 * (length - 0.3125 * delta)
}

/// Fiber B of the press: fiber A turned by `angle` about the z axis through A's midpoint,
/// raised by `height`.
fn crossing_fiber(a: &Fiber, angle: f64, height: f64) -> Fiber {
    let n = a.points.len();
    let first = a.points[0];
    let last = a.points[n - 1];
    let mid = [0, 1, 2].map(|i| 0.5 * (first[i] + last[i]));
    let (c, s) = (angle.cos(), angle.sin());
    let points = a
        .points
        .iter()
        .map(|p| {
            let (x, y) = (p[0] - mid[0], p[1] - mid[1]);
            [
                mid[0] + c * x - s * y,
                mid[1] + s * x + c * y,
                p[2] + height,
            ]
        })
        .collect();
    Fiber {
        points,
        ..a.clone()
    }
}

/// Two straight fibers pressed together: A (the geometry's first fiber, in its own axes: along
/// x) and B, turned by the crossing angle and placed at axis distance 2r + initial_gap above A.
/// Every node of both fibers is held (B's moved down by λ · approach; only the twists are free):
/// at an oblique crossing the contact also exerts an in-plane torque that would turn slender
/// fibers toward 90° (a snap-through near 2° for fibers held only at their ends), so holding the
/// nodes makes the penetration exactly approach − initial_gap at every angle. The normal force
/// is the sum of the z reactions on A. The analytic value is the crossing integral (infinite lines,
/// exact while the contact zone stays clear of the fiber ends) for an angle > 0, the parallel
/// line load less the end ramps for angle 0.
fn run_contact_press(
    case: &Case,
    t: &ContactPress,
    fibers: &FiberSet,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let settings = contact_settings(case)?;
    let fiber_a = to_fiber_axes(first_fiber(case, fibers)?);
    let r = fiber_a.radius;
    let d0 = 2.0 * r + t.initial_gap;
    let fiber_b = crossing_fiber(&fiber_a, t.crossing_angle, d0);
    let length = fiber_a.length();
    let set = FiberSet {
        fibers: vec![fiber_a, fiber_b],
    };
    let (model, state) = beam_model(&case.material, &set)?;
    let mut loading = Loading::default();
    for f in 0..2 {
        let nodes = model.fibers[f].nodes.clone();
        for n in nodes {
            let [x, y, z] = node_dofs(&model, n);
            loading.fixed.extend([x, y]);
            if f == 0 {
                loading.fixed.push(z);
            } else {
                loading.prescribed.push((z, -t.approach));
            }
        }
        loading
            .fixed
            .push(model.twist_dof[model.fibers[f].segments.start]);
    }
    let law = settings.law();
    let a_nodes = model.fibers[0].nodes.clone();
    let contact = Contact::new(&model, &state, settings, vec![]);
    let mut out = StudyOutput::default();
    out.count("segments", model.segments.len());
    out.set("radius_m", model.fibers[0].section.radius);
    let mut solver =
        Solver::new(model, state, loading, newton_settings(case)).with_contact(contact);
    let normal_force = |s: &Solver| {
        let g = s.internal_forces().gradient;
        a_nodes
            .clone()
            .map(|n| g[s.model.node_dof[n] + 2])
            .sum::<f64>()
    };
    let mut history = History::new(&HISTORY_COLUMNS);
    history.push(vec![0.0; HISTORY_COLUMNS.len()]);
    let mut force = 0.0;
    recorder.line(&solver)?;
    for k in 1..=t.steps {
        let report = solver
            .solve_to(k as f64 / t.steps as f64)
            .map_err(solver_error)?;
        force = normal_force(&solver);
        if !force.is_finite() {
            return Err(StudyError::Solver(format!(
                "non-finite normal force at step {k}"
            )));
        }
        history.push(vec![
            k as f64,
            report.lambda,
            report.lambda * t.approach,
            0.0,
            force,
            0.0,
            report.energy,
            report.iterations as f64,
        ]);
        recorder.line(&solver)?;
        recorder.progress(Phase::LoadStep, k, t.steps);
    }
    let d = d0 - t.approach;
    let analytic = if t.crossing_angle > 0.0 {
        crossing_normal_force(&law, r, d, t.crossing_angle)
    } else {
        parallel_normal_force(&law, r, length, d - 2.0 * r)
    };
    out.set("normal_force_n", force);
    out.set("analytic_normal_force_n", analytic);
    out.set(
        "relative_error",
        if analytic > 0.0 {
            (force - analytic).abs() / analytic
        } else {
            force.abs()
        },
    );
    out.set("penetration_m", 2.0 * r - d);
    out.set("approach_m", t.approach);
    out.set("crossing_angle_rad", t.crossing_angle);
    out.set("length_m", length);
    out.count("newton_iterations", solver.iterations);
    out.history = history;
    Ok(out)
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::line::contact::broad_phase::{axis_distance, candidate_pairs, ContactSegment};
    use std::f64::consts::PI;

    /// The broad phase finds the same crossing pair of micrometre fibers as of metre fibers
    /// (parry's segment query has absolute tolerances; axis_distance works in scaled coordinates).
    #[test]
    fn broad_phase_is_scale_invariant() {
        for scale in [1.0, 1e-5, 1e-7] {
            let (r, h) = (0.26 * scale, 0.5 * scale);
            let d = 2.0 * r - 0.013 * scale;
            let x = vec![
                [-h, 0.3 * h, 0.0],
                [h, 0.3 * h, 0.0],
                [0.1 * h, -h, d],
                [0.1 * h, h, d],
            ];
            let segment = |n: usize, fiber: usize| ContactSegment {
                nodes: [n, n + 1],
                radius: r,
                fiber,
                index: 0,
                piece: 0,
            };
            let segs = [segment(0, 0), segment(2, 1)];
            assert!((axis_distance(&x, &segs[0], &segs[1]) / d - 1.0).abs() < 1e-12);
            assert_eq!(candidate_pairs(&x, &segs, 1e-6 * scale, 1), vec![(0, 1)]);
        }
    }

    /// The piecewise Gauss rule of the crossing integral at 90° against a fine trapezoid rule.
    #[test]
    fn crossing_integral_converges() {
        let law = PenaltyLaw {
            stiffness: 1e9,
            regularisation_gap: 1e-7,
        };
        let r = 2.6e-6;
        let d = 2.0 * r - 1.3e-7;
        let f = crossing_normal_force(&law, r, d, 0.5 * PI);
        // Reference: composite trapezoid on a fine grid over the active zone.
        let reach = ((2.0 * r + 1e-7f64).powi(2) - d * d).sqrt();
        let n = 200_000;
        let mut sum = 0.0;
        for k in 0..=n {
            let u = -reach + 2.0 * reach * k as f64 / n as f64;
            let rho = (d * d + u * u).sqrt();
            let w = if k == 0 || k == n { 0.5 } else { 1.0 };
            sum += w * law.traction(rho - 2.0 * r).0 * d / rho;
        }
        let reference = sum * 2.0 * reach / n as f64;
        assert!((f / reference - 1.0).abs() < 1e-8, "{f} vs {reference}");
    }
}
