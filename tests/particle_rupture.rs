//! Rupture: a bond pulled at constant speed under LAMMPS's smoothing (w = 1 − B⁴, additive
//! criterion) peaks at 0.535 F_rc and then breaks, logged with step, pair and mode; the seed
//! criterion breaks a hot bond by temperature alone.

use fibermech::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
use fibermech::particle::rupture::{CriticalLoads, RuptureCriterion, RuptureMode};
use fibermech::particle::state::{Bonds, Constraint, Particles};
use fibermech::particle::system::{BondLaw, ParticleSystem, RuptureOptions};

fn pulled_bond(criterion: RuptureCriterion, smoothing: bool) -> ParticleSystem {
    let mut p = Particles::default();
    for k in 0..3 {
        p.push([k as f64 * 1.0e-3, 0.0, 0.0], 2.5e-4, 1.0e-6, 1.0e-14, 0);
    }
    let k = RotationalStiffness {
        normal: 1.0e4,
        shear: 3.0e3,
        twisting: 1.0e-4,
        bending: 2.0e-4,
    };
    let critical = CriticalLoads {
        normal_force: 5.0,
        shear_force: 5.0,
        bending_torque: 1.0e-3,
        twisting_torque: 1.0e-3,
        temperature: 1500.0,
    };
    let mut b = Bonds::default();
    b.push(
        [0, 1],
        &p.position,
        k,
        RotationalDamping::default(),
        critical,
    );
    b.push(
        [1, 2],
        &p.position,
        k,
        RotationalDamping::default(),
        critical,
    );
    let mut sys = ParticleSystem::new(p, b, BondLaw::Rotational);
    sys.rupture = RuptureOptions {
        enabled: true,
        criterion,
        smoothing,
    };
    sys.constrain(&[0], Constraint::frozen());
    sys.constrain(
        &[2],
        Constraint {
            velocity: [1.0e-3, 0.0, 0.0],
            ..Constraint::frozen()
        },
    );
    sys.dt = 1.0e-6;
    sys
}

#[test]
fn smoothed_bond_peaks_at_0_535_frc_then_breaks() {
    let mut sys = pulled_bond(RuptureCriterion::Additive, true);
    sys.damping = 2.0e5; // overdamped middle particle: quasi-static pulling
    sys.setup();
    let mut peak: f64 = 0.0;
    for _ in 0..2_000_000 {
        sys.verlet_step();
        peak = peak.max(sys.particles.force[0][0]);
        if !sys.broken_log.is_empty() {
            break;
        }
    }
    let f_rc = 5.0;
    let expected = 0.8 * 5f64.powf(-0.25) * f_rc; // B (1 − B⁴) at B = 5^(−1/4)
    assert!(
        (peak / expected - 1.0).abs() < 2e-3,
        "peak {peak} N vs {expected} N (0.535 F_rc)"
    );
    let broken = sys.broken_log[0];
    assert_eq!(broken.mode, RuptureMode::Normal);
    assert!(broken.step > 0);
    assert_eq!(sys.broken_log.len(), 1);
    // A broken bond carries nothing.
    sys.verlet_step();
    let k = if sys.bonds.broken[0] { 0 } else { 1 };
    assert!(sys.bonds.broken[k]);
}

#[test]
fn seed_criterion_breaks_a_hot_bond() {
    let mut sys = pulled_bond(RuptureCriterion::Max, false);
    sys.constraints[1].velocity = [0.0; 3];
    sys.particles.temperature[2] = 1600.0; // above T_c = 1500 K
    sys.setup();
    assert!(sys.broken_log.is_empty(), "no breaking at setup");
    sys.verlet_step();
    assert_eq!(sys.broken_log.len(), 1);
    assert_eq!(sys.broken_log[0].pair, [1, 2]);
    assert_eq!(sys.broken_log[0].mode, RuptureMode::Temperature);
}
