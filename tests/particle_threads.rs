//! Force loops are gathered per particle in a fixed order: a bundle with bonds and Hertz
//! contacts gives bit-identical trajectories on 1 and 2 threads.

use fibermech::bridge::bench::particle::bundle;

fn trajectory(threads: usize) -> Vec<[f64; 3]> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sys = bundle(4000, 11);
        sys.setup();
        sys.run(30);
        assert!(sys.active_contacts() > 1000);
        let mut out = sys.particles.position.clone();
        out.extend(sys.particles.angular_velocity.iter());
        out
    })
}

#[test]
fn one_and_two_threads_give_the_same_trajectory() {
    assert_eq!(trajectory(1), trajectory(2));
}

/// The fused step (half kick + drift in one pass, second half kick inside the force gather)
/// gives the same bits as the textbook sequence of separate passes.
#[test]
fn fused_verlet_step_is_the_unfused_one() {
    let run = |fused: bool| {
        let mut sys = bundle(2000, 5);
        sys.damping = 0.3;
        sys.setup();
        for _ in 0..25 {
            if fused {
                sys.verlet_step();
            } else {
                sys.verlet_step_unfused();
            }
        }
        let p = &sys.particles;
        (
            p.position.clone(),
            p.velocity.clone(),
            p.angular_velocity.clone(),
            p.orientation.clone(),
        )
    };
    assert_eq!(run(true), run(false));
}
