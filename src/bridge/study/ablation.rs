//! `[test] kind = "ablation"`: a plane recession front moves into the body and removes the
//! material it passes; pieces that lose every structural connection to the anchored back of the
//! body are ejected (the seeds' augmented ablation of 3-D weaves).
//!
//! - Depth s = x·n̂ along the front's unit normal n̂ (`normal`, the direction the front moves).
//!   The front starts at the body's first surface s₀ (the smallest s of a sphere surface, or of
//!   a fiber's lateral surface, s − r √(1 − (t̂·n̂)²) at a segment end, t̂ the segment axis) and
//!   stands at s₀ + p(t), p = `speed` t or the `recession` history, at the `steps` + 1 times
//!   t_k = k T / steps.
//! - Particles: a sphere is removed when the front passes its centre. Lines: the front cuts a
//!   segment (the part with s < front goes; the rest stays, shortened) and removes it once it has
//!   passed both nodes.
//! - Structure ([`crate::bridge::connectivity`]): bonds (particles), the joints of each fiber's
//!   segment chain (lines, lost when the front passes the joint's node) and, with `[ablation]
//!   contacts_connect = true`, fiber–fiber contacts that carry at least `min_contact_force`
//!   (lines: the penalty line integral ∫ p(g) dℓ of the pair in the initial state, lost when
//!   the front passes the deepest point of the zone; particles: the granular normal force of
//!   each touching pair). Elements within `anchor_depth` of the back face (the largest centre or
//!   node depth) are anchored. A piece with no path to the anchor at all (a loose fiber) is
//!   held in place until the front first reaches it, and then leaves whole.
//! - The body does not deform while it recedes (no load acts on it): removal and ejection are
//!   kinematic, and the connectivity of every front position comes from one offline pass.
//!
//! Masses: a sphere's lumped mass (the particle model's ρ A l₀ share), a segment's ρ A l₀; a cut
//! segment loses the fraction of its length behind the front. History per time:
//! `recession_mass_kg` = the mass the front alone would have removed from the initial body,
//! `ejected_mass_kg` = the mass of the ejected pieces (what was left of them when they left),
//! `mass_loss_kg` = initial − remaining mass. Summary `augmentation` = (mass loss − recession
//! mass)/recession mass at the end, `augmentation_area_kg_s` = ∫ (mass loss − recession mass) dt
//! (trapezoids over the history).

use super::record::{PieceFrame, Recorder, Phase};
use super::{check_steps, Study, TestKeys};
use crate::bridge::case::{material_named, Case, CaseError, Representation};
use crate::bridge::connectivity::{connection_depths, fates, pieces_per_step, Body, Fate, Link};
use crate::bridge::convert::particle_model::build_chain_model;
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::weave::Direction;
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::line::contact::assembly::{contact_segments, node_positions};
use crate::line::contact::broad_phase::candidate_pairs;
use crate::line::contact::interaction::arc_neighbours;
use crate::line::contact::segment_segment::contact_points;
use crate::math::vector::{add, dot, lerp, norm, scale, sub, unit, Vec3};
use crate::particle::settings::ContactModel;
use serde::Deserialize;
use std::path::Path;

/// The ablation keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ablation {
    /// n̂, the direction the front moves (into the body); default −z (the top face recedes).
    #[serde(default = "downward")]
    pub normal: [f64; 3],
    /// Front speed (m/s), with `duration`; or give `recession`.
    #[serde(default)]
    pub speed: Option<f64>,
    /// T (s), with `speed`.
    #[serde(default)]
    pub duration: Option<f64>,
    /// Prescribed recession [[t (s), p (m)], …]: t from 0, increasing; p from 0, non-decreasing;
    /// linear between the points; T is the last time.
    #[serde(default)]
    pub recession: Option<Vec<[f64; 2]>>,
    /// Material within this distance of the back face is anchored (m, ≥ 0).
    pub anchor_depth: f64,
    pub steps: usize,
}

fn downward() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

impl TestKeys for Ablation {
    const KIND: &'static str = "ablation";
    const TABLES: &'static [&'static str] = &["ablation", "contact", "particle"];
    const LOAD: &'static str = "test.speed";
}

impl Study for Ablation {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        let error = |field: &str, message: String| Err(CaseError::new(path, field, message));
        if !(self.normal.iter().all(|c| c.is_finite()) && norm(self.normal) > 0.0) {
            return error(
                "test.normal",
                "must be a nonzero finite vector (the direction the front moves)".into(),
            );
        }
        if !(self.anchor_depth.is_finite() && self.anchor_depth >= 0.0) {
            return error(
                "test.anchor_depth",
                format!("must be a finite distance >= 0 (m), got {}", self.anchor_depth),
            );
        }
        match (&self.recession, self.speed, self.duration) {
            (None, Some(v), Some(t)) => {
                if !(v.is_finite() && v > 0.0) {
                    return error("test.speed", format!("must be > 0 (m/s), got {v}"));
                }
                if !(t.is_finite() && t > 0.0) {
                    return error("test.duration", format!("must be > 0 (s), got {t}"));
                }
            }
            (Some(history), None, None) => check_recession(path, history)?,
            _ => {
                return error(
                    "test.speed",
                    "give either `speed` (m/s) and `duration` (s), or a `recession` history \
                     [[t_s, p_m], ...], not both"
                        .into(),
                )
            }
        }
        if case.ablation.contacts_connect
            && case.representation == Representation::Line
            && case.contact.is_none()
        {
            return error(
                "contact",
                "ablation.contacts_connect on lines needs a [contact] table (the penalty law \
                 that sets the contact forces)"
                    .into(),
            );
        }
        if case.ablation.contacts_connect
            && case.representation == Representation::Particle
            && case.particle.contact.model == ContactModel::None
        {
            return error(
                "particle.contact.model",
                "ablation.contacts_connect on particles needs a contact model (e.g. \"hertz\")"
                    .into(),
            );
        }
        Ok(())
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let n = unit(self.normal);
        let body = match case.representation {
            Representation::Line => line_body(case, fibers, n)?,
            Representation::Particle => particle_body(case, fibers, n)?,
        };
        run_ablation(self, case, &body, recorder)
    }
}

/// A recession history: at least two points, t from 0 increasing, p from 0 non-decreasing.
fn check_recession(path: &Path, history: &[[f64; 2]]) -> Result<(), CaseError> {
    let bad = |message: String| Err(CaseError::new(path, "test.recession", message));
    if history.len() < 2 {
        return bad("needs at least two points [t_s, p_m]".into());
    }
    if history.iter().flatten().any(|v| !v.is_finite()) {
        return bad("every time and position must be finite".into());
    }
    if history[0] != [0.0, 0.0] {
        return bad(format!(
            "must start at [0, 0] (t = 0 s, front at the surface), got {:?}",
            history[0]
        ));
    }
    for w in history.windows(2) {
        if w[1][0] <= w[0][0] || w[1][1] < w[0][1] {
            return bad(format!(
                "times must increase and positions must not decrease: {:?} after {:?}",
                w[1], w[0]
            ));
        }
    }
    Ok(())
}

impl Ablation {
    /// The run time T (s).
    fn duration(&self) -> f64 {
        match &self.recession {
            Some(h) => h.last().expect("checked")[0],
            None => self.duration.expect("checked"),
        }
    }

    /// The front's travel p(t) (m) from the surface.
    fn travel(&self, t: f64) -> f64 {
        match &self.recession {
            None => self.speed.expect("checked") * t,
            Some(h) => {
                let k = h.partition_point(|p| p[0] <= t).clamp(1, h.len() - 1);
                let ([t0, p0], [t1, p1]) = (h[k - 1], h[k]);
                p0 + (p1 - p0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
            }
        }
    }
}

/// What ablates: elements, their masses and geometry, the structural graph.
struct AblatingBody {
    graph: Body,
    mass: Vec<f64>,
    /// The fiber of each element.
    fiber: Vec<usize>,
    shape: Shape,
    /// The body's first surface s₀ along n̂ (m).
    surface: f64,
    contact_links: usize,
}

/// The elements' geometry, for the cut fractions and the frames.
enum Shape {
    /// Spheres: centres and radii.
    Spheres { centre: Vec<Vec3>, radius: Vec<f64> },
    /// Segments: node positions, the nodes, node depths and radius of each segment.
    Segments {
        node: Vec<Vec3>,
        ends: Vec<[usize; 2]>,
        node_depth: Vec<f64>,
        radius: Vec<f64>,
    },
}

impl AblatingBody {
    /// The fraction of element e behind the front at depth `front`.
    fn cut(&self, e: usize, front: f64) -> f64 {
        match &self.shape {
            Shape::Spheres { .. } => f64::from(u8::from(self.graph.depth[e] <= front)),
            Shape::Segments {
                ends, node_depth, ..
            } => {
                let [a, b] = ends[e].map(|n| node_depth[n]);
                let (lo, hi) = (a.min(b), a.max(b));
                if front >= hi {
                    1.0
                } else if front <= lo {
                    0.0
                } else {
                    (front - lo) / (hi - lo)
                }
            }
        }
    }
}

/// Lines: a segment per element; links at the chain joints and (optionally) the contacts.
fn line_body(case: &Case, fibers: &FiberSet, n: Vec3) -> Result<AblatingBody, StudyError> {
    let (model, state) = beam_model(&case.material, fibers)?;
    let node = node_positions(&model, &state);
    let node_depth: Vec<f64> = node.iter().map(|x| dot(*x, n)).collect();
    let ends: Vec<[usize; 2]> = model.segments.iter().map(|s| s.nodes).collect();
    let depth: Vec<f64> = ends
        .iter()
        .map(|e| node_depth[e[0]].max(node_depth[e[1]]))
        .collect();
    let reached: Vec<f64> = ends
        .iter()
        .map(|e| node_depth[e[0]].min(node_depth[e[1]]))
        .collect();
    let mut mass = Vec::with_capacity(ends.len());
    let mut fiber = Vec::with_capacity(ends.len());
    let mut radius = Vec::with_capacity(ends.len());
    let mut surface = f64::INFINITY;
    let mut links = Vec::new();
    for (f, block) in model.fibers.iter().enumerate() {
        let source = &fibers.fibers[f];
        let density = material_named(&case.material, &source.material)
            .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", source.material)))?
            .density;
        let area = block.section.area();
        let r = block.section.radius;
        for s in block.segments.clone() {
            let [a, b] = ends[s];
            let chord = sub(node[b], node[a]);
            let along = dot(unit(chord), n);
            let lateral = r * (1.0 - along * along).max(0.0).sqrt();
            surface = surface.min(node_depth[a].min(node_depth[b]) - lateral);
            mass.push(density * area * norm(chord));
            fiber.push(f);
            radius.push(r);
            if s + 1 < block.segments.end {
                links.push(Link {
                    a: s,
                    b: s + 1,
                    depth: node_depth[b],
                });
            }
        }
    }
    let mut contact_links = 0;
    if case.ablation.contacts_connect {
        let settings = case.contact.expect("checked: contacts_connect needs [contact]");
        let segments = contact_segments(&model);
        let excluded = arc_neighbours(&model).max(settings.excluded_neighbours);
        let reach = settings.regularisation_gap.max(0.0);
        for (i, j) in candidate_pairs(&node, &segments, reach, excluded) {
            let (a, b) = (&segments[i], &segments[j]);
            let x = [a.nodes[0], a.nodes[1], b.nodes[0], b.nodes[1]].map(|k| node[k]);
            let (mut force, mut deepest) = (0.0, f64::NEG_INFINITY);
            for q in contact_points(&x, [a.radius, b.radius], &settings) {
                force += q.traction * q.weight;
                deepest = deepest.max(dot(scale(add(q.on_a, q.on_b), 0.5), n));
            }
            if force > 0.0 && force >= case.ablation.min_contact_force {
                let segment = |c: &crate::line::contact::broad_phase::ContactSegment| {
                    model.fibers[c.fiber].segments.start + c.index
                };
                links.push(Link {
                    a: segment(a),
                    b: segment(b),
                    depth: deepest,
                });
                contact_links += 1;
            }
        }
    }
    Ok(AblatingBody {
        graph: Body {
            anchored: Vec::new(),
            depth,
            reached,
            links,
        },
        mass,
        fiber,
        shape: Shape::Segments {
            node,
            ends,
            node_depth,
            radius,
        },
        surface,
        contact_links,
    })
}

/// Particles: a sphere per element; links along the bonds and (optionally) the touching
/// contacts of the initial state.
fn particle_body(case: &Case, fibers: &FiberSet, n: Vec3) -> Result<AblatingBody, StudyError> {
    let mut model = build_chain_model(&case.material, &case.particle, fibers, false)?;
    let system = &mut model.system;
    let p = &system.particles;
    let depth: Vec<f64> = p.position.iter().map(|x| dot(*x, n)).collect();
    let surface = depth
        .iter()
        .zip(&p.radius)
        .map(|(d, r)| d - r)
        .fold(f64::INFINITY, f64::min);
    let mut links: Vec<Link> = system
        .bonds
        .pair
        .iter()
        .zip(&system.bonds.broken)
        .filter(|(_, broken)| !**broken)
        .map(|(&[a, b], _)| Link {
            a,
            b,
            depth: depth[a].min(depth[b]),
        })
        .collect();
    let mut contact_links = 0;
    if case.ablation.contacts_connect {
        system.compute_forces(false);
        for ([a, b], force) in system.touching_contacts() {
            if force > 0.0 && force >= case.ablation.min_contact_force {
                links.push(Link {
                    a,
                    b,
                    depth: depth[a].min(depth[b]),
                });
                contact_links += 1;
            }
        }
    }
    let p = &system.particles;
    Ok(AblatingBody {
        graph: Body {
            anchored: Vec::new(),
            reached: depth.clone(),
            depth,
            links,
        },
        mass: p.mass.clone(),
        fiber: p.fiber.clone(),
        shape: Shape::Spheres {
            centre: p.position.clone(),
            radius: p.radius.clone(),
        },
        surface,
        contact_links,
    })
}

const HISTORY: [&str; 6] = [
    "time_s",
    "front_position_m",
    "recession_mass_kg",
    "ejected_mass_kg",
    "mass_loss_kg",
    "pieces_ejected",
];

/// Fronts, fates, the mass curves and the summary.
fn run_ablation(
    test: &Ablation,
    case: &Case,
    body: &AblatingBody,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let mut graph = body.graph.clone();
    let back = graph.depth.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    graph.anchored = graph
        .depth
        .iter()
        .map(|&d| d >= back - test.anchor_depth)
        .collect();
    let times: Vec<f64> = (0..=test.steps)
        .map(|k| test.duration() * k as f64 / test.steps as f64)
        .collect();
    let fronts: Vec<f64> = times.iter().map(|&t| body.surface + test.travel(t)).collect();
    let connection = connection_depths(&graph);
    let fate = fates(&graph, &connection, &fronts);
    let pieces = pieces_per_step(&graph, &fate, &fronts);
    let total: f64 = body.mass.iter().sum();
    let anchored_mass: f64 = (0..body.mass.len())
        .filter(|&e| graph.anchored[e])
        .map(|e| body.mass[e])
        .sum();

    let mut history = History::new(&HISTORY);
    let (mut ejected_mass, mut pieces_so_far) = (0.0, 0);
    for (k, (&t, &front)) in times.iter().zip(&fronts).enumerate() {
        let (mut recession, mut loss) = (0.0, 0.0);
        for (e, &m) in body.mass.iter().enumerate() {
            let cut = body.cut(e, front);
            recession += m * cut;
            loss += match fate[e] {
                Fate::Ejected(j) if j <= k => {
                    if j == k {
                        ejected_mass += m * (1.0 - cut);
                    }
                    m
                }
                _ => m * cut,
            };
        }
        pieces_so_far += pieces[k];
        history.push(vec![
            t,
            front - body.surface,
            recession,
            ejected_mass,
            loss,
            pieces_so_far as f64,
        ]);
        if recorder.writes_frames() {
            recorder.pieces(&frame(body, &fate, k, front))?;
        }
        recorder.progress(Phase::LoadStep, k, test.steps);
    }

    let mut out = StudyOutput::default();
    let column = |name: &str| history.column(name).expect("a history column");
    let (recession, loss) = (column("recession_mass_kg"), column("mass_loss_kg"));
    let excess: Vec<f64> = loss.iter().zip(&recession).map(|(l, r)| l - r).collect();
    let area: f64 = times
        .windows(2)
        .zip(excess.windows(2))
        .map(|(t, x)| 0.5 * (t[1] - t[0]) * (x[0] + x[1]))
        .sum();
    let (last_recession, last_loss) = (*recession.last().unwrap(), *loss.last().unwrap());
    out.count("elements", body.mass.len());
    out.count("links", graph.links.len());
    out.count("contact_links", body.contact_links);
    out.set("total_mass_kg", total);
    out.set("anchored_mass_kg", anchored_mass);
    out.set("front_position_m", test.travel(test.duration()));
    out.set("recession_mass_kg", last_recession);
    out.set("ejected_mass_kg", ejected_mass);
    out.set("mass_loss_kg", last_loss);
    if last_recession > 0.0 {
        out.set("augmentation", (last_loss - last_recession) / last_recession);
    }
    out.set("augmentation_area_kg_s", area);
    out.count("pieces_ejected", pieces_so_far);
    match body.shape {
        Shape::Spheres { .. } => out.count("particles", body.mass.len()),
        Shape::Segments { .. } => out.count("segments", body.mass.len()),
    }
    if let Some(weave) = case.weave() {
        yarn_summary(body, &fate, &times, &fronts, weave, &mut out);
    }
    out.history = history;
    Ok(out)
}

/// Per kind of yarn (warp, weft, binder): the mass ejected and the time its first piece left —
/// which yarns go first.
fn yarn_summary(
    body: &AblatingBody,
    fate: &[Fate],
    times: &[f64],
    fronts: &[f64],
    weave: &crate::bridge::geometry::weave::WeaveLayout,
    out: &mut StudyOutput,
) {
    let kinds = ["warp", "weft", "binder"];
    let kind_of = |fiber: usize| {
        let path = &weave.paths[weave.yarn_of_fiber[fiber]];
        match (path.binder, path.direction) {
            (true, _) => 2,
            (false, Direction::Warp) => 0,
            (false, Direction::Weft) => 1,
        }
    };
    let mut ejected = [0.0; 3];
    let mut first = [None::<f64>; 3];
    for (e, f) in fate.iter().enumerate() {
        if let Fate::Ejected(k) = f {
            let kind = kind_of(body.fiber[e]);
            ejected[kind] += body.mass[e] * (1.0 - body.cut(e, fronts[*k]));
            first[kind] = Some(first[kind].map_or(times[*k], |t: f64| t.min(times[*k])));
        }
    }
    let mut yarns = serde_json::Map::new();
    for (kind, name) in kinds.iter().enumerate() {
        let present = body.fiber.iter().any(|&f| kind_of(f) == kind);
        if !present {
            continue;
        }
        let mut entry = serde_json::Map::new();
        entry.insert("ejected_mass_kg".into(), ejected[kind].into());
        if let Some(t) = first[kind] {
            entry.insert("first_ejection_s".into(), t.into());
        }
        yarns.insert((*name).into(), entry.into());
    }
    out.summary.insert("yarns".into(), yarns.into());
}

/// The frame of step k: what remains (cut segments shortened), and the pieces ejected at k
/// flagged `ejected` = 1.
fn frame(body: &AblatingBody, fate: &[Fate], k: usize, front: f64) -> PieceFrame {
    let shown = |e: usize| match fate[e] {
        Fate::Stays => Some(false),
        Fate::Receded(j) => (j > k).then_some(false),
        Fate::Ejected(j) => (j >= k).then_some(j == k),
    };
    let mut piece = PieceFrame::default();
    match &body.shape {
        Shape::Spheres { centre, radius } => {
            for e in 0..centre.len() {
                if let Some(ejected) = shown(e) {
                    piece.vertex(centre[e], radius[e], body.fiber[e], ejected);
                }
            }
        }
        Shape::Segments {
            node,
            ends,
            node_depth,
            radius,
        } => {
            for (e, &[a, b]) in ends.iter().enumerate() {
                let Some(ejected) = shown(e) else { continue };
                // The part of the segment beyond the front.
                let (da, db) = (node_depth[a], node_depth[b]);
                let at = |d: f64| lerp(node[a], node[b], (d - da) / (db - da));
                let (xa, xb) = match (da > front, db > front) {
                    (true, true) => (node[a], node[b]),
                    (true, false) => (node[a], at(front)),
                    (false, true) => (at(front), node[b]),
                    (false, false) => continue,
                };
                piece.segment([xa, xb], radius[e], body.fiber[e], ejected);
            }
        }
    }
    piece
}
