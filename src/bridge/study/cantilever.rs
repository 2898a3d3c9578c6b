//! `[test] kind = "cantilever"`: one end clamped, a transverse `tip_force` (N, fixed direction)
//! on the other. Reports the tip deflection, axial tip displacement and tip rotation (compare
//! with the elastica, `line::elastica`).

use super::record::Recorder;
use super::line_steps::{fiber_summary, line_fiber, node_dofs, run_steps};
use super::particle_steps::{run_particle_fiber, Chain, ParticleLoad, Reading};
use super::{check_load, check_steps, Study, TestKeys};
use crate::bridge::case::{Case, CaseError, Material, Representation};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::line::solver::{Loading, Solver};
use crate::math::vector::{dot, norm, scale, sub, to_rotation_vector};
use crate::particle::state::Constraint;
use crate::particle::system::ParticleSystem;
use serde::Deserialize;
use std::path::Path;

/// The cantilever keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cantilever {
    /// Transverse tip force (N), fixed in direction.
    pub tip_force: f64,
    pub steps: usize,
}

impl TestKeys for Cantilever {
    const KIND: &'static str = "cantilever";
    const TABLES: &'static [&'static str] = &["line", "particle"];
    const LOAD: &'static str = "test.tip_force";
}

impl Study for Cantilever {
    fn check(&self, _case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_load(path, "test.tip_force", self.tip_force)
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

impl Cantilever {
    /// Line: the first node held and its frame clamped; the tip force on the last node's y.
    fn run_line(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let fiber = line_fiber(case, fibers, false)?;
        let mut out = StudyOutput::default();
        fiber_summary(&fiber, &mut out);
        let (mut model, state) = (fiber.model, fiber.state);
        let last = model.fibers[0].nodes.end - 1;
        let last_seg = model.fibers[0].segments.end - 1;
        model.clamp(&state, 0, true);
        let [tx, ty, _] = node_dofs(&model, last);
        let [_, ry, _] = node_dofs(&model, 0);
        let (x0, y0) = (state.q[tx], state.q[ty]);
        let loading = Loading {
            fixed: node_dofs(&model, 0).to_vec(),
            prescribed: vec![],
            forces: vec![(ty, self.tip_force)],
            springs: vec![],
            ..Loading::default()
        };
        let mut solver = Solver::new(model, state, loading, fiber.settings);
        let history = run_steps(&mut solver, self.steps, None, recorder, &|s| {
            let t = s.model.frame(&s.state, last_seg)[0];
            let joint = s.model.fibers[0].joints.last().unwrap();
            let moment = joint.law.moment(s.model.joint_angle(&s.state, 0, joint));
            let bending = (moment[1] * moment[1] + moment[2] * moment[2]).sqrt();
            [
                s.state.q[ty] - y0,
                t[1].atan2(t[0]),
                s.internal_forces().gradient[ry],
                bending,
            ]
        })?
        .history;
        out.set("tip_deflection_m", solver.state.q[ty] - y0);
        out.set("tip_axial_displacement_m", solver.state.q[tx] - x0);
        out.set(
            "tip_rotation_rad",
            *history.column("rotation_rad").unwrap().last().unwrap(),
        );
        out.count("newton_iterations", solver.iterations);
        out.history = history;
        Ok(out)
    }
}

/// Particles: the first sphere frozen, the tip force on the last sphere along the transverse
/// direction.
impl ParticleLoad for Cantilever {
    fn support(&self, chain: &Chain, system: &mut ParticleSystem, _material: &Material) -> f64 {
        system.constrain(&[chain.first], Constraint::frozen());
        self.tip_force.abs()
    }

    fn apply(&self, chain: &Chain, system: &mut ParticleSystem, lambda: f64) -> f64 {
        system.particles.position[chain.first] = chain.x0[chain.first];
        system.external_forces =
            vec![(chain.last, scale(chain.transverse, self.tip_force * lambda))];
        self.tip_force * lambda
    }

    fn read(&self, chain: &Chain, system: &ParticleSystem, _load: f64) -> [f64; 4] {
        let p = &system.particles;
        [
            dot(
                sub(p.position[chain.last], chain.x0[chain.last]),
                chain.transverse,
            ),
            norm(to_rotation_vector(p.orientation[chain.last])),
            dot(p.force[chain.first], chain.transverse),
            dot(p.torque[chain.first], chain.binormal),
        ]
    }

    fn summarize(
        &self,
        chain: &Chain,
        system: &ParticleSystem,
        readings: &[Reading],
        out: &mut StudyOutput,
    ) {
        let last = readings.last().expect("steps >= 1");
        out.set("tip_deflection_m", last.displacement);
        let p = &system.particles;
        out.set(
            "tip_axial_displacement_m",
            dot(
                sub(p.position[chain.last], chain.x0[chain.last]),
                chain.axis,
            ),
        );
        out.set("tip_rotation_rad", last.rotation);
        out.set("reaction_force_n", last.reaction_force);
    }
}
