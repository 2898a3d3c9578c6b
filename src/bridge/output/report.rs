//! What a study hands back: a summary (flat JSON object, the keys the issues name) and a history
//! table (one row per step), written by the CLI as `summary.json` and `history.csv`.

use serde_json::{Map, Value};
use std::fmt;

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

    /// CSV text with a header line; numbers in full precision.
    pub fn to_csv(&self) -> String {
        let mut out = self.columns.join(",");
        out.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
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

    /// A numeric summary value.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.summary.get(key).and_then(Value::as_f64)
    }
}

/// Why a study stopped: bad input (the user's fix) or a solver failure (what did not converge).
#[derive(Debug, Clone, PartialEq)]
pub enum StudyError {
    /// The case cannot be built as given; the message names the field and the fix.
    Input(String),
    /// The solver failed (did not converge, non-finite state); the message says where and why.
    Solver(String),
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StudyError::Input(m) => write!(f, "invalid input: {m}"),
            StudyError::Solver(m) => write!(f, "solver failed: {m}"),
        }
    }
}

impl std::error::Error for StudyError {}
