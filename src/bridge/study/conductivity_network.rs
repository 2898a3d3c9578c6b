//! The conductivity study on a resin network (`[geometry] kind = "resin_network"`): a mean
//! temperature gradient across the periodic box instead of held end regions. The drop
//! t_hot − t_cold is imposed over one period L along `axis` (default x), γ = ΔT/L, the periodic
//! fluctuation solved directly ([`crate::conduction::periodic_conductivity`]), and
//! κ = q/γ from the mean heat flux. Every bond conducts with the conductance g calibrated on
//! the dense reference network (`calibration.*`), so the dense network reproduces the resin's
//! conductivity. The fiber-only keys (deformations, contacts, transient methods, end regions,
//! reference area, weave direction) are refused.

use super::conductivity::{Conductivity, HeatMethod};
use super::record::{HeatFrame, Phase, Recorder};
use super::resin_steps::{calibrate, network_conductivity, network_summary, Needs};
use crate::bridge::case::{Case, CaseError};
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::conduction::{periodic_conductivity, PeriodicLink};
use crate::math::vector::sub;
use std::path::Path;

/// The keys of a network conductivity run: only t_hot, t_cold, axis and
/// reference_conductivity; an error names the first other key given, and `[heat]`,
/// `[contact]`, `[particle]`.
pub fn check(test: &Conductivity, case: &Case, path: &Path) -> Result<(), CaseError> {
    let fiber_only = [
        ("test.applied_strain", test.applied_strain != 0.0),
        ("test.applied_twist", test.applied_twist != 0.0),
        ("test.applied_compaction", test.applied_compaction != 0.0),
        ("test.method", test.method != HeatMethod::Direct),
        ("test.timestep", test.timestep.is_some()),
        ("test.strain_rate", test.strain_rate.is_some()),
        ("test.duration", test.duration.is_some()),
        ("test.contact_conductance", test.contact_conductance != 0.0),
        (
            "test.contact_conductivity",
            test.contact_conductivity != 0.0,
        ),
        ("test.direction", test.direction.is_some()),
        ("test.end_length", test.end_length.is_some()),
        ("test.reference_area", test.reference_area.is_some()),
    ];
    if let Some((key, _)) = fiber_only.iter().find(|(_, given)| *given) {
        return Err(CaseError::new(
            path,
            key,
            "is not read on a resin network (a periodic box under a mean temperature \
             gradient: only t_hot, t_cold, axis and reference_conductivity); remove it"
                .into(),
        ));
    }
    for table in ["heat", "contact", "particle"] {
        if case.given.contains(&table) {
            return Err(CaseError::new(
                path,
                table,
                format!(
                    "[{table}] is not read by the conductivity test on a resin network (the \
                     bond conductance is calibrated from [resin]); remove it"
                ),
            ));
        }
    }
    Ok(())
}

/// Runs the conductivity of the case's network.
pub fn run(
    test: &Conductivity,
    case: &Case,
    recorder: &mut Recorder,
) -> Result<StudyOutput, StudyError> {
    let axis = test.axis.map_or(0, |a| a.index());
    let calibration = calibrate(
        case,
        Needs {
            conduction: Some(axis),
            ..Needs::default()
        },
    )?;
    let (set, _) = case.particle_set().expect("a network");
    let g = calibration.constants.conductance;
    let length = set.periodic_box.length[axis];
    let section = set.periodic_box.length.iter().product::<f64>() / length;
    let dt = test.t_hot - test.t_cold;
    let gamma = dt / length;
    recorder.progress(Phase::SteadyState, 0, 1);
    let kappa = if recorder.writes_frames() {
        // The temperature field for the frame: T = t_hot − γ (x − lo) + γ θ.
        let domain = set.domain();
        let links: Vec<PeriodicLink> = set
            .bonds
            .iter()
            .map(|&[i, j]| PeriodicLink {
                i,
                j,
                g,
                r: domain.minimum_image(sub(set.positions[i], set.positions[j])),
            })
            .collect();
        let volume = section * length;
        let (kappa, theta) = periodic_conductivity(set.positions.len(), &links, volume, axis)
            .map_err(|e| StudyError::Solver(format!("network conductivity: {e}")))?;
        let lo = set.periodic_box.lo[axis];
        let temperature: Vec<f64> = set
            .positions
            .iter()
            .zip(&theta)
            .map(|(x, t)| test.t_hot - gamma * (x[axis] - lo) + gamma * t)
            .collect();
        recorder.heat(&HeatFrame {
            positions: &set.positions,
            radius: &set.radii,
            fiber_id: &vec![0; set.positions.len()],
            temperature: &temperature,
            links: &set.bonds,
            conductance: &vec![g; set.bonds.len()],
        })?;
        kappa
    } else {
        network_conductivity(set, g, axis)?
    };
    recorder.progress(Phase::SteadyState, 1, 1);
    let mut out = StudyOutput::default();
    out.set("conductivity_w_per_mk", kappa[axis]);
    out.summary.insert(
        "conductivity_column_w_per_mk".into(),
        serde_json::Value::from(kappa.to_vec()),
    );
    out.set("heat_flow_w", kappa[axis] * gamma * section);
    out.set("length_m", length);
    out.set("reference_area_m2", section);
    out.summary.insert(
        "axis".into(),
        serde_json::Value::from(["x", "y", "z"][axis]),
    );
    if let Some(k_ref) = test.reference_conductivity {
        out.set("normalized_conductivity", kappa[axis] / k_ref);
    }
    network_summary(case, &mut out);
    calibration.report(&mut out);
    Ok(out)
}
