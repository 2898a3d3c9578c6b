//! Explicit tension of a periodic resin network (`resin_tension` with `integrator =
//! "explicit"`): the LAMMPS protocol of `fix deform 1 all deform 1 x erate ε̇ remap x` with
//! `fix viscous`, `fix viscous/sphere` and `fix nve/bpm/sphere`, step for step.
//!
//! **One time step n** (Δt of the system): velocity-Verlet of the particle backend
//! (`ParticleSystem::verlet_step`: half kick, drift, bond forces with rupture at the drifted
//! positions in the current box, viscous damping F −= c m v, T −= c I ω, half kick), then the
//! box deformation at the end of the step (LAMMPS's `fix deform` runs at `end_of_step`): the
//! box edge along x set to L_x(t_n) = L_x⁰ (1 + ε̇ n Δt) (a constant engineering strain rate),
//! every position remapped affinely, x ← lo + (x − lo) L_x(t_n)/L_x(t_{n−1}) (`remap x`); the
//! velocities are not changed (they are the motion relative to the affine stretch, as with
//! LAMMPS `remap x`; the bond dampers see them). The lateral edges are held: **uniaxial
//! strain**, ε_y = ε_z = 0, as the exported deck (no barostat).
//!
//! **Damping.** c = 2ζω₁ (1/s) with ω₁ the lowest mode of the box
//! (`convert::network::lowest_box_mode`) and ζ = `damping_ratio` (1: critical for that mode,
//! as the exported uniaxial-strain deck). Higher modes are underdamped by ω₁/ω.
//!
//! **Stress.** The virial stress of the box (`ParticleSystem::virial_stress`, bonds and the
//! kinetic part) from the forces of step n, in the box they were evaluated in, so its strain
//! is ε̇ (n − 1) Δt. Between breaks the network is linear, and under a constant strain rate a
//! damped linear network reaches a steady lag: σ(ε) = C ε − η ε̇ after the start transient
//! (a few transits of sound across the box), so the slope dσ/dε is the static stiffness C
//! exactly; it is fitted (least squares) over ¼–¾ of the strain at the first break.
//! **Quasi-static condition:** the strain applied while sound crosses the box once,
//! ε̇ L_x/c with c = √(C_xx/ρ), must be small against the strains of interest (the first
//! break); it is reported (`transit_strain`).

use crate::bridge::convert::network::lowest_box_mode;
use crate::bridge::output::report::StudyError;
use crate::math::vector::Vec3;
use crate::particle::system::ParticleSystem;
use std::time::Instant;

/// History rows of an explicit run: one every ⌈steps / HISTORY_ROWS⌉ time steps (and the last).
pub const HISTORY_ROWS: usize = 1000;

/// The loading of an explicit tension run.
#[derive(Debug, Clone, Copy)]
pub struct ExplicitLoading {
    /// ε̇ (1/s), engineering.
    pub strain_rate: f64,
    /// Final engineering strain ε_x (−).
    pub strain: f64,
    /// ζ of the lowest box mode (−): c = 2ζω₁.
    pub damping_ratio: f64,
    /// The run stops once the stress has fallen below this fraction of its peak.
    pub failure_fraction: f64,
}

/// One history row.
#[derive(Debug, Clone, Copy)]
pub struct ExplicitSample {
    pub step: usize,
    pub time: f64,
    /// ε_x of the box the stress was evaluated in.
    pub strain: f64,
    pub stress: [Vec3; 3],
    pub broken: usize,
}

/// An explicit run.
#[derive(Debug, Clone)]
pub struct ExplicitRun {
    pub samples: Vec<ExplicitSample>,
    /// Time steps done and planned (fewer done when the network failed first).
    pub steps: usize,
    pub planned_steps: usize,
    /// Wall time (s) of the stepping loop.
    pub seconds: f64,
    /// Viscous damping c (1/s) and ω₁ (rad/s).
    pub damping: f64,
    pub lowest_mode: f64,
    /// (dσ_xx, dσ_yy, dσ_zz)/dε_x (Pa): the initial slopes.
    pub modulus: Vec3,
    /// ε_x at the first broken bond, if one broke.
    pub first_break_strain: Option<f64>,
    /// Peak σ_xx (Pa) of the samples and ε_x there.
    pub strength: f64,
    pub failure_strain: f64,
    pub failed: bool,
}

/// Viscous damping c = 2ζω₁ (1/s) of `system` under `loading`.
pub fn viscous_damping(system: &ParticleSystem, loading: &ExplicitLoading) -> f64 {
    2.0 * loading.damping_ratio * lowest_box_mode(system)
}

/// Time steps between two history rows of a run of `steps` steps.
pub fn history_every(steps: usize) -> usize {
    steps.div_ceil(HISTORY_ROWS).max(1)
}

/// Time steps to `strain` at `strain_rate` with step `dt`: ⌈ε/(ε̇ Δt)⌉.
pub fn time_steps(strain: f64, strain_rate: f64, dt: f64) -> usize {
    (strain / (strain_rate * dt)).ceil() as usize
}

/// Least-squares slopes of σ_aa(ε) over the samples with ε in [lo, hi]; `None` below 3.
fn slopes(samples: &[ExplicitSample], lo: f64, hi: f64) -> Option<Vec3> {
    let window: Vec<&ExplicitSample> = samples
        .iter()
        .filter(|s| s.strain >= lo && s.strain <= hi)
        .collect();
    if window.len() < 3 {
        return None;
    }
    let n = window.len() as f64;
    let mean_e = window.iter().map(|s| s.strain).sum::<f64>() / n;
    let see: f64 = window.iter().map(|s| (s.strain - mean_e).powi(2)).sum();
    Some(std::array::from_fn(|a| {
        let mean_s = window.iter().map(|s| s.stress[a][a]).sum::<f64>() / n;
        window
            .iter()
            .map(|s| (s.strain - mean_e) * (s.stress[a][a] - mean_s))
            .sum::<f64>()
            / see
    }))
}

/// Runs the explicit tension of `system` (a fully periodic network, forces not yet evaluated,
/// velocities the initial ones) by `loading` (module doc). `sampled(step, planned, system)`
/// after each history row.
pub fn explicit_tension(
    system: &mut ParticleSystem,
    loading: &ExplicitLoading,
    mut sampled: impl FnMut(usize, usize, &ParticleSystem) -> Result<(), StudyError>,
) -> Result<ExplicitRun, StudyError> {
    let reference = system.domain;
    if reference.length.iter().any(|l| l.is_none()) {
        return Err(StudyError::Input(
            "the explicit tension runs in a fully periodic box".into(),
        ));
    }
    let lo = reference.lo[0];
    let dt = system.dt;
    let planned = time_steps(loading.strain, loading.strain_rate, dt);
    let every = history_every(planned);
    let lowest_mode = lowest_box_mode(system);
    system.damping = viscous_damping(system, loading);
    system.setup();
    let sample = |system: &ParticleSystem, step: usize, strain: f64| ExplicitSample {
        step,
        time: step as f64 * dt,
        strain,
        stress: system.virial_stress().expect("a periodic box"),
        broken: system.bonds.broken.iter().filter(|&&b| b).count(),
    };
    let mut samples = vec![sample(system, 0, 0.0)];
    let (mut strain, mut first_break) = (0.0, None);
    let (mut peak, mut at_peak, mut failed, mut steps) = (0.0f64, 0.0, false, 0);
    let start = Instant::now();
    for n in 1..=planned {
        let before = system.broken_log.len();
        system.verlet_step();
        steps = n;
        if first_break.is_none() && system.broken_log.len() > before {
            first_break = Some(strain);
        }
        if n % every == 0 || n == planned {
            let s = sample(system, n, strain);
            samples.push(s);
            if s.stress[0][0] > peak {
                (peak, at_peak) = (s.stress[0][0], strain);
            }
            sampled(n, planned, system)?;
            if s.broken > 0 && s.stress[0][0] < loading.failure_fraction * peak {
                failed = true;
                break;
            }
        }
        // fix deform … remap x at the end of the step.
        let next = loading.strain_rate * dt * n as f64;
        let ratio = (1.0 + next) / (1.0 + strain);
        for x in &mut system.particles.position {
            x[0] = lo + ratio * (x[0] - lo);
        }
        system.domain = reference.stretched([1.0 + next, 1.0, 1.0]);
        strain = next;
    }
    let seconds = start.elapsed().as_secs_f64();
    let window = first_break.unwrap_or(strain);
    let modulus = slopes(&samples, 0.25 * window, 0.75 * window).ok_or_else(|| {
        let before = match first_break {
            Some(e) => format!("before the first bond broke (at strain {e:.3e})"),
            None => format!("in the {steps} time steps of the run"),
        };
        StudyError::Solver(format!(
            "fewer than 3 history rows {before}: the initial modulus cannot be fitted; lower \
             test.strain_rate or raise test.strain"
        ))
    })?;
    Ok(ExplicitRun {
        samples,
        steps,
        planned_steps: planned,
        seconds,
        damping: system.damping,
        lowest_mode,
        modulus,
        first_break_strain: first_break,
        strength: peak,
        failure_strain: at_peak,
        failed,
    })
}
