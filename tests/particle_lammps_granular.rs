//! Hertz contact with tangential history (Silbert et al. 2001) against LAMMPS's
//! gran/hertz/history unit test: the setup forces of 32 overlapping spheres, periodic box.

use fibermech::math::vector::{add_to, neg, norm, sub, Vec3};
use fibermech::particle::granular::{contact, ContactLaw, Damping, NormalSpring, Sphere};
use fibermech::particle::neighbor::Domain;
use serde_json::Value;

fn v3(v: &Value) -> Vec3 {
    let a = v.as_array().unwrap();
    [0, 1, 2].map(|k| a[k].as_f64().unwrap())
}

#[test]
fn hertz_history_setup_forces_match_lammps() {
    let text = std::fs::read_to_string("tests/data/gran_hertz_history_32.json").unwrap();
    let data: Value = serde_json::from_str(&text).unwrap();
    let g = |k: &str| data[k].as_f64().unwrap();
    let law = ContactLaw {
        spring: NormalSpring::Hertz,
        normal_stiffness: g("kn"),
        tangential_stiffness: g("kt"),
        normal_damping: g("gamma_n"),
        tangential_damping: g("gamma_t"),
        friction: g("friction"),
        rolling_friction: 0.0,
        cohesion: 0.0,
        damping: Damping::Silbert,
        limit_damping: true,
    };
    let atoms = data["atoms"].as_array().unwrap();
    let box_len = v3(&data["box"]);
    let domain = Domain::periodic([0.0; 3], box_len);
    let x: Vec<Vec3> = atoms.iter().map(|a| v3(&a["x"])).collect();
    let spheres: Vec<Sphere> = atoms
        .iter()
        .map(|a| Sphere {
            v: v3(&a["v"]),
            omega: v3(&a["omega"]),
            radius: a["radius"].as_f64().unwrap(),
            mass: a["mass"].as_f64().unwrap(),
        })
        .collect();
    let n = atoms.len();
    let mut force = vec![[0.0; 3]; n];
    let mut touching = 0;
    for i in 0..n {
        for j in i + 1..n {
            let del = domain.minimum_image(sub(x[i], x[j]));
            let mut shear = [0.0; 3];
            if let Some(l) = contact(&law, &spheres[i], &spheres[j], del, &mut shear, 0.0, false) {
                add_to(&mut force[i], l.force_i);
                add_to(&mut force[j], neg(l.force_i));
                touching += 1;
            }
        }
    }
    assert!(touching > 50, "{touching} contacts");
    for (i, a) in atoms.iter().enumerate() {
        let want = v3(&a["init_force"]);
        let err = norm(sub(force[i], want));
        assert!(
            err <= 1e-10 * norm(want),
            "atom {}: {:?} vs LAMMPS {want:?}",
            i + 1,
            force[i]
        );
    }
}
