//! The exported LAMMPS model: files written, atom/bond counts and bond coefficients as in the
//! particle model; with LAMMPS installed (`FIBERMECH_LMP` = path of `lmp`), the exported tension
//! case runs and gives the same modulus.

use fibermech::bridge::study::export_lammps_deck;
use fibermech::bridge::study::parse_case;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::last_dump_frame;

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
    let coeff = common::bond_coefficients(&script, 1);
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
        let e = common::printed(&common::run_exported_deck(&lmp, &dir), "youngs_modulus_pa");
        assert!((e / 276e9 - 1.0).abs() < 1e-3, "LAMMPS modulus {e}");
    }
}

fn column(columns: &[String], name: &str) -> usize {
    columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {columns:?}"))
}

/// The same model run by fibermech (`run --vtk`) and by LAMMPS (the exported deck) writes dumps
/// that agree atom by atom (id, type, position) and bond by bond (axial force) at the end of
/// the tension test. Needs LAMMPS (`FIBERMECH_LMP`, set by .ci/run); fails without it under CI.
#[test]
fn lammps_and_fibermech_dump_the_same_final_frame() {
    let Some(lmp) = common::lammps() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("lammps_dumps");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 10 bonds along +z (LAMMPS's tags then run against the fiber).
    let text = std::fs::read_to_string("validation/particle_tension_im7.toml")
        .unwrap()
        .replace(
            "segments = 40",
            "segments = 10\ndirection = [0.0, 0.0, 1.0]",
        );
    let case = dir.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_fibermech");
    let ours = dir.join("run");
    for args in [
        vec![
            "run",
            case.to_str().unwrap(),
            "--out",
            ours.to_str().unwrap(),
            "--vtk",
        ],
        vec![
            "export-lammps",
            case.to_str().unwrap(),
            dir.join("deck").to_str().unwrap(),
        ],
    ] {
        let out = Command::new(bin).args(&args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = Command::new(&lmp)
        .args(["-in", "in.fibermech.lmp", "-log", "none"])
        .current_dir(dir.join("deck"))
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "LAMMPS: {}",
        String::from_utf8_lossy(&out.stdout)
    );

    let (our_cols, our_atoms) = last_dump_frame(&ours.join("atoms.dump"), "ITEM: ATOMS");
    let (their_cols, their_atoms) = last_dump_frame(&dir.join("deck/atoms.dump"), "ITEM: ATOMS");
    assert_eq!(our_cols, their_cols, "the atom columns");
    assert_eq!(our_atoms.len(), 11);
    let by_id = |rows: &[Vec<f64>]| {
        let mut rows = rows.to_vec();
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        rows
    };
    let stretch = 0.01 * 1e-3;
    for (a, b) in by_id(&our_atoms).iter().zip(by_id(&their_atoms)) {
        assert_eq!(a[..2], b[..2], "id and type");
        for c in ["x", "y", "z", "radius"] {
            let k = column(&our_cols, c);
            assert!(
                (a[k] - b[k]).abs() <= 1e-6 * stretch,
                "atom {} {c}: fibermech {} vs LAMMPS {}",
                a[0],
                a[k],
                b[k]
            );
        }
    }

    // Bonds: ours lists bond_force_n (tension positive); LAMMPS's deck F·r and r.
    let (our_cols, our_bonds) = last_dump_frame(&ours.join("bonds.dump"), "ITEM: ENTRIES");
    let (their_cols, their_bonds) = last_dump_frame(&dir.join("deck/bonds.dump"), "ITEM: ENTRIES");
    let key = |cols: &[String], row: &[f64]| {
        let (i, j) = (row[column(cols, "batom1")], row[column(cols, "batom2")]);
        (i.min(j) as u64, i.max(j) as u64)
    };
    let tension = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(2) * 0.01;
    let theirs: std::collections::BTreeMap<_, f64> = their_bonds
        .iter()
        .map(|row| {
            let force = -row[column(&their_cols, "force_times_r")] / row[column(&their_cols, "r")];
            (key(&their_cols, row), force)
        })
        .collect();
    assert_eq!(our_bonds.len(), 10);
    assert_eq!(theirs.len(), 10);
    for row in &our_bonds {
        let ours = row[column(&our_cols, "bond_force_n")];
        let lammps = theirs[&key(&our_cols, row)];
        assert!(
            (ours - lammps).abs() <= 1e-6 * tension && (ours / tension - 1.0).abs() < 1e-6,
            "bond {:?}: fibermech {ours} N, LAMMPS {lammps} N, E A eps {tension} N",
            key(&our_cols, row)
        );
    }
}
