//! `[test] kind = "oscillatory_shear"`: the storage and loss moduli of a resin network in small
//! oscillatory pure shear ε_a = ½γ sin ωt, ε_b = −½γ sin ωt of its periodic box, for each of
//! `frequencies` (Hz), with the bond dampers of `particle.bond_damping_ratio` (Kelvin–Voigt
//! bonds: γ_n = 2ζ√(k_n m*), …).
//!
//! **Why not explicit dynamics.** The bonds of µm spheres ring at ω₀ = √(k_n/m) ~ 10⁸ rad/s
//! (5 µm phenolic: √(1e4 N/m / 1.3e-13 kg) ≈ 3e8 rad/s), so a period at 0.1–10 Hz is 10⁸–10¹⁰
//! stable time steps. At such frequencies (ω/ω₀ ≪ 1) the response is the low-frequency limit of
//! K u + C u̇ + M ü = f(ε(t)), exact to O((ω/ω₀)²) ~ 1e-14: the displacement follows the static
//! solution u(t) = û sin ωt (û the pure-shear solve at amplitude γ), so
//!
//!   G′ = (σ_aa − σ_bb)/(2γ) of the static solve (the shear modulus, as `resin_shear`),
//!   G″ = ω D / (V γ²),  tan δ = G″/G′,
//!
//! with D = ûᵀ C û the dissipation of the dampers at the velocity field û
//! ([`super::resin_steps::damping_dissipation`]): ω D π is the energy they take per cycle and
//! π V G″ γ² the work of the stress over a cycle. For dampers proportional to the springs
//! (C = τK) D = τ ûᵀKû = τ V G γ², so G″ = ωτG: a Kelvin–Voigt solid. A central-spring network
//! (`bond_model = "spring"`, normal damping only, equal masses) has C = τK with
//! τ = 2ζ√(m*/k_n), m* = m/2 — the analytic check of `tests/resin.rs`. A frequency with
//! ω ≥ 0.01 ω₀ is refused (inertia would matter; explicit dynamics is not implemented).
//! G′, G″ are averaged over the three coordinate planes.

use super::record::{Phase, Recorder};
use super::resin_steps::{calibrated_model, damping_dissipation, network_summary, Needs};
use super::{check_load, Study, TestKeys};
use crate::bridge::case::{Case, CaseError};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

/// The oscillatory_shear keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillatoryShear {
    /// Frequencies f of the sweep (Hz, > 0).
    pub frequencies: Vec<f64>,
    /// Shear strain amplitude γ (−), small; default 1e-5.
    #[serde(default = "default_amplitude")]
    pub amplitude: f64,
}

fn default_amplitude() -> f64 {
    1e-5
}

impl TestKeys for OscillatoryShear {
    const KIND: &'static str = "oscillatory_shear";
    const TABLES: &'static [&'static str] = &["particle", "resin"];
    const LOAD: &'static str = "test.amplitude";
    const PARTICLE_SET: bool = true;
    const FIBERS: bool = false;
}

impl Study for OscillatoryShear {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_load(path, "test.amplitude", self.amplitude)?;
        if self.amplitude.abs() >= 0.01 {
            return Err(CaseError::new(
                path,
                "test.amplitude",
                format!("a linear response needs a small amplitude, |γ| < 0.01; got {}", self.amplitude),
            ));
        }
        if self.frequencies.is_empty() {
            return Err(CaseError::new(
                path,
                "test.frequencies",
                "give at least one frequency (Hz)".into(),
            ));
        }
        if let Some(f) = self.frequencies.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
            return Err(CaseError::new(
                path,
                "test.frequencies",
                format!("every frequency must be a finite number > 0 (Hz), got {f}"),
            ));
        }
        super::resin_steps::check_network_settings(case, path)
    }

    fn steps(&self) -> usize {
        3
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
        let sys = &model.system;
        let mass = sys.particles.mass[0];
        let omega0 = (sys.bonds.stiffness.iter().map(|k| k.normal).fold(f64::INFINITY, f64::min)
            / mass)
            .sqrt();
        let highest = self.frequencies.iter().copied().fold(0.0, f64::max);
        if 2.0 * PI * highest >= 0.01 * omega0 {
            return Err(StudyError::Input(format!(
                "test.frequencies: {highest} Hz is not far below the bonds' own frequency \
                 ω₀/2π = {:.3e} Hz (inertia matters; only the low-frequency limit is \
                 implemented): keep every frequency below {:.3e} Hz",
                omega0 / (2.0 * PI),
                0.01 * omega0 / (2.0 * PI)
            )));
        }
        let volume = sys.domain.volume().expect("a periodic network");
        let gamma = self.amplitude;
        let (mut storage, mut loss_per_omega) = (0.0, 0.0);
        for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            let mut e = [0.0; 3];
            e[a] = 0.5 * gamma;
            e[b] = -0.5 * gamma;
            model.solve_at(e)?;
            let s = model.state().stress;
            storage += (s[a][a] - s[b][b]) / (2.0 * gamma) / 3.0;
            loss_per_omega += damping_dissipation(&model.system) / (volume * gamma * gamma) / 3.0;
            recorder.progress(Phase::LoadStep, k + 1, 3);
        }
        let mut history = History::new(&[
            "step",
            "frequency_hz",
            "storage_modulus_pa",
            "loss_modulus_pa",
            "tan_delta",
        ]);
        for (k, f) in self.frequencies.iter().enumerate() {
            let loss = 2.0 * PI * f * loss_per_omega;
            history.push(vec![k as f64, *f, storage, loss, loss / storage]);
        }
        let mut out = StudyOutput::default();
        network_summary(case, &mut out);
        out.set("storage_modulus_pa", storage);
        out.set("viscosity_pa_s", loss_per_omega);
        out.set("relaxation_time_s", loss_per_omega / storage);
        out.set("particle_mass_kg", mass);
        out.set("bond_frequency_rad_per_s", omega0);
        out.count("iterations", model.iterations);
        calibration.report(&mut out);
        out.history = history;
        Ok(out)
    }
}
