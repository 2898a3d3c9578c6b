//! Results do not depend on the thread count: a frictional contact case (the pull-out pair of
//! the validation suite) run through the CLI with 1 and with 2 threads writes byte-identical
//! `summary.json`, `history.csv` and VTK frames (`--vtk`: fibers and contact points).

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
        .arg("--vtk")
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
    let files = |dir: &Path| {
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join("vtk"))
            .unwrap()
            .map(|e| PathBuf::from("vtk").join(e.unwrap().file_name()))
            .collect();
        names.extend(["summary.json", "history.csv"].map(PathBuf::from));
        names.sort();
        names
    };
    let names = files(&one);
    assert_eq!(names, files(&two));
    assert!(
        names.iter().any(|n| n.ends_with("contacts_0002.vtp")),
        "{names:?}"
    );
    for file in &names {
        let a = std::fs::read(one.join(file)).unwrap();
        let b = std::fs::read(two.join(file)).unwrap();
        assert!(a == b, "{} differs between 1 and 2 threads", file.display());
    }
    std::fs::remove_dir_all(&base).unwrap();
}
