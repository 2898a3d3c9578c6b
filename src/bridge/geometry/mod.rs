//! Shared fiber geometry: the one description of fibers that both representations are built from.
//!
//! A [`FiberSet`] holds fibers as centerline polylines (SI units, metres) with a radius, a material
//! name and an optional initial twist of the material frame. Generators (straight fibers, yarns,
//! weaves) write `FiberSet`s; `bridge` converts them into a line (beam) model or a particle model.
//!
//! A [`ParticleSet`] is the other kind of geometry: spheres in a periodic box with the pairs
//! bonded between them (the resin network, [`resin_network`]). It has no fibers and only a
//! particle model; its conversion into one, with the bond constants calibrated on the dense
//! network (issue 14 item 4), is not written yet.

pub mod infusion;
pub mod overlap;
pub mod packing;
pub mod resin_network;
pub mod spec;
pub mod texgen;
pub mod weave;
pub mod weave3d;
pub mod weave3d_defects;
pub mod weave_defects;
pub mod yarn;

use crate::math::vector::{norm, sub, unit};
use serde::{Deserialize, Serialize};
use std::fmt;

/// One fiber: a centerline polyline with a circular cross-section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fiber {
    /// Centerline points x₀ … x_n (m), at least two, no two consecutive points equal.
    pub points: Vec<[f64; 3]>,
    /// Radius r (m), > 0.
    pub radius: f64,
    /// Material name, one of the case file's `[[material]]` entries.
    pub material: String,
    /// Initial twist of the material frame (rad, total from the first to the last segment),
    /// distributed uniformly along the arc length. A stress-free reference: the beam model
    /// takes the initial frames as its rest state.
    #[serde(default)]
    pub twist: f64,
}

/// Largest coordinate magnitude (m) of a centerline point: beyond it the input is not in metres.
pub const MAX_COORDINATE: f64 = 1e6;

/// Largest fiber length / radius: a more slender fiber has no solvable beam or chain model (a
/// radius in the wrong unit).
pub const MAX_SLENDERNESS: f64 = 1e9;

/// A set of fibers: the shared geometry of one study.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiberSet {
    pub fibers: Vec<Fiber>,
}

/// A periodic box: the corner `lo`, the edge lengths and, for a triclinic box, the tilt
/// factors [xy, xz, yz] (m; LAMMPS's convention, [`crate::particle::neighbor::Domain`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Box3 {
    pub lo: [f64; 3],
    pub length: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<[f64; 3]>,
}

/// Spheres in a periodic box and the bonded pairs: a geometry made of particles, not fibers.
/// Positions are not wrapped into the box; every pair vector is meant in its minimum image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSet {
    /// Sphere centres (m).
    pub positions: Vec<[f64; 3]>,
    /// Sphere radii (m).
    pub radii: Vec<f64>,
    /// Material name of every sphere and bond, one of the case file's `[[material]]` entries.
    pub material: String,
    /// The periodic box.
    pub periodic_box: Box3,
    /// Bonded pairs (i < j).
    pub bonds: Vec<[usize; 2]>,
}

impl ParticleSet {
    /// The periodic domain of the set, as the particle model uses it.
    pub fn domain(&self) -> crate::particle::neighbor::Domain {
        let b = &self.periodic_box;
        crate::particle::neighbor::Domain {
            tilt: b.tilt,
            ..crate::particle::neighbor::Domain::periodic(b.lo, b.length)
        }
    }

    /// Number of bonds of each particle.
    pub fn bonds_per_particle(&self) -> Vec<usize> {
        let mut count = vec![0usize; self.positions.len()];
        for &[a, b] in &self.bonds {
            count[a] += 1;
            count[b] += 1;
        }
        count
    }
}

/// A geometry that fails validation: which fiber, which field, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryError {
    pub fiber: usize,
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "fiber {}: `{}`: {}",
            self.fiber, self.field, self.message
        )
    }
}

impl std::error::Error for GeometryError {}

impl Fiber {
    /// Number of segments (points − 1).
    pub fn segments(&self) -> usize {
        self.points.len().saturating_sub(1)
    }

    /// Arc length of the centerline (m).
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| norm(sub(w[1], w[0]))).sum()
    }
}

impl FiberSet {
    /// Total number of centerline points over all fibers.
    pub fn point_count(&self) -> usize {
        self.fibers.iter().map(|f| f.points.len()).sum()
    }

    /// Checks finite numbers, radius > 0, ≥ 2 points, no zero-length or duplicate consecutive
    /// points, and that each material is in `known_materials`.
    pub fn validate(&self, known_materials: &[&str]) -> Result<(), GeometryError> {
        if self.fibers.is_empty() {
            return Err(GeometryError {
                fiber: 0,
                field: "fibers",
                message: "the geometry has no fibers".into(),
            });
        }
        for (i, fiber) in self.fibers.iter().enumerate() {
            let err = |field: &'static str, message: String| GeometryError {
                fiber: i,
                field,
                message,
            };
            if !(fiber.radius.is_finite() && fiber.radius > 0.0) {
                return Err(err(
                    "radius",
                    format!("must be a finite number > 0 (m), got {}", fiber.radius),
                ));
            }
            if !fiber.twist.is_finite() {
                return Err(err(
                    "twist",
                    format!("must be finite (rad), got {}", fiber.twist),
                ));
            }
            if fiber.points.len() < 2 {
                return Err(err(
                    "points",
                    format!(
                        "a fiber needs at least 2 points, got {}",
                        fiber.points.len()
                    ),
                ));
            }
            if let Some((k, _)) = fiber
                .points
                .iter()
                .enumerate()
                .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
            {
                return Err(err(
                    "points",
                    format!("point {k} has a non-finite coordinate"),
                ));
            }
            if let Some((k, p)) = fiber
                .points
                .iter()
                .enumerate()
                .find(|(_, p)| p.iter().any(|c| c.abs() > MAX_COORDINATE))
            {
                return Err(err(
                    "points",
                    format!(
                        "point {k} is at {p:?} m, beyond {MAX_COORDINATE:e} m from the origin: \
                         give the coordinates in metres"
                    ),
                ));
            }
            let length = fiber.length();
            if length / fiber.radius > MAX_SLENDERNESS {
                return Err(err(
                    "radius",
                    format!(
                        "length / radius = {:.3e} ({length:e} m / {:e} m) exceeds \
                         {MAX_SLENDERNESS:e}: the fiber is too slender to model; check the unit \
                         of the radius (m)",
                        length / fiber.radius,
                        fiber.radius
                    ),
                ));
            }
            let min_length = 1e-9 * fiber.radius;
            for (k, w) in fiber.points.windows(2).enumerate() {
                if norm(sub(w[1], w[0])) <= min_length {
                    return Err(err(
                        "points",
                        format!("segment {k} (points {k} and {}) has zero length: remove the duplicate point", k + 1),
                    ));
                }
            }
            if !known_materials.contains(&fiber.material.as_str()) {
                return Err(err(
                    "material",
                    format!(
                        "unknown material `{}`; define it in a [[material]] table (known: {})",
                        fiber.material,
                        known_materials.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Writes a `FiberSet` as JSON (`{"fibers": [{points, radius, material, twist}]}`), the format
/// that `[geometry] kind = "file"` reads back.
pub fn write_fibers_json(set: &FiberSet, path: &std::path::Path) -> Result<(), WriteFibersError> {
    let text = fibers_json(set)?;
    std::fs::write(path, text).map_err(|e| WriteFibersError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// A `FiberSet` as the JSON text of [`write_fibers_json`] (for a study's output files).
pub fn fibers_json(set: &FiberSet) -> Result<String, WriteFibersError> {
    serde_json::to_string(set).map_err(|e| WriteFibersError::Encode(e.to_string()))
}

/// Why a fiber file could not be written.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WriteFibersError {
    #[error("cannot encode the fibers: {0}")]
    Encode(String),
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// A straight fiber of `length` from `origin` along `direction` (normalised), cut into `segments`
/// equal segments.
pub fn straight_fiber(
    length: f64,
    radius: f64,
    direction: [f64; 3],
    origin: [f64; 3],
    segments: usize,
    material: &str,
) -> Fiber {
    let d = unit(direction);
    let points = (0..=segments)
        .map(|k| {
            let s = length * k as f64 / segments as f64;
            [
                origin[0] + s * d[0],
                origin[1] + s * d[1],
                origin[2] + s * d[2],
            ]
        })
        .collect();
    Fiber {
        points,
        radius,
        material: material.to_string(),
        twist: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_fiber_has_requested_length_and_segments() {
        let f = straight_fiber(1e-3, 2.6e-6, [0.0, 0.0, 2.0], [0.0; 3], 40, "IM7");
        assert_eq!(f.segments(), 40);
        assert!((f.length() - 1e-3).abs() < 1e-15);
        assert!((f.points[40][2] - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut set = FiberSet {
            fibers: vec![straight_fiber(1.0, 0.1, [1.0, 0.0, 0.0], [0.0; 3], 3, "A")],
        };
        assert!(set.validate(&["A"]).is_ok());
        assert_eq!(set.validate(&["B"]).unwrap_err().field, "material");
        set.fibers[0].radius = -1.0;
        assert_eq!(set.validate(&["A"]).unwrap_err().field, "radius");
        set.fibers[0].radius = 0.1;
        set.fibers[0].points[2] = set.fibers[0].points[1];
        let e = set.validate(&["A"]).unwrap_err();
        assert_eq!(e.field, "points");
        assert!(e.message.contains("zero length"));
        set.fibers[0].points[2] = [f64::NAN, 0.0, 0.0];
        assert!(set
            .validate(&["A"])
            .unwrap_err()
            .message
            .contains("non-finite"));
    }
}
