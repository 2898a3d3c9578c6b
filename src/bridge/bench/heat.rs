//! `fibermech bench heat`: steady-state heat on straight chains, direct sparse solve against
//! explicit stepping.

use crate::bridge::case::{HeatSettings, Material, Representation};
use crate::bridge::geometry::{straight_fiber, FiberSet};
use crate::bridge::output::report::StudyError;
use crate::bridge::study::conductivity::{Conductivity, HeatMethod, ThermalModel};
use crate::bridge::study::record::Recorder;
use std::f64::consts::PI;

/// One row of [`bench_heat`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeatBenchRow {
    pub spheres: usize,
    /// Direct solve: assembly, Cholesky and solve (s).
    pub direct_seconds: f64,
    /// Explicit steps to a flux balance of 1e-6 (measured, or extrapolated when `extrapolated`).
    pub explicit_steps: f64,
    /// Explicit wall time (s), measured or extrapolated from the measured time per step.
    pub explicit_seconds: f64,
    /// Whether the explicit figures are extrapolated: the predicted run exceeds
    /// `max_explicit_steps`, so the step count is scaled from the last completed size by the
    /// slowest chain mode, steps ∝ 1 / (1 − cos(π / (N − 1))), and the time per step is measured
    /// over a short run.
    pub extrapolated: bool,
    /// |k_direct / k_explicit − 1| when the explicit run was made.
    pub relative_difference: Option<f64>,
}

/// Steps timed to extrapolate an explicit run that is too long to make.
const EXTRAPOLATION_STEPS: usize = 1000;

/// Benchmark: direct solve against explicit stepping (flux balance 1e-6, half the stable step) for
/// straight IM7 chains of `sizes` spheres (ascending) at spacing 2r, held at 400 K and 300 K.
/// Explicit runs predicted to need more than `max_explicit_steps` are extrapolated (see
/// [`HeatBenchRow`]); the first size is always run.
pub fn bench_heat(
    sizes: &[usize],
    max_explicit_steps: usize,
) -> Result<Vec<HeatBenchRow>, StudyError> {
    let radius = 2.6e-6;
    let im7 = Material {
        name: "IM7".into(),
        youngs_modulus: 276e9,
        shear_modulus: 16e9,
        density: 1780.0,
        conductivity: Some(5.4),
        heat_capacity: Some(710.0),
        tensile_strength: None,
        strain_to_failure: None,
    };
    let mut test = Conductivity {
        t_hot: 400.0,
        t_cold: 300.0,
        applied_strain: 0.0,
        applied_twist: 0.0,
        applied_compaction: 0.0,
        method: HeatMethod::Direct,
        flux_tolerance: 1e-6,
        contact_conductance: 0.0,
        contact_conductivity: 0.0,
        axis: None,
        direction: None,
        end_length: None,
        reference_conductivity: None,
        reference_area: None,
        timestep: None,
        strain_rate: None,
        duration: None,
    };
    let settings = HeatSettings {
        max_steps: max_explicit_steps,
        ..HeatSettings::default()
    };
    let slowest_mode = |n: usize| 1.0 - (PI / (n as f64 - 1.0)).cos();
    let mut last_completed: Option<(usize, f64)> = None;
    let mut rows = Vec::new();
    for &n in sizes {
        if n < 3 {
            return Err(StudyError::Input(format!(
                "bench heat: a chain needs at least 3 spheres, got {n}"
            )));
        }
        let length = 2.0 * radius * (n - 1) as f64;
        let fibers = FiberSet {
            fibers: vec![straight_fiber(
                length,
                radius,
                [1.0, 0.0, 0.0],
                [0.0; 3],
                1,
                "IM7",
            )],
        };
        let model = ThermalModel::build(
            &test,
            Representation::Particle,
            &settings,
            None,
            std::slice::from_ref(&im7),
            &fibers,
        )?;
        test.method = HeatMethod::Direct;
        // Best of three: the first call also pays for faer's and rayon's start-up.
        let mut direct = model.solve(&test, &settings, &Recorder::silent())?;
        for _ in 0..2 {
            let again = model.solve(&test, &settings, &Recorder::silent())?;
            if again.seconds < direct.seconds {
                direct = again;
            }
        }
        test.method = HeatMethod::Explicit;
        // Predicted explicit steps, from the last completed size scaled by the slowest mode.
        let predicted = last_completed
            .map(|(n_ref, steps_ref)| (n_ref, steps_ref * slowest_mode(n_ref) / slowest_mode(n)));
        let row = match predicted {
            Some((_, steps)) if steps > max_explicit_steps as f64 => {
                let per_step = model.seconds_per_explicit_step(EXTRAPOLATION_STEPS);
                HeatBenchRow {
                    spheres: n,
                    direct_seconds: direct.seconds,
                    explicit_steps: steps,
                    explicit_seconds: steps * per_step,
                    extrapolated: true,
                    relative_difference: None,
                }
            }
            _ => {
                let explicit = model.solve(&test, &settings, &Recorder::silent())?;
                last_completed = Some((n, explicit.steps as f64));
                HeatBenchRow {
                    spheres: n,
                    direct_seconds: direct.seconds,
                    explicit_steps: explicit.steps as f64,
                    explicit_seconds: explicit.seconds,
                    extrapolated: false,
                    relative_difference: Some(
                        (direct.heat_flow() / explicit.heat_flow() - 1.0).abs(),
                    ),
                }
            }
        };
        rows.push(row);
    }
    Ok(rows)
}

/// The bench rows as a Markdown table.
pub fn heat_bench_markdown(rows: &[HeatBenchRow]) -> String {
    let mut out = String::from(
        "| spheres | direct solve (s) | explicit steps | explicit (s) | explicit / direct | rel. difference |\n\
         |---|---|---|---|---|---|\n",
    );
    for r in rows {
        let mark = if r.extrapolated {
            " (extrapolated)"
        } else {
            ""
        };
        let diff = r
            .relative_difference
            .map_or_else(|| "–".to_string(), |d| format!("{d:.1e}"));
        out.push_str(&format!(
            "| {} | {:.3e} | {:.3e}{mark} | {:.3e}{mark} | {:.1e} | {diff} |\n",
            r.spheres,
            r.direct_seconds,
            r.explicit_steps,
            r.explicit_seconds,
            r.explicit_seconds / r.direct_seconds,
        ));
    }
    out
}
