//! The steady-state solve (Newton), the FIRE relaxation and damped time stepping with the true
//! masses reach the same static equilibrium of a loaded cantilever.

use fibermech::bridge::convert::particle_model::build_chain_model;
use fibermech::bridge::study::parse_case;
use fibermech::math::vector::sub;
use fibermech::particle::relax::RelaxOptions;
use fibermech::particle::state::Constraint;
use std::path::Path;

const CASE: &str = r#"
name = "cantilever_dynamics"
representation = "particle"
[[material]]
name = "glass"
youngs_modulus = 70e9
shear_modulus = 28e9
density = 2500.0
[geometry]
kind = "straight_fiber"
length = 1.0e-3
radius = 2.0e-5
segments = 10
material = "glass"
direction = [1.0, 0.0, 0.0]
[test]
kind = "cantilever"
tip_force = 1.6e-2
steps = 1
[particle]
sphere_diameter = 1.0e-4
"#;

#[test]
fn newton_fire_and_damped_dynamics_agree() {
    let case = parse_case(CASE, Path::new("case.toml")).unwrap();
    let fibers = case.fibers().clone();
    let model = build_chain_model(&case.material, &case.particle, &fibers, false).unwrap();
    let mut base = model.system;
    let last = base.particles.len() - 1;
    let x0 = base.particles.position[last];
    base.constrain(&[0], Constraint::frozen());
    // P L² / EI ≈ 1.8: a moderately large deflection.
    base.external_forces = vec![(last, [0.0, 1.6e-2, 0.0])];
    let opts = RelaxOptions {
        tolerance: 1e-9,
        force_scale: 1.6e-2,
        length_scale: 1.0e-4,
        max_steps: 1_000_000,
    };
    let l: f64 = 1.0e-3;
    let tip = |s: &fibermech::particle::system::ParticleSystem| sub(s.particles.position[last], x0);

    let mut newton = base.clone();
    let report = newton.solve_static(&opts).unwrap();
    assert!(report.steps < 30, "Newton took {} iterations", report.steps);
    let mut fire = base.clone();
    fire.relax(&opts).unwrap();

    // Damped dynamics with the true masses: viscous damping near critical for the first mode.
    let mut dynamic = base.clone();
    let (e, rho, r): (f64, f64, f64) = (70e9, 2500.0, 2.0e-5);
    let (area, second) = (
        std::f64::consts::PI * r * r,
        std::f64::consts::PI * r.powi(4) / 4.0,
    );
    let omega1 = 1.875f64.powi(2) * (e * second / (rho * area * l.powi(4))).sqrt();
    dynamic.damping = 2.0 * omega1;
    dynamic.dt = 0.5 * dynamic.stable_timestep();
    dynamic.setup();
    let period = 2.0 * std::f64::consts::PI / omega1;
    let steps = (12.0 * period / dynamic.dt) as usize;
    dynamic.run(steps);

    let (tn, tf, td) = (tip(&newton), tip(&fire), tip(&dynamic));
    eprintln!("tip: Newton {tn:?}, FIRE {tf:?}, dynamics {td:?} ({steps} steps)");
    assert!(tn[1] > 0.2 * l, "a large deflection: {tn:?}");
    for k in 0..2 {
        assert!(
            (tn[k] - tf[k]).abs() < 1e-6 * l,
            "Newton vs FIRE: {tn:?} {tf:?}"
        );
        assert!(
            (tn[k] - td[k]).abs() < 1e-4 * l,
            "Newton vs dynamics: {tn:?} {td:?}"
        );
    }
}
