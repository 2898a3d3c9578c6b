//! `fibermech compare` through the CLI binary: one case per test kind runs as lines and as
//! particles, prints its table, and writes `compare.json` with the shared quantities, the relative
//! differences and each run's time, unknowns, memory and summary. The differences are bounded by
//! what the two models share: exact for tension and torsion (both reproduce E A and G J), the
//! line model's O(h²) discretisation for bending and the elastica (the particle chain is a Hermite
//! beam, exact at the nodes), and the contact laws for the frictional yarn.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh output folder for `name`.
fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fibermech_compare_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn compare(case: &Path, out: &Path, json: bool) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_fibermech"));
    cmd.arg("compare").arg(case).arg("--out").arg(out);
    if json {
        cmd.arg("--json");
    }
    cmd.output().unwrap()
}

/// Runs `case`, checks the table on stdout, compare.json and the two run folders, and returns
/// the relative difference of each quantity.
fn compare_ok(case: &str, quantities: &[&str]) -> serde_json::Value {
    let path = root().join(case);
    let out = out_dir(Path::new(case).file_stem().unwrap().to_str().unwrap());
    let run = compare(&path, &out, false);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{case}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for row in ["quantity", "run time (s)", "unknowns", "peak memory (MB)"]
        .iter()
        .chain(quantities)
    {
        assert!(stdout.contains(row), "{case}: no `{row}` row in\n{stdout}");
    }
    let text = std::fs::read_to_string(out.join("compare.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["case", "test", "quantities", "line", "particle"] {
        assert!(
            json.get(key).is_some(),
            "compare.json has no `{key}`: {text}"
        );
    }
    for rep in ["line", "particle"] {
        let run = &json[rep];
        assert!(run["seconds"].as_f64().unwrap() > 0.0, "{rep}: {run}");
        assert!(run["unknowns"].as_u64().unwrap() > 0, "{rep}: {run}");
        assert!(run["peak_memory_bytes"].as_f64().unwrap() > 0.0, "{rep}");
        assert_eq!(run["summary"]["representation"], rep);
        assert!(out.join(rep).join("summary.json").exists());
        assert!(out.join(rep).join("history.csv").exists());
    }
    assert!(!text.contains("NaN"), "{text}");
    let mut differences = serde_json::Map::new();
    for q in json["quantities"].as_array().unwrap() {
        let name = q["quantity"].as_str().unwrap();
        let (l, p) = (q["line"].as_f64().unwrap(), q["particle"].as_f64().unwrap());
        if l != 0.0 {
            let d = q["relative_difference"].as_f64().unwrap();
            assert!((d - (p - l) / l.abs()).abs() <= 1e-12 * d.abs().max(1.0));
        }
        differences.insert(name.into(), q["relative_difference"].clone());
    }
    for q in quantities {
        assert!(
            differences.contains_key(*q),
            "{case}: `{q}` not shared: {text}"
        );
    }
    // --json prints what compare.json holds (the times aside).
    let printed = compare(&path, &out, true);
    let printed: serde_json::Value = serde_json::from_slice(&printed.stdout).unwrap();
    assert_eq!(
        printed["quantities"].as_array().unwrap().len(),
        differences.len()
    );
    std::fs::remove_dir_all(&out).unwrap();
    differences.into()
}

fn difference(d: &serde_json::Value, q: &str) -> f64 {
    d[q].as_f64().unwrap().abs()
}

#[test]
fn tension_agrees_exactly() {
    let d = compare_ok(
        "validation/line_tension_im7.toml",
        &["youngs_modulus_pa", "reaction_force_n"],
    );
    assert!(difference(&d, "youngs_modulus_pa") < 1e-8, "{d}");
}

#[test]
fn three_point_bending_within_the_line_discretisation() {
    let d = compare_ok(
        "validation/line_three_point_bending_im7.toml",
        &["bending_stiffness_n_per_m", "reaction_force_n"],
    );
    // 20 beam segments: measured 5.4e-3, the line model's O(h²) discretisation error (README:
    // the bending stiffness converges at second order in the segment length).
    assert!(difference(&d, "bending_stiffness_n_per_m") < 1e-2, "{d}");
}

#[test]
fn torsion_agrees_exactly() {
    let d = compare_ok(
        "validation/line_torsion_im7.toml",
        &["torsional_stiffness_nm_per_rad", "shear_modulus_pa"],
    );
    assert!(difference(&d, "shear_modulus_pa") < 1e-8, "{d}");
}

#[test]
fn cantilever_elastica_agrees() {
    let d = compare_ok(
        "validation/line_cantilever_im7.toml",
        &["tip_deflection_m", "tip_rotation_rad"],
    );
    assert!(difference(&d, "tip_deflection_m") < 1e-3, "{d}");
    assert!(difference(&d, "tip_rotation_rad") < 1e-3, "{d}");
}

/// The frictional twisted yarn: the grip force and the initial modulus of the sphere chains
/// with granular contact agree with the beams with line contact within 1 %.
#[test]
fn yarn_tension_with_contact_and_friction_agrees() {
    let d = compare_ok(
        "studies/compare_yarn_twisted_im7.toml",
        &[
            "yarn_force_n",
            "yarn_modulus_pa",
            "secant_modulus_pa",
            "active_contacts",
        ],
    );
    assert!(difference(&d, "yarn_force_n") < 1e-2, "{d}");
    assert!(difference(&d, "yarn_modulus_pa") < 1e-2, "{d}");
}

/// Conductivity of a contact-free fiber: rods with the same constant-volume law on both
/// representations, so lines and particles agree to round-off (and give k).
#[test]
fn conductivity_compares_and_agrees_without_contacts() {
    let differences = compare_ok(
        "validation/conductivity_single_chain_im7.toml",
        &[
            "conductivity_w_per_mk",
            "conductivity_ratio_to_area_average",
        ],
    );
    for key in [
        "conductivity_w_per_mk",
        "conductivity_ratio_to_area_average",
    ] {
        assert!(difference(&differences, key) < 1e-9, "{key}: {differences}");
    }
}
