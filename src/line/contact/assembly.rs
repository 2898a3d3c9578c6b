//! Solver-facing assembly of contact and friction over all candidate pairs and obstacles.
//!
//! Given current and committed node positions, the segment list, the candidate pairs (from
//! [`crate::line::contact::broad_phase::candidate_pairs`], typically found once per load step with a
//! margin so the sparsity pattern stays fixed), rigid obstacles, the committed friction history
//! and the [`ContactSettings`], [`assemble_contact`] returns the contact energy, the global force
//! vector and the trial friction states that the solver commits when the step converges, and
//! hands each touching pair's dense block of the stiffness −∂f/∂x ([`LocalTangent`]) to the
//! caller, who adds it into its sparse tangent (no triplet lists, no allocation per pair entry).
//!
//! DOF layout: a closure `dof(n)` gives the global index of node n's x-component (y and z follow
//! at +1, +2), so any layout (e.g. 3 positions per node interleaved with twist angles) fits.
//! Pairs run in parallel (rayon), a chunk at a time; each pair's contribution is then added in
//! pair order, so the result does not depend on the number of threads.

use crate::line::contact::broad_phase::ContactSegment;
use crate::line::contact::friction::{
    pair_friction, pair_friction_force, FrictionHistory, FrictionKey, FrictionPoint, TrialFriction,
};
use crate::line::contact::segment_obstacle::{
    segment_obstacle_contact, segment_obstacle_contact_force, segment_obstacle_friction, Obstacle,
};
use crate::line::contact::segment_segment::{
    pair_contact, pair_contact_force, ContactSettings, ContactSettingsError,
};
use crate::line::model::{BeamModel, BeamState};
use rayon::prelude::*;
use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Everything the contact assembly reads.
#[derive(Debug, Clone, Copy)]
pub struct ContactState<'a> {
    /// Current node positions, m.
    pub positions: &'a [[f64; 3]],
    /// Node positions at the last converged step, m (friction slip increments).
    pub committed_positions: &'a [[f64; 3]],
    pub segments: &'a [ContactSegment],
    /// Candidate segment pairs (indices into `segments`).
    pub pairs: &'a [(usize, usize)],
    /// Rigid obstacles now, and at the last converged step (same length and order).
    pub obstacles: &'a [Obstacle],
    pub committed_obstacles: &'a [Obstacle],
    /// Per obstacle (same order; shorter means `settings` for the rest): its own contact law,
    /// `settings` with the obstacle's penalty stiffness and friction (a lubricated or a rigid
    /// guide, [`crate::line::contact::interaction::Contact::with_frictionless_obstacles`],
    /// [`crate::line::contact::interaction::Contact::set_obstacle_stiffness`]).
    pub obstacle_settings: &'a [ContactSettings],
    /// Friction history committed at the last converged step.
    pub history: &'a FrictionHistory,
    pub settings: &'a ContactSettings,
}

/// Contact contributions to the global system.
#[derive(Debug, Clone, Default)]
pub struct ContactAssembly {
    /// Normal penalty energy, J.
    pub energy: f64,
    /// Elastic energy in the friction stick springs, J.
    pub stick_energy: f64,
    /// Contact + friction force on every DOF (length `n_dofs`), N.
    pub force: Vec<f64>,
    /// Trial friction states (commit them when the step converges).
    pub trial: TrialFriction,
    /// Segment pairs and segment–obstacle pairs with at least one active quadrature point.
    pub active_contacts: usize,
    /// Of these, the segment pairs.
    pub touching_pairs: usize,
}

/// Bad contact input, naming what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum ContactError {
    Settings(ContactSettingsError),
    /// A node position is NaN or infinite.
    NonFinitePosition {
        node: usize,
    },
    /// A segment refers to a node that does not exist, or has a non-positive radius.
    BadSegment {
        segment: usize,
        message: String,
    },
    /// A pair refers to a segment that does not exist.
    BadPair {
        pair: usize,
    },
    Obstacle {
        obstacle: usize,
        message: String,
    },
}

impl fmt::Display for ContactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContactError::Settings(e) => write!(f, "{e}"),
            ContactError::NonFinitePosition { node } => {
                write!(
                    f,
                    "contact: node {node} has a non-finite position (diverged step?)"
                )
            }
            ContactError::BadSegment { segment, message } => {
                write!(f, "contact: segment {segment}: {message}")
            }
            ContactError::BadPair { pair } => {
                write!(
                    f,
                    "contact: candidate pair {pair} refers to a missing segment"
                )
            }
            ContactError::Obstacle { obstacle, message } => {
                write!(f, "contact: obstacle {obstacle}: {message}")
            }
        }
    }
}

impl std::error::Error for ContactError {}

impl ContactState<'_> {
    fn validate(&self) -> Result<(), ContactError> {
        self.settings.validate().map_err(ContactError::Settings)?;
        for s in self.obstacle_settings {
            s.validate().map_err(ContactError::Settings)?;
        }
        for (node, x) in self
            .positions
            .iter()
            .chain(self.committed_positions)
            .enumerate()
        {
            if x.iter().any(|c| !c.is_finite()) {
                return Err(ContactError::NonFinitePosition {
                    node: node % self.positions.len().max(1),
                });
            }
        }
        let n = self.positions.len().min(self.committed_positions.len());
        for (segment, s) in self.segments.iter().enumerate() {
            if s.nodes.iter().any(|&k| k >= n) {
                return Err(ContactError::BadSegment {
                    segment,
                    message: format!("node index beyond the {n} nodes"),
                });
            }
            if !(s.radius.is_finite() && s.radius > 0.0) {
                return Err(ContactError::BadSegment {
                    segment,
                    message: "radius must be > 0 (m)".into(),
                });
            }
        }
        for (pair, &(i, j)) in self.pairs.iter().enumerate() {
            if i >= self.segments.len() || j >= self.segments.len() {
                return Err(ContactError::BadPair { pair });
            }
        }
        if self.obstacles.len() != self.committed_obstacles.len() {
            return Err(ContactError::Obstacle {
                obstacle: self.obstacles.len().min(self.committed_obstacles.len()),
                message: "current and committed obstacle lists differ in length".into(),
            });
        }
        for (obstacle, o) in self.obstacles.iter().enumerate() {
            o.validate().map_err(|e| ContactError::Obstacle {
                obstacle,
                message: e.to_string(),
            })?;
        }
        Ok(())
    }
}

/// One pair's (or one segment–obstacle pair's) dense block of the contact stiffness −∂f/∂x,
/// handed to the caller's tangent in pair order: `stiffness` and `preconditioner` are row-major
/// m × m over the global DOFs `dofs` (m = 12 for a segment pair, 6 for a segment and an obstacle).
#[derive(Debug, Clone, Copy)]
pub struct LocalTangent<'a> {
    pub dofs: &'a [usize],
    pub stiffness: &'a [f64],
    /// A symmetric approximation of `stiffness` for a Cholesky preconditioner (BiCGSTAB on the
    /// non-symmetric tangent): the normal-contact tangent, plus the symmetric part of the
    /// friction tangent if all the pair's points stick (≈ the stick springs); a sliding pair
    /// gives only its normal part.
    pub preconditioner: &'a [f64],
}

/// The tangent blocks of an assembly as (row, col, value) triplets, duplicates to be summed
/// (tests, examples; the solver writes the blocks straight into its sparse tangent).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triplets {
    pub stiffness: Vec<(usize, usize, f64)>,
    pub preconditioner: Vec<(usize, usize, f64)>,
}

impl Triplets {
    pub fn add(&mut self, block: LocalTangent) {
        let m = block.dofs.len();
        for (r, &i) in block.dofs.iter().enumerate() {
            for (c, &j) in block.dofs.iter().enumerate() {
                self.stiffness.push((i, j, block.stiffness[m * r + c]));
                self.preconditioner
                    .push((i, j, block.preconditioner[m * r + c]));
            }
        }
    }
}

/// Largest number of local coordinates (a segment pair: 4 nodes × 3).
const LOCAL_MAX: usize = 12;

/// One pair's (or one segment–obstacle pair's) local result, in fixed-size arrays: `m` = 3 ×
/// nodes coordinates, the stiffness and its preconditioner part row-major m × m. A slot of the
/// chunk buffer of [`assemble`], overwritten by every evaluation (only the first m, m × m
/// entries are meaningful).
#[derive(Clone)]
struct Local {
    m: usize,
    nodes: [usize; 4],
    energy: f64,
    stick_energy: f64,
    force: [f64; LOCAL_MAX],
    stiffness: [f64; LOCAL_MAX * LOCAL_MAX],
    preconditioner: [f64; LOCAL_MAX * LOCAL_MAX],
    trial: Vec<(FrictionKey, FrictionPoint)>,
}

impl Local {
    const EMPTY: Local = Local {
        m: 0,
        nodes: [0; 4],
        energy: 0.0,
        stick_energy: 0.0,
        force: [0.0; LOCAL_MAX],
        stiffness: [0.0; LOCAL_MAX * LOCAL_MAX],
        preconditioner: [0.0; LOCAL_MAX * LOCAL_MAX],
        trial: Vec::new(),
    };

    /// Energy and force (the stiffness left to [`Local::set_normal`], or unused).
    fn set<const M: usize>(&mut self, nodes: &[usize], energy: f64, force: &[f64; M]) {
        self.m = M;
        self.nodes[..nodes.len()].copy_from_slice(nodes);
        self.energy = energy;
        self.stick_energy = 0.0;
        self.force[..M].copy_from_slice(force);
        self.trial.clear();
    }

    /// The normal-contact part (symmetric: it is also its own preconditioner part).
    fn set_normal<const M: usize>(
        &mut self,
        nodes: &[usize],
        energy: f64,
        force: &[f64; M],
        tangent: &[[f64; M]; M],
    ) {
        self.set(nodes, energy, force);
        for (r, row) in tangent.iter().enumerate() {
            self.stiffness[M * r..M * (r + 1)].copy_from_slice(row);
        }
        self.preconditioner[..M * M].copy_from_slice(&self.stiffness[..M * M]);
    }

    /// Adds friction; its symmetric part enters the preconditioner only if every point sticks.
    #[allow(clippy::needless_range_loop)] // (r, c) and (c, r) are both read
    fn add_friction<const M: usize>(
        &mut self,
        force: &[f64; M],
        tangent: &[[f64; M]; M],
        stick_energy: f64,
        trial: Vec<(FrictionKey, FrictionPoint)>,
    ) {
        let all_stick = trial.iter().all(|(_, p)| !p.sliding);
        for r in 0..M {
            self.force[r] += force[r];
            for c in 0..M {
                self.stiffness[M * r + c] += tangent[r][c];
                if all_stick {
                    self.preconditioner[M * r + c] += 0.5 * (tangent[r][c] + tangent[c][r]);
                }
            }
        }
        self.stick_energy = stick_energy;
        self.trial = trial;
    }

    fn add_friction_force<const M: usize>(
        &mut self,
        force: &[f64; M],
        stick_energy: f64,
        trial: Vec<(FrictionKey, FrictionPoint)>,
    ) {
        for (f, g) in self.force.iter_mut().zip(force) {
            *f += g;
        }
        self.stick_energy = stick_energy;
        self.trial = trial;
    }
}

/// Whether an assembly also builds the tangent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Order {
    /// Force, energy and tangent (Newton iterations).
    Tangent,
    /// Force and energy only (predictor, outputs): the closed-form kernels skip all second
    /// derivatives and the friction Jacobian.
    Force,
}

/// Evaluates the segment pair (i, j) into `local`; false if it does not touch.
fn pair_local(state: &ContactState, i: usize, j: usize, order: Order, local: &mut Local) -> bool {
    let (a, b) = (&state.segments[i], &state.segments[j]);
    let nodes = [a.nodes[0], a.nodes[1], b.nodes[0], b.nodes[1]];
    let x: [[f64; 3]; 4] = std::array::from_fn(|k| state.positions[nodes[k]]);
    let x_n: [[f64; 3]; 4] = std::array::from_fn(|k| state.committed_positions[nodes[k]]);
    let radii = [a.radius, b.radius];
    match order {
        Order::Tangent => {
            let Some(normal) = pair_contact(&x, radii, state.settings) else {
                return false;
            };
            local.set_normal(&nodes, normal.energy, &normal.force, &normal.tangent);
            if let Some(fr) = pair_friction(&x, &x_n, [a, b], state.history, state.settings) {
                local.add_friction(&fr.force, &fr.tangent, fr.stick_energy, fr.trial);
            }
        }
        Order::Force => {
            let Some((energy, force)) = pair_contact_force(&x, radii, state.settings) else {
                return false;
            };
            local.set(&nodes, energy, &force);
            if let Some(fr) = pair_friction_force(&x, &x_n, [a, b], state.history, state.settings) {
                local.add_friction_force(&fr.force, fr.stick_energy, fr.trial);
            }
        }
    }
    true
}

/// Evaluates segment `seg` against obstacle `ob` into `local`; false if they do not touch.
fn obstacle_local(
    state: &ContactState,
    seg: usize,
    ob: usize,
    order: Order,
    local: &mut Local,
) -> bool {
    let s = &state.segments[seg];
    let nodes = s.nodes;
    let x = [state.positions[nodes[0]], state.positions[nodes[1]]];
    let obstacle = &state.obstacles[ob];
    let settings = state.obstacle_settings.get(ob).unwrap_or(state.settings);
    let x_n = [
        state.committed_positions[nodes[0]],
        state.committed_positions[nodes[1]],
    ];
    match order {
        Order::Tangent => {
            let Some(normal) = segment_obstacle_contact(&x, s.radius, obstacle, settings) else {
                return false;
            };
            local.set_normal(&nodes, normal.energy, &normal.force, &normal.tangent);
        }
        Order::Force => {
            let Some((energy, force)) =
                segment_obstacle_contact_force(&x, s.radius, obstacle, settings)
            else {
                return false;
            };
            local.set(&nodes, energy, &force);
        }
    }
    let obstacle_n = &state.committed_obstacles[ob];
    // Segment–obstacle friction has no force-only kernel (few segments touch an obstacle, and its
    // 6-variable Jacobian is cheap): the force-only path evaluates it and ignores the tangent.
    if let Some(fr) = segment_obstacle_friction(
        &x,
        &x_n,
        s,
        obstacle,
        obstacle_n,
        ob,
        state.history,
        settings,
    ) {
        match order {
            Order::Tangent => local.add_friction(&fr.force, &fr.tangent, fr.stick_energy, fr.trial),
            Order::Force => local.add_friction_force(&fr.force, fr.stick_energy, fr.trial),
        }
    }
    true
}

/// Touching segment pairs evaluated so far in this process, with tangent and force-only
/// (counted per assembly; `fibermech bench yarn` divides the contact time by the first).
static TOUCHING_PAIRS: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];

/// Touching segment-pair evaluations so far in this process: (with tangent, force only).
pub fn touching_pair_evaluations() -> (usize, usize) {
    (
        TOUCHING_PAIRS[0].load(Ordering::Relaxed),
        TOUCHING_PAIRS[1].load(Ordering::Relaxed),
    )
}

/// Contact energy, forces and trial friction history (module doc); every touching pair's
/// tangent block goes to `tangent`, in pair order (obstacles after the pairs).
///
/// `dof(n)` is the global DOF of node n's x-component; `n_dofs` the length of the force vector.
pub fn assemble_contact(
    state: &ContactState,
    dof: &(dyn Fn(usize) -> usize + Sync),
    n_dofs: usize,
    tangent: &mut dyn FnMut(LocalTangent),
) -> Result<ContactAssembly, ContactError> {
    assemble(state, dof, n_dofs, Some(tangent))
}

/// As [`assemble_contact`] without the tangent: the same energy, force and trial history, at a
/// fraction of the cost.
pub fn assemble_contact_forces(
    state: &ContactState,
    dof: &(dyn Fn(usize) -> usize + Sync),
    n_dofs: usize,
) -> Result<ContactAssembly, ContactError> {
    assemble(state, dof, n_dofs, None)
}

/// Pairs evaluated in parallel at a time; their results are then added in pair order, so
/// the sums do not depend on the number of threads, and the buffer of one chunk is reused.
const CHUNK: usize = 4096;

fn assemble(
    state: &ContactState,
    dof: &(dyn Fn(usize) -> usize + Sync),
    n_dofs: usize,
    mut tangent: Option<&mut dyn FnMut(LocalTangent)>,
) -> Result<ContactAssembly, ContactError> {
    state.validate()?;
    let order = if tangent.is_some() {
        Order::Tangent
    } else {
        Order::Force
    };
    let mut out = ContactAssembly {
        force: vec![0.0; n_dofs],
        ..Default::default()
    };
    let mut trial = Vec::new();
    let mut add = |local: &Local| {
        let m = local.m;
        let dofs: [usize; LOCAL_MAX] = std::array::from_fn(|k| {
            if k < m {
                dof(local.nodes[k / 3]) + k % 3
            } else {
                0
            }
        });
        for (&i, f) in dofs[..m].iter().zip(&local.force) {
            out.force[i] += f;
        }
        if let Some(sink) = tangent.as_mut() {
            sink(LocalTangent {
                dofs: &dofs[..m],
                stiffness: &local.stiffness[..m * m],
                preconditioner: &local.preconditioner[..m * m],
            });
        }
        out.energy += local.energy;
        out.stick_energy += local.stick_energy;
        out.active_contacts += 1;
        trial.extend_from_slice(&local.trial);
    };
    let mut slots = vec![Local::EMPTY; CHUNK.min(state.pairs.len().max(1))];
    let mut touching: Vec<bool> = Vec::new();
    for chunk in state.pairs.chunks(CHUNK) {
        chunk
            .par_iter()
            .zip(slots.par_iter_mut())
            .map(|(&(i, j), local)| pair_local(state, i, j, order, local))
            .collect_into_vec(&mut touching);
        for (local, _) in slots.iter().zip(&touching).filter(|(_, &t)| t) {
            out.touching_pairs += 1;
            add(local);
        }
    }
    let obstacle_jobs: Vec<(usize, usize)> = (0..state.obstacles.len())
        .flat_map(|o| (0..state.segments.len()).map(move |s| (s, o)))
        .collect();
    if slots.len() < CHUNK.min(obstacle_jobs.len()) {
        slots.resize(CHUNK.min(obstacle_jobs.len()), Local::EMPTY);
    }
    for chunk in obstacle_jobs.chunks(CHUNK) {
        chunk
            .par_iter()
            .zip(slots.par_iter_mut())
            .map(|(&(s, o), local)| obstacle_local(state, s, o, order, local))
            .collect_into_vec(&mut touching);
        for (local, _) in slots.iter().zip(&touching).filter(|(_, &t)| t) {
            add(local);
        }
    }
    TOUCHING_PAIRS[(order == Order::Force) as usize]
        .fetch_add(out.touching_pairs, Ordering::Relaxed);
    out.trial = TrialFriction::new(trial);
    Ok(out)
}

/// The contact segments of a beam model (radius from each fiber's section, position along the
/// fiber). Use with `dof = |n| model.node_dof[n]` and [`node_positions`].
pub fn contact_segments(model: &BeamModel) -> Vec<ContactSegment> {
    contact_segments_with_cuts(model, &vec![false; model.segments.len()])
}

/// The contact segments of a beam model whose segments `broken[s]` are cut: a cut segment takes
/// no part in contact, and the segments after it along the fiber form the next piece
/// ([`ContactSegment::piece`]), so the neighbour exclusion does not reach across the cut.
pub fn contact_segments_with_cuts(model: &BeamModel, broken: &[bool]) -> Vec<ContactSegment> {
    let mut segments = Vec::with_capacity(model.segments.len());
    for (f, block) in model.fibers.iter().enumerate() {
        let mut piece = 0;
        for (index, s) in block.segments.clone().enumerate() {
            if broken[s] {
                piece += 1;
                continue;
            }
            segments.push(ContactSegment {
                nodes: model.segments[s].nodes,
                radius: block.section.radius,
                fiber: f,
                index,
                piece,
            });
        }
    }
    segments
}

/// Node positions of a beam state (contact acts on positions only), m.
pub fn node_positions(model: &BeamModel, state: &BeamState) -> Vec<[f64; 3]> {
    (0..model.node_dof.len())
        .map(|n| model.position(state, n))
        .collect()
}

/// The 16 node pairs of each candidate segment pair (its four nodes with each other).
pub fn pair_nodes<'a>(
    segments: &'a [ContactSegment],
    pairs: &'a [(usize, usize)],
) -> impl Iterator<Item = (usize, usize)> + 'a {
    pairs.iter().flat_map(move |&(i, j)| {
        let (a, b) = (&segments[i], &segments[j]);
        let nodes = [a.nodes[0], a.nodes[1], b.nodes[0], b.nodes[1]];
        (0..16).map(move |k| (nodes[k / 4], nodes[k % 4]))
    })
}

/// The tangent entries (full DOF indices, the 3 × 3 translational block of each node pair) of a
/// set of node pairs, each entry once — with the candidate pairs' entries as explicit zeros the
/// sparsity pattern stays fixed while contacts open and close within a step: the node pairs are deduplicated first (8 bytes each), so
/// neighbouring segment pairs, which share most of their nodes, do not each materialise their
/// 144 entries (16 bytes each) before the tangent's own deduplication — that was 2.3 kB per
/// candidate pair, 4.3 GB for the 1.9 million pairs of a packed 4 × 4 weave.
pub fn node_pair_pattern(
    node_pairs: impl Iterator<Item = (usize, usize)>,
    dof: &dyn Fn(usize) -> usize,
) -> Vec<(usize, usize)> {
    let index = |n: usize| u32::try_from(n).expect("fewer than 2^32 nodes");
    let mut unique: Vec<(u32, u32)> = node_pairs.map(|(a, b)| (index(a), index(b))).collect();
    unique.sort_unstable();
    unique.dedup();
    let mut pattern = Vec::with_capacity(9 * unique.len());
    for (a, b) in unique {
        let (da, db) = (dof(a as usize), dof(b as usize));
        for r in 0..3 {
            for c in 0..3 {
                pattern.push((da + r, db + c));
            }
        }
    }
    pattern
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::line::contact::broad_phase::candidate_pairs;

    /// Two crossing fibers of 6 segments each, plus a platen under them.
    fn setup() -> (Vec<[f64; 3]>, Vec<ContactSegment>) {
        let mut x = Vec::new();
        let mut segs = Vec::new();
        for f in 0..2 {
            for k in 0..=6 {
                let u = -0.6 + 0.2 * k as f64;
                x.push(if f == 0 {
                    [u, 0.013, 0.0]
                } else {
                    [0.021, u * 0.95, 0.19 + 0.01 * u]
                });
            }
            for k in 0..6 {
                segs.push(ContactSegment {
                    nodes: [7 * f + k, 7 * f + k + 1],
                    radius: 0.1,
                    fiber: f,
                    index: k,
                    piece: 0,
                });
            }
        }
        (x, segs)
    }

    fn settings() -> ContactSettings {
        ContactSettings {
            search_margin: 0.05,
            ..crate::line::contact::segment_segment::tests::friction_settings()
        }
    }

    #[test]
    fn assembly_matches_finite_differences_and_is_thread_count_independent() {
        let (x, segs) = setup();
        let s = settings();
        let pairs = candidate_pairs(&x, &segs, s.search_margin, s.excluded_neighbours);
        assert!(!pairs.is_empty());
        let platen = [Obstacle::Plane {
            point: [0.0, 0.0, -0.09],
            normal: [0.0, 0.0, 1.0],
        }];
        // Layout with a twist DOF after every node's 3 positions: dof(n) = 4 n.
        let dof = |n: usize| 4 * n;
        let n_dofs = 4 * x.len();
        let mut x_n = x.clone();
        x_n[3][1] -= 2e-6; // a small committed offset: friction in stick
        let history = FrictionHistory::default();
        let eval = |pos: &[[f64; 3]]| {
            let state = ContactState {
                positions: pos,
                committed_positions: &x_n,
                segments: &segs,
                pairs: &pairs,
                obstacles: &platen,
                committed_obstacles: &platen,
                obstacle_settings: &[],
                history: &history,
                settings: &s,
            };
            let mut blocks = Triplets::default();
            let assembly = assemble_contact(&state, &dof, n_dofs, &mut |b| blocks.add(b)).unwrap();
            (assembly, blocks)
        };
        let (a, a_blocks) = eval(&x);
        assert!(a.active_contacts >= 2 + 6, "{}", a.active_contacts);

        // Same result on one thread.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (b, b_blocks) = pool.install(|| eval(&x));
        assert_eq!(a.force, b.force);
        assert_eq!(a_blocks, b_blocks);

        // Dense stiffness from triplets vs central differences of the force.
        let mut k = vec![vec![0.0; n_dofs]; n_dofs];
        for &(r, c, v) in &a_blocks.stiffness {
            k[r][c] += v;
        }
        let kmax = k.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let h = 1e-8;
        for node in [2, 3, 4, 9, 10] {
            for comp in 0..3 {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[node][comp] += h;
                xm[node][comp] -= h;
                let (fp, fm) = (eval(&xp).0.force, eval(&xm).0.force);
                let col = dof(node) + comp;
                for row in 0..n_dofs {
                    let fd = -(fp[row] - fm[row]) / (2.0 * h);
                    let err = (fd - k[row][col]).abs();
                    assert!(
                        err < 1e-5 * kmax,
                        "K[{row}][{col}]: {fd} vs {}",
                        k[row][col]
                    );
                }
            }
        }
        // The preconditioner tangent is symmetric, and equals the tangent without friction.
        let mut p = vec![vec![0.0; n_dofs]; n_dofs];
        for &(r, c, v) in &a_blocks.preconditioner {
            p[r][c] += v;
        }
        for (r, row) in p.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                assert!((v - p[c][r]).abs() <= 1e-12 * kmax);
            }
        }
        let frictionless = ContactSettings {
            mu_static: 0.0,
            mu_kinetic: 0.0,
            ..s
        };
        let state0 = ContactState {
            positions: &x,
            committed_positions: &x_n,
            segments: &segs,
            pairs: &pairs,
            obstacles: &platen,
            committed_obstacles: &platen,
            obstacle_settings: &[],
            history: &history,
            settings: &frictionless,
        };
        let mut a0_blocks = Triplets::default();
        assemble_contact(&state0, &dof, n_dofs, &mut |b| a0_blocks.add(b)).unwrap();
        assert_eq!(a0_blocks.stiffness, a0_blocks.preconditioner);
        // Twist DOFs are untouched.
        assert!(a_blocks
            .stiffness
            .iter()
            .all(|&(r, c, _)| r % 4 != 3 && c % 4 != 3));
        assert!(!a.trial.is_empty());
        // The force-only assembly: same energy, force and trial history, no tangent.
        let state = ContactState {
            positions: &x,
            committed_positions: &x_n,
            segments: &segs,
            pairs: &pairs,
            obstacles: &platen,
            committed_obstacles: &platen,
            obstacle_settings: &[],
            history: &history,
            settings: &s,
        };
        let f = assemble_contact_forces(&state, &dof, n_dofs).unwrap();
        assert_eq!(f.force, a.force);
        assert_eq!((f.energy, f.stick_energy), (a.energy, a.stick_energy));
        assert_eq!(f.trial, a.trial);
        assert_eq!(f.active_contacts, a.active_contacts);
        assert_eq!(f.touching_pairs, a.touching_pairs);
        assert!(f.touching_pairs >= 2);
    }

    /// A frictionless obstacle (a lubricated guide) adds its normal penalty only: the
    /// assembly with the platen frictionless is the fibers' frictional contact without the
    /// platen plus the platen's frictionless contact, in force and stick energy; the frictional
    /// platen adds a tangential force besides.
    #[test]
    fn frictionless_obstacle_adds_its_normal_contact_only() {
        let (x, segs) = setup();
        let s = settings();
        let pairs = candidate_pairs(&x, &segs, s.search_margin, s.excluded_neighbours);
        let platen = [Obstacle::Plane {
            point: [0.0, 0.0, -0.09],
            normal: [0.0, 0.0, 1.0],
        }];
        let dof = |n: usize| 4 * n;
        let n_dofs = 4 * x.len();
        let mut x_n = x.clone();
        // The first fiber's committed nodes offset along the platen: friction against the
        // platen and the other fiber in stick.
        for p in &mut x_n[..7] {
            p[0] -= 2e-6;
        }
        let history = FrictionHistory::default();
        let frictionless = ContactSettings {
            mu_static: 0.0,
            mu_kinetic: 0.0,
            ..s
        };
        let eval = |pairs: &[(usize, usize)],
                    obstacles: &[Obstacle],
                    off: &[ContactSettings],
                    settings| {
            let state = ContactState {
                positions: &x,
                committed_positions: &x_n,
                segments: &segs,
                pairs,
                obstacles,
                committed_obstacles: obstacles,
                obstacle_settings: off,
                history: &history,
                settings,
            };
            assemble_contact_forces(&state, &dof, n_dofs).unwrap()
        };
        let guided = eval(&pairs, &platen, &[frictionless], &s);
        let fibers = eval(&pairs, &[], &[], &s);
        let guide = eval(&[], &platen, &[], &frictionless);
        let frictional = eval(&pairs, &platen, &[], &s);
        assert!(guide.energy > 0.0 && fibers.stick_energy > 0.0);
        let scale = guided.force.iter().fold(0.0f64, |m, f| m.max(f.abs()));
        for d in 0..n_dofs {
            let sum = fibers.force[d] + guide.force[d];
            assert!((guided.force[d] - sum).abs() <= 1e-12 * scale, "dof {d}");
        }
        assert!((guided.stick_energy - fibers.stick_energy).abs() <= 1e-12 * fibers.stick_energy);
        assert!(frictional.stick_energy > guided.stick_energy * (1.0 + 1e-6));
    }

    #[test]
    fn beam_model_maps_to_contact_segments_and_dofs() {
        use crate::material::{CircularSection, Material};
        let material = Material::elastic("test", 1e9, 4e8, 1000.0);
        let section = CircularSection { radius: 0.1 };
        let a: Vec<[f64; 3]> = (0..=4).map(|k| [-0.4 + 0.2 * k as f64, 0.0, 0.0]).collect();
        let b: Vec<[f64; 3]> = (0..=4)
            .map(|k| [0.0, -0.4 + 0.2 * k as f64, 0.19])
            .collect();
        let (model, state) = BeamModel::new(&[
            (a, material.clone(), section, 0.0),
            (b, material.clone(), section, 0.0),
        ]);
        let segs = contact_segments(&model);
        assert_eq!(segs.len(), 8);
        assert_eq!((segs[5].fiber, segs[5].index, segs[5].radius), (1, 1, 0.1));
        let x = node_positions(&model, &state);
        let s = settings();
        let pairs = candidate_pairs(&x, &segs, s.search_margin, s.excluded_neighbours);
        let state_c = ContactState {
            positions: &x,
            committed_positions: &x,
            segments: &segs,
            pairs: &pairs,
            obstacles: &[],
            committed_obstacles: &[],
            obstacle_settings: &[],
            history: &FrictionHistory::default(),
            settings: &s,
        };
        let dof = |n: usize| model.node_dof[n];
        let out = assemble_contact_forces(&state_c, &dof, model.dofs).unwrap();
        // Fiber b is pushed up (+z), fiber a down, equal and opposite; twist DOFs untouched.
        let fz = |f: usize| -> f64 {
            model.fibers[f]
                .nodes
                .clone()
                .map(|n| out.force[model.node_dof[n] + 2])
                .sum()
        };
        assert!(fz(1) > 0.0 && (fz(0) + fz(1)).abs() < 1e-12 * fz(1));
        assert!(model.twist_dof.iter().all(|&d| out.force[d] == 0.0));
    }

    #[test]
    fn bad_input_is_reported_not_panicked() {
        let (mut x, segs) = setup();
        let s = settings();
        x[5][2] = f64::NAN;
        let state = ContactState {
            positions: &x,
            committed_positions: &x,
            segments: &segs,
            pairs: &[(0, 7)],
            obstacles: &[],
            committed_obstacles: &[],
            obstacle_settings: &[],
            history: &FrictionHistory::default(),
            settings: &s,
        };
        let e = assemble_contact_forces(&state, &|n| 3 * n, 3 * x.len()).unwrap_err();
        assert_eq!(e, ContactError::NonFinitePosition { node: 5 });
        let x2 = setup().0;
        let bad_pairs = [(0, 99)];
        let state = ContactState {
            positions: &x2,
            committed_positions: &x2,
            pairs: &bad_pairs,
            ..state
        };
        assert_eq!(
            assemble_contact_forces(&state, &|n| 3 * n, 3 * x2.len()).unwrap_err(),
            ContactError::BadPair { pair: 0 }
        );
    }
}
