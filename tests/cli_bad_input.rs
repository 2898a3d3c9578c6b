//! Bad input through the CLI: a clear error naming the file and the field, a non-zero exit, no
//! panic, and no earlier result file overwritten.

use std::path::PathBuf;
use std::process::Command;

const BASE: &str = r#"name = "bad"
representation = "line"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
[geometry]
kind = "straight_fiber"
length = 1.0e-3
radius = 2.6e-6
segments = 20
material = "IM7"
[test]
kind = "cantilever"
tip_force = 1e-6
steps = 4
"#;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fibermech_bad_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `fibermech run` on `text`; returns (exit success, stderr) and checks that an existing
/// summary.json in the output folder is left untouched.
fn run_case(name: &str, text: &str) -> (bool, String, PathBuf) {
    let dir = scratch(name);
    let case = dir.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "previous").unwrap();
    let result = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{stderr}");
    if !result.status.success() {
        assert_eq!(
            std::fs::read_to_string(out.join("summary.json")).unwrap(),
            "previous",
            "a failed run overwrote the summary"
        );
    }
    (result.status.success(), stderr, case)
}

fn expect_error(name: &str, text: &str, words: &[&str]) {
    let (ok, stderr, case) = run_case(name, text);
    assert!(!ok, "{name}: expected failure, stderr: {stderr}");
    assert!(
        stderr.contains(&case.display().to_string()),
        "{name}: error does not name the file: {stderr}"
    );
    for w in words {
        assert!(
            stderr.contains(w),
            "{name}: error does not mention `{w}`: {stderr}"
        );
    }
}

#[test]
fn the_base_case_runs() {
    let (ok, stderr, _) = run_case("base", BASE);
    assert!(ok, "{stderr}");
}

#[test]
fn unknown_key_is_named() {
    expect_error(
        "unknown",
        &BASE.replace("steps = 4", "steps = 4\ntip_forse = 2.0"),
        &["tip_forse"],
    );
}

#[test]
fn negative_radius_is_named() {
    expect_error(
        "radius",
        &BASE.replace("radius = 2.6e-6", "radius = -2.6e-6"),
        &["geometry.radius", "> 0"],
    );
}

#[test]
fn nan_is_named() {
    expect_error(
        "nan",
        &BASE.replace("tip_force = 1e-6", "tip_force = nan"),
        &["test.tip_force", "finite"],
    );
}

#[test]
fn missing_material_is_named() {
    expect_error(
        "material",
        &BASE.replace("material = \"IM7\"", "material = \"T300\""),
        &["geometry.material", "T300"],
    );
}

#[test]
fn malformed_file_is_reported() {
    expect_error(
        "malformed",
        &BASE.replace("[test]", "[test"),
        &["malformed"],
    );
}

#[test]
fn zero_length_segment_in_a_fiber_file_is_named() {
    let dir = scratch("zero_length");
    let fibers = r#"{"fibers": [{"points": [[0,0,0],[1e-4,0,0],[1e-4,0,0],[2e-4,0,0]], "radius": 2.6e-6, "material": "IM7"}]}"#;
    std::fs::write(dir.join("fibers.json"), fibers).unwrap();
    let text = BASE.replace(
        "kind = \"straight_fiber\"\nlength = 1.0e-3\nradius = 2.6e-6\nsegments = 20\nmaterial = \"IM7\"",
        &format!("kind = \"file\"\npath = \"{}\"", dir.join("fibers.json").display()),
    );
    expect_error(
        "zero_length",
        &text,
        &["geometry.fibers[0].points", "zero length"],
    );
}

#[test]
fn a_load_that_cannot_converge_is_a_clear_error() {
    // α = F L²/(E I) = 1e4 in one step, with almost no room to cut the step
    let ei = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(4) / 4.0;
    let text = BASE
        .replace(
            "tip_force = 1e-6",
            &format!("tip_force = {}", 1e4 * ei / 1e-6),
        )
        .replace("steps = 4", "steps = 1")
        + "[line]\nmax_iterations = 4\nmax_step_cuts = 1\n";
    expect_error("diverge", &text, &["did not converge"]);
}

#[test]
fn bending_needs_a_centre_node() {
    let text = BASE.replace("segments = 20", "segments = 21").replace(
        "kind = \"cantilever\"\ntip_force = 1e-6",
        "kind = \"three_point_bending\"\ndeflection = 1e-5",
    );
    expect_error("odd", &text, &["geometry.segments", "even"]);
}

#[test]
fn bad_lateral_load_is_named() {
    for (name, value) in [("lateral_negative", "-1.0"), ("lateral_nan", "nan")] {
        let text = BASE.replace(
            "kind = \"cantilever\"\ntip_force = 1e-6",
            &format!("kind = \"yarn_tension\"\nstrain = 0.01\nlateral_load = {value}"),
        );
        expect_error(name, &text, &["test.lateral_load", "finite and >= 0"]);
    }
}
