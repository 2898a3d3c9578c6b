//! The steady-state solve (Newton), the FIRE relaxation and damped time stepping with the true
//! masses reach the same static equilibrium of a loaded cantilever.

use fibermech::bridge::convert::particle_model::build_chain_model;
use fibermech::bridge::study::parse_case;
use fibermech::math::vector::sub;
use fibermech::particle::relax::RelaxOptions;
use fibermech::particle::state::Constraint;
use fibermech::particle::static_solve::LinearSolver;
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
    // Newton with conjugate gradients (the solver above 30,000 unknowns) on the same problem:
    // the same equilibrium, in about as many Newton iterations.
    let mut newton_cg = base.clone();
    let report_cg = newton_cg
        .solve_static_with(&opts, LinearSolver::ConjugateGradient)
        .unwrap();
    assert!(
        report_cg.steps <= report.steps + 5,
        "Newton with CG took {} iterations, with LU {}",
        report_cg.steps,
        report.steps
    );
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
    let tc = tip(&newton_cg);
    for k in 0..3 {
        assert!((tn[k] - tc[k]).abs() < 1e-9 * l, "LU vs CG: {tn:?} {tc:?}");
    }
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

/// FIRE with the box size as a degree of freedom at a target pressure
/// (`relax::PressureControl`) on a face-centred cubic crystal of Hertz spheres, perturbed and
/// started in a box 2 % too large: it must end at the analytic lattice. With nearest-neighbour
/// distance r = D − δ, every sphere has 12 contacts of force F = k_n δ √(δ R*) (R* = D/4), the
/// volume per sphere is a³/4 with the cube edge a = √2 r, and the virial pressure is
/// P = (1/3V) Σ_pairs F r = (N · 6 F r) / (3 N a³/4) = 2√2 F / r².
#[test]
fn fire_at_a_target_pressure_finds_the_compressed_fcc_lattice() {
    use fibermech::particle::granular::{ContactLaw, Damping, NormalSpring};
    use fibermech::particle::neighbor::{Domain, NeighborList};
    use fibermech::particle::relax::{Fire, PressureControl};
    use fibermech::particle::state::{Bonds, Particles};
    use fibermech::particle::system::{BondLaw, Contacts, ParticleSystem};
    let (d, k_n, target): (f64, f64, f64) = (5e-6, 3e9, 2e6);
    let force = |delta: f64| k_n * delta * (delta * d / 4.0).sqrt();
    let pressure = |delta: f64| 2.0 * 2f64.sqrt() * force(delta) / (d - delta).powi(2);
    // The overlap at the target pressure, by bisection of the monotonic P(δ).
    let (mut lo, mut hi) = (0.0, 0.1 * d);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if pressure(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let delta = 0.5 * (lo + hi);
    let cells = 3;
    let a_start = 1.02 * 2f64.sqrt() * (d - delta);
    let mut particles = Particles::default();
    let mut seed = 12345u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-3 * d
    };
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    for i in 0..cells {
        for j in 0..cells {
            for k in 0..cells {
                for b in basis {
                    let x = [
                        (i as f64 + b[0]) * a_start + jitter(),
                        (j as f64 + b[1]) * a_start + jitter(),
                        (k as f64 + b[2]) * a_start + jitter(),
                    ];
                    particles.push(x, 0.5 * d, 1.0, 1.0, 0);
                }
            }
        }
    }
    let n = particles.len();
    let mut sys = ParticleSystem::new(particles, Bonds::default(), BondLaw::Spring);
    sys.domain = Domain::periodic([0.0; 3], [cells as f64 * a_start; 3]);
    sys.contacts = Some(Contacts {
        law: ContactLaw {
            spring: NormalSpring::Hertz,
            normal_stiffness: k_n,
            tangential_stiffness: 0.0,
            normal_damping: 0.0,
            tangential_damping: 0.0,
            friction: 0.0,
            rolling_friction: 0.0,
            cohesion: 0.0,
            damping: Damping::Velocity,
            limit_damping: false,
        },
        list: NeighborList::new(0.2 * d),
        chain_exclusion: 0,
    });
    sys.compute_forces(false);
    assert_eq!(sys.pressure(), Some(0.0), "the start has no contact");
    // Masses: the Gershgorin row sum 2 · 12 k' of the lattice at the target, and the box mass
    // 2 Σ_c k' (r/L)² over its 6 N contacts.
    let tangent = 1.5 * k_n * (delta * d / 4.0).sqrt();
    let mass = vec![24.0 * tangent; n];
    let box_mass = 2.0 * 6.0 * n as f64 * tangent / (cells * cells) as f64 / 2.0;
    let opts = RelaxOptions {
        tolerance: 1e-10,
        force_scale: target * d * d,
        length_scale: d,
        max_steps: 200_000,
    };
    let control = PressureControl {
        pressure: target,
        tolerance: 1e-10,
        box_mass,
    };
    let report = sys
        .fire_steps(
            &mut Fire::new(n),
            &opts,
            &mass,
            &vec![0.0; n],
            Some(&control),
        )
        .unwrap();
    assert!(report.residual <= 1e-10);
    let p = sys.pressure().unwrap();
    assert!((p / target - 1.0).abs() <= 1e-10, "P = {p}");
    // The lattice: box edge 3 a with a = √2 (D − δ); every nearest pair at D − δ.
    let edge = sys.domain.length[0].unwrap();
    let delta_sim = d - edge / (cells as f64 * 2f64.sqrt());
    assert!(
        (delta_sim / delta - 1.0).abs() < 1e-6,
        "δ = {delta_sim:e}, analytic {delta:e}"
    );
    let x = &sys.particles.position;
    for i in 0..n {
        for j in i + 1..n {
            let r = fibermech::math::vector::norm(sys.domain.minimum_image(sub(x[i], x[j])));
            if r < d {
                assert!(
                    (r - (d - delta)).abs() < 1e-6 * delta,
                    "pair {i} {j}: {r:e}"
                );
            }
        }
    }
    // An open box cannot be pressure controlled.
    sys.domain.length[2] = None;
    let e = sys.fire_steps(
        &mut Fire::new(n),
        &opts,
        &mass,
        &vec![0.0; n],
        Some(&control),
    );
    assert_eq!(
        e.unwrap_err(),
        fibermech::particle::relax::RelaxError::OpenBox
    );
}
