//! Load transfer across fiber breaks by friction only, in a laterally compacted yarn
//! (`[test] lateral_load`): a pull-out pair against the full-slip formula F = μ_k q l, and a
//! stretch-broken yarn that carries ≈ nothing without friction and more with μ and q.

mod common;

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::parse_case;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use fibermech::line::solver::AxisPull;
use std::path::PathBuf;

/// The pull-out pair of `validation/yarn_pullout_friction_im7.toml` with μ_s = μ_k = `mu` and
/// lateral load `q` (N/m).
fn pullout(mu: f64, q: f64) -> StudyOutput {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join("yarn_pullout_friction_im7.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("mu_static = 0.3", &format!("mu_static = {mu}"))
        .replace("mu_kinetic = 0.3", &format!("mu_kinetic = {mu}"))
        .replace("lateral_load = 10.0", &format!("lateral_load = {q}"));
    let case = parse_case(&text, &path).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

#[test]
fn pullout_force_is_kinetic_friction_of_the_pressed_overlap() {
    // Overlap of the pair (L = 2 mm, gaps g = 3 r at both ends) less the grip displacement u.
    let (length, gap, u) = (2e-3, 3.0 * 2.6e-6, 0.01 * 2e-3);
    let overlap = length - 2.0 * gap - u;
    for (mu, q) in [(0.3, 10.0), (0.15, 10.0), (0.3, 5.0)] {
        let force = pullout(mu, q).get("yarn_force_n").unwrap();
        let expected = mu * q * overlap;
        let error = (force / expected - 1.0).abs();
        println!(
            "mu {mu} q {q}: F = {force:.6e} N, mu q l = {expected:.6e} N, rel. error {error:.2e}"
        );
        assert!(error < 2e-3, "mu {mu} q {q}: {force} vs {expected}");
    }
    // Without friction almost nothing crosses the break: the contact is lateral; what is left
    // (≈ −2e-6 N, pushing the grips apart) is the work of the lateral load on the fiber ends
    // that lose their partner and bend toward the axis as the overlap shortens.
    let frictionless = pullout(0.0, 10.0).get("yarn_force_n").unwrap();
    println!("mu 0: F = {frictionless:.3e} N");
    assert!(
        frictionless.abs() < 1e-3 * 0.3 * 10.0 * overlap,
        "{frictionless}"
    );
}

/// A twisted 7-fiber IM7 yarn (0.1 mm, 20 rad/mm) with `breaks` breaks per fiber (fixed count),
/// friction μ and lateral load q, stretched by 0.1 %.
fn broken_yarn(breaks: f64, mu: f64, q: f64) -> StudyOutput {
    let text = format!(
        "name = \"b\"\nrepresentation = \"line\"\n[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\n\
         [geometry]\nkind = \"yarn\"\nlength = 1e-4\nfibers = 7\nradius = 2.6e-6\nmaterial = \"IM7\"\npacking_fraction = 0.75\ntwist = 20000.0\nsegment_length = 4e-6\n\
         breaks_per_fiber = {breaks}\nbreak_count = \"fixed\"\nseed = 3\n\
         [contact]\nmu_static = {mu}\nmu_kinetic = {mu}\n[test]\nkind = \"yarn_tension\"\nstrain = 0.001\nsteps = 1\nlateral_load = {q}\n"
    );
    let path = PathBuf::from("broken.toml");
    let case = parse_case(&text, &path).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

#[test]
fn broken_yarn_carries_load_only_through_friction() {
    let force = |breaks, mu, q| broken_yarn(breaks, mu, q).get("yarn_force_n").unwrap();
    let continuous = force(0.0, 0.3, 3.0);
    let frictionless = force(1.0, 0.0, 3.0);
    let low = force(1.0, 0.15, 3.0);
    let high = force(1.0, 0.3, 3.0);
    let pressed = force(1.0, 0.3, 6.0);
    println!("continuous {continuous:.4e} N; broken: mu 0 {frictionless:.3e}, mu 0.15 {low:.3e}, mu 0.3 {high:.3e}, mu 0.3 at 2q {pressed:.3e} N");
    assert!(
        frictionless.abs() < 1e-3 * continuous,
        "{frictionless} vs {continuous}"
    );
    assert!(low > 10.0 * frictionless.abs(), "{low} vs {frictionless}");
    assert!(high > 1.5 * low, "{high} vs {low}");
    assert!(pressed > 1.5 * high, "{pressed} vs {high}");
}

#[test]
fn axis_pull_force_and_tangent_are_derivatives_of_its_potential() {
    // Outside the core (ρ = 2.3 µm, a = 1.3 µm), inside it, ramped and held.
    for (x, y, ramped) in [
        (1.9e-6, -1.3e-6, true),
        (0.4e-6, 0.7e-6, false),
        (-3e-6, 2e-7, true),
    ] {
        let pull = AxisPull {
            dofs: [1, 3],
            axis: [1e-7, -2e-7],
            force: 4e-5,
            core: 1.3e-6,
            rest_distance: 2e-6,
            ramped,
        };
        let lambda = 0.7;
        let mut q = vec![0.0, x, 0.0, y];
        let (_, gradient, hessian) = pull.terms(&q, lambda);
        let h = 1e-12;
        for a in 0..2 {
            let d = pull.dofs[a];
            q[d] += h;
            let (ep, gp, _) = pull.terms(&q, lambda);
            q[d] -= 2.0 * h;
            let (em, gm, _) = pull.terms(&q, lambda);
            q[d] += h;
            let g_fd = (ep - em) / (2.0 * h);
            assert!(
                (g_fd - gradient[a]).abs() <= 1e-6 * 4e-5,
                "{g_fd} vs {}",
                gradient[a]
            );
            for b in 0..2 {
                let k_fd = (gp[b] - gm[b]) / (2.0 * h);
                let scale = 4e-5 / 1.3e-6;
                assert!(
                    (k_fd - hessian[b][a]).abs() <= 1e-6 * scale,
                    "{k_fd} vs {}",
                    hessian[b][a]
                );
            }
        }
        // Magnitude f (times λ if ramped) outside the core, toward the axis.
        let rho = [x - 1e-7, y + 2e-7];
        let r = rho[0].hypot(rho[1]);
        let f = if ramped { lambda } else { 1.0 } * 4e-5;
        let expected = f * r.min(1.3e-6) / 1.3e-6;
        assert!((gradient[0].hypot(gradient[1]) - expected).abs() < 1e-12 * f);
        assert!(gradient[0] * rho[0] + gradient[1] * rho[1] > 0.0);
    }
}

#[test]
fn a_second_stage_starts_from_the_converged_state() {
    use fibermech::line::solver::{Loading, NewtonSettings, Solver};
    use fibermech::material::{CircularSection, Material};
    let (l, n) = (1e-3, 10);
    let material = Material::elastic("test", 276e9, 16e9, 1780.0);
    let section = CircularSection { radius: 2.6e-6 };
    let (model, state) = common::straight_fiber(&material, section, n, l);
    let end = model.node_dof[n];
    let mut fixed = vec![0, 1, 2, end + 1, end + 2, model.twist_dof[0]];
    let stage = |delta: f64, fixed: &Vec<usize>| Loading {
        fixed: fixed.clone(),
        prescribed: vec![(end, delta)],
        ..Loading::default()
    };
    let settings = NewtonSettings {
        force_tolerance: 1e-10,
        energy_tolerance: 1e-20,
        max_iterations: 30,
        max_step_cuts: 4,
    };
    let mut solver = Solver::new(model, state, stage(1e-6, &fixed), settings);
    solver.solve_to(1.0).unwrap();
    solver.start_stage(stage(2e-6, &fixed)).unwrap();
    assert_eq!(solver.lambda, 0.0);
    solver.solve_to(1.0).unwrap();
    // The second stage moves the end by its own Δ from where the first left it: 3 µm in all.
    let x = solver.state.q[end];
    assert!((x - (l + 3e-6)).abs() < 1e-15, "{x}");
    let ea = material.youngs_modulus * section.area();
    let reaction = solver.internal_forces().gradient[end];
    assert!(
        (reaction / (ea * 3e-6 / l) - 1.0).abs() < 1e-9,
        "{reaction}"
    );
    // A stage that constrains other DOFs is refused (the tangent pattern is built for them).
    fixed.pop();
    assert!(solver.start_stage(stage(1e-6, &fixed)).is_err());
}
