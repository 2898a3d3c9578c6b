//! Newton settings, the report of a converged step, and why a step or a solve failed.

use crate::line::contact::assembly::ContactError;
use crate::line::sparse::{Factorization, LinearSolveError};
use std::fmt;

/// Newton settings (the case file's `[line]` table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSettings {
    pub force_tolerance: f64,
    pub energy_tolerance: f64,
    pub max_iterations: usize,
    pub max_step_cuts: usize,
}

/// Why an evaluation, a predictor or a change of loading failed (inside a step the message
/// becomes that of the [`SolveError`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("axis-pull entry outside the tangent pattern")]
    AxisPullOutsidePattern,
    #[error("contact entry outside the tangent pattern")]
    ContactOutsidePattern,
    #[error("{0}")]
    Contact(ContactError),
    #[error("{0}")]
    LinearSolve(LinearSolveError),
    #[error("a new loading stage must hold and prescribe the same DOFs as the last one")]
    StageChangesConstraints,
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveError {
    pub lambda: f64,
    pub message: String,
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at load factor {:.6}: {}", self.lambda, self.message)
    }
}

impl std::error::Error for SolveError {}

/// What one converged load step reports.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    pub lambda: f64,
    pub iterations: usize,
    pub cuts: usize,
    pub energy: f64,
    pub factorization: Factorization,
}
