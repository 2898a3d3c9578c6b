//! `fibermech bench yarn`: one frictional load step of a twisted yarn, timed by phase.

use crate::bridge::case::Case;
use crate::bridge::output::report::StudyError;
use crate::bridge::study::record::Recorder;
use crate::bridge::study::yarn_tension::{yarn_tension_with_times, GripKind, YarnTension};
use crate::bridge::study::Study;
use crate::line::contact::assembly::touching_pair_evaluations;
use serde::Serialize;
use std::path::Path;

/// `fibermech bench yarn`: a twisted IM7 yarn (hexagonal packing at fiber area fraction `packing`,
/// 0.1 rad/mm, length 1 mm) of `fibers` fibers × `segments` segments, frictional contact
/// (μ = 0.3), pulled to `strain` in one load step: time per load step and per Newton iteration,
/// split by phase.
#[derive(Debug, Clone, Serialize)]
pub struct YarnBenchReport {
    pub fibers: usize,
    pub segments_per_fiber: usize,
    pub contact_pairs: usize,
    /// Segment pairs touching (g < ḡ) at the end of the step.
    pub active_contacts: usize,
    pub newton_iterations: usize,
    /// Upper-grip force at the end of the step, N (to compare runs).
    pub yarn_force_n: f64,
    /// Touching segment pairs evaluated with tangent (summed over the Newton iterations), and
    /// force-only (predictor, outputs).
    pub touching_pair_evaluations: usize,
    pub force_only_pair_evaluations: usize,
    /// Contact assembly time (with tangent; friction, obstacles and assembly overhead included)
    /// per touching pair per evaluation, µs.
    pub contact_us_per_touching_pair: f64,
    pub step_s: f64,
    pub broad_phase_s: f64,
    pub contact_assembly_s_per_iteration: f64,
    pub beam_assembly_s_per_iteration: f64,
    pub factorization_s_per_iteration: f64,
    pub solve_s_per_iteration: f64,
    /// Linear solves by sparse LU, and by BiCGSTAB with their mean iteration count.
    pub lu_solves: usize,
    pub bicgstab_solves: usize,
    pub bicgstab_mean_iterations: f64,
    /// Of the BiCGSTAB solves, those preconditioned per fiber (the rest by the whole companion).
    pub block_preconditioned_solves: usize,
}

pub fn bench_yarn(
    fibers: usize,
    segments: usize,
    packing: f64,
    strain: f64,
) -> Result<YarnBenchReport, StudyError> {
    let length = 1e-3;
    let text = format!(
        "name = \"bench_yarn\"\nrepresentation = \"line\"\n[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\n\
         [geometry]\nkind = \"yarn\"\nlength = {length}\nfibers = {fibers}\nradius = 2.6e-6\nmaterial = \"IM7\"\npacking_fraction = {packing}\ntwist = 100.0\nsegment_length = {}\n\
         [contact]\nmu_static = 0.3\nmu_kinetic = 0.3\n[test]\nkind = \"yarn_tension\"\nstrain = {strain}\nsteps = 1\n",
        length / segments as f64
    );
    let path = Path::new("bench_yarn.toml");
    let case = Case::parse(&text, path).map_err(|e| StudyError::Input(e.to_string()))?;
    let test = YarnTension {
        strain,
        steps: 1,
        holding_stiffness: None,
        grips: GripKind::Pinned,
        lateral_load: 0.0,
    };
    test.check(&case, path)
        .map_err(|e| StudyError::Input(e.to_string()))?;
    let evaluations_before = touching_pair_evaluations();
    let start = std::time::Instant::now();
    let (out, times) =
        yarn_tension_with_times(&case, case.fibers(), &test, &mut Recorder::silent())?;
    let step_s = start.elapsed().as_secs_f64();
    let evaluations_after = touching_pair_evaluations();
    let pair_evaluations = evaluations_after.0 - evaluations_before.0;
    let it = out.get("newton_iterations").unwrap_or(1.0).max(1.0);
    Ok(YarnBenchReport {
        fibers,
        segments_per_fiber: segments,
        contact_pairs: out.get("contact_pairs").unwrap_or(0.0) as usize,
        active_contacts: out.get("active_contacts").unwrap_or(0.0) as usize,
        newton_iterations: it as usize,
        yarn_force_n: out.get("yarn_force_n").unwrap_or(f64::NAN),
        touching_pair_evaluations: pair_evaluations,
        force_only_pair_evaluations: evaluations_after.1 - evaluations_before.1,
        contact_us_per_touching_pair: 1e6 * times.contact / pair_evaluations.max(1) as f64,
        step_s,
        broad_phase_s: times.broad_phase,
        contact_assembly_s_per_iteration: times.contact / it,
        beam_assembly_s_per_iteration: (times.assembly - times.contact) / it,
        factorization_s_per_iteration: times.factorization / it,
        solve_s_per_iteration: times.solve / it,
        lu_solves: times.lu_solves,
        bicgstab_solves: times.bicgstab_solves,
        block_preconditioned_solves: times.block_preconditioned_solves,
        bicgstab_mean_iterations: times.bicgstab_iterations as f64
            / times.bicgstab_solves.max(1) as f64,
    })
}
