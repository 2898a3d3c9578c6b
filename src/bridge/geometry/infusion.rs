//! `[infusion]`: the pore space of a fiber geometry (a yarn, stretch-broken yarn, weave or fiber
//! file) filled with phenolic resin as a bonded particle network (issue 14 item 6; seed 000).
//!
//! 1. **Box.** The fibers' envelope (centerline points ± the fiber radius) padded by `margin`
//!    (default one resin diameter) on every side, periodic in x, y and z for the packing. The
//!    pore volume is V_p = V_box − Σ π r² ℓ (fiber overlaps neglected).
//! 2. **Obstacles.** Every fiber is a frozen chain of spheres of its radius r at the spacing
//!    s ≈ r/2 along its centerline ([`resample`]): its surface lies within the dimple depth
//!    h = r − √(r² − s²/4) ≈ 0.03 r of the fiber's cylinder. Fiber spheres never touch each
//!    other (one `fiber` id, chain exclusion over all of them): only resin–resin and
//!    resin–fiber contacts act.
//! 3. **Packing by radius growth** (the box and the fibers do not move, so the affine
//!    compression of `resin_network` cannot be used): N = round(0.6 V_p / (π D³/6)) resin
//!    spheres are placed uniformly at random (seeded ChaCha8) in the pore space (centres at
//!    least r + R₀ from every fiber centerline) at the resin volume fraction 0.3 of V_p; the
//!    resin radii are then grown (the fraction +0.02 a step, then bisected), each state relaxed
//!    by FIRE with frictionless Hertz contacts (F = (4/3) E* √R* δ^{3/2} for resin–resin and
//!    resin–fiber contacts, E* of the resin), until the virial pressure of the resin,
//!    P = Σ_contacts r·f / (3 V_p), lies in [½, 1] × `pressure` — the protocol of
//!    `resin_network` ([`relax_or_unjam`]) with the radius as the variable. The grown diameter
//!    D_J (summary `resin_diameter_m`) is within a few per cent of `diameter`: 0.6 is the
//!    jammed fraction of a pore space with walls (below the bulk 0.64).
//!    With `through_axis` the box along that axis is the centerlines' extent instead: the
//!    fibers must start on one face and end on the other at the image of their start
//!    ([`check_through`]), so they continue through the periodic faces (an endless composite
//!    along the fibers: the mechanical test `infused_stiffness`).
//! 4. **Pores** (optional, `porosity`, `pore_radius`): as `resin_network` ([`cut_pores`]).
//! 5. **Bonds.** Resin–resin: every pair with centre distance (minimum image) ≤ R_b' =
//!    `bonding_radius` × D_J / D (the bonding radius is given for spheres of `diameter`; the
//!    ratio R_b/D is kept). Fiber–resin: each resin sphere is bonded to its nearest fiber when
//!    its surface gap to the fiber's cylinder is at most that of a bonded resin pair,
//!    d − r − R ≤ R_b' − D_J (d the distance from its centre to the nearest centerline point):
//!    at most one fiber bond per resin sphere.
//!
//! The result is an [`InfusedResin`]: the resin spheres wrapped into the box, the bonds (in
//! minimum image: a study decides which faces stay periodic), the fiber bonds with their
//! centerline points, and the dense bulk reference network of the same spheres
//! (`REFERENCE_PARTICLES` of diameter D_J, bonded within the calibration bonding radius) on
//! which a study calibrates the bond constants ([`crate::bridge::convert::network`]).

use super::resin_network::{
    cut_pores, error, hertz_constant, hertz_tangent_row_sums, packing_contacts, pairs_within,
    ResinNetworkError, ResinNetworkSpec, COMPRESSION_STEP, RELAX_ROUND, RELAX_TOLERANCE,
};
use super::{Box3, FiberSet, ParticleSet};
use crate::bridge::convert::to_particle::resample;
use crate::bridge::study::conductivity::Axis;
use crate::material::Material;
use crate::math::vector::{add, dot, norm, scale, sub, Vec3};
use crate::particle::neighbor::{Domain, NeighborList};
use crate::particle::relax::RelaxOptions;
use crate::particle::state::{Bonds, Constraint, Particles};
use crate::particle::system::{BondLaw, ParticleSystem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The keys of `[infusion]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfusionSpec {
    /// The resin, a `[[material]]` name (E and G set the Hertz contacts of the packing).
    pub material: String,
    /// Nominal resin sphere diameter D (m): sets the number of spheres.
    pub diameter: f64,
    /// Target pressure of the jammed resin (Pa): the growth stops at ½ P ≤ P_virial ≤ P.
    pub pressure: f64,
    /// Bonding radius R_b (m) for spheres of `diameter` (applied as R_b D_J / D).
    pub bonding_radius: f64,
    /// Resin layer between the fibers' envelope and the box faces (m); default `diameter`.
    #[serde(default)]
    pub margin: Option<f64>,
    /// Pore radius R_p (m); needed when `porosity` > 0.
    #[serde(default)]
    pub pore_radius: Option<f64>,
    /// Fraction of the resin spheres deleted in pores (−); default 0.
    #[serde(default)]
    pub porosity: f64,
    /// Seed of the random placement and of the pore centres.
    #[serde(default)]
    pub seed: u64,
    /// The axis the fibers run through (`"x"`, `"y"`, `"z"`): the box along it is the extent of
    /// the fibers' centerlines (no radius, no margin), every fiber starting on one face and
    /// ending on the other at the image of its start, so the fibers continue through the
    /// periodic faces (an endless composite along the fibers, for the mechanical tests).
    /// Default none: the box pads the fibers' ends too.
    #[serde(default)]
    pub through_axis: Option<Axis>,
}

/// Jammed fraction of the pore space that sets the number of resin spheres.
pub const PACKING_ESTIMATE: f64 = 0.6;

/// Resin volume fraction of the pore space at the random start.
const START_FRACTION: f64 = 0.3;

/// Spheres of the dense bulk reference network the bond constants are calibrated on.
pub const REFERENCE_PARTICLES: usize = 300;

/// Obstacle sphere spacing along a fiber, in fiber radii.
const OBSTACLE_SPACING: f64 = 0.5;

/// Obstacle overlap (in resin radii) beyond which a resin sphere counts as squeezed into a
/// gap between fibers narrower than its diameter, and is removed.
pub const SQUEEZE: f64 = 0.05;

/// Width of a bisection interval of the packing fraction below which its lower end is dropped.
const BISECTION_FLOOR: f64 = 1e-5;

/// Random placements tried per resin sphere before the pore space counts as too small.
const MAX_ATTEMPTS: usize = 1000;

/// A resin sphere bonded to a fiber: the nearest point of the fiber's centerline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiberBond {
    pub resin: usize,
    pub fiber: usize,
    /// The nearest centerline point (m), in the image nearest the resin sphere.
    pub point: Vec3,
    /// Surface gap d − r − R (m; negative: the resin sphere presses into the fiber).
    pub gap: f64,
}

/// The resin of an infused fiber geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfusedResin {
    /// Resin sphere centres (m), wrapped into the box.
    pub positions: Vec<Vec3>,
    /// Resin sphere radius D_J / 2 (m).
    pub radius: f64,
    /// The resin's `[[material]]`.
    pub material: String,
    /// The box of the packing (periodic in x, y, z while packing).
    pub periodic_box: Box3,
    /// Resin–resin bonds (i < j), in minimum image.
    pub bonds: Vec<[usize; 2]>,
    /// Fiber–resin bonds, at most one per resin sphere.
    pub fiber_bonds: Vec<FiberBond>,
    /// The bonding radius applied, R_b D_J / D (m).
    pub bonding_radius: f64,
    /// The dense bulk reference network (same diameter, no pores, no fibers).
    pub reference: ParticleSet,
    /// The axis the fibers run through the periodic box along (`through_axis`), if any.
    pub through_axis: Option<usize>,
}

impl InfusedResin {
    /// The periodic domain of the box.
    pub fn domain(&self) -> Domain {
        Domain::periodic(self.periodic_box.lo, self.periodic_box.length)
    }

    /// Whether the bond vector from `a` to `b` (both in the box) crosses the box faces normal
    /// to `axis` in its minimum image.
    pub fn crosses(&self, a: Vec3, b: Vec3, axis: usize) -> bool {
        (a[axis] - b[axis]).abs() > 0.5 * self.periodic_box.length[axis]
    }
}

/// The figures of an infusion, as `fibermech generate` prints them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InfusionSummary {
    /// Resin spheres (after pores), and packed (before pores).
    pub particles: usize,
    pub packed_particles: usize,
    /// Resin spheres removed while growing: squeezed into a fiber by more than [`SQUEEZE`] R
    /// (a gap between fibers narrower than their diameter).
    pub squeezed_particles: usize,
    /// The grown diameter D_J (m) and the bonding radius applied (m).
    pub resin_diameter_m: f64,
    pub bonding_radius_m: f64,
    /// Σ resin sphere volume / pore volume of the jammed packing (before pores).
    pub packing_fraction: f64,
    /// Σ π r² ℓ of the fibers / box volume.
    pub fiber_volume_fraction: f64,
    /// Σ resin sphere volume / box volume (after pores).
    pub resin_volume_fraction: f64,
    /// Virial pressure of the resin, Σ r·f / (3 V_pore) (Pa).
    pub pressure_pa: f64,
    pub compressions: usize,
    pub relaxation_steps: usize,
    pub porosity: f64,
    pub pores: usize,
    /// Resin–resin bonds and 2 N_b / N.
    pub bonds: usize,
    pub mean_bonds_per_particle: f64,
    /// Fiber–resin bonds.
    pub fiber_resin_bonds: usize,
    /// Deepest penetration of a resin sphere into a fiber's cylinder, r + R − d (m; ≤ 0: none).
    pub max_fiber_penetration_m: f64,
    /// The largest Hertz overlap of a resin–fiber-sphere contact (m) and the obstacle chains'
    /// dimple depth (m): the penetration bound.
    pub max_obstacle_overlap_m: f64,
    pub obstacle_dimple_m: f64,
    /// Frozen spheres of the fiber obstacles.
    pub obstacle_spheres: usize,
    pub box_length_m: Vec3,
    /// ⟨N⟩ of the dense bulk reference network.
    pub reference_bonds_per_particle: f64,
}

/// The nearest point of the segment a–b to `x` and its distance:
/// t = clamp((x − a)·(b − a)/|b − a|², 0, 1), p = a + t (b − a).
fn nearest_on_segment(a: Vec3, b: Vec3, x: Vec3) -> (Vec3, f64) {
    let ab = sub(b, a);
    let t = (dot(sub(x, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    let p = add(a, scale(ab, t));
    (p, norm(sub(x, p)))
}

/// The nearest fiber to `x` in the periodic `domain`: (fiber, centerline point in the image
/// nearest `x`, distance). Each segment is taken in the image of its first point nearest `x`
/// (segments are far shorter than half the box).
fn nearest_fiber(fibers: &FiberSet, domain: &Domain, x: Vec3) -> (usize, Vec3, f64) {
    let mut best = (0, x, f64::INFINITY);
    for (f, fiber) in fibers.fibers.iter().enumerate() {
        for w in fiber.points.windows(2) {
            let shift = sub(sub(x, w[0]), domain.minimum_image(sub(x, w[0])));
            let (p, d) = nearest_on_segment(add(w[0], shift), add(w[1], shift), x);
            // The distance to the fiber's surface decides the nearest fiber.
            if d - fiber.radius < best.2 - fibers.fibers[best.0].radius {
                best = (f, p, d);
            }
        }
    }
    best
}

/// The packing system: `particles` (the first `obstacles` frozen, the resin after them) in the
/// periodic `domain`, frictionless Hertz contacts of constant `k_n` (no fiber–fiber pairs).
fn packing_system(
    particles: Particles,
    obstacles: usize,
    k_n: f64,
    diameter: f64,
    domain: Domain,
) -> ParticleSystem {
    let mut sys = ParticleSystem::new(particles, Bonds::default(), BondLaw::Spring);
    sys.domain = domain;
    let frozen: Vec<usize> = (0..obstacles).collect();
    sys.constrain(&frozen, Constraint::frozen());
    sys.contacts = Some(packing_contacts(k_n, diameter, obstacles));
    sys
}

/// The resin spheres (indices) that overlap a fiber obstacle by more than [`SQUEEZE`] × their
/// radius: pressed into a gap between fibers narrower than their diameter, where they stay
/// caged while growing and would carry the pressure alone.
fn squeezed_resin(sys: &ParticleSystem, obstacles: usize) -> Vec<usize> {
    let p = &sys.particles;
    let c = sys.contacts.as_ref().expect("packing contacts");
    let mut out: Vec<usize> = c
        .list
        .pairs
        .iter()
        .map(|&[i, j]| (i as usize, j as usize))
        .filter(|&(i, j)| (i < obstacles) != (j < obstacles))
        .filter(|&(i, j)| {
            let overlap = p.radius[i] + p.radius[j]
                - norm(sys.domain.minimum_image(sub(p.position[i], p.position[j])));
            overlap > SQUEEZE * p.radius[i.max(j)]
        })
        .map(|(i, j)| i.max(j))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The packing system without the resin spheres `removed` (sorted), at their current state.
fn without(
    sys: ParticleSystem,
    removed: &[usize],
    obstacles: usize,
    k_n: f64,
    diameter: f64,
) -> ParticleSystem {
    let p = &sys.particles;
    let mut particles = Particles::default();
    for i in (0..p.len()).filter(|i| removed.binary_search(i).is_err()) {
        let fiber = if i < obstacles {
            0
        } else {
            1 + particles.len() - obstacles
        };
        particles.push(p.position[i], p.radius[i], p.mass[i], p.inertia[i], fiber);
    }
    packing_system(particles, obstacles, k_n, diameter, sys.domain)
}

impl InfusionSpec {
    /// The `resin_network` spec of the same resin keys with `particles` spheres (for the
    /// shared key checks and the bulk reference).
    fn network(&self, particles: usize, diameter: f64, bonding_radius: f64) -> ResinNetworkSpec {
        ResinNetworkSpec {
            particles,
            diameter,
            material: self.material.clone(),
            pressure: self.pressure,
            bonding_radius,
            pore_radius: self.pore_radius,
            porosity: self.porosity,
            start_packing_fraction: START_FRACTION,
            seed: self.seed,
            tilt_factors: None,
            packing_file: None,
        }
    }

    /// Key checks that need no building (the error's field is below `infusion`).
    pub fn check(&self) -> Result<(), ResinNetworkError> {
        self.network(REFERENCE_PARTICLES, self.diameter, self.bonding_radius)
            .check()?;
        if let Some(m) = self.margin {
            if !(m.is_finite() && m >= 0.0) {
                return Err(error(
                    "margin",
                    format!("must be a finite length ≥ 0 (m), got {m}"),
                ));
            }
        }
        Ok(())
    }

    /// The box (lo, edge lengths) around the fibers' envelope (along `through_axis` the
    /// centerlines' extent), and the fiber volume Σ π r² ℓ.
    fn fiber_box(&self, fibers: &FiberSet) -> (Vec3, Vec3, f64) {
        let margin = self.margin.unwrap_or(self.diameter);
        let through = self.through_axis.map(Axis::index);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for f in &fibers.fibers {
            for p in &f.points {
                for k in 0..3 {
                    let pad = if Some(k) == through {
                        0.0
                    } else {
                        f.radius + margin
                    };
                    lo[k] = lo[k].min(p[k] - pad);
                    hi[k] = hi[k].max(p[k] + pad);
                }
            }
        }
        let volume = fibers
            .fibers
            .iter()
            .map(|f| PI * f.radius * f.radius * f.length())
            .sum();
        (lo, std::array::from_fn(|k| hi[k] - lo[k]), volume)
    }

    /// Resin spheres the packing places in the pore space of `fibers`.
    pub fn particles(&self, fibers: &FiberSet) -> usize {
        let (_, length, fiber_volume) = self.fiber_box(fibers);
        let pore = length.iter().product::<f64>() - fiber_volume;
        (PACKING_ESTIMATE * pore.max(0.0) / (PI * self.diameter.powi(3) / 6.0)).round() as usize
    }

    /// Packs, cuts the pores and bonds the resin in the pore space of `fibers` (module doc);
    /// the reference network is bonded within `reference_bonding_radius` (default R_b').
    pub fn build(
        &self,
        fibers: &FiberSet,
        resin: &Material,
        reference_bonding_radius: Option<f64>,
    ) -> Result<(InfusedResin, InfusionSummary), ResinNetworkError> {
        self.check()?;
        let k_n = hertz_constant(resin)?;
        if fibers.fibers.is_empty() {
            return Err(error(
                "material",
                "the geometry has no fibers to infuse".into(),
            ));
        }
        let (lo, length, fiber_volume) = self.fiber_box(fibers);
        if let Some(axis) = self.through_axis {
            check_through(fibers, axis.index(), lo, length)?;
        }
        let box_volume: f64 = length.iter().product();
        let pore_volume = box_volume - fiber_volume;
        let n = self.particles(fibers);
        if n < 1 {
            return Err(error(
                "diameter",
                format!(
                    "no resin sphere of {:e} m fits the pore space ({pore_volume:.3e} m³); \
                     lower the diameter",
                    self.diameter
                ),
            ));
        }
        let domain = Domain::periodic(lo, length);
        let radius_at = |phi: f64| (phi * pore_volume / (n as f64 * 4.0 / 3.0 * PI)).cbrt();

        // Frozen fiber obstacles, then the resin (each its own fiber id: resin pairs never
        // excluded; the chain exclusion over all obstacles removes every fiber–fiber pair).
        let mut particles = Particles::default();
        let mut dimple: f64 = 0.0;
        for fiber in &fibers.fibers {
            let points = resample(fiber, OBSTACLE_SPACING * fiber.radius);
            let s = fiber.length() / (points.len() - 1) as f64;
            let r = fiber.radius;
            dimple = dimple.max(r - (r * r - 0.25 * s * s).max(0.0).sqrt());
            for p in points {
                particles.push(p, r, 1.0, 1.0, 0);
            }
        }
        let obstacles = particles.len();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut phi = START_FRACTION;
        let r0 = radius_at(phi);
        let mass = resin.density * 4.0 / 3.0 * PI * r0.powi(3);
        let mut placed = 0;
        let mut attempts = 0;
        while placed < n {
            attempts += 1;
            if attempts > MAX_ATTEMPTS * n {
                return Err(error(
                    "diameter",
                    format!(
                        "only {placed} of {n} resin spheres found room in the pore space in \
                         {attempts} random tries; lower the diameter or raise margin"
                    ),
                ));
            }
            let x: Vec3 = std::array::from_fn(|k| lo[k] + rng.gen::<f64>() * length[k]);
            let (f, _, d) = nearest_fiber(fibers, &domain, x);
            if d >= fibers.fibers[f].radius + r0 {
                particles.push(x, r0, mass, 0.4 * mass * r0 * r0, 1 + placed);
                placed += 1;
            }
        }
        let mut sys = packing_system(particles, obstacles, k_n, self.diameter, domain);
        let d = self.diameter;
        let opts = RelaxOptions {
            tolerance: RELAX_TOLERANCE,
            force_scale: self.pressure * d * d,
            length_scale: d,
            max_steps: MAX_RELAX_STEPS,
        };
        // relax_or_unjam and ParticleSystem::pressure divide the virial by the box volume.
        let to_resin = box_volume / pore_volume;
        let target_box = self.pressure / to_resin;
        let (mut below, mut above): (Option<f64>, Option<f64>) = (None, None);
        let mut relaxation_steps = 0;
        let mut squeezed = 0;
        let mut accepted = None;
        for compressions in 1..=MAX_COMPRESSIONS {
            let relaxed = relax_or_unjam(&mut sys, &opts, target_box, &mut relaxation_steps)
                .map_err(|e| {
                    error(
                        "pressure",
                        format!(
                            "the resin did not relax at packing fraction {phi:.4}: {e}; raise \
                             the target pressure"
                        ),
                    )
                })?;
            let trapped = squeezed_resin(&sys, obstacles);
            if !trapped.is_empty() {
                // Relax the rest again at the same radius.
                squeezed += trapped.len();
                sys = without(sys, &trapped, obstacles, k_n, d);
                continue;
            }
            let pressure = sys.pressure().expect("periodic box") * to_resin;
            if !relaxed {
                below = Some(phi);
            } else if pressure > self.pressure {
                above = Some(phi);
            } else if pressure >= 0.5 * self.pressure {
                accepted = Some((compressions, pressure));
                break;
            } else {
                below = Some(phi);
            }
            if let (Some(lo), Some(hi)) = (below, above) {
                // A state left unrelaxed on the way up may have counted as below although it
                // jams when relaxed from above: step down again.
                if hi - lo < BISECTION_FLOOR {
                    below = None;
                }
            }
            let next = match (below, above) {
                (Some(lo), Some(hi)) => 0.5 * (lo + hi),
                (None, Some(hi)) => hi - COMPRESSION_STEP,
                (_, None) => phi + COMPRESSION_STEP,
            };
            if next.is_nan() || next >= 0.74 {
                return Err(error(
                    "pressure",
                    format!(
                        "the resin reached packing fraction {phi:.4} of the pore space below \
                         the target pressure (P = {pressure:.3e} Pa): the target is too high \
                         for the resin's modulus; lower it"
                    ),
                ));
            }
            let r = radius_at(next);
            for i in obstacles..sys.particles.len() {
                sys.particles.radius[i] = r;
            }
            // The cutoffs grew: rebuild the contact list at the next force evaluation.
            if let Some(c) = sys.contacts.as_mut() {
                c.list = NeighborList::new(c.list.skin);
            }
            phi = next;
        }
        let Some((compressions, pressure)) = accepted else {
            return Err(error(
                "pressure",
                format!(
                    "the resin did not settle within {MAX_COMPRESSIONS} growth steps of ½ to 1 × \
                     the target pressure: raise `infusion.pressure`"
                ),
            ));
        };
        let n = sys.particles.len() - obstacles;
        let radius = radius_at(phi);
        let p = &sys.particles;
        let max_obstacle_overlap = sys
            .contacts
            .as_ref()
            .expect("packing contacts")
            .list
            .pairs
            .iter()
            .map(|&[i, j]| (i as usize, j as usize))
            .filter(|&(i, j)| (i < obstacles) != (j < obstacles))
            .map(|(i, j)| {
                p.radius[i] + p.radius[j]
                    - norm(domain.minimum_image(sub(p.position[i], p.position[j])))
            })
            .fold(0.0, f64::max);
        let wrapped: Vec<Vec3> = sys.particles.position[obstacles..]
            .iter()
            .map(|x| std::array::from_fn(|k| lo[k] + (x[k] - lo[k]).rem_euclid(length[k])))
            .collect();
        let (positions, pores) = cut_pores(
            &wrapped,
            &domain,
            self.pore_radius.unwrap_or(0.0),
            self.porosity,
            &mut ChaCha8Rng::seed_from_u64(self.seed ^ 0x9e37_79b9_7f4a_7c15),
        );
        let diameter = 2.0 * radius;
        let bonding_radius = self.bonding_radius * diameter / self.diameter;
        let bonds = pairs_within(&positions, &domain, bonding_radius);
        let nearest: Vec<(usize, Vec3, f64)> = positions
            .par_iter()
            .map(|&x| nearest_fiber(fibers, &domain, x))
            .collect();
        let max_fiber_penetration = nearest
            .iter()
            .map(|&(f, _, dist)| fibers.fibers[f].radius + radius - dist)
            .fold(f64::NEG_INFINITY, f64::max);
        let fiber_bonds: Vec<FiberBond> = nearest
            .iter()
            .enumerate()
            .filter_map(|(i, &(fiber, point, dist))| {
                let gap = dist - fibers.fibers[fiber].radius - radius;
                (gap <= bonding_radius - diameter).then_some(FiberBond {
                    resin: i,
                    fiber,
                    point,
                    gap,
                })
            })
            .collect();
        let reference_bonding_radius = reference_bonding_radius.unwrap_or(bonding_radius);
        let (reference, reference_summary) = ResinNetworkSpec {
            pore_radius: None,
            porosity: 0.0,
            ..self.network(REFERENCE_PARTICLES, diameter, reference_bonding_radius)
        }
        .build(resin)
        .map_err(|e| {
            error(
                e.field,
                format!("the bulk reference network of the resin: {}", e.message),
            )
        })?;
        let sphere = 4.0 / 3.0 * PI * radius.powi(3);
        let count = positions.len();
        let summary = InfusionSummary {
            particles: count,
            packed_particles: n,
            squeezed_particles: squeezed,
            resin_diameter_m: diameter,
            bonding_radius_m: bonding_radius,
            packing_fraction: n as f64 * sphere / pore_volume,
            fiber_volume_fraction: fiber_volume / box_volume,
            resin_volume_fraction: count as f64 * sphere / box_volume,
            pressure_pa: pressure,
            compressions,
            relaxation_steps,
            porosity: 1.0 - count as f64 / n as f64,
            pores,
            bonds: bonds.len(),
            mean_bonds_per_particle: 2.0 * bonds.len() as f64 / count.max(1) as f64,
            fiber_resin_bonds: fiber_bonds.len(),
            max_fiber_penetration_m: max_fiber_penetration,
            max_obstacle_overlap_m: max_obstacle_overlap,
            obstacle_dimple_m: dimple,
            obstacle_spheres: obstacles,
            box_length_m: length,
            reference_bonds_per_particle: reference_summary.mean_bonds_per_particle,
        };
        let infused = InfusedResin {
            positions,
            radius,
            material: self.material.clone(),
            periodic_box: Box3 {
                lo,
                length,
                tilt: None,
            },
            bonds,
            fiber_bonds,
            bonding_radius,
            reference,
            through_axis: self.through_axis.map(Axis::index),
        };
        Ok((infused, summary))
    }
}

/// Largest mismatch between a fiber's end and the image of its start through the box, in
/// fiber radii, for the fiber to continue through the faces normal to `through_axis`.
const THROUGH_TOLERANCE: f64 = 1e-6;

/// Every fiber starts on one face of the box normal to `axis` and ends on the other at the
/// image of its start (module doc, `through_axis`); else an error naming `through_axis`.
fn check_through(
    fibers: &FiberSet,
    axis: usize,
    lo: Vec3,
    length: Vec3,
) -> Result<(), ResinNetworkError> {
    let name = ["x", "y", "z"][axis];
    for (f, fiber) in fibers.fibers.iter().enumerate() {
        let (first, last) = (fiber.points[0], fiber.points[fiber.points.len() - 1]);
        let (start, end) = if first[axis] <= last[axis] {
            (first, last)
        } else {
            (last, first)
        };
        let mut image = start;
        image[axis] += length[axis];
        let miss = norm(sub(end, image)).max((start[axis] - lo[axis]).abs());
        if miss > THROUGH_TOLERANCE * fiber.radius {
            return Err(error(
                "through_axis",
                format!(
                    "fiber {f} does not run through the box along {name}: its ends must lie on \
                      the two faces normal to {name}, one the other's image (they miss by \
                      {miss:.3e} m); remove through_axis or use fibers that span the geometry \
                      along {name}"
                ),
            ));
        }
    }
    Ok(())
}

/// Relaxed states the radius growth may try before it gives up.
const MAX_COMPRESSIONS: usize = 80;

/// FIRE steps per relaxed state.
const MAX_RELAX_STEPS: usize = 400_000;

/// Relaxes the packing by FIRE in rounds of [`RELAX_ROUND`](super::resin_network::RELAX_ROUND) steps; between rounds, a state
/// whose pressure has fallen below ¼ of the target is left unrelaxed: it is below the target
/// (an unjammed state relaxes to P = 0, slowly with the vanishing Hertz stiffness, and the
/// pressure of a relaxing state falls). Returns whether the state was relaxed to the
/// tolerance; counts the steps into `steps`; forces are evaluated at the returned state.
fn relax_or_unjam(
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
        let (mass, _) = hertz_tangent_row_sums(sys);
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
