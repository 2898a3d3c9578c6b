//! An infused fiber geometry (`[infusion]`, issue 14 item 6) → one periodic particle system: the
//! fibers as bpm sphere chains ([`build_chain_model`]: beam-equivalent bonds, k_r = EA/l), the
//! resin spheres with the network's bonds ([`push_network_bond`], the calibrated constants), and
//! one **fiber–resin bond** per bonded resin sphere (the [`FiberBond`]s of the packing: a resin
//! sphere whose surface gap to its nearest fiber is at most that of a bonded resin pair) to the
//! chain sphere of that fiber nearest the bond's centerline point.
//!
//! **Fiber–resin bonds** are network bonds (bpm/rotational, or bpm/spring with
//! `particle.bond_model = "spring"`) of radius a = the resin sphere radius (the smaller), with
//!
//!   k_n = `resin.fiber_bond_stiffness`, k_s = r k_n, F_c = `resin.fiber_bond_strength`,
//!
//! r = k_s/k_n of the resin bonds, k_b = k_n a²/4, k_t = k_s a²/2, critical torques F_c a/4 and
//! F_c a/2 (the parallel-bond rule of `bridge::convert::network`), breaking on the project's
//! rupture criterion. **Default** (a key absent): the resin bonds' calibrated k_n and F_c — the
//! interface as stiff and as strong as the matrix, i.e. a perfectly bonded interface whose
//! failure is cohesive in the resin (the assumption of the seeds' infused yarns, which bond the
//! resin to the fibers within the same R_b as to itself; no interface property is given there).
//!
//! **Periodicity.** The box of the packing is periodic in x, y, z. With
//! `infusion.through_axis` the fibers run through the faces normal to it: the last chain sphere
//! of each fiber is the image of its first, so it is dropped (its mass added to the first) and
//! its bond joins the first sphere across the face (rest vectors in minimum image): every fiber
//! is an endless rod. The bonds are the only interactions (no contacts), as in a resin network.
//! Masses: fiber spheres ρ_f A l₀ (the chain's), resin spheres ρ_r V_s/φ_p (V_s the sphere
//! volume, φ_p the packing fraction of the pore space: the resin phase has the resin's density).

use super::network::{bonded_system, push_network_bond, BondConstants, ResinSettings};
use super::particle_model::build_chain_model;
use crate::bridge::case::Case;
use crate::bridge::geometry::infusion::{InfusedResin, InfusionSummary};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::StudyError;
use crate::math::vector::{norm, scale, sub};
use crate::particle::state::{Bonds, Particles};
use crate::particle::system::ParticleSystem;
use std::f64::consts::PI;

/// What a bond of an infused model joins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BondKind {
    /// Two spheres of one fiber chain.
    Fiber,
    /// Two resin spheres.
    Resin,
    /// A resin sphere and a fiber sphere.
    Interface,
}

/// The particle system of an infused geometry: the fiber spheres first, then the resin
/// spheres in the order of [`InfusedResin::positions`].
pub struct InfusedModel {
    pub system: ParticleSystem,
    /// Spheres of the fiber chains (the resin spheres follow).
    pub fiber_particles: usize,
    /// What every bond joins, in the order of `system.bonds`.
    pub kind: Vec<BondKind>,
    /// The constants of the fiber–resin bonds.
    pub interface: BondConstants,
}

impl InfusedModel {
    /// Bonds of `kind`.
    pub fn count(&self, kind: BondKind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }
}

/// The fiber–resin bond constants (module doc): `resin.fiber_bond_stiffness` and
/// `resin.fiber_bond_strength` over the resin bonds' `resin` constants, k_s/k_n of the resin
/// bonds. Mechanical only: the conductance is that of `bridge::study::conductivity_infused`.
pub fn interface_constants(resin: &BondConstants, settings: &ResinSettings) -> BondConstants {
    let ratio = resin.shear_stiffness / resin.normal_stiffness;
    let kn = settings
        .fiber_bond_stiffness
        .unwrap_or(resin.normal_stiffness);
    BondConstants {
        normal_stiffness: kn,
        shear_stiffness: ratio * kn,
        conductance: 0.0,
        critical_force: settings.fiber_bond_strength.unwrap_or(resin.critical_force),
    }
}

/// The model of `infused` (the resin of `case`'s `[infusion]` in the pore space of `fibers`)
/// with resin bond constants `resin` (module doc). Rupture is enabled when a bond kind has a
/// finite critical load (the chains' from `particle.rupture`).
pub fn infused_system(
    case: &Case,
    fibers: &FiberSet,
    infused: &InfusedResin,
    summary: &InfusionSummary,
    resin: &BondConstants,
) -> Result<InfusedModel, StudyError> {
    let settings = &case.particle;
    let chain = build_chain_model(&case.material, settings, fibers, false)?;
    let domain = infused.domain();
    let chains = &chain.system;
    // Chain spheres kept (the last of a fiber through the box is its first's image).
    let mut index = vec![usize::MAX; chains.particles.len()];
    let mut particles = Particles::default();
    let mut ranges = Vec::new();
    for range in &chain.fiber_ranges {
        let start = particles.len();
        let mut end = range.end;
        if let Some(axis) = infused.through_axis {
            let (first, last) = (range.start, range.end - 1);
            let gap = norm(domain.minimum_image(sub(
                chains.particles.position[last],
                chains.particles.position[first],
            )));
            if gap > 1e-9 * infused.periodic_box.length[axis] {
                return Err(StudyError::Input(format!(
                    "a fiber chain's last sphere is {gap:e} m from the image of its first: the \
                     fiber does not close through the box (infusion.through_axis)"
                )));
            }
            end = last;
            index[last] = start;
        }
        for (i, slot) in index.iter_mut().enumerate().take(end).skip(range.start) {
            let p = &chains.particles;
            *slot = particles.len();
            particles.push(
                p.position[i],
                p.radius[i],
                p.mass[i],
                p.inertia[i],
                p.fiber[i],
            );
            particles.heat_capacity[*slot] = p.heat_capacity[i];
        }
        if end < range.end {
            let p = &chains.particles;
            particles.mass[start] += p.mass[end];
            particles.inertia[start] += p.inertia[end];
        }
        ranges.push(start..particles.len());
    }
    let fiber_particles = particles.len();
    let material = case
        .material(&infused.material)
        .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", infused.material)))?;
    let r = infused.radius;
    let mass = material.density * 4.0 / 3.0 * PI * r.powi(3) / summary.packing_fraction;
    let resin_id = fibers.fibers.len();
    for &x in &infused.positions {
        particles.push(x, r, mass, 0.4 * mass * r * r, resin_id);
    }
    let mut bonds = Bonds::default();
    let mut kind = Vec::new();
    for k in 0..chains.bonds.len() {
        let [i, j] = chains.bonds.pair[k].map(|i| index[i]);
        let rest = domain.minimum_image(sub(particles.position[i], particles.position[j]));
        // As the chains: the rest vector x_a − x_b never along −z (LAMMPS's degenerate frame).
        let (pair, rest) = if rest[2] < 0.0 {
            ([j, i], scale(rest, -1.0))
        } else {
            ([i, j], rest)
        };
        bonds.push_rest(
            pair,
            rest,
            chains.bonds.stiffness[k],
            chains.bonds.damping[k],
            chains.bonds.critical[k],
        );
        kind.push(BondKind::Fiber);
    }
    let n0 = fiber_particles;
    for &[a, b] in &infused.bonds {
        push_network_bond(
            &mut bonds,
            &particles,
            &domain,
            [n0 + a, n0 + b],
            resin,
            settings,
        );
        kind.push(BondKind::Resin);
    }
    let interface = interface_constants(resin, &case.resin);
    for bond in &infused.fiber_bonds {
        let sphere = ranges[bond.fiber]
            .clone()
            .min_by(|&p, &q| {
                let d =
                    |k: usize| norm(domain.minimum_image(sub(particles.position[k], bond.point)));
                d(p).total_cmp(&d(q)).then(p.cmp(&q))
            })
            .expect("a fiber has spheres");
        push_network_bond(
            &mut bonds,
            &particles,
            &domain,
            [sphere, n0 + bond.resin],
            &interface,
            settings,
        );
        kind.push(BondKind::Interface);
    }
    let system = bonded_system(
        particles,
        bonds,
        domain,
        settings,
        chains.rupture.enabled
            || resin.critical_force.is_finite()
            || interface.critical_force.is_finite(),
    );
    Ok(InfusedModel {
        system,
        fiber_particles,
        kind,
        interface,
    })
}
