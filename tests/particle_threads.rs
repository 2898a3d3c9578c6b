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

/// The fused step (half kick + drift in one pass with the neighbour-list check, bonds and
/// contacts at the same time, second half kick inside the force gather), and `run`'s steps
/// (the next step's half kick and drift inside the gather too) give the same bits as the
/// textbook sequence of separate passes — also across neighbour-list rebuilds (a skin of
/// 10⁻⁴ d: the list is rebuilt within the run).
#[test]
fn fused_verlet_step_is_the_unfused_one() {
    #[derive(Clone, Copy)]
    enum Steps {
        Run,
        Fused,
        Unfused,
    }
    let run = |steps: Steps| {
        let mut sys = bundle(2000, 5);
        sys.damping = 0.3;
        sys.contacts.as_mut().unwrap().list.skin = 1e-4;
        sys.setup();
        let first_build = sys.particles.position.clone();
        match steps {
            Steps::Run => sys.run(25),
            Steps::Fused => (0..25).for_each(|_| sys.verlet_step()),
            Steps::Unfused => (0..25).for_each(|_| sys.verlet_step_unfused()),
        }
        assert_eq!(sys.step, 25);
        let p = &sys.particles;
        let (built_at, _) = sys
            .contacts
            .as_ref()
            .unwrap()
            .list
            .built_at(p.len())
            .unwrap();
        assert_ne!(built_at, &first_build[..], "the list was never rebuilt");
        (
            p.position.clone(),
            p.velocity.clone(),
            p.angular_velocity.clone(),
            p.orientation.clone(),
        )
    };
    let unfused = run(Steps::Unfused);
    assert_eq!(run(Steps::Fused), unfused);
    assert_eq!(run(Steps::Run), unfused);
}
