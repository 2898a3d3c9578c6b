//! The exported LAMMPS model: files written, atom/bond counts and bond coefficients as in the
//! particle model; with LAMMPS installed (`FIBERMECH_LMP` = path of `lmp`), the exported tension
//! case runs and gives the same modulus.

use fibermech::bridge::study::export_lammps_deck;
use fibermech::bridge::study::parse_case;
use std::path::Path;

#[test]
fn exported_tension_case_is_the_same_model() {
    let path = Path::new("validation/particle_tension_im7.toml");
    // 10 bonds along +z: the tags must then run against the fiber.
    let text = std::fs::read_to_string(path).unwrap().replace(
        "segments = 40",
        "segments = 10\ndirection = [0.0, 0.0, 1.0]",
    );
    let case = parse_case(&text, path).unwrap();
    let dir = std::env::temp_dir().join("fibermech_export_test");
    export_lammps_deck(&case, &dir).unwrap();
    let data = std::fs::read_to_string(dir.join("fibermech.data")).unwrap();
    let script = std::fs::read_to_string(dir.join("in.fibermech.lmp")).unwrap();
    assert!(data.contains("11 atoms") && data.contains("10 bonds"));
    // k_r = E A / L with L = 1e-4 m
    let kr = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(2) / 1.0e-4;
    let coeff: Vec<f64> = script
        .lines()
        .find(|l| l.starts_with("bond_coeff 1 "))
        .unwrap()
        .split_whitespace()
        .skip(2)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((coeff[0] / kr - 1.0).abs() < 1e-12);
    // The fiber runs along +z, so tag 1 (smaller tag, LAMMPS's end a) is the top sphere.
    let first_atom = data
        .lines()
        .skip_while(|l| !l.starts_with("Atoms"))
        .nth(2)
        .unwrap();
    let z: f64 = first_atom
        .split_whitespace()
        .nth(7)
        .unwrap()
        .parse()
        .unwrap();
    assert!((z - 1.0e-3).abs() < 1e-12, "{first_atom}");
    if let Ok(lmp) = std::env::var("FIBERMECH_LMP") {
        let out = std::process::Command::new(lmp)
            .args(["-in", "in.fibermech.lmp", "-log", "none"])
            .current_dir(&dir)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text
            .lines()
            .find(|l| l.starts_with("youngs_modulus_pa"))
            .unwrap_or_else(|| panic!("LAMMPS output: {text}"));
        let e: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!((e / 276e9 - 1.0).abs() < 1e-3, "LAMMPS modulus {e}");
    }
}
