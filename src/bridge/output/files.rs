//! The result folder of a run: `summary.json`, `history.csv` and the study's extra files, written
//! into a fresh folder beside the target and renamed into place only when everything is written.
//! A successful run never leaves files of an earlier run beside its own; a failed run (or a
//! failed write) leaves the earlier results untouched.

use super::report::StudyOutput;
use super::OutputError;
use std::path::{Path, PathBuf};

/// Writes `out` as the folder `dir` (replacing an earlier one whole).
pub fn write_result_folder(out: &StudyOutput, dir: &Path) -> Result<(), OutputError> {
    ResultFolder::create(dir)?.commit(out)
}

/// A result folder being written: files go into a fresh folder beside the target (`.NAME.new-PID`)
/// during the run (frames, dumps), [`ResultFolder::commit`] adds the summary and history and
/// swaps it into place. Dropped without a commit (a failed run), the fresh folder is removed and
/// the earlier results stay as they were.
#[derive(Debug)]
pub struct ResultFolder {
    target: PathBuf,
    fresh: PathBuf,
    committed: bool,
}

impl ResultFolder {
    /// Starts writing the result folder `dir`.
    pub fn create(dir: &Path) -> Result<ResultFolder, OutputError> {
        let name = dir
            .file_name()
            .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| OutputError::io(&parent, e))?;
        let fresh = parent.join(format!(".{name}.new-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&fresh);
        std::fs::create_dir(&fresh).map_err(|e| OutputError::io(&fresh, e))?;
        Ok(ResultFolder {
            target: dir.to_path_buf(),
            fresh,
            committed: false,
        })
    }

    /// Where the run writes its files until the commit.
    pub fn path(&self) -> &Path {
        &self.fresh
    }

    /// Writes summary.json, history.csv and the extra files of `out`, then replaces the target
    /// folder with the fresh one.
    pub fn commit(self, out: &StudyOutput) -> Result<(), OutputError> {
        self.commit_with(|dir| write_files(out, dir))
    }

    /// Writes the folder's files with `write` (given the fresh folder), then replaces the target
    /// folder with the fresh one.
    pub fn commit_with(
        mut self,
        write: impl FnOnce(&Path) -> Result<(), OutputError>,
    ) -> Result<(), OutputError> {
        write(&self.fresh)?;
        let dir = &self.target;
        let parent = self.fresh.parent().expect("the fresh folder has a parent");
        let name = dir
            .file_name()
            .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        // Swap: the earlier folder aside, the fresh one in, the earlier one removed.
        let earlier = parent.join(format!(".{name}.old-{}", std::process::id()));
        let had_earlier = dir.exists();
        if had_earlier {
            std::fs::rename(dir, &earlier).map_err(|e| OutputError::io(dir, e))?;
        }
        if let Err(e) = std::fs::rename(&self.fresh, dir) {
            if had_earlier {
                let _ = std::fs::rename(&earlier, dir);
            }
            return Err(OutputError::io(dir, e));
        }
        self.committed = true;
        if had_earlier {
            let _ = std::fs::remove_dir_all(&earlier);
        }
        Ok(())
    }
}

impl Drop for ResultFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.fresh);
        }
    }
}

/// summary.json, history.csv and the extra files into `dir`.
fn write_files(out: &StudyOutput, dir: &Path) -> Result<(), OutputError> {
    out.history.check_finite()?;
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| OutputError::io(&path, e))
    };
    let summary = serde_json::to_string_pretty(&out.summary)
        .map_err(|e| OutputError::invalid("summary.json", e.to_string()))?;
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

    #[test]
    fn a_run_that_does_not_commit_leaves_the_earlier_folder() {
        let base =
            std::env::temp_dir().join(format!("fibermech_uncommitted_{}", std::process::id()));
        let dir = base.join("run");
        let mut first = StudyOutput::default();
        first.set("a", 1.0);
        write_result_folder(&first, &dir).unwrap();
        {
            let folder = ResultFolder::create(&dir).unwrap();
            std::fs::write(folder.path().join("frame.vtp"), "partial").unwrap();
        }
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        assert!(std::fs::read_to_string(dir.join("summary.json"))
            .unwrap()
            .contains("\"a\""));
        assert_eq!(
            std::fs::read_dir(&base).unwrap().count(),
            1,
            "fresh folder left behind"
        );
        std::fs::remove_dir_all(&base).unwrap();
    }
}
