//! LAMMPS `pair_style granular` damping models (`velocity`, `mass_velocity`, `viscoelastic`,
//! `tsuji`, with and without `limit_damping`; tangential `linear_history` / `mindlin`) against
//! LAMMPS 22 Jul 2025: an oblique, spinning two-sphere collision run 1000 velocity-Verlet steps
//! (fix nve/sphere) in both codes; positions, velocities, spins, forces and torques every 10
//! steps (tests/data/granular_damping_twosphere.json, written by
//! tests/data/granular_damping_twosphere.py).

use fibermech::math::vector::{norm, sub, Vec3};
use fibermech::particle::granular::{tsuji_alpha, ContactLaw, Damping, NormalSpring};
use fibermech::particle::neighbor::NeighborList;
use fibermech::particle::state::{Bonds, Particles};
use fibermech::particle::system::{BondLaw, Contacts, ParticleSystem};
use serde_json::Value;

fn v3(v: &Value) -> Vec3 {
    let a = v.as_array().unwrap();
    [0, 1, 2].map(|k| a[k].as_f64().unwrap())
}

fn law_of(case: &Value) -> ContactLaw {
    let g = |k: &str| case[k].as_f64().unwrap();
    let damping = match case["damping"].as_str().unwrap() {
        "velocity" => Damping::Velocity,
        "mass_velocity" => Damping::MassVelocity,
        "viscoelastic" => Damping::Viscoelastic,
        "tsuji" => Damping::Tsuji,
        other => panic!("damping {other}"),
    };
    ContactLaw {
        spring: match case["spring"].as_str().unwrap() {
            "hooke" => NormalSpring::Hooke,
            _ => NormalSpring::Hertz,
        },
        normal_stiffness: g("kn"),
        tangential_stiffness: g("kt"),
        normal_damping: if damping == Damping::Tsuji {
            tsuji_alpha(g("coefficient"))
        } else {
            g("coefficient")
        },
        tangential_damping: g("tangential_damping_ratio"),
        friction: g("friction"),
        rolling_friction: 0.0,
        cohesion: 0.0,
        damping,
        limit_damping: case["limit_damping"].as_bool().unwrap(),
    }
}

#[test]
fn two_sphere_collisions_match_lammps_pair_granular() {
    let text = std::fs::read_to_string("tests/data/granular_damping_twosphere.json").unwrap();
    let data: Value = serde_json::from_str(&text).unwrap();
    let dt = data["dt"].as_f64().unwrap();
    let steps = data["steps"].as_u64().unwrap() as usize;
    let cases = data["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 5);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let frames = case["frames"].as_array().unwrap();
        let first = frames[0]["atoms"].as_array().unwrap();
        let mut p = Particles::default();
        for (k, a) in first.iter().enumerate() {
            let (m, r) = (a["mass"].as_f64().unwrap(), a["radius"].as_f64().unwrap());
            p.push(v3(&a["x"]), r, m, 0.4 * m * r * r, k);
            p.velocity[k] = v3(&a["v"]);
            p.angular_velocity[k] = v3(&a["omega"]);
        }
        let mut sys = ParticleSystem::new(p, Bonds::default(), BondLaw::Rotational);
        sys.contacts = Some(Contacts {
            law: law_of(case),
            list: NeighborList::new(0.3),
            chain_exclusion: 0,
        });
        sys.dt = dt;
        sys.setup();
        let mut worst: f64 = 0.0;
        let mut touching = 0;
        let mut frame = 1;
        for step in 1..=steps {
            sys.verlet_step();
            if frame < frames.len() && frames[frame]["step"].as_u64().unwrap() as usize == step {
                let atoms = frames[frame]["atoms"].as_array().unwrap();
                let p = &sys.particles;
                if norm(p.force[0]) > 0.0 {
                    touching += 1;
                }
                for (i, a) in atoms.iter().enumerate() {
                    for (key, ours) in [
                        ("x", p.position[i]),
                        ("v", p.velocity[i]),
                        ("omega", p.angular_velocity[i]),
                        ("f", p.force[i]),
                        ("torque", p.torque[i]),
                    ] {
                        let want = v3(&a[key]);
                        let err = norm(sub(ours, want));
                        if norm(want) == 0.0 {
                            assert_eq!(err, 0.0, "{name} step {step} atom {} {key}", i + 1);
                            continue;
                        }
                        let rel = err / norm(want);
                        worst = worst.max(rel);
                        assert!(
                            rel <= 1e-10,
                            "{name} step {step} atom {} {key}: {ours:?} vs LAMMPS {want:?} ({rel:e})",
                            i + 1
                        );
                    }
                }
                frame += 1;
            }
        }
        assert_eq!(frame, frames.len(), "{name}: all frames compared");
        assert!(touching >= 30, "{name}: {touching} frames in contact");
        eprintln!("{name}: worst relative deviation from LAMMPS {worst:.2e}");
    }
}
