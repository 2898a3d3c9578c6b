//! What a run shows while it runs: its progress by phase, and the frames people open in ParaView
//! (VTK PolyData series with `.pvd` collections) and OVITO (LAMMPS text dumps).
//!
//! A study gets a [`Recorder`] and calls it after each converged load step (or each time step of
//! a dynamic release, or at a thermal steady state); the recorder turns the solver's state into
//! frames when the run writes them (`run --vtk`, `validate --out`) and does nothing else
//! otherwise. Frames go to `DIR/vtk/` inside the run's result folder:
//! - line runs: `line.pvd` (fibers as polylines; point data `displacement` (m) from the first
//!   frame, `nodal_force` (N, ∇E at the node: the reaction at a support or load, ≈ 0 at a free
//!   node in equilibrium); cell data per segment `axial_strain`, `tension_n` = (1 − D) E A ε,
//!   `bending_moment_nm` and `twist_moment_nm` (the larger of its end joints), `damage` D,
//!   `broken`, `fiber_id`) and, with contact, `contacts.pvd` (one vertex per contact quadrature
//!   point: `normal_force_n`, `slip_state` 0 stick / 1 slip);
//! - particle runs: `spheres.pvd` and `bonds.pvd`, plus `atoms.dump` and `bonds.dump` (LAMMPS
//!   `dump custom` / `dump local` layouts) in the result folder for OVITO;
//! - a weave's frames also carry `yarn_id` (Int32: cell data of the line segments, point data of
//!   the spheres) and its `atoms.dump` a `yarn_id` column, the yarn of
//!   [`crate::bridge::geometry::weave::WeaveLayout::yarn_of_fiber`];
//! - conductivity runs: `spheres.pvd` with `temperature` (K) and `links.pvd` (bonds and contacts
//!   as lines: `conductance_w_per_k`, `heat_flow_w` from the first to the second sphere).
//!
//! The `.pvd` time of a frame is its frame number (0, 1, …): the load factor stands still during
//! a dynamic release, and ParaView needs increasing times.

use crate::bridge::convert::export_lammps::atom_tags;
use crate::bridge::output::frames::{
    contact_points, line_frame, particle_frame, LineFrame, ParticleFrame,
};
use crate::bridge::output::lammps_dump::{bounding_box, AtomDump, AtomFrame, BondDump, BondFrame};
use crate::bridge::output::report::StudyError;
use crate::bridge::output::vtk::{DataArray, Encoding, PolyData, VtpSeries};
use crate::bridge::output::OutputError;
use crate::line::damage::RESIDUAL_INTEGRITY;
use crate::line::solver::Solver;
use crate::math::vector::{sub, Vec3};
use crate::particle::system::ParticleSystem;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a run is doing, for the progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Ramping a lateral compaction before the test load (yarn tension).
    Compaction,
    /// Load step k of n.
    LoadStep,
    /// A time step of the dynamic release after a break (the count is open-ended).
    DynamicRelease,
    /// Explicit heat time steps towards the steady state.
    HeatStep,
    /// A direct steady-state solve.
    SteadyState,
}

impl Phase {
    pub fn label(self) -> &'static str {
        match self {
            Phase::Compaction => "compaction",
            Phase::LoadStep => "load step",
            Phase::DynamicRelease => "dynamic release",
            Phase::HeatStep => "explicit heat step",
            Phase::SteadyState => "steady-state solve",
        }
    }
}

/// Progress callback: (phase, done, total); `total` is 0 when the count is open-ended.
pub type ProgressFn<'a> = &'a dyn Fn(Phase, usize, usize);

/// Where and how a run writes its frames.
#[derive(Debug, Clone)]
pub struct FrameSettings {
    /// The run's result folder; VTK series go to `dir/vtk/`, dumps to `dir/`.
    pub dir: PathBuf,
    pub encoding: Encoding,
    /// The yarn of each fiber of a weave (`yarn_id` in the frames and dumps), `None` otherwise.
    pub yarn_of_fiber: Option<Vec<usize>>,
}

/// Progress and frames of one run (module doc).
pub struct Recorder<'a> {
    progress: ProgressFn<'a>,
    frames: Option<Frames>,
}

impl<'a> Recorder<'a> {
    /// A recorder reporting progress to `progress` and writing frames when `frames` is given.
    pub fn new(progress: ProgressFn<'a>, frames: Option<FrameSettings>) -> Recorder<'a> {
        Recorder {
            progress,
            frames: frames.map(Frames::new),
        }
    }

    /// A recorder that reports nothing and writes no frames (tests, benchmarks, sweeps).
    pub fn silent() -> Recorder<'static> {
        fn quiet(_: Phase, _: usize, _: usize) {}
        Recorder::new(&quiet, None)
    }

    /// Reports `done` of `total` in `phase`.
    pub fn progress(&self, phase: Phase, done: usize, total: usize) {
        (self.progress)(phase, done, total);
    }

    /// Whether frames are written (a study may skip building frame data otherwise).
    pub fn writes_frames(&self) -> bool {
        self.frames.is_some()
    }

    /// A frame of the line solver's current (converged) state, and its contact points.
    pub fn line(&mut self, solver: &Solver) -> Result<(), StudyError> {
        let Some(frames) = self.frames.as_mut() else {
            return Ok(());
        };
        frames.line(solver).map_err(output_error)
    }

    /// A frame of a particle system: VTK spheres and bonds, and the LAMMPS dumps.
    pub fn particles(&mut self, system: &ParticleSystem) -> Result<(), StudyError> {
        let Some(frames) = self.frames.as_mut() else {
            return Ok(());
        };
        frames.particles(system).map_err(output_error)
    }

    /// A frame of a body being taken apart (ablation): its pieces, those leaving flagged.
    pub fn pieces(&mut self, frame: &PieceFrame) -> Result<(), StudyError> {
        let Some(frames) = self.frames.as_mut() else {
            return Ok(());
        };
        frames.pieces(frame).map_err(output_error)
    }

    /// A frame of rigid planes (the platens of a press): each drawn as the closed outline of the
    /// rectangle `corners` (m, in order around it), cell data `platen_id`; series `platens`.
    pub fn platens(&mut self, corners: &[[Vec3; 4]]) -> Result<(), StudyError> {
        let Some(frames) = self.frames.as_mut() else {
            return Ok(());
        };
        let outlines = PolyData {
            points: corners.iter().flatten().copied().collect(),
            vertices: Vec::new(),
            lines: (0..corners.len())
                .map(|k| vec![4 * k, 4 * k + 1, 4 * k + 2, 4 * k + 3, 4 * k])
                .collect(),
            point_data: Vec::new(),
            cell_data: vec![DataArray::int32(
                "platen_id",
                (0..corners.len() as i32).collect(),
            )],
        };
        outlines
            .validate()
            .and_then(|_| frames.write("platens", &outlines))
            .map_err(output_error)
    }

    /// A frame of a thermal network: sphere temperatures and the links' heat flows.
    pub fn heat(&mut self, network: &HeatFrame) -> Result<(), StudyError> {
        let Some(frames) = self.frames.as_mut() else {
            return Ok(());
        };
        frames.heat(network).map_err(output_error)
    }
}

fn output_error(e: OutputError) -> StudyError {
    StudyError::Output(e.to_string())
}

/// A thermal network's state: spheres and links (bonds and contacts).
#[derive(Debug, Clone, Copy)]
pub struct HeatFrame<'a> {
    /// Sphere centres in the deformed configuration, m.
    pub positions: &'a [Vec3],
    pub radius: &'a [f64],
    pub fiber_id: &'a [usize],
    /// K.
    pub temperature: &'a [f64],
    /// The two spheres of each link.
    pub links: &'a [[usize; 2]],
    /// W/K.
    pub conductance: &'a [f64],
}

/// The pieces of a body being taken apart, for `ablation.pvd`: spheres as vertex cells (point
/// data `radius_m`) and segments as two-point line cells, cell data `fiber_id` and `ejected`
/// (1: the piece leaves in this frame).
#[derive(Debug, Clone, Default)]
pub struct PieceFrame {
    points: Vec<Vec3>,
    radius: Vec<f64>,
    vertices: Vec<usize>,
    lines: Vec<Vec<usize>>,
    vertex_cells: (Vec<usize>, Vec<bool>),
    line_cells: (Vec<usize>, Vec<bool>),
}

impl PieceFrame {
    /// A sphere of fiber `fiber`.
    pub fn vertex(&mut self, centre: Vec3, radius: f64, fiber: usize, ejected: bool) {
        self.vertices.push(self.points.len());
        self.points.push(centre);
        self.radius.push(radius);
        self.vertex_cells.0.push(fiber);
        self.vertex_cells.1.push(ejected);
    }

    /// A segment (or what is left of it) of fiber `fiber` of radius `radius`.
    pub fn segment(&mut self, [a, b]: [Vec3; 2], radius: f64, fiber: usize, ejected: bool) {
        let k = self.points.len();
        self.points.extend([a, b]);
        self.radius.extend([radius, radius]);
        self.lines.push(vec![k, k + 1]);
        self.line_cells.0.push(fiber);
        self.line_cells.1.push(ejected);
    }

    fn poly_data(&self) -> Result<PolyData, OutputError> {
        // VTK orders cells vertices first, then lines.
        let fiber: Vec<usize> = [&self.vertex_cells.0[..], &self.line_cells.0[..]].concat();
        let ejected: Vec<bool> = [&self.vertex_cells.1[..], &self.line_cells.1[..]].concat();
        let fiber_id = fiber
            .iter()
            .map(|&f| {
                i32::try_from(f).map_err(|_| {
                    OutputError::invalid("fiber_id", format!("{f} does not fit an Int32"))
                })
            })
            .collect::<Result<Vec<i32>, _>>()?;
        let data = PolyData {
            points: self.points.clone(),
            vertices: self.vertices.clone(),
            lines: self.lines.clone(),
            point_data: vec![DataArray::scalar("radius_m", &self.radius)],
            cell_data: vec![
                DataArray::int32("fiber_id", fiber_id),
                DataArray::int32("ejected", ejected.iter().map(|&e| i32::from(e)).collect()),
            ],
        };
        data.validate()?;
        Ok(data)
    }
}

/// The open series and dumps of a run.
struct Frames {
    settings: FrameSettings,
    series: BTreeMap<&'static str, VtpSeries>,
    atoms: Option<AtomDump>,
    bonds: Option<BondDump>,
    /// Line node positions of the first frame (the reference of `displacement`).
    reference: Vec<Vec3>,
}

impl Frames {
    fn new(settings: FrameSettings) -> Frames {
        Frames {
            settings,
            series: BTreeMap::new(),
            atoms: None,
            bonds: None,
            reference: Vec::new(),
        }
    }

    /// The yarn of each entry of `fiber_id` (segments or spheres), for a weave.
    fn yarns_of(&self, fiber_id: &[usize]) -> Result<Option<Vec<usize>>, OutputError> {
        let Some(yarn) = &self.settings.yarn_of_fiber else {
            return Ok(None);
        };
        fiber_id
            .iter()
            .map(|&f| {
                yarn.get(f).copied().ok_or_else(|| {
                    OutputError::invalid(
                        "yarn_id",
                        format!(
                            "fiber {f} has no yarn (the weave has {} fibers)",
                            yarn.len()
                        ),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// Writes `data` as the next frame of the series `stem` (created on first use).
    fn write(&mut self, stem: &'static str, data: &PolyData) -> Result<(), OutputError> {
        let dir = self.settings.dir.join("vtk");
        if self.series.is_empty() {
            std::fs::create_dir_all(&dir).map_err(|e| OutputError::io(&dir, e))?;
        }
        let encoding = self.settings.encoding;
        let series = self
            .series
            .entry(stem)
            .or_insert_with(|| VtpSeries::new(&dir, stem, encoding));
        let time = series.len() as f64;
        series.write_frame(time, data).map(|_| ())
    }

    fn line(&mut self, solver: &Solver) -> Result<(), OutputError> {
        let (model, state) = (&solver.model, &solver.state);
        let positions: Vec<Vec3> = (0..model.node_dof.len())
            .map(|n| model.position(state, n))
            .collect();
        if self.reference.len() != positions.len() {
            self.reference = positions.clone();
        }
        let displacement: Vec<Vec3> = positions
            .iter()
            .zip(&self.reference)
            .map(|(x, x0)| sub(*x, *x0))
            .collect();
        let gradient = solver.internal_forces().gradient;
        let nodal_force: Vec<Vec3> = model
            .node_dof
            .iter()
            .map(|&d| [gradient[d], gradient[d + 1], gradient[d + 2]])
            .collect();
        let n = model.segments.len();
        let axial_strain: Vec<f64> = (0..n).map(|s| model.strain(state, s)).collect();
        let tension: Vec<f64> = (0..n)
            .map(|s| {
                let block = &model.fibers[model.segments[s].fiber];
                model.integrity[s]
                    * block.material.youngs_modulus
                    * block.section.area()
                    * axial_strain[s]
            })
            .collect();
        let [bending, twist] = model.segment_moments(state);
        let damage: Vec<f64> = model.integrity.iter().map(|k| 1.0 - k).collect();
        let broken: Vec<bool> = model
            .integrity
            .iter()
            .map(|&k| k <= RESIDUAL_INTEGRITY)
            .collect();
        let segments: Vec<[usize; 2]> = model.segments.iter().map(|s| s.nodes).collect();
        let fiber_id: Vec<usize> = model.segments.iter().map(|s| s.fiber).collect();
        let yarn_id = self.yarns_of(&fiber_id)?;
        let frame = line_frame(&LineFrame {
            positions: &positions,
            displacement: &displacement,
            nodal_force: &nodal_force,
            segments: &segments,
            axial_strain: &axial_strain,
            tension_n: &tension,
            bending_moment_nm: &bending,
            twist_moment_nm: &twist,
            damage: &damage,
            broken: &broken,
            fiber_id: &fiber_id,
            yarn_id: yarn_id.as_deref(),
        })?;
        self.write("line", &frame)?;
        if let Some(contact) = solver.contact() {
            let readings = contact.readings(model, state);
            let points: Vec<Vec3> = readings.iter().map(|r| r.position).collect();
            let force: Vec<f64> = readings.iter().map(|r| r.normal_force).collect();
            let sliding: Vec<bool> = readings.iter().map(|r| r.sliding).collect();
            self.write("contacts", &contact_points(&points, &force, &sliding)?)?;
        }
        Ok(())
    }

    fn particles(&mut self, system: &ParticleSystem) -> Result<(), OutputError> {
        let p = &system.particles;
        let tension: Vec<f64> = (0..system.bonds.len())
            .map(|k| system.bond_tension(k))
            .collect();
        let yarn_id = self.yarns_of(&p.fiber)?;
        let frame = particle_frame(&ParticleFrame {
            positions: &p.position,
            radius: &p.radius,
            fiber_id: &p.fiber,
            yarn_id: yarn_id.as_deref(),
            velocity: Some(&p.velocity),
            angular_velocity: Some(&p.angular_velocity),
            temperature: None,
            bonds: &system.bonds.pair,
            bond_force_n: &tension,
            bond_broken: &system.bonds.broken,
        })?;
        let timestep = self.series.get("spheres").map_or(0, VtpSeries::len) as u64;
        self.write("spheres", &frame.spheres)?;
        self.write("bonds", &frame.bonds)?;
        let box_bounds = bounding_box(&p.position, &p.radius);
        let types: Vec<u32> = p.fiber.iter().map(|&f| f as u32 + 1).collect();
        let tags = atom_tags(system);
        // A weave's atoms dump has a `yarn_id` column after the fixed ones.
        let yarn_values: Option<Vec<f64>> = yarn_id
            .as_ref()
            .map(|y| y.iter().map(|&v| v as f64).collect());
        let yarn_column: Vec<(&str, &[f64])> = yarn_values
            .as_deref()
            .map(|v| ("yarn_id", v))
            .into_iter()
            .collect();
        let dir = &self.settings.dir;
        let atoms = open(&mut self.atoms, || {
            AtomDump::create(&dir.join("atoms.dump"))
        })?;
        atoms.append(&AtomFrame {
            timestep,
            box_bounds,
            ids: Some(&tags),
            types: &types,
            positions: &p.position,
            radius: &p.radius,
            velocity: &p.velocity,
            extra: &yarn_column,
        })?;
        let ends: Vec<[u64; 2]> = system
            .bonds
            .pair
            .iter()
            .map(|&[a, b]| [tags[a], tags[b]])
            .collect();
        let bonds = open(&mut self.bonds, || {
            BondDump::create(&dir.join("bonds.dump"))
        })?;
        bonds.append(&BondFrame {
            timestep,
            box_bounds,
            atoms: &ends,
            force_n: &tension,
            broken: &system.bonds.broken,
            extra: &[],
        })
    }

    fn pieces(&mut self, frame: &PieceFrame) -> Result<(), OutputError> {
        self.write("ablation", &frame.poly_data()?)
    }

    fn heat(&mut self, network: &HeatFrame) -> Result<(), OutputError> {
        let yarn_id = self.yarns_of(network.fiber_id)?;
        let frame = particle_frame(&ParticleFrame {
            positions: network.positions,
            radius: network.radius,
            fiber_id: network.fiber_id,
            yarn_id: yarn_id.as_deref(),
            velocity: None,
            angular_velocity: None,
            temperature: Some(network.temperature),
            bonds: &[],
            bond_force_n: &[],
            bond_broken: &[],
        })?;
        self.write("spheres", &frame.spheres)?;
        let t = network.temperature;
        let heat_flow: Vec<f64> = network
            .links
            .iter()
            .zip(network.conductance)
            .map(|(&[i, j], g)| g * (t[i] - t[j]))
            .collect();
        let links = PolyData {
            points: network.positions.to_vec(),
            vertices: Vec::new(),
            lines: network.links.iter().map(|l| l.to_vec()).collect(),
            point_data: vec![DataArray::scalar("temperature", t)],
            cell_data: vec![
                DataArray::scalar("conductance_w_per_k", network.conductance),
                DataArray::scalar("heat_flow_w", &heat_flow),
            ],
        };
        links.validate()?;
        self.write("links", &links)
    }
}

/// The dump in `slot`, created by `create` on first use.
fn open<T>(
    slot: &mut Option<T>,
    create: impl FnOnce() -> Result<T, OutputError>,
) -> Result<&mut T, OutputError> {
    if slot.is_none() {
        *slot = Some(create()?);
    }
    Ok(slot.as_mut().expect("just created"))
}

/// The frames of a run into `dir` (its result folder while it runs), binary unless `ascii`,
/// with `yarn_id` from `yarn_of_fiber` (a weave's [`crate::bridge::geometry::weave::WeaveLayout`]).
pub fn frame_settings(dir: &Path, ascii: bool, yarn_of_fiber: Option<&[usize]>) -> FrameSettings {
    FrameSettings {
        dir: dir.to_path_buf(),
        encoding: if ascii {
            Encoding::Ascii
        } else {
            Encoding::Binary
        },
        yarn_of_fiber: yarn_of_fiber.map(<[usize]>::to_vec),
    }
}
