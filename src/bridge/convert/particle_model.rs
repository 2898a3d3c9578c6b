//! Fibers → a particle system: each fiber a chain of spheres joined by beam-equivalent
//! bpm/rotational bonds, k_r = EA/L, k_s = 12EI/L³, k_b = EI/L, k_t = GJ/L (A = πr², I = πr⁴/4,
//! J = πr⁴/2, L the bond length), so that the chain is a cubic Hermite beam, exact at the nodes.
//!
//! Spheres are lumped: each carries the mass of its share of the fiber, ρ A l₀ (half at the
//! ends), whatever its diameter, and the moment of inertia 0.4 m R² of a sphere of radius R.

use super::to_particle::fibers_to_chains;
use crate::bridge::case::{material_named, Material};
use crate::bridge::geometry::{Fiber, FiberSet};
use crate::bridge::output::report::StudyError;
use crate::math::vector::sub;
use crate::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
use crate::particle::granular::{tsuji_alpha, ContactLaw, NormalSpring};
use crate::particle::neighbor::NeighborList;
use crate::particle::rupture::CriticalLoads;
use crate::particle::settings::{ContactDamping, ContactModel, ParticleSettings};
use crate::particle::state::{Bonds, Particles};
use crate::particle::system::{Contacts, ParticleSystem, RuptureOptions};
use std::f64::consts::PI;
use std::ops::Range;

/// A particle model of a fiber set, with each fiber's particle range and sphere spacing.
#[derive(Debug, Clone)]
pub struct ChainModel {
    pub system: ParticleSystem,
    pub fiber_ranges: Vec<Range<usize>>,
    /// Mean sphere spacing l₀ of each fiber (m).
    pub spacing: Vec<f64>,
}

impl ChainModel {
    /// The first and last particle of every fiber, fiber after fiber.
    pub fn end_particles(&self) -> Vec<usize> {
        self.fiber_ranges
            .iter()
            .flat_map(|r| [r.start, r.end - 1])
            .collect()
    }
}

/// Section properties of a fiber of radius r: A = πr², I = πr⁴/4, J = πr⁴/2.
pub fn section(radius: f64) -> (f64, f64, f64) {
    let r2 = radius * radius;
    (PI * r2, PI * r2 * r2 / 4.0, PI * r2 * r2 / 2.0)
}

/// Beam-equivalent stiffnesses of a bond of length `l`.
pub fn beam_stiffness(m: &Material, radius: f64, l: f64) -> RotationalStiffness {
    let (a, i, j) = section(radius);
    RotationalStiffness {
        normal: m.youngs_modulus * a / l,
        shear: 12.0 * m.youngs_modulus * i / l.powi(3),
        twisting: m.shear_modulus * j / l,
        bending: m.youngs_modulus * i / l,
    }
}

/// Damping of a bond of stiffness `k` and length `l` between the particles `pair` at damping
/// ratio ζ (`particle.bond_damping_ratio`): γ_n = 2ζ√(k_r m*), γ_s = 2ζ√(k_s m*),
/// γ_r = 4ζ√(k_b I*)/l, γ_t = 4ζ√(k_t I*), m* and I* the reduced mass and inertia of the pair.
pub fn bond_damping(
    k: &RotationalStiffness,
    particles: &Particles,
    pair: [usize; 2],
    l: f64,
    zeta: f64,
) -> RotationalDamping {
    let (ma, mb) = (particles.mass[pair[0]], particles.mass[pair[1]]);
    let (ia, ib) = (particles.inertia[pair[0]], particles.inertia[pair[1]]);
    let m_eff = ma * mb / (ma + mb);
    let i_eff = ia * ib / (ia + ib);
    RotationalDamping {
        normal: 2.0 * zeta * (k.normal * m_eff).sqrt(),
        sliding: 2.0 * zeta * (k.shear * m_eff).sqrt(),
        rolling: 4.0 * zeta * (k.bending * i_eff).sqrt() / l,
        twisting: 4.0 * zeta * (k.twisting * i_eff).sqrt(),
    }
}

/// Number of bonds a fiber gets: round(L / spacing) ≥ 1, made even when `even` (so a sphere
/// sits at the centre). Default spacing: the centreline's own segment length.
pub fn bond_count(fiber: &Fiber, settings: &ParticleSettings, even: bool) -> usize {
    let length = fiber.length();
    let spacing = settings
        .sphere_spacing
        .unwrap_or(length / fiber.segments() as f64);
    let n = ((length / spacing).round() as usize).max(1);
    if even && n % 2 == 1 {
        n + 1
    } else {
        n
    }
}

/// Builds the particle model of `fibers` of `materials` under the `[particle]` settings.
pub fn build_chain_model(
    materials: &[Material],
    settings: &ParticleSettings,
    fibers: &FiberSet,
    even: bool,
) -> Result<ChainModel, StudyError> {
    settings
        .check()
        .map_err(|e| StudyError::Input(e.to_string()))?;
    let mut particles = Particles::default();
    let mut bonds = Bonds::default();
    let mut ranges = Vec::new();
    let mut spacings = Vec::new();
    let zeta = settings.bond_damping_ratio;
    let rupture = &settings.rupture;
    for (f, fiber) in fibers.fibers.iter().enumerate() {
        let material = material_named(materials, &fiber.material).ok_or_else(|| {
            StudyError::Input(format!(
                "fiber {f}: unknown material `{}`: define it in a [[material]] table",
                fiber.material
            ))
        })?;
        let n = bond_count(fiber, settings, even);
        let length = fiber.length();
        let l0 = length / n as f64;
        let diameter = settings.sphere_diameter.unwrap_or(2.0 * fiber.radius);
        let one = FiberSet {
            fibers: vec![fiber.clone()],
        };
        let chain = fibers_to_chains(&one, Some(l0), Some(diameter));
        let (area, second_moment, polar) = section(fiber.radius);
        let start = particles.len();
        let count = chain.positions.len();
        for (k, x) in chain.positions.iter().enumerate() {
            let share = if k == 0 || k + 1 == count { 0.5 } else { 1.0 };
            let mass = material.density * area * l0 * share;
            let r = chain.radii[k];
            particles.push(*x, r, mass, 0.4 * mass * r * r, f);
            if let Some(c) = material.heat_capacity {
                *particles.heat_capacity.last_mut().unwrap() = c;
            }
        }
        let sigma = material.tensile_strength;
        let critical = if rupture.enabled {
            let need = |v: Option<f64>, derived: Option<f64>, key: &str| {
                v.or(derived).ok_or_else(|| {
                    StudyError::Input(format!(
                        "particle.rupture is enabled but `particle.rupture.{key}` is not set and \
                         material `{}` has no `tensile_strength` to derive it from",
                        material.name
                    ))
                })
            };
            let fr = need(
                rupture.normal_force,
                sigma.map(|s| s * area),
                "normal_force",
            )?;
            CriticalLoads {
                normal_force: fr,
                shear_force: rupture.shear_force.unwrap_or(fr),
                bending_torque: need(
                    rupture.bending_torque,
                    sigma.map(|s| s * second_moment / fiber.radius),
                    "bending_torque",
                )?,
                twisting_torque: need(
                    rupture.twisting_torque,
                    sigma.map(|s| s * polar / fiber.radius),
                    "twisting_torque",
                )?,
                temperature: rupture.temperature.unwrap_or(f64::INFINITY),
            }
        } else {
            CriticalLoads::UNBREAKABLE
        };
        for &[i, j] in &chain.bonds {
            let (i, j) = (i + start, j + start);
            // End b is the evaluation frame; order the pair so that the rest vector x_a − x_b
            // never points along −z (LAMMPS's degenerate bond frame).
            let rest = sub(particles.position[i], particles.position[j]);
            let pair = if rest[2] < 0.0 { [j, i] } else { [i, j] };
            let l = crate::math::vector::norm(rest);
            let k = beam_stiffness(material, fiber.radius, l);
            let damping = bond_damping(&k, &particles, pair, l, zeta);
            bonds.push(pair, &particles.position, k, damping, critical);
        }
        ranges.push(start..particles.len());
        spacings.push(l0);
    }
    let mut system = ParticleSystem::new(particles, bonds, settings.bond_model);
    system.rupture = RuptureOptions {
        enabled: rupture.enabled,
        criterion: rupture.criterion,
        smoothing: rupture.smoothing,
    };
    system.damping = settings.damping;
    let c = &settings.contact;
    if c.model != ContactModel::None {
        let fiber = &fibers.fibers[0];
        let material = material_named(materials, &fiber.material).expect("checked above");
        let radius = 0.5 * settings.sphere_diameter.unwrap_or(2.0 * fiber.radius);
        let e_star = material.youngs_modulus / (2.0 * (1.0 - c.poisson_ratio.powi(2)));
        let (spring, default_kn) = match c.model {
            ContactModel::Hertz => (NormalSpring::Hertz, 4.0 / 3.0 * e_star),
            _ => (NormalSpring::Hooke, 0.2 * e_star * 0.5 * radius),
        };
        let kn = c.normal_stiffness.unwrap_or(default_kn);
        system.contacts = Some(Contacts {
            law: ContactLaw {
                spring,
                normal_stiffness: kn,
                tangential_stiffness: c.tangential_stiffness_ratio * kn,
                normal_damping: match c.damping {
                    ContactDamping::Tsuji => tsuji_alpha(c.restitution.expect("checked")),
                    _ => c.normal_damping,
                },
                tangential_damping: match c.damping {
                    ContactDamping::Silbert => {
                        c.tangential_damping.unwrap_or(0.5 * c.normal_damping)
                    }
                    _ => c.tangential_damping_ratio.unwrap_or(1.0),
                },
                friction: c.friction,
                rolling_friction: c.rolling_friction,
                cohesion: c.cohesion,
                damping: c.damping.model(),
                limit_damping: c
                    .limit_damping
                    .unwrap_or(c.damping == ContactDamping::Silbert),
            },
            list: NeighborList::new(c.skin * 2.0 * radius),
            chain_exclusion: c.excluded_neighbours,
        });
    }
    let stable = system.stable_timestep();
    system.dt = match settings.timestep {
        Some(dt) => {
            if dt > stable {
                eprintln!(
                    "warning: particle.timestep = {dt:e} s exceeds the stable estimate {stable:e} s; \
                     the run may blow up"
                );
            }
            dt
        }
        None => 0.5 * stable,
    };
    Ok(ChainModel {
        system,
        fiber_ranges: ranges,
        spacing: spacings,
    })
}
