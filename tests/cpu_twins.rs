//! The particle step loops and the line contact kernels run compiled for AVX2 or for the baseline
//! x86-64 target (`fibermech::math::cpu`): both give bit-identical results (Rust does not fuse
//! multiply–adds, IEEE 754 rounds every operation the same way). One test in its own binary, as
//! the switch is process-wide.

use fibermech::bridge::bench::particle::bundle;
use fibermech::bridge::bench::yarn::bench_yarn;
use fibermech::math::cpu::set_avx2;
use fibermech::math::vector::{Quat, Vec3};

type State = (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, Vec<Quat>, Vec<Vec3>, f64);

fn trajectory() -> State {
    let mut sys = bundle(2000, 3);
    sys.damping = 0.2;
    sys.setup();
    sys.run(40);
    assert!(sys.active_contacts() > 1000);
    let p = &sys.particles;
    (
        p.position.clone(),
        p.velocity.clone(),
        p.angular_velocity.clone(),
        p.orientation.clone(),
        p.torque.clone(),
        sys.bond_energy,
    )
}

/// A frictional load step of a 7-fiber twisted yarn (line contact, Newton): grip force, iterations
/// and touching-pair evaluations.
fn yarn_step() -> (f64, usize, usize) {
    let r = bench_yarn(7, 30, 0.75, 0.001).unwrap();
    assert!(r.touching_pair_evaluations > 100);
    (
        r.yarn_force_n,
        r.newton_iterations,
        r.touching_pair_evaluations,
    )
}

#[test]
fn avx2_and_baseline_copies_give_the_same_bits() {
    let avx2 = set_avx2(true);
    let (fast, fast_yarn) = (trajectory(), yarn_step());
    assert!(!set_avx2(false));
    let (baseline, baseline_yarn) = (trajectory(), yarn_step());
    if !avx2 {
        eprintln!("this CPU has no AVX2: only the baseline copy was run");
    }
    assert_eq!(fast, baseline);
    assert_eq!(fast_yarn.0.to_bits(), baseline_yarn.0.to_bits());
    assert_eq!(fast_yarn, baseline_yarn);
}
