//! Fiber geometry → the line (beam) representation: one beam per fiber, nodes at the centerline
//! points, the material's E, G and ρ on a solid circular section of the fiber's radius.

use super::geometry::FiberSet;
use super::report::StudyError;
use crate::case::Case;
use crate::line::model::{BeamModel, BeamState, Section};

/// Builds the beam model of `fibers` with the materials of `case`.
pub fn beam_model(case: &Case, fibers: &FiberSet) -> Result<(BeamModel, BeamState), StudyError> {
    let mut input = Vec::with_capacity(fibers.fibers.len());
    for fiber in &fibers.fibers {
        let m = case
            .material(&fiber.material)
            .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", fiber.material)))?;
        let section = Section {
            radius: fiber.radius,
            youngs_modulus: m.youngs_modulus,
            shear_modulus: m.shear_modulus,
            density: m.density,
        };
        input.push((fiber.points.clone(), section, fiber.twist));
    }
    Ok(BeamModel::new(&input))
}
