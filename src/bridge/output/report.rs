//! What a study hands back: a summary (flat JSON object, the keys the issues name) and a history
//! table (one row per step), written as `summary.json` and `history.csv` ([`super::files`]).
//!
//! The output contract: a summary starts with `case`, `representation` and `test` (added by
//! `study::run_case`), then the study's own keys in the order it sets them; counts are JSON
//! integers ([`StudyOutput::count`]); history columns that hold counts ([`COUNT_COLUMNS`]) are
//! written as integers.

use super::OutputError;
use serde_json::{Map, Value};

/// History columns shared by the mechanical tests of both representations.
pub const HISTORY_COLUMNS: [&str; 8] = [
    "step",
    "load_parameter",
    "displacement_m",
    "rotation_rad",
    "reaction_force_n",
    "reaction_moment_nm",
    "energy_j",
    "iterations",
];

/// History columns that hold counts, written as integers.
pub const COUNT_COLUMNS: [&str; 4] = ["step", "iterations", "broken", "dynamic"];

/// A table of named columns, one row per step; every row has one value per column.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl History {
    pub fn new(columns: &[&str]) -> History {
        History {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; panics only on a programming error (row length ≠ column count).
    pub fn push(&mut self, row: Vec<f64>) {
        assert_eq!(
            row.len(),
            self.columns.len(),
            "history row does not match its columns"
        );
        self.rows.push(row);
    }

    /// The values of one column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Reads the CSV text of [`History::to_csv`] (`name` for errors); an error names the line and
    /// what is wrong.
    pub fn from_csv(text: &str, name: &str) -> Result<History, OutputError> {
        let bad = |message: String| OutputError::invalid(name, message);
        let mut lines = text.lines();
        let header = lines
            .next()
            .ok_or_else(|| bad("empty file: no header line".into()))?;
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let row = line
                .split(',')
                .map(|cell| cell.trim().parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
                .map_err(|e| bad(format!("line {}: not a number ({e})", k + 2)))?;
            if row.len() != columns.len() {
                return Err(bad(format!(
                    "line {}: {} values for {} columns",
                    k + 2,
                    row.len(),
                    columns.len()
                )));
            }
            rows.push(row);
        }
        Ok(History { columns, rows })
    }

    /// Every value finite, else an error naming the column and the row (history.csv never holds
    /// a NaN or an infinity).
    pub fn check_finite(&self) -> Result<(), OutputError> {
        for (k, name) in self.columns.iter().enumerate() {
            super::check_finite(
                &format!("history.csv column `{name}` (row index)"),
                self.rows.iter().map(|r| &r[k]),
            )?;
        }
        Ok(())
    }

    /// CSV text with a header line; numbers in full precision, counts as integers.
    pub fn to_csv(&self) -> String {
        let counts: Vec<bool> = self
            .columns
            .iter()
            .map(|c| COUNT_COLUMNS.contains(&c.as_str()))
            .collect();
        let mut out = self.columns.join(",");
        out.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row
                .iter()
                .zip(&counts)
                .map(|(v, &count)| {
                    if count && v.fract() == 0.0 && v.abs() < 9.0e15 {
                        format!("{}", *v as i64)
                    } else {
                        format!("{v:e}")
                    }
                })
                .collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }
}

/// The result of one study.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyOutput {
    /// Flat summary: named scalars, plus arrays/objects where an issue asks for them.
    pub summary: Map<String, Value>,
    pub history: History,
    /// Extra files to write next to summary.json (file name, contents), e.g. fiber states.
    pub files: Vec<(String, String)>,
}

impl StudyOutput {
    /// Sets a numeric summary value.
    pub fn set(&mut self, key: &str, value: f64) {
        self.summary.insert(key.to_string(), Value::from(value));
    }

    /// Sets a count (a JSON integer).
    pub fn count(&mut self, key: &str, value: usize) {
        self.summary
            .insert(key.to_string(), Value::from(value as u64));
    }

    /// A numeric summary value.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.summary.get(key).and_then(Value::as_f64)
    }
}

/// Why a study stopped: bad input (the user's fix) or a solver failure (what did not converge).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// The case cannot be built as given; the message names the field and the fix.
    #[error("invalid input: {0}")]
    Input(String),
    /// A converged state that is not physical (a strain beyond 100 %, a fiber thrown far away):
    /// the load is too large; `study::run_case` names the study's load key.
    #[error("invalid input: {0}")]
    Unphysical(String),
    /// The solver failed (did not converge, non-finite state); the message says where and why.
    #[error("solver failed: {0}")]
    Solver(String),
    /// Frames or dumps written during the run could not be written.
    #[error("writing results: {0}")]
    Output(String),
}
