//! The case file: one TOML format for both representations, parsed once into typed structs.
//!
//! The case file knows the shared tables only: the materials, the geometry, the solver settings
//! (`[line]`, `[particle]`, `[heat]`, `[contact]`, `[[obstacle]]`, `[damage]`) and the expected
//! values of a validation case. `[test]` is read as its `kind` and a raw table that the study of
//! that kind parses and checks ([`crate::bridge::study`]).
//!
//! Every table rejects unknown keys (`deny_unknown_fields`), so a misspelt key is an error that
//! names the key, not a silently ignored setting. All quantities are SI.
//!
//! ```toml
//! name = "tension_im7"
//! representation = "line"            # or "particle"
//! [[material]]
//! name = "IM7"
//! youngs_modulus = 276e9             # Pa
//! shear_modulus = 16e9               # Pa
//! density = 1780.0                   # kg/m^3
//! [geometry]
//! kind = "straight_fiber"
//! length = 1.0e-3                    # m
//! radius = 2.6e-6                    # m
//! segments = 40
//! material = "IM7"
//! [test]
//! kind = "tension"                   # one of the registry's kinds (bridge::study)
//! strain = 0.01
//! steps = 10
//! ```

use super::convert::network::ResinSettings;
use super::geometry::infusion::{InfusedResin, InfusionSpec, InfusionSummary};
use super::geometry::resin_network::{ResinNetworkError, ResinNetworkSummary};
use super::geometry::spec::GeometrySpec;
use super::geometry::weave::{WeaveLayout, WeaveSummary};
use super::geometry::{FiberSet, ParticleSet};
use super::memory;
use crate::line::contact::segment_obstacle::Obstacle;
use crate::line::contact::segment_segment::ContactSettings;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::material::Material;

/// A case-file error: the file, the field (a dotted key path) and what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{message}", file.display(), if field.is_empty() { String::new() } else { format!("`{field}`: ") })]
pub struct CaseError {
    pub file: PathBuf,
    pub field: String,
    pub message: String,
}

impl CaseError {
    pub fn new(file: &Path, field: &str, message: String) -> CaseError {
        CaseError {
            file: file.to_path_buf(),
            field: field.to_string(),
            message,
        }
    }
}

/// Which solver runs the case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Representation {
    Line,
    Particle,
}

impl Representation {
    /// The case-file spelling, also the summary's `representation`.
    pub fn name(self) -> &'static str {
        match self {
            Representation::Line => "line",
            Representation::Particle => "particle",
        }
    }
}

/// Heat-model settings (`[heat]`), all optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeatSettings {
    /// Sphere spacing l₀ along each fiber (m); default the fiber diameter 2r.
    pub spacing: Option<f64>,
    /// Sphere diameter (m), sets contact overlaps; default the spacing (touching spheres).
    pub sphere_diameter: Option<f64>,
    /// Explicit time step (s); default half the stability limit min C_i / Σ_j G_ij.
    pub timestep: Option<f64>,
    /// Explicit runs fail after this many steps.
    pub max_steps: usize,
    /// Explicit runs write a history row every this many steps (and at the last).
    pub history_every: usize,
}

impl Default for HeatSettings {
    fn default() -> Self {
        HeatSettings {
            spacing: None,
            sphere_diameter: None,
            timestep: None,
            max_steps: 10_000_000,
            history_every: 1000,
        }
    }
}

/// Line-solver settings (`[line]`), all optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LineSettings {
    /// Newton converges when ‖residual‖ ≤ force_tolerance · (‖external load‖ + ‖reaction‖) …
    pub force_tolerance: f64,
    /// … and |Δx · residual| ≤ energy_tolerance · (first iteration's energy norm).
    pub energy_tolerance: f64,
    /// Newton iterations per step before the step is cut.
    pub max_iterations: usize,
    /// How many times a step may be halved before the solve gives up.
    pub max_step_cuts: usize,
}

impl Default for LineSettings {
    fn default() -> Self {
        LineSettings {
            force_tolerance: 1e-9,
            energy_tolerance: 1e-16,
            max_iterations: 30,
            max_step_cuts: 12,
        }
    }
}

/// Failure law of `[damage]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DamageLawKind {
    /// Cohesive, linear softening to zero stress.
    Bilinear,
    /// Cohesive, exponential softening.
    Exponential,
    /// Brittle break at B = max(N/N_c, |M_b|/M_bc, |M_t|/M_tc) ≥ 1.
    CriticalForce,
}

/// `[damage]`: one scalar damage per segment (see `line::damage`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamageSettings {
    /// `"bilinear"` | `"exponential"` | `"critical_force"`.
    pub law: DamageLawKind,
    /// ε₀ (−), onset of softening; default the material's tensile_strength / youngs_modulus.
    #[serde(default)]
    pub onset_strain: Option<f64>,
    /// G_f (J/m²), energy per unit crack area; required by the cohesive laws.
    #[serde(default)]
    pub fracture_energy: Option<f64>,
    /// w_b (−), weight of the surface bending strain r|φ_b|/l̄ in the equivalent strain; default 1.
    #[serde(default = "one")]
    pub bending_weight: f64,
    /// w_t (−), weight of the surface shear strain r|φ_t|/l̄; default 0.5.
    #[serde(default = "half")]
    pub twist_weight: f64,
    /// N_c (N); default tensile_strength × π r².
    #[serde(default)]
    pub critical_axial_force: Option<f64>,
    /// M_bc (N·m); default tensile_strength × π r³ / 4 (surface stress at the strength).
    #[serde(default)]
    pub critical_bending_moment: Option<f64>,
    /// M_tc (N·m); default none (twist does not break the fiber).
    #[serde(default)]
    pub critical_twist_moment: Option<f64>,
}

fn one() -> f64 {
    1.0
}

fn half() -> f64 {
    0.5
}

/// Expected value of a validation case (`[[expected]]`): a summary key, its expected value and
/// the relative tolerance, with where the value comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    /// Summary key, e.g. `youngs_modulus_pa`.
    pub quantity: String,
    pub value: f64,
    /// Relative tolerance, e.g. 0.005 for 0.5 %.
    pub tolerance: f64,
    /// Where the expected value comes from (formula or reference).
    #[serde(default)]
    pub source: String,
}

/// A rigid obstacle and its prescribed translation (`[[obstacle]]` with a `[obstacle.shape]`
/// table: `kind = "cylinder"` (point, axis, radius, optional length) or `"plane"` (point, normal)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub shape: Obstacle,
    /// Translation at the end of the loading (m), ramped with the load factor; default none.
    #[serde(default)]
    pub motion: [f64; 3],
}

/// The `[test]` table: its kind and the rest of its keys, which the study of that kind reads and
/// checks (`bridge::study::load_case`).
#[derive(Debug, Clone, PartialEq)]
pub struct Test {
    /// `[test] kind` (e.g. `"tension"`).
    pub kind: String,
    /// The other keys of `[test]`.
    pub keys: toml::Table,
}

/// The case file as written: the shared tables, and `[test]` still raw.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseFile {
    name: String,
    representation: Representation,
    material: Vec<Material>,
    geometry: toml::Table,
    test: toml::Table,
    #[serde(default)]
    line: Option<LineSettings>,
    #[serde(default)]
    particle: Option<crate::particle::settings::ParticleSettings>,
    #[serde(default)]
    heat: Option<HeatSettings>,
    #[serde(default)]
    contact: Option<ContactSettings>,
    #[serde(default)]
    obstacle: Vec<ObstacleSpec>,
    #[serde(default)]
    expected: Vec<Expected>,
    #[serde(default)]
    damage: Option<DamageSettings>,
    #[serde(default)]
    ablation: Option<AblationSettings>,
    #[serde(default)]
    resin: Option<ResinSettings>,
    #[serde(default)]
    infusion: Option<InfusionSpec>,
}

/// What holds a body together while it ablates (`[ablation]`, read by the ablation test on
/// either representation): bonds and segment chains always; fiber–fiber contacts only when
/// `contacts_connect`, and then only those that carry at least `min_contact_force`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AblationSettings {
    #[serde(default)]
    pub contacts_connect: bool,
    /// N, ≥ 0.
    #[serde(default)]
    pub min_contact_force: f64,
}

/// A parsed and checked case.
#[derive(Debug, Clone)]
pub struct Case {
    pub name: String,
    pub representation: Representation,
    pub material: Vec<Material>,
    pub geometry: GeometrySpec,
    pub test: Test,
    pub line: LineSettings,
    /// Particle-model settings (`[particle]`), all optional.
    pub particle: crate::particle::settings::ParticleSettings,
    /// Heat-model settings (`[heat]`), all optional.
    pub heat: HeatSettings,
    /// Fiber–fiber contact and friction of the line solver (`[contact]`); absent = no contact.
    pub contact: Option<ContactSettings>,
    /// Rigid obstacles (`[[obstacle]]`) for the line solver.
    pub obstacle: Vec<ObstacleSpec>,
    pub expected: Vec<Expected>,
    /// Damage and failure of the fibers (`[damage]`); none: the fibers stay elastic.
    pub damage: Option<DamageSettings>,
    /// What holds the body together while it ablates (`[ablation]`); defaults without it.
    pub ablation: AblationSettings,
    /// The dense resin a network is calibrated to (`[resin]`); defaults to its material.
    pub resin: ResinSettings,
    /// The optional tables the file gives (`line`, `particle`, `heat`, `contact`, `obstacle`,
    /// `damage`, `ablation`, `resin`): the study refuses those it does not read (`bridge::study::load_case`).
    pub given: Vec<&'static str>,
    /// The fiber set built and checked when the case was parsed.
    fibers: FiberSet,
    /// A weave's layout (yarn of each fiber, yarn paths), built with the fibers.
    weave: Option<WeaveLayout>,
    /// A particle geometry (`[geometry] kind = "resin_network"`) and its summary; the fiber set
    /// is then empty.
    particles: Option<(ParticleSet, ResinNetworkSummary)>,
    /// The dense reference of a network: the same packing without pores, bonded within
    /// `resin.calibration_bonding_radius` (the bond constants are calibrated on it).
    reference_network: Option<ParticleSet>,
    /// The resin of an infused fiber geometry (`[infusion]`) and its summary.
    infusion: Option<(InfusedResin, InfusionSummary)>,
}

impl Case {
    /// Reads and checks the shared tables of a case file and builds its geometry; every error
    /// names the file and the field. The `[test]` keys are read by `bridge::study::load_case`.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CaseError::new(path, "", format!("cannot read the case file: {e}")))?;
        Case::parse(&text, path)
    }

    /// Parses case-file text; `path` is used for error messages and relative geometry paths.
    pub fn parse(text: &str, path: &Path) -> Result<Case, CaseError> {
        // Syntax first (the TOML error says where), then the tables (the error names the key).
        let malformed = |e: toml::de::Error| {
            CaseError::new(
                path,
                "",
                format!("malformed case file: {}", e.to_string().trim_end()),
            )
        };
        text.parse::<toml::Table>().map_err(malformed)?;
        let file: CaseFile = toml::from_str(text).map_err(|e| {
            match e.span().and_then(|span| key_at(text, span.start)) {
                Some(key) => CaseError::new(path, &key, e.message().to_string()),
                None => malformed(e),
            }
        })?;
        check_tables(&file, path)?;
        let mut keys = file.test.clone();
        let kind = match keys.remove("kind") {
            Some(toml::Value::String(kind)) => kind,
            Some(other) => {
                return Err(CaseError::new(
                    path,
                    "test.kind",
                    format!("must be a string (the test kind), got {other}"),
                ))
            }
            None => {
                return Err(CaseError::new(
                    path,
                    "test.kind",
                    "missing: set the test kind".into(),
                ))
            }
        };
        let geometry = read_geometry(&file.geometry)
            .map_err(|(field, message)| CaseError::new(path, &field, message))?;
        let names: Vec<&str> = file.material.iter().map(|m| m.name.as_str()).collect();
        let case_dir = path.parent().unwrap_or(Path::new("."));
        let geometry_error = |e: super::geometry::spec::GeometrySpecError| {
            let field = if e.field.is_empty() {
                "geometry".to_string()
            } else {
                format!("geometry.{}", e.field)
            };
            CaseError::new(path, &field, e.message)
        };
        geometry.check().map_err(geometry_error)?;
        let representation = file.representation;
        if let Some((fibers, points, key)) = geometry.size() {
            check_geometry_memory(
                path,
                &format!("geometry.{key}"),
                representation,
                fibers,
                points,
            )?;
        }
        if geometry.is_particles() && representation != Representation::Particle {
            return Err(CaseError::new(
                path,
                "representation",
                "`[geometry] kind = \"resin_network\"` is made of particles, not fibers: it runs \
                 only with representation = \"particle\""
                    .into(),
            ));
        }
        if let GeometrySpec::ResinNetwork(spec) = &geometry {
            let (particles, key) = spec.size();
            check_memory(
                path,
                &format!("geometry.{key}"),
                memory::particle_bytes(particles),
                &format!("{particles:.2e} particles"),
            )?;
        }
        let (fibers, weave) = geometry
            .build_with_layout(case_dir, &names)
            .map_err(geometry_error)?;
        let resin = file.resin.clone().unwrap_or_default();
        if let (GeometrySpec::ResinNetwork(spec), Some(rb)) =
            (&geometry, resin.calibration_bonding_radius)
        {
            if rb < spec.diameter {
                return Err(CaseError::new(
                    path,
                    "resin.calibration_bonding_radius",
                    format!(
                        "must be at least the diameter {:e} m (touching spheres are bonded), \
                         got {rb:e} m",
                        spec.diameter
                    ),
                ));
            }
        }
        let (particles, reference_network) = match geometry
            .build_particles(&file.material, resin.calibration_bonding_radius, case_dir)
            .map_err(geometry_error)?
        {
            Some((set, summary, reference)) => (Some((set, summary)), Some(reference)),
            None => (None, None),
        };
        for (key, given, what) in [
            (
                "fiber_bond_conductance",
                resin.fiber_bond_conductance.is_some(),
                "conductance",
            ),
            (
                "fiber_bond_stiffness",
                resin.fiber_bond_stiffness.is_some(),
                "stiffness",
            ),
            (
                "fiber_bond_strength",
                resin.fiber_bond_strength.is_some(),
                "strength",
            ),
        ] {
            if given && file.infusion.is_none() {
                return Err(CaseError::new(
                    path,
                    &format!("resin.{key}"),
                    format!(
                        "is the {what} of the fiber–resin bonds of an infused geometry: give \
                         [infusion] or remove it"
                    ),
                ));
            }
        }
        let infusion = match &file.infusion {
            None => None,
            Some(spec) => Some(infuse(
                spec,
                &geometry,
                &fibers,
                &file.material,
                &resin,
                path,
            )?),
        };
        if let GeometrySpec::File { .. } | GeometrySpec::Texgen(_) = geometry {
            let points = fibers.point_count() as f64;
            check_geometry_memory(
                path,
                "geometry.path",
                representation,
                fibers.fibers.len() as f64,
                points,
            )?;
        }
        let given = [
            ("line", file.line.is_some()),
            ("particle", file.particle.is_some()),
            ("heat", file.heat.is_some()),
            ("contact", file.contact.is_some()),
            ("obstacle", !file.obstacle.is_empty()),
            ("damage", file.damage.is_some()),
            ("ablation", file.ablation.is_some()),
            ("resin", file.resin.is_some()),
            ("infusion", file.infusion.is_some()),
        ]
        .into_iter()
        .filter_map(|(table, given)| given.then_some(table))
        .collect();
        let case = Case {
            name: file.name,
            representation,
            material: file.material,
            geometry,
            test: Test { kind, keys },
            line: file.line.unwrap_or_default(),
            particle: file.particle.unwrap_or_default(),
            heat: file.heat.unwrap_or_default(),
            given,
            contact: file.contact,
            obstacle: file.obstacle,
            expected: file.expected,
            damage: file.damage,
            ablation: file.ablation.unwrap_or_default(),
            resin,
            fibers,
            weave,
            particles,
            reference_network,
            infusion,
        };
        Ok(case)
    }

    /// Material by name.
    pub fn material(&self, name: &str) -> Option<&Material> {
        material_named(&self.material, name)
    }

    /// The shared fiber geometry of the case, built and validated when the case was parsed:
    /// finite points, radii and materials, and no two fibers overlapping.
    pub fn fibers(&self) -> &FiberSet {
        &self.fibers
    }

    /// The particle geometry of the case (a resin network) and its summary, built when the case
    /// was parsed; `None` for fibers.
    pub fn particle_set(&self) -> Option<&(ParticleSet, ResinNetworkSummary)> {
        self.particles.as_ref()
    }

    /// The dense reference network of a resin network (same packing, no pores, bonded within
    /// `resin.calibration_bonding_radius`); `None` for fibers.
    pub fn reference_network(&self) -> Option<&ParticleSet> {
        self.reference_network.as_ref()
    }

    /// The resin of an infused fiber geometry (`[infusion]`) and its summary, built when the
    /// case was parsed; `None` without `[infusion]`.
    pub fn infusion(&self) -> Option<&(InfusedResin, InfusionSummary)> {
        self.infusion.as_ref()
    }

    /// The layout of a generated weave (`[geometry] kind = "weave"`), `None` otherwise.
    pub fn weave(&self) -> Option<&WeaveLayout> {
        self.weave.as_ref()
    }

    /// The summary of a generated weave (crimp, volume fraction, areal density, …), `None`
    /// for other geometry; an unknown material counts with density 0 (cannot happen after
    /// parsing).
    pub fn weave_summary(&self) -> Option<WeaveSummary> {
        self.weave.as_ref().map(|w| {
            w.summary(&self.fibers, |m| {
                self.material(m).map_or(0.0, |m| m.density)
            })
        })
    }
}

/// The dotted key (`table.key`, `material[1].density`) of the line holding byte `offset` of the
/// TOML `text`, where a reader's error points: a `key = value` line gives the key in its table, a
/// table header the table. `None` when the text has no line there.
pub fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[start..end].trim();
    // The table of the line: the last header up to it, arrays of tables indexed.
    let mut table: Option<String> = None;
    let mut arrays: Vec<(String, usize)> = Vec::new();
    for l in text[..end].lines().map(str::trim) {
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let index = match arrays.iter_mut().find(|(n, _)| *n == name) {
                Some((_, count)) => {
                    *count += 1;
                    *count - 1
                }
                None => {
                    arrays.push((name.clone(), 1));
                    0
                }
            };
            table = Some(format!("{name}[{index}]"));
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.split(']').next()) {
            table = Some(name.trim().to_string());
        }
    }
    let key = line
        .split('=')
        .next()
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    if line.starts_with('[') || key.is_empty() || !line.contains('=') {
        return table;
    }
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

/// Reads a `T` from the TOML `table` (the keys of `[prefix]`); an error is (field, message) with
/// the field the offending key (`prefix.key`, from the reader's span in the re-serialised
/// table), or `prefix` when the reader names none.
pub fn read_table<T: DeserializeOwned>(
    table: &toml::Table,
    prefix: &str,
) -> Result<T, (String, String)> {
    let text = toml::to_string(table).map_err(|e| (prefix.to_string(), e.to_string()))?;
    toml::from_str::<T>(&text).map_err(|e| {
        let message = e.message().to_string();
        // An unknown variant inside a buffered table has no span of its own: the key is the
        // one holding that string.
        let variant = message
            .strip_prefix("unknown variant `")
            .and_then(|r| r.split('`').next());
        let key = variant
            .and_then(|v| key_holding(table, v))
            .or_else(|| e.span().and_then(|span| key_at(&text, span.start)));
        let field = key.map_or(prefix.to_string(), |k| format!("{prefix}.{k}"));
        (field, message)
    })
}

/// The dotted key of `table` (or of a table in it) whose value is the string `value`.
fn key_holding(table: &toml::Table, value: &str) -> Option<String> {
    table.iter().find_map(|(k, v)| match v {
        toml::Value::String(s) if s == value => Some(k.clone()),
        toml::Value::Table(t) => key_holding(t, value).map(|sub| format!("{k}.{sub}")),
        _ => None,
    })
}

/// The `[geometry]` table: `kind` selects the variant, whose keys are read with the offending
/// key named (`geometry.segments`, `geometry.blend.radius`, `geometry.kind` for an unknown kind).
fn read_geometry(table: &toml::Table) -> Result<GeometrySpec, (String, String)> {
    let mut keys = table.clone();
    let kind =
        match keys.remove("kind") {
            Some(toml::Value::String(kind)) => kind,
            Some(other) => {
                return Err((
                    "geometry.kind".into(),
                    format!("must be a string (the geometry kind), got {other}"),
                ))
            }
            None => return Err((
                "geometry.kind".into(),
                "missing: set the geometry kind (straight_fiber, file, yarn, weave, weave3d or \
                 resin_network)"
                    .into(),
            )),
        };
    // Read as the externally tagged variant `[kind] keys…`; its path below `geometry.kind`.
    let variant = format!("geometry.{kind}");
    let kind_name = kind.clone();
    let mut tagged = toml::Table::new();
    tagged.insert(kind, toml::Value::Table(keys));
    read_table::<GeometrySpec>(&tagged, "geometry").map_err(|(field, message)| {
        let field = match field.strip_prefix(&variant) {
            _ if message.starts_with(&format!("unknown variant `{kind_name}`")) => {
                "geometry.kind".to_string()
            }
            Some(rest) => format!("geometry{rest}"),
            None => field,
        };
        (field, message)
    })
}

/// Refuses a geometry of `fibers` fibers and `points` centerline points (as beams for the line
/// representation) that does not fit in this machine's memory, naming `field`.
fn check_geometry_memory(
    path: &Path,
    field: &str,
    representation: Representation,
    fibers: f64,
    points: f64,
) -> Result<(), CaseError> {
    let (bytes, what) = match representation {
        Representation::Line => (
            memory::geometry_bytes(points) + memory::line_bytes(points - fibers),
            format!("{:.2e} segments as beams", points - fibers),
        ),
        Representation::Particle => (
            memory::geometry_bytes(points),
            format!("{points:.2e} centerline points"),
        ),
    };
    check_memory(path, field, bytes, &what)
}

/// Refuses a model of `bytes` (`what` it holds) that does not fit in this machine's memory, with
/// the figures and the key to lower.
pub fn check_memory(path: &Path, field: &str, bytes: f64, what: &str) -> Result<(), CaseError> {
    memory::check_fits(bytes, what).map_err(|m| {
        CaseError::new(
            path,
            field,
            format!("the case {m}: change `{field}` so the model fits"),
        )
    })
}

/// Builds the resin of `[infusion]` in the pore space of `fibers`: a fiber geometry only, the
/// resin a known material, the sphere count within the memory limit; errors name the key.
fn infuse(
    spec: &InfusionSpec,
    geometry: &GeometrySpec,
    fibers: &FiberSet,
    materials: &[Material],
    resin: &ResinSettings,
    path: &Path,
) -> Result<(InfusedResin, InfusionSummary), CaseError> {
    let key_error =
        |e: ResinNetworkError| CaseError::new(path, &format!("infusion.{}", e.field), e.message);
    if geometry.is_particles() {
        return Err(CaseError::new(
            path,
            "infusion",
            "[infusion] fills the pore space of fibers; a resin_network geometry has none: \
             remove [infusion] or use a fiber geometry"
                .into(),
        ));
    }
    spec.check().map_err(key_error)?;
    let material = material_named(materials, &spec.material).ok_or_else(|| {
        let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        CaseError::new(
            path,
            "infusion.material",
            format!(
                "unknown material `{}`; define it in a [[material]] table (known: {})",
                spec.material,
                known.join(", ")
            ),
        )
    })?;
    if let Some(rb) = resin.calibration_bonding_radius {
        if rb < spec.diameter {
            return Err(CaseError::new(
                path,
                "resin.calibration_bonding_radius",
                format!(
                    "must be at least the infusion diameter {:e} m (touching spheres are \
                     bonded), got {rb:e} m",
                    spec.diameter
                ),
            ));
        }
    }
    let particles = spec.particles(fibers) as f64;
    check_memory(
        path,
        "infusion.diameter",
        memory::particle_bytes(particles),
        &format!("{particles:.2e} resin particles"),
    )?;
    spec.build(fibers, material, resin.calibration_bonding_radius)
        .map_err(key_error)
}

/// The material called `name` among `materials`.
pub fn material_named<'a>(materials: &'a [Material], name: &str) -> Option<&'a Material> {
    materials.iter().find(|m| m.name == name)
}

/// The shared tables: materials, `[contact]`, `[[obstacle]]`, `[damage]`, `[line]`.
fn check_tables(file: &CaseFile, path: &Path) -> Result<(), CaseError> {
    if let Some(a) = &file.ablation {
        if !(a.min_contact_force.is_finite() && a.min_contact_force >= 0.0) {
            return Err(CaseError::new(
                path,
                "ablation.min_contact_force",
                format!(
                    "must be a finite force >= 0 (N), got {}",
                    a.min_contact_force
                ),
            ));
        }
    }
    if let Some(r) = &file.resin {
        r.check(path)?;
    }
    if let Some(contact) = &file.contact {
        contact
            .validate()
            .map_err(|e| CaseError::new(path, &format!("contact.{}", e.field), e.message))?;
    }
    for (i, o) in file.obstacle.iter().enumerate() {
        o.shape
            .validate()
            .map_err(|m| CaseError::new(path, &format!("obstacle[{i}].shape"), m.to_string()))?;
        if o.motion.iter().any(|c| !c.is_finite()) {
            return Err(CaseError::new(
                path,
                &format!("obstacle[{i}].motion"),
                "must be finite (m)".into(),
            ));
        }
    }
    if file.material.is_empty() {
        return Err(CaseError::new(
            path,
            "material",
            "no [[material]] table: define at least one material".into(),
        ));
    }
    for (i, m) in file.material.iter().enumerate() {
        let field = |k: &str| format!("material[{i}].{k}");
        for (key, value) in [
            ("youngs_modulus", Some(m.youngs_modulus)),
            ("shear_modulus", Some(m.shear_modulus)),
            ("density", Some(m.density)),
            ("conductivity", m.conductivity),
            ("heat_capacity", m.heat_capacity),
            ("tensile_strength", m.tensile_strength),
            ("strain_to_failure", m.strain_to_failure),
        ] {
            if let Some(v) = value {
                positive(path, &field(key), v)?;
            }
        }
        if file.material[..i].iter().any(|o| o.name == m.name) {
            return Err(CaseError::new(
                path,
                &field("name"),
                format!("material `{}` is defined twice", m.name),
            ));
        }
    }
    if let Some(d) = &file.damage {
        check_damage(path, d)?;
    }
    if let Some(p) = &file.particle {
        p.check()
            .map_err(|e| CaseError::new(path, "", e.to_string()))?;
    }
    if let Some(s) = &file.line {
        positive(path, "line.force_tolerance", s.force_tolerance)?;
        positive(path, "line.energy_tolerance", s.energy_tolerance)?;
        if s.max_iterations == 0 {
            return Err(CaseError::new(
                path,
                "line.max_iterations",
                "must be at least 1".into(),
            ));
        }
    }
    Ok(())
}

/// `[damage]`: positive values, finite non-negative weights, G_f for the cohesive laws.
fn check_damage(path: &Path, d: &DamageSettings) -> Result<(), CaseError> {
    for (key, v) in [
        ("damage.onset_strain", d.onset_strain),
        ("damage.fracture_energy", d.fracture_energy),
        ("damage.critical_axial_force", d.critical_axial_force),
        ("damage.critical_bending_moment", d.critical_bending_moment),
        ("damage.critical_twist_moment", d.critical_twist_moment),
    ] {
        if let Some(v) = v {
            positive(path, key, v)?;
        }
    }
    for (key, v) in [
        ("damage.bending_weight", d.bending_weight),
        ("damage.twist_weight", d.twist_weight),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CaseError::new(
                path,
                key,
                format!("must be finite and >= 0, got {v}"),
            ));
        }
    }
    if d.law != DamageLawKind::CriticalForce && d.fracture_energy.is_none() {
        return Err(CaseError::new(
            path,
            "damage.fracture_energy",
            "the cohesive laws need the fracture energy G_f (J/m^2)".into(),
        ));
    }
    Ok(())
}

/// `value` finite and > 0, else an error naming `field`.
pub fn positive(path: &Path, field: &str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CaseError::new(
            path,
            field,
            format!("must be a finite number > 0 (SI units), got {value}"),
        ))
    }
}

/// `value` finite and ≥ 0, else an error naming `field` with its unit.
pub fn non_negative(path: &Path, field: &str, value: f64, unit: &str) -> Result<(), CaseError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(CaseError::new(
            path,
            field,
            format!("must be finite and >= 0{unit}, got {value}"),
        ))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) const TENSION: &str = r#"
name = "tension_im7"
representation = "line"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
[geometry]
kind = "straight_fiber"
length = 1.0e-3
radius = 2.6e-6
segments = 40
material = "IM7"
[test]
kind = "tension"
strain = 0.01
steps = 10
"#;

    fn parse(text: &str) -> Result<Case, CaseError> {
        Case::parse(text, Path::new("case.toml"))
    }

    #[test]
    fn the_contract_case_parses() {
        let case = parse(TENSION).unwrap();
        assert_eq!(case.representation, Representation::Line);
        assert_eq!(case.test.kind, "tension");
        assert_eq!(case.test.keys["steps"].as_integer(), Some(10));
        assert_eq!(case.fibers().fibers[0].segments(), 40);
    }

    #[test]
    fn unknown_key_is_named() {
        let e =
            parse(&TENSION.replace("density = 1780.0", "density = 1780.0\ncolor = 1")).unwrap_err();
        assert!(e.to_string().contains("color"), "{e}");
    }

    #[test]
    fn negative_radius_and_missing_material_are_named() {
        let e = parse(&TENSION.replace("radius = 2.6e-6", "radius = -2.6e-6")).unwrap_err();
        assert_eq!(e.field, "geometry.radius");
        let e = parse(&TENSION.replace("material = \"IM7\"", "material = \"T300\"")).unwrap_err();
        assert_eq!(e.field, "geometry.material");
        assert!(e.message.contains("T300"));
        let e =
            parse(&TENSION.replace("youngs_modulus = 276e9", "youngs_modulus = nan")).unwrap_err();
        assert_eq!(e.field, "material[0].youngs_modulus");
    }

    const YARN: &str = r#"
name = "yarn"
representation = "line"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
[[material]]
name = "Kynol"
youngs_modulus = 3.5e9
shear_modulus = 1.3e9
density = 1270.0
[geometry]
kind = "yarn"
length = 1.0e-3
fibers = 19
radius = 2.6e-6
material = "IM7"
packing_fraction = 0.5
packing = "random"
twist = 100.0
plies = 2
ply_twist = -100.0
breaks_per_fiber = 2.0
seed = 4
[geometry.blend]
radius = 3e-6
material = "Kynol"
number_fraction = 0.3
[test]
kind = "tension"
strain = 0.01
steps = 10
"#;

    #[test]
    fn yarn_geometry_is_built_from_the_case() {
        let case = parse(YARN).unwrap();
        let set = case.fibers();
        assert!(
            set.fibers.len() > 38,
            "stretch-broken: more pieces than fibers"
        );
        assert!(set.fibers.iter().any(|f| f.material == "Kynol"));
        let e = parse(&YARN.replace("seed = 4", "seed = 4\nply_twsit = 1.0")).unwrap_err();
        assert!(e.to_string().contains("ply_twsit"), "{e}");
        let e = parse(&YARN.replace("number_fraction = 0.3", "number_fraction = 0.3\nfoo = 1"))
            .unwrap_err();
        assert!(e.to_string().contains("foo"), "{e}");
        // Geometry errors name the yarn key.
        let build = |text: String| parse(&text);
        let e =
            build(YARN.replace("packing_fraction = 0.5", "packing_fraction = 0.88")).unwrap_err();
        assert_eq!(e.field, "geometry.packing_fraction");
        let e = build(YARN.replace("material = \"Kynol\"", "material = \"T300\"")).unwrap_err();
        assert_eq!(e.field, "geometry.material");
    }

    #[test]
    fn overlapping_fibers_in_a_file_are_reported_with_the_place() {
        use crate::bridge::geometry::spec::load_fiber_set;
        use crate::bridge::geometry::{straight_fiber, write_fibers_json};
        let dir = std::env::temp_dir().join(format!("fibermech_case_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let r = 2.6e-6;
        let fiber = |y: f64| straight_fiber(1e-4, r, [1.0, 0.0, 0.0], [0.0, y, 0.0], 10, "IM7");
        let apart = FiberSet {
            fibers: vec![fiber(0.0), fiber(2.5 * r)],
        };
        write_fibers_json(&apart, &dir.join("apart.json")).unwrap();
        assert_eq!(load_fiber_set(&dir.join("apart.json")).unwrap(), apart);
        let crossing = FiberSet {
            fibers: vec![fiber(0.0), fiber(1.5 * r)],
        };
        write_fibers_json(&crossing, &dir.join("crossing.json")).unwrap();
        let case_file = |name: &str| {
            TENSION.replace(
                "kind = \"straight_fiber\"\nlength = 1.0e-3\nradius = 2.6e-6\nsegments = 40\nmaterial = \"IM7\"",
                &format!("kind = \"file\"\npath = \"{name}\""),
            )
        };
        let case_path = dir.join("case.toml");
        let build = |name: &str| Case::parse(&case_file(name), &case_path);
        assert!(build("apart.json").is_ok());
        let e = build("crossing.json").unwrap_err();
        assert_eq!(e.field, "geometry");
        assert!(
            e.message
                .contains("fibers 0 (segment 0) and 1 (segment 0) overlap by 1.300e-6 m"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
