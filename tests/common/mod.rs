//! Fixtures shared by the integration tests (each test crate uses some of them).
#![allow(dead_code)]

use fibermech::line::model::{BeamModel, BeamState};
use fibermech::line::solver::{Loading, NewtonSettings, Solver};
use fibermech::material::{CircularSection, Material};

/// A straight untwisted fiber of `n` equal segments along x from the origin to x = `length`.
pub fn straight_fiber(
    material: &Material,
    section: CircularSection,
    n: usize,
    length: f64,
) -> (BeamModel, BeamState) {
    let points: Vec<[f64; 3]> = (0..=n)
        .map(|k| [length * k as f64 / n as f64, 0.0, 0.0])
        .collect();
    BeamModel::new(&[(points, material.clone(), section, 0.0)])
}

/// A straight bar of `n` equal segments along x from the origin, held at x = 0 (position and the
/// first twist) and pulled at x = `length` by `elongation` (m) along x, the far end's y, z held;
/// Newton tolerances tight enough for energy balances.
pub fn bar_in_tension(
    material: &Material,
    section: CircularSection,
    n: usize,
    length: f64,
    elongation: f64,
) -> Solver {
    let (model, state) = straight_fiber(material, section, n, length);
    let last = model.node_dof[n];
    let loading = Loading {
        fixed: vec![0, 1, 2, 3, last + 1, last + 2],
        prescribed: vec![(last, elongation)],
        ..Loading::default()
    };
    let settings = NewtonSettings {
        force_tolerance: 1e-9,
        energy_tolerance: 1e-16,
        max_iterations: 30,
        max_step_cuts: 12,
    };
    Solver::new(model, state, loading, settings)
}

/// The `lmp` of the LAMMPS install (`FIBERMECH_LMP`, set by .ci/run), or `None` with a note when
/// it is not set outside CI (under CI its absence fails the test).
pub fn lammps() -> Option<String> {
    match std::env::var("FIBERMECH_LMP") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            assert!(
                std::env::var_os("CI").is_none(),
                "FIBERMECH_LMP is not set: .ci/run sets it to the lmp of a venv with PyPI lammps"
            );
            println!("skipped: FIBERMECH_LMP not set");
            None
        }
    }
}

/// Runs `lmp -in in.fibermech.lmp` (one thread) in `dir`, the deck `export-lammps` writes; its
/// standard output.
pub fn run_exported_deck(lmp: &str, dir: &std::path::Path) -> String {
    let out = std::process::Command::new(lmp)
        .args(["-in", "in.fibermech.lmp", "-log", "none"])
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of a deck's `print "key value"` line in LAMMPS's output.
pub fn printed(stdout: &str, key: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no `{key}` in the LAMMPS output: {stdout}"));
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// The last frame of a LAMMPS text dump after its `section` header (`ITEM: ATOMS`,
/// `ITEM: ENTRIES`): its column names and rows.
pub fn last_dump_frame(path: &std::path::Path, section: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let frame = text.rsplit(section).next().unwrap();
    let mut lines = frame.lines();
    let columns = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(String::from)
        .collect();
    let rows = lines
        .take_while(|l| !l.starts_with("ITEM:"))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    (columns, rows)
}

/// The coefficients of `bond_coeff TYPE …` in an exported LAMMPS deck.
pub fn bond_coefficients(script: &str, bond_type: usize) -> Vec<f64> {
    let prefix = format!("bond_coeff {bond_type} ");
    script
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line in the deck"))
        .split_whitespace()
        .skip(2)
        .map(|v| v.parse().unwrap())
        .collect()
}
