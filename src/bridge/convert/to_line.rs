//! Fiber geometry → the line (beam) representation: one beam per fiber, nodes at the centerline
//! points, the material's E, G and ρ on a solid circular section of the fiber's radius.

use crate::bridge::case::{material_named, DamageLawKind, DamageSettings, Material};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::StudyError;
use crate::line::damage::{FailureLaw, Softening, StrainWeights};
use crate::line::model::{BeamModel, BeamState};
use crate::material::CircularSection;

/// Builds the beam model of `fibers` of `materials`.
pub fn beam_model(
    materials: &[Material],
    fibers: &FiberSet,
) -> Result<(BeamModel, BeamState), StudyError> {
    let mut input = Vec::with_capacity(fibers.fibers.len());
    for fiber in &fibers.fibers {
        let m = material_named(materials, &fiber.material)
            .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", fiber.material)))?;
        let section = CircularSection {
            radius: fiber.radius,
        };
        input.push((fiber.points.clone(), m.clone(), section, fiber.twist));
    }
    Ok(BeamModel::new(&input))
}

/// The failure law of each fiber from the `[damage]` table and the fibers' materials, and the
/// equivalent-strain weights; `None` without `[damage]`.
pub fn failure_laws(
    damage: Option<&DamageSettings>,
    materials: &[Material],
    fibers: &FiberSet,
) -> Result<Option<(Vec<FailureLaw>, StrainWeights)>, StudyError> {
    let Some(d) = damage else {
        return Ok(None);
    };
    let mut laws = Vec::with_capacity(fibers.fibers.len());
    for fiber in &fibers.fibers {
        let m = material_named(materials, &fiber.material)
            .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", fiber.material)))?;
        let strength = |key: &str| {
            m.tensile_strength.ok_or_else(|| {
                StudyError::Input(format!(
                    "`damage.{key}` is not given and material `{}` has no `tensile_strength` to derive it from: set one of them",
                    m.name
                ))
            })
        };
        let pi = std::f64::consts::PI;
        let r = fiber.radius;
        laws.push(match d.law {
            DamageLawKind::Bilinear | DamageLawKind::Exponential => FailureLaw::Cohesive {
                softening: if d.law == DamageLawKind::Bilinear {
                    Softening::Bilinear
                } else {
                    Softening::Exponential
                },
                onset_strain: match d.onset_strain {
                    Some(e) => e,
                    None => strength("onset_strain")? / m.youngs_modulus,
                },
                fracture_energy: d.fracture_energy.ok_or_else(|| {
                    StudyError::Input("`damage.fracture_energy` (J/m^2) is required".into())
                })?,
            },
            DamageLawKind::CriticalForce => FailureLaw::CriticalForce {
                axial_force: match d.critical_axial_force {
                    Some(n) => n,
                    None => strength("critical_axial_force")? * pi * r * r,
                },
                bending_moment: match d.critical_bending_moment {
                    Some(mb) => mb,
                    None => strength("critical_bending_moment")? * pi * r.powi(3) / 4.0,
                },
                twist_moment: d.critical_twist_moment.unwrap_or(f64::INFINITY),
            },
        });
    }
    let weights = StrainWeights {
        bending: d.bending_weight,
        twist: d.twist_weight,
    };
    Ok(Some((laws, weights)))
}
