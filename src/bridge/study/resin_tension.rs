//! `[test] kind = "resin_tension"`: a resin network stretched to failure under uniaxial stress in
//! its periodic box (no grips; `resin_steps`): the box strained along x in `steps` load steps
//! to `strain`, the lateral strains iterated so that σ_yy = σ_zz = 0, bonds breaking on the
//! rupture criterion event by event. The bond constants are first calibrated on the dense
//! reference network (`[resin]`, `calibration.*` keys). Reports E and ν (unit-strain solves of
//! the intact network), the strength (peak σ_xx), the strain at the peak and the broken bonds.

use super::record::{Phase, Recorder};
use super::resin_steps::{
    calibrated_model, network_summary, tension_run, Needs, FAILURE_FRACTION,
};
use super::{check_steps, check_strain, Study, TestKeys};
use crate::bridge::case::{Case, CaseError};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use serde::Deserialize;
use std::path::Path;

/// The resin_tension keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinTension {
    /// Largest engineering strain ε_x of the box (−); the run stops earlier once the network
    /// has failed.
    pub strain: f64,
    /// Load steps to `strain` (break events come in between).
    pub steps: usize,
}

impl TestKeys for ResinTension {
    const KIND: &'static str = "resin_tension";
    const TABLES: &'static [&'static str] = &["particle", "resin"];
    const LOAD: &'static str = "test.strain";
    const PARTICLE_SET: bool = true;
    const FIBERS: bool = false;
}

impl Study for ResinTension {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_steps(path, self.steps)?;
        check_strain(path, "test.strain", self.strain)?;
        if self.strain <= 0.0 {
            return Err(CaseError::new(
                path,
                "test.strain",
                format!("a tension test stretches: must be > 0, got {}", self.strain),
            ));
        }
        super::resin_steps::check_network_settings(case, path)
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn run(
        &self,
        case: &Case,
        _fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let (calibration, mut model) = calibrated_model(
            case,
            Needs {
                mechanics: true,
                strength: true,
                conduction: None,
            },
        )?;
        recorder.particles(&model.system)?;
        let steps = self.steps;
        let run = tension_run(&mut model, self.strain, steps, FAILURE_FRACTION, |k, m| {
            recorder.progress(Phase::LoadStep, k, steps);
            recorder.particles(&m.system)
        })?;
        let mut out = StudyOutput::default();
        network_summary(case, &mut out);
        out.set("youngs_modulus_pa", run.elastic.youngs_modulus);
        out.set("poisson_ratio", run.elastic.poisson_ratio);
        out.set("strength_pa", run.strength);
        out.set("failure_strain", run.failure_strain);
        let broken = model.system.bonds.broken.iter().filter(|&&b| b).count();
        out.count("broken_bonds", broken);
        out.set(
            "broken_bond_fraction",
            broken as f64 / model.system.bonds.len().max(1) as f64,
        );
        out.summary.insert("failed".into(), run.failed.into());
        out.count("break_events", run.events);
        out.count("iterations", model.iterations);
        calibration.report(&mut out);
        let mut history = History::new(&[
            "step",
            "strain",
            "stress_pa",
            "lateral_strain_y",
            "lateral_strain_z",
            "broken",
        ]);
        for (k, s) in run.states.iter().enumerate() {
            history.push(vec![
                k as f64,
                s.strain[0],
                s.stress[0][0],
                s.strain[1],
                s.strain[2],
                s.broken as f64,
            ]);
        }
        out.history = history;
        Ok(out)
    }
}
