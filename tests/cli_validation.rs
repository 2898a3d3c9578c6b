//! End to end through the CLI: `fibermech validate --json` runs every validation case, and each
//! check must pass with its relative error within the tolerance in its case file.

use std::process::Command;

fn fibermech() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fibermech"))
}

#[test]
fn validation_suite_passes_through_the_cli() {
    let out = fibermech()
        .args(["validate", "--json", "--dir"])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/validation"))
        .output()
        .unwrap();
    let table: Vec<serde_json::Value> =
        serde_json::from_slice(&out.stdout).expect("validate --json prints a JSON table");
    assert!(
        table.len() >= 8,
        "expected the line cases at least, got {} rows",
        table.len()
    );
    for row in &table {
        let err = row["relative_error"].as_f64().unwrap_or(f64::NAN);
        let tol = row["tolerance"].as_f64().unwrap();
        assert!(
            row["pass"].as_bool().unwrap() && err <= tol,
            "failed check: {row}"
        );
    }
    assert!(out.status.success());
}
