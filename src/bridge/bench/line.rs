//! `fibermech bench line`: many parallel fibers in one system, one tension step; time per Newton
//! iteration split into assembly, factorization and solve, the time of one steady-state Newton
//! iteration (one tangent assembly, one factorization, one solve), and the peak memory.

use crate::line::model::BeamModel;
use crate::line::solver::{Loading, NewtonSettings, SolveError, Solver};
use crate::material::{CircularSection, Material};
use serde::Serialize;
use std::fmt;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct LineBenchReport {
    pub fibers: usize,
    pub segments_per_fiber: usize,
    pub unknowns: usize,
    pub tangent_nonzeros: usize,
    pub threads: usize,
    pub newton_iterations: usize,
    pub setup_s: f64,
    pub assembly_s_per_iteration: f64,
    pub symbolic_s: f64,
    pub factorization_s_per_iteration: f64,
    pub solve_s_per_iteration: f64,
    pub total_s_per_iteration: f64,
    /// Tangent assemblies and linear solves in the step (predictor and line search included).
    pub tangent_assemblies: usize,
    pub linear_solves: usize,
    /// Mean time of one tangent assembly, of one factorization and of one solve.
    pub assembly_s_per_tangent: f64,
    pub factorization_s_per_solve: f64,
    pub solve_s_per_solve: f64,
    /// One steady-state Newton iteration: a tangent assembly, a factorization and a solve.
    pub steady_iteration_s: f64,
    pub step_s: f64,
    pub peak_memory_mb: f64,
}

impl fmt::Display for LineBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "line bench: {} fibers x {} segments, {} unknowns, {} tangent nonzeros, {} threads",
            self.fibers,
            self.segments_per_fiber,
            self.unknowns,
            self.tangent_nonzeros,
            self.threads
        )?;
        writeln!(
            f,
            "  Newton iterations in the step: {}",
            self.newton_iterations
        )?;
        writeln!(f, "  per iteration: assembly {:.4} s, factorization {:.4} s, solve {:.4} s, total {:.4} s", self.assembly_s_per_iteration, self.factorization_s_per_iteration, self.solve_s_per_iteration, self.total_s_per_iteration)?;
        writeln!(
            f,
            "  {} tangent assemblies, {} linear solves; one steady-state iteration {:.4} s (tangent assembly {:.4} s, factorization {:.4} s, solve {:.4} s)",
            self.tangent_assemblies,
            self.linear_solves,
            self.steady_iteration_s,
            self.assembly_s_per_tangent,
            self.factorization_s_per_solve,
            self.solve_s_per_solve
        )?;
        writeln!(
            f,
            "  symbolic analysis (once) {:.4} s, model setup {:.4} s, whole step {:.4} s",
            self.symbolic_s, self.setup_s, self.step_s
        )?;
        write!(f, "  peak memory {:.1} MB", self.peak_memory_mb)
    }
}

/// Peak resident memory of this process (MB), from /proc/self/status (0 where unavailable).
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Why the line benchmark did not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BenchError {
    #[error("--fibers and --segments must be at least 1")]
    Empty,
    #[error("{0}")]
    Solve(SolveError),
}

/// `fibers` parallel IM7-like fibers (1 mm, r = 2.6 µm) of `segments` segments each, clamped at
/// one end and pulled to 1 % strain in one load step (the tangent is assembled and factorized at
/// every Newton iteration).
pub fn tension_bench(fibers: usize, segments: usize) -> Result<LineBenchReport, BenchError> {
    if fibers == 0 || segments == 0 {
        return Err(BenchError::Empty);
    }
    let t0 = Instant::now();
    let (length, radius) = (1e-3, 2.6e-6);
    let material = Material::elastic("IM7", 276e9, 16e9, 1780.0);
    let section = CircularSection { radius };
    let input: Vec<_> = (0..fibers)
        .map(|f| {
            let y = 3.0 * radius * f as f64;
            let pts = (0..=segments)
                .map(|k| [length * k as f64 / segments as f64, y, 0.0])
                .collect();
            (pts, material.clone(), section, 0.0)
        })
        .collect();
    let (model, state) = BeamModel::new(&input);
    let mut loading = Loading::default();
    for block in &model.fibers {
        let first = model.node_dof[block.nodes.start];
        let last = model.node_dof[block.nodes.end - 1];
        loading.fixed.extend([
            first,
            first + 1,
            first + 2,
            last + 1,
            last + 2,
            model.twist_dof[block.segments.start],
        ]);
        loading.prescribed.push((last, 0.01 * length));
    }
    let settings = NewtonSettings {
        force_tolerance: 1e-9,
        energy_tolerance: 1e-16,
        max_iterations: 30,
        max_step_cuts: 4,
    };
    let mut solver = Solver::new(model, state, loading, settings);
    let setup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    solver.solve_to(1.0).map_err(BenchError::Solve)?;
    let step_s = t1.elapsed().as_secs_f64();
    let times = solver.times();
    let it = solver.iterations.max(1) as f64;
    let assemblies = times.tangent_assemblies.max(1) as f64;
    let solves = times.linear_solves.max(1) as f64;
    let (assembly_s_per_tangent, factorization_s_per_solve, solve_s_per_solve) = (
        times.assembly / assemblies,
        times.factorization / solves,
        times.solve / solves,
    );
    Ok(LineBenchReport {
        fibers,
        segments_per_fiber: segments,
        unknowns: solver.free_dofs(),
        tangent_nonzeros: solver.tangent_nonzeros(),
        threads: rayon::current_num_threads(),
        newton_iterations: solver.iterations,
        setup_s,
        assembly_s_per_iteration: times.assembly / it,
        symbolic_s: times.symbolic,
        factorization_s_per_iteration: times.factorization / it,
        solve_s_per_iteration: times.solve / it,
        total_s_per_iteration: (times.assembly + times.factorization + times.solve) / it,
        tangent_assemblies: times.tangent_assemblies,
        linear_solves: times.linear_solves,
        assembly_s_per_tangent,
        factorization_s_per_solve,
        solve_s_per_solve,
        steady_iteration_s: assembly_s_per_tangent + factorization_s_per_solve + solve_s_per_solve,
        step_s,
        peak_memory_mb: peak_memory_mb(),
    })
}
