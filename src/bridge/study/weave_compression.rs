//! `[test] kind = "weave_compression"`: a weave (or any fiber set) pressed between two rigid
//! planes (platens), through the thickness or in plane, to a final platen separation or to a
//! platen pressure, on either representation: lines (implicit quasi-static Newton, fiber–fiber
//! contact and friction of `[contact]`, the platens as rigid `Obstacle::Plane`s) or particles
//! (static equilibrium of the bonded spheres with granular contacts and plane walls,
//! [`crate::particle::wall`]). In plane the whole cell is shortened: platens on the warp ends
//! (lines grip them), the crossing yarns' ends carried affinely with them, the thickness held by
//! two confinement platens (a frictionless guide on both representations), fixed or a clamp at
//! `confinement_pressure`. The compaction curve — thickness, pressure, fiber volume fraction, the
//! contacts and (for a weave) the crimp per step — and the deformed fibers as a fiber file.

use super::line_steps::{contact_settings, newton_settings, solver_error};
use super::record::{Phase, Recorder};
use super::weave_tighten::Cell as YarnCell;
use super::{check_steps, exactly_one, require_contact, Study, TestKeys};
use crate::bridge::case::{positive, Case, CaseError, Representation};
use crate::bridge::convert::export_lammps::LammpsRun;
use crate::bridge::convert::particle_model::build_chain_model;
use crate::bridge::convert::to_line::beam_model;
use crate::bridge::geometry::{fibers_json, Fiber, FiberSet};
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::line::contact::interaction::{Contact, Touching};
use crate::line::contact::segment_obstacle::Obstacle;
use crate::line::solver::{Checkpoint, Loading, Solver};
use crate::particle::granular::NormalSpring;
use crate::particle::relax::RelaxOptions;
use crate::particle::settings::ContactModel;
use crate::particle::state::Constraint;
use crate::particle::system::ParticleSystem;
use crate::math::vector::unit;
use crate::particle::wall::{platens, wall_normal_force};
use serde::Deserialize;
use std::collections::HashSet;
use std::path::Path;

/// Which way the platens press.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressDirection {
    /// Platens normal to z (the fabric's thickness).
    #[default]
    ThroughThickness,
    /// Platens normal to x (along the warp yarns), the cell shortened as a whole between two
    /// fixed confinement platens normal to z.
    InPlane,
}

impl PressDirection {
    /// The axis of the platen normal: z (2) or x (0).
    pub fn axis(self) -> usize {
        match self {
            PressDirection::ThroughThickness => 2,
            PressDirection::InPlane => 0,
        }
    }

    /// The directions in which the fiber ends are held: through the thickness x, y (parallel
    /// to the platens; the weave flattens freely); in plane y and z (the ends stay at their
    /// height on the cell faces, where the symmetric confinement keeps a periodic fabric's
    /// yarns: without it a pushed yarn end is free to flip through the thickness).
    pub fn held_axes(self) -> &'static [usize] {
        match self {
            PressDirection::ThroughThickness => &[0, 1],
            PressDirection::InPlane => &[1, 2],
        }
    }

    fn name(self) -> &'static str {
        match self {
            PressDirection::ThroughThickness => "through_thickness",
            PressDirection::InPlane => "in_plane",
        }
    }

    /// The key of the final platen separation in this direction.
    fn separation_key(self) -> &'static str {
        match self {
            PressDirection::ThroughThickness => "final_thickness",
            PressDirection::InPlane => "final_length",
        }
    }
}

/// `[test] kind = "weave_compression"`: exactly one of the final platen separation
/// (`final_thickness` through the thickness, `final_length` in plane, m) and `pressure` (the
/// mean normal stress on the platen's projected area of the cell at the last step, Pa), reached
/// in `steps` equal increments of separation or of pressure.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeaveCompression {
    #[serde(default)]
    pub direction: PressDirection,
    #[serde(default)]
    pub final_thickness: Option<f64>,
    /// In plane: the x-platen separation (the cell's length along the warp) at the last step.
    #[serde(default)]
    pub final_length: Option<f64>,
    #[serde(default)]
    pub pressure: Option<f64>,
    /// In plane: the clamp's pressure (Pa) on the confinement platens, held at every step (the
    /// platens close or open until their mean normal force over the cell's current length ×
    /// width is this); without it the confinement gap is fixed.
    #[serde(default)]
    pub confinement_pressure: Option<f64>,
    /// In plane: the largest penetration of a fiber's surface (a sphere's, on particles) into
    /// the confinement guide at every converged trial, as a fraction of its radius (default
    /// [`GUIDE_PENETRATION`]): the guide's contact stiffness is raised until it holds
    /// ([`Guide`]), so the guide holds the thickness, not the penalty law.
    #[serde(default)]
    pub guide_penetration: Option<f64>,
    pub steps: usize,
    /// Lines: stiffness (N/m) of the weak spring on each free position DOF of every node, holding
    /// it over each load step against the rigid-body motions no support removes; default
    /// 1e-6 E A / (L n) (L the longest fiber, n its node count: 1e-6 E A / L over a whole fiber,
    /// whatever its discretisation). Their force is reported as `holding_force_n`.
    #[serde(default)]
    pub holding_stiffness: Option<f64>,
}

impl TestKeys for WeaveCompression {
    const KIND: &'static str = "weave_compression";
    const TABLES: &'static [&'static str] = &["line", "contact", "particle"];
    const LOAD: &'static str = "test.pressure";
}

impl Study for WeaveCompression {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        let (own, other) = match self.direction {
            PressDirection::ThroughThickness => (self.final_thickness, self.final_length),
            PressDirection::InPlane => (self.final_length, self.final_thickness),
        };
        if other.is_some() {
            let (wrong, fix) = match self.direction {
                PressDirection::ThroughThickness => (
                    "test.final_length",
                    "is the cell's final length of an in-plane press (direction = \"in_plane\"): \
                     through the thickness give test.final_thickness",
                ),
                PressDirection::InPlane => (
                    "test.final_thickness",
                    "is the final separation of a through-thickness press: in plane the platens \
                     shorten the cell along the warp (the confinement holds the thickness), give \
                     test.final_length",
                ),
            };
            return Err(CaseError::new(path, wrong, fix.into()));
        }
        exactly_one(
            path,
            (self.direction.separation_key(), own),
            ("pressure", self.pressure),
            "m, the final platen separation; Pa, the final platen pressure",
            |key, v| positive(path, key, v),
        )?;
        if let Some(k) = self.holding_stiffness {
            positive(path, "test.holding_stiffness", k)?;
        }
        if let Some(p) = self.confinement_pressure {
            if self.direction != PressDirection::InPlane {
                return Err(CaseError::new(
                    path,
                    "test.confinement_pressure",
                    "is the clamp of an in-plane press (direction = \"in_plane\"), whose \
                     confinement platens hold the thickness: through the thickness the platens \
                     themselves press the cell, give test.pressure or test.final_thickness"
                        .into(),
                ));
            }
            positive(path, "test.confinement_pressure", p)?;
        }
        if let Some(f) = self.guide_penetration {
            if self.direction != PressDirection::InPlane {
                return Err(CaseError::new(
                    path,
                    "test.guide_penetration",
                    "is the bound on the confinement guide's penetration of the in-plane press \
                     (direction = \"in_plane\"): through the thickness the platens press the \
                     cell themselves, remove it"
                        .into(),
                ));
            }
            if !(f > 0.0 && f < 1.0) {
                return Err(CaseError::new(
                    path,
                    "test.guide_penetration",
                    format!(
                        "must be a fraction of the fiber radius between 0 and 1 (exclusive), \
                         got {f}: e.g. {GUIDE_PENETRATION}"
                    ),
                ));
            }
        }
        match case.representation {
            Representation::Line => require_contact(case, path),
            Representation::Particle => {
                if self.holding_stiffness.is_some() {
                    return Err(CaseError::new(
                        path,
                        "test.holding_stiffness",
                        "is used by the line representation only (the particle relaxation needs \
                         no holding springs): remove it"
                            .into(),
                    ));
                }
                if case.particle.contact.model == ContactModel::None {
                    return Err(CaseError::new(
                        path,
                        "particle.contact.model",
                        "the weave_compression test needs granular contacts between the spheres \
                         and with the platens: set particle.contact.model = \"hertz\" or \"hooke\""
                            .into(),
                    ));
                }
                Ok(())
            }
        }
    }

    fn steps(&self) -> usize {
        self.steps
    }

    /// The through-thickness press by displacement (damped dynamics between moving platens in
    /// LAMMPS); a pressure-controlled press is refused (LAMMPS has no closure search), and so
    /// is the in-plane compaction (the deck does not carry the crossing yarns' ends).
    fn lammps_run(&self, case: &Case, fibers: &FiberSet) -> Result<Option<LammpsRun>, StudyError> {
        if self.direction == PressDirection::InPlane {
            return Err(StudyError::Input(
                "export-lammps scripts the through-thickness weave_compression only (the \
                 in-plane compaction moves the crossing yarns' ends with the platens, which the \
                 deck does not script): use direction = \"through_thickness\""
                    .into(),
            ));
        }
        let Some(final_thickness) = self.final_thickness else {
            return Err(StudyError::Input(
                "export-lammps scripts weave_compression by displacement only: give \
                 test.final_thickness instead of test.pressure"
                    .into(),
            ));
        };
        let cell = Cell::of(case, fibers, self.direction)?;
        Ok(Some(LammpsRun::Compression {
            axis: cell.axis,
            held: self.direction.held_axes(),
            final_thickness,
            steps: self.steps,
            area: cell.area,
        }))
    }

    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let cell = Cell::of(case, fibers, self.direction)?;
        // The crimp reader of a generated weave with continuous yarns (a cut yarn has no path).
        let yarns = case.weave().and_then(|l| YarnCell::of(l, fibers).ok());
        let yarns = yarns.as_ref();
        let mut out = match case.representation {
            Representation::Line => {
                let mut press = LinePress::new(case, fibers, self, &cell)?;
                let mut out = compress(&mut press, self, &cell, yarns, recorder)?;
                out.count("segments", press.solver().model.segments.len());
                out.count("unknowns", press.solver().free_dofs());
                out.count("newton_iterations", press.solver().iterations);
                out.set("holding_force_n", press.solver().spring_force());
                let contact = press.solver().contact().expect("built with contact");
                out.count("contact_pairs", contact.pair_count());
                out.count("tangent_nonzeros", press.solver().tangent_nonzeros());
                let times = press.solver().times();
                out.count("tangent_assemblies", times.tangent_assemblies);
                out.count("pair_searches", times.pair_searches);
                out.count("linear_solves", times.linear_solves);
                out.count("block_preconditioned_solves", times.block_preconditioned_solves);
                out.count("shifted_block_factors", times.shifted_block_factors);
                out.count("lu_solves", times.lu_solves);
                out.count("shifted_solves", times.shifted_solves);
                if let Some(guide) = press.guide {
                    out.set("guide_stiffness_n_per_m2", guide.stiffness);
                    out.count("guide_stiffenings", guide.raises);
                }
                out
            }
            Representation::Particle => {
                let mut press = ParticlePress::new(case, fibers, self, &cell)?;
                let mut out = compress(&mut press, self, &cell, yarns, recorder)?;
                out.count("particles", press.system.particles.len());
                out.count("unknowns", 6 * press.system.particles.len());
                out.count("bonds", press.system.bonds.len());
                out.count("relaxation_steps", press.relaxation_steps);
                if let Some(guide) = press.guide {
                    out.set("guide_normal_stiffness", guide.stiffness);
                    out.count("guide_stiffenings", guide.raises);
                }
                out
            }
        };
        out.set("platen_area_m2", cell.area);
        out.set("fiber_volume_m3", cell.fiber_volume);
        out.summary
            .insert("direction".into(), self.direction.name().into());
        Ok(out)
    }
}

/// What the platens press: the fibers' extent along the platen normal (their surfaces, not the
/// centrelines), the platen's projected area of the cell and the fiber volume.
#[derive(Debug, Clone)]
pub struct Cell {
    pub axis: usize,
    /// Lowest and highest fiber surface along the axis (m).
    pub lower: f64,
    pub upper: f64,
    /// Projected area of the cell on a platen (m²): L_x L_y through the thickness, L_y × the
    /// initial thickness t_z in plane; L_x, L_y the weave's domain (else the extent of the
    /// fibers' surfaces), t_z the fibers' surface extent along z.
    pub area: f64,
    /// Σ π r² × arc length of the fibers (m³).
    pub fiber_volume: f64,
    /// The fibers' surface extent (lowest, highest) along x, y, z (m): the platens' outline.
    pub extent: [(f64, f64); 3],
    /// Yarn of each fiber, for a generated weave.
    pub yarn_of_fiber: Option<Vec<usize>>,
    /// In plane: the cell's width L_y (m), the confinement platens' other side.
    pub width: f64,
    /// In plane, per fiber: carried with the platens (neither end within one radius of an
    /// x-platen: a crossing yarn, whose ends the platens do not reach); empty through the
    /// thickness.
    pub carried: Vec<bool>,
}

impl Cell {
    pub fn of(case: &Case, fibers: &FiberSet, direction: PressDirection) -> Result<Cell, StudyError> {
        if fibers.fibers.is_empty() {
            return Err(StudyError::Input(
                "the weave_compression test needs fibers in [geometry]".into(),
            ));
        }
        let axis = direction.axis();
        let surface = |c: usize| {
            let lo = fibers
                .fibers
                .iter()
                .flat_map(|f| f.points.iter().map(move |p| p[c] - f.radius))
                .fold(f64::INFINITY, f64::min);
            let hi = fibers
                .fibers
                .iter()
                .flat_map(|f| f.points.iter().map(move |p| p[c] + f.radius))
                .fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        };
        let layout = case.weave();
        let in_plane = |c: usize| match layout {
            Some(l) => l.domain[c],
            None => {
                let (lo, hi) = surface(c);
                hi - lo
            }
        };
        let (lower, upper) = surface(axis);
        let (z_lo, z_hi) = surface(2);
        let area = match direction {
            PressDirection::ThroughThickness => in_plane(0) * in_plane(1),
            PressDirection::InPlane => in_plane(1) * (z_hi - z_lo),
        };
        if !(area > 0.0) {
            return Err(StudyError::Input(format!(
                "the fibers span no area parallel to the platens ({area:e} m²): the \
                 weave_compression test presses a layer of fibers ({} direction)",
                direction.name()
            )));
        }
        let fiber_volume = fibers
            .fibers
            .iter()
            .map(|f| std::f64::consts::PI * f.radius * f.radius * f.length())
            .sum();
        let on_platen = |x: f64, r: f64| x - r <= lower + r || x + r >= upper - r;
        let carried = match direction {
            PressDirection::ThroughThickness => Vec::new(),
            PressDirection::InPlane => fibers
                .fibers
                .iter()
                .map(|f| {
                    let ends = [f.points[0], f.points[f.points.len() - 1]];
                    !ends.iter().any(|p| on_platen(p[axis], f.radius))
                })
                .collect(),
        };
        Ok(Cell {
            extent: [surface(0), surface(1), surface(2)],
            axis,
            lower,
            upper,
            area,
            fiber_volume,
            yarn_of_fiber: layout.map(|l| l.yarn_of_fiber.clone()),
            width: in_plane(1),
            carried,
        })
    }

    /// The outline of a platen with `normal` (a coordinate axis, either sign) whose plane
    /// passes through `point`: the rectangle of the cell's extent in the two other directions.
    fn platen_outline(&self, normal: [f64; 3], point: [f64; 3]) -> [[f64; 3]; 4] {
        let axis = (0..3)
            .max_by(|&i, &j| normal[i].abs().total_cmp(&normal[j].abs()))
            .expect("three axes");
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        let corner = |u: f64, v: f64| {
            let mut p = [0.0; 3];
            p[axis] = point[axis];
            p[b] = u;
            p[c] = v;
            p
        };
        let ((b0, b1), (c0, c1)) = (self.extent[b], self.extent[c]);
        [corner(b0, c0), corner(b1, c0), corner(b1, c1), corner(b0, c1)]
    }

    /// Fiber volume / (area × separation).
    pub fn volume_fraction(&self, separation: f64) -> f64 {
        self.fiber_volume / (self.area * separation)
    }
}

/// The state of one representation between the platens.
struct Reading {
    /// Mean normal force of the two platens on the fibers (N).
    platen_force: f64,
    /// In plane: mean normal force of the two confinement platens (N); 0 through the thickness.
    confinement_force: f64,
    /// In plane: the deepest penetration of a fiber's surface into the confinement platens, as a
    /// fraction of its radius ([`guide_depth`]); 0 through the thickness.
    guide_penetration: f64,
    fiber_contacts: usize,
    platen_contacts: usize,
    /// Newton iterations or relaxation steps of the step.
    iterations: usize,
    /// The clamp's pressure jumped across its target at one gap (a snap): this state is the
    /// trial nearest the target ([`hold_clamp`]).
    clamp_jump: bool,
}

/// A representation pressed by two platens: it solves a closure increment from its saved
/// state and reads the platen forces.
trait Press {
    type Saved;
    /// The platen separation before any closure (m).
    fn initial_separation(&self) -> f64;
    fn save(&self) -> Self::Saved;
    fn restore(&mut self, saved: &Self::Saved);
    /// Moves each platen by `closure`/2 toward the other (in plane also each confinement platen
    /// by `clamp`/2, negative: apart) and solves static equilibrium: one trial.
    fn press_once(&mut self, closure: f64, clamp: f64) -> Result<Reading, StudyError>;
    /// Newton iterations or relaxation steps so far.
    fn work(&self) -> usize;
    /// The in-plane press's confinement guide ([`Guide`]); none through the thickness.
    fn guide(&mut self) -> Option<&mut Guide>;
    /// m of the guide's contact law F ∝ k δ^m.
    fn guide_exponent(&self) -> f64;
    /// Gives the guide its stiffness ([`Guide::stiffness`]) and returns to `saved`.
    fn stiffen_guide(&mut self, saved: &Self::Saved);

    /// Solves the trial ([`Press::press_once`]); in plane, while a fiber ends deeper in the
    /// confinement guide than its bound ([`Guide`]), stiffens the guide and solves the trial
    /// again from its start.
    fn press(&mut self, closure: f64, clamp: f64) -> Result<Reading, StudyError> {
        let before = self.work();
        let start = self.guide().is_some().then(|| self.save());
        let mut raises = 0;
        loop {
            let reading = self.press_once(closure, clamp)?;
            let Some(start) = start.as_ref() else {
                return Ok(reading);
            };
            let (exponent, work) = (self.guide_exponent(), self.work());
            let guide = self.guide().expect("a guide");
            let depth = reading.guide_penetration;
            if depth <= guide.fraction {
                return Ok(Reading {
                    iterations: work - before,
                    ..reading
                });
            }
            guide.raise(depth, raises, exponent)?;
            raises += 1;
            self.stiffen_guide(start);
        }
    }
    /// In plane: the separation of the confinement platens (m); 0 through the thickness.
    fn confinement_gap(&self) -> f64;
    /// The frames of the current state: the fibers and the platens' outlines.
    fn frame(&self, recorder: &mut Recorder, cell: &Cell) -> Result<(), StudyError>;
    /// The current fibers (centrelines, radii, materials) as a fiber set.
    fn deformed(&self) -> FiberSet;
}

/// Largest relative miss of the platen pressure of a pressure-controlled step.
pub const PRESSURE_TOLERANCE: f64 = 1e-3;

/// Most closure trials of one pressure-controlled step.
const MAX_TRIALS: usize = 40;

/// Steps the press: in `steps` equal separation increments to `final_thickness`, or in equal
/// pressure increments to `pressure` — each step's closure found from the last converged state
/// by regula falsi (Illinois) on the platen pressure, bracketed by doubling, to
/// [`PRESSURE_TOLERANCE`]. Records the history rows, frames and the summary.
fn compress<P: Press>(
    press: &mut P,
    t: &WeaveCompression,
    cell: &Cell,
    yarns: Option<&YarnCell>,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let h0 = press.initial_separation();
    let final_separation = t.final_thickness.or(t.final_length);
    if let Some(h) = final_separation {
        if h >= h0 {
            return Err(StudyError::Input(format!(
                "test.{} = {h:e} m does not compress the fibers: the platens start {h0:e} m \
                 apart (the fibers' surfaces): give a smaller value",
                t.direction.separation_key()
            )));
        }
    }
    let in_plane = t.direction == PressDirection::InPlane;
    let mut columns = vec![
        "step",
        "closure_m",
        "thickness_m",
        "pressure_pa",
        "fiber_volume_fraction",
        "fiber_contacts",
        "platen_contacts",
        "platen_force_n",
        "iterations",
    ];
    if in_plane {
        columns.extend(["confinement_pressure_pa", "confinement_gap_m", "guide_penetration"]);
    }
    if yarns.is_some() {
        columns.extend(["crimp_warp", "crimp_weft", "fabric_thickness_m"]);
    }
    // The yarns' crimp and the fibers' z extent of the current state (a generated weave).
    let radius: Vec<f64> = press.deformed().fibers.iter().map(|f| f.radius).collect();
    let points = |press: &P| -> Vec<Vec<[f64; 3]>> {
        press.deformed().fibers.into_iter().map(|f| f.points).collect()
    };
    let initial_span = yarns.map(|y| y.spans(&points(press)));
    let shape = |press: &P| {
        yarns.zip(initial_span.as_ref()).map(|(y, span)| {
            let s = y.measure(&points(press), &radius, span);
            [s.crimp[0], s.crimp[1], s.thickness]
        })
    };
    let extras = |(confinement, depth): (f64, f64), gap: f64, h: f64, shape: Option<[f64; 3]>| {
        let mut row = Vec::new();
        if in_plane {
            row.extend([confinement / (h * cell.width), gap, depth]);
        }
        row.extend(shape.into_iter().flatten());
        row
    };
    let clamp = t.confinement_pressure;
    // The clamp presses the stack first (no closure: row 0 is the clamped cell), then holds its
    // pressure at every step.
    let clamp_limit = cell.extent[2].1 - cell.extent[2].0;
    let mut start = None;
    if let Some(target) = clamp {
        let saved = press.save();
        start = Some(hold_clamp(
            press,
            &saved,
            (0.0, h0),
            (target, cell.width),
            (Some((0.0, -target)), CLAMP_SCALE * clamp_limit, clamp_limit),
            0,
        )?);
    }
    let initial_shape = shape(press);
    let mut history = History::new(&columns);
    let mut row = vec![0.0, 0.0, h0, 0.0, cell.volume_fraction(h0), 0.0, 0.0, 0.0, 0.0];
    if let Some(r) = &start {
        row[3] = r.platen_force / cell.area;
        row[5..9].copy_from_slice(&[
            r.fiber_contacts as f64,
            r.platen_contacts as f64,
            r.platen_force,
            r.iterations as f64,
        ]);
    }
    let confinement = start
        .as_ref()
        .map_or((0.0, 0.0), |r| (r.confinement_force, r.guide_penetration));
    row.extend(extras(confinement, press.confinement_gap(), h0, initial_shape));
    history.push(row);
    press.frame(recorder, cell)?;
    let mut closure = 0.0;
    let mut last = None;
    let mut previous_increment: Option<f64> = None;
    // The clamp's move over the last step: the first trial of the next.
    let mut clamp_move = 0.0;
    let mut clamp_jumps = start.as_ref().map_or(0, |r| r.clamp_jump as usize);
    for k in 1..=t.steps {
        let saved = press.save();
        let gap = press.confinement_gap();
        // One trial of the step from the saved state: the platens closed by `increment`, and
        // the clamp (if any) moved to its pressure over the shortened cell.
        let stage = |press: &mut P, increment: f64| match clamp {
            None => {
                press.restore(&saved);
                press.press(increment, 0.0)
            }
            Some(target) => hold_clamp(
                press,
                &saved,
                (increment, h0 - closure - increment),
                (target, cell.width),
                (None, clamp_move, CLAMP_SCALE * clamp_limit),
                k,
            ),
        };
        let reading = match (final_separation, t.pressure) {
            (Some(h), _) => {
                let next = (h0 - h) * k as f64 / t.steps as f64;
                let r = stage(press, next - closure)?;
                closure = next;
                r
            }
            (None, Some(p)) => {
                let target = p * k as f64 / t.steps as f64;
                let separation = h0 - closure;
                let guess = previous_increment.unwrap_or(0.02 * h0);
                let mut eval = |x: f64| {
                    let r = stage(press, x)?;
                    Ok((r.platen_force / cell.area - target, r))
                };
                let tolerance = PRESSURE_TOLERANCE * target;
                let found = find_root(
                    &mut eval,
                    Some((0.0, -target)),
                    guess,
                    guess.min(0.5 * separation),
                    separation,
                    tolerance,
                )?;
                let (increment, r) = found.map_err(|u| {
                    StudyError::Input(format!(
                        "load step {k}: the platen pressure {target:.4e} Pa was not reached \
                         within {MAX_TRIALS} closure trials (last bracket {lo:.4e} … {hi:?} m \
                         of closure): lower test.pressure or raise test.steps",
                        lo = u.lo.unwrap_or(0.0),
                        hi = u.hi
                    ))
                })?;
                closure += increment;
                previous_increment = Some(increment);
                r
            }
            (None, None) => unreachable!("checked: one of final_thickness and pressure"),
        };
        clamp_move = gap - press.confinement_gap();
        clamp_jumps += reading.clamp_jump as usize;
        let h = h0 - closure;
        let pressure = reading.platen_force / cell.area;
        if !(pressure.is_finite() && h > 0.0) {
            return Err(StudyError::Solver(format!(
                "non-finite platen pressure at step {k}"
            )));
        }
        let mut row = vec![
            k as f64,
            closure,
            h,
            pressure,
            cell.volume_fraction(h),
            reading.fiber_contacts as f64,
            reading.platen_contacts as f64,
            reading.platen_force,
            reading.iterations as f64,
        ];
        let now = shape(press);
        let confinement = (reading.confinement_force, reading.guide_penetration);
        row.extend(extras(confinement, press.confinement_gap(), h, now));
        history.push(row);
        press.frame(recorder, cell)?;
        recorder.progress(Phase::LoadStep, k, t.steps);
        last = Some((h, pressure, reading, now));
    }
    let (h, pressure, reading, final_shape) = last.expect("at least one step");
    let mut out = StudyOutput::default();
    if in_plane {
        out.set(
            "confinement_pressure_pa",
            reading.confinement_force / (h * cell.width),
        );
        out.set("confinement_gap_m", press.confinement_gap());
        out.set("guide_penetration", reading.guide_penetration);
        if clamp.is_some() {
            out.count("clamp_jumps", clamp_jumps);
        }
    }
    if let (Some(a), Some(b)) = (initial_shape, final_shape) {
        for (c, key) in ["crimp_warp", "crimp_weft", "fabric_thickness_m"].iter().enumerate() {
            out.set(&format!("initial_{key}"), a[c]);
            out.set(key, b[c]);
        }
    }
    out.set("initial_thickness_m", h0);
    out.set("final_thickness_m", h);
    out.set("final_pressure_pa", pressure);
    out.set("final_fiber_volume_fraction", cell.volume_fraction(h));
    out.set("initial_fiber_volume_fraction", cell.volume_fraction(h0));
    out.set("platen_force_n", reading.platen_force);
    out.count("fiber_contacts", reading.fiber_contacts);
    out.count("platen_contacts", reading.platen_contacts);
    out.history = history;
    let deformed = press.deformed();
    out.files.push((
        "deformed_fibers.json".into(),
        fibers_json(&deformed).map_err(|e| StudyError::Output(e.to_string()))?,
    ));
    if let Some(yarns) = &cell.yarn_of_fiber {
        let mut text = String::from("fiber,yarn\n");
        for (f, y) in yarns.iter().enumerate() {
            text.push_str(&format!("{f},{y}\n"));
        }
        out.files.push(("deformed_yarns.csv".into(), text));
    }
    Ok(out)
}

/// Largest relative miss of the clamp's pressure (`confinement_pressure`) at a step: coarser
/// than [`PRESSURE_TOLERANCE`] because the clamp is a rigid platen moved in displacement — a
/// shortened fabric between it has several equilibria at one gap (warps bowing onto the clamp
/// or into the crossings, friction), and its pressure jumps between them by a few per cent.
pub const CLAMP_TOLERANCE: f64 = 5e-2;

/// First bracketing step of the clamp's move, as a share of the cell's initial thickness.
const CLAMP_SCALE: f64 = 1e-3;

/// The clamp of an in-plane press held at its pressure: from `saved`, the platens closed by
/// `closure` = (increment, the separation h after it), the confinement platens moved until
/// their mean normal force over the cell's current length × width, h L_y (`target` = (P,
/// L_y)), is P to [`CLAMP_TOLERANCE`] ([`find_root`] on the clamp's closure; `search` = (known
/// point, first trial, bracketing scale)).
fn hold_clamp<P: Press>(
    press: &mut P,
    saved: &P::Saved,
    (increment, h): (f64, f64),
    (target, width): (f64, f64),
    (start, first, scale): (Option<(f64, f64)>, f64, f64),
    step: usize,
) -> Result<Reading, StudyError> {
    press.restore(saved);
    let limit = press.confinement_gap();
    let mut eval = |c: f64| {
        press.restore(saved);
        let r = press.press(increment, c)?;
        Ok((r.confinement_force / (h * width) - target, r))
    };
    match find_root(&mut eval, start, first, scale, limit, CLAMP_TOLERANCE * target)? {
        Ok((_, r)) => Ok(r),
        // The pressure jumps across the target at one gap: a clamp moved in displacement has
        // no state at the target; keep the trial nearest it (its pressure is recorded).
        Err(Unreached {
            jump: true,
            best: Some(x),
            ..
        }) => {
            let r = eval(x)?.1;
            Ok(Reading {
                clamp_jump: true,
                ..r
            })
        }
        Err(u) => Err(StudyError::Input(format!(
            "load step {step}: the confinement pressure {target:.4e} Pa was not held within \
             {MAX_TRIALS} trials of the clamp (last bracket {:?} … {:?} m of its closure): \
             lower test.confinement_pressure or raise test.steps",
            u.lo, u.hi
        ))),
    }
}

/// A root of an increasing miss m(x) (a platen pressure less its target, Pa) to |m| ≤
/// `tolerance`. `eval` solves a trial x (a closure from a saved state); a trial whose solve
/// fails counts as past the root. From `start` (a point whose miss is known without a solve,
/// if any) and a first trial `first`, the root is bracketed by steps from the last trial that
/// double from `scale` (toward `limit`, the largest x, never past halfway to it), then refined
/// by regula falsi with the Illinois modification (Dowell & Jarratt, BIT 11, 168 (1971)).
/// Returns x and its reading with the iterations of every trial, or the bracket reached.
fn find_root(
    eval: &mut dyn FnMut(f64) -> Result<(f64, Reading), StudyError>,
    start: Option<(f64, f64)>,
    first: f64,
    scale: f64,
    limit: f64,
    tolerance: f64,
) -> Result<Result<(f64, Reading), Unreached>, StudyError> {
    // Bracket ends: (x, miss) below the root; (x, miss, or None for a failed solve) above it.
    let (mut lo, mut hi) = match start {
        Some((x, m)) if m < 0.0 => (Some((x, m)), None),
        Some((x, m)) => (None, Some((x, Some(m)))),
        None => (None, None),
    };
    let mut trial = first.min(0.5 * limit);
    let mut step = scale;
    let mut side = 0i8;
    // Newton iterations or relaxation steps of every trial.
    let mut work = 0;
    // The trial nearest the root: (x, |miss|).
    let mut best: Option<(f64, f64)> = None;
    for _ in 0..MAX_TRIALS {
        match eval(trial) {
            Ok((m, r)) => {
                work += r.iterations;
                if best.is_none_or(|(_, b)| m.abs() < b) {
                    best = Some((trial, m.abs()));
                }
                if m.abs() <= tolerance {
                    let r = Reading {
                        iterations: work,
                        ..r
                    };
                    return Ok(Ok((trial, r)));
                }
                if m < 0.0 {
                    if side == -1 {
                        if let Some((_, Some(fh))) = hi.as_mut() {
                            *fh *= 0.5;
                        }
                    }
                    lo = Some((trial, m));
                    side = -1;
                } else {
                    if side == 1 {
                        if let Some(l) = lo.as_mut() {
                            l.1 *= 0.5;
                        }
                    }
                    hi = Some((trial, Some(m)));
                    side = 1;
                }
            }
            Err(e) => match lo {
                Some(l) if trial - l.0 > 1e-12 * limit.abs() => {
                    hi = Some((trial, None));
                    side = 0;
                }
                _ => return Err(e),
            },
        }
        trial = match (lo, hi) {
            (Some(l), None) => {
                let next = l.0 + step;
                step *= 2.0;
                if next >= limit {
                    // Beyond the cell's thickness: the target is out of reach.
                    0.5 * (l.0 + limit)
                } else {
                    next
                }
            }
            (None, Some((x_hi, _))) => {
                let next = x_hi - step;
                step *= 2.0;
                next
            }
            (Some(l), Some((x_hi, Some(f_hi)))) => l.0 - l.1 * (x_hi - l.0) / (f_hi - l.1),
            (Some(l), Some((x_hi, None))) => 0.5 * (l.0 + x_hi),
            (None, None) => unreachable!("every trial sets one end of the bracket"),
        };
        let collapsed = match (lo, hi) {
            (Some(l), Some(h)) => (h.0 - l.0).abs() <= 1e-9 * limit.abs(),
            _ => false,
        };
        if limit - trial <= 1e-6 * limit || collapsed {
            break;
        }
    }
    Ok(Err(Unreached {
        lo: lo.map(|l| l.0),
        hi: hi.map(|h| h.0),
        best: best.map(|b| b.0),
        jump: matches!((lo, hi), (Some(l), Some((h, Some(_)))) if (h - l.0).abs() <= 1e-9 * limit.abs()),
    }))
}

/// The bracket of a root [`find_root`] did not reach: its ends, the trial nearest the root,
/// and whether the bracket closed on a jump of the miss across zero (a snap between
/// equilibria at one closure).
struct Unreached {
    lo: Option<f64>,
    hi: Option<f64>,
    best: Option<f64>,
    jump: bool,
}

/// Default `guide_penetration`: the in-plane line press's guide holds every fiber's surface
/// within 1 % of its radius of its planes (the thickness to 2 % of a fiber's diameter).
pub const GUIDE_PENETRATION: f64 = 0.01;

/// Most stiffenings of the guide in one closure trial.
const MAX_GUIDE_RAISES: usize = 12;

/// The confinement platens' contact in the in-plane press (lines: obstacles 2–3; particles:
/// walls 2–3): a guide that holds the thickness. A rigid guide is a constraint; a penalty law
/// lets a fiber into it by p/k at a line load p (Hooke walls F/k_n, Hertz (F/(k_n √R))^{2/3}),
/// and the load a shortened fabric puts on its guide is not known before the solve (the carbon
/// 2 × 2 cell of the seeds' in-plane variant: 495 MPa over the cell's face, its warps 10.3 µm
/// deep at k = 1e10 N/m², more than their 10 µm radius). So the guide's stiffness is set from
/// the load it carries: it starts at the fibers' own contact stiffness (`[contact]`'s
/// `penalty_stiffness`, `[particle.contact]`'s `normal_stiffness`), and when a converged trial
/// leaves a fiber deeper than the fraction f of its radius, d = max δ/r > f, the trial is
/// solved again from its start with a stiffer guide ([`Guide::raise`]: at the same load d/2
/// deep). The stiffness only rises, and is kept for the later steps and trials. Not a
/// Lagrange multiplier: the guide still carries its load through a penalty, but one whose
/// penetration is bounded by f r instead of by the load.
#[derive(Debug, Clone, Copy)]
struct Guide {
    /// f: the largest penetration allowed, as a fraction of the fiber's radius.
    fraction: f64,
    /// k: the guide's contact stiffness now (lines: the penalty, N/m²; particles: the walls'
    /// k_n, N/m for Hooke, Pa for Hertz).
    stiffness: f64,
    /// Stiffenings over the run.
    raises: usize,
}

impl Guide {
    fn new(fraction: Option<f64>, stiffness: f64) -> Guide {
        Guide {
            fraction: fraction.unwrap_or(GUIDE_PENETRATION),
            stiffness,
            raises: 0,
        }
    }

    /// Stiffens the guide after a trial left a fiber `depth` (a fraction of its radius) deep,
    /// above the bound f, `raises` times already in this trial: at the same load a law
    /// F ∝ k δ^m (m = `exponent`: 1 for a linear penalty or Hooke, 3/2 for Hertz) lets it in by
    /// (F/k)^{1/m}, so k ← k (2 d/f)^m halves the bound. An error after [`MAX_GUIDE_RAISES`].
    fn raise(&mut self, depth: f64, raises: usize, exponent: f64) -> Result<(), StudyError> {
        if raises == MAX_GUIDE_RAISES {
            return Err(StudyError::Solver(format!(
                "the confinement guide let a fiber {depth:.3e} of its radius into it after \
                 {raises} stiffenings of its contact law (stiffness now {:.3e}), above \
                 test.guide_penetration = {}: raise test.guide_penetration or test.steps",
                self.stiffness, self.fraction
            )));
        }
        self.stiffness *= (2.0 * depth / self.fraction).powf(exponent);
        self.raises += 1;
        Ok(())
    }
}

/// The obstacle numbers of the in-plane press's confinement platens (after the two x-platens).
const GUIDE: [usize; 2] = [2, 3];

/// The deepest penetration of fiber surfaces into the planes `guide`, as a fraction of the
/// radius: max over the centreline points x (radius r) of (r − (x − p)·n̂)/r for each plane
/// (point p, unit normal n̂ into the free side); the gap of a segment is linear between its
/// nodes, so the nodes carry its extremes. Negative when nothing touches.
fn guide_depth(points: &[([f64; 3], f64)], guide: &[([f64; 3], [f64; 3])]) -> f64 {
    points
        .iter()
        .flat_map(|&(x, r)| {
            guide.iter().map(move |&(p, n)| {
                let distance: f64 = (0..3).map(|c| (x[c] - p[c]) * n[c]).sum();
                (r - distance) / r
            })
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The line representation between two rigid planes.
struct LinePress {
    /// Always present between calls ([`LinePress::solver`]); taken out only while the guide is
    /// stiffened ([`Solver::with_contact`] takes the solver by value).
    solver: Option<Solver>,
    /// In plane: the confinement guide's stiffness and bound.
    guide: Option<Guide>,
    loading: Loading,
    axis: usize,
    separation: f64,
    /// In plane: (x DOF, node) of each carried fiber end, moved affinely with the platens.
    carried: Vec<(usize, usize)>,
    /// In plane with a clamp: (z DOF, node) of every fiber end, moved affinely with the
    /// confinement platens (else held).
    clamped: Vec<(usize, usize)>,
    /// In plane: (x DOF, platen 0 lower / 1 upper) of each fiber end the platens grip (the
    /// warps' ends), moved with its platen.
    gripped: Vec<(usize, usize)>,
    /// In plane: the gripped ends' extent (the cell's faces) inset from the platens (m).
    inset: [f64; 2],
    /// The platens' normals (into the fibers), in the contact's obstacle order.
    normals: Vec<[f64; 3]>,
    fibers: FiberSet,
}

impl LinePress {
    /// The beam model of the fibers with contact, and the platens at the fibers' surfaces plus
    /// the regularisation gap ḡ of the penalty law (so they start exactly unloaded). Supports:
    /// every fiber's end nodes held in the in-plane directions parallel to the platens (x, y
    /// through the thickness; y in plane), the twist of its first segment held, and weak springs
    /// on the other position DOFs of every node over each load step (the rigid-body motions of a
    /// fiber not yet touching anything). In plane also: the x DOF of each warp end gripped
    /// (prescribed, moved with its platen by half the closure: a penalty end-on contact lets a
    /// pushed end sink into the platen), the x DOF of each carried fiber end prescribed (moved
    /// by the affine map of the gripped faces, [`affine_shift`]), two frictionless confinement
    /// platens normal to z at the fibers' surfaces plus ḡ, and with a clamp the z DOF of every
    /// end prescribed (moved affinely with the confinement) instead of held.
    fn new(
        case: &Case,
        fibers: &FiberSet,
        t: &WeaveCompression,
        cell: &Cell,
    ) -> Result<LinePress, StudyError> {
        let settings = contact_settings(case)?;
        let (model, state) = beam_model(&case.material, fibers)?;
        // (length, E A, nodes) of the longest fiber.
        let longest = model
            .fibers
            .iter()
            .map(|b| {
                let l: f64 = b.segments.clone().map(|s| model.segments[s].rest_length).sum();
                (l, b.material.youngs_modulus * b.section.area(), b.nodes.len())
            })
            .fold((0.0, 0.0, 1), |a, b| if b.0 > a.0 { b } else { a });
        let hold = t
            .holding_stiffness
            .unwrap_or(1e-6 * longest.1 / (longest.0 * longest.2 as f64));
        let held = t.direction.held_axes();
        let mut loading = Loading::default();
        let mut carried = Vec::new();
        let mut clamped = Vec::new();
        let mut gripped = Vec::new();
        // The gripped ends' extent along the axis: the cell's faces.
        let mut faces = [f64::INFINITY, f64::NEG_INFINITY];
        // In plane: the platen (0 lower, 1 upper) that grips a fiber end at node n, radius r
        // (within one radius of it, as [`Cell::carried`] tells the crossing yarns' ends apart).
        let in_plane = t.direction == PressDirection::InPlane;
        let grip = |n: usize, r: f64| {
            let x = model.position(&state, n)[cell.axis];
            match (x - r <= cell.lower + r, x + r >= cell.upper - r) {
                _ if !in_plane => None,
                (true, _) => Some(0),
                (_, true) => Some(1),
                _ => None,
            }
        };
        for (f, block) in model.fibers.iter().enumerate() {
            let (first, last) = (block.nodes.start, block.nodes.end - 1);
            let carries = cell.carried.get(f).copied().unwrap_or(false);
            for n in block.nodes.clone() {
                let d = model.node_dof[n];
                let end = n == first || n == last;
                for c in 0..3 {
                    if held.contains(&c) {
                        if end && c == 2 && t.confinement_pressure.is_some() {
                            loading.prescribed.push((d + c, 0.0));
                            clamped.push((d + c, n));
                        } else if end {
                            loading.fixed.push(d + c);
                        }
                    } else if end && carries && c == cell.axis {
                        loading.prescribed.push((d + c, 0.0));
                        carried.push((d + c, n));
                    } else if let Some(side) = (end && c == cell.axis)
                        .then(|| grip(n, block.section.radius))
                        .flatten()
                    {
                        loading.prescribed.push((d + c, 0.0));
                        gripped.push((d + c, side));
                        let x = model.position(&state, n)[c];
                        faces[side] = if side == 0 { faces[0].min(x) } else { faces[1].max(x) };
                    } else {
                        loading.springs.push((d + c, hold));
                    }
                }
            }
            loading.fixed.push(model.twist_dof[block.segments.start]);
        }
        let gap = settings.regularisation_gap;
        // (point, normal) of each platen.
        let plane = |axis: usize, at: f64, sign: f64| {
            let mut point = [0.0; 3];
            let mut normal = [0.0; 3];
            point[axis] = at;
            normal[axis] = sign;
            (point, normal)
        };
        let (lower, upper) = (cell.lower - gap, cell.upper + gap);
        let mut planes = vec![plane(cell.axis, lower, 1.0), plane(cell.axis, upper, -1.0)];
        if t.direction == PressDirection::InPlane {
            let (z_lo, z_hi) = cell.extent[2];
            planes.push(plane(2, z_lo - gap, 1.0));
            planes.push(plane(2, z_hi + gap, -1.0));
        }
        // The faces' insets from the platens (the faces move with them); without gripped ends
        // the platens themselves.
        let inset = [faces[0] - lower, upper - faces[1]].map(|o| if o.is_finite() { o } else { 0.0 });
        let normals = planes.iter().map(|p| p.1).collect();
        let platens = planes
            .into_iter()
            .map(|(point, normal)| (Obstacle::Plane { point, normal }, [0.0; 3]))
            .collect();
        // In plane the confinement platens are a lubricated anti-buckling guide: they press the
        // fibers but carry no in-plane load (as the particles' walls). With μ = 0.2 there the
        // warps, bowed into the guide along most of their length, slid against it at ~10⁵
        // quadrature points whose stick/slip cycled Newton at |r| ≈ 1e-5 N (notes/weave.md).
        let contact = Contact::new(&model, &state, settings, platens)
            .with_frictionless_obstacles(if in_plane { &[2, 3] } else { &[] });
        let guide = in_plane.then(|| Guide::new(t.guide_penetration, settings.penalty_stiffness));
        let solver = Solver::new(model, state, loading.clone(), newton_settings(case))
            .with_contact(contact);
        Ok(LinePress {
            solver: Some(solver),
            guide,
            loading,
            axis: cell.axis,
            separation: upper - lower,
            carried,
            clamped,
            gripped,
            inset,
            normals,
            fibers: fibers.clone(),
        })
    }
}

/// The displacement along the platen normal of a point at `x` when the platens at `lower` and
/// `upper` close by `closure`, the cell shortened affinely about its mid-plane:
/// x' − x = −(x − x_m) Δ / (upper − lower), x_m = (lower + upper)/2.
fn affine_shift(x: f64, lower: f64, upper: f64, closure: f64) -> f64 {
    -(x - 0.5 * (lower + upper)) * closure / (upper - lower)
}

impl LinePress {
    fn solver(&self) -> &Solver {
        self.solver.as_ref().expect("a solver")
    }
}

impl Press for LinePress {
    type Saved = Checkpoint;

    fn initial_separation(&self) -> f64 {
        self.separation
    }

    fn save(&self) -> Checkpoint {
        self.solver().checkpoint()
    }

    fn restore(&mut self, saved: &Checkpoint) {
        self.solver.as_mut().expect("a solver").restore(saved);
    }

    /// One trial: the platens moved and the stage solved.
    fn press_once(&mut self, closure: f64, clamp: f64) -> Result<Reading, StudyError> {
        let axis = self.axis;
        let solver = self.solver.as_mut().expect("a solver");
        let half = |s: f64, along: usize, by: f64| {
            std::array::from_fn::<f64, 3, _>(|c| if c == along { s * 0.5 * by } else { 0.0 })
        };
        let contact = solver.contact().expect("built with contact");
        let obstacles = contact.committed_obstacles();
        let (lower, upper) = (obstacles[0].point()[axis], obstacles[1].point()[axis]);
        let mut motion = vec![[0.0; 3]; obstacles.len()];
        motion[0] = half(1.0, axis, closure);
        motion[1] = half(-1.0, axis, closure);
        // The confinement's z planes (in plane), which the clamp moves.
        let z_planes = match &obstacles[..] {
            [_, _, a, b] => (a.point()[2], b.point()[2]),
            _ => (0.0, 0.0),
        };
        if motion.len() == 4 {
            motion[2] = half(1.0, 2, clamp);
            motion[3] = half(-1.0, 2, clamp);
        }
        let mut loading = self.loading.clone();
        let (model, state) = (&solver.model, &solver.state);
        let shift = |&(d, n): &(usize, usize), c: usize, (lo, hi): (f64, f64), by: f64| {
            (d, affine_shift(model.position(state, n)[c], lo, hi, by))
        };
        // The cell between its faces shortened affinely: the gripped ends move with the platens.
        let faces = (lower + self.inset[0], upper - self.inset[1]);
        let grip = |&(d, side): &(usize, usize)| (d, if side == 0 { 0.5 } else { -0.5 } * closure);
        loading.prescribed = self
            .carried
            .iter()
            .map(|e| shift(e, axis, faces, closure))
            .chain(self.clamped.iter().map(|e| shift(e, 2, z_planes, clamp)))
            .chain(self.gripped.iter().map(grip))
            .collect();
        let before = solver.iterations;
        solver
            .start_stage_moving_obstacles(loading, &motion)
            .map_err(|e| StudyError::Solver(e.to_string()))?;
        solver.solve_to(1.0).map_err(solver_error)?;
        let contact = solver.contact().expect("built with contact");
        let readings = contact.readings(&solver.model, &solver.state);
        let mut force = vec![0.0; obstacles.len()];
        let mut pairs = HashSet::new();
        let mut platen = HashSet::new();
        for r in &readings {
            match r.between {
                Touching::Segments(a, b) => {
                    pairs.insert((a, b));
                }
                Touching::Obstacle { segment, obstacle } => {
                    force[obstacle] += r.normal_force;
                    if obstacle < 2 {
                        platen.insert((segment, obstacle));
                    }
                }
            }
        }
        let confinement = force.get(2..).map_or(0.0, |f| f.iter().sum::<f64>());
        // The grips' reactions ∇E (into the fibers: + along the lower platen's normal).
        if !self.gripped.is_empty() {
            let g = solver.internal_forces().gradient;
            for &(d, side) in &self.gripped {
                force[side] += if side == 0 { g[d] } else { -g[d] };
            }
        }
        let guide: Vec<_> = contact.committed_obstacles()[2..]
            .iter()
            .filter_map(|o| match *o {
                Obstacle::Plane { point, normal } => Some((point, unit(normal))),
                Obstacle::Cylinder { .. } => None,
            })
            .collect();
        let model = &solver.model;
        let nodes: Vec<_> = model
            .fibers
            .iter()
            .flat_map(|b| b.nodes.clone().map(|n| (n, b.section.radius)))
            .map(|(n, r)| (model.position(&solver.state, n), r))
            .collect();
        Ok(Reading {
            platen_force: 0.5 * (force[0] + force[1]),
            confinement_force: 0.5 * confinement,
            guide_penetration: if guide.is_empty() { 0.0 } else { guide_depth(&nodes, &guide) },
            fiber_contacts: pairs.len(),
            platen_contacts: platen.len(),
            iterations: solver.iterations - before,
            clamp_jump: false,
        })
    }

    fn work(&self) -> usize {
        self.solver().iterations
    }

    fn guide(&mut self) -> Option<&mut Guide> {
        self.guide.as_mut()
    }

    /// The penalty law is linear in the penetration.
    fn guide_exponent(&self) -> f64 {
        1.0
    }

    /// The solver is rebuilt with the stiffer guide's contact (its pairs found again).
    fn stiffen_guide(&mut self, saved: &Checkpoint) {
        let k = self.guide.expect("a guide").stiffness;
        let solver = self.solver.take().expect("a solver");
        let mut contact = solver.contact().expect("built with contact").clone();
        contact.set_obstacle_stiffness(&GUIDE, k);
        self.solver.insert(solver.with_contact(contact)).restore(saved);
    }

    fn confinement_gap(&self) -> f64 {
        let contact = self.solver().contact().expect("built with contact");
        match &contact.committed_obstacles()[..] {
            [_, _, lower, upper] => upper.point()[2] - lower.point()[2],
            _ => 0.0,
        }
    }

    fn frame(&self, recorder: &mut Recorder, cell: &Cell) -> Result<(), StudyError> {
        recorder.line(self.solver())?;
        let contact = self.solver().contact().expect("built with contact");
        let outlines: Vec<_> = contact
            .committed_obstacles()
            .iter()
            .zip(&self.normals)
            .map(|(o, &normal)| cell.platen_outline(normal, o.point()))
            .collect();
        recorder.platens(&outlines)
    }

    fn deformed(&self) -> FiberSet {
        let solver = self.solver();
        let (model, state) = (&solver.model, &solver.state);
        FiberSet {
            fibers: model
                .fibers
                .iter()
                .zip(&self.fibers.fibers)
                .map(|(block, f)| Fiber {
                    points: block.nodes.clone().map(|n| model.position(state, n)).collect(),
                    ..f.clone()
                })
                .collect(),
        }
    }
}

/// The particle representation between two plane walls.
struct ParticlePress {
    system: ParticleSystem,
    ranges: Vec<std::ops::Range<usize>>,
    fibers: FiberSet,
    axis: usize,
    separation: f64,
    /// In plane: the end spheres of the carried fibers, moved affinely with the platens.
    carried: Vec<usize>,
    /// In plane with a clamp: every fiber's end spheres, moved affinely in z with the
    /// confinement walls (else held).
    clamped: Vec<usize>,
    /// In plane: the confinement walls' normal stiffness and bound.
    guide: Option<Guide>,
    spacing: f64,
    tolerance: f64,
    max_steps: usize,
    relaxation_steps: usize,
}

impl ParticlePress {
    /// The bonded-sphere model of the fibers with its granular contacts, and two walls with the
    /// same normal law at the fibers' surfaces (touching, unloaded). Supports: every fiber's end
    /// spheres held in the in-plane directions parallel to the walls (as for lines); a sphere
    /// touching nothing stays where it is (the relaxation moves only loaded spheres). In plane
    /// also: the end spheres of the carried fibers held along x too (moved affinely with the
    /// platens, [`affine_shift`]) and two fixed confinement walls normal to z at the spheres'
    /// surfaces.
    fn new(
        case: &Case,
        fibers: &FiberSet,
        t: &WeaveCompression,
        cell: &Cell,
    ) -> Result<ParticlePress, StudyError> {
        let model = build_chain_model(&case.material, &case.particle, fibers, false)?;
        let ends = model.end_particles();
        let mut system = model.system;
        let law = system
            .contacts
            .as_ref()
            .map(|c| c.law)
            .ok_or_else(|| StudyError::Input("set particle.contact.model".into()))?;
        let held: Vec<[f64; 3]> = t
            .direction
            .held_axes()
            .iter()
            .map(|&c| Constraint::AXES[c])
            .collect();
        system.constrain(
            &ends,
            Constraint {
                fixed_translation: held.clone(),
                ..Constraint::default()
            },
        );
        let carried: Vec<usize> = model
            .fiber_ranges
            .iter()
            .zip(&cell.carried)
            .filter(|(_, &c)| c)
            .flat_map(|(r, _)| [r.start, r.end - 1])
            .collect();
        if !carried.is_empty() {
            let mut axes = held;
            axes.push(Constraint::AXES[cell.axis]);
            system.constrain(
                &carried,
                Constraint {
                    fixed_translation: axes,
                    ..Constraint::default()
                },
            );
        }
        // The spheres' own extent along the axis (sphere_diameter may differ from the fiber's).
        let p = &system.particles;
        system.walls = platens(&p.position, &p.radius, cell.axis, law).to_vec();
        if t.direction == PressDirection::InPlane {
            system
                .walls
                .extend(platens(&p.position, &p.radius, 2, law));
        }
        let separation = system.walls[1].point[cell.axis] - system.walls[0].point[cell.axis];
        system.hold_friction_reference();
        Ok(ParticlePress {
            system,
            ranges: model.fiber_ranges,
            fibers: fibers.clone(),
            axis: cell.axis,
            separation,
            carried,
            clamped: if t.confinement_pressure.is_some() {
                ends
            } else {
                Vec::new()
            },
            guide: (t.direction == PressDirection::InPlane)
                .then(|| Guide::new(t.guide_penetration, law.normal_stiffness)),
            spacing: model.spacing.iter().cloned().fold(f64::INFINITY, f64::min),
            tolerance: case.particle.equilibrium_tolerance,
            max_steps: case.particle.max_relaxation_steps,
            relaxation_steps: 0,
        })
    }
}

impl Press for ParticlePress {
    type Saved = ParticleSystem;

    fn initial_separation(&self) -> f64 {
        self.separation
    }

    fn save(&self) -> ParticleSystem {
        self.system.clone()
    }

    /// The saved system, with the guide's stiffness reached so far (it only rises).
    fn restore(&mut self, saved: &ParticleSystem) {
        self.system.clone_from(saved);
        if let Some(guide) = self.guide {
            for wall in &mut self.system.walls[GUIDE[0]..] {
                wall.law.normal_stiffness = guide.stiffness;
            }
        }
    }

    /// Moves the walls and relaxes to static equilibrium; the load scale of the stopping rule
    /// is the wall force on one sphere at the overlap of half the closure.
    fn press_once(&mut self, closure: f64, clamp: f64) -> Result<Reading, StudyError> {
        let axis = self.axis;
        let (lower, upper) = (
            self.system.walls[0].point[axis],
            self.system.walls[1].point[axis],
        );
        for &i in &self.carried {
            let x = &mut self.system.particles.position[i][axis];
            *x += affine_shift(*x, lower, upper, closure);
        }
        if let [_, _, z_lo, z_hi] = &self.system.walls[..] {
            let (z_lo, z_hi) = (z_lo.point[2], z_hi.point[2]);
            for &i in &self.clamped {
                let z = &mut self.system.particles.position[i][2];
                *z += affine_shift(*z, z_lo, z_hi, clamp);
            }
        }
        self.system.walls[0].point[axis] += 0.5 * closure;
        self.system.walls[1].point[axis] -= 0.5 * closure;
        if let [_, _, z_lo, z_hi] = &mut self.system.walls[..] {
            z_lo.point[2] += 0.5 * clamp;
            z_hi.point[2] -= 0.5 * clamp;
        }
        let p = &self.system.particles;
        let radius = p.radius.iter().cloned().fold(0.0, f64::max);
        let wall = &self.system.walls[0];
        let force_scale = wall_normal_force(&wall.law, radius, 0.0, 0.5 * closure.max(clamp.abs()), 0.0);
        let opts = RelaxOptions {
            tolerance: self.tolerance,
            force_scale,
            length_scale: self.spacing,
            max_steps: self.max_steps,
        };
        let report = self
            .system
            .solve_static(&opts)
            .map_err(|e| StudyError::Solver(format!("platen closure {closure:.4e} m: {e}")))?;
        self.system.commit_friction();
        self.relaxation_steps += report.steps;
        let walls = self.system.wall_reactions();
        let confinement: f64 = walls[2..].iter().map(|w| w.0).sum();
        let guide: Vec<_> = self.system.walls[2..]
            .iter()
            .map(|w| (w.point, unit(w.normal)))
            .collect();
        let p = &self.system.particles;
        let spheres: Vec<_> = p.position.iter().copied().zip(p.radius.iter().copied()).collect();
        Ok(Reading {
            platen_force: 0.5 * (walls[0].0 + walls[1].0),
            confinement_force: 0.5 * confinement,
            guide_penetration: if guide.is_empty() { 0.0 } else { guide_depth(&spheres, &guide) },
            fiber_contacts: self.system.active_contacts(),
            platen_contacts: walls[0].1 + walls[1].1,
            iterations: report.steps,
            clamp_jump: false,
        })
    }

    fn work(&self) -> usize {
        self.relaxation_steps
    }

    fn guide(&mut self) -> Option<&mut Guide> {
        self.guide.as_mut()
    }

    /// The walls' normal law: Hooke (m = 1) or Hertz (m = 3/2).
    fn guide_exponent(&self) -> f64 {
        match self.system.walls[GUIDE[0]].law.spring {
            NormalSpring::Hooke => 1.0,
            NormalSpring::Hertz => 1.5,
        }
    }

    /// [`Press::restore`] gives the walls the guide's stiffness.
    fn stiffen_guide(&mut self, saved: &ParticleSystem) {
        self.restore(saved);
    }

    fn confinement_gap(&self) -> f64 {
        match &self.system.walls[..] {
            [_, _, lower, upper] => upper.point[2] - lower.point[2],
            _ => 0.0,
        }
    }

    fn frame(&self, recorder: &mut Recorder, cell: &Cell) -> Result<(), StudyError> {
        recorder.particles(&self.system)?;
        let outlines: Vec<_> = self
            .system
            .walls
            .iter()
            .map(|w| cell.platen_outline(w.normal, w.point))
            .collect();
        recorder.platens(&outlines)
    }

    /// The sphere centres of each fiber as its centreline.
    fn deformed(&self) -> FiberSet {
        let x = &self.system.particles.position;
        FiberSet {
            fibers: self
                .ranges
                .iter()
                .zip(&self.fibers.fibers)
                .map(|(r, f)| Fiber {
                    points: x[r.clone()].to_vec(),
                    ..f.clone()
                })
                .collect(),
        }
    }
}
