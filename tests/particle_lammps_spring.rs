//! bpm/spring against LAMMPS's own unit test (bpmspring-spring-twobody): two atoms, velocity
//! Verlet, positions, velocities and forces after 5, 10 and 15 steps.

use fibermech::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
use fibermech::particle::rupture::CriticalLoads;
use fibermech::particle::state::{Bonds, Particles};
use fibermech::particle::system::{BondLaw, ParticleSystem};
use serde_json::Value;

#[test]
fn bpm_spring_two_body_run_matches_lammps() {
    let text = std::fs::read_to_string("tests/data/bpmspring-spring-twobody.json").unwrap();
    let data: Value = serde_json::from_str(&text).unwrap();
    let mut particles = Particles::default();
    particles.push([0.0, 0.0, 0.0], 0.5, 1.0, 0.1, 0);
    particles.push([1.0, 0.0, 0.0], 0.5, 1.0, 0.1, 0);
    particles.velocity[1] = [0.05, 0.0, 0.0];
    let mut bonds = Bonds::default();
    let k = RotationalStiffness {
        normal: 1.0,
        shear: 0.0,
        twisting: 0.0,
        bending: 0.0,
    };
    bonds.push(
        [0, 1],
        &particles.position,
        k,
        RotationalDamping::default(),
        CriticalLoads::UNBREAKABLE,
    );
    let mut sys = ParticleSystem::new(particles, bonds, BondLaw::Spring);
    sys.dt = 0.01;
    sys.setup();
    for segment in 0..3 {
        sys.run(5);
        for (table, got) in [
            ("run_pos", &sys.particles.position),
            ("run_vel", &sys.particles.velocity),
            ("run_force", &sys.particles.force),
        ] {
            for row in data[table].as_array().unwrap() {
                if row["segment"].as_u64().unwrap() != segment {
                    continue;
                }
                let i = row["atom"].as_u64().unwrap() as usize - 1;
                let want: Vec<f64> = row["value"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                for c in 0..3 {
                    let tol = 1e-10 * want[c].abs().max(1e-12);
                    assert!(
                        (got[i][c] - want[c]).abs() <= tol,
                        "{table} segment {segment} atom {}: {} vs LAMMPS {}",
                        i + 1,
                        got[i][c],
                        want[c]
                    );
                }
            }
        }
    }
}
