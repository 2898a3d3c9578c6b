//! Contact as a component of the implicit solver: the beam model's segments as contact capsules,
//! the rigid obstacles and their prescribed motion, the candidate pairs (found once per load step
//! with the broad-phase margin) and the friction history that is committed when a step converges.

use super::assembly::{
    assemble_contact, assemble_contact_forces, contact_segments, contact_segments_with_cuts,
    node_pair_pattern, node_positions, pair_nodes, ContactAssembly, ContactError, ContactState,
    LocalTangent,
};
use super::broad_phase::{axis_distance, candidate_pairs, ContactSegment};
use super::friction::{FrictionHistory, FrictionKey, Partner, TrialFriction};
use super::segment_obstacle::{friction_reach, obstacle_points, Obstacle};
use super::segment_segment::{contact_points, ContactSettings, Need, Side};
use crate::line::model::{BeamModel, BeamState};
use crate::math::vector::{add, lerp, scale};

/// One contact quadrature point of the committed state, for output: where it acts, the normal
/// force it carries and whether its friction slides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactReading {
    /// Midpoint between the two axes (fiber pair) or the point on the fiber axis (obstacle), m.
    pub position: [f64; 3],
    /// Normal force p(g) W of the point's share of the line integral, N.
    pub normal_force: f64,
    /// Whether the committed friction state of the point slides (false without friction).
    pub sliding: bool,
    /// What touches: two contact segments, or a segment and an obstacle.
    pub between: Touching,
}

/// The two partners of a contact reading (indices into [`Contact::segments`] and
/// [`Contact::obstacles`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Touching {
    Segments(usize, usize),
    Obstacle { segment: usize, obstacle: usize },
}

/// Contact between the fibers of a beam model and with rigid obstacles.
#[derive(Clone, Debug)]
pub struct Contact {
    pub settings: ContactSettings,
    pub segments: Vec<ContactSegment>,
    /// Obstacles at λ = 0 and their translation at λ = 1 (m), ramped with the load factor.
    pub obstacles: Vec<(Obstacle, [f64; 3])>,
    /// Per obstacle: its contact law, `settings` with the obstacle's own penalty stiffness and
    /// friction; empty: every obstacle with `settings`.
    obstacle_settings: Vec<ContactSettings>,
    pairs: Vec<(usize, usize)>,
    /// Segments of one fiber this many positions apart or closer never touch: the larger of
    /// `settings.excluded_neighbours` and [`arc_neighbours`].
    excluded_neighbours: usize,
    history: FrictionHistory,
    /// Segment pairs and segment–obstacle pairs touching in the committed state.
    active_contacts: usize,
    committed_positions: Vec<[f64; 3]>,
    committed_lambda: f64,
    /// Node positions when the candidate pairs were last found.
    pair_positions: Vec<[f64; 3]>,
}

impl Contact {
    pub fn new(
        model: &BeamModel,
        state: &BeamState,
        settings: ContactSettings,
        obstacles: Vec<(Obstacle, [f64; 3])>,
    ) -> Contact {
        let segments = contact_segments(model);
        Contact {
            excluded_neighbours: settings.excluded_neighbours.max(arc_neighbours(model)),
            settings,
            segments,
            obstacles,
            obstacle_settings: Vec::new(),
            pairs: Vec::new(),
            history: FrictionHistory::default(),
            active_contacts: 0,
            committed_positions: node_positions(model, state),
            committed_lambda: 0.0,
            pair_positions: Vec::new(),
        }
    }

    /// The obstacles numbered `ids` (their order in [`Contact::new`]) touch without friction:
    /// a lubricated guide, which presses the fibers but carries no tangential load.
    pub fn with_frictionless_obstacles(mut self, ids: &[usize]) -> Contact {
        for o in self.own_settings(ids) {
            o.mu_static = 0.0;
            o.mu_kinetic = 0.0;
        }
        self
    }

    /// The obstacles numbered `ids` press the fibers with the penalty stiffness `k` (N/m²)
    /// instead of `settings.penalty_stiffness` (a guide stiffer than the fibers' contact).
    pub fn set_obstacle_stiffness(&mut self, ids: &[usize], k: f64) {
        for o in self.own_settings(ids) {
            o.penalty_stiffness = k;
        }
    }

    /// The contact law of obstacle `o`.
    pub fn obstacle_settings(&self, o: usize) -> &ContactSettings {
        self.obstacle_settings.get(o).unwrap_or(&self.settings)
    }

    /// The own settings of the obstacles numbered `ids` (each obstacle given its own copy of
    /// `settings` first).
    fn own_settings<'a>(
        &'a mut self,
        ids: &'a [usize],
    ) -> impl Iterator<Item = &'a mut ContactSettings> + 'a {
        self.obstacle_settings
            .resize(self.obstacles.len(), self.settings);
        self.obstacle_settings
            .iter_mut()
            .enumerate()
            .filter(move |(o, _)| ids.contains(o))
            .map(|(_, s)| s)
    }

    /// Whether the tangent is non-symmetric (friction).
    pub fn has_friction(&self) -> bool {
        self.settings.mu_static > 0.0
    }

    fn obstacles_at(&self, lambda: f64) -> Vec<Obstacle> {
        self.obstacles
            .iter()
            .map(|(o, d)| o.translated(d.map(|c| lambda * c)))
            .collect()
    }

    /// Recomputes the candidate pairs at the current positions; true when they changed.
    pub fn update_pairs(&mut self, model: &BeamModel, state: &BeamState) -> bool {
        let x = node_positions(model, state);
        let pairs = candidate_pairs(
            &x,
            &self.segments,
            self.settings.search_margin,
            self.excluded_neighbours,
        );
        let changed = pairs != self.pairs;
        self.pairs = pairs;
        self.pair_positions = x;
        changed
    }

    /// Whether the candidate pairs may miss a contact: a node has moved more than
    /// (search_margin − ḡ)/2 since they were found, so two segments left out (axes farther apart
    /// than r_a + r_b + margin) may have come within the reach r_a + r_b + ḡ of the law. Never
    /// with a margin at or below ḡ (the pairs are then refreshed only per solve).
    pub fn pairs_stale(&self, model: &BeamModel, state: &BeamState) -> bool {
        let reach = 0.5 * (self.settings.search_margin - self.settings.regularisation_gap);
        if reach <= 0.0 {
            return false;
        }
        self.pair_positions.len() != model.node_dof.len()
            || node_positions(model, state)
                .iter()
                .zip(&self.pair_positions)
                .any(|(x, p)| (0..3).map(|c| (x[c] - p[c]).powi(2)).sum::<f64>() > reach * reach)
    }

    /// Follows the cuts of damaged fibers: segments with `broken[s]` leave contact and each fiber's
    /// pieces become separate fibers for the neighbour exclusion. The candidate pairs are found
    /// again by the solver's next [`Contact::update_pairs`]; the friction history is kept (it is
    /// keyed by fiber and position along the fiber, which a cut does not change).
    pub fn set_cuts(&mut self, model: &BeamModel, broken: &[bool]) {
        self.segments = contact_segments_with_cuts(model, broken);
        self.pairs.clear();
    }

    /// Takes the committed friction history, positions and obstacle placements of `from` (a copy
    /// saved earlier), so that a solver returned to a saved state slides from there.
    pub fn restore_commit(&mut self, from: &Contact) {
        self.obstacles = from.obstacles.clone();
        self.history = from.history.clone();
        self.active_contacts = from.active_contacts;
        self.committed_positions = from.committed_positions.clone();
        self.committed_lambda = from.committed_lambda;
    }

    /// Tangent entries (full DOF indices) of the current candidate pairs and obstacle segments.
    pub fn pattern(&self, model: &BeamModel) -> Vec<(usize, usize)> {
        let dof = |n: usize| model.node_dof[n];
        let with_obstacles = if self.obstacles.is_empty() {
            &[][..]
        } else {
            &self.segments[..]
        };
        let obstacle_pairs = with_obstacles
            .iter()
            .flat_map(|s| (0..4).map(move |k| (s.nodes[k / 2], s.nodes[k % 2])));
        node_pair_pattern(
            pair_nodes(&self.segments, &self.pairs).chain(obstacle_pairs),
            &dof,
        )
    }

    /// Contact and friction at the state and load factor λ (obstacles moved by λ), each touching
    /// pair's tangent block handed to `tangent` in pair order; the trial friction states in the
    /// result are committed with `commit` once the step converges.
    pub fn evaluate(
        &self,
        model: &BeamModel,
        state: &BeamState,
        lambda: f64,
        tangent: &mut dyn FnMut(LocalTangent),
    ) -> Result<ContactAssembly, ContactError> {
        self.with_state(model, state, lambda, |contact_state, dof| {
            assemble_contact(contact_state, dof, model.dofs, tangent)
        })
    }

    /// As [`Contact::evaluate`] without the tangent: energy, force and trial friction states
    /// only, for predictors and outputs.
    pub fn evaluate_forces(
        &self,
        model: &BeamModel,
        state: &BeamState,
        lambda: f64,
    ) -> Result<ContactAssembly, ContactError> {
        self.with_state(model, state, lambda, |contact_state, dof| {
            assemble_contact_forces(contact_state, dof, model.dofs)
        })
    }

    /// Runs `assemble` on the contact state at the model state and load factor λ.
    fn with_state<R>(
        &self,
        model: &BeamModel,
        state: &BeamState,
        lambda: f64,
        assemble: impl FnOnce(&ContactState, &(dyn Fn(usize) -> usize + Sync)) -> R,
    ) -> R {
        let x = node_positions(model, state);
        let obstacles = self.obstacles_at(lambda);
        let committed_obstacles = self.obstacles_at(self.committed_lambda);
        let contact_state = ContactState {
            positions: &x,
            committed_positions: &self.committed_positions,
            segments: &self.segments,
            pairs: &self.pairs,
            obstacles: &obstacles,
            committed_obstacles: &committed_obstacles,
            obstacle_settings: &self.obstacle_settings,
            history: &self.history,
            settings: &self.settings,
        };
        let dof = |n: usize| model.node_dof[n];
        assemble(&contact_state, &dof)
    }

    /// Commits the friction history, positions and touching-pair count of a converged step at
    /// load factor λ.
    pub fn commit(
        &mut self,
        model: &BeamModel,
        state: &BeamState,
        lambda: f64,
        (trial, active_contacts): (TrialFriction, usize),
    ) {
        self.history = trial.into_history();
        self.active_contacts = active_contacts;
        self.committed_positions = node_positions(model, state);
        self.committed_lambda = lambda;
    }

    /// Largest overlap r_a + r_b − (axis distance) over the candidate pairs (m; ≤ 0 when no
    /// capsules overlap): the penalty method's interpenetration.
    pub fn largest_overlap(&self, model: &BeamModel, state: &BeamState) -> f64 {
        let x = node_positions(model, state);
        self.pairs
            .iter()
            .map(|&(i, j)| {
                let (a, b) = (&self.segments[i], &self.segments[j]);
                a.radius + b.radius - axis_distance(&x, a, b)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// A new loading stage starts from the committed state: the obstacles stay where they are
    /// (their translation is taken into their rest position and they stop) and the load factor
    /// restarts from 0; the friction history is kept.
    pub fn start_stage(&mut self) {
        self.obstacles = self
            .obstacles_at(self.committed_lambda)
            .into_iter()
            .map(|o| (o, [0.0; 3]))
            .collect();
        self.committed_lambda = 0.0;
    }

    /// Sets the translation (m, at λ = 1) of each obstacle for the stage just started with
    /// [`Contact::start_stage`] (which left them at rest where the last stage put them).
    pub fn set_obstacle_motion(&mut self, motion: &[[f64; 3]]) {
        for ((_, d), m) in self.obstacles.iter_mut().zip(motion) {
            *d = *m;
        }
    }

    /// The obstacles in the committed state (placed at the committed load factor).
    pub fn committed_obstacles(&self) -> Vec<Obstacle> {
        self.obstacles_at(self.committed_lambda)
    }

    /// The touching quadrature points of the committed state (call after a converged step):
    /// fiber pairs, then segment–obstacle points, with the slip state of the friction history.
    pub fn readings(&self, model: &BeamModel, state: &BeamState) -> Vec<ContactReading> {
        let x = node_positions(model, state);
        let sliding = |key: FrictionKey, sigma: f64, at: [f64; 3], reach: f64| {
            self.history
                .lookup(key, sigma, at, reach)
                .is_some_and(|p| p.sliding)
        };
        let mut out = Vec::new();
        for &(i, j) in &self.pairs {
            let (a, b) = (&self.segments[i], &self.segments[j]);
            let nodes = [a.nodes[0], a.nodes[1], b.nodes[0], b.nodes[1]].map(|n| x[n]);
            let reach = a.radius + b.radius;
            for q in contact_points(&nodes, [a.radius, b.radius], &self.settings) {
                // The friction history is kept on the side's integration fiber.
                let (key, sigma, at) = match q.side {
                    Side::AOnB => (
                        (a.fiber, Partner::Fiber(b.fiber)),
                        a.index as f64 + q.s_a,
                        q.on_a,
                    ),
                    Side::BOnA => (
                        (b.fiber, Partner::Fiber(a.fiber)),
                        b.index as f64 + q.s_b,
                        q.on_b,
                    ),
                };
                out.push(ContactReading {
                    position: scale(add(q.on_a, q.on_b), 0.5),
                    normal_force: q.traction * q.weight,
                    sliding: sliding(key, sigma, at, reach),
                    between: Touching::Segments(i, j),
                });
            }
        }
        for (o, obstacle) in self.obstacles_at(self.committed_lambda).iter().enumerate() {
            for (k, s) in self.segments.iter().enumerate() {
                let [x0, x1] = s.nodes.map(|n| x[n]);
                let reach = friction_reach(s, obstacle);
                let settings = self.obstacle_settings(o);
                for q in obstacle_points(x0, x1, s.radius, obstacle, settings, Need::All) {
                    let at = lerp(x0, x1, q.s_a);
                    out.push(ContactReading {
                        position: at,
                        normal_force: q.traction * q.weight,
                        sliding: sliding(
                            (s.fiber, Partner::Obstacle(o)),
                            s.index as f64 + q.s_a,
                            at,
                            reach,
                        ),
                        between: Touching::Obstacle {
                            segment: k,
                            obstacle: o,
                        },
                    });
                }
            }
        }
        out
    }

    /// Pairs touching (an active quadrature point) in the committed state.
    pub fn active_contacts(&self) -> usize {
        self.active_contacts
    }

    /// Number of candidate pairs.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }
}

/// Neighbour positions along a fiber that lie within 2 (r_a + r_b) = 4r of arc length of a
/// segment, ⌈4r / l_min⌉ over the fibers (l_min the fiber's shortest segment): a segment cannot
/// touch its own fiber that close (it would need a bend radius below the fiber radius), while
/// the contact law, whose blending ramps reach (r_a + r_b)/2 past a segment's ends, would see
/// short collinear neighbours as deeply overlapping.
pub fn arc_neighbours(model: &BeamModel) -> usize {
    model
        .fibers
        .iter()
        .map(|block| {
            let shortest = block
                .segments
                .clone()
                .map(|s| model.segments[s].rest_length)
                .fold(f64::INFINITY, f64::min);
            (4.0 * block.section.radius / shortest).ceil() as usize
        })
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{CircularSection, Material};

    /// A straight fiber with segments shorter than its radius has no self-contact pairs (the
    /// blending ramps would otherwise see collinear second and third neighbours as overlapping),
    /// while a second fiber beside it is still found.
    #[test]
    fn short_segments_of_one_fiber_never_touch() {
        let material = Material::elastic("test", 276e9, 16e9, 1780.0);
        let section = CircularSection { radius: 2.6e-6 };
        let l = 1e-6;
        let line = |y: f64| -> Vec<[f64; 3]> { (0..=40).map(|k| [0.0, y, k as f64 * l]).collect() };
        let (model, state) = BeamModel::new(&[(line(0.0), material.clone(), section, 0.0)]);
        assert_eq!(arc_neighbours(&model), 11); // ⌈4 r / l⌉ = ⌈10.4⌉
        let mut contact = Contact::new(&model, &state, ContactSettings::default(), Vec::new());
        contact.update_pairs(&model, &state);
        assert_eq!(contact.pair_count(), 0);
        let (model, state) = BeamModel::new(&[
            (line(0.0), material.clone(), section, 0.0),
            (line(5.25e-6), material.clone(), section, 0.0),
        ]);
        let mut contact = Contact::new(&model, &state, ContactSettings::default(), Vec::new());
        contact.update_pairs(&model, &state);
        let segments = contact_segments(&model);
        assert!(contact.pair_count() > 0);
        assert!(contact
            .pairs
            .iter()
            .all(|&(i, j)| segments[i].fiber != segments[j].fiber));
    }

    /// The pair list is stale once a node has moved (margin − ḡ)/2: two fibers 3 µm apart
    /// (margin 1 µm) are not candidates; moving one by 0.4 µm keeps the list, by 0.5 µm not.
    #[test]
    fn pairs_go_stale_when_a_node_moves_half_the_margin() {
        let material = Material::elastic("test", 276e9, 16e9, 1780.0);
        let section = CircularSection { radius: 2.6e-6 };
        let line =
            |y: f64| -> Vec<[f64; 3]> { (0..=4).map(|k| [0.0, y, k as f64 * 2e-5]).collect() };
        let (model, mut state) = BeamModel::new(&[
            (line(0.0), material.clone(), section, 0.0),
            (line(5.2e-6 + 3e-6), material.clone(), section, 0.0),
        ]);
        let settings = ContactSettings::default();
        assert_eq!(
            (settings.search_margin, settings.regularisation_gap),
            (1e-6, 1e-7)
        );
        let mut contact = Contact::new(&model, &state, settings, Vec::new());
        assert!(contact.pairs_stale(&model, &state), "no search yet");
        contact.update_pairs(&model, &state);
        assert_eq!(contact.pair_count(), 0);
        assert!(!contact.pairs_stale(&model, &state));
        let y = model.node_dof[model.fibers[1].nodes.start] + 1;
        state.q[y] -= 0.4e-6;
        assert!(!contact.pairs_stale(&model, &state));
        state.q[y] -= 0.1e-6;
        assert!(contact.pairs_stale(&model, &state));
    }
}
