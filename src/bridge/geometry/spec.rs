//! The `[geometry]` table: how the fibers of a case are made, and building the checked
//! [`FiberSet`] from it (finite points, radii, known materials, no overlapping fibers).

use super::overlap::{worst_overlap_beyond, OVERLAP_TOLERANCE};
use super::resin_network::{ResinNetworkSpec, ResinNetworkSummary};
use super::texgen::{generate_texgen, ImportError, TexgenSpec};
use super::weave::{generate_weave, WeaveLayout, WeaveSpec};
use super::weave3d::{generate_weave3d, Weave3dSpec};
use super::yarn::{generate_yarn, YarnSpec};
use super::{straight_fiber, FiberSet, ParticleSet};
use crate::material::Material;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the fibers are made. In the case file the variant is the key `kind` of `[geometry]`
/// (`bridge::case` reads the table as the externally tagged variant, so errors name the key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum GeometrySpec {
    /// One straight fiber from `origin` along `direction`.
    StraightFiber {
        /// m
        length: f64,
        /// m
        radius: f64,
        segments: usize,
        material: String,
        /// Unit vector (normalised on load); default +x.
        #[serde(default = "default_direction")]
        direction: [f64; 3],
        /// m; default the origin.
        #[serde(default)]
        origin: [f64; 3],
    },
    /// Fibers read from a JSON or TOML file holding a `FiberSet` (`fibers = [{points, radius,
    /// material, twist}]`), the path relative to the case file.
    File {
        path: PathBuf,
        /// Overlap depths up to this fraction of the smaller radius count as contact (default
        /// [`OVERLAP_TOLERANCE`]): a deformed state (`weave_tighten`'s `deformed_fibers.json`)
        /// carries the contact penetrations of its solve.
        #[serde(default)]
        overlap_tolerance: Option<f64>,
    },
    /// A twisted, multi-ply, blended or stretch-broken yarn along z (keys: [`YarnSpec`]).
    Yarn(YarnSpec),
    /// A 2-D woven fabric: warp and weft yarns of fibers along crimped paths (keys:
    /// [`WeaveSpec`]).
    Weave(WeaveSpec),
    /// A 3-D woven fabric: warp and weft layers bound by binder yarns (keys: [`Weave3dSpec`]).
    Weave3d(Weave3dSpec),
    /// A textile read from a TexGen `.tg3` file: a 2-D weave's pattern cell or explicit yarns
    /// (keys: [`TexgenSpec`]).
    Texgen(TexgenSpec),
    /// Phenolic resin as a random bonded particle network in a periodic box (keys:
    /// [`ResinNetworkSpec`]): particles, not fibers ([`GeometrySpec::build_particles`]).
    ResinNetwork(ResinNetworkSpec),
}

fn default_direction() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// A geometry that cannot be built: the key below `geometry` (dotted, e.g. `radius` or
/// `fibers[3].points`; empty for the table as a whole) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`geometry.{field}`: {message}")]
pub struct GeometrySpecError {
    pub field: String,
    pub message: String,
}

impl GeometrySpec {
    /// The key checks that need no building: positive sizes, a usable direction.
    pub fn check(&self) -> Result<(), GeometrySpecError> {
        if let GeometrySpec::Weave(spec) = self {
            return spec.check().map_err(|e| error(&e.field, e.message));
        }
        if let GeometrySpec::Weave3d(spec) = self {
            return spec.check().map_err(|e| error(&e.field, e.message));
        }
        if let GeometrySpec::File {
            overlap_tolerance: Some(t),
            ..
        } = self
        {
            if !(t.is_finite() && (0.0..1.0).contains(t)) {
                return Err(error(
                    "overlap_tolerance",
                    format!(
                        "must be a fraction of the smaller radius in [0, 1) (the contact \
                         penetration accepted), got {t}"
                    ),
                ));
            }
        }
        if let GeometrySpec::ResinNetwork(spec) = self {
            return spec.check().map_err(|e| error(e.field, e.message));
        }
        let GeometrySpec::StraightFiber {
            length,
            radius,
            segments,
            direction,
            origin,
            ..
        } = self
        else {
            return Ok(());
        };
        for (field, value) in [("length", *length), ("radius", *radius)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(error(
                    field,
                    format!("must be a finite number > 0 (SI units), got {value}"),
                ));
            }
        }
        if *segments == 0 {
            return Err(error("segments", "must be at least 1".into()));
        }
        if origin.iter().any(|c| !c.is_finite()) {
            return Err(error(
                "origin",
                format!("must be finite (m), got {origin:?}"),
            ));
        }
        let norm = direction.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(error(
                "direction",
                "must be a non-zero finite vector".into(),
            ));
        }
        Ok(())
    }

    /// The size of the fiber set, known before building: (fibers, centerline points, the key
    /// that sets it); a lower bound for a yarn (breaks add points), `None` for a file.
    pub fn size(&self) -> Option<(f64, f64, &'static str)> {
        match self {
            GeometrySpec::StraightFiber { segments, .. } => {
                Some((1.0, *segments as f64 + 1.0, "segments"))
            }
            GeometrySpec::File { .. } | GeometrySpec::Texgen(_) => None,
            GeometrySpec::Yarn(spec) => Some(spec.size()),
            GeometrySpec::Weave(spec) => Some(spec.size()),
            GeometrySpec::Weave3d(spec) => Some(spec.size()),
            GeometrySpec::ResinNetwork(_) => None,
        }
    }

    /// Whether the geometry is made of particles (a [`ParticleSet`]) rather than fibers.
    pub fn is_particles(&self) -> bool {
        matches!(self, GeometrySpec::ResinNetwork(_))
    }

    /// Builds a particle geometry (a resin network) of `materials`, with its summary and its
    /// dense reference network bonded within `reference_bonding_radius` (default the
    /// network's own bonding radius); `None` for a fiber geometry. `geometry.packing_file` is
    /// relative to `case_dir`.
    pub fn build_particles(
        &self,
        materials: &[Material],
        reference_bonding_radius: Option<f64>,
        case_dir: &Path,
    ) -> Result<Option<(ParticleSet, ResinNetworkSummary, ParticleSet)>, GeometrySpecError> {
        let GeometrySpec::ResinNetwork(spec) = self else {
            return Ok(None);
        };
        // The packing file relative to the case file.
        let spec = &ResinNetworkSpec {
            packing_file: spec.packing_file.as_ref().map(|p| case_dir.join(p)),
            ..spec.clone()
        };
        let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let resin = materials
            .iter()
            .find(|m| m.name == spec.material)
            .ok_or_else(|| {
                error(
                    "material",
                    format!(
                        "unknown material `{}`; define it in a [[material]] table (known: {})",
                        spec.material,
                        known.join(", ")
                    ),
                )
            })?;
        spec.build_with_reference(
            resin,
            reference_bonding_radius.unwrap_or(spec.bonding_radius),
        )
        .map(Some)
        .map_err(|e| error(e.field, e.message))
    }

    /// Builds and validates the fibers: finite points, radii and materials (one of `materials`),
    /// and no two fibers overlapping (see [`worst_overlap`]); file paths relative to `case_dir`.
    pub fn build(
        &self,
        case_dir: &Path,
        materials: &[&str],
    ) -> Result<FiberSet, GeometrySpecError> {
        self.build_with_layout(case_dir, materials)
            .map(|(set, _)| set)
    }

    /// [`GeometrySpec::build`], with the weave's layout (yarn of each fiber, yarn paths) for a
    /// weave; a particle geometry has no fibers (the empty set, see
    /// [`GeometrySpec::build_particles`]).
    pub fn build_with_layout(
        &self,
        case_dir: &Path,
        materials: &[&str],
    ) -> Result<(FiberSet, Option<WeaveLayout>), GeometrySpecError> {
        let mut layout = None;
        let set = match self {
            GeometrySpec::StraightFiber {
                length,
                radius,
                segments,
                material,
                direction,
                origin,
            } => FiberSet {
                fibers: vec![straight_fiber(
                    *length, *radius, *direction, *origin, *segments, material,
                )],
            },
            GeometrySpec::File { path, .. } => {
                load_fiber_set(&case_dir.join(path)).map_err(|e| error("path", e.to_string()))?
            }
            GeometrySpec::Yarn(spec) => {
                generate_yarn(spec).map_err(|e| error(e.field, e.message))?
            }
            GeometrySpec::Weave(spec) => {
                let (set, l) = generate_weave(spec).map_err(|e| error(&e.field, e.message))?;
                layout = Some(l);
                set
            }
            GeometrySpec::Weave3d(spec) => {
                let (set, l) = generate_weave3d(spec).map_err(|e| error(&e.field, e.message))?;
                layout = Some(l);
                set
            }
            GeometrySpec::Texgen(spec) => {
                let (set, l) = generate_texgen(spec, case_dir).map_err(|e| match e {
                    ImportError::File(e) => error("path", e.to_string()),
                    ImportError::Key(e) => error(&e.field, e.message),
                })?;
                layout = Some(l);
                set
            }
            GeometrySpec::ResinNetwork(_) => return Ok((FiberSet::default(), None)),
        };
        set.validate(materials).map_err(|e| match self {
            GeometrySpec::File { .. } => {
                error(&format!("fibers[{}].{}", e.fiber, e.field), e.message)
            }
            _ => error(e.field, e.message),
        })?;
        let tolerance = match self {
            GeometrySpec::File {
                overlap_tolerance: Some(t),
                ..
            } => *t,
            _ => OVERLAP_TOLERANCE,
        };
        if let Some(o) = worst_overlap_beyond(&set, tolerance) {
            let hint = match self {
                GeometrySpec::Weave(w) | GeometrySpec::Weave3d(Weave3dSpec { yarns: w, .. }) => {
                    format!(
                    "; in a weave, yarn sections wider than about 2s/π = {:.4e} m (s the smaller \
                     spacing) dig into the crossing yarn near a crossing on the cosine path: lower \
                     yarn_width or raise the spacings",
                    2.0 * w.warp_spacing.min(w.weft_spacing) / std::f64::consts::PI
                )
                }
                _ => String::new(),
            };
            return Err(GeometrySpecError {
                field: String::new(),
                message: format!(
                    "fibers {} (segment {}) and {} (segment {}) overlap by {:.3e} m at \
                     ({:.4e}, {:.4e}, {:.4e}) m; move them apart (overlaps up to {} of the \
                     smaller radius count as contact; a deformed state read back may set \
                     geometry.overlap_tolerance){hint}",
                    o.fiber_a,
                    o.segment_a,
                    o.fiber_b,
                    o.segment_b,
                    o.depth,
                    o.point[0],
                    o.point[1],
                    o.point[2],
                    tolerance
                ),
            });
        }
        Ok((set, layout))
    }
}

fn error(field: &str, message: String) -> GeometrySpecError {
    GeometrySpecError {
        field: field.to_string(),
        message,
    }
}

/// A fiber file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FiberFileError {
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("malformed fiber file {}: {message}", path.display())]
    Malformed { path: PathBuf, message: String },
}

/// Reads a `FiberSet` from JSON (`.json`) or TOML (anything else).
pub fn load_fiber_set(path: &Path) -> Result<FiberSet, FiberFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| FiberFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let malformed = |message: String| FiberFileError::Malformed {
        path: path.to_path_buf(),
        message,
    };
    if path.extension().is_some_and(|e| e == "json") {
        serde_json::from_str(&text).map_err(|e| malformed(e.to_string()))
    } else {
        toml::from_str(&text).map_err(|e| malformed(e.to_string()))
    }
}
