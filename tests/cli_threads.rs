//! Results do not depend on the thread count: a frictional contact case (the pull-out pair of
//! the validation suite) run through the CLI with 1 and with 2 threads writes byte-identical
//! `summary.json` and `history.csv`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(threads: usize, out: &Path) {
    let case =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/yarn_pullout_friction_im7.toml");
    let status = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .env("RAYON_NUM_THREADS", threads.to_string())
        .arg("run")
        .arg(case)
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

#[test]
fn contact_case_is_identical_on_one_and_two_threads() {
    let base: PathBuf =
        std::env::temp_dir().join(format!("fibermech_cli_threads_{}", std::process::id()));
    let (one, two) = (base.join("one"), base.join("two"));
    run(1, &one);
    run(2, &two);
    for file in ["summary.json", "history.csv"] {
        let a = std::fs::read(one.join(file)).unwrap();
        let b = std::fs::read(two.join(file)).unwrap();
        assert!(a == b, "{file} differs between 1 and 2 threads");
    }
    std::fs::remove_dir_all(&base).unwrap();
}
