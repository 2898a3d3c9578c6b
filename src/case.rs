//! The case file: one TOML format for both representations, parsed once into typed structs.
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
//! kind = "tension"                   # tension | three_point_bending | torsion | cantilever
//! strain = 0.01
//! steps = 10
//! ```

use crate::bridge::geometry::{straight_fiber, FiberSet};
use crate::bridge::overlap::{worst_overlap, OVERLAP_TOLERANCE};
use crate::bridge::yarn::{generate_yarn, YarnSpec};
use crate::line::contact::segment_obstacle::Obstacle;
use crate::line::contact::segment_segment::ContactSettings;
pub use crate::material::Material;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A case-file error: the file, the field (a dotted key path) and what to do about it.
#[derive(Debug, Clone)]
pub struct CaseError {
    pub file: PathBuf,
    pub field: String,
    pub message: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(
                f,
                "{}: `{}`: {}",
                self.file.display(),
                self.field,
                self.message
            )
        }
    }
}

impl std::error::Error for CaseError {}

/// Which solver runs the case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Representation {
    Line,
    Particle,
}

/// How the fibers are made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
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
    File { path: PathBuf },
    /// A twisted, multi-ply, blended or stretch-broken yarn along z (keys: [`YarnSpec`]).
    Yarn(YarnSpec),
}

fn default_direction() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// The mechanical test applied to the fibers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TestSpec {
    /// Pull the last node along the fiber axis to an engineering `strain`; first end clamped axially.
    Tension { strain: f64, steps: usize },
    /// Simply supported fiber (pinned / roller at the ends, rotation free), centre pushed by
    /// `deflection` (m) transverse.
    ThreePointBending { deflection: f64, steps: usize },
    /// One end clamped, the other turned about the axis by `twist` (rad).
    Torsion { twist: f64, steps: usize },
    /// One end clamped, a transverse `tip_force` (N, fixed direction) on the other.
    Cantilever { tip_force: f64, steps: usize },
    /// Steady axial heat conduction (particle representation): the two end regions held at
    /// `t_hot` and `t_cold`, k_eff = Q L₀ / (A_ref ΔT). Discretisation and solver settings in `[heat]`.
    Conductivity(ConductivityTest),
    /// A yarn (any fiber set along z) gripped at both ends and pulled to `strain`.
    YarnTension(YarnTensionTest),
    /// A fiber wrapped over a fixed rigid cylinder, one end held by a soft spring, the other
    /// pulled until the fiber slides: T_out / T_in = e^{μ θ} (keys: [`CapstanTest`]).
    Capstan(CapstanTest),
    /// Two straight fibers crossing at an angle pressed together by a prescribed approach; the
    /// total normal force against the penalty law (keys: [`ContactPressTest`]).
    ContactPress(ContactPressTest),
}

/// `[test] kind = "capstan"`: the fiber (radius and material of the first `[geometry]` fiber)
/// is built by the study: a straight input lead, an arc (a helix of `pitch` for θ > π) on the
/// cylinder of `cylinder_radius` about the z axis, a straight output lead. Friction from `[contact]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapstanTest {
    /// R (m), radius of the rigid cylinder (axis z through the origin).
    pub cylinder_radius: f64,
    /// θ (rad), wrap angle of the fiber on the cylinder, 0 < θ ≤ 4π.
    pub wrap_angle: f64,
    /// Rise along the cylinder axis per turn (m); needed (> 2.5 fiber radii) when θ > π so the
    /// fiber does not overlap itself; default 0.
    #[serde(default)]
    pub pitch: f64,
    /// Length of each straight lead (m).
    pub lead_length: f64,
    /// Segments of each lead.
    pub lead_segments: usize,
    /// Segments of the wrapped arc.
    pub arc_segments: usize,
    /// k_s (N/m), spring holding the input end along its lead: T_in = k_s u_in.
    pub input_stiffness: f64,
    /// Displacement (m) of the output end along its lead, ramped over the steps.
    pub pull: f64,
    pub steps: usize,
}

/// `[test] kind = "contact_press"`: fiber A is the first `[geometry]` fiber (straight), fiber B
/// a copy turned by `crossing_angle` about the normal through A's midpoint, placed at axis
/// distance 2r + `initial_gap` above it. Both fibers' nodes are held (B's moved down by
/// `approach`), so the penetration is known exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPressTest {
    /// Angle between the fibers (rad), 0 (parallel) … π/2 (crossed).
    pub crossing_angle: f64,
    /// Total approach of fiber B toward A (m), > 0.
    pub approach: f64,
    /// Initial surface gap (m), ≥ 0; default 0.
    #[serde(default)]
    pub initial_gap: f64,
    pub steps: usize,
}

/// `[test] kind = "conductivity"`: what is held, how the network is deformed, how heat crosses
/// contacts, how the steady state is found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConductivityTest {
    /// Temperature of the hot end region (K), > t_cold.
    pub t_hot: f64,
    /// Temperature of the cold end region (K) and initial temperature of the rest, > 0.
    pub t_cold: f64,
    /// Uniform axial engineering strain ε applied to the network before solving (−, > −1);
    /// default 0. Bonds keep their rest length l₀, so rod conductances fall as l₀/l².
    #[serde(default)]
    pub applied_strain: f64,
    /// Twist τ (rad/m of reference length) applied about the conductivity axis (through the
    /// centroid) before solving; default 0. Turns straight fibers into helices whose bonds stretch.
    #[serde(default)]
    pub applied_twist: f64,
    /// `"direct"` (sparse Cholesky of the conductance Laplacian, default) or `"explicit"`
    /// (time stepping until the end fluxes balance).
    #[serde(default)]
    pub method: HeatMethod,
    /// Explicit runs stop when |Q_hot − Q_cold| ≤ flux_tolerance · |Q_hot|; default 1e-6.
    #[serde(default = "default_flux_tolerance")]
    pub flux_tolerance: f64,
    /// Fiber–fiber contact conductance h (W/(m²·K)), Q = h π a² ΔT; default 0 (no contact heat).
    #[serde(default)]
    pub contact_conductance: f64,
    /// Alternative contact law, LAMMPS `heat radius`: Q = 2 k_c a ΔT with k_c (W/(m·K));
    /// default 0. Give at most one of `contact_conductance` and `contact_conductivity`.
    #[serde(default)]
    pub contact_conductivity: f64,
    /// Conductivity axis `"x"`, `"y"` or `"z"`; default the longest side of the bounding box.
    #[serde(default)]
    pub axis: Option<Axis>,
    /// Particles within `end_length` (m) of either end plane are held; default half the
    /// smallest bond rest length (the end spheres of fibers that reach the end planes).
    #[serde(default)]
    pub end_length: Option<f64>,
    /// Reference area A_ref (m²); default the sum of the fiber cross-sections Σ π r² ("area
    /// averaging").
    #[serde(default)]
    pub reference_area: Option<f64>,
}

/// How the conductivity study reaches steady state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HeatMethod {
    #[default]
    Direct,
    Explicit,
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        self as usize
    }
}

fn default_flux_tolerance() -> f64 {
    1e-6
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

impl TestSpec {
    pub fn steps(&self) -> usize {
        match self {
            TestSpec::Tension { steps, .. }
            | TestSpec::ThreePointBending { steps, .. }
            | TestSpec::Torsion { steps, .. }
            | TestSpec::Cantilever { steps, .. } => *steps,
            TestSpec::Capstan(c) => c.steps,
            TestSpec::ContactPress(c) => c.steps,
            // One steady state.
            TestSpec::Conductivity(_) => 1,
            TestSpec::YarnTension(t) => t.steps,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            TestSpec::Tension { .. } => "tension",
            TestSpec::ThreePointBending { .. } => "three_point_bending",
            TestSpec::Torsion { .. } => "torsion",
            TestSpec::Cantilever { .. } => "cantilever",
            TestSpec::Conductivity(_) => "conductivity",
            TestSpec::YarnTension(_) => "yarn_tension",
            TestSpec::Capstan(_) => "capstan",
            TestSpec::ContactPress(_) => "contact_press",
        }
    }
}

/// `[test] kind = "yarn_tension"`: the fiber ends within `grip_length` of the lowest and the highest
/// z are gripped (positions and end twist held); the upper grip moves by `strain` × the yarn
/// length along z in `steps` steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YarnTensionTest {
    /// Final engineering strain of the yarn (−).
    pub strain: f64,
    pub steps: usize,
    /// Stiffness (N/m) of the weak springs that hold fiber pieces gripped at neither end (stretch
    /// breaking) to their place until contact engages; default 1e-6 E A / L. The force they carry
    /// is reported as `holding_force_n`.
    #[serde(default)]
    pub holding_stiffness: Option<f64>,
    /// `"pinned"` (default: end positions and end twist held, the fiber end free to turn) or
    /// `"clamped"` (end positions and end frames held). A piece held at one end only is always
    /// clamped there.
    #[serde(default)]
    pub grips: GripKind,
    /// q (N/m, default 0): lateral compaction, a line load per unit fiber length pushing every
    /// fiber toward the yarn axis (fixed direction, perpendicular to the axis). Ramped from 0 to
    /// q with the grips held before the stretch, then held constant while the yarn is stretched.
    #[serde(default)]
    pub lateral_load: f64,
}

/// How the yarn grips hold the fiber ends.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripKind {
    #[default]
    Pinned,
    Clamped,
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

/// The whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub name: String,
    pub representation: Representation,
    pub material: Vec<Material>,
    pub geometry: GeometrySpec,
    pub test: TestSpec,
    #[serde(default)]
    pub line: LineSettings,
    /// Particle-model settings (`[particle]`), all optional.
    #[serde(default)]
    pub particle: crate::particle::settings::ParticleSettings,
    #[serde(default)]
    pub heat: HeatSettings,
    /// Fiber–fiber contact and friction of the line solver (`[contact]`); absent = no contact.
    #[serde(default)]
    pub contact: Option<ContactSettings>,
    /// Rigid obstacles (`[[obstacle]]`) for the line solver.
    #[serde(default)]
    pub obstacle: Vec<ObstacleSpec>,
    #[serde(default)]
    pub expected: Vec<Expected>,
    /// Damage and failure of the fibers (`[damage]`); none: the fibers stay elastic.
    #[serde(default)]
    pub damage: Option<DamageSettings>,
    /// The fiber set built and checked when the case was parsed.
    #[serde(skip)]
    geometry_cache: std::sync::OnceLock<FiberSet>,
}

impl Case {
    /// Reads and checks a case file; every error names the file and the field.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|e| CaseError {
            file: path.to_path_buf(),
            field: String::new(),
            message: format!("cannot read the case file: {e}"),
        })?;
        Case::parse(&text, path)
    }

    /// Parses case-file text; `path` is used for error messages and relative geometry paths.
    pub fn parse(text: &str, path: &Path) -> Result<Case, CaseError> {
        let case: Case = toml::from_str(text).map_err(|e| CaseError {
            file: path.to_path_buf(),
            field: String::new(),
            message: format!("malformed case file: {}", e.to_string().trim_end()),
        })?;
        case.check(path)?;
        Ok(case)
    }

    fn error(path: &Path, field: &str, message: String) -> CaseError {
        CaseError {
            file: path.to_path_buf(),
            field: field.to_string(),
            message,
        }
    }

    fn check(&self, path: &Path) -> Result<(), CaseError> {
        if let Some(contact) = &self.contact {
            contact
                .validate()
                .map_err(|e| Case::error(path, &format!("contact.{}", e.field), e.message))?;
        }
        for (i, o) in self.obstacle.iter().enumerate() {
            o.shape
                .validate()
                .map_err(|m| Case::error(path, &format!("obstacle[{i}].shape"), m.to_string()))?;
            if o.motion.iter().any(|c| !c.is_finite()) {
                return Err(Case::error(
                    path,
                    &format!("obstacle[{i}].motion"),
                    "must be finite (m)".into(),
                ));
            }
        }
        if self.material.is_empty() {
            return Err(Case::error(
                path,
                "material",
                "no [[material]] table: define at least one material".into(),
            ));
        }
        for (i, m) in self.material.iter().enumerate() {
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
            if self.material[..i].iter().any(|o| o.name == m.name) {
                return Err(Case::error(
                    path,
                    &field("name"),
                    format!("material `{}` is defined twice", m.name),
                ));
            }
        }
        let steps = self.test.steps();
        if steps == 0 {
            return Err(Case::error(path, "test.steps", "must be at least 1".into()));
        }
        let (key, value) = match &self.test {
            TestSpec::Tension { strain, .. } => ("test.strain", *strain),
            TestSpec::ThreePointBending { deflection, .. } => ("test.deflection", *deflection),
            TestSpec::Torsion { twist, .. } => ("test.twist", *twist),
            TestSpec::Cantilever { tip_force, .. } => ("test.tip_force", *tip_force),
            TestSpec::Conductivity(c) => {
                check_conductivity(path, c, &self.heat)?;
                ("test.t_hot", c.t_hot)
            }
            TestSpec::YarnTension(t) => {
                if let Some(k) = t.holding_stiffness {
                    positive(path, "test.holding_stiffness", k)?;
                }
                if !(t.lateral_load.is_finite() && t.lateral_load >= 0.0) {
                    return Err(Case::error(
                        path,
                        "test.lateral_load",
                        format!(
                            "must be finite and >= 0 (N per m of fiber, toward the yarn axis), got {}",
                            t.lateral_load
                        ),
                    ));
                }
                ("test.strain", t.strain)
            }
            TestSpec::Capstan(c) => {
                check_capstan(path, c)?;
                ("test.pull", c.pull)
            }
            TestSpec::ContactPress(c) => {
                check_contact_press(path, c)?;
                ("test.approach", c.approach)
            }
        };
        if matches!(self.test, TestSpec::Capstan(_) | TestSpec::ContactPress(_))
            && self.contact.is_none()
        {
            return Err(Case::error(
                path,
                "contact",
                format!(
                    "the {} test needs a [contact] table (penalty law and friction)",
                    self.test.name()
                ),
            ));
        }
        if !value.is_finite() {
            return Err(Case::error(
                path,
                key,
                format!("must be a finite number, got {value}"),
            ));
        }
        if let GeometrySpec::StraightFiber {
            length,
            radius,
            segments,
            direction,
            ..
        } = &self.geometry
        {
            positive(path, "geometry.length", *length)?;
            positive(path, "geometry.radius", *radius)?;
            if *segments == 0 {
                return Err(Case::error(
                    path,
                    "geometry.segments",
                    "must be at least 1".into(),
                ));
            }
            let norm = direction.iter().map(|c| c * c).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(Case::error(
                    path,
                    "geometry.direction",
                    "must be a non-zero finite vector".into(),
                ));
            }
        }
        if let Some(d) = &self.damage {
            check_damage(path, d)?;
        }
        let s = &self.line;
        positive(path, "line.force_tolerance", s.force_tolerance)?;
        positive(path, "line.energy_tolerance", s.energy_tolerance)?;
        if s.max_iterations == 0 {
            return Err(Case::error(
                path,
                "line.max_iterations",
                "must be at least 1".into(),
            ));
        }
        // The geometry itself (radius, zero-length segments, materials, overlaps), built once
        // here and kept for the study.
        let set = self.fibers(path)?;
        let _ = self.geometry_cache.set(set);
        Ok(())
    }

    /// Material by name.
    pub fn material(&self, name: &str) -> Option<&Material> {
        self.material.iter().find(|m| m.name == name)
    }

    /// Builds and validates the shared fiber geometry of the case: finite points, radii and
    /// materials, and no two fibers overlapping (see [`worst_overlap`]).
    pub fn fibers(&self, case_path: &Path) -> Result<FiberSet, CaseError> {
        if let Some(set) = self.geometry_cache.get() {
            return Ok(set.clone());
        }
        let set = match &self.geometry {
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
            GeometrySpec::File { path } => {
                let full = case_path.parent().unwrap_or(Path::new(".")).join(path);
                load_fiber_set(&full)
                    .map_err(|message| Case::error(case_path, "geometry.path", message))?
            }
            GeometrySpec::Yarn(spec) => generate_yarn(spec)
                .map_err(|e| Case::error(case_path, &format!("geometry.{}", e.field), e.message))?,
        };
        let names: Vec<&str> = self.material.iter().map(|m| m.name.as_str()).collect();
        set.validate(&names).map_err(|e| {
            let field = match self.geometry {
                GeometrySpec::File { .. } => format!("geometry.fibers[{}].{}", e.fiber, e.field),
                _ => format!("geometry.{}", e.field),
            };
            Case::error(case_path, &field, e.message)
        })?;
        if let Some(o) = worst_overlap(&set) {
            return Err(Case::error(
                case_path,
                "geometry",
                format!(
                    "fibers {} (segment {}) and {} (segment {}) overlap by {:.3e} m at \
                     ({:.4e}, {:.4e}, {:.4e}) m; move them apart (overlaps up to {} of the \
                     smaller radius count as contact)",
                    o.fiber_a,
                    o.segment_a,
                    o.fiber_b,
                    o.segment_b,
                    o.depth,
                    o.point[0],
                    o.point[1],
                    o.point[2],
                    OVERLAP_TOLERANCE
                ),
            ));
        }
        Ok(set)
    }
}

/// Reads a `FiberSet` from JSON (`.json`) or TOML (anything else).
pub fn load_fiber_set(path: &Path) -> Result<FiberSet, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if path.extension().is_some_and(|e| e == "json") {
        serde_json::from_str(&text)
            .map_err(|e| format!("malformed fiber file {}: {e}", path.display()))
    } else {
        toml::from_str(&text).map_err(|e| format!("malformed fiber file {}: {e}", path.display()))
    }
}

/// The conductivity test and `[heat]` settings: every value finite and in range.
fn check_conductivity(
    path: &Path,
    c: &ConductivityTest,
    h: &HeatSettings,
) -> Result<(), CaseError> {
    positive(path, "test.t_cold", c.t_cold)?;
    positive(path, "test.t_hot", c.t_hot)?;
    if c.t_hot <= c.t_cold {
        return Err(Case::error(
            path,
            "test.t_hot",
            format!("must exceed t_cold ({} K), got {} K", c.t_cold, c.t_hot),
        ));
    }
    if !(c.applied_strain.is_finite() && c.applied_strain > -1.0) {
        return Err(Case::error(
            path,
            "test.applied_strain",
            format!("must be a finite strain > -1, got {}", c.applied_strain),
        ));
    }
    if !c.applied_twist.is_finite() {
        return Err(Case::error(
            path,
            "test.applied_twist",
            format!("must be finite (rad/m), got {}", c.applied_twist),
        ));
    }
    if !(c.flux_tolerance > 0.0 && c.flux_tolerance < 1.0) {
        return Err(Case::error(
            path,
            "test.flux_tolerance",
            format!("must lie in (0, 1), got {}", c.flux_tolerance),
        ));
    }
    for (key, v) in [
        ("test.contact_conductance", c.contact_conductance),
        ("test.contact_conductivity", c.contact_conductivity),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Case::error(
                path,
                key,
                format!("must be finite and >= 0, got {v}"),
            ));
        }
    }
    if c.contact_conductance > 0.0 && c.contact_conductivity > 0.0 {
        return Err(Case::error(
            path,
            "test.contact_conductivity",
            "give either contact_conductance (Q = h pi a^2 dT) or contact_conductivity              (Q = 2 k a dT), not both"
                .into(),
        ));
    }
    for (key, v) in [
        ("test.end_length", c.end_length),
        ("test.reference_area", c.reference_area),
        ("heat.spacing", h.spacing),
        ("heat.sphere_diameter", h.sphere_diameter),
        ("heat.timestep", h.timestep),
    ] {
        if let Some(v) = v {
            positive(path, key, v)?;
        }
    }
    for (key, v) in [
        ("heat.max_steps", h.max_steps),
        ("heat.history_every", h.history_every),
    ] {
        if v == 0 {
            return Err(Case::error(path, key, "must be at least 1".into()));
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
            return Err(Case::error(
                path,
                key,
                format!("must be finite and >= 0, got {v}"),
            ));
        }
    }
    if d.law != DamageLawKind::CriticalForce && d.fracture_energy.is_none() {
        return Err(Case::error(
            path,
            "damage.fracture_energy",
            "the cohesive laws need the fracture energy G_f (J/m^2)".into(),
        ));
    }
    Ok(())
}

/// The capstan keys: finite, in range, and a pitch that keeps the turns apart.
fn check_capstan(path: &Path, c: &CapstanTest) -> Result<(), CaseError> {
    positive(path, "test.cylinder_radius", c.cylinder_radius)?;
    positive(path, "test.wrap_angle", c.wrap_angle)?;
    positive(path, "test.lead_length", c.lead_length)?;
    positive(path, "test.input_stiffness", c.input_stiffness)?;
    positive(path, "test.pull", c.pull)?;
    if c.wrap_angle > 4.0 * std::f64::consts::PI {
        return Err(Case::error(
            path,
            "test.wrap_angle",
            format!("must be at most 4 pi rad, got {}", c.wrap_angle),
        ));
    }
    if !(c.pitch.is_finite() && c.pitch >= 0.0) {
        return Err(Case::error(
            path,
            "test.pitch",
            format!("must be finite and >= 0 (m per turn), got {}", c.pitch),
        ));
    }
    for (key, n) in [
        ("test.lead_segments", c.lead_segments),
        ("test.arc_segments", c.arc_segments),
    ] {
        if n == 0 {
            return Err(Case::error(path, key, "must be at least 1".into()));
        }
    }
    Ok(())
}

/// The contact-press keys: angle in [0, π/2], approach > 0, gap ≥ 0.
fn check_contact_press(path: &Path, c: &ContactPressTest) -> Result<(), CaseError> {
    if !(c.crossing_angle.is_finite()
        && (0.0..=std::f64::consts::FRAC_PI_2).contains(&c.crossing_angle))
    {
        return Err(Case::error(
            path,
            "test.crossing_angle",
            format!(
                "must lie in [0, pi/2] rad (0 parallel, pi/2 crossed), got {}",
                c.crossing_angle
            ),
        ));
    }
    positive(path, "test.approach", c.approach)?;
    if !(c.initial_gap.is_finite() && c.initial_gap >= 0.0) {
        return Err(Case::error(
            path,
            "test.initial_gap",
            format!("must be finite and >= 0 (m), got {}", c.initial_gap),
        ));
    }
    Ok(())
}

fn positive(path: &Path, field: &str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Case::error(
            path,
            field,
            format!("must be a finite number > 0 (SI units), got {value}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TENSION: &str = r#"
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
        assert_eq!(
            case.test,
            TestSpec::Tension {
                strain: 0.01,
                steps: 10
            }
        );
        assert_eq!(
            case.fibers(Path::new("case.toml")).unwrap().fibers[0].segments(),
            40
        );
    }

    #[test]
    fn unknown_key_is_named() {
        let e = parse(&TENSION.replace("steps = 10", "steps = 10\nstrian = 2")).unwrap_err();
        assert!(e.to_string().contains("strian"), "{e}");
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
        let set = case.fibers(Path::new("case.toml")).unwrap();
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
        // Geometry errors name the yarn key, whether found at parse or when building.
        let build = |text: String| parse(&text).and_then(|c| c.fibers(Path::new("case.toml")));
        let e =
            build(YARN.replace("packing_fraction = 0.5", "packing_fraction = 0.88")).unwrap_err();
        assert_eq!(e.field, "geometry.packing_fraction");
        let e = build(YARN.replace("material = \"Kynol\"", "material = \"T300\"")).unwrap_err();
        assert_eq!(e.field, "geometry.material");
    }

    #[test]
    fn overlapping_fibers_in_a_file_are_reported_with_the_place() {
        use crate::bridge::geometry::write_fibers_json;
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
        let build = |name: &str| Case::parse(&case_file(name), &case_path)?.fibers(&case_path);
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
