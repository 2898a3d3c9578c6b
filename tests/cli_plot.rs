//! `fibermech plot DIR` through the CLI: a torsion run's history becomes a moment–twist plot (PNG
//! and SVG), a missing folder is an error naming the file, and nothing is written for it.

use std::path::Path;
use std::process::Command;

fn fibermech() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fibermech"))
}

#[test]
fn a_run_folder_is_plotted() {
    let dir = std::env::temp_dir().join(format!("fibermech_cli_plot_{}", std::process::id()));
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/line_torsion_im7.toml");
    let run = fibermech()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let plot = fibermech().arg("plot").arg(&dir).output().unwrap();
    assert!(
        plot.status.success(),
        "{}",
        String::from_utf8_lossy(&plot.stderr)
    );
    let png = std::fs::read(dir.join("moment_rotation.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 5_000, "a real picture, not an empty canvas");
    let svg = std::fs::read_to_string(dir.join("moment_rotation.svg")).unwrap();
    assert!(svg.contains("reaction moment (N·m)") && svg.contains("rotation (rad)"));
    std::fs::remove_dir_all(&dir).unwrap();

    let missing = fibermech().arg("plot").arg(&dir).output().unwrap();
    assert!(!missing.status.success());
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(stderr.contains("history.csv"), "{stderr}");
    assert!(!dir.exists());
}
