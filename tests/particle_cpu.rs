//! The step loops run compiled for AVX2 or for the baseline x86-64 target
//! (`fibermech::particle::cpu`): both give bit-identical trajectories (Rust does not fuse
//! multiply–adds, IEEE 754 rounds every operation the same way). One test in its own binary, as
//! the switch is process-wide.

use fibermech::bridge::bench::particle::bundle;
use fibermech::math::vector::{Quat, Vec3};
use fibermech::particle::cpu::set_avx2;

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

#[test]
fn avx2_and_baseline_copies_give_the_same_bits() {
    let avx2 = set_avx2(true);
    let fast = trajectory();
    assert!(!set_avx2(false));
    let baseline = trajectory();
    if !avx2 {
        eprintln!("this CPU has no AVX2: only the baseline copy was run");
    }
    assert_eq!(fast, baseline);
}
