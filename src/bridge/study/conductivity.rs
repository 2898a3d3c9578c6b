//! Conductivity study: the fibers as particle chains, the two end regions held at T_hot and
//! T_cold, the steady heat flow Q through the network, and the effective axial conductivity
//!
//!   k_eff = Q L₀ / (A_ref ΔT),
//!
//! with L₀ the reference (undeformed) distance between the held regions along the axis and A_ref
//! the reference area (by default the fiber cross-section averaged along the axis, Σ π r_i² ℓ_i/ℓ:
//! "area averaging"; Σ π r² for fibers that span the network, ℓ_i/ℓ the part of the axial extent
//! fiber i covers). The summary's `conductivity_ratio_to_area_average` is k_eff over the area
//! average Σ k_i π r_i² ℓ_i/ℓ / A_ref, the seeds' normalisation (A_ref cancels in it).
//! Both are taken before the applied stretch, so k_eff is a nominal conductivity: for a uniform
//! stretch ε of a chain, k_eff / k = G / G₀ = (1 + ε)⁻² by the constant-volume rod law.
//!
//! Bonds conduct as constant-volume rods (G = k̂ l₀ / l², k̂ = k π r²); spheres of different
//! fibers that overlap conduct through their contact (G = h π a² or 2 k_c a). The steady state is
//! found by a direct sparse Cholesky solve or by explicit time stepping from T = T_cold
//! (see [`crate::particle::heat`]).

use super::record::{HeatFrame, Phase, Recorder};
use super::{check_particle_memory, Study, TestKeys};
use crate::bridge::case::{
    non_negative, positive, Case, CaseError, HeatSettings, Material, Representation,
};
use crate::bridge::convert::to_particle::fibers_to_chains;
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::bridge::convert::to_line::beam_model;
use crate::line::contact::assembly::{contact_segments, node_positions};
use crate::line::contact::interaction::arc_neighbours;
use crate::line::contact::segment_segment::ContactSettings;
use crate::line::heat::contact_conduction;
use crate::conduction::{
    end_fluxes, rod_conductance, run_implicit_to_steady_state, run_to_steady_state,
    ConductanceNetwork, ContactLaw, ExplicitRun, HeatError, ImplicitRun, ImplicitStepper, Link,
};
use crate::particle::heat::contact_radius;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::Value;
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// `[test] kind = "conductivity"`: what is held, how the network is deformed, how heat crosses
/// contacts, how the steady state is found.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conductivity {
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
    /// Lateral compaction c (−, 0 ≤ c < 1) applied before solving, with the twist: every point
    /// moves toward the axis line through the centroid, x_⊥ ↦ centre + (1 − c)(x_⊥ − centre);
    /// default 0. A kinematic stand-in for the lateral pressure of a twisted yarn under tension:
    /// it makes neighbouring fibers overlap, and the overlaps set the contact areas through
    /// which heat crosses between fibers (and between the pieces of stretch-broken fibers).
    #[serde(default)]
    pub applied_compaction: f64,
    /// `"direct"` (sparse Cholesky of the conductance Laplacian, default), `"explicit"`
    /// (forward Euler until the end fluxes balance) or `"implicit"` (backward Euler until the
    /// end fluxes balance).
    #[serde(default)]
    pub method: HeatMethod,
    /// Time step (s) of implicit (backward Euler) runs and of the heat steps of a strained run
    /// on lines; default τ / 50 with τ = max(ρ c_p / k) L₀² / π², the slowest diffusion time.
    #[serde(default)]
    pub timestep: Option<f64>,
    /// Thermomechanical run: the fibers are stretched along the axis at this engineering
    /// strain rate (1/s) for `duration` while the ends are held at t_hot / t_cold.
    #[serde(default)]
    pub strain_rate: Option<f64>,
    /// Length (s) of a thermomechanical run (needs `strain_rate`).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Transient runs stop when |Q_hot − Q_cold| ≤ flux_tolerance · |Q_hot|; default 1e-6.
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
    /// Weave conductivity ([`WeaveDirection`]): the axis of a woven cell, `"warp"` (x),
    /// `"weft"` (y) or `"through_thickness"` (z), with the cell's own end depth and section.
    #[serde(default)]
    pub direction: Option<WeaveDirection>,
    /// Particles within `end_length` (m) of either end plane are held; default half the
    /// smallest bond rest length (the end spheres of fibers that reach the end planes); with
    /// `direction` the largest fiber diameter in the plane, half the largest radius through the
    /// thickness.
    #[serde(default)]
    pub end_length: Option<f64>,
    /// k_ref (W/(m·K)), e.g. the as-generated weave's conductivity: the summary adds
    /// `normalized_conductivity` = k_eff / k_ref.
    #[serde(default)]
    pub reference_conductivity: Option<f64>,
    /// Reference area A_ref (m²); default the fiber cross-section averaged along the axis,
    /// Σ π r_i² ℓ_i / ℓ ("area averaging"; ℓ_i / ℓ the fraction of the network's axial extent
    /// that fiber i covers: 1 for continuous fibers, so Σ π r²).
    #[serde(default)]
    pub reference_area: Option<f64>,
}

/// How the conductivity study reaches steady state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HeatMethod {
    #[default]
    Direct,
    Explicit,
    Implicit,
}

impl HeatMethod {
    pub fn name(self) -> &'static str {
        match self {
            HeatMethod::Direct => "direct",
            HeatMethod::Explicit => "explicit",
            HeatMethod::Implicit => "implicit",
        }
    }
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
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

/// The conductivity direction of a woven cell (warps along x, wefts along y, the thickness
/// along z, as the weave generators build it). The hot and cold end planes are the two bounding
/// planes of the cell normal to it — the extreme node (sphere centre) coordinates along it, so
/// the yarn ends' faces in the plane and the outermost fiber axes through the thickness — and
/// the nodes within `end_length` of each plane are held: by default the largest fiber diameter
/// in the plane (the ends of every fiber of a crimped yarn, whose end faces the slope spreads by
/// up to h/2 sin θ along the axis), half the largest radius through the thickness (the crowns of
/// the outermost fibers).
/// The reference area is the cell's section normal to it: the in-plane node extents, and the
/// thickness max(z + r) − min(z − r). Heat that enters the yarns reaching the hot plane passes
/// to the others only through contacts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeaveDirection {
    Warp,
    Weft,
    ThroughThickness,
}

impl WeaveDirection {
    pub fn axis(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        ["warp", "weft", "through_thickness"][self as usize]
    }
}

/// The section of a woven cell normal to `axis` (m²): the node extents across it in the plane
/// (x, y), and the thickness max(z + r) − min(z − r) (see [`WeaveDirection`]).
fn cell_section(points: &[[f64; 3]], radius: &[f64], axis: usize) -> f64 {
    (0..3)
        .filter(|&k| k != axis)
        .map(|k| {
            let pad = |i: usize| if k == 2 { radius[i] } else { 0.0 };
            let lo = (0..points.len())
                .map(|i| points[i][k] - pad(i))
                .fold(f64::INFINITY, f64::min);
            let hi = (0..points.len())
                .map(|i| points[i][k] + pad(i))
                .fold(f64::NEG_INFINITY, f64::max);
            hi - lo
        })
        .product()
}

fn default_flux_tolerance() -> f64 {
    1e-6
}

impl TestKeys for Conductivity {
    const KIND: &'static str = "conductivity";
    const TABLES: &'static [&'static str] = &["heat", "contact", "particle", "resin", "infusion"];
    const LOAD: &'static str = "test.applied_strain";
    const PARTICLE_SET: bool = true;
}

impl Study for Conductivity {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_conductivity(path, self, &case.heat)?;
        if case.particle_set().is_some() {
            return super::conductivity_network::check(self, case, path);
        }
        if let Some((infused, _)) = case.infusion() {
            super::conductivity_infused::check(self, case, infused, path)?;
        } else if case.given.contains(&"resin") {
            return Err(CaseError::new(
                path,
                "resin",
                "[resin] is read by the conductivity test only on a resin network or with \
                 [infusion]; remove it"
                    .into(),
            ));
        }
        if self.strain_rate.is_none()
            && case.representation == Representation::Particle
            && case.given.contains(&"particle")
        {
            return Err(CaseError::new(
                path,
                "particle",
                "[particle] is read by the conductivity test only in a strained run \
                 (test.strain_rate, the bond mechanics); remove it"
                    .into(),
            ));
        }
        if self.strain_rate.is_some()
            && case.heat.spacing.is_some()
            && case.particle.sphere_spacing.is_some()
        {
            return Err(CaseError::new(
                path,
                "heat.spacing",
                "a strained particle run uses one set of spheres for heat and mechanics: give \
                 heat.spacing or particle.sphere_spacing, not both"
                    .into(),
            ));
        }
        // Spheres at `heat.spacing` (default 2r) along every fiber.
        let particles: f64 = case
            .fibers()
            .fibers
            .iter()
            .map(|f| f.length() / case.heat.spacing.unwrap_or(2.0 * f.radius) + 1.0)
            .sum();
        check_particle_memory(path, "heat.spacing", particles)
    }

    /// One steady state.
    fn steps(&self) -> usize {
        1
    }

    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        if case.particle_set().is_some() {
            return super::conductivity_network::run(self, case, recorder);
        }
        if self.strain_rate.is_some() {
            return super::conductivity_strain::run(self, case, fibers, recorder);
        }
        let mut model = ThermalModel::build(
            self,
            case.representation,
            &case.heat,
            case.contact,
            &case.material,
            fibers,
        )?;
        let resin = match case.infusion() {
            Some((infused, _)) => Some(super::conductivity_infused::add_resin(
                &mut model, self, case, fibers, infused,
            )?),
            None => None,
        };
        let solution = model.solve(self, &case.heat, recorder)?;
        recorder.heat(&HeatFrame {
            positions: &model.positions,
            radius: &model.radius,
            fiber_id: &model.fiber,
            temperature: &solution.temperature,
            links: &model.links,
            conductance: &model.conductance,
        })?;
        let mut out = report(self, case.representation, &model, &solution);
        if let (Some(heat), Some((_, summary))) = (&resin, case.infusion()) {
            super::conductivity_infused::report(
                heat,
                summary,
                self,
                solution.heat_flow(),
                model.length,
                &mut out,
            );
        }
        Ok(out)
    }
}

/// The conductivity test and `[heat]` settings: every value finite and in range.
fn check_conductivity(path: &Path, c: &Conductivity, h: &HeatSettings) -> Result<(), CaseError> {
    positive(path, "test.t_cold", c.t_cold)?;
    positive(path, "test.t_hot", c.t_hot)?;
    if c.t_hot <= c.t_cold {
        return Err(CaseError::new(
            path,
            "test.t_hot",
            format!("must exceed t_cold ({} K), got {} K", c.t_cold, c.t_hot),
        ));
    }
    if !(c.applied_strain.is_finite() && c.applied_strain > -1.0) {
        return Err(CaseError::new(
            path,
            "test.applied_strain",
            format!("must be a finite strain > -1, got {}", c.applied_strain),
        ));
    }
    if !c.applied_twist.is_finite() {
        return Err(CaseError::new(
            path,
            "test.applied_twist",
            format!("must be finite (rad/m), got {}", c.applied_twist),
        ));
    }
    if !(0.0..1.0).contains(&c.applied_compaction) {
        return Err(CaseError::new(
            path,
            "test.applied_compaction",
            format!(
                "must be a fraction in [0, 1) (the relative move toward the axis), got {}",
                c.applied_compaction
            ),
        ));
    }
    match (c.strain_rate, c.duration) {
        (Some(rate), Some(duration)) => {
            if !(rate.is_finite() && rate != 0.0) {
                return Err(CaseError::new(
                    path,
                    "test.strain_rate",
                    format!("must be a finite, non-zero strain rate (1/s), got {rate}"),
                ));
            }
            positive(path, "test.duration", duration)?;
            if rate * duration <= -1.0 {
                return Err(CaseError::new(
                    path,
                    "test.duration",
                    format!(
                        "strain_rate x duration = {} compresses the fibers to zero length; \
                         shorten the run or lower |strain_rate|",
                        rate * duration
                    ),
                ));
            }
            if c.applied_strain != 0.0 || c.applied_twist != 0.0 || c.applied_compaction != 0.0 {
                return Err(CaseError::new(
                    path,
                    "test.strain_rate",
                    "a strained run starts from the undeformed fibers: remove applied_strain, \
                     applied_twist and applied_compaction"
                        .into(),
                ));
            }
            if c.method != HeatMethod::Direct {
                return Err(CaseError::new(
                    path,
                    "test.method",
                    "a strained run steps the heat itself (explicit on particles, implicit on \
                     lines); remove method"
                        .into(),
                ));
            }
        }
        (Some(_), None) => {
            return Err(CaseError::new(
                path,
                "test.duration",
                "test.strain_rate needs test.duration (s), the length of the strained run".into(),
            ))
        }
        (None, Some(_)) => {
            return Err(CaseError::new(
                path,
                "test.strain_rate",
                "test.duration is the length of a strained run: give test.strain_rate (1/s) too, \
                 or remove duration"
                    .into(),
            ))
        }
        (None, None) => {}
    }
    if c.direction.is_some() && c.axis.is_some() {
        return Err(CaseError::new(
            path,
            "test.axis",
            "give either axis or direction (a weave's axis with its cell's end planes and \
             section), not both"
                .into(),
        ));
    }
    if c.direction.is_some() && c.strain_rate.is_some() {
        return Err(CaseError::new(
            path,
            "test.direction",
            "a strained run stretches along axis; direction (a weave cell's steady \
             conductivity) is not built for it: remove one"
                .into(),
        ));
    }
    if let Some(dt) = c.timestep {
        positive(path, "test.timestep", dt)?;
        if c.method == HeatMethod::Explicit {
            return Err(CaseError::new(
                path,
                "test.timestep",
                "is the implicit time step; explicit runs take heat.timestep".into(),
            ));
        }
        if c.method == HeatMethod::Direct && c.strain_rate.is_none() {
            return Err(CaseError::new(
                path,
                "test.timestep",
                "the direct solve has no time step: set method = \"implicit\" or remove it"
                    .into(),
            ));
        }
    }
    if !(c.flux_tolerance > 0.0 && c.flux_tolerance < 1.0) {
        return Err(CaseError::new(
            path,
            "test.flux_tolerance",
            format!("must lie in (0, 1), got {}", c.flux_tolerance),
        ));
    }
    for (key, v) in [
        ("test.contact_conductance", c.contact_conductance),
        ("test.contact_conductivity", c.contact_conductivity),
    ] {
        non_negative(path, key, v, "")?;
    }
    if c.contact_conductance > 0.0 && c.contact_conductivity > 0.0 {
        return Err(CaseError::new(
            path,
            "test.contact_conductivity",
            "give either contact_conductance (Q = h pi a^2 dT) or contact_conductivity              (Q = 2 k a dT), not both"
                .into(),
        ));
    }
    for (key, v) in [
        ("test.end_length", c.end_length),
        ("test.reference_area", c.reference_area),
        ("test.reference_conductivity", c.reference_conductivity),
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
            return Err(CaseError::new(path, key, "must be at least 1".into()));
        }
    }
    Ok(())
}

/// The particle chains of a study as a thermal network, with its held end regions.
pub(crate) struct ThermalModel {
    pub(crate) network: ConductanceNetwork,
    /// Heat capacity C_i = c_p m_i per particle (J/K).
    pub(crate) capacity: Vec<f64>,
    /// Initial temperatures: T_hot in the hot region, T_cold elsewhere (K).
    pub(crate) temperature: Vec<f64>,
    pub(crate) fixed: Vec<bool>,
    pub(crate) hot: Vec<usize>,
    pub(crate) cold: Vec<usize>,
    /// Reference distance L₀ between the held regions along the axis (m).
    pub(crate) length: f64,
    pub(crate) reference_area: f64,
    /// Σ k_i π r_i² ℓ_i / ℓ (W·m/K): the fibers' axial conductance per unit length if each
    /// conducted alone and straight, ℓ_i / ℓ the fraction of the axial extent fiber i covers.
    pub(crate) area_conductance: f64,
    /// Σ π r_i² ℓ_i / ℓ (m²): the fibers' cross-section averaged along the axis.
    pub(crate) fiber_section: f64,
    pub(crate) bonds: usize,
    pub(crate) contacts: usize,
    /// Total area (m²) and conductance (W/K) of the conducting contacts.
    pub(crate) contact_area: f64,
    pub(crate) contact_conductance: f64,
    /// Slowest diffusion time estimate τ = max(ρ c_p / k) L₀² / π² (s): the default implicit
    /// time step is τ / 50.
    pub(crate) diffusion_time: f64,
    pub(crate) axis: usize,
    /// Undeformed positions, and per rod (bond or segment): rest length, k̂ and end nodes.
    pub(crate) reference: Vec<[f64; 3]>,
    pub(crate) rest_length: Vec<f64>,
    pub(crate) rod_khat: Vec<f64>,
    pub(crate) rod_pairs: Vec<[usize; 2]>,
    /// Nodes (sphere centres or line nodes) in the deformed configuration (m), radii (m) and
    /// fibers, for output.
    pub(crate) positions: Vec<[f64; 3]>,
    pub(crate) radius: Vec<f64>,
    pub(crate) fiber: Vec<usize>,
    /// The conducting links (bonds, then contacts) and their conductances (W/K).
    pub(crate) links: Vec<[usize; 2]>,
    pub(crate) conductance: Vec<f64>,
}

/// How the steady state was reached.
pub(crate) struct Solution {
    pub(crate) temperature: Vec<f64>,
    pub(crate) heat_out_of_hot: f64,
    pub(crate) heat_into_cold: f64,
    /// Explicit steps taken (0 for the direct solve).
    pub(crate) steps: usize,
    /// Explicit time step (s), 0 for the direct solve.
    pub(crate) timestep: f64,
    pub(crate) floating: usize,
    pub(crate) seconds: f64,
    /// (step, heat out of hot, heat into cold) on the way to steady state; the direct solve has
    /// its one final state.
    pub(crate) history: Vec<(usize, f64, f64)>,
}

impl Solution {
    pub(crate) fn heat_flow(&self) -> f64 {
        0.5 * (self.heat_out_of_hot + self.heat_into_cold)
    }
}

impl ThermalModel {
    /// The thermal network of the case's representation: particle chains or line nodes.
    pub(crate) fn build(
        test: &Conductivity,
        representation: Representation,
        heat: &HeatSettings,
        contact: Option<ContactSettings>,
        materials: &[Material],
        fibers: &FiberSet,
    ) -> Result<ThermalModel, StudyError> {
        match representation {
            Representation::Particle => {
                let chains = fibers_to_chains(fibers, heat.spacing, heat.sphere_diameter);
                let rods = Rods {
                    reference: chains.positions,
                    pairs: chains.bonds,
                    fiber: chains.fiber,
                    radius: chains.radii,
                };
                Self::assemble(test, materials, fibers, rods, &mut |positions, radius, fiber| {
                    Ok(sphere_contacts(test, positions, radius, fiber))
                })
            }
            Representation::Line => {
                let (model, state) = beam_model(materials, fibers)?;
                let segments = contact_segments(&model);
                let mut settings = contact.unwrap_or_default();
                settings.excluded_neighbours =
                    settings.excluded_neighbours.max(arc_neighbours(&model));
                let nodes = model.node_dof.len();
                let (mut fiber, mut radius) = (vec![0; nodes], vec![0.0; nodes]);
                for (f, block) in model.fibers.iter().enumerate() {
                    for n in block.nodes.clone() {
                        fiber[n] = f;
                        radius[n] = block.section.radius;
                    }
                }
                let rods = Rods {
                    reference: node_positions(&model, &state),
                    pairs: model.segments.iter().map(|s| s.nodes).collect(),
                    fiber,
                    radius,
                };
                Self::assemble(test, materials, fibers, rods, &mut |positions, _, _| {
                    let c = contact_conduction(positions, &segments, &settings, contact_law(test));
                    Ok(Contacts {
                        links: c.links,
                        count: c.zone_area.len(),
                        area: c.zone_area.iter().fold(0.0, |a, b| a + b),
                        conductance: c.zone_conductance.iter().fold(0.0, |a, b| a + b),
                    })
                })
            }
        }
    }

    /// The network of `rods` (particles and bonds, or line nodes and segments): end regions,
    /// the applied deformation, rod conductances G = k̂ l₀ / l², the contacts that `contacts`
    /// finds in the deformed configuration (positions, node radius, node fiber), capacities.
    fn assemble(
        test: &Conductivity,
        materials: &[Material],
        fibers: &FiberSet,
        rods: Rods,
        contacts: &mut ContactFinder,
    ) -> Result<ThermalModel, StudyError> {
        let n = rods.reference.len();
        // Per-fiber k and (ρ, c_p).
        let mut khat = Vec::with_capacity(fibers.fibers.len());
        let mut heat_per_length = Vec::with_capacity(fibers.fibers.len());
        for (f, fiber) in fibers.fibers.iter().enumerate() {
            let m = materials
                .iter()
                .find(|m| m.name == fiber.material)
                .ok_or_else(|| {
                    StudyError::Input(format!(
                        "geometry.fibers[{f}].material: unknown material `{}`",
                        fiber.material
                    ))
                })?;
            let k = m.conductivity.ok_or_else(|| {
                StudyError::Input(format!(
                    "material `{}`: the conductivity study needs `conductivity` (W/(m·K)) in \
                     its [[material]] table",
                    m.name
                ))
            })?;
            let cp = match (m.heat_capacity, test.method, test.strain_rate) {
                (Some(cp), _, _) => cp,
                (None, HeatMethod::Direct, None) => 1.0,
                // The direct solve uses capacities only to weight floating pieces, whose
                // initial temperatures are all T_cold: any positive weight gives T_cold.
                (None, method, _) => {
                    return Err(StudyError::Input(format!(
                        "material `{}`: {} needs `heat_capacity` (J/(kg·K)) in its \
                         [[material]] table",
                        m.name,
                        if test.strain_rate.is_some() {
                            "a run with strain_rate (a transient)".to_string()
                        } else {
                            format!("method = \"{}\"", method.name())
                        }
                    )))
                }
            };
            let area = PI * fiber.radius * fiber.radius;
            khat.push(k * area);
            heat_per_length.push(cp * m.density * area);
        }

        let reference = &rods.reference;
        let axis = match (test.direction, test.axis) {
            (Some(d), _) => d.axis(),
            (None, Some(a)) => a.index(),
            (None, None) => longest_side(reference),
        };
        let s: Vec<f64> = reference.iter().map(|p| p[axis]).collect();
        let (s_min, s_max) = s
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let rest_length: Vec<f64> = rods
            .pairs
            .iter()
            .map(|&[i, j]| distance(&reference[i], &reference[j]))
            .collect();
        let min_rest = rest_length.iter().copied().fold(f64::INFINITY, f64::min);
        let largest_radius = rods.radius.iter().copied().fold(0.0, f64::max);
        let end_length = test.end_length.unwrap_or(match test.direction {
            Some(WeaveDirection::ThroughThickness) => 0.5 * largest_radius,
            Some(_) => 2.0 * largest_radius,
            None => 0.5 * min_rest,
        });
        let hot: Vec<usize> = (0..n).filter(|&i| s[i] <= s_min + end_length).collect();
        let cold: Vec<usize> = (0..n).filter(|&i| s[i] >= s_max - end_length).collect();
        let hot_face = hot.iter().map(|&i| s[i]).fold(f64::NEG_INFINITY, f64::max);
        let cold_face = cold.iter().map(|&i| s[i]).fold(f64::INFINITY, f64::min);
        let length = cold_face - hot_face;
        if length <= 0.0 {
            return Err(StudyError::Input(format!(
                "test.end_length: end regions of {end_length:e} m leave no free span along the \
                 axis (network length {:e} m); use a smaller end_length",
                s_max - s_min
            )));
        }

        // Deformed configuration: compaction toward and twist about the axis, then uniform
        // axial stretch.
        let centre = transverse_centroid(reference, axis);
        let deformation = Deformation {
            strain: test.applied_strain,
            twist: test.applied_twist,
            compaction: test.applied_compaction,
        };
        let positions: Vec<[f64; 3]> = reference
            .iter()
            .map(|p| deformation.apply(*p, axis, s_min, centre))
            .collect();
        let rod_khat: Vec<f64> = rods.pairs.iter().map(|&[i, _]| khat[rods.fiber[i]]).collect();
        let mut links = rod_links(&rods.pairs, &rest_length, &rod_khat, &positions);
        let found = contacts(&positions, &rods.radius, &rods.fiber)?;
        links.extend_from_slice(&found.links);
        let network = ConductanceNetwork::new(n, &links).map_err(heat_error)?;

        // Lumped fiber heat capacity: each rod gives half its rest length to each end.
        let mut capacity = vec![0.0; n];
        for (&[i, j], &l0) in rods.pairs.iter().zip(&rest_length) {
            let c = 0.5 * heat_per_length[rods.fiber[i]] * l0;
            capacity[i] += c;
            capacity[j] += c;
        }
        let mut temperature = vec![test.t_cold; n];
        let mut fixed = vec![false; n];
        for &i in &hot {
            temperature[i] = test.t_hot;
            fixed[i] = true;
        }
        for &i in &cold {
            fixed[i] = true;
        }
        // Area averaging: fiber cross-sections (and Σ k_i A_i) over a cross-section, averaged
        // along the axis, i.e. each fiber weighted by the fraction of the network's axial
        // extent it covers (1 for a continuous fiber; the pieces of a stretch-broken fiber add
        // up to 1 less its gaps).
        let mut extent = vec![(f64::INFINITY, f64::NEG_INFINITY); fibers.fibers.len()];
        for (&f, &si) in rods.fiber.iter().zip(&s) {
            extent[f] = (extent[f].0.min(si), extent[f].1.max(si));
        }
        let span = (s_max - s_min).max(f64::MIN_POSITIVE);
        let covered: Vec<f64> = extent
            .iter()
            .map(|&(lo, hi)| (hi - lo).max(0.0) / span)
            .collect();
        let fiber_section = fibers
            .fibers
            .iter()
            .zip(&covered)
            .map(|(f, c)| PI * f.radius * f.radius * c)
            .sum();
        let reference_area = test.reference_area.unwrap_or_else(|| {
            if test.direction.is_some() {
                return cell_section(reference, &rods.radius, axis);
            }
            fiber_section
        });
        let area_conductance = khat.iter().zip(&covered).map(|(k, c)| k * c).sum();
        let diffusion_time = khat
            .iter()
            .zip(&heat_per_length)
            .map(|(k, c)| c / k)
            .fold(0.0, f64::max)
            * length
            * length
            / (PI * PI);
        Ok(ThermalModel {
            network,
            capacity,
            temperature,
            fixed,
            hot,
            cold,
            length,
            reference_area,
            area_conductance,
            fiber_section,
            bonds: rods.pairs.len(),
            contacts: found.count,
            contact_area: found.area,
            contact_conductance: found.conductance,
            diffusion_time,
            axis,
            links: links.iter().map(|l| [l.i, l.j]).collect(),
            conductance: links.iter().map(|l| l.g).collect(),
            reference: rods.reference.clone(),
            rest_length,
            rod_khat,
            rod_pairs: rods.pairs,
            positions,
            radius: rods.radius,
            fiber: rods.fiber,
        })
    }

    /// The steady state, direct or by explicit steps (progress reported every history row).
    pub(crate) fn solve(
        &self,
        test: &Conductivity,
        settings: &HeatSettings,
        recorder: &Recorder,
    ) -> Result<Solution, StudyError> {
        let mut temperature = self.temperature.clone();
        let start = Instant::now();
        let mut solution = match test.method {
            HeatMethod::Direct => {
                recorder.progress(Phase::SteadyState, 0, 1);
                let floating = self
                    .network
                    .steady_state(&mut temperature, &self.capacity, &self.fixed)
                    .map_err(heat_error)?;
                let (heat_out_of_hot, heat_into_cold) = self.end_fluxes(&temperature);
                Solution {
                    temperature,
                    heat_out_of_hot,
                    heat_into_cold,
                    steps: 0,
                    timestep: 0.0,
                    floating,
                    seconds: 0.0,
                    history: vec![(0, heat_out_of_hot, heat_into_cold)],
                }
            }
            HeatMethod::Implicit => self.solve_implicit(test, settings, recorder, &mut temperature)?,
            HeatMethod::Explicit => {
                let limit = self.network.stable_timestep(&self.capacity, &self.fixed);
                let dt = settings.timestep.unwrap_or(0.5 * limit);
                if dt > limit {
                    return Err(StudyError::Input(format!(
                        "heat.timestep: {dt:e} s exceeds the stability limit {limit:e} s \
                         (min C_i / sum_j G_ij); use a smaller step or leave it out"
                    )));
                }
                if !dt.is_finite() {
                    return Err(StudyError::Input(
                        "the network has no conducting link to step explicitly".into(),
                    ));
                }
                let run = ExplicitRun {
                    dt,
                    tolerance: test.flux_tolerance,
                    check_every: 1,
                    max_steps: settings.max_steps,
                };
                let mut history = Vec::new();
                let r = run_to_steady_state(
                    &self.network,
                    &mut temperature,
                    &self.capacity,
                    &self.fixed,
                    &self.hot,
                    &self.cold,
                    &run,
                    &mut |step, out_of_hot, into_cold| {
                        if step % settings.history_every == 0 {
                            history.push((step, out_of_hot, into_cold));
                            recorder.progress(Phase::HeatStep, step, settings.max_steps);
                        }
                    },
                )
                .map_err(heat_error)?;
                if history.last().is_none_or(|h| h.0 != r.steps) {
                    history.push((r.steps, r.heat_out_of_hot, r.heat_into_cold));
                }
                Solution {
                    temperature,
                    heat_out_of_hot: r.heat_out_of_hot,
                    heat_into_cold: r.heat_into_cold,
                    steps: r.steps,
                    timestep: dt,
                    floating: 0,
                    seconds: 0.0,
                    history,
                }
            }
        };
        solution.seconds = start.elapsed().as_secs_f64();
        Ok(solution)
    }

    /// The implicit time step: `test.timestep` or τ / 50.
    pub(crate) fn implicit_timestep(&self, test: &Conductivity) -> f64 {
        test.timestep.unwrap_or(self.diffusion_time / 50.0)
    }

    /// Backward-Euler steps from the initial temperatures until the end fluxes balance.
    fn solve_implicit(
        &self,
        test: &Conductivity,
        settings: &HeatSettings,
        recorder: &Recorder,
        temperature: &mut [f64],
    ) -> Result<Solution, StudyError> {
        let dt = self.implicit_timestep(test);
        let run = ImplicitRun {
            dt,
            tolerance: test.flux_tolerance,
            max_steps: settings.max_steps,
        };
        let mut history = Vec::new();
        let stepper =
            ImplicitStepper::new(&self.network, temperature, &self.capacity, &self.fixed, dt)
                .map_err(heat_error)?;
        let r = run_implicit_to_steady_state(
            &stepper,
            &self.network,
            temperature,
            (&self.hot, &self.cold),
            &run,
            &mut |step, out_of_hot, into_cold| {
                history.push((step, out_of_hot, into_cold));
                recorder.progress(Phase::HeatStep, step, settings.max_steps);
            },
        )
        .map_err(heat_error)?;
        Ok(Solution {
            temperature: temperature.to_vec(),
            heat_out_of_hot: r.heat_out_of_hot,
            heat_into_cold: r.heat_into_cold,
            steps: r.steps,
            timestep: dt,
            floating: 0,
            seconds: 0.0,
            history,
        })
    }

    /// Heat leaving the hot region and entering the cold region (W) at `temperature`.
    /// Wall time per explicit step (s), from `steps` steps at half the stable time step.
    pub(crate) fn seconds_per_explicit_step(&self, steps: usize) -> f64 {
        let mut t = self.temperature.clone();
        let mut q = vec![0.0; t.len()];
        let dt = 0.5 * self.network.stable_timestep(&self.capacity, &self.fixed);
        let start = Instant::now();
        for _ in 0..steps {
            self.network
                .explicit_step(&mut t, &self.capacity, &self.fixed, dt, &mut q);
        }
        start.elapsed().as_secs_f64() / steps.max(1) as f64
    }

    pub(crate) fn end_fluxes(&self, temperature: &[f64]) -> (f64, f64) {
        end_fluxes(&self.network, temperature, &self.hot, &self.cold)
    }
}

/// Finds the conducting contacts of a deformed configuration (node positions, radii, fibers).
type ContactFinder<'a> = dyn FnMut(&[[f64; 3]], &[f64], &[usize]) -> Result<Contacts, StudyError> + 'a;

/// The rods of a network (bonds of particle chains, or segments of lines) on their nodes.
struct Rods {
    reference: Vec<[f64; 3]>,
    pairs: Vec<[usize; 2]>,
    fiber: Vec<usize>,
    radius: Vec<f64>,
}

/// The conducting contacts found in a deformed configuration.
struct Contacts {
    links: Vec<Link>,
    count: usize,
    area: f64,
    conductance: f64,
}

/// Rod links G = k̂ l₀ / l² at the node `positions`.
pub(crate) fn rod_links(pairs: &[[usize; 2]], rest: &[f64], khat: &[f64], positions: &[[f64; 3]]) -> Vec<Link> {
    pairs
        .iter()
        .zip(rest.iter().zip(khat))
        .map(|(&[i, j], (&l0, &k))| Link {
            i,
            j,
            g: rod_conductance(k, l0, distance(&positions[i], &positions[j])),
        })
        .collect()
}

/// The contact law of the test's keys.
fn contact_law(test: &Conductivity) -> ContactLaw {
    if test.contact_conductance > 0.0 {
        ContactLaw::Area {
            h: test.contact_conductance,
        }
    } else if test.contact_conductivity > 0.0 {
        ContactLaw::Radius {
            k: test.contact_conductivity,
        }
    } else {
        ContactLaw::Insulating
    }
}

/// Contacts of overlapping spheres of different fibers, G = h π a² or 2 k_c a, a = √(R* δ).
fn sphere_contacts(
    test: &Conductivity,
    positions: &[[f64; 3]],
    radius: &[f64],
    fiber: &[usize],
) -> Contacts {
    let law = contact_law(test);
    let mut found = Contacts {
        links: Vec::new(),
        count: 0,
        area: 0.0,
        conductance: 0.0,
    };
    if law == ContactLaw::Insulating {
        return found;
    }
    for (i, j, overlap) in overlapping_pairs(positions, radius, fiber) {
        let a = contact_radius(radius[i], radius[j], overlap);
        let g = law.conductance(a);
        if g > 0.0 {
            found.links.push(Link { i, j, g });
            found.count += 1;
            found.area += PI * a * a;
            found.conductance += g;
        }
    }
    found
}

pub(crate) fn report(
    test: &Conductivity,
    representation: Representation,
    model: &ThermalModel,
    solution: &Solution,
) -> StudyOutput {
    let dt = test.t_hot - test.t_cold;
    let q = solution.heat_flow();
    let mut out = StudyOutput::default();
    out.set(
        "conductivity_w_per_mk",
        q * model.length / (model.reference_area * dt),
    );
    // The seeds' normalisation: k_eff over the area average Σ k_i A_i / A_ref; A_ref cancels,
    // so the ratio is G L₀ / Σ k_i A_i whatever reference area is chosen.
    let area_average = model.area_conductance / model.reference_area;
    out.set("area_average_conductivity_w_per_mk", area_average);
    out.set(
        "conductivity_ratio_to_area_average",
        q * model.length / (model.area_conductance * dt),
    );
    out.set("heat_flow_w", q);
    out.set("conductance_w_per_k", q / dt);
    out.set("reference_area_m2", model.reference_area);
    out.set("length_m", model.length);
    out.count("steps_to_steady_state", solution.steps);
    out.set("timestep_s", solution.timestep);
    out.set(
        "time_to_steady_state_s",
        solution.steps as f64 * solution.timestep,
    );
    out.set(
        "heat_balance",
        (solution.heat_out_of_hot - solution.heat_into_cold).abs()
            / solution.heat_out_of_hot.abs().max(f64::MIN_POSITIVE),
    );
    out.set("solve_seconds", solution.seconds);
    out.count("particles", model.network.len());
    out.count("bonds", model.bonds);
    out.count("contacts", model.contacts);
    out.set("contact_area_m2", model.contact_area);
    out.set("contact_conductance_w_per_k", model.contact_conductance);
    if representation == Representation::Line {
        out.count("nodes", model.network.len());
        out.count("segments", model.bonds);
    }
    out.count("floating_particles", solution.floating);
    out.summary.insert(
        "method".into(),
        Value::from(test.method.name()),
    );
    out.summary.insert(
        "axis".into(),
        Value::from(["x", "y", "z"][model.axis].to_string()),
    );
    if let Some(d) = test.direction {
        out.summary.insert("direction".into(), Value::from(d.name()));
    }
    if let Some(k_ref) = test.reference_conductivity {
        out.set(
            "normalized_conductivity",
            q * model.length / (model.reference_area * dt) / k_ref,
        );
    }
    // k(t) from the heat reaching the cold end: it rises to k_eff (the seeds' conductivity vs time).
    out.history = History::new(&[
        "step",
        "time_s",
        "heat_out_of_hot_w",
        "heat_into_cold_w",
        "conductivity_w_per_mk",
    ]);
    let to_conductivity = model.length / (model.reference_area * dt);
    for &(step, out_of_hot, into_cold) in &solution.history {
        out.history.push(vec![
            step as f64,
            step as f64 * solution.timestep,
            out_of_hot,
            into_cold,
            into_cold * to_conductivity,
        ]);
    }
    let mut csv = String::from(match representation {
        Representation::Particle => "particle,temperature_k\n",
        Representation::Line => "node,temperature_k\n",
    });
    for (i, t) in solution.temperature.iter().enumerate() {
        csv.push_str(&format!("{i},{t:e}\n"));
    }
    out.files.push(("temperatures.csv".into(), csv));
    out
}

pub(crate) fn heat_error(e: HeatError) -> StudyError {
    match e {
        HeatError::Input(m) => StudyError::Input(m),
        HeatError::Solver(m) => StudyError::Solver(m),
    }
}

pub(crate) fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Index of the longest side of the bounding box.
fn longest_side(points: &[[f64; 3]]) -> usize {
    let extent = |k: usize| {
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[k]), hi.max(p[k]))
            });
        hi - lo
    };
    (0..3)
        .max_by(|&a, &b| extent(a).total_cmp(&extent(b)))
        .unwrap_or(0)
}

/// Mean of the two coordinates transverse to `axis` (the twist axis passes through it).
fn transverse_centroid(points: &[[f64; 3]], axis: usize) -> [f64; 2] {
    let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
    let n = points.len().max(1) as f64;
    [
        points.iter().map(|p| p[b]).sum::<f64>() / n,
        points.iter().map(|p| p[c]).sum::<f64>() / n,
    ]
}

/// The kinematic deformation applied before solving: lateral compaction c, twist τ, strain ε.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Deformation {
    strain: f64,
    twist: f64,
    compaction: f64,
}

impl Deformation {
    /// Compact toward and twist by τ s about the axis line through `centre`, then stretch along
    /// the axis by (1 + ε): s = x_axis − s_min, x_⊥ ↦ centre + (1 − c) R(τ s)(x_⊥ − centre),
    /// s ↦ (1 + ε) s.
    fn apply(&self, p: [f64; 3], axis: usize, s_min: f64, centre: [f64; 2]) -> [f64; 3] {
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        let s = p[axis] - s_min;
        let (sin, cos) = (self.twist * s).sin_cos();
        let keep = 1.0 - self.compaction;
        let (u, v) = (keep * (p[b] - centre[0]), keep * (p[c] - centre[1]));
        let mut q = [0.0; 3];
        q[axis] = s_min + (1.0 + self.strain) * s;
        q[b] = centre[0] + cos * u - sin * v;
        q[c] = centre[1] + sin * u + cos * v;
        q
    }
}

/// Overlaps below this fraction of R_i + R_j are round-off (touching spheres), not contacts.
const ROUND_OFF: f64 = 1e-12;

/// Pairs (i, j, overlap), i < j, of spheres from different fibers whose centres are closer than
/// R_i + R_j, by a sorted cell list (cells of the largest diameter, 27-cell stencil).
fn overlapping_pairs(
    positions: &[[f64; 3]],
    radii: &[f64],
    fiber: &[usize],
) -> Vec<(usize, usize, f64)> {
    let cell = 2.0 * radii.iter().copied().fold(0.0, f64::max);
    if cell <= 0.0 {
        return Vec::new();
    }
    let key = |p: &[f64; 3]| p.map(|x| (x / cell).floor() as i64);
    let mut sorted: Vec<([i64; 3], usize)> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| (key(p), i))
        .collect();
    sorted.sort_unstable();
    positions
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, p)| {
            let k = key(p);
            let mut found = Vec::new();
            for d in 0..27i64 {
                let target = [k[0] + d % 3 - 1, k[1] + (d / 3) % 3 - 1, k[2] + d / 9 - 1];
                let lo = sorted.partition_point(|(c, _)| *c < target);
                for &(c, j) in &sorted[lo..] {
                    if c != target {
                        break;
                    }
                    if j > i && fiber[j] != fiber[i] {
                        let reach = radii[i] + radii[j];
                        let overlap = reach - distance(p, &positions[j]);
                        if overlap > ROUND_OFF * reach {
                            found.push((i, j, overlap));
                        }
                    }
                }
            }
            found.sort_unstable_by_key(|&(_, j, _)| j);
            found
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_list_finds_exactly_the_overlapping_pairs() {
        // Random spheres; compare with the all-pairs search.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 400;
        let positions: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                [
                    rng.gen::<f64>() * 5.0,
                    rng.gen::<f64>() * 5.0,
                    rng.gen::<f64>() - 3.0,
                ]
            })
            .collect();
        let radii: Vec<f64> = (0..n).map(|_| 0.1 + 0.2 * rng.gen::<f64>()).collect();
        let fiber: Vec<usize> = (0..n).map(|i| i % 7).collect();
        let found = overlapping_pairs(&positions, &radii, &fiber);
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = radii[i] + radii[j];
                let overlap = reach - distance(&positions[i], &positions[j]);
                if fiber[i] != fiber[j] && overlap > ROUND_OFF * reach {
                    brute.push((i, j, overlap));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(found, brute);
    }

    #[test]
    fn deformation_stretches_and_twists_about_the_axis() {
        let deformation = Deformation {
            strain: 0.1,
            twist: PI / 2.0,
            compaction: 0.0,
        };
        let p = deformation.apply([2.0, 1.0, 0.0], 0, 1.0, [0.0, 0.0]);
        // s = 1: axial 1 + 1.1, transverse (1, 0) turned by 90°.
        assert!((p[0] - 2.1).abs() < 1e-15);
        assert!(p[1].abs() < 1e-15 && (p[2] - 1.0).abs() < 1e-15);
        // Compaction 0.25 moves the transverse offset to 3/4 of itself, then turns it.
        let compacted = Deformation {
            compaction: 0.25,
            ..deformation
        };
        let p = compacted.apply([2.0, 1.0, 0.0], 0, 1.0, [0.0, 0.0]);
        assert!(p[1].abs() < 1e-15 && (p[2] - 0.75).abs() < 1e-15);
    }
}
