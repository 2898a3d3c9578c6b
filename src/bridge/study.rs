//! Dispatch: a case file's representation and test kind choose the study that runs it.

use super::conductivity::run_conductivity;
use super::line_tests::run_line_test;
use super::particle_tests::run_particle_study;
use super::report::{StudyError, StudyOutput};
use super::yarn_tests::run_yarn_tension;
use crate::case::{Case, Representation, TestSpec};
use std::path::Path;

/// Runs a case end to end; `progress(step, steps)` is called after each load step.
pub fn run_case(
    case: &Case,
    case_path: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<StudyOutput, StudyError> {
    let fibers = case
        .fibers(case_path)
        .map_err(|e| StudyError::Input(e.to_string()))?;
    match &case.test {
        TestSpec::Conductivity(_) => return run_conductivity(case, &fibers),
        TestSpec::YarnTension(test) if case.representation == Representation::Line => {
            return run_yarn_tension(case, &fibers, test, progress)
        }
        _ => {}
    }
    match case.representation {
        Representation::Line => run_line_test(case, &fibers, progress),
        Representation::Particle => run_particle_study(case, &fibers, progress),
    }
}
