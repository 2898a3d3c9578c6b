//! The bpm/rotational bond law against LAMMPS 22 Jul 2025: 31 two-body states, forces and
//! torques on both atoms to 1e-10 relative (tests/data/README.md says where the data is from).

use fibermech::math::vector::{norm, sub, Vec3};
use fibermech::particle::bond::{BondAxis, BondEnd};
use fibermech::particle::bond_rotational::{
    rotational_damping, rotational_elastic, RotationalDamping, RotationalStiffness,
};
use fibermech::particle::rupture::{
    break_value, smoothing_factor, CriticalLoads, RuptureCriterion,
};
use serde_json::Value;

fn v3(v: &Value) -> Vec3 {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

fn end(atom: &Value) -> BondEnd {
    let q = atom["quat_wxyz"].as_array().unwrap();
    BondEnd {
        x: v3(&atom["x"]),
        q: [0, 1, 2, 3].map(|k| q[k].as_f64().unwrap()),
        v: v3(&atom["v"]),
        omega: v3(&atom["omega"]),
    }
}

#[test]
fn bpm_rotational_matches_lammps_on_31_two_body_states() {
    let text =
        std::fs::read_to_string("tests/data/bpm_rotational_twobody_lammps22Jul2025.json").unwrap();
    let data: Value = serde_json::from_str(&text).unwrap();
    let cases = data["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 31);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let options = case["bond_style_options"].as_str().unwrap();
        let smooth = options.contains("smooth yes");
        let normalize = options.contains("normalize yes");
        let c = |k: &str| case["coeff"][k].as_f64().unwrap();
        // atom 1 has the smaller tag (end a), atom 2 the larger (end b, the evaluation frame)
        let rest = sub(v3(&case["x_ref"]["1"]), v3(&case["x_ref"]["2"]));
        let r0 = norm(rest);
        let per_length = if normalize { 1.0 / r0 } else { 1.0 };
        let k = RotationalStiffness {
            normal: c("Kr") * per_length,
            shear: c("Ks") * per_length,
            twisting: c("Kt"),
            bending: c("Kb"),
        };
        let g = RotationalDamping {
            normal: c("gn"),
            sliding: c("gs"),
            rolling: c("gr"),
            twisting: c("gt"),
        };
        let critical = CriticalLoads {
            normal_force: c("Fcr"),
            shear_force: c("Fcs"),
            bending_torque: c("Tcb"),
            twisting_torque: c("Tct"),
            temperature: f64::INFINITY,
        };
        let (a, b) = (end(&case["atoms"]["1"]), end(&case["atoms"]["2"]));
        let axis = BondAxis::between(&a, &b);
        let (elastic, measures) = rotational_elastic(&a, &b, &axis, rest, &k);
        let mut loads = elastic.plus(rotational_damping(&a, &b, &axis, &g));
        if smooth {
            let bv = break_value(&measures, &critical, RuptureCriterion::Additive, 0.0);
            loads = loads.scaled(smoothing_factor(bv));
        }
        let want = [
            v3(&case["atoms"]["1"]["force"]),
            v3(&case["atoms"]["1"]["torque"]),
            v3(&case["atoms"]["2"]["force"]),
            v3(&case["atoms"]["2"]["torque"]),
        ];
        let got = [loads.force_a, loads.torque_a, loads.force_b, loads.torque_b];
        // Relative to each vector; for a vector LAMMPS gives as (near) zero, e.g. a rigid
        // motion, relative to the bond's load scale k_r r0 (force) and k_r r0² (torque).
        let floors = [k.normal * r0, k.normal * r0 * r0];
        for (n, (label, (g, w))) in ["F_1", "T_1", "F_2", "T_2"]
            .iter()
            .zip(got.iter().zip(&want))
            .enumerate()
        {
            let err = norm(sub(*g, *w));
            assert!(
                err <= 1e-10 * norm(*w).max(1e-3 * floors[n % 2]),
                "{name}: {label} = {g:?}, LAMMPS {w:?} (error {err:e})"
            );
        }
    }
}
