//! `[geometry] kind = "resin_network"`: phenolic resin as a random bonded particle network
//! (seed 000: "porosity and crosslinking to resin model"), built in three steps.
//!
//! 1. **Packing.** `particles` spheres of diameter D are placed uniformly at random (seeded
//!    ChaCha8) in a cubic periodic box at the volume fraction `start_packing_fraction`, and the
//!    box is compressed affinely with frictionless Hertz contacts (F = (4/3) E* √R* δ^{3/2},
//!    E* = E / (2(1 − ν²)) of the resin material, ν = E/(2G) − 1), each state relaxed to
//!    mechanical equilibrium by FIRE ([`ParticleSystem::relax`]). The packing fraction is
//!    raised while the virial pressure P ([`ParticleSystem::pressure`]) of the relaxed state is
//!    below the target `pressure`, then bisected between the last state below and the first
//!    above until ½ P_target ≤ P ≤ P_target: a jammed random packing just above the jamming
//!    point (O'Hern et al., Phys. Rev. E 68, 011306, 2003). The box is orthogonal and stays
//!    cubic (isotropic compression); the summary reports the whole pressure tensor.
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
use crate::particle::relax::RelaxOptions;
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
}

fn default_start_packing_fraction() -> f64 {
    0.3
}

/// Fewest spheres of a network: fewer cannot hold a bond shorter than half the box.
pub const MIN_PARTICLES: usize = 50;

/// Relaxed states the packing may try before it gives up.
pub(crate) const MAX_COMPRESSIONS: usize = 80;

/// Relative force residual of each relaxed state, in units of the contact force P_target D².
pub(crate) const RELAX_TOLERANCE: f64 = 1e-3;

/// FIRE steps per relaxed state.
pub(crate) const MAX_RELAX_STEPS: usize = 400_000;

/// FIRE steps between two looks at the pressure of a relaxing state.
const RELAX_ROUND: usize = 500;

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
    /// Relaxed states of the compression and their FIRE steps in all.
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
        let packing = pack(self, hertz_constant(resin)?, resin.density)?;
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

/// A jammed packing and its figures.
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
        max_steps: MAX_RELAX_STEPS,
    };
    let (mut below, mut above): (Option<f64>, Option<f64>) = (None, None);
    let mut relaxation_steps = 0;
    for compressions in 1..=MAX_COMPRESSIONS {
        let relaxed =
            relax_or_unjam(&mut sys, &opts, target, &mut relaxation_steps).map_err(|e| {
                error(
                    "pressure",
                    format!(
                        "the packing did not relax at packing fraction {phi:.4}: {e}; raise the \
                     target pressure"
                    ),
                )
            })?;
        let pressure = sys.pressure().expect("periodic box");
        if !relaxed {
            below = Some(phi);
        } else if pressure > target {
            above = Some(phi);
        } else if pressure >= 0.5 * target {
            let stress = sys.virial_stress().expect("periodic box");
            let (z, z_backbone, rattlers) = contact_numbers(&sys);
            return Ok(Packing {
                positions: sys.particles.position,
                domain: sys.domain,
                packing_fraction: phi,
                pressure,
                pressure_tensor: stress.map(|row| row.map(|s| -s)),
                contacts_per_particle: z,
                contacts_per_backbone_particle: z_backbone,
                rattler_fraction: rattlers,
                compressions,
                relaxation_steps,
            });
        } else {
            below = Some(phi);
        }
        let next = match (below, above) {
            (Some(lo), Some(hi)) => 0.5 * (lo + hi),
            (None, Some(hi)) => hi - COMPRESSION_STEP,
            (_, None) => phi + COMPRESSION_STEP,
        };
        if !(next < 0.74) {
            return Err(error(
                "pressure",
                format!(
                    "the packing reached packing fraction {phi:.4} below the target pressure \
                     (P = {pressure:.3e} Pa): the target is too high for the resin's modulus; \
                     lower it"
                ),
            ));
        }
        sys.stretch_box([(phi / next).cbrt(); 3]);
        phi = next;
    }
    Err(error(
        "pressure",
        format!(
            "the packing did not settle within {MAX_COMPRESSIONS} compressions of ½ to 1 × the \
             target pressure: raise `geometry.pressure`"
        ),
    ))
}

/// Relaxes the packing by FIRE in rounds of [`RELAX_ROUND`] steps; between rounds, a state
/// whose pressure has fallen below ¼ of the target is left unrelaxed: it is below the target
/// (an unjammed state relaxes to P = 0, slowly with the vanishing Hertz stiffness, and the
/// pressure of a relaxing state falls). Returns whether the state was relaxed to the
/// tolerance; counts the steps into `steps`; forces are evaluated at the returned state.
pub(crate) fn relax_or_unjam(
    sys: &mut ParticleSystem,
    opts: &RelaxOptions,
    target: f64,
    steps: &mut usize,
) -> Result<bool, crate::particle::relax::RelaxError> {
    use crate::particle::relax::RelaxError;
    let round = RelaxOptions {
        max_steps: RELAX_ROUND,
        ..*opts
    };
    let mut taken = 0;
    loop {
        sys.compute_forces(false);
        let mass = hertz_tangent_row_sums(sys);
        let no_rotation = vec![0.0; mass.len()];
        match sys.relax_with_masses(&round, &mass, &no_rotation) {
            Ok(report) => {
                *steps += report.steps;
                sys.compute_forces(false);
                return Ok(true);
            }
            Err(RelaxError::NotConverged { steps: s, .. }) if taken + s < opts.max_steps => {
                *steps += s;
                taken += s;
                sys.compute_forces(false);
                let pressure = sys.pressure().expect("periodic box");
                if pressure < 0.25 * target {
                    return Ok(false);
                }
            }
            Err(e) => return Err(e),
        }
    }
}

/// FIRE masses of the packing: per particle the Gershgorin row sum Σ_j 2 k'_ij of the Hertz
/// normal tangent k' = dF/dδ = (3/2) k_n √(R* δ) of its touching pairs at the current overlaps
/// δ (frictionless: no tangential stiffness, no torques), so that every mode has a frequency ≤ 1
/// in fictitious time; a particle without contacts gets the mean of the others.
fn hertz_tangent_row_sums(sys: &ParticleSystem) -> Vec<f64> {
    let p = &sys.particles;
    let c = sys.contacts.as_ref().expect("packing contacts");
    let mut row = vec![0.0; p.len()];
    for &[i, j] in &c.list.pairs {
        let (i, j) = (i as usize, j as usize);
        let r = norm(sys.domain.minimum_image(sub(p.position[i], p.position[j])));
        let overlap = p.radius[i] + p.radius[j] - r;
        if overlap > 0.0 {
            let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            let k = 2.0 * 1.5 * c.law.normal_stiffness * (r_star * overlap).sqrt();
            row[i] += k;
            row[j] += k;
        }
    }
    let touching: Vec<f64> = row.iter().copied().filter(|&k| k > 0.0).collect();
    let mean = if touching.is_empty() {
        1.0
    } else {
        touching.iter().sum::<f64>() / touching.len() as f64
    };
    row.iter()
        .map(|&k| if k > 0.0 { k } else { mean })
        .collect()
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
