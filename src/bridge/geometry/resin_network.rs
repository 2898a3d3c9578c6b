//! `[geometry] kind = "resin_network"`: phenolic resin as a random bonded particle network
//! (seed 000: "porosity and crosslinking to resin model"), built in three steps.
//!
//! 1. **Packing.** `particles` spheres of diameter D are placed uniformly at random (seeded
//!    ChaCha8) in a cubic periodic box at the volume fraction `start_packing_fraction` and
//!    pressed with frictionless Hertz contacts (F = (4/3) E* √R* δ^{3/2}, E* = E / (2(1 − ν²))
//!    of the resin material, ν = E/(2G) − 1), relaxed by FIRE on the Hertz tangent row sums
//!    ([`ParticleSystem::fire_steps`]), in two phases:
//!    (a) the box is compressed affinely by 0.02 in packing fraction while each state unjams
//!    within one round of FIRE steps (its virial pressure P, [`ParticleSystem::pressure`],
//!    falls below ¼ of the target or it relaxes below ½ P_target);
//!    (b) from the first state that does not, the box size is a degree of freedom of FIRE at a
//!    prescribed pressure ([`PressureControl`]: the enthalpy U + P* V is minimised), with P*
//!    falling from about 1e-3 k_n (well above jamming: fast to relax) by halves to ¾ P_target,
//!    each stage starting from the last one's equilibrium, until the state is relaxed with
//!    ½ P_target ≤ P ≤ P_target: a jammed random packing just above the jamming point
//!    (O'Hern et al., Phys. Rev. E 68, 011306, 2003). Pressing at a pressure instead of
//!    bisecting the packing fraction never relaxes a state at a fixed volume close to φ_J of
//!    that packing, where FIRE slows down critically (the 20,000-sphere packing stalled there
//!    at φ = 0.64). The box is orthogonal and stays cubic (isotropic pressure); the summary
//!    reports the whole pressure tensor.
//! 2. **Pores.** With `porosity` φ_p > 0, pore centres are drawn uniformly in the box and every
//!    particle whose centre lies within `pore_radius` R_p of one (minimum image) is deleted,
//!    until the deleted fraction of particles reaches φ_p; the last pore deletes only the
//!    particles nearest its centre that are still missing, so the achieved porosity is
//!    round(φ_p N)/N.
//! 3. **Bonds.** Every remaining pair with centre distance (minimum image) ≤ `bonding_radius`
//!    R_b is bonded (seeds: R_b ≈ 1.5 D, 10–17 bonds per particle).
//!
//! The result is a [`ParticleSet`], with the figures of the packing in a
//! [`ResinNetworkSummary`].

use super::{Box3, ParticleSet};
use crate::material::Material;
use crate::math::vector::{add, norm, sub, Vec3};
use crate::particle::granular::{ContactLaw, Damping, NormalSpring};
use crate::particle::neighbor::{Domain, NeighborList};
use crate::particle::relax::{Fire, PressureControl, RelaxError, RelaxOptions};
use crate::particle::state::{Bonds, Particles};
use crate::particle::system::{BondLaw, Contacts, ParticleSystem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The keys of `[geometry] kind = "resin_network"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinNetworkSpec {
    /// Number of spheres packed (before pores are cut).
    pub particles: usize,
    /// Sphere diameter D (m).
    pub diameter: f64,
    /// The resin, a `[[material]]` name: its E and G set the Hertz contacts of the packing.
    pub material: String,
    /// Target pressure of the jammed packing (Pa): the packing stops at ½ P ≤ P_virial ≤ P.
    pub pressure: f64,
    /// Bonding radius R_b (m): pairs with centre distance ≤ R_b are bonded.
    pub bonding_radius: f64,
    /// Pore radius R_p (m); needed when `porosity` > 0.
    #[serde(default)]
    pub pore_radius: Option<f64>,
    /// Porosity φ_p (−): the fraction of the packed spheres deleted in pores; default 0.
    #[serde(default)]
    pub porosity: f64,
    /// Volume fraction of the random start (−); default 0.3.
    #[serde(default = "default_start_packing_fraction")]
    pub start_packing_fraction: f64,
    /// Seed of the random start and the pore centres.
    #[serde(default)]
    pub seed: u64,
    /// Tilt factors [xy/L_x, xz/L_x, yz/L_y] (−) of a triclinic periodic box (LAMMPS's edge
    /// vectors a = (L, 0, 0), b = (xy, L, 0), c = (xz, yz, L) of a box of edge L), each in
    /// [−½, ½]; default: an orthogonal (cubic) box.
    #[serde(default)]
    pub tilt_factors: Option<[f64; 3]>,
    /// A file (JSON; relative to the case file) holding the jammed packing of these keys: read
    /// back if it exists (the keys of the packing must match, else an error names this key),
    /// else packed and written there. Pores and bonds are made from it as from a fresh packing.
    #[serde(default)]
    pub packing_file: Option<std::path::PathBuf>,
}

fn default_start_packing_fraction() -> f64 {
    0.3
}

/// Fewest spheres of a network: fewer cannot hold a bond shorter than half the box.
pub const MIN_PARTICLES: usize = 50;

/// Relative force residual of each relaxed state, in units of the contact force P_target D².
pub(crate) const RELAX_TOLERANCE: f64 = 1e-3;

/// FIRE steps of a fixed-box state of the compression, and between two refreshes of the
/// FIRE masses of the pressure-controlled relaxation.
pub(crate) const RELAX_ROUND: usize = 500;

/// Pressure of the first pressure-controlled stage over the Hertz constant k_n = (4/3) E*: a
/// Hertz packing at P/k_n ≈ 1e-3 has overlaps δ/D ≈ (P/k_n)^{2/3} ≈ 1 %, well above jamming.
const STAGE_START: f64 = 1e-3;

/// Ratio of the pressures of two consecutive stages.
const STAGE_FACTOR: f64 = 2.0;

/// Lowest FIRE mass of a particle, as a fraction of the mean mass of the touching ones.
const MASS_FLOOR: f64 = 0.5;

/// Relative force residual of the stages before the last, in units of their P D².
const STAGE_TOLERANCE: f64 = 1e-2;

/// Packing-fraction step of the compression before the target pressure is first exceeded.
pub(crate) const COMPRESSION_STEP: f64 = 0.02;

/// A resin-network key that is out of range or a packing that failed: the key below `geometry`
/// and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`geometry.{field}`: {message}")]
pub struct ResinNetworkError {
    pub field: &'static str,
    pub message: String,
}

pub(crate) fn error(field: &'static str, message: String) -> ResinNetworkError {
    ResinNetworkError { field, message }
}

/// The figures of a built network, as `fibermech generate` prints them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResinNetworkSummary {
    /// Spheres in the network (after pores).
    pub particles: usize,
    /// Spheres packed (before pores).
    pub packed_particles: usize,
    /// Σ sphere volume / box volume of the jammed packing (before pores).
    pub packing_fraction: f64,
    /// 2 × touching pairs / particles of the jammed packing (rattlers included).
    pub contacts_per_particle: f64,
    /// The same without the rattlers (particles left with fewer than 4 contacts after
    /// repeatedly removing those with fewer than 4): the mechanically stable backbone.
    pub contacts_per_backbone_particle: f64,
    /// Fraction of the packed spheres that are rattlers.
    pub rattler_fraction: f64,
    /// Virial pressure P = −tr σ/3 of the jammed packing (Pa) and its pressure tensor −σ.
    pub pressure_pa: f64,
    pub pressure_tensor_pa: [Vec3; 3],
    /// Relaxed states of the packing (the fixed-box states of the compression and the pressure
    /// stages) and their FIRE steps in all.
    pub compressions: usize,
    pub relaxation_steps: usize,
    /// Fraction of the packed spheres deleted in pores, and the number of pores.
    pub porosity: f64,
    pub pores: usize,
    /// Bonds and the mean bonds per particle 2 N_b / N.
    pub bonds: usize,
    pub mean_bonds_per_particle: f64,
    /// `bond_histogram[k]`: particles with exactly k bonds.
    pub bond_histogram: Vec<usize>,
    /// Edge lengths of the periodic box (m).
    pub box_length_m: Vec3,
    /// Tilt factors [xy, xz, yz] of a triclinic box (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_tilt_m: Option<Vec3>,
}

impl ResinNetworkSpec {
    /// Key checks that need no building.
    pub fn check(&self) -> Result<(), ResinNetworkError> {
        for (field, value) in [
            ("diameter", self.diameter),
            ("pressure", self.pressure),
            ("bonding_radius", self.bonding_radius),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(error(
                    field,
                    format!("must be a finite number > 0 (SI units), got {value}"),
                ));
            }
        }
        if self.particles < MIN_PARTICLES {
            return Err(error(
                "particles",
                format!(
                    "a network needs at least {MIN_PARTICLES} particles, got {}",
                    self.particles
                ),
            ));
        }
        let phi0 = self.start_packing_fraction;
        if !(phi0.is_finite() && phi0 > 0.0 && phi0 < 0.5) {
            return Err(error(
                "start_packing_fraction",
                format!("must lie in (0, 0.5) (a dilute random start), got {phi0}"),
            ));
        }
        if self.bonding_radius < self.diameter {
            return Err(error(
                "bonding_radius",
                format!(
                    "must be at least the diameter {:e} m (touching spheres are bonded), got {:e} m",
                    self.diameter, self.bonding_radius
                ),
            ));
        }
        if !(self.porosity.is_finite() && (0.0..0.9).contains(&self.porosity)) {
            return Err(error(
                "porosity",
                format!("must lie in [0, 0.9), got {}", self.porosity),
            ));
        }
        if let Some(t) = self.tilt_factors {
            if !t.iter().all(|f| f.is_finite() && f.abs() <= 0.5) {
                return Err(error(
                    "tilt_factors",
                    format!(
                        "each of [xy/L, xz/L, yz/L] must lie in [−0.5, 0.5] (a more tilted box \
                         is the same lattice as a less tilted one), got {t:?}"
                    ),
                ));
            }
        }
        match self.pore_radius {
            Some(r) if !(r.is_finite() && r > 0.0) => {
                return Err(error(
                    "pore_radius",
                    format!("must be a finite number > 0 (m), got {r}"),
                ))
            }
            None if self.porosity > 0.0 => {
                return Err(error(
                    "pore_radius",
                    "missing: a porosity > 0 needs the pore radius (m)".into(),
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// The particles of the network, known before building.
    pub fn size(&self) -> (f64, &'static str) {
        (self.particles as f64, "particles")
    }

    /// Packs, cuts the pores and bonds the network of `resin` (the `material` of the spec).
    pub fn build(
        &self,
        resin: &Material,
    ) -> Result<(ParticleSet, ResinNetworkSummary), ResinNetworkError> {
        self.build_with_reference(resin, self.bonding_radius)
            .map(|(set, summary, _)| (set, summary))
    }

    /// [`ResinNetworkSpec::build`], and the dense reference network of the same packing: no
    /// pores, every pair within `reference_bonding_radius` bonded (the network the bond
    /// constants are calibrated on, `[resin] calibration_bonding_radius`).
    pub fn build_with_reference(
        &self,
        resin: &Material,
        reference_bonding_radius: f64,
    ) -> Result<(ParticleSet, ResinNetworkSummary, ParticleSet), ResinNetworkError> {
        self.check()?;
        let k_n = hertz_constant(resin)?;
        let packing = match &self.packing_file {
            Some(path) => stored_packing(self, path, k_n, resin.density)?,
            None => pack(self, k_n, resin.density)?,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0x9e37_79b9_7f4a_7c15);
        let (positions, pores) = cut_pores(
            &packing.positions,
            &packing.domain,
            self.pore_radius.unwrap_or(0.0),
            self.porosity,
            &mut rng,
        );
        let radius = 0.5 * self.diameter;
        let box_length = packing.domain.length.map(|l| l.expect("periodic"));
        let mut set = ParticleSet {
            radii: vec![radius; positions.len()],
            positions,
            material: self.material.clone(),
            periodic_box: Box3 {
                lo: packing.domain.lo,
                length: box_length,
                tilt: packing.domain.tilt,
            },
            bonds: Vec::new(),
        };
        set.bonds = pairs_within(&set.positions, &packing.domain, self.bonding_radius);
        let reference = ParticleSet {
            radii: vec![radius; packing.positions.len()],
            bonds: pairs_within(
                &packing.positions,
                &packing.domain,
                reference_bonding_radius,
            ),
            positions: packing.positions.clone(),
            ..set.clone()
        };
        for (network, field) in [
            (&set, "bonding_radius"),
            (&reference, "calibration_bonding_radius"),
        ] {
            if let Some(k) = network.bonds.iter().position(|&[a, b]| {
                let r = packing
                    .domain
                    .minimum_image(sub(network.positions[a], network.positions[b]));
                !packing.domain.fits(r)
            }) {
                return Err(error(
                    "particles",
                    format!(
                        "the box ({:.3e} m) is too small for the {field}: bond {k} reaches \
                         0.45 of the box; raise `particles` or lower `{field}`",
                        box_length[0]
                    ),
                ));
            }
        }
        let counts = set.bonds_per_particle();
        let max = counts.iter().copied().max().unwrap_or(0);
        let mut histogram = vec![0usize; max + 1];
        for c in &counts {
            histogram[*c] += 1;
        }
        let n = set.positions.len();
        let summary = ResinNetworkSummary {
            particles: n,
            packed_particles: self.particles,
            packing_fraction: packing.packing_fraction,
            contacts_per_particle: packing.contacts_per_particle,
            contacts_per_backbone_particle: packing.contacts_per_backbone_particle,
            rattler_fraction: packing.rattler_fraction,
            pressure_pa: packing.pressure,
            pressure_tensor_pa: packing.pressure_tensor,
            compressions: packing.compressions,
            relaxation_steps: packing.relaxation_steps,
            porosity: 1.0 - n as f64 / self.particles as f64,
            pores,
            bonds: set.bonds.len(),
            mean_bonds_per_particle: 2.0 * set.bonds.len() as f64 / n as f64,
            bond_histogram: histogram,
            box_length_m: box_length,
            box_tilt_m: packing.domain.tilt,
        };
        Ok((set, summary, reference))
    }
}

/// The frictionless, undamped Hertz contacts of a packing of spheres of diameter `d` with the
/// Hertz constant `k_n` (Pa, [`hertz_constant`]), a neighbour skin of 0.2 d, and
/// `chain_exclusion` (the pairs of one `fiber` id within it never touch).
pub(crate) fn packing_contacts(k_n: f64, d: f64, chain_exclusion: usize) -> Contacts {
    Contacts {
        law: ContactLaw {
            spring: NormalSpring::Hertz,
            normal_stiffness: k_n,
            tangential_stiffness: 0.0,
            normal_damping: 0.0,
            tangential_damping: 0.0,
            friction: 0.0,
            rolling_friction: 0.0,
            cohesion: 0.0,
            damping: Damping::Velocity,
            limit_damping: false,
        },
        list: NeighborList::new(0.2 * d),
        chain_exclusion,
    }
}

/// The Hertz constant k_n = (4/3) E* of frictionless resin–resin contacts,
/// E* = E / (2(1 − ν²)), ν = E/(2G) − 1 of the resin material (Pa); an error (at `material`)
/// when ν is outside (−1, ½).
pub(crate) fn hertz_constant(resin: &Material) -> Result<f64, ResinNetworkError> {
    let nu = resin.youngs_modulus / (2.0 * resin.shear_modulus) - 1.0;
    if !(nu > -1.0 && nu < 0.5) {
        return Err(error(
            "material",
            format!(
                "material `{}`: the Poisson ratio E/(2G) − 1 = {nu:.3} is outside (−1, 0.5): \
                 check its youngs_modulus and shear_modulus",
                resin.name
            ),
        ));
    }
    Ok(4.0 / 3.0 * resin.youngs_modulus / (2.0 * (1.0 - nu * nu)))
}

/// What a packing depends on: the packing keys of the spec, the Hertz constant and the
/// density of the resin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PackingKeys {
    particles: usize,
    diameter: f64,
    pressure: f64,
    start_packing_fraction: f64,
    seed: u64,
    tilt_factors: Option<[f64; 3]>,
    hertz_constant: f64,
    density: f64,
}

/// A packing in a file (`packing_file`): its keys and the packing.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PackingFile {
    keys: PackingKeys,
    packing: Packing,
}

/// The packing of `spec` stored at `path` (`packing_file`), or, if there is no file, [`pack`]
/// written there. A file of other keys, unreadable or malformed, is an error at `packing_file`.
fn stored_packing(
    spec: &ResinNetworkSpec,
    path: &std::path::Path,
    k_n: f64,
    density: f64,
) -> Result<Packing, ResinNetworkError> {
    let keys = PackingKeys {
        particles: spec.particles,
        diameter: spec.diameter,
        pressure: spec.pressure,
        start_packing_fraction: spec.start_packing_fraction,
        seed: spec.seed,
        tilt_factors: spec.tilt_factors,
        hertz_constant: k_n,
        density,
    };
    let at = |m: String| error("packing_file", format!("{}: {m}", path.display()));
    if !path.exists() {
        let file = PackingFile {
            keys,
            packing: pack(spec, k_n, density)?,
        };
        let text = serde_json::to_string(&file).expect("plain numbers encode");
        std::fs::write(path, text).map_err(|e| at(format!("cannot write the packing: {e}")))?;
        return Ok(file.packing);
    }
    let text =
        std::fs::read_to_string(path).map_err(|e| at(format!("cannot read the packing: {e}")))?;
    let file: PackingFile = serde_json::from_str(&text)
        .map_err(|e| at(format!("not a packing written by fibermech: {e}")))?;
    if file.keys != keys {
        return Err(at(format!(
            "holds the packing of other keys ({:?}, this case: {keys:?}): delete the file to \
             pack again, or name another file",
            file.keys
        )));
    }
    let packing = file.packing;
    if packing.positions.len() != spec.particles {
        return Err(at(format!(
            "holds {} positions for {} particles",
            packing.positions.len(),
            spec.particles
        )));
    }
    if !packing
        .domain
        .length
        .iter()
        .all(|l| l.is_some_and(|l| l > 0.0))
    {
        return Err(at(
            "holds no periodic box (every edge length > 0): delete the file to pack again".into(),
        ));
    }
    Ok(packing)
}

/// A jammed packing and its figures.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Packing {
    positions: Vec<Vec3>,
    domain: Domain,
    packing_fraction: f64,
    pressure: f64,
    pressure_tensor: [Vec3; 3],
    contacts_per_particle: f64,
    contacts_per_backbone_particle: f64,
    rattler_fraction: f64,
    compressions: usize,
    relaxation_steps: usize,
}

/// The compression protocol of the module doc: Hertz stiffness `k_n` = (4/3) E* (Pa).
fn pack(spec: &ResinNetworkSpec, k_n: f64, density: f64) -> Result<Packing, ResinNetworkError> {
    let n = spec.particles;
    let d = spec.diameter;
    let sphere_volume = PI * d.powi(3) / 6.0;
    let edge = |phi: f64| (n as f64 * sphere_volume / phi).cbrt();
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut phi = spec.start_packing_fraction;
    let l0 = edge(phi);
    let mut particles = Particles::default();
    let mass = density * sphere_volume;
    let domain = match spec.tilt_factors {
        None => Domain::periodic([0.0; 3], [l0; 3]),
        Some(t) => Domain::triclinic([0.0; 3], [l0; 3], t.map(|f| f * l0))
            .map_err(|e| error("tilt_factors", e))?,
    };
    for _ in 0..n {
        let u: Vec3 = std::array::from_fn(|_| rng.gen::<f64>());
        particles.push(
            domain.from_fractional(u),
            0.5 * d,
            mass,
            0.1 * mass * d * d,
            0,
        );
    }
    let mut sys = ParticleSystem::new(particles, Bonds::default(), BondLaw::Spring);
    sys.domain = domain;
    sys.contacts = Some(packing_contacts(k_n, d, 0));
    let target = spec.pressure;
    let opts = RelaxOptions {
        tolerance: RELAX_TOLERANCE,
        force_scale: target * d * d,
        length_scale: d,
        max_steps: RELAX_ROUND,
    };
    let mut relaxation_steps = 0;
    let mut compressions = 0;
    // 1. Fixed-box states, compressed while each unjams within one round.
    loop {
        compressions += 1;
        let state = classify(&mut sys, &opts, target, &mut relaxation_steps)?;
        match state {
            State::AtTarget => return Ok(finish(sys, compressions, relaxation_steps)),
            State::Jammed => break,
            State::Below => {}
        }
        if phi + COMPRESSION_STEP >= 0.74 {
            let pressure = sys.pressure().expect("periodic box");
            return Err(error(
                "pressure",
                format!(
                    "the packing reached packing fraction {phi:.4} below the target pressure \
                     (P = {pressure:.3e} Pa): the target is too high for the resin's modulus; \
                     lower it"
                ),
            ));
        }
        let next = phi + COMPRESSION_STEP;
        sys.stretch_box([(phi / next).cbrt(); 3]);
        phi = next;
    }
    // 2. The jammed state relaxed with the box at pressures falling to ¾ P_target ± ¼.
    let budget = relaxation_budget(n);
    let stages = pressure_stages(target, k_n);
    let mut fire = Fire::new(n);
    let mut taken = 0;
    for (k, &stage) in stages.iter().enumerate() {
        compressions += 1;
        let last = k + 1 == stages.len();
        let stage_opts = RelaxOptions {
            tolerance: if last {
                RELAX_TOLERANCE
            } else {
                STAGE_TOLERANCE
            },
            force_scale: stage * d * d,
            ..opts
        };
        loop {
            let (mass, box_mass) = hertz_tangent_row_sums(&sys);
            let control = PressureControl {
                pressure: stage,
                tolerance: 1.0 / 3.0,
                box_mass,
            };
            let no_rotation = vec![0.0; n];
            match sys.fire_steps(&mut fire, &stage_opts, &mass, &no_rotation, Some(&control)) {
                Ok(report) => {
                    relaxation_steps += report.steps;
                    taken += report.steps;
                    break;
                }
                Err(RelaxError::NotConverged {
                    steps, residual, ..
                }) => {
                    relaxation_steps += steps;
                    taken += steps;
                    if taken >= budget {
                        sys.compute_forces(false);
                        let pressure = sys.pressure().expect("periodic box");
                        return Err(error(
                            "pressure",
                            format!(
                                "the pressure-controlled packing did not relax within {budget} \
                                 FIRE steps (force residual {residual:.3e} of P D², pressure \
                                 {pressure:.3e} Pa, stage target {stage:.3e} Pa); raise the \
                                 target pressure"
                            ),
                        ));
                    }
                }
                Err(e) => {
                    return Err(error(
                        "pressure",
                        format!(
                            "the pressure-controlled packing failed: {e}; raise the target \
                             pressure"
                        ),
                    ))
                }
            }
        }
    }
    sys.compute_forces(false);
    Ok(finish(sys, compressions, relaxation_steps))
}

/// The target pressures of the pressure-controlled relaxation: ¾ P_target × 2^k for k = K, …,
/// 1, 0, starting at the first above [`STAGE_START`] × k_n (or at ¾ P_target if that is
/// higher). A jammed packing far above jamming relaxes fast (its contact number is well above
/// the isostatic 6, no soft modes), and each lower stage starts near its equilibrium: the
/// decompression is nearly affine.
fn pressure_stages(target: f64, k_n: f64) -> Vec<f64> {
    let last = 0.75 * target;
    let mut stages = vec![last];
    while stages[stages.len() - 1] < STAGE_START * k_n {
        stages.push(stages[stages.len() - 1] * STAGE_FACTOR);
    }
    stages.reverse();
    stages
}

/// FIRE steps the pressure-controlled relaxation may take: FIRE needs a number of steps of
/// the order of 1/ω_min, and the slowest mode of a periodic box of N spheres (its longest
/// sound wave) has ω_min ∝ N^{−1/3}; the budget is 2 × 10⁵ (N/1000)^{1/3}.
fn relaxation_budget(n: usize) -> usize {
    (2e5 * (n as f64 / 1000.0).cbrt()).ceil() as usize
}

/// How a fixed-box state of the compression ended.
enum State {
    /// Relaxed to the force tolerance with ½ P_target ≤ P ≤ P_target.
    AtTarget,
    /// Below the target pressure: relaxed below ½ P_target, or its pressure fell below ¼ of the
    /// target within one round of FIRE (an unjammed state relaxes to P = 0, slowly with the
    /// vanishing Hertz stiffness, and the pressure of a relaxing state falls).
    Below,
    /// Neither: at or above jamming, left to the pressure-controlled relaxation.
    Jammed,
}

/// One round of [`RELAX_ROUND`] FIRE steps at the fixed box (steps counted into `steps`);
/// forces are evaluated at the returned state.
fn classify(
    sys: &mut ParticleSystem,
    opts: &RelaxOptions,
    target: f64,
    steps: &mut usize,
) -> Result<State, ResinNetworkError> {
    sys.compute_forces(false);
    let (mass, _) = hertz_tangent_row_sums(sys);
    let no_rotation = vec![0.0; mass.len()];
    let relaxed = match sys.relax_with_masses(opts, &mass, &no_rotation) {
        Ok(report) => {
            *steps += report.steps;
            true
        }
        Err(RelaxError::NotConverged { steps: s, .. }) => {
            *steps += s;
            false
        }
        Err(e) => {
            return Err(error(
                "pressure",
                format!("the packing did not relax: {e}; raise the target pressure"),
            ))
        }
    };
    sys.compute_forces(false);
    let pressure = sys.pressure().expect("periodic box");
    Ok(if relaxed && (0.5 * target..=target).contains(&pressure) {
        State::AtTarget
    } else if (relaxed && pressure < 0.5 * target) || pressure < 0.25 * target {
        State::Below
    } else {
        State::Jammed
    })
}

/// The figures of the relaxed packing `sys` (forces evaluated).
fn finish(sys: ParticleSystem, compressions: usize, relaxation_steps: usize) -> Packing {
    let pressure = sys.pressure().expect("periodic box");
    let stress = sys.virial_stress().expect("periodic box");
    let (z, z_backbone, rattlers) = contact_numbers(&sys);
    let volume = sys.domain.volume().expect("periodic box");
    let solid: f64 = sys
        .particles
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * PI * r.powi(3))
        .sum();
    Packing {
        packing_fraction: solid / volume,
        positions: sys.particles.position,
        domain: sys.domain,
        pressure,
        pressure_tensor: stress.map(|row| row.map(|s| -s)),
        contacts_per_particle: z,
        contacts_per_backbone_particle: z_backbone,
        rattler_fraction: rattlers,
        compressions,
        relaxation_steps,
    }
}

/// FIRE masses of the packing: per particle the Gershgorin row sum Σ_j 2 k'_ij of the Hertz
/// normal tangent k' = dF/dδ = (3/2) k_n √(R* δ) of its touching pairs at the current overlaps
/// δ (frictionless: no tangential stiffness, no torques), so that every mode has a frequency ≤ 1
/// in fictitious time, but no less than [`MASS_FLOOR`] × the mean over the touching particles
/// (a particle without contacts or with only grazing ones would otherwise be left with a mass
/// far below the stiffness of the contacts it makes before the masses are next refreshed, and
/// FIRE's step would be unstable on it: the restarts that stalled the last attempts). Second, the
/// mass of the box size L under [`PressureControl`]: 2 Σ_c k'_c (r_c / L)², twice the affine
/// stiffness ∂²U/∂L² ≈ Σ_c k'_c (r_c/L)² of the contacts c at centre distance r_c (with no
/// contact, the particle masses summed times (D/L)²: each particle's stiffness acting on the
/// box through one diameter).
pub(crate) fn hertz_tangent_row_sums(sys: &ParticleSystem) -> (Vec<f64>, f64) {
    let p = &sys.particles;
    let c = sys.contacts.as_ref().expect("packing contacts");
    let edge = sys.domain.volume().expect("periodic box").cbrt();
    let mut row = vec![0.0; p.len()];
    let mut box_mass = 0.0;
    for &[i, j] in &c.list.pairs {
        let (i, j) = (i as usize, j as usize);
        let r = norm(sys.domain.minimum_image(sub(p.position[i], p.position[j])));
        let overlap = p.radius[i] + p.radius[j] - r;
        if overlap > 0.0 {
            let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            let tangent = 1.5 * c.law.normal_stiffness * (r_star * overlap).sqrt();
            row[i] += 2.0 * tangent;
            row[j] += 2.0 * tangent;
            box_mass += 2.0 * tangent * (r / edge).powi(2);
        }
    }
    let touching: Vec<f64> = row.iter().copied().filter(|&k| k > 0.0).collect();
    let mean = if touching.is_empty() {
        1.0
    } else {
        touching.iter().sum::<f64>() / touching.len() as f64
    };
    let mass: Vec<f64> = row.iter().map(|&k| k.max(MASS_FLOOR * mean)).collect();
    if box_mass == 0.0 {
        let diameter = 2.0 * p.radius.iter().copied().fold(0.0, f64::max);
        box_mass = mass.iter().sum::<f64>() * (diameter / edge).powi(2);
    }
    (mass, box_mass)
}

/// Contacts per particle of a relaxed packing (pairs with positive overlap), the same over
/// the backbone left after repeatedly removing particles with fewer than d + 1 = 4 contacts,
/// and the fraction so removed (rattlers).
fn contact_numbers(sys: &ParticleSystem) -> (f64, f64, f64) {
    let p = &sys.particles;
    let n = p.len();
    let c = sys.contacts.as_ref().expect("packing contacts");
    let touching: Vec<[usize; 2]> = c
        .list
        .pairs
        .iter()
        .map(|&[i, j]| [i as usize, j as usize])
        .filter(|&[i, j]| {
            norm(sys.domain.minimum_image(sub(p.position[i], p.position[j])))
                < p.radius[i] + p.radius[j]
        })
        .collect();
    let mut count = vec![0usize; n];
    for &[i, j] in &touching {
        count[i] += 1;
        count[j] += 1;
    }
    let z = 2.0 * touching.len() as f64 / n as f64;
    let mut alive = vec![true; n];
    loop {
        let weak: Vec<usize> = (0..n).filter(|&i| alive[i] && count[i] < 4).collect();
        if weak.is_empty() {
            break;
        }
        for &i in &weak {
            alive[i] = false;
        }
        count = vec![0; n];
        for &[i, j] in &touching {
            if alive[i] && alive[j] {
                count[i] += 1;
                count[j] += 1;
            }
        }
    }
    let backbone = alive.iter().filter(|&&a| a).count();
    let z_backbone = if backbone > 0 {
        count.iter().sum::<usize>() as f64 / backbone as f64
    } else {
        0.0
    };
    (z, z_backbone, 1.0 - backbone as f64 / n as f64)
}

/// Deletes the particles in random spherical pores of radius `pore_radius` until the fraction
/// `porosity` of them is gone (the last pore takes the nearest particles still missing);
/// returns the remaining positions (in their order) and the number of pores.
pub(crate) fn cut_pores(
    positions: &[Vec3],
    domain: &Domain,
    pore_radius: f64,
    porosity: f64,
    rng: &mut ChaCha8Rng,
) -> (Vec<Vec3>, usize) {
    let n = positions.len();
    let to_delete = (porosity * n as f64).round() as usize;
    let mut deleted = vec![false; n];
    let mut missing = to_delete;
    let mut pores = 0;
    while missing > 0 {
        let u: Vec3 = std::array::from_fn(|_| rng.gen::<f64>());
        let centre = add(domain.lo, domain.from_fractional(u));
        let mut inside: Vec<(f64, usize)> = (0..n)
            .filter(|&i| !deleted[i])
            .map(|i| (norm(domain.minimum_image(sub(positions[i], centre))), i))
            .filter(|&(r, _)| r <= pore_radius)
            .collect();
        if inside.is_empty() {
            continue;
        }
        inside.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, i) in inside.iter().take(missing) {
            deleted[i] = true;
        }
        missing -= inside.len().min(missing);
        pores += 1;
    }
    let kept = (0..n)
        .filter(|&i| !deleted[i])
        .map(|i| positions[i])
        .collect();
    (kept, pores)
}

/// Every pair (i < j) with minimum-image centre distance ≤ `reach`, sorted.
pub fn pairs_within(positions: &[Vec3], domain: &Domain, reach: f64) -> Vec<[usize; 2]> {
    let mut list = NeighborList::new(reach);
    let points = vec![0.0; positions.len()];
    list.build(positions, &points, domain, |_, _| false);
    list.pairs
        .iter()
        .map(|&[i, j]| [i as usize, j as usize])
        .filter(|&[i, j]| norm(domain.minimum_image(sub(positions[i], positions[j]))) <= reach)
        .collect()
}
