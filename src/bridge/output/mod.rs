//! What a study hands back and the result files: the summary and history ([`report`]), the
//! result folder written whole ([`files`]), VTK XML PolyData frames and collections for ParaView,
//! LAMMPS text dumps for OVITO, and PNG/SVG plots of a study's history.
//!
//! This module depends on nothing else in the crate: every writer takes plain data (slices of
//! numbers, column names) and writes files. A study or the CLI converts its own model state into
//! these inputs; `notes/output.md` shows how for a line run, a particle run and a conductivity
//! run.
//!
//! | file | writer |
//! |---|---|
//! | `summary.json`, `history.csv`, extra files | [`files::write_result_folder`] |
//! | `*.vtp` (one frame) | [`vtk::write_vtp`], frames built by [`frames::line_frame`], [`frames::contact_points`], [`frames::particle_frame`] |
//! | `*.pvd` (a run as an animation) | [`vtk::write_pvd`], or [`vtk::VtpSeries`] that writes both |
//! | LAMMPS `dump custom` / `dump local` text | [`lammps_dump::AtomDump`], [`lammps_dump::BondDump`] |
//! | `*.png` + `*.svg` plots | [`plot::plot_curves`], [`plot::plot_per_fiber`], [`plot::default_plots`] |
//!
//! Every writer refuses non-finite numbers and arrays of the wrong length with an
//! [`OutputError`] that names the array; none of them panics on bad input.

pub mod files;
pub mod frames;
pub mod lammps_dump;
pub mod plot;
pub mod report;
pub mod vtk;

use std::path::{Path, PathBuf};

/// Why an output file was not written. The message names the array or column at fault.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An array has a different number of entries than the thing it describes.
    #[error("{array} has {found} entries, expected {expected} (one per {per})")]
    Length {
        array: String,
        found: usize,
        expected: usize,
        /// What each entry stands for: "point", "cell", "atom", "history column", ...
        per: String,
    },
    /// A NaN or infinity: fibermech never writes one.
    #[error("{array}: entry {index} is {value}; only finite numbers are written")]
    NonFinite {
        array: String,
        index: usize,
        value: f64,
    },
    /// Anything else wrong with the input (bad index, bad name, unordered times, ...).
    #[error("{what}: {message}")]
    Invalid { what: String, message: String },
    /// The file system refused.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The plotting library failed to draw or encode a picture.
    #[error("cannot draw {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

impl OutputError {
    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> OutputError {
        OutputError::Invalid {
            what: what.into(),
            message: message.into(),
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Checks that `array` has `expected` entries.
pub(crate) fn check_length(
    array: &str,
    found: usize,
    expected: usize,
    per: &str,
) -> Result<(), OutputError> {
    if found == expected {
        Ok(())
    } else {
        Err(OutputError::Length {
            array: array.to_string(),
            found,
            expected,
            per: per.to_string(),
        })
    }
}

/// Checks that every value is finite; the error names `array` and the first bad entry.
pub(crate) fn check_finite<'a>(
    array: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), OutputError> {
    match values.into_iter().enumerate().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((index, &value)) => Err(OutputError::NonFinite {
            array: array.to_string(),
            index,
            value,
        }),
    }
}

/// Writes `bytes` to `path`, creating the parent folder if needed.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| OutputError::io(parent, e))?;
    }
    std::fs::write(path, bytes).map_err(|e| OutputError::io(path, e))
}
