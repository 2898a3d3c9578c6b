//! `[test] kind = "torsion"`: one end clamped, the other turned about the fiber axis by `twist`
//! (rad). Reports the torsional stiffness k = M/θ and the shear modulus G = k L / J.

use super::record::Recorder;
use super::line_steps::{fiber_summary, line_fiber, node_dofs, run_steps, slope};
use super::particle_steps::{run_particle_fiber, Chain, ParticleLoad, Reading};
use super::{check_load, check_steps, Study, TestKeys};
use crate::bridge::case::{Case, CaseError, Material, Representation};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::line::solver::{Loading, Solver};
use crate::math::vector::{add, dot, from_rotation_vector, scale, sub, IDENTITY};
use crate::particle::state::Constraint;
use crate::particle::system::ParticleSystem;
use serde::Deserialize;
use std::path::Path;

/// The torsion keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Torsion {
    /// End rotation about the fiber axis (rad).
    pub twist: f64,
    pub steps: usize,
}

impl TestKeys for Torsion {
    const KIND: &'static str = "torsion";
    const TABLES: &'static [&'static str] = &["line", "particle"];
    const LOAD: &'static str = "test.twist";
}

impl Study for Torsion {
    fn check(&self, _case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_load(path, "test.twist", self.twist)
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

impl Torsion {
    /// Line: both ends clamped (frames held), both end nodes held; the end clamp's twist DOF
    /// prescribed.
    fn run_line(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let fiber = line_fiber(case, fibers, false)?;
        let mut out = StudyOutput::default();
        fiber_summary(&fiber, &mut out);
        let (mut model, state, length) = (fiber.model, fiber.state, fiber.chord);
        let last = model.fibers[0].nodes.end - 1;
        model.clamp(&state, 0, true);
        model.clamp(&state, 0, false);
        let end_clamp = model.clamp_dof(0, 1);
        let mut fixed = node_dofs(&model, 0).to_vec();
        fixed.extend(node_dofs(&model, last));
        let polar = model.fibers[0].section.polar_moment();
        let loading = Loading {
            fixed,
            prescribed: vec![(end_clamp, self.twist)],
            forces: vec![],
            springs: vec![],
            ..Loading::default()
        };
        let theta0 = state.q[end_clamp];
        let mut solver = Solver::new(model, state, loading, fiber.settings);
        let history = run_steps(&mut solver, self.steps, None, recorder, &|s| {
            [
                0.0,
                s.state.q[end_clamp] - theta0,
                0.0,
                s.internal_forces().gradient[end_clamp],
            ]
        })?
        .history;
        let k = slope(
            &history.column("rotation_rad").unwrap(),
            &history.column("reaction_moment_nm").unwrap(),
        );
        out.set("torsional_stiffness_nm_per_rad", k);
        out.set("shear_modulus_pa", k * length / polar);
        out.set(
            "reaction_moment_nm",
            *history
                .column("reaction_moment_nm")
                .unwrap()
                .last()
                .unwrap(),
        );
        out.count("newton_iterations", solver.iterations);
        out.history = history;
        Ok(out)
    }
}

/// Particles: the first sphere frozen, the last free to slide along the axis with its
/// orientation prescribed (a rotation of θ λ about the axis).
impl ParticleLoad for Torsion {
    fn support(&self, chain: &Chain, system: &mut ParticleSystem, material: &Material) -> f64 {
        system.constrain(&[chain.first], Constraint::frozen());
        system.constrain(
            &[chain.last],
            Constraint {
                fixed_translation: vec![chain.transverse, chain.binormal],
                fixed_rotation: Constraint::AXES.to_vec(),
                ..Constraint::default()
            },
        );
        material.shear_modulus * chain.polar / chain.length * self.twist.abs() / chain.spacing
    }

    fn apply(&self, chain: &Chain, system: &mut ParticleSystem, lambda: f64) -> f64 {
        let (first, last) = (chain.first, chain.last);
        let p = &mut system.particles.position;
        p[first] = chain.x0[first];
        let slide = dot(sub(p[last], chain.x0[last]), chain.axis);
        p[last] = add(chain.x0[last], scale(chain.axis, slide));
        system.particles.orientation[first] = IDENTITY;
        system.particles.orientation[last] =
            from_rotation_vector(scale(chain.axis, self.twist * lambda));
        self.twist * lambda
    }

    fn read(&self, chain: &Chain, system: &ParticleSystem, load: f64) -> [f64; 4] {
        let p = &system.particles;
        [
            dot(
                sub(p.position[chain.last], chain.x0[chain.last]),
                chain.axis,
            ),
            load,
            -dot(p.force[chain.last], chain.axis),
            -dot(p.torque[chain.last], chain.axis),
        ]
    }

    fn summarize(
        &self,
        chain: &Chain,
        _system: &ParticleSystem,
        readings: &[Reading],
        out: &mut StudyOutput,
    ) {
        let first = &readings[0];
        let k = first.reaction_moment / first.load;
        out.set("torsional_stiffness_nm_per_rad", k);
        out.set("shear_modulus_pa", k * chain.length / chain.polar);
        out.set(
            "reaction_moment_nm",
            readings.last().expect("steps >= 1").reaction_moment,
        );
    }
}
