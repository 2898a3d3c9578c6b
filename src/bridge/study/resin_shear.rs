//! `[test] kind = "resin_shear"`: the shear modulus of a resin network by shearing its periodic
//! box (no grips; `resin_steps`) in each coordinate plane (a, b), at static equilibrium:
//! `mode = "pure"` (default) ε_a = γ/2, ε_b = −γ/2, G_ab = (σ_aa − σ_bb)/(2γ) (the box keeps
//! its shape class); `mode = "simple"` F = I + γ e_a ⊗ e_b (the box tilted by γ L_b, as a lab's
//! shear or LAMMPS's `fix deform xy`), G_ab = σ_ab/γ. The shear modulus is their mean over the
//! three planes (the random network is isotropic up to its sampling noise, reported as the
//! spread); the two modes measure (C₁₁ − C₁₂)/2 and C₄₄ of the network, equal for an isotropic
//! one. Three unit-strain solves of the same network give its E and ν along x as well (the
//! elastic part of `resin_tension`, without breaking bonds). The bonds are calibrated on the
//! dense reference network first (`calibration.*`).

use super::record::{Phase, Recorder};
use super::resin_steps::{calibrated_model, elastic_x, network_summary, Needs};
use super::{check_load, Study, TestKeys};
use crate::bridge::case::{Case, CaseError};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use serde::Deserialize;
use std::path::Path;

/// The resin_shear keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinShear {
    /// Engineering shear strain γ (−), small: the bonds stay intact.
    #[serde(default = "default_shear_strain")]
    pub shear_strain: f64,
    /// Pure shear of the box's edges or simple shear by tilting it.
    #[serde(default)]
    pub mode: ShearMode,
}

/// How the box is sheared.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShearMode {
    /// ε_a = γ/2, ε_b = −γ/2.
    #[default]
    Pure,
    /// F = I + γ e_a ⊗ e_b.
    Simple,
}

fn default_shear_strain() -> f64 {
    1e-4
}

impl TestKeys for ResinShear {
    const KIND: &'static str = "resin_shear";
    const TABLES: &'static [&'static str] = &["particle", "resin"];
    const LOAD: &'static str = "test.shear_strain";
    const PARTICLE_SET: bool = true;
    const FIBERS: bool = false;
}

impl Study for ResinShear {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_load(path, "test.shear_strain", self.shear_strain)?;
        if self.shear_strain.abs() >= 0.1 {
            return Err(CaseError::new(
                path,
                "test.shear_strain",
                format!(
                    "the shear modulus is a small-strain figure: |γ| must be < 0.1, got {}",
                    self.shear_strain
                ),
            ));
        }
        super::resin_steps::check_network_settings(case, path)
    }

    /// One solve per coordinate plane, three unit strains.
    fn steps(&self) -> usize {
        6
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
                ..Needs::default()
            },
        )?;
        let mut history = History::new(&["step", "plane", "shear_strain", "shear_modulus_pa"]);
        let mut moduli = Vec::new();
        // Planes xy, yz, zx (a simple shear takes a < b: xy, yz, xz).
        for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            let g = match self.mode {
                ShearMode::Pure => model.pure_shear_modulus(a, b, self.shear_strain)?,
                ShearMode::Simple => {
                    model.simple_shear_modulus(a.min(b), a.max(b), self.shear_strain)?
                }
            };
            history.push(vec![k as f64, k as f64, self.shear_strain, g]);
            moduli.push(g);
            recorder.progress(Phase::LoadStep, k + 1, 6);
        }
        let elastic = elastic_x(&model.stiffness_columns()?);
        recorder.progress(Phase::LoadStep, 6, 6);
        let mean = moduli.iter().sum::<f64>() / 3.0;
        let spread = moduli.iter().map(|g| (g - mean).abs()).fold(0.0, f64::max);
        let mut out = StudyOutput::default();
        network_summary(case, &mut out);
        out.set("shear_modulus_pa", mean);
        out.set("shear_modulus_spread_pa", spread);
        out.set("shear_modulus_xy_pa", moduli[0]);
        out.set("shear_modulus_yz_pa", moduli[1]);
        out.set("shear_modulus_zx_pa", moduli[2]);
        out.set("youngs_modulus_pa", elastic.youngs_modulus);
        out.set("poisson_ratio", elastic.poisson_ratio);
        out.count("iterations", model.iterations);
        calibration.report(&mut out);
        out.history = history;
        Ok(out)
    }
}
