//! `[test] kind = "resin_tension"`: a resin network stretched to failure under uniaxial stress in
//! its periodic box (no grips; `resin_steps`): the box strained along x in `steps` load steps
//! to `strain`, the lateral strains iterated so that σ_yy = σ_zz = 0, bonds breaking on the
//! rupture criterion event by event. The bond constants are first calibrated on the dense
//! reference network (`[resin]`, `calibration.*` keys). Reports E and ν (unit-strain solves of
//! the intact network), the strength (peak σ_xx), the strain at the peak and the broken bonds.
//!
//! With `integrator = "explicit"` the box is instead stretched along x at the constant
//! engineering strain rate `strain_rate` by damped velocity-Verlet dynamics, the lateral edges
//! held (uniaxial strain), bonds breaking as they reach their critical loads: LAMMPS's `fix
//! deform … erate … remap x` step for step (`resin_explicit`; `export-lammps` writes that deck).

use super::record::{Phase, Recorder};
use super::resin_explicit::{
    explicit_tension, history_every, time_steps, viscous_damping, ExplicitLoading,
};
use super::resin_steps::{
    calibrate, calibrated_model, network_summary, tension_run, Calibration, Needs,
    FAILURE_FRACTION,
};
use super::{check_steps, check_strain, Study, TestKeys};
use crate::bridge::case::{positive, read_table, Case, CaseError};
use crate::bridge::convert::export_lammps::{export_network, NetworkDeck};
use crate::bridge::convert::network::network_system;
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::particle::system::ParticleSystem;
use serde::Deserialize;
use std::path::Path;

/// How the test is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Static equilibrium states under uniaxial stress, break by break (the module doc).
    #[default]
    Static,
    /// Damped dynamics at a constant strain rate under uniaxial strain (`resin_explicit`).
    Explicit,
}

/// The bond constants of an explicit run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BondCalibration {
    /// Calibrated on the dense reference as the static test (unit-strain solves for k_n, k_s;
    /// one static tension run to failure for F_c).
    #[default]
    Static,
    /// The affine law's constants (`convert::network::affine_constants`), no solves: the dense
    /// network's E is then 7–8 % below the target and its strength within ~15 % of it
    /// (notes/resin.md); for networks too large for the static runs.
    Affine,
}

/// The resin_tension keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinTension {
    /// Largest engineering strain ε_x of the box (−); the run stops earlier once the network
    /// has failed.
    pub strain: f64,
    /// Load steps to `strain` (break events come in between); static integrator only.
    #[serde(default)]
    pub steps: Option<usize>,
    /// `"static"` (default) or `"explicit"`.
    #[serde(default)]
    pub integrator: Integrator,
    /// Engineering strain rate ε̇ of the box (1/s); explicit only.
    #[serde(default)]
    pub strain_rate: Option<f64>,
    /// Damping ratio ζ of the box's lowest mode (−), c = 2ζω₁; explicit only, default 1.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Bond constants of an explicit run: `"static"` (default) or `"affine"`.
    #[serde(default)]
    pub calibration: Option<BondCalibration>,
}

/// Default damping ratio of the lowest box mode in an explicit run: critical.
pub const DEFAULT_DAMPING_RATIO: f64 = 1.0;

impl ResinTension {
    /// The explicit loading, if the test is explicit.
    pub fn explicit_loading(&self) -> Option<ExplicitLoading> {
        (self.integrator == Integrator::Explicit).then(|| ExplicitLoading {
            strain_rate: self.strain_rate.expect("checked"),
            strain: self.strain,
            damping_ratio: self.damping_ratio.unwrap_or(DEFAULT_DAMPING_RATIO),
            failure_fraction: FAILURE_FRACTION,
        })
    }

    /// Checks of the keys of each integrator: an error names the key that does not belong.
    fn check_integrator(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        let explicit_only = [
            ("test.strain_rate", self.strain_rate.is_some()),
            ("test.damping_ratio", self.damping_ratio.is_some()),
            ("test.calibration", self.calibration.is_some()),
        ];
        match self.integrator {
            Integrator::Static => {
                let Some(steps) = self.steps else {
                    return Err(CaseError::new(
                        path,
                        "test.steps",
                        "the static integrator needs the number of load steps (e.g. steps = 20)"
                            .into(),
                    ));
                };
                check_steps(path, steps)?;
                if let Some((key, _)) = explicit_only.iter().find(|(_, given)| *given) {
                    return Err(CaseError::new(
                        path,
                        key,
                        "is read by the explicit integrator only: set test.integrator = \
                         \"explicit\" or remove it"
                            .into(),
                    ));
                }
            }
            Integrator::Explicit => {
                if self.steps.is_some() {
                    return Err(CaseError::new(
                        path,
                        "test.steps",
                        "the explicit run's time steps are strain / (strain_rate × Δt) \
                         (Δt: particle.timestep or half the stable step); remove test.steps"
                            .into(),
                    ));
                }
                let Some(rate) = self.strain_rate else {
                    return Err(CaseError::new(
                        path,
                        "test.strain_rate",
                        "the explicit integrator needs the engineering strain rate (1/s)".into(),
                    ));
                };
                positive(path, "test.strain_rate", rate)?;
                if let Some(zeta) = self.damping_ratio {
                    positive(path, "test.damping_ratio", zeta)?;
                }
                if case.particle.damping != 0.0 {
                    return Err(CaseError::new(
                        path,
                        "particle.damping",
                        "the explicit resin_tension damps the box's lowest mode by \
                         test.damping_ratio (c = 2ζω₁); remove particle.damping"
                            .into(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The calibration and the particle system of an explicit run of `case` (a network) with
/// bond constants by `calibration`: the system of `convert::network::network_system`, nothing
/// held, breakable at the calibrated (or affine) critical force.
pub fn explicit_system(
    case: &Case,
    calibration: BondCalibration,
) -> Result<(Calibration, ParticleSystem), StudyError> {
    let calibration = match calibration {
        BondCalibration::Static => calibrate(
            case,
            Needs {
                mechanics: true,
                strength: true,
                conduction: None,
            },
        )?,
        BondCalibration::Affine => {
            let mut c = calibrate(case, Needs::default())?;
            if c.targets.tensile_strength.is_none() {
                return Err(StudyError::Input(
                    "the test breaks bonds: give `resin.tensile_strength` or the material's \
                     tensile_strength (Pa)"
                        .into(),
                ));
            }
            c.constants.critical_force = c.affine.critical_force;
            c
        }
    };
    let (set, summary) = case.particle_set().expect("checked: a network");
    let material = case
        .material(&set.material)
        .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", set.material)))?;
    let system = network_system(
        set,
        material,
        &calibration.constants,
        &case.particle,
        summary.packed_particles,
    );
    Ok((calibration, system))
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
        self.check_integrator(case, path)?;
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
        self.steps.unwrap_or(1)
    }

    fn run(
        &self,
        case: &Case,
        _fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError> {
        if let Some(loading) = self.explicit_loading() {
            return run_explicit(
                case,
                &loading,
                self.calibration.unwrap_or_default(),
                recorder,
            );
        }
        let (calibration, mut model) = calibrated_model(
            case,
            Needs {
                mechanics: true,
                strength: true,
                conduction: None,
            },
        )?;
        recorder.particles(&model.system)?;
        let steps = self.steps.expect("checked");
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

/// The explicit run (`resin_explicit`) and its summary and history.
fn run_explicit(
    case: &Case,
    loading: &ExplicitLoading,
    calibration: BondCalibration,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let (calibration, mut system) = explicit_system(case, calibration)?;
    recorder.particles(&system)?;
    let volume = system.domain.volume().expect("a periodic box");
    let density = system.particles.mass.iter().sum::<f64>() / volume;
    let length = system.domain.length[0].expect("a periodic box");
    let run = explicit_tension(&mut system, loading, |k, n, s| {
        recorder.progress(Phase::LoadStep, k, n);
        recorder.particles(s)
    })?;
    let [cxx, cyx, czx] = run.modulus;
    // Isotropic inversion of the uniaxial-strain column: C_xx = λ + 2μ, C_yx = λ.
    let lateral = 0.5 * (cyx + czx);
    let nu = lateral / (cxx + lateral);
    let e = cxx - 2.0 * lateral * lateral / (cxx + lateral);
    let sound_speed = (cxx / density).sqrt();
    let mut out = StudyOutput::default();
    network_summary(case, &mut out);
    out.summary
        .insert("integrator".into(), "explicit".into());
    out.set("uniaxial_strain_modulus_pa", cxx);
    out.set("lateral_modulus_pa", lateral);
    out.set("youngs_modulus_pa", e);
    out.set("poisson_ratio", nu);
    out.set("strength_pa", run.strength);
    out.set("failure_strain", run.failure_strain);
    if let Some(e) = run.first_break_strain {
        out.set("first_break_strain", e);
    }
    let broken = system.bonds.broken.iter().filter(|&&b| b).count();
    out.count("broken_bonds", broken);
    out.set(
        "broken_bond_fraction",
        broken as f64 / system.bonds.len().max(1) as f64,
    );
    out.summary.insert("failed".into(), run.failed.into());
    out.count("steps", run.steps);
    out.count("planned_steps", run.planned_steps);
    out.set("timestep_s", system.dt);
    out.set("strain_rate_per_s", loading.strain_rate);
    out.set("damping_per_s", run.damping);
    out.set("lowest_box_mode_rad_per_s", run.lowest_mode);
    out.set("sound_speed_m_per_s", sound_speed);
    out.set("transit_strain", loading.strain_rate * length / sound_speed);
    out.set("stepping_seconds", run.seconds);
    out.set("steps_per_second", run.steps as f64 / run.seconds);
    calibration.report(&mut out);
    out.set(
        "calibration.normal_stiffness_n_per_m",
        calibration.constants.normal_stiffness,
    );
    out.set(
        "calibration.shear_stiffness_n_per_m",
        calibration.constants.shear_stiffness,
    );
    out.set(
        "calibration.critical_force_n",
        calibration.constants.critical_force,
    );
    let mut history = History::new(&[
        "step",
        "time_s",
        "strain",
        "stress_pa",
        "stress_yy_pa",
        "stress_zz_pa",
        "broken",
    ]);
    for s in &run.samples {
        history.push(vec![
            s.step as f64,
            s.time,
            s.strain,
            s.stress[0][0],
            s.stress[1][1],
            s.stress[2][2],
            s.broken as f64,
        ]);
    }
    out.history = history;
    Ok(out)
}

/// `export-lammps` of an explicit `resin_tension` (`None` for any other test): the network
/// with the bond constants of the run ([`explicit_system`]) and the deck of the same run
/// (`NetworkDeck::ExplicitTension`: same Δt, step count, strain rate, damping, history rows).
pub fn export_explicit_deck(case: &Case, dir: &Path) -> Option<Result<(), StudyError>> {
    if case.test.kind != ResinTension::KIND {
        return None;
    }
    let keys: ResinTension = read_table(&case.test.keys, "test").ok()?;
    let loading = keys.explicit_loading()?;
    Some((|| {
        let (_, system) = explicit_system(case, keys.calibration.unwrap_or_default())?;
        let steps = time_steps(loading.strain, loading.strain_rate, system.dt);
        let deck = NetworkDeck::ExplicitTension {
            strain_rate: loading.strain_rate,
            damping: viscous_damping(&system, &loading),
            steps,
            every: history_every(steps),
        };
        export_network(&case.name, &system, deck, dir)
    })())
}
