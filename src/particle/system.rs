//! A particle system — particles, bonds, contacts, constraints — and its force evaluation.
//!
//! Forces are computed in parallel per bond and per contact pair into buffers, then gathered per
//! particle in a fixed order (CSR incidence lists), so the result does not depend on the
//! number of threads.

use super::bond::{BondAxis, BondEnd, BondLoads};
use super::bond_rotational::{rotational_damping, rotational_elastic};
use super::bond_spring::spring_elastic;
use super::cpu::avx2_twin;
use super::granular::{contact, static_contact, ContactLaw, ContactLoads, Sphere};
use super::integrator::{drift_particle, half_kick_particle};
use super::neighbor::{moved, Domain, NeighborList};
use super::periodic::bond_ends;
use super::rupture::{
    break_mode, break_value, breaks, smoothing_factor, RuptureCriterion, RuptureMode,
};
use super::state::{Bonds, Constraint, Kinematics, Particles, NO_CONSTRAINT};
use super::wall::Wall;
use crate::math::vector::*;
use rayon::prelude::*;

/// Items per task of the parallel loops (below it, loops run serially): each task runs a plain
/// loop over its chunk, so the per-item cost of entering a closure is paid per chunk.
pub const MIN_CHUNK: usize = 512;
use serde::{Deserialize, Serialize};

/// Which bond law the bonds follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BondLaw {
    /// LAMMPS bpm/rotational: stretch, shear, bend and twist.
    #[default]
    Rotational,
    /// LAMMPS bpm/spring: a central harmonic spring (uses `stiffness.normal` only).
    Spring,
}

/// Rupture options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RuptureOptions {
    /// Bonds break when their break value reaches 1.
    pub enabled: bool,
    pub criterion: RuptureCriterion,
    /// Scale every bond load by w = 1 − B⁴ (LAMMPS `smooth yes`).
    pub smoothing: bool,
}

/// Contacts between non-bonded particles.
#[derive(Debug, Clone)]
pub struct Contacts {
    pub law: ContactLaw,
    pub list: NeighborList,
    /// Particles of one fiber with |i − j| ≤ `chain_exclusion` never touch by contact (1-2,
    /// 1-3, 1-4 … chain neighbours).
    pub chain_exclusion: usize,
}

/// The last converged state of a quasi-static run (positions and orientations). While it is set,
/// contact histories are not advanced by velocities: each evaluation slides the committed
/// history by the contact points' relative displacement since this state
/// ([`static_contact`]), and [`ParticleSystem::commit_friction`] keeps the result when a load
/// step has converged — friction in a static solve, independent of the relaxation's path.
#[derive(Debug, Clone)]
pub struct FrictionReference {
    pub position: Vec<Vec3>,
    pub orientation: Vec<Quat>,
}

impl FrictionReference {
    /// Particle i's displacement and rotation vector since the reference, as the `v` and `omega`
    /// of a sphere (over a unit pseudo-time step).
    #[inline]
    fn increment(&self, kin: &Kinematics, i: usize) -> Sphere {
        let rotation = qmul(kin.orientation[i], qconj(self.orientation[i]));
        Sphere {
            v: sub(kin.position[i], self.position[i]),
            omega: to_rotation_vector(rotation),
            radius: kin.radius[i],
            mass: kin.mass[i],
        }
    }

    /// The quasi-static loads of pair (i, j) and the history to commit.
    #[inline]
    fn pair(
        &self,
        law: &ContactLaw,
        kin: &Kinematics,
        domain: &Domain,
        [i, j]: [u32; 2],
        committed: Vec3,
    ) -> (Option<ContactLoads>, Vec3) {
        let (i, j) = (i as usize, j as usize);
        let del = domain.minimum_image(sub(kin.position[i], kin.position[j]));
        let (si, sj) = (self.increment(kin, i), self.increment(kin, j));
        static_contact(law, &si, &sj, del, committed)
    }
}

avx2_twin! {
/// Loads of the bonds `first..first + loads.len()` into `loads`, their elastic energy and the
/// mode of those that broke into `status` (one task of the parallel bond loop). Returns whether
/// one of them broke.
fn bond_chunk(
    sys: &ParticleSystem,
    first: usize,
    loads: &mut [BondLoads],
    status: &mut [(f64, Option<RuptureMode>)],
    regular: bool,
) -> bool {
    let kin = sys.particles.kinematics();
    let mut any = false;
    for (o, (l, st)) in loads.iter_mut().zip(status).enumerate() {
        let k = first + o;
        let (a, b) = bond_ends(&kin, &sys.domain, sys.bonds.pair[k]);
        let (loads, energy, broke) = sys.bond_loads_at(k, &a, &b, regular);
        any |= broke.is_some();
        *l = loads;
        *st = (energy, broke);
    }
    any
}
}

avx2_twin! {
/// Loads of the contact pairs `pairs` into `outs`, advancing their shear histories `shears`
/// (one task of the parallel contact loop): quasi-static against `reference` if it is set,
/// else dynamic over `dt` ([`contact`]).
#[allow(clippy::too_many_arguments)]
fn contact_chunk(
    law: &ContactLaw,
    kin: &Kinematics,
    domain: &Domain,
    reference: Option<&FrictionReference>,
    outs: &mut [ContactLoads],
    shears: &mut [Vec3],
    pairs: &[[u32; 2]],
    dt: f64,
    regular: bool,
) {
    let items = outs.iter_mut().zip(shears).zip(pairs);
    if let Some(r) = reference {
        for ((out, shear), pair) in items {
            *out = r.pair(law, kin, domain, *pair, *shear).0.unwrap_or_default();
        }
        return;
    }
    for ((out, shear), &[i, j]) in items {
        let (i, j) = (i as usize, j as usize);
        let del = domain.minimum_image(sub(kin.position[i], kin.position[j]));
        let (si, sj) = (kin.sphere(i), kin.sphere(j));
        *out = contact(law, &si, &sj, del, shear, dt, regular).unwrap_or_default();
    }
}
}

/// What the per-particle gather of a force evaluation reads: the per-bond and per-contact loads
/// with their CSR incidence, external forces (dense, if any), walls, viscous damping, and for
/// the fused second half kick ½Δt and the particles' inertia and constraints.
struct Gather<'a> {
    bond_loads: &'a [BondLoads],
    bond_offsets: &'a [usize],
    bond_incidence: &'a [u32],
    contacts: Option<(&'a [usize], &'a [u32], &'a [ContactLoads])>,
    external: Option<&'a [Vec3]>,
    walls: &'a [Wall],
    damping: f64,
    after: AfterGather,
    dt: f64,
    constraints: &'a [Constraint],
    mass: &'a [f64],
    inertia: &'a [f64],
    constraint: &'a [u32],
    radius: &'a [f64],
    /// The contact list's build positions and squared move limit, if it has a list.
    built_at: Option<(&'a [Vec3], f64)>,
    domain: &'a Domain,
}

/// What the gather does with a particle after summing its loads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum AfterGather {
    /// Nothing (a force evaluation only).
    Nothing,
    /// The second half kick of the step.
    SecondKick,
    /// The second half kick, then the next step's first half kick and drift
    /// ([`half_kick_particle`], [`drift_particle`]): two steps' particle passes in one.
    SecondKickAndNextDrift,
}

avx2_twin! {
/// Force and torque of particles `first..first + f.len()` summed in a fixed order (bonds,
/// contacts, walls, damping), then what `g.after` says: the second half kick v += ½Δt F/m,
/// ω += ½Δt T/I (constrained components prescribed), and the next step's first half kick and
/// drift. Returns whether one of them drifted beyond the neighbour list's skin ([`moved`];
/// false without a drift or a list).
#[allow(clippy::too_many_arguments)]
fn gather_chunk(
    g: &Gather,
    first: usize,
    f: &mut [Vec3],
    t: &mut [Vec3],
    vel: &mut [Vec3],
    omega: &mut [Vec3],
    x: &mut [Vec3],
    q: &mut [Quat],
) -> bool {
    let h = 0.5 * g.dt;
    let mut stale = false;
    let particles = f.iter_mut().zip(t).zip(vel.iter_mut().zip(omega)).zip(x.iter_mut().zip(q));
    for (o, (((f, t), (vel, omega)), (x, q))) in particles.enumerate() {
        let i = first + o;
        let mut fi = g.external.map_or([0.0; 3], |e| e[i]);
        let mut ti = [0.0; 3];
        let b_off = g.bond_offsets;
        for &s in &g.bond_incidence[b_off[i]..b_off[i + 1]] {
            let l = &g.bond_loads[(s / 2) as usize];
            if s % 2 == 0 {
                add_to(&mut fi, l.force_a);
                add_to(&mut ti, l.torque_a);
            } else {
                add_to(&mut fi, l.force_b);
                add_to(&mut ti, l.torque_b);
            }
        }
        if let Some((off, inc, loads)) = g.contacts {
            for &s in &inc[off[i]..off[i + 1]] {
                let l = &loads[(s / 2) as usize];
                if s % 2 == 0 {
                    add_to(&mut fi, l.force_i);
                    add_to(&mut ti, l.torque_i);
                } else {
                    add_to(&mut fi, neg(l.force_i));
                    add_to(&mut ti, l.torque_j);
                }
            }
        }
        let (mass, inertia) = (g.mass[i], g.inertia[i]);
        for wall in g.walls {
            add_to(&mut fi, wall.force(*x, *vel, g.radius[i], mass, true));
        }
        if g.damping > 0.0 {
            add_to(&mut fi, scale(*vel, -g.damping * mass));
            add_to(&mut ti, scale(*omega, -g.damping * inertia));
        }
        *f = fi;
        *t = ti;
        if g.after == AfterGather::Nothing {
            continue;
        }
        let constraint = (g.constraint[i] != NO_CONSTRAINT)
            .then(|| &g.constraints[g.constraint[i] as usize]);
        half_kick_particle(vel, omega, fi, ti, h, mass, inertia, constraint);
        if g.after == AfterGather::SecondKickAndNextDrift {
            half_kick_particle(vel, omega, fi, ti, h, mass, inertia, constraint);
            drift_particle(x, q, *vel, *omega, g.dt);
            if let Some((x0, limit)) = g.built_at {
                stale |= moved(*x, x0[i], g.domain, limit);
            }
        }
    }
    stale
}
}

/// A bond that broke: when, which pair, which load dominated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BrokenBond {
    pub step: u64,
    pub pair: [usize; 2],
    pub mode: RuptureMode,
}

/// Everything the integrator and the relaxation advance.
#[derive(Debug, Clone)]
pub struct ParticleSystem {
    pub particles: Particles,
    pub bonds: Bonds,
    pub bond_law: BondLaw,
    pub rupture: RuptureOptions,
    pub contacts: Option<Contacts>,
    /// Rigid plane walls (platens) pushing on every sphere ([`Wall`]).
    pub walls: Vec<Wall>,
    pub domain: Domain,
    pub constraints: Vec<Constraint>,
    /// External forces (particle, F in N), constant until changed.
    pub external_forces: Vec<(usize, Vec3)>,
    /// Viscous damping c (1/s): F −= c m v, T −= c I ω.
    pub damping: f64,
    /// Time step Δt (s).
    pub dt: f64,
    pub step: u64,
    pub broken_log: Vec<BrokenBond>,
    /// Σ bond elastic energy at the last force evaluation (J).
    pub bond_energy: f64,
    /// Quasi-static friction: the last converged state (see [`FrictionReference`]).
    pub friction_reference: Option<FrictionReference>,
    bond_offsets: Vec<usize>,
    bond_incidence: Vec<u32>,
    bond_loads: Vec<BondLoads>,
    bond_status: Vec<(f64, Option<RuptureMode>)>,
    contact_loads: Vec<ContactLoads>,
    external: Vec<Vec3>,
}

impl ParticleSystem {
    pub fn new(particles: Particles, bonds: Bonds, bond_law: BondLaw) -> ParticleSystem {
        let mut sys = ParticleSystem {
            particles,
            bonds,
            bond_law,
            rupture: RuptureOptions::default(),
            contacts: None,
            walls: Vec::new(),
            domain: Domain::default(),
            constraints: Vec::new(),
            external_forces: Vec::new(),
            damping: 0.0,
            dt: 0.0,
            step: 0,
            broken_log: Vec::new(),
            bond_energy: 0.0,
            friction_reference: None,
            bond_offsets: Vec::new(),
            bond_incidence: Vec::new(),
            bond_loads: Vec::new(),
            bond_status: Vec::new(),
            contact_loads: Vec::new(),
            external: Vec::new(),
        };
        sys.index_bonds();
        sys
    }

    /// Rebuilds the per-particle bond incidence (after bonds were added).
    pub fn index_bonds(&mut self) {
        let n = self.particles.len();
        let mut offsets = vec![0usize; n + 1];
        for p in &self.bonds.pair {
            offsets[p[0] + 1] += 1;
            offsets[p[1] + 1] += 1;
        }
        for k in 0..n {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut incidence = vec![0u32; 2 * self.bonds.len()];
        for (k, p) in self.bonds.pair.iter().enumerate() {
            for side in 0..2 {
                incidence[fill[p[side]]] = (2 * k + side) as u32;
                fill[p[side]] += 1;
            }
        }
        self.bond_offsets = offsets;
        self.bond_incidence = incidence;
    }

    /// Adds a constraint and puts `particles` under it.
    pub fn constrain(&mut self, particles: &[usize], c: Constraint) {
        let id = self.constraints.len() as u32;
        self.constraints.push(c);
        for &i in particles {
            self.particles.constraint[i] = id;
        }
    }

    /// Loads of bond k with ends in the given states: elastic + damping, smoothed; in a
    /// regular step a bond whose break value reaches 1 breaks (zero loads and its mode).
    /// Returns (loads, elastic energy, the mode if it broke).
    #[inline(always)]
    pub fn bond_loads_at(
        &self,
        k: usize,
        a: &BondEnd,
        b: &BondEnd,
        regular: bool,
    ) -> (BondLoads, f64, Option<RuptureMode>) {
        if self.bonds.broken[k] {
            return (BondLoads::default(), 0.0, None);
        }
        let law = self.bond_law;
        let rupture = self.rupture;
        let axis = BondAxis::between(a, b);
        let (elastic, measures) = self.bond_elastic(k, a, b, &axis);
        let mut damping = self.bonds.damping[k];
        if law == BondLaw::Spring {
            // bpm/spring has only the normal damping term.
            damping.sliding = 0.0;
            damping.rolling = 0.0;
            damping.twisting = 0.0;
        }
        let mut loads = elastic.plus(rotational_damping(a, b, &axis, &damping));
        if rupture.enabled || rupture.smoothing {
            let critical = &self.bonds.critical[k];
            let hotter = || {
                let [ia, ib] = self.bonds.pair[k];
                self.particles.temperature[ia].max(self.particles.temperature[ib])
            };
            // The additive criterion has no temperature term.
            let t = match rupture.criterion {
                RuptureCriterion::Max => hotter(),
                RuptureCriterion::Additive => 0.0,
            };
            let bv = break_value(&measures, critical, rupture.criterion, t);
            if rupture.enabled && regular && breaks(bv, rupture.criterion) {
                return (
                    BondLoads::default(),
                    0.0,
                    Some(break_mode(&measures, critical, hotter())),
                );
            }
            if rupture.smoothing {
                loads = loads.scaled(smoothing_factor(bv));
            }
        }
        (loads, measures.energy, None)
    }

    /// Elastic loads and measures of bond k with ends `a`, `b` under the system's bond law.
    #[inline]
    fn bond_elastic(
        &self,
        k: usize,
        a: &BondEnd,
        b: &BondEnd,
        axis: &BondAxis,
    ) -> (BondLoads, super::bond::BondMeasures) {
        let rest = self.bonds.rest_vector[k];
        let stiffness = &self.bonds.stiffness[k];
        match self.bond_law {
            BondLaw::Rotational => rotational_elastic(a, b, axis, rest, stiffness),
            BondLaw::Spring => spring_elastic(a, b, rest, stiffness.normal),
        }
    }

    /// Break value B of bond k at the current positions (elastic loads, the system's rupture
    /// criterion, [`break_value`]); 0 for a broken bond. The bond breaks in a regular step
    /// when B exceeds 1 (`max`) or reaches it (`additive`).
    pub fn bond_break_value(&self, k: usize) -> f64 {
        if self.bonds.broken[k] {
            return 0.0;
        }
        let (a, b) = self.bond_ends(k);
        let (_, measures) = self.bond_elastic(k, &a, &b, &BondAxis::between(&a, &b));
        let [ia, ib] = self.bonds.pair[k];
        let t = self.particles.temperature[ia].max(self.particles.temperature[ib]);
        break_value(
            &measures,
            &self.bonds.critical[k],
            self.rupture.criterion,
            t,
        )
    }

    /// Axial force of bond k (N, tension positive): the bond's force on its second particle
    /// along the unit vector towards the first, f_b · (x_a − x_b)/|x_a − x_b|, with damping and
    /// smoothing as in the force evaluation; 0 for a broken bond. For output: the bond does not
    /// break here.
    pub fn bond_tension(&self, k: usize) -> f64 {
        let (a, b) = self.bond_ends(k);
        let (loads, _, _) = self.bond_loads_at(k, &a, &b, false);
        let towards_a = unit_or_zero(sub(a.x, b.x));
        dot(loads.force_b, towards_a)
    }

    /// The kinematic state of particle i as a bond end.
    #[inline]
    pub fn end(&self, i: usize) -> BondEnd {
        self.particles.kinematics().end(i)
    }

    /// The two ends of bond k, the second at the periodic image nearest the first
    /// ([`bond_ends`]).
    #[inline]
    pub fn bond_ends(&self, k: usize) -> (BondEnd, BondEnd) {
        bond_ends(
            &self.particles.kinematics(),
            &self.domain,
            self.bonds.pair[k],
        )
    }

    /// The force of bond k on its first particle at the last force evaluation (N); zero for a
    /// broken bond or before the first evaluation.
    pub fn bond_force_on_first(&self, k: usize) -> Vec3 {
        self.bond_loads.get(k).map_or([0.0; 3], |l| l.force_a)
    }

    /// The force of each contact pair of the neighbour list on its first particle at the last
    /// force evaluation (N), in pair order.
    pub fn contact_forces(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.contact_loads.iter().map(|l| l.force_i)
    }

    /// The loads of every bond into `loads`, the energy and break of each into `status`
    /// (parallel over chunks of bonds). Returns whether a bond broke.
    fn bond_pass(
        &self,
        loads: &mut Vec<BondLoads>,
        status: &mut Vec<(f64, Option<RuptureMode>)>,
        regular: bool,
    ) -> bool {
        let nb = self.bonds.len();
        loads.resize(nb, BondLoads::default());
        status.resize(nb, (0.0, None));
        loads
            .par_chunks_mut(MIN_CHUNK)
            .zip(status.par_chunks_mut(MIN_CHUNK))
            .enumerate()
            .map(|(chunk, (loads, status))| {
                bond_chunk(self, chunk * MIN_CHUNK, loads, status, regular)
            })
            .reduce(|| false, |a, b| a || b)
    }

    /// Sums the bond energy in bond order and, if `broke`, marks (and logs) the bonds that
    /// broke.
    fn record_bond_status(&mut self, status: &[(f64, Option<RuptureMode>)], broke: bool) {
        self.bond_energy = 0.0;
        for &(energy, _) in status {
            self.bond_energy += energy;
        }
        if !broke {
            return;
        }
        for (k, &(_, broke)) in status.iter().enumerate() {
            if let Some(mode) = broke {
                self.bonds.broken[k] = true;
                self.broken_log.push(BrokenBond {
                    step: self.step,
                    pair: self.bonds.pair[k],
                    mode,
                });
            }
        }
    }

    /// Rebuilds the contact candidates of `c` at the current positions, without the pairs of
    /// one fiber within `chain_exclusion` and the pairs of intact bonds.
    fn rebuild_contacts(&self, c: &mut Contacts) {
        let p = &self.particles;
        let bonds = &self.bonds;
        let offsets = &self.bond_offsets;
        let incidence = &self.bond_incidence;
        let chain = c.chain_exclusion;
        let excluded = |i: usize, j: usize| {
            if p.fiber[i] == p.fiber[j] && j - i <= chain {
                return true;
            }
            incidence[offsets[i]..offsets[i + 1]].iter().any(|&s| {
                let k = (s / 2) as usize;
                !bonds.broken[k] && bonds.pair[k].contains(&j)
            })
        };
        c.list.build(&p.position, &p.radius, &self.domain, excluded);
    }

    /// The loads of every contact pair of `c` into `out`, advancing the shear histories
    /// (parallel over chunks of pairs).
    fn contact_pass(&self, c: &mut Contacts, out: &mut Vec<ContactLoads>, regular: bool) {
        let (law, dt, domain) = (c.law, self.dt, self.domain);
        let reference = self.friction_reference.as_ref();
        let p = &self.particles;
        let pairs = &c.list.pairs;
        out.resize(pairs.len(), ContactLoads::default());
        out.par_chunks_mut(MIN_CHUNK)
            .zip(c.list.shear.par_chunks_mut(MIN_CHUNK))
            .zip(pairs.par_chunks(MIN_CHUNK))
            .for_each(|((outs, shears), pairs)| {
                let kin = p.kinematics();
                contact_chunk(
                    &law, &kin, &domain, reference, outs, shears, pairs, dt, regular,
                )
            });
    }

    /// Evaluates all forces and torques into `particles.force/torque`. In a regular step
    /// (`regular = true`) bonds may break and contact histories advance; at setup they do not.
    pub fn compute_forces(&mut self, regular: bool) {
        self.compute_forces_kick(regular, AfterGather::Nothing, None);
    }

    /// `compute_forces`, and what `after` says for each particle right after its loads are
    /// gathered (the second velocity-Verlet half kick, and the next step's first half kick and
    /// drift) — one pass over the particles instead of two. `stale`: whether the contact list
    /// must be rebuilt, if the caller knows (else it is checked here). Returns whether the list
    /// is stale after the next step's drift (`None` without contacts; only meaningful for
    /// [`AfterGather::SecondKickAndNextDrift`]).
    pub(crate) fn compute_forces_kick(
        &mut self,
        regular: bool,
        after: AfterGather,
        stale: Option<bool>,
    ) -> Option<bool> {
        let n = self.particles.len();
        // Bonds into a per-bond buffer, contacts into a per-pair buffer, both in parallel and
        // at the same time — unless the neighbour list is rebuilt: that needs this step's
        // broken bonds, so then bonds, rebuild and contacts run one after the other.
        let mut loads = std::mem::take(&mut self.bond_loads);
        let mut status = std::mem::take(&mut self.bond_status);
        let mut contacts = self.contacts.take();
        let mut contact_loads = std::mem::take(&mut self.contact_loads);
        let stale = contacts.as_ref().is_some_and(|c| {
            stale.unwrap_or_else(|| c.list.needs_rebuild(&self.particles.position, &self.domain))
        });
        // Below a chunk of work on either side, a join only costs a wake-up of the pool.
        let small = self.bonds.len() < MIN_CHUNK
            || contacts
                .as_ref()
                .is_none_or(|c| c.list.pairs.len() < MIN_CHUNK);
        if stale || small {
            let broke = self.bond_pass(&mut loads, &mut status, regular);
            self.record_bond_status(&status, broke);
            if let Some(c) = contacts.as_mut() {
                if stale {
                    self.rebuild_contacts(c);
                }
                self.contact_pass(c, &mut contact_loads, regular);
            }
        } else {
            let (broke, ()) = rayon::join(
                || self.bond_pass(&mut loads, &mut status, regular),
                || {
                    if let Some(c) = contacts.as_mut() {
                        self.contact_pass(c, &mut contact_loads, regular);
                    }
                },
            );
            self.record_bond_status(&status, broke);
        }
        self.bond_loads = loads;
        self.bond_status = status;
        self.contacts = contacts;
        self.contact_loads = contact_loads;

        // External loads, as a dense array for the gather (none: no array).
        self.external.clear();
        if !self.external_forces.is_empty() {
            self.external.resize(n, [0.0; 3]);
            for &(i, f) in &self.external_forces {
                add_to(&mut self.external[i], f);
            }
        }

        // Gather per particle, in a fixed order.
        let p = &mut self.particles;
        let gather = Gather {
            bond_loads: &self.bond_loads,
            bond_offsets: &self.bond_offsets,
            bond_incidence: &self.bond_incidence,
            contacts: self.contacts.as_ref().map(|c| {
                (
                    &c.list.offsets[..],
                    &c.list.incidence[..],
                    &self.contact_loads[..],
                )
            }),
            external: (!self.external.is_empty()).then_some(&self.external[..]),
            walls: &self.walls,
            damping: self.damping,
            after,
            dt: self.dt,
            constraints: &self.constraints,
            mass: &p.mass,
            inertia: &p.inertia,
            constraint: &p.constraint,
            radius: &p.radius,
            built_at: self.contacts.as_ref().and_then(|c| c.list.built_at(n)),
            domain: &self.domain,
        };
        let stale = p
            .force
            .par_chunks_mut(MIN_CHUNK)
            .zip(p.torque.par_chunks_mut(MIN_CHUNK))
            .zip(
                p.velocity
                    .par_chunks_mut(MIN_CHUNK)
                    .zip(p.angular_velocity.par_chunks_mut(MIN_CHUNK)),
            )
            .zip(
                p.position
                    .par_chunks_mut(MIN_CHUNK)
                    .zip(p.orientation.par_chunks_mut(MIN_CHUNK)),
            )
            .enumerate()
            .map(|(chunk, (((f, t), (vel, omega)), (x, q)))| {
                gather_chunk(&gather, chunk * MIN_CHUNK, f, t, vel, omega, x, q)
            })
            .reduce(|| false, |a, b| a || b);
        self.contacts
            .as_ref()
            .map(|_| stale || gather.built_at.is_none())
    }

    /// Starts quasi-static friction from the current state ([`FrictionReference`]).
    pub fn hold_friction_reference(&mut self) {
        self.friction_reference = Some(FrictionReference {
            position: self.particles.position.clone(),
            orientation: self.particles.orientation.clone(),
        });
    }

    /// After a converged load step: every contact keeps the history it has in the current
    /// state (stuck or slipped), and the current state becomes the reference.
    pub fn commit_friction(&mut self) {
        let (Some(reference), Some(c)) = (self.friction_reference.as_ref(), self.contacts.as_mut())
        else {
            return;
        };
        let kin = self.particles.kinematics();
        let (law, domain) = (c.law, self.domain);
        c.list
            .shear
            .par_iter_mut()
            .zip(c.list.pairs.par_iter())
            .with_min_len(MIN_CHUNK)
            .for_each(|(shear, pair)| {
                *shear = reference.pair(&law, &kin, &domain, *pair, *shear).1;
            });
        self.hold_friction_reference();
    }

    /// The constraint of particle i, if any.
    pub fn constraint_of(&self, i: usize) -> Option<&Constraint> {
        let c = self.particles.constraint[i];
        (c != NO_CONSTRAINT).then(|| &self.constraints[c as usize])
    }

    /// Per wall: the elastic normal force the spheres exert on it (N, Σ F_n, no dashpot) and the
    /// number of spheres touching it, at the current positions.
    pub fn wall_reactions(&self) -> Vec<(f64, usize)> {
        let p = &self.particles;
        self.walls
            .iter()
            .map(|wall| {
                (0..p.len())
                    .filter_map(|i| {
                        let f = wall.force(p.position[i], [0.0; 3], p.radius[i], p.mass[i], false);
                        let magnitude = dot(f, wall.normal);
                        (magnitude > 0.0).then_some(magnitude)
                    })
                    .fold((0.0, 0), |(sum, n), f| (sum + f, n + 1))
            })
            .collect()
    }

    /// Number of contacts with positive overlap at the last evaluation.
    pub fn active_contacts(&self) -> usize {
        self.contact_loads
            .iter()
            .filter(|l| *l != &ContactLoads::default())
            .count()
    }

    /// The contacts with positive overlap at the last evaluation: the pair and its normal force
    /// F·n̂ (N, positive in compression; n̂ from j to i).
    pub fn touching_contacts(&self) -> Vec<([usize; 2], f64)> {
        let Some(c) = self.contacts.as_ref() else {
            return Vec::new();
        };
        let x = &self.particles.position;
        c.list
            .pairs
            .iter()
            .zip(&self.contact_loads)
            .filter(|(_, l)| **l != ContactLoads::default())
            .map(|(&[i, j], l)| {
                let (i, j) = (i as usize, j as usize);
                let n = unit(self.domain.minimum_image(sub(x[i], x[j])));
                ([i, j], dot(l.force_i, n))
            })
            .collect()
    }

    /// Bytes held by the system's arrays (their capacity).
    pub fn memory_bytes(&self) -> usize {
        fn bytes<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let p = &self.particles;
        let b = &self.bonds;
        let mut total = bytes(&p.position)
            + bytes(&p.velocity)
            + bytes(&p.angular_velocity)
            + bytes(&p.orientation)
            + bytes(&p.radius)
            + bytes(&p.mass)
            + bytes(&p.inertia)
            + bytes(&p.temperature)
            + bytes(&p.heat_capacity)
            + bytes(&p.fiber)
            + bytes(&p.group)
            + bytes(&p.constraint)
            + bytes(&p.force)
            + bytes(&p.torque)
            + bytes(&b.pair)
            + bytes(&b.rest_length)
            + bytes(&b.rest_vector)
            + bytes(&b.stiffness)
            + bytes(&b.damping)
            + bytes(&b.critical)
            + bytes(&b.broken)
            + bytes(&self.bond_offsets)
            + bytes(&self.bond_incidence)
            + bytes(&self.bond_loads)
            + bytes(&self.bond_status)
            + bytes(&self.contact_loads)
            + bytes(&self.external);
        if let Some(c) = &self.contacts {
            total += c.list.memory_bytes();
        }
        total
    }

    /// Kinetic energy ½ Σ (m v² + I ω²) (J).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .into_par_iter()
            .with_min_len(MIN_CHUNK)
            .map(|i| {
                0.5 * (p.mass[i] * dot(p.velocity[i], p.velocity[i])
                    + p.inertia[i] * dot(p.angular_velocity[i], p.angular_velocity[i]))
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
    use crate::particle::rupture::CriticalLoads;

    /// Two spheres bonded at rest distance 1, the second moved to `x`.
    fn pair(x: f64) -> ParticleSystem {
        let mut particles = Particles::default();
        particles.push([0.0, 0.0, 0.0], 0.5, 1.0, 0.1, 0);
        particles.push([1.0, 0.0, 0.0], 0.5, 1.0, 0.1, 0);
        let mut bonds = Bonds::default();
        let stiffness = RotationalStiffness {
            normal: 2.0,
            shear: 1.0,
            twisting: 1.0,
            bending: 1.0,
        };
        bonds.push(
            [0, 1],
            &particles.position,
            stiffness,
            RotationalDamping::default(),
            CriticalLoads::UNBREAKABLE,
        );
        particles.position[1][0] = x;
        ParticleSystem::new(particles, bonds, BondLaw::Rotational)
    }

    #[test]
    fn bond_tension_is_the_axial_force_with_its_sign() {
        for x in [1.1, 0.9] {
            let mut sys = pair(x);
            let tension = sys.bond_tension(0);
            sys.compute_forces(false);
            // The force on the second sphere points back to the first when stretched.
            assert!((tension + sys.particles.force[1][0]).abs() <= 1e-12 * tension.abs());
            assert_eq!(tension > 0.0, x > 1.0, "stretched bonds pull: {tension}");
        }
        let mut sys = pair(1.1);
        sys.bonds.broken[0] = true;
        assert_eq!(sys.bond_tension(0), 0.0);
    }
}
