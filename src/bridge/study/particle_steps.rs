//! The single-fiber mechanical tests on the particle representation: the shared stepping (each
//! load step read at static equilibrium, `particle::relax`), with the same history columns as the
//! line solver. A study supplies its supports, load and readings as a [`ParticleLoad`].

use super::record::{Phase, Recorder};
use crate::bridge::case::{Case, Material};
use crate::bridge::convert::particle_model::{build_chain_model, section};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::math::vector::*;
use crate::particle::relax::RelaxOptions;
use crate::particle::system::{BondLaw, ParticleSystem};

/// The test fiber as a chain of spheres: its end particles, its initial positions and axes.
pub struct Chain {
    pub first: usize,
    pub last: usize,
    /// Initial particle positions (m).
    pub x0: Vec<Vec3>,
    /// Chord length between the end particles (m).
    pub length: f64,
    /// Unit chord direction.
    pub axis: Vec3,
    /// Unit transverse direction (bending and cantilever load).
    pub transverse: Vec3,
    /// axis × transverse.
    pub binormal: Vec3,
    /// Cross-section A, I, J of the fiber (m², m⁴, m⁴).
    pub area: f64,
    pub second_moment: f64,
    pub polar: f64,
    /// Sphere spacing l₀ (m).
    pub spacing: f64,
}

impl Chain {
    /// The middle particle (the bending load point).
    pub fn centre(&self) -> usize {
        (self.first + self.last) / 2
    }
}

/// One equilibrium state of a test.
pub struct Reading {
    /// The test's load value at this step (strain, deflection, rotation or force).
    pub load: f64,
    pub displacement: f64,
    pub rotation: f64,
    pub reaction_force: f64,
    pub reaction_moment: f64,
    pub energy: f64,
    pub iterations: usize,
}

/// What a single-fiber test does to the particle chain.
pub trait ParticleLoad {
    /// Whether the chain needs a particle at its centre (an even number of bonds).
    fn needs_centre(&self) -> bool {
        false
    }
    /// Whether the test needs bonds that carry bending and twist (`bond_model = "rotational"`).
    fn needs_rotational_bonds(&self) -> bool {
        true
    }
    /// Sets the supports; returns the load scale F_ref (N) of the relaxation stopping rule (a
    /// linear estimate of the final reaction).
    fn support(&self, chain: &Chain, system: &mut ParticleSystem, material: &Material) -> f64;
    /// Prescribes the load at load factor λ; returns the load value of the history row.
    fn apply(&self, chain: &Chain, system: &mut ParticleSystem, lambda: f64) -> f64;
    /// Reads (displacement, rotation, reaction force, reaction moment) at equilibrium.
    fn read(&self, chain: &Chain, system: &ParticleSystem, load: f64) -> [f64; 4];
    /// The study's summary keys from the readings of every step.
    fn summarize(
        &self,
        chain: &Chain,
        system: &ParticleSystem,
        readings: &[Reading],
        out: &mut StudyOutput,
    );
}

/// Runs a single-fiber test on the particle model of `fibers` (exactly one fiber) in `steps`
/// load steps.
pub fn run_particle_fiber(
    case: &Case,
    fibers: &FiberSet,
    test: &dyn ParticleLoad,
    steps: usize,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    if fibers.fibers.len() != 1 {
        return Err(StudyError::Input(format!(
            "the particle {} test needs exactly one fiber, the geometry has {}",
            case.test.kind,
            fibers.fibers.len()
        )));
    }
    if case.particle.bond_model == BondLaw::Spring && test.needs_rotational_bonds() {
        return Err(StudyError::Input(format!(
            "particle.bond_model = \"spring\" carries no bending or twist, so the {} test has no \
             stiffness: use bond_model = \"rotational\"",
            case.test.kind
        )));
    }
    let mut model = build_chain_model(&case.material, &case.particle, fibers, test.needs_centre())?;
    let fiber = &fibers.fibers[0];
    let material = case.material(&fiber.material).expect("validated geometry");
    let (area, second_moment, polar) = section(fiber.radius);
    let range = model.fiber_ranges[0].clone();
    let (first, last) = (range.start, range.end - 1);
    let x0 = model.system.particles.position.clone();
    let chord = sub(x0[last], x0[first]);
    let length = norm(chord);
    let axis = scale(chord, 1.0 / length);
    let transverse = transverse_to(axis);
    let chain = Chain {
        first,
        last,
        length,
        axis,
        transverse,
        binormal: cross(axis, transverse),
        area,
        second_moment,
        polar,
        spacing: model.spacing[0],
        x0,
    };
    let sys = &mut model.system;
    let force_scale = test.support(&chain, sys, material);
    if !(force_scale.is_finite() && force_scale > 0.0) {
        return Err(StudyError::Input(format!(
            "the {} test has a zero load: set a non-zero test value",
            case.test.kind
        )));
    }
    let opts = RelaxOptions {
        tolerance: case.particle.equilibrium_tolerance,
        force_scale: force_scale / steps as f64,
        length_scale: chain.spacing,
        max_steps: case.particle.max_relaxation_steps,
    };
    let mut readings = Vec::with_capacity(steps);
    let mut previous = chain.x0.clone();
    recorder.particles(sys)?;
    for step in 1..=steps {
        let lambda = step as f64 / steps as f64;
        // Predictor: extrapolate the free particles from the last two equilibria.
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
        let load = test.apply(&chain, sys, lambda);
        let report = sys
            .solve_static(&opts)
            .map_err(|m| StudyError::Solver(format!("load step {step}/{steps}: {m}")))?;
        let [displacement, rotation, reaction_force, reaction_moment] =
            test.read(&chain, sys, load);
        let reading = Reading {
            load,
            displacement,
            rotation,
            reaction_force,
            reaction_moment,
            energy: sys.bond_energy,
            iterations: report.steps,
        };
        if ![
            reading.displacement,
            reading.reaction_force,
            reading.reaction_moment,
            reading.energy,
        ]
        .iter()
        .all(|v| v.is_finite())
        {
            return Err(StudyError::Solver(format!(
                "load step {step}/{steps}: non-finite state"
            )));
        }
        readings.push(reading);
        recorder.particles(sys)?;
        recorder.progress(Phase::LoadStep, step, steps);
    }

    let mut out = StudyOutput {
        history: History::new(&HISTORY_COLUMNS),
        ..StudyOutput::default()
    };
    for (k, r) in readings.iter().enumerate() {
        out.history.push(vec![
            (k + 1) as f64,
            r.load,
            r.displacement,
            r.rotation,
            r.reaction_force,
            r.reaction_moment,
            r.energy,
            r.iterations as f64,
        ]);
    }
    test.summarize(&chain, &model.system, &readings, &mut out);
    out.count("particles", model.system.particles.len());
    out.count("bonds", model.system.bonds.len());
    out.set("sphere_spacing_m", chain.spacing);
    out.count(
        "relaxation_steps",
        readings.iter().map(|r| r.iterations).sum::<usize>(),
    );
    Ok(out)
}

/// A unit vector normal to `axis`: ŷ made orthogonal to it, or ẑ when the axis is near ŷ.
pub fn transverse_to(axis: Vec3) -> Vec3 {
    let guess = if axis[1].abs() < 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    unit_or_zero(sub(guess, scale(axis, dot(guess, axis))))
}
