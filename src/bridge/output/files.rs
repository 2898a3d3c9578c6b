//! The result folder of a run: `summary.json`, `history.csv` and the study's extra files, written
//! into a fresh folder beside the target and renamed into place only when everything is written.
//! A successful run never leaves files of an earlier run beside its own; a failed run (or a
//! failed write) leaves the earlier results untouched.

use super::report::StudyOutput;
use std::path::{Path, PathBuf};

/// A result folder that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write the results to {}: {action}: {source}", dir.display())]
pub struct OutputError {
    pub dir: PathBuf,
    pub action: String,
    pub source: std::io::Error,
}

/// Writes `out` as the folder `dir` (replacing an earlier one whole).
pub fn write_result_folder(out: &StudyOutput, dir: &Path) -> Result<(), OutputError> {
    let fail = |action: String| {
        let dir = dir.to_path_buf();
        move |source| OutputError {
            dir,
            action,
            source,
        }
    };
    let name = dir
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(fail(format!("create {}", parent.display())))?;
    let fresh = parent.join(format!(".{name}.new-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&fresh);
    std::fs::create_dir(&fresh).map_err(fail(format!("create {}", fresh.display())))?;
    let written = write_files(out, &fresh);
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&fresh);
        return Err(OutputError {
            dir: dir.to_path_buf(),
            action: e.0,
            source: e.1,
        });
    }
    // Swap: the earlier folder aside, the fresh one in, the earlier one removed.
    let earlier = parent.join(format!(".{name}.old-{}", std::process::id()));
    let had_earlier = dir.exists();
    if had_earlier {
        std::fs::rename(dir, &earlier).map_err(fail(format!(
            "move the earlier results aside to {}",
            earlier.display()
        )))?;
    }
    if let Err(source) = std::fs::rename(&fresh, dir) {
        if had_earlier {
            let _ = std::fs::rename(&earlier, dir);
        }
        let _ = std::fs::remove_dir_all(&fresh);
        return Err(OutputError {
            dir: dir.to_path_buf(),
            action: "move the new results into place".into(),
            source,
        });
    }
    if had_earlier {
        let _ = std::fs::remove_dir_all(&earlier);
    }
    Ok(())
}

/// summary.json, history.csv and the extra files into `dir`; an error is (what, why).
fn write_files(out: &StudyOutput, dir: &Path) -> Result<(), (String, std::io::Error)> {
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| (format!("write {}", path.display()), e))
    };
    let summary = serde_json::to_string_pretty(&out.summary)
        .map_err(|e| ("encode summary.json".to_string(), std::io::Error::other(e)))?;
    write("summary.json", &summary)?;
    write("history.csv", &out.history.to_csv())?;
    for (name, text) in &out.files {
        write(name, text)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_run_replaces_the_whole_folder() {
        let base = std::env::temp_dir().join(format!("fibermech_files_{}", std::process::id()));
        let dir = base.join("run");
        let mut first = StudyOutput::default();
        first.set("a", 1.0);
        first.files.push(("fiber_state.csv".into(), "x\n".into()));
        write_result_folder(&first, &dir).unwrap();
        assert!(dir.join("fiber_state.csv").exists());
        let mut second = StudyOutput::default();
        second.count("b", 2);
        write_result_folder(&second, &dir).unwrap();
        assert!(
            !dir.join("fiber_state.csv").exists(),
            "earlier file left behind"
        );
        let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        assert!(summary.contains("\"b\": 2"), "{summary}");
        let leftovers: Vec<_> = std::fs::read_dir(&base).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary folders left: {leftovers:?}");
        std::fs::remove_dir_all(&base).unwrap();
    }
}
