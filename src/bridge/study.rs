//! Dispatch: a case file's representation and test kind choose the study that runs it.

use super::conductivity::run_conductivity;
use super::contact_tests::{run_capstan, run_contact_press};
use super::line_tests::run_line_test;
use super::report::{StudyError, StudyOutput};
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
    if let TestSpec::Conductivity(_) = case.test {
        return run_conductivity(case, &fibers);
    }
    match (&case.test, case.representation) {
        (TestSpec::Capstan(t), Representation::Line) => {
            return run_capstan(case, t, &fibers, progress)
        }
        (TestSpec::ContactPress(t), Representation::Line) => {
            return run_contact_press(case, t, &fibers, progress)
        }
        _ => {}
    }
    match case.representation {
        Representation::Line => run_line_test(case, &fibers, progress),
        Representation::Particle => Err(StudyError::Input(
            "representation = \"particle\" is not available in this build".into(),
        )),
    }
}
