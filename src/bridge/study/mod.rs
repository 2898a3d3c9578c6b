//! Dispatch: a case file's representation and test kind choose the study that runs it.

use super::conductivity::run_conductivity;
use super::contact_tests::{run_capstan, run_contact_press};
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
    match (&case.test, case.representation) {
        (TestSpec::Conductivity(_), _) => run_conductivity(case, &fibers),
        (TestSpec::YarnTension(t), Representation::Line) => {
            run_yarn_tension(case, &fibers, t, progress)
        }
        (TestSpec::Capstan(t), Representation::Line) => run_capstan(case, t, &fibers, progress),
        (TestSpec::ContactPress(t), Representation::Line) => {
            run_contact_press(case, t, &fibers, progress)
        }
        (_, Representation::Line) => run_line_test(case, &fibers, progress),
        (_, Representation::Particle) => run_particle_study(case, &fibers, progress),
    }
}
