//! Weave tightening on either representation: the ends of the chosen yarns of a generated weave
//! (`[geometry] kind = "weave"` or `"weave3d"`) are pulled outward along their yarn axis by a
//! displacement or a force, in load steps, each solved to static equilibrium.
//! - line: every fiber a beam, fiber–fiber contact and friction from `[contact]`, implicit Newton;
//! - particle: every fiber a chain of bonded spheres, granular contact and friction of
//!   `[particle.contact]`, each step solved to static equilibrium (`ParticleSystem::solve_static`,
//!   friction read quasi-statically and committed after each step).
//!
//! Boundary conditions (t the yarn's axial coordinate, x of a warp, y of a weft). At both ends
//! of every fiber (every yarn's fibers run from one cell face to the other):
//! - the transverse translations (across the yarn in the plane, and through the thickness) and
//!   the spin about the yarn axis (line: the end segment's twist; particle: the end sphere's
//!   rotation about the axis) are held: a grip that slides along the yarn axis only;
//! - pulled yarns (`yarns`): with `displacement` = u every end moves outward by λu (the yarn's
//!   projected length grows by 2λu); with `force` = F every end is pulled outward by λF shared
//!   among the yarn's fibers by cross-section area (F is the yarn tension);
//! - the other yarns' ends are free along their axis (they draw in as the pulled yarns
//!   straighten: crimp interchange).
//!
//! These hold every rigid-body mode but the axial sliding of a yarn whose ends are free or
//! force-loaded, which contact and friction alone resist (not at all without friction): on lines
//! those axial end DOFs get weak holding springs k = `holding_stiffness` (default 10⁻⁶ E A / L
//! of the fiber, L the cell side along it; the force they carry is `holding_force_n`); the
//! particle static solve needs none (a zero-force mode is not a residual).
//!
//! Readings per step, on the deformed yarn paths: a yarn's path is the mean of its fibers at
//! `stations` axial positions spread over the span its fibers share; crimp = path length /
//! projected length (the span) − 1 ([`path_crimp`], the generator's definition), averaged over
//! the yarns of a direction (yarns a defect removed have no path and are left out; the binders
//! of a 3-D weave are pulled with the warps but, as in the generator's summary, read in neither
//! direction); the cell
//! sides L_x, L_y are the generated domain plus the mean span change of the warps (x) and the
//! wefts (y), and the areal density is the fiber mass over L_x L_y; the tension of a yarn is its
//! end force along the outward axis, summed over its fibers' ends and averaged over its two
//! ends (the reaction of the grips; for force control the applied force), averaged per
//! direction.

use super::line_steps::{check_physical, newton_settings};
use super::record::{Phase, Recorder};
use super::{check_load, check_steps, exactly_one, require_contact, Study, TestKeys};
use crate::bridge::case::{positive, Case, CaseError, Representation};
use crate::bridge::convert::particle_model::build_chain_model;
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::weave::{path_crimp, Direction, WeaveLayout};
use crate::bridge::geometry::{Fiber, FiberSet};
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::line::contact::interaction::Contact;
use crate::line::solver::{Loading, Solver};
use crate::math::vector::{add, scale, sub};
use crate::particle::relax::RelaxOptions;
use crate::particle::settings::ContactModel;
use crate::particle::state::Constraint;
use crate::particle::system::BondLaw;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

/// `[test] kind = "weave_tighten"`: the ends of `yarns` pulled outward by `displacement` (m,
/// each end) or `force` (N per yarn) in `steps` steps.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeaveTighten {
    /// Outward displacement of every end of a pulled yarn (m).
    #[serde(default)]
    pub displacement: Option<f64>,
    /// Tension of every pulled yarn (N), applied at both of its ends.
    #[serde(default)]
    pub force: Option<f64>,
    pub steps: usize,
    /// Which yarns are pulled: `"warp"`, `"weft"` or `"both"` (default).
    #[serde(default)]
    pub yarns: PulledYarns,
    /// Stiffness (N/m) of the line model's weak springs on the axial end DOFs that are free or
    /// force-loaded; default 10⁻⁶ E A / L.
    #[serde(default)]
    pub holding_stiffness: Option<f64>,
}

/// The yarns whose ends are pulled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PulledYarns {
    Warp,
    Weft,
    #[default]
    Both,
}

impl PulledYarns {
    fn pulls(self, direction: Direction) -> bool {
        match self {
            PulledYarns::Both => true,
            PulledYarns::Warp => direction == Direction::Warp,
            PulledYarns::Weft => direction == Direction::Weft,
        }
    }
}

/// The history columns.
const COLUMNS: [&str; 9] = [
    "step",
    "load",
    "crimp_warp",
    "crimp_weft",
    "areal_density_kg_m2",
    "tension_warp_n",
    "tension_weft_n",
    "thickness_m",
    "iterations",
];

impl TestKeys for WeaveTighten {
    const KIND: &'static str = "weave_tighten";
    const TABLES: &'static [&'static str] = &["line", "contact", "particle"];
    const LOAD: &'static str = "test.displacement (or test.force)";
}

impl Study for WeaveTighten {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        exactly_one(
            path,
            ("displacement", self.displacement),
            ("force", self.force),
            "m, each yarn end outward; N per yarn",
            |key, v| check_load(path, key, v),
        )?;
        if let Some(k) = self.holding_stiffness {
            positive(path, "test.holding_stiffness", k)?;
        }
        match case.representation {
            Representation::Line => require_contact(case, path)?,
            Representation::Particle => {
                if case.particle.contact.model == ContactModel::None {
                    return Err(CaseError::new(
                        path,
                        "particle.contact.model",
                        "weave_tighten needs contact between the yarns: set [particle.contact] \
                         model = \"hooke\" or \"hertz\""
                            .into(),
                    ));
                }
                if case.particle.bond_model == BondLaw::Spring {
                    return Err(CaseError::new(
                        path,
                        "particle.bond_model",
                        "a crimped yarn of spring bonds has no bending stiffness (a mechanism): \
                         use bond_model = \"rotational\""
                            .into(),
                    ));
                }
            }
        }
        let layout = case.weave().ok_or_else(|| {
            CaseError::new(
                path,
                "geometry.kind",
                "weave_tighten pulls the yarns of a generated weave: use [geometry] kind = \
                 \"weave\" or \"weave3d\""
                    .into(),
            )
        })?;
        Cell::of(layout, case.fibers())
            .map(|_| ())
            .map_err(|m| CaseError::new(path, "geometry", m))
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
        let layout = case
            .weave()
            .ok_or_else(|| StudyError::Input("weave_tighten needs a generated weave".into()))?;
        let cell = Cell::of(layout, fibers).map_err(StudyError::Input)?;
        let density = |f: &Fiber| case.material(&f.material).map_or(0.0, |m| m.density);
        let mass: f64 = fibers
            .fibers
            .iter()
            .map(|f| density(f) * PI * f.radius * f.radius * f.length())
            .sum();
        let run = match case.representation {
            Representation::Line => run_line(case, fibers, &cell, self, recorder)?,
            Representation::Particle => run_particle(case, fibers, &cell, self, recorder)?,
        };
        Ok(self.report(fibers, &cell, mass, run))
    }
}

/// What the weave's layout says about each fiber: its yarn, the yarn's direction and axis, and
/// whether it is pulled; the yarns of each direction with fibers. Also the crimp reader of
/// `weave_compression`.
pub(super) struct Cell {
    /// Per fiber: its yarn (index into `layout.paths`).
    yarn: Vec<usize>,
    /// Per yarn: direction (None for a yarn without fibers).
    direction: Vec<Option<Direction>>,
    /// Per yarn: its fibers.
    fibers: Vec<Vec<usize>>,
    /// Per yarn: index of its axial coordinate (0 = x for warps and binders, 1 = y for wefts).
    axis: Vec<usize>,
    /// Per yarn: a binder of a 3-D weave (pulled with the warps, read in neither direction, as
    /// in the generator's summary).
    binder: Vec<bool>,
    /// Points per deformed yarn path (the generated centreline's).
    stations: Vec<usize>,
    /// Generated domain L_x, L_y (m).
    domain: [f64; 2],
}

impl Cell {
    /// Checks that every fiber runs from one cell face to the other (no pieces of a cut yarn).
    pub(super) fn of(layout: &WeaveLayout, fibers: &FiberSet) -> Result<Cell, String> {
        let paths = &layout.paths;
        let mut cell = Cell {
            yarn: layout.yarn_of_fiber.clone(),
            direction: vec![None; paths.len()],
            fibers: vec![Vec::new(); paths.len()],
            axis: paths
                .iter()
                .map(|p| (p.direction == Direction::Weft) as usize)
                .collect(),
            binder: paths.iter().map(|p| p.binder).collect(),
            stations: layout.centrelines.iter().map(|c| c.len().max(2)).collect(),
            domain: layout.domain,
        };
        for (f, &y) in layout.yarn_of_fiber.iter().enumerate() {
            let path = &paths[y];
            let a = cell.axis[y];
            let points = &fibers.fibers[f].points;
            let (lo, hi) = (points[0][a], points[points.len() - 1][a]);
            let reach = 0.5 * path.spacing;
            if lo > reach || hi < path.length() - reach {
                return Err(format!(
                    "fiber {f} of yarn {y} ends inside the cell (from {lo:.4e} to {hi:.4e} m of \
                     {:.4e} m along its axis): weave_tighten pulls continuous yarns; remove the \
                     defects or breaks that cut them",
                    path.length()
                ));
            }
            cell.direction[y] = Some(path.direction);
            cell.fibers[y].push(f);
        }
        Ok(cell)
    }

    /// The yarns with fibers.
    fn yarns(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.fibers.len()).filter(|&y| !self.fibers[y].is_empty())
    }

    /// The warps and wefts with fibers (binders left out): the yarns the readings average.
    fn read_yarns(&self) -> impl Iterator<Item = usize> + '_ {
        self.yarns().filter(|&y| !self.binder[y])
    }

    /// Unit outward axial direction of the end of fiber `f` (`high`: its last point).
    fn outward(&self, f: usize, high: bool) -> [f64; 3] {
        let mut e = [0.0; 3];
        e[self.axis[self.yarn[f]]] = if high { 1.0 } else { -1.0 };
        e
    }

    /// The deformed path of yarn `y` from its fibers' current points (`points[f]`), and its
    /// projected length: the mean of the fibers at `stations` axial positions evenly spread
    /// over the span they all cover (fibers run monotonically along the axis).
    fn path(&self, y: usize, points: &[Vec<[f64; 3]>]) -> (Vec<[f64; 3]>, f64) {
        let a = self.axis[y];
        let own = &self.fibers[y];
        let lo = own
            .iter()
            .map(|&f| points[f][0][a])
            .fold(f64::NEG_INFINITY, f64::max);
        let hi = own
            .iter()
            .map(|&f| points[f][points[f].len() - 1][a])
            .fold(f64::INFINITY, f64::min);
        let n = self.stations[y] - 1;
        let path = (0..=n)
            .map(|m| {
                let t = lo + (hi - lo) * m as f64 / n as f64;
                let sum = own
                    .iter()
                    .map(|&f| at_axial(&points[f], a, t))
                    .fold([0.0; 3], add);
                scale(sum, 1.0 / own.len() as f64)
            })
            .collect();
        (path, hi - lo)
    }

    /// The readings of a deformed state: (crimp_warp, crimp_weft), the cell sides (L_x, L_y)
    /// and the thickness.
    pub(super) fn measure(
        &self,
        points: &[Vec<[f64; 3]>],
        radius: &[f64],
        initial_span: &[f64],
    ) -> Shape {
        let mut crimp = [(0.0, 0usize); 2];
        let mut growth = [(0.0, 0usize); 2];
        for y in self.read_yarns() {
            let (path, span) = self.path(y, points);
            let k = self.axis[y];
            crimp[k].0 += path_crimp(&path, span);
            crimp[k].1 += 1;
            growth[k].0 += span - initial_span[y];
            growth[k].1 += 1;
        }
        let mean = |(s, n): (f64, usize)| if n > 0 { s / n as f64 } else { 0.0 };
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (p, r) in points.iter().zip(radius) {
            for x in p {
                lo = lo.min(x[2] - r);
                hi = hi.max(x[2] + r);
            }
        }
        Shape {
            crimp: [mean(crimp[0]), mean(crimp[1])],
            sides: [
                self.domain[0] + mean(growth[0]),
                self.domain[1] + mean(growth[1]),
            ],
            thickness: hi - lo,
        }
    }

    /// Each yarn's span (projected length) in the state `points`.
    pub(super) fn spans(&self, points: &[Vec<[f64; 3]>]) -> Vec<f64> {
        (0..self.fibers.len())
            .map(|y| {
                if self.fibers[y].is_empty() {
                    0.0
                } else {
                    self.path(y, points).1
                }
            })
            .collect()
    }

    /// Mean yarn tension of each direction (warp, weft) from each fiber end's outward force
    /// `end_force[f] = [low end, high end]`: per yarn the sum over its fibers, averaged over
    /// its two ends.
    fn tensions(&self, end_force: &[[f64; 2]]) -> [f64; 2] {
        let mut sum = [(0.0, 0usize); 2];
        for y in self.read_yarns() {
            let t: f64 = self.fibers[y]
                .iter()
                .map(|&f| 0.5 * (end_force[f][0] + end_force[f][1]))
                .sum();
            sum[self.axis[y]].0 += t;
            sum[self.axis[y]].1 += 1;
        }
        sum.map(|(s, n)| if n > 0 { s / n as f64 } else { 0.0 })
    }

    /// Share of a yarn's force carried by fiber `f`: its area over the yarn's fiber area.
    fn area_share(&self, fibers: &FiberSet, f: usize) -> f64 {
        let area = |g: usize| fibers.fibers[g].radius.powi(2);
        area(f) / self.fibers[self.yarn[f]].iter().map(|&g| area(g)).sum::<f64>()
    }
}

/// The shape readings of one state.
pub(super) struct Shape {
    pub crimp: [f64; 2],
    pub sides: [f64; 2],
    pub thickness: f64,
}

/// The point of the polyline `points` at axial coordinate t (index `a`), interpolated on the
/// chord that spans it (the end chords extended beyond the ends).
fn at_axial(points: &[[f64; 3]], a: usize, t: f64) -> [f64; 3] {
    let k = points
        .partition_point(|p| p[a] < t)
        .clamp(1, points.len() - 1);
    let (p, q) = (points[k - 1], points[k]);
    let d = q[a] - p[a];
    let w = if d != 0.0 { (t - p[a]) / d } else { 0.0 };
    add(p, scale(sub(q, p), w))
}

/// One equilibrium state: the current fiber points, the outward force at each fiber's ends
/// (low, high) and the solver iterations of the step.
struct State {
    points: Vec<Vec<[f64; 3]>>,
    end_force: Vec<[f64; 2]>,
    iterations: usize,
}

/// The run of either representation: a state per step (step 0 the unloaded one), and the
/// representation's own summary keys.
struct Run {
    states: Vec<State>,
    radius: Vec<f64>,
    out: StudyOutput,
}

impl WeaveTighten {
    /// The load value of the history at load factor λ: displacement (m) or force (N).
    fn load(&self, lambda: f64) -> f64 {
        lambda * self.displacement.or(self.force).unwrap_or(0.0)
    }

    /// History, summary and the deformed fiber file.
    fn report(&self, fibers: &FiberSet, cell: &Cell, mass: f64, run: Run) -> StudyOutput {
        let Run {
            states,
            radius,
            mut out,
        } = run;
        let initial_span = cell.spans(&states[0].points);
        out.history = History::new(&COLUMNS);
        let mut rows = Vec::new();
        let mut sides = cell.domain;
        for (k, s) in states.iter().enumerate() {
            let shape = cell.measure(&s.points, &radius, &initial_span);
            let tension = cell.tensions(&s.end_force);
            let density = mass / (shape.sides[0] * shape.sides[1]);
            sides = shape.sides;
            let row = vec![
                k as f64,
                self.load(k as f64 / self.steps as f64),
                shape.crimp[0],
                shape.crimp[1],
                density,
                tension[0],
                tension[1],
                shape.thickness,
                s.iterations as f64,
            ];
            out.history.push(row.clone());
            rows.push(row);
        }
        let (first, last) = (&rows[0], &rows[rows.len() - 1]);
        for (c, key) in COLUMNS.iter().enumerate().skip(2).take(6) {
            out.set(key, last[c]);
            out.set(&format!("initial_{key}"), first[c]);
        }
        out.set("load", last[1]);
        out.set("cell_x_m", sides[0]);
        out.set("cell_y_m", sides[1]);
        out.count("yarns", cell.yarns().count());
        out.count("fibers", fibers.fibers.len());
        let deformed = FiberSet {
            fibers: fibers
                .fibers
                .iter()
                .zip(&states[states.len() - 1].points)
                .map(|(f, p)| Fiber {
                    points: p.clone(),
                    ..f.clone()
                })
                .collect(),
        };
        // The format `[geometry] kind = "file"` reads (`geometry::write_fibers_json`'s).
        let json = serde_json::to_string(&deformed).expect("a fiber set encodes as JSON");
        out.files.push(("deformed_fibers.json".into(), json));
        out
    }
}

/// The line run: beams with contact and friction, Newton per load step.
fn run_line(
    case: &Case,
    fibers: &FiberSet,
    cell: &Cell,
    test: &WeaveTighten,
    recorder: &mut Recorder,
) -> Result<Run, StudyError> {
    let (model, state) = beam_model(&case.material, fibers)?;
    let mut loading = Loading::default();
    let mut ends = Vec::new();
    for (f, block) in model.fibers.iter().enumerate() {
        let y = cell.yarn[f];
        let axial = cell.axis[y];
        let across = 1 - axial;
        let pulled = test.yarns.pulls(cell.direction[y].expect("a yarn with fibers"));
        let side = cell.domain[axial];
        let hold = test.holding_stiffness.unwrap_or(
            1e-6 * block.material.youngs_modulus * block.section.area() / side,
        );
        let (first, last) = (block.nodes.start, block.nodes.end - 1);
        for (node, high) in [(first, false), (last, true)] {
            let d = model.node_dof[node];
            loading.fixed.extend([d + across, d + 2]);
            let seg = if high {
                block.segments.end - 1
            } else {
                block.segments.start
            };
            loading.fixed.push(model.twist_dof[seg]);
            let sign = if high { 1.0 } else { -1.0 };
            // The end's DOF, and for an end not moved: its applied force and holding spring.
            let end = match (pulled, test.displacement, test.force) {
                (true, Some(u), _) => {
                    loading.prescribed.push((d + axial, sign * u));
                    None
                }
                (true, None, Some(force)) => {
                    let applied = sign * force * cell.area_share(fibers, f);
                    loading.forces.push((d + axial, applied));
                    Some((applied, hold))
                }
                _ => Some((0.0, hold)),
            };
            if let Some((_, k)) = end {
                loading.springs.push((d + axial, k));
            }
            ends.push((f, high, d + axial, sign, end));
        }
    }
    let settings = case.contact.clone().expect("checked: [contact] given");
    let q0 = state.q.clone();
    let mut solver = Solver::new(model, state, loading, newton_settings(case));
    let contact = Contact::new(&solver.model, &solver.state, settings, Vec::new());
    solver = solver.with_contact(contact);
    let read = |s: &Solver, iterations: usize| {
        // A moved end: the grip's reaction ∇E; an end held by its spring: the force the yarn
        // carries there at equilibrium, the applied λF less the spring's k (q − q₀).
        let g = s.internal_forces().gradient;
        let mut end_force = vec![[0.0; 2]; s.model.fibers.len()];
        for &(f, high, d, sign, end) in &ends {
            end_force[f][high as usize] = sign
                * match end {
                    None => g[d],
                    Some((applied, k)) => s.lambda * applied - k * (s.state.q[d] - q0[d]),
                };
        }
        let points = s
            .model
            .fibers
            .iter()
            .map(|b| b.nodes.clone().map(|n| s.model.position(&s.state, n)).collect())
            .collect();
        State {
            points,
            end_force,
            iterations,
        }
    };
    let x0: Vec<[f64; 3]> = (0..solver.model.node_dof.len())
        .map(|n| solver.model.position(&solver.state, n))
        .collect();
    let mut states = vec![read(&solver, 0)];
    recorder.line(&solver)?;
    for k in 1..=test.steps {
        let target = k as f64 / test.steps as f64;
        let mut iterations = 0;
        loop {
            let r = solver.solve_to(target).map_err(|e| {
                StudyError::Solver(format!("weave_tighten load step {k}/{}: {e}", test.steps))
            })?;
            iterations += r.iterations;
            if (target - r.lambda).abs() <= 1e-12 {
                break;
            }
        }
        check_physical(&solver, &x0, k)?;
        let s = read(&solver, iterations);
        if s.end_force.iter().flatten().any(|v| !v.is_finite()) {
            return Err(StudyError::Solver(format!(
                "weave_tighten load step {k}: non-finite end forces"
            )));
        }
        states.push(s);
        recorder.line(&solver)?;
        recorder.progress(Phase::LoadStep, k, test.steps);
    }
    let mut out = StudyOutput::default();
    out.set("holding_force_n", solver.spring_force());
    out.count("newton_iterations", solver.iterations);
    let contact = solver.contact().expect("contact set above");
    out.count("contact_pairs", contact.pair_count());
    out.count("active_contacts", contact.active_contacts());
    let overlap = contact.largest_overlap(&solver.model, &solver.state);
    if overlap.is_finite() {
        out.set("largest_overlap_m", overlap);
    }
    out.count("segments", solver.model.segments.len());
    let radius = solver.model.fibers.iter().map(|b| b.section.radius).collect();
    Ok(Run {
        states,
        radius,
        out,
    })
}

/// The particle run: bonded sphere chains with granular contact and friction, each load step
/// solved to static equilibrium from the extrapolation of the last two.
fn run_particle(
    case: &Case,
    fibers: &FiberSet,
    cell: &Cell,
    test: &WeaveTighten,
    recorder: &mut Recorder,
) -> Result<Run, StudyError> {
    let mut model = build_chain_model(&case.material, &case.particle, fibers, false)?;
    let sys = &mut model.system;
    // Per held end sphere: (fiber, high end, particle, outward direction, moved by λ·u).
    let mut ends = Vec::new();
    let mut force_scale: f64 = 0.0;
    for (f, range) in model.fiber_ranges.iter().enumerate() {
        let y = cell.yarn[f];
        let axial = cell.axis[y];
        let pulled = test.yarns.pulls(cell.direction[y].expect("a yarn with fibers"));
        let e_a = case
            .material(&fibers.fibers[f].material)
            .map_or(0.0, |m| m.youngs_modulus)
            * PI
            * fibers.fibers[f].radius.powi(2);
        for (i, high) in [(range.start, false), (range.end - 1, true)] {
            let e = cell.outward(f, high);
            let held: Vec<[f64; 3]> = (0..3)
                .filter(|&k| k != axial || (pulled && test.displacement.is_some()))
                .map(|k| Constraint::AXES[k])
                .collect();
            let mut spin = [0.0; 3];
            spin[axial] = 1.0;
            sys.constrain(
                &[i],
                Constraint {
                    fixed_translation: held,
                    fixed_rotation: vec![spin],
                    ..Constraint::default()
                },
            );
            if pulled {
                if let Some(force) = test.force {
                    sys.external_forces
                        .push((i, scale(e, force * cell.area_share(fibers, f))));
                }
            }
            ends.push((f, high, i, e, pulled && test.displacement.is_some()));
        }
        // Linear estimate of an end force: E A × the end's displacement over the cell side.
        force_scale = force_scale.max(match (test.displacement, test.force) {
            (Some(u), _) => e_a * u.abs() / cell.domain[axial],
            (None, Some(force)) => force.abs() * cell.area_share(fibers, f),
            _ => 0.0,
        });
    }
    let options = RelaxOptions {
        tolerance: case.particle.equilibrium_tolerance,
        force_scale: force_scale / test.steps as f64,
        length_scale: model.spacing.iter().cloned().fold(f64::MAX, f64::min),
        max_steps: case.particle.max_relaxation_steps,
    };
    let x0 = sys.particles.position.clone();
    let ranges = model.fiber_ranges.clone();
    let read = |sys: &crate::particle::system::ParticleSystem, iterations: usize| {
        let p = &sys.particles;
        let mut end_force = vec![[0.0; 2]; ranges.len()];
        for &(f, high, i, e, _) in &ends {
            // The internal force on the end sphere, without the applied one, against the pull.
            let applied = sys
                .external_forces
                .iter()
                .filter(|(j, _)| *j == i)
                .fold([0.0; 3], |s, (_, v)| add(s, *v));
            let internal = sub(p.force[i], applied);
            end_force[f][high as usize] = -crate::math::vector::dot(internal, e);
        }
        State {
            points: ranges.iter().map(|r| p.position[r.clone()].to_vec()).collect(),
            end_force,
            iterations,
        }
    };
    if sys.contacts.is_some() {
        sys.hold_friction_reference();
    }
    sys.compute_forces(false);
    let mut states = vec![read(sys, 0)];
    let applied: Vec<(usize, [f64; 3])> = sys.external_forces.clone();
    let mut previous = x0.clone();
    recorder.particles(sys)?;
    for k in 1..=test.steps {
        let lambda = k as f64 / test.steps as f64;
        let current = sys.particles.position.clone();
        for (x, (c, p)) in sys
            .particles
            .position
            .iter_mut()
            .zip(current.iter().zip(&previous))
        {
            *x = add(*c, sub(*c, *p));
        }
        previous = current;
        for &(_, _, i, e, moved) in &ends {
            if moved {
                sys.particles.position[i] =
                    add(x0[i], scale(e, lambda * test.displacement.unwrap_or(0.0)));
            } else {
                // Held transversally at the initial position; free along the axis.
                let a = e.iter().position(|c| *c != 0.0).expect("a unit axis");
                let mut x = x0[i];
                x[a] = sys.particles.position[i][a];
                sys.particles.position[i] = x;
            }
        }
        sys.external_forces = applied
            .iter()
            .map(|&(i, f)| (i, scale(f, lambda)))
            .collect();
        let report = sys.solve_static(&options).map_err(|m| {
            StudyError::Solver(format!("weave_tighten load step {k}/{}: {m}", test.steps))
        })?;
        sys.commit_friction();
        let s = read(sys, report.steps);
        if s.end_force.iter().flatten().any(|v| !v.is_finite()) {
            return Err(StudyError::Solver(format!(
                "weave_tighten load step {k}: non-finite state"
            )));
        }
        states.push(s);
        recorder.particles(sys)?;
        recorder.progress(Phase::LoadStep, k, test.steps);
    }
    let mut out = StudyOutput::default();
    out.count(
        "relaxation_steps",
        states.iter().map(|s| s.iterations).sum::<usize>(),
    );
    out.count("active_contacts", sys.active_contacts());
    out.count("particles", sys.particles.len());
    out.count("bonds", sys.bonds.len());
    let radius = ranges
        .iter()
        .map(|r| sys.particles.radius[r.start])
        .collect();
    Ok(Run {
        states,
        radius,
        out,
    })
}
