//! `[test] kind = "tension"`: one fiber pulled along its axis to an engineering `strain`, the
//! first end held. Reports the Young's modulus E = slope(F, ε) / A (least squares through the
//! origin over the elastic rows) and, with `[damage]` (line), the strength and failure strain.

use super::record::Recorder;
use super::line_steps::{
    fiber_summary, line_fiber, node_dofs, record_failure, run_steps, strain_force_slope,
};
use super::particle_steps::{run_particle_fiber, Chain, ParticleLoad, Reading};
use super::{check_steps, check_strain, Study, TestKeys};
use crate::bridge::case::{Case, CaseError, Material, Representation};
use crate::bridge::convert::export_lammps::LammpsRun;
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::line::solver::{Loading, Solver};
use crate::math::vector::{add, dot, scale, sub};
use crate::particle::state::Constraint;
use crate::particle::system::ParticleSystem;
use serde::Deserialize;
use std::path::Path;

/// The tension keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tension {
    /// Final engineering strain ε of the last node along the fiber axis (−).
    pub strain: f64,
    pub steps: usize,
}

impl TestKeys for Tension {
    const KIND: &'static str = "tension";
    const TABLES: &'static [&'static str] = &["line", "particle", "damage"];
    const LOAD: &'static str = "test.strain";
}

impl Study for Tension {
    fn check(&self, _case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_strain(path, "test.strain", self.strain)
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn lammps_run(&self, _case: &Case, _fibers: &FiberSet) -> Result<Option<LammpsRun>, StudyError> {
        Ok(Some(LammpsRun::Tension {
            strain: self.strain,
        }))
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

impl Tension {
    /// Line: the last node moved along x by ε × chord; the first node held, the last node's
    /// transverse coordinates and the first segment's twist held.
    fn run_line(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let fiber = line_fiber(case, fibers, true)?;
        let mut out = StudyOutput::default();
        fiber_summary(&fiber, &mut out);
        let (model, chord) = (fiber.model, fiber.chord);
        let last = model.fibers[0].nodes.end - 1;
        let [ax, ay, az] = node_dofs(&model, last);
        let area = model.fibers[0].section.area();
        let mut fixed = node_dofs(&model, 0).to_vec();
        fixed.extend([ay, az, model.twist_dof[0]]);
        let loading = Loading {
            fixed,
            prescribed: vec![(ax, self.strain * chord)],
            forces: vec![],
            springs: vec![],
            ..Loading::default()
        };
        let mut solver = Solver::new(model, fiber.state, loading, fiber.settings);
        let stepped = run_steps(
            &mut solver,
            self.steps,
            fiber.failure.as_ref(),
            recorder,
            &|s| {
                let f = s.internal_forces().gradient[ax];
                [s.state.q[ax] - chord, 0.0, f, 0.0]
            },
        )?;
        let (strains, forces, stiffness) = strain_force_slope(&stepped, chord);
        out.set("youngs_modulus_pa", stiffness / area);
        record_failure(&mut out, &solver, &stepped, &|peak, force| {
            (force / area, strains[peak])
        });
        out.set("reaction_force_n", *forces.last().unwrap());
        out.set("final_strain", *strains.last().unwrap());
        out.count("newton_iterations", solver.iterations);
        out.history = stepped.history;
        Ok(out)
    }
}

/// Particles: both end spheres frozen, the last moved along the axis by ε λ L.
impl ParticleLoad for Tension {
    fn needs_rotational_bonds(&self) -> bool {
        false
    }

    fn support(&self, chain: &Chain, system: &mut ParticleSystem, material: &Material) -> f64 {
        system.constrain(&[chain.first], Constraint::frozen());
        system.constrain(&[chain.last], Constraint::frozen());
        material.youngs_modulus * chain.area * self.strain.abs()
    }

    fn apply(&self, chain: &Chain, system: &mut ParticleSystem, lambda: f64) -> f64 {
        let u = self.strain * lambda * chain.length;
        let p = &mut system.particles.position;
        p[chain.first] = chain.x0[chain.first];
        p[chain.last] = add(chain.x0[chain.last], scale(chain.axis, u));
        self.strain * lambda
    }

    fn read(&self, chain: &Chain, system: &ParticleSystem, _load: f64) -> [f64; 4] {
        let p = &system.particles;
        [
            dot(
                sub(p.position[chain.last], chain.x0[chain.last]),
                chain.axis,
            ),
            0.0,
            -dot(p.force[chain.last], chain.axis),
            0.0,
        ]
    }

    fn summarize(
        &self,
        chain: &Chain,
        _system: &ParticleSystem,
        readings: &[Reading],
        out: &mut StudyOutput,
    ) {
        // Least-squares slope through the origin of reaction force vs strain.
        let (sxy, sxx) = readings.iter().fold((0.0, 0.0), |(a, b), r| {
            (a + r.load * r.reaction_force, b + r.load * r.load)
        });
        out.set("youngs_modulus_pa", sxy / sxx / chain.area);
        out.set(
            "reaction_force_n",
            readings.last().expect("steps >= 1").reaction_force,
        );
    }
}
