//! The contact studies of the line representation, each against a closed-form value:
//! - **capstan**: a fiber over a fixed rigid cylinder, sliding under a pull; the belt (Euler–
//!   Eytelwein) law T_out / T_in = e^{μ θ};
//! - **contact_press**: two straight fibers crossing at an angle, pressed together; the total
//!   normal force against the integral of the penalty law over their overlap.

use super::geometry::{Fiber, FiberSet};
use super::line_tests::{solver_error, to_fiber_axes};
use super::report::HISTORY_COLUMNS;
use super::report::{History, StudyError, StudyOutput};
use super::to_line::beam_model;
use crate::case::{CapstanTest, Case, ContactPressTest};
use crate::line::contact::interaction::Contact;
use crate::line::contact::segment_obstacle::Obstacle;
use crate::line::contact::segment_segment::{blend_half_width, ContactSettings, PenaltyLaw};
use crate::line::model::BeamModel;
use crate::line::solver::{Loading, NewtonSettings, Solver};
use crate::math::quadrature::gauss_legendre;
use crate::math::vector::norm;
use std::f64::consts::PI;

fn newton_settings(case: &Case) -> NewtonSettings {
    NewtonSettings {
        force_tolerance: case.line.force_tolerance,
        energy_tolerance: case.line.energy_tolerance,
        max_iterations: case.line.max_iterations,
        max_step_cuts: case.line.max_step_cuts,
    }
}

fn contact_settings(case: &Case) -> Result<ContactSettings, StudyError> {
    case.contact.ok_or_else(|| {
        StudyError::Input(format!(
            "the {} test needs a [contact] table",
            case.test.name()
        ))
    })
}

/// The first fiber of the geometry: its radius and material are the test fiber's.
fn first_fiber<'a>(case: &Case, fibers: &'a FiberSet) -> Result<&'a Fiber, StudyError> {
    fibers.fibers.first().ok_or_else(|| {
        StudyError::Input(format!(
            "the {} test needs a fiber in [geometry]",
            case.test.name()
        ))
    })
}

fn node_dofs(model: &BeamModel, n: usize) -> [usize; 3] {
    let d = model.node_dof[n];
    [d, d + 1, d + 2]
}

/// Net generalised force (reaction, N) on node `n`: ∇E at its three position DOFs.
fn node_force(gradient: &[f64], model: &BeamModel, n: usize) -> [f64; 3] {
    node_dofs(model, n).map(|d| gradient[d])
}

fn output_header(case: &Case, model: &BeamModel, out: &mut StudyOutput) {
    out.summary.insert("case".into(), case.name.clone().into());
    out.summary.insert("representation".into(), "line".into());
    out.summary.insert("test".into(), case.test.name().into());
    out.set("segments", model.segments.len() as f64);
    out.set("radius_m", model.fibers[0].section.radius);
}

/// The capstan centerline on a cylinder of axis z through the origin, wrap radius `a`
/// (cylinder + fiber radius + the regularisation gap, so the fiber starts exactly unloaded),
/// rise `b` = pitch / 2π per radian: P(φ) = (a cos φ, a sin φ, b (φ − φ₀)) for φ from
/// φ₀ = −π/2 to φ₀ + θ, with straight leads of length `lead` along the end tangents.
/// Returns the points and the unit tangents at the two arc ends.
fn capstan_centerline(t: &CapstanTest, a: f64) -> (Vec<[f64; 3]>, [f64; 3], [f64; 3]) {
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
pub fn run_capstan(
    case: &Case,
    t: &CapstanTest,
    fibers: &FiberSet,
    progress: &dyn Fn(usize, usize),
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
    let (model, state) = beam_model(case, &set)?;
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
    output_header(case, &model, &mut out);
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
        progress(k, t.steps);
    }
    let u_in = solver.state.q[ix] - x0;
    if !(t_in > 0.0 && u_in > 0.0) {
        return Err(StudyError::Solver(format!(
            "the fiber did not slide (input end moved {u_in:.3e} m, T_in = {t_in:.3e} N): \
             increase test.pull"
        )));
    }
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
    out.set("newton_iterations", solver.iterations as f64);
    out.history = history;
    Ok(out)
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
pub fn run_contact_press(
    case: &Case,
    t: &ContactPressTest,
    fibers: &FiberSet,
    progress: &dyn Fn(usize, usize),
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
    let (model, state) = beam_model(case, &set)?;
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
    output_header(case, &model, &mut out);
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
        progress(k, t.steps);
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
    out.set("newton_iterations", solver.iterations as f64);
    out.history = history;
    Ok(out)
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::line::contact::broad_phase::{axis_distance, candidate_pairs, ContactSegment};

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
