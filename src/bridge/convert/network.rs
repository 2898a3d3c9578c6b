//! A resin network ([`ParticleSet`]) → a particle system, and the bond constants that make the
//! dense network the resin of the `[resin]` table (issue 14 item 4).
//!
//! **Bonds.** Every bonded pair gets a bpm/rotational bond (or bpm/spring with
//! `particle.bond_model = "spring"`) with the same normal and shear stiffness k_n, k_s, and the
//! bending and twisting stiffness of a parallel bond of radius a = the smaller sphere radius,
//! k_b = k_n a²/4, k_t = k_s a²/2 (Potyondy & Cundall, Int. J. Rock Mech. Min. Sci. 41, 1329,
//! 2004: k_n, k_s per unit area times I = πa⁴/4 and J = πa⁴/2 over A = πa²). A bond breaks
//! (the project's rupture criterion, `particle.rupture.criterion`) at the normal and shear force
//! F_c and the bending and twisting torques F_c a/4 and F_c a/2 (the same parallel-bond
//! stress σ_c = F/A + M a/I). Every bond conducts heat with the same conductance g (W/K).
//! Bond ends are ordered by index (end b, the evaluation frame, the larger). Masses: each
//! sphere carries the share ρ V_box / N_packed of the dense box (so the dense
//! network has the resin's density ρ), inertia 0.4 m r².
//!
//! **Affine law** (Bathurst & Rothenburg, J. Appl. Mech. 55, 17, 1988; the derivation is in
//! notes/resin.md): with S = (1/V) Σ_bonds l_b² and r = k_s/k_n,
//!
//!   E = S k_n (2 + 3r) / (3 (4 + r)),  G = S k_n (2 + 3r) / 30,  ν = (1 − r) / (4 + r),
//!   κ = S g / 3,
//!
//! so r = (1 − 4ν)/(1 + ν) and k_n = 3E(4 + r) / (S(2 + 3r)), g = 3κ/S. A target ν > 1/4 needs
//! r < 0, which a bond cannot have: it is clamped to r = 0 (ν = 1/4 affinely) with a warning,
//! and the summary reports the shear modulus the network reaches. The first estimate of the
//! critical force sets the longest bond along the load at σ_c: F_c = σ_c k_n l̄ / E. The real
//! network relaxes non-affinely; at fixed r its moduli and conductivity are linear in k_n and g,
//! and its strength in F_c, so one run of each test on the dense network rescales them exactly
//! (`bridge::study::resin_steps::calibrate`).

use super::particle_model::bond_damping;
use crate::bridge::case::{positive, CaseError, Material};
use crate::bridge::geometry::ParticleSet;
use crate::bridge::output::report::StudyError;
use crate::math::vector::{norm, sub};
use crate::particle::bond_rotational::RotationalStiffness;
use crate::particle::neighbor::Domain;
use crate::particle::rupture::CriticalLoads;
use crate::particle::settings::ParticleSettings;
use crate::particle::state::{Bonds, Particles};
use crate::particle::system::{ParticleSystem, RuptureOptions};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `[resin]`: the dense resin the network is calibrated to. Every key is optional; the
/// moduli, conductivity and strength default to those of the network's `[[material]]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinSettings {
    /// E of the dense resin (Pa).
    pub youngs_modulus: Option<f64>,
    /// ν of the dense resin (−); give at most one of `poisson_ratio` and `shear_modulus`.
    pub poisson_ratio: Option<f64>,
    /// G of the dense resin (Pa): ν = E/(2G) − 1.
    pub shear_modulus: Option<f64>,
    /// κ of the dense resin (W/(m·K)).
    pub conductivity: Option<f64>,
    /// σ_c of the dense resin (Pa): the tensile strength of the dense network.
    pub tensile_strength: Option<f64>,
    /// Bonding radius (m) of the dense reference network the bonds are calibrated on (the same
    /// packing, no pores); default `geometry.bonding_radius`.
    pub calibration_bonding_radius: Option<f64>,
    /// Conductance (W/K) of every fiber–resin bond of an infused geometry (`[infusion]`);
    /// default the series rule of `bridge::study::conductivity_infused`.
    pub fiber_bond_conductance: Option<f64>,
    /// Normal stiffness k_n (N/m) of every fiber–resin bond of an infused geometry; its shear
    /// stiffness is k_s = r k_n with the shear ratio r of the resin bonds. Default the resin
    /// bonds' calibrated k_n (`bridge::convert::infused_model`).
    pub fiber_bond_stiffness: Option<f64>,
    /// Critical force F_c (N) of every fiber–resin bond (the torques F_c a/4, F_c a/2 of the
    /// resin bonds' rule). Default the resin bonds' calibrated F_c.
    pub fiber_bond_strength: Option<f64>,
}

impl ResinSettings {
    /// Finite positive values, at most one of `poisson_ratio` and `shear_modulus`, ν in (−1, ½).
    pub fn check(&self, path: &Path) -> Result<(), CaseError> {
        for (key, value) in [
            ("youngs_modulus", self.youngs_modulus),
            ("shear_modulus", self.shear_modulus),
            ("conductivity", self.conductivity),
            ("tensile_strength", self.tensile_strength),
            (
                "calibration_bonding_radius",
                self.calibration_bonding_radius,
            ),
            ("fiber_bond_conductance", self.fiber_bond_conductance),
            ("fiber_bond_stiffness", self.fiber_bond_stiffness),
            ("fiber_bond_strength", self.fiber_bond_strength),
        ] {
            if let Some(v) = value {
                positive(path, &format!("resin.{key}"), v)?;
            }
        }
        if self.poisson_ratio.is_some() && self.shear_modulus.is_some() {
            return Err(CaseError::new(
                path,
                "resin.poisson_ratio",
                "give at most one of poisson_ratio and shear_modulus (ν = E/(2G) − 1)".into(),
            ));
        }
        if let Some(nu) = self.poisson_ratio {
            if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
                return Err(CaseError::new(
                    path,
                    "resin.poisson_ratio",
                    format!("must lie in (−1, 0.5), got {nu}"),
                ));
            }
        }
        Ok(())
    }
}

/// The dense resin's properties: `[resin]`, else the material's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResinTargets {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub conductivity: Option<f64>,
    pub tensile_strength: Option<f64>,
}

impl ResinTargets {
    /// The targets of `settings` over those of `material`; an error names the key when the
    /// Poisson ratio they give is outside (−1, ½).
    pub fn new(settings: &ResinSettings, material: &Material) -> Result<ResinTargets, StudyError> {
        let e = settings.youngs_modulus.unwrap_or(material.youngs_modulus);
        let (nu, key) = match (settings.poisson_ratio, settings.shear_modulus) {
            (Some(nu), _) => (nu, "resin.poisson_ratio"),
            (None, Some(g)) => (e / (2.0 * g) - 1.0, "resin.shear_modulus"),
            (None, None) => (
                e / (2.0 * material.shear_modulus) - 1.0,
                "the material's shear_modulus",
            ),
        };
        if !(nu > -1.0 && nu < 0.5) {
            return Err(StudyError::Input(format!(
                "{key}: the Poisson ratio E/(2G) − 1 = {nu:.3} of the resin is outside (−1, 0.5)"
            )));
        }
        Ok(ResinTargets {
            youngs_modulus: e,
            poisson_ratio: nu,
            conductivity: settings.conductivity.or(material.conductivity),
            tensile_strength: settings.tensile_strength.or(material.tensile_strength),
        })
    }
}

/// The constants every bond of a network gets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BondConstants {
    /// k_n (N/m).
    pub normal_stiffness: f64,
    /// k_s (N/m).
    pub shear_stiffness: f64,
    /// g (W/K).
    pub conductance: f64,
    /// F_c (N); infinite: the bonds do not break.
    pub critical_force: f64,
}

/// S = (1/V) Σ_bonds l_b² (1/m), the bond-length moment of the affine law.
pub fn bond_length_moment(set: &ParticleSet) -> f64 {
    let domain = set.domain();
    let volume = set.periodic_box.length.iter().product::<f64>();
    let sum: f64 = set
        .bonds
        .iter()
        .map(|&[a, b]| {
            let l = norm(domain.minimum_image(sub(set.positions[a], set.positions[b])));
            l * l
        })
        .sum();
    sum / volume
}

/// Mean bond length l̄ (m).
pub fn mean_bond_length(set: &ParticleSet) -> f64 {
    let domain = set.domain();
    let sum: f64 = set
        .bonds
        .iter()
        .map(|&[a, b]| norm(domain.minimum_image(sub(set.positions[a], set.positions[b]))))
        .sum();
    sum / set.bonds.len().max(1) as f64
}

/// r = k_s/k_n = (1 − 4ν)/(1 + ν) for a target ν, clamped at 0 (ν ≥ 1/4); whether it was.
pub fn shear_ratio(poisson_ratio: f64) -> (f64, bool) {
    let r = (1.0 - 4.0 * poisson_ratio) / (1.0 + poisson_ratio);
    if r < 0.0 {
        (0.0, true)
    } else {
        (r, false)
    }
}

/// Affine (E, G, ν) of a network with bond moment S and stiffnesses k_n, k_s (module doc).
pub fn affine_moduli(s: f64, kn: f64, ks: f64) -> (f64, f64, f64) {
    let r = ks / kn;
    let e = s * kn * (2.0 + 3.0 * r) / (3.0 * (4.0 + r));
    let g = s * kn * (2.0 + 3.0 * r) / 30.0;
    (e, g, (1.0 - r) / (4.0 + r))
}

/// The affine bond constants of `set` for the targets, and the shear ratio r used.
pub fn affine_constants(set: &ParticleSet, targets: &ResinTargets) -> BondConstants {
    let s = bond_length_moment(set);
    let (r, _) = shear_ratio(targets.poisson_ratio);
    let kn = 3.0 * targets.youngs_modulus * (4.0 + r) / (s * (2.0 + 3.0 * r));
    BondConstants {
        normal_stiffness: kn,
        shear_stiffness: r * kn,
        conductance: targets.conductivity.map_or(0.0, |k| 3.0 * k / s),
        critical_force: targets.tensile_strength.map_or(f64::INFINITY, |sigma| {
            sigma * kn * mean_bond_length(set) / targets.youngs_modulus
        }),
    }
}

/// Adds the network bond between the particles `ends` with `constants` (module doc): the
/// parallel-bond stiffnesses and critical loads of radius a = the smaller sphere radius, the
/// rest vector in minimum image of `domain`, the damping of `settings.bond_damping_ratio`.
pub fn push_network_bond(
    bonds: &mut Bonds,
    particles: &Particles,
    domain: &Domain,
    [i, j]: [usize; 2],
    constants: &BondConstants,
    settings: &ParticleSettings,
) {
    // End b (the larger index, so the larger LAMMPS tag of the dumps) is the evaluation
    // frame; a periodic network has no order of its particles that keeps every rest vector
    // off −z as the fiber chains do, and a random one never points exactly along it.
    let pair = [i.min(j), i.max(j)];
    let x = &particles.position;
    let rest = domain.minimum_image(sub(x[pair[0]], x[pair[1]]));
    let a = particles.radius[i].min(particles.radius[j]);
    let k = RotationalStiffness {
        normal: constants.normal_stiffness,
        shear: constants.shear_stiffness,
        bending: constants.normal_stiffness * a * a / 4.0,
        twisting: constants.shear_stiffness * a * a / 2.0,
    };
    let damping = bond_damping(&k, particles, pair, norm(rest), settings.bond_damping_ratio);
    let fc = constants.critical_force;
    let critical = CriticalLoads {
        normal_force: fc,
        shear_force: fc,
        bending_torque: fc * a / 4.0,
        twisting_torque: fc * a / 2.0,
        temperature: f64::INFINITY,
    };
    bonds.push_rest(pair, rest, k, damping, critical);
}

/// The particle system of `set`: spheres, bonds with `constants` (module doc), the periodic
/// box, masses from `material.density` over the dense box of `packed` spheres, the bond law,
/// damping ratio, rupture criterion and time step of `settings`. Nothing is held: a static
/// solve holds one sphere of every connected piece (`bridge::study::resin_steps`).
pub fn network_system(
    set: &ParticleSet,
    material: &Material,
    constants: &BondConstants,
    settings: &ParticleSettings,
    packed: usize,
) -> ParticleSystem {
    let domain = set.domain();
    let volume = set.periodic_box.length.iter().product::<f64>();
    let mass = material.density * volume / packed as f64;
    let mut particles = Particles::default();
    for (x, &r) in set.positions.iter().zip(&set.radii) {
        particles.push(*x, r, mass, 0.4 * mass * r * r, 0);
    }
    let mut bonds = Bonds::default();
    let fc = constants.critical_force;
    for &[i, j] in &set.bonds {
        push_network_bond(&mut bonds, &particles, &domain, [i, j], constants, settings);
    }
    bonded_system(particles, bonds, domain, settings, fc.is_finite())
}

/// The particle system of bonded `particles` in `domain` with the `[particle]` settings: the bond
/// model, rupture (`rupture` says whether any bond can break), damping and the time step (default
/// half the stable one).
pub(crate) fn bonded_system(
    particles: Particles,
    bonds: Bonds,
    domain: Domain,
    settings: &ParticleSettings,
    rupture: bool,
) -> ParticleSystem {
    let mut system = ParticleSystem::new(particles, bonds, settings.bond_model);
    system.domain = domain;
    system.rupture = RuptureOptions {
        enabled: rupture,
        criterion: settings.rupture.criterion,
        smoothing: settings.rupture.smoothing,
    };
    system.damping = settings.damping;
    system.dt = settings
        .timestep
        .unwrap_or_else(|| 0.5 * system.stable_timestep());
    system
}

/// Angular frequency ω₁ (rad/s) of the lowest (longest-wave) mode of a periodic network box, an
/// estimate: a longitudinal wave of wavelength L (the longest box edge) in a network of Z ≈ 15
/// bonds per sphere of stiffness k_n and length ≤ l, ω₁ ≈ (2π/L) √(Z k_n l²/(6 m)) ≈ (2π/L) l
/// √(2.5 k_n/m), with the longest bond l and the median k_n and mass m (those of the bulk of the
/// bonds and spheres: the resin of an infused geometry). It sets the viscous damping of the
/// exported decks and of the explicit `resin_tension` (c = 2ζω₁: ζ = 1 is critical for that
/// mode).
pub fn lowest_box_mode(system: &ParticleSystem) -> f64 {
    let length = system.domain.length.map(|l| l.expect("a periodic network"));
    let longest_edge = length.iter().copied().fold(0.0, f64::max);
    let bonds = &system.bonds;
    let longest = bonds.rest_length.iter().copied().fold(0.0, f64::max);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let kn = median(bonds.stiffness.iter().map(|s| s.normal).collect());
    let mass = median(system.particles.mass.clone());
    2.0 * std::f64::consts::PI / longest_edge * longest * (2.5 * kn / mass).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_affine_law_inverts() {
        // E and ν → (k_n, r) → E and ν again; ν = 1/4 is r = 0, G = E/(2(1 + ν)).
        for nu in [-0.2, 0.0, 0.1, 0.25] {
            let (r, clamped) = shear_ratio(nu);
            assert!(!clamped);
            let s = 2.0e5;
            let e = 4e9;
            let kn = 3.0 * e * (4.0 + r) / (s * (2.0 + 3.0 * r));
            let (e2, g2, nu2) = affine_moduli(s, kn, r * kn);
            assert!((e2 / e - 1.0).abs() < 1e-12);
            assert!((nu2 - nu).abs() < 1e-12);
            assert!((g2 - e / (2.0 * (1.0 + nu))).abs() < 1e-12 * e);
        }
        assert_eq!(shear_ratio(0.33), (0.0, true));
    }
}
