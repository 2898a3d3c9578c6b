//! End to end through the CLI: `fibermech validate --json CASE` runs each validation case, one
//! test per case (so the harness runs them in parallel), and each check must pass with its
//! relative error within the tolerance in its case file. A last test checks that every case file
//! in `validation/` has its test here.

use std::path::Path;
use std::process::Command;

fn validate(case: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join(format!("{case}.toml"));
    let out = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(["validate", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    let table: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "validate --json prints a JSON table ({e}); stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(!table.is_empty(), "{case}: no checks");
    for row in &table {
        let err = row["relative_error"].as_f64().unwrap_or(f64::NAN);
        let tol = row["tolerance"].as_f64().unwrap();
        assert!(
            row["pass"].as_bool().unwrap() && err <= tol,
            "failed check: {row}"
        );
    }
    assert!(out.status.success(), "{case}: exit {:?}", out.status);
}

macro_rules! validation_cases {
    ($($case:ident),* $(,)?) => {
        $(
            #[test]
            fn $case() {
                validate(stringify!($case));
            }
        )*

        /// Every case file in validation/ is one of the tests above.
        #[test]
        fn every_validation_case_has_a_test() {
            let listed = [$(stringify!($case)),*];
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation");
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_some_and(|e| e == "toml") {
                    let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
                    assert!(
                        listed.contains(&stem.as_str()),
                        "validation/{stem}.toml has no test in tests/cli_validation.rs: add it to the list"
                    );
                }
            }
        }
    };
}

validation_cases!(
    ablation_normal_fibers_im7,
    ablation_parallel_fibers_im7,
    ablation_tilted_fiber_im7,
    capstan_2pi_mu01_im7,
    capstan_pi_mu03_im7,
    conductivity_chain_tension_im7,
    conductivity_explicit_chain_im7,
    conductivity_single_chain_im7,
    conductivity_yarn7_helix_kynol,
    conductivity_yarn7_straight_kynol,
    conductivity_yarn7_twisted_kynol,
    contact_press_crossed_im7,
    contact_press_parallel_im7,
    damage_contact_yarn_tension_im7,
    damage_tension_im7,
    damage_tension_im7_40,
    damage_tension_im7_80,
    damage_three_point_bending_im7,
    damage_yarn_tension_im7,
    line_cantilever_im7,
    line_conductivity_crossed_im7,
    line_conductivity_single_fiber_im7,
    line_conductivity_strained_im7,
    line_conductivity_yarn7_helix_kynol,
    line_conductivity_yarn7_twisted_kynol,
    line_tension_im7,
    line_three_point_bending_im7,
    line_torsion_im7,
    particle_bending_im7,
    particle_cantilever_im7,
    particle_tension_im7,
    particle_torsion_im7,
    resin_dense_conductivity_phenolic,
    infused_straight_fiber_phenolic,
    infused_stiffness_straight_fiber_phenolic,
    resin_dense_shear_phenolic,
    resin_dense_simple_shear_phenolic,
    resin_dense_tension_phenolic,
    weave_compression_fiber_line_im7,
    weave_compression_fiber_particle_im7,
    yarn_pullout_friction_im7,
    yarn_tension_twisted_im7,
);
