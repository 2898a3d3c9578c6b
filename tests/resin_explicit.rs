//! The explicit `resin_tension` (issue 14): the box stretched at a constant strain rate by damped
//! velocity-Verlet dynamics under uniaxial strain. At a low rate its initial slopes are the
//! static stiffness column C_xx, C_yx, C_zx of the same network (Newton solves); the stress does
//! not depend on the thread count; the exported deck run by LAMMPS gives the same stress–strain
//! curve step for step; bad keys are named.

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::resin_steps::{calibrate, Needs, NetworkModel};
use fibermech::bridge::study::{export_lammps_deck, parse_case, run_case};
use std::path::{Path, PathBuf};

mod common;

/// A 100-sphere network (`material` extra lines, `resin` table) under the explicit test
/// `test` (extra `[test]` lines).
fn case(material: &str, resin: &str, test: &str) -> String {
    format!(
        "name = \"resin\"\nrepresentation = \"particle\"\n\
         [[material]]\nname = \"resin\"\nyoungs_modulus = 3.0e9\ndensity = 1200.0\n\
         tensile_strength = 80e6\n{material}\n\
         [geometry]\nkind = \"resin_network\"\nparticles = 100\ndiameter = 4.0e-6\n\
         material = \"resin\"\npressure = 1.0e5\nbonding_radius = 6.0e-6\nseed = 7\n\
         {resin}\n[test]\nkind = \"resin_tension\"\nintegrator = \"explicit\"\n{test}\n"
    )
}

fn get(out: &StudyOutput, key: &str) -> f64 {
    out.get(key)
        .unwrap_or_else(|| panic!("no `{key}` in {:?}", out.summary))
}

/// At ε̇ = 200/s (the strain applied while sound crosses the box, `transit_strain`, is 2e-6,
/// against the 4e-4 of the run) the explicit initial slopes are the static stiffness column
/// of the same network (`NetworkModel::stiffness_columns`, Newton solves of 1e-5 strains),
/// for a resin with k_s = 0 (ν = 1/4) and one with shear bonds (ν = 0.2, k_s = k_n/6) of
/// another density. Measured: 2.2e-4 and 1.6e-4 (C_xx), 4e-4 and 5e-4 (C_yx); the difference
/// is the geometric nonlinearity of the fitted strains (1e-4–3e-4): it grows tenfold (2.2e-3)
/// at ten times the strain and rate.
#[test]
fn the_explicit_initial_modulus_is_the_static_stiffness() {
    for (material, resin) in [
        ("shear_modulus = 1.2e9", ""),
        (
            "shear_modulus = 1.25e9",
            "[resin]\npoisson_ratio = 0.2\nyoungs_modulus = 3.5e9",
        ),
    ] {
        let text = case(
            material,
            resin,
            "strain = 4e-4\nstrain_rate = 200.0\ncalibration = \"affine\"",
        )
        .replace("density = 1200.0", "density = 1500.0");
        let case = parse_case(&text, Path::new("explicit.toml")).unwrap();
        let out = run_case(&case, &mut Recorder::silent()).unwrap();
        assert_eq!(out.summary["integrator"], "explicit");
        assert!(get(&out, "transit_strain") < 1e-2 * 4e-4);
        // The elastic constants of the explicit run (no bond breaks within 0.004).
        assert_eq!(get(&out, "broken_bonds"), 0.0);
        let calibration = calibrate(&case, Needs::default()).unwrap();
        let (set, summary) = case.particle_set().unwrap();
        let mut model =
            NetworkModel::new(&case, set, &calibration.constants, summary.packed_particles)
                .unwrap();
        let c = model.stiffness_columns().unwrap();
        let cxx = get(&out, "uniaxial_strain_modulus_pa");
        let lateral = get(&out, "lateral_modulus_pa");
        let static_lateral = 0.5 * (c[1][0] + c[2][0]);
        let (ex, el) = (cxx / c[0][0] - 1.0, lateral / static_lateral - 1.0);
        println!(
            "{resin:?}: C_xx explicit {cxx:.6e} static {:.6e} (error {ex:.2e}); C_yx explicit \
             {lateral:.6e} static {static_lateral:.6e} (error {el:.2e})",
            c[0][0]
        );
        assert!(ex.abs() < 1e-3, "C_xx {cxx} vs {}", c[0][0]);
        assert!(el.abs() < 1e-3, "C_yx {lateral} vs {static_lateral}");
    }
}

/// Runs `case_path` through the CLI on `threads` threads into `out`.
fn cli_run(case_path: &Path, out: &Path, threads: usize) {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .env("RAYON_NUM_THREADS", threads.to_string())
        .arg("run")
        .arg(case_path)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

/// A run to failure (bonds breaking, the stress falling below 5 % of its peak) writes the same
/// history and summary on 1 and 2 threads, but for the wall time of the stepping.
#[test]
fn the_explicit_tension_is_identical_on_one_and_two_threads() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resin_explicit_threads");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("case.toml");
    let text = case(
        "shear_modulus = 1.2e9",
        "",
        "strain = 0.06\nstrain_rate = 5000.0\ncalibration = \"affine\"",
    )
    .replace("particles = 100", "particles = 60");
    std::fs::write(&case_path, text).unwrap();
    let mut outputs = Vec::new();
    for threads in [1, 2] {
        let out = dir.join(format!("out_{threads}"));
        cli_run(&case_path, &out, threads);
        let mut summary: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        for timing in ["stepping_seconds", "steps_per_second"] {
            assert!(summary.remove(timing).unwrap().as_f64().unwrap() > 0.0);
        }
        outputs.push((summary, std::fs::read(out.join("history.csv")).unwrap()));
    }
    assert_eq!(outputs[0].0["failed"], true, "{:?}", outputs[0].0);
    assert!(outputs[0].0["broken_bonds"].as_u64().unwrap() > 10);
    assert!(outputs[0] == outputs[1], "1 and 2 threads differ");
}

/// The history rows (step, strain, σ_xx) of the LAMMPS thermo output of the exported deck.
fn lammps_thermo(stdout: &str) -> Vec<(usize, f64, f64)> {
    let mut rows = Vec::new();
    let mut on = false;
    for line in stdout.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"Step") {
            on = words.get(1) == Some(&"v_strain");
            continue;
        }
        if !on {
            continue;
        }
        match (words.first().and_then(|w| w.parse().ok()), words.len()) {
            (Some(step), 5) => {
                rows.push((step, words[1].parse().unwrap(), words[2].parse().unwrap()))
            }
            _ => on = false,
        }
    }
    rows
}

/// `export-lammps` of an explicit resin_tension writes the same run (fix deform x erate remap
/// x, fix viscous and viscous/sphere, the same Δt and steps); LAMMPS (`FIBERMECH_LMP`) gives our
/// σ_xx at every history row before the first break to 1e-7 (LAMMPS divides its virial by the
/// volume after the step's box change, ours by the volume the forces were evaluated in: that
/// factor (1 + ε_n)/(1 + ε_{n−1}) is taken out; ours also has the kinetic stress, ~1e-8), and
/// past the breaks (bonds breaking at the same steps) to 1e-4.
#[test]
fn lammps_runs_the_same_explicit_tension() {
    let text = case(
        "shear_modulus = 1.2e9",
        "",
        "strain = 0.03\nstrain_rate = 2000.0\ncalibration = \"affine\"",
    );
    let case = parse_case(&text, Path::new("explicit.toml")).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resin_explicit_lammps");
    let _ = std::fs::remove_dir_all(&dir);
    export_lammps_deck(&case, &dir).unwrap();
    let script = std::fs::read_to_string(dir.join("in.fibermech.lmp")).unwrap();
    assert!(
        script.contains("fix stretch all deform 1 x erate 2e3 remap x"),
        "{script}"
    );
    assert!(script.contains("break yes"));
    let Some(lmp) = common::lammps() else { return };
    let out = run_case(&case, &mut Recorder::silent()).unwrap();
    let stdout = common::run_exported_deck(&lmp, &dir);
    let theirs = lammps_thermo(&stdout);
    let h = &out.history;
    let (step, strain, stress, broken) = (
        h.column("step").unwrap(),
        h.column("strain").unwrap(),
        h.column("stress_pa").unwrap(),
        h.column("broken").unwrap(),
    );
    assert_eq!(theirs.len(), step.len(), "{stdout}");
    assert!(broken.last().unwrap() > &0.0, "the run breaks bonds");
    let (mut before, mut after) = (0.0f64, 0.0f64);
    for (k, &(s, e_lammps, sigma)) in theirs.iter().enumerate().skip(1) {
        assert_eq!(s, step[k] as usize);
        let sigma = sigma * (1.0 + e_lammps) / (1.0 + strain[k]);
        let error = (sigma - stress[k]).abs() / stress[k].abs();
        if broken[k] == 0.0 {
            before = before.max(error);
        } else {
            after = after.max(error);
        }
    }
    println!("σ_xx LAMMPS vs ours: {before:.2e} before the first break, {after:.2e} after");
    assert!(before < 1e-7, "{before}");
    assert!(after < 1e-4, "{after}");
}

/// Keys of the other integrator, a missing or negative strain rate, `particle.damping`: named.
#[test]
fn explicit_keys_are_checked() {
    let error = |text: &str| {
        parse_case(text, Path::new("bad.toml"))
            .err()
            .unwrap_or_else(|| panic!("accepted:\n{text}"))
            .to_string()
    };
    let m = "shear_modulus = 1.2e9";
    let e = error(&case(m, "", "strain = 0.01"));
    assert!(e.contains("test.strain_rate"), "{e}");
    let e = error(&case(m, "", "strain = 0.01\nstrain_rate = -1.0"));
    assert!(e.contains("test.strain_rate"), "{e}");
    let e = error(&case(m, "", "strain = 0.01\nstrain_rate = 1e3\nsteps = 10"));
    assert!(e.contains("test.steps"), "{e}");
    let e = error(&case(
        m,
        "",
        "strain = 0.01\nstrain_rate = 1e3\ndamping_ratio = 0.0",
    ));
    assert!(e.contains("test.damping_ratio"), "{e}");
    let e = error(&case(
        m,
        "",
        "strain = 0.01\nstrain_rate = 1e3\ncalibration = \"x\"",
    ));
    assert!(e.contains("calibration"), "{e}");
    let e = error(&case(
        m,
        "[particle]\ndamping = 1e6",
        "strain = 0.01\nstrain_rate = 1e3",
    ));
    assert!(e.contains("particle.damping"), "{e}");
    let static_with_rate = case(m, "", "strain = 0.01\nsteps = 5\nstrain_rate = 1e3")
        .replace("integrator = \"explicit\"\n", "");
    let e = error(&static_with_rate);
    assert!(
        e.contains("test.strain_rate") && e.contains("explicit"),
        "{e}"
    );
    let static_without_steps =
        case(m, "", "strain = 0.01").replace("integrator = \"explicit\"\n", "");
    let e = error(&static_without_steps);
    assert!(e.contains("test.steps"), "{e}");
}

/// `geometry.packing_file`: the first load packs and writes the file, the second reads it back
/// and gives the same network and summary; a case of another seed is refused at the key.
#[test]
fn a_packing_file_is_written_once_and_read_back() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resin_packing_file");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = case(
        "shear_modulus = 1.2e9",
        "",
        "strain = 0.01\nstrain_rate = 1e3",
    )
    .replace("seed = 7\n", "seed = 7\npacking_file = \"pack.json\"\n");
    let path = dir.join("case.toml");
    let fresh = parse_case(&text.replace("packing_file = \"pack.json\"\n", ""), &path).unwrap();
    let first = parse_case(&text, &path).unwrap();
    assert!(dir.join("pack.json").exists());
    let again = parse_case(&text, &path).unwrap();
    let set = |c: &fibermech::bridge::study::LoadedCase| c.particle_set().unwrap().0.clone();
    let summary = |c: &fibermech::bridge::study::LoadedCase| {
        serde_json::to_value(&c.particle_set().unwrap().1).unwrap()
    };
    assert_eq!(set(&first), set(&fresh));
    assert_eq!(set(&again), set(&fresh));
    assert_eq!(summary(&again), summary(&fresh));
    let e = parse_case(&text.replace("seed = 7", "seed = 8"), &path)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("geometry.packing_file") && e.contains("other keys"),
        "{e}"
    );
}
