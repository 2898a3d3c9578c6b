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
