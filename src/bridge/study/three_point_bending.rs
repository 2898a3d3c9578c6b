//! `[test] kind = "three_point_bending"`: a simply supported fiber (pinned and roller ends,
//! rotation free) whose centre is pushed transversely by `deflection` (m). Reports the
//! small-deflection stiffness (48 E I / L³ for a slender beam), the final reaction force and, with
//! `[damage]` (line), the flexural strength E ε_eq at the peak force.

use super::record::Recorder;
use super::line_steps::{
    fiber_summary, line_fiber, node_dofs, record_failure, run_steps, solver_error,
};
use super::particle_steps::{run_particle_fiber, Chain, ParticleLoad, Reading};
use super::{check_load, check_steps, Study, TestKeys};
use crate::bridge::case::{Case, CaseError, Material, Representation};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::line::solver::{Loading, Solver};
use crate::math::vector::{add, dot, norm, scale, sub, to_rotation_vector, Vec3};
use crate::particle::state::Constraint;
use crate::particle::system::ParticleSystem;
use serde::Deserialize;
use std::path::Path;

/// The three-point bending keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreePointBending {
    /// Transverse displacement of the centre (m).
    pub deflection: f64,
    pub steps: usize,
}

impl TestKeys for ThreePointBending {
    const KIND: &'static str = "three_point_bending";
    const TABLES: &'static [&'static str] = &["line", "particle", "damage"];
    const LOAD: &'static str = "test.deflection";
}

impl Study for ThreePointBending {
    fn check(&self, _case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_load(path, "test.deflection", self.deflection)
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
        match case.representation {
            Representation::Line => self.run_line(case, fibers, recorder),
            Representation::Particle => {
                run_particle_fiber(case, fibers, self, self.steps, recorder)
            }
        }
    }
}

impl ThreePointBending {
    /// Line: first node pinned, last node on a roller along x, the first segment's twist held;
    /// the centre node's y prescribed.
    fn run_line(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let fiber = line_fiber(case, fibers, true)?;
        let mut out = StudyOutput::default();
        fiber_summary(&fiber, &mut out);
        let (model, state, settings, span) =
            (fiber.model, fiber.state, fiber.settings, fiber.chord);
        let n_seg = model.segments.len();
        if n_seg % 2 != 0 {
            return Err(StudyError::Input(format!(
                "three_point_bending needs a node at the centre: `geometry.segments` must be even, got {n_seg}"
            )));
        }
        let last = model.fibers[0].nodes.end - 1;
        let centre = n_seg / 2;
        let [_, cy, _] = node_dofs(&model, centre);
        let [_, ly, lz] = node_dofs(&model, last);
        let mut fixed = node_dofs(&model, 0).to_vec(); // pinned
        fixed.extend([ly, lz, model.twist_dof[0]]); // roller: slides along x; rotation free at both ends
        let make = |delta: f64| {
            let loading = Loading {
                fixed: fixed.clone(),
                prescribed: vec![(cy, delta)],
                forces: vec![],
                springs: vec![],
                ..Loading::default()
            };
            Solver::new(model.clone(), state.clone(), loading, settings)
        };
        // Small-deflection stiffness from a probe in the linear range (δ = 1e-3 L: the geometric
        // nonlinearity is O(δ²/L²) = 1e-6 there).
        let probe = 1e-3 * span;
        let mut probe_solver = make(probe);
        probe_solver.solve_to(1.0).map_err(solver_error)?;
        let stiffness = probe_solver.internal_forces().gradient[cy] / probe;
        let y0 = state.q[cy];
        let mut solver = make(self.deflection);
        let stepped = run_steps(
            &mut solver,
            self.steps,
            fiber.failure.as_ref(),
            recorder,
            &|s| {
                [
                    s.state.q[cy] - y0,
                    0.0,
                    s.internal_forces().gradient[cy],
                    0.0,
                ]
            },
        )?;
        out.set("bending_stiffness_n_per_m", stiffness);
        out.set(
            "reaction_force_n",
            *stepped
                .history
                .column("reaction_force_n")
                .unwrap()
                .last()
                .unwrap(),
        );
        out.set("deflection_m", self.deflection);
        out.count("newton_iterations", solver.iterations);
        // Flexural strength: the surface stress E ε_eq at the peak force.
        let modulus = solver.model.fibers[0].material.youngs_modulus;
        record_failure(&mut out, &solver, &stepped, &|peak, _| {
            let strain = stepped.equivalent_strain[peak];
            (modulus * strain, strain)
        });
        out.history = stepped.history;
        Ok(out)
    }
}

/// Particles: the first sphere pinned, the last on a roller along the axis, the centre sphere
/// moved transversely (and its spin about the axis held: the rigid spin is a mechanism of the
/// simply supported beam, and no moment about the axis arises in bending).
impl ParticleLoad for ThreePointBending {
    fn needs_centre(&self) -> bool {
        true
    }

    fn support(&self, chain: &Chain, system: &mut ParticleSystem, material: &Material) -> f64 {
        let fixed = |dirs: Vec<Vec3>| Constraint {
            fixed_translation: dirs,
            ..Constraint::default()
        };
        system.constrain(&[chain.first], fixed(Constraint::AXES.to_vec()));
        system.constrain(&[chain.last], fixed(vec![chain.transverse, chain.binormal]));
        system.constrain(
            &[chain.centre()],
            Constraint {
                fixed_translation: vec![chain.transverse],
                fixed_rotation: vec![chain.axis],
                ..Constraint::default()
            },
        );
        48.0 * material.youngs_modulus * chain.second_moment / chain.length.powi(3)
            * self.deflection.abs()
    }

    fn apply(&self, chain: &Chain, system: &mut ParticleSystem, lambda: f64) -> f64 {
        let (first, last, centre) = (chain.first, chain.last, chain.centre());
        let x0 = &chain.x0;
        let p = &mut system.particles.position;
        p[first] = x0[first];
        let slide = dot(sub(p[last], x0[last]), chain.axis);
        p[last] = add(x0[last], scale(chain.axis, slide));
        let c = p[centre];
        let along = sub(
            c,
            scale(chain.transverse, dot(sub(c, x0[centre]), chain.transverse)),
        );
        p[centre] = add(along, scale(chain.transverse, self.deflection * lambda));
        self.deflection * lambda
    }

    fn read(&self, chain: &Chain, system: &ParticleSystem, _load: f64) -> [f64; 4] {
        let p = &system.particles;
        let centre = chain.centre();
        [
            dot(sub(p.position[centre], chain.x0[centre]), chain.transverse),
            norm(to_rotation_vector(p.orientation[chain.first])),
            -dot(p.force[centre], chain.transverse),
            0.0,
        ]
    }

    fn summarize(
        &self,
        _chain: &Chain,
        _system: &ParticleSystem,
        readings: &[Reading],
        out: &mut StudyOutput,
    ) {
        let first = &readings[0];
        out.set(
            "bending_stiffness_n_per_m",
            first.reaction_force / first.displacement,
        );
        out.set(
            "reaction_force_n",
            readings.last().expect("steps >= 1").reaction_force,
        );
    }
}
