//! Damped relaxation to static equilibrium: FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201,
//! 2006) on fictitious, stiffness-scaled masses.
//!
//! Mass scaling (legitimate for statics, where inertia plays no role): every particle gets the
//! mass m̃ = Σ translational stiffness row and inertia Ĩ = Σ rotational row (the Gershgorin
//! bounds of `stiffness_row_sums`), so every mode has a frequency ≤ 1 in fictitious time and
//! the step Δt̃ ≤ 1 is stable whatever the sphere size, stiffness or mass. Equilibrium is
//! declared when the largest free residual force is ≤ tol · F_ref and the largest free
//! residual torque ≤ tol · F_ref · l_ref (F_ref: the load scale given by the caller), or when
//! the residual reaches the round-off floor 8 ε k_max X of positions stored to relative
//! precision ε (k_max the stiffest bond, X the largest distance from the origin).

use super::state::{Constraint, NO_CONSTRAINT};
use super::system::ParticleSystem;
use super::system::MIN_CHUNK;
use crate::math::vector::*;
use rayon::prelude::*;

/// Why a static solve (FIRE relaxation or Newton) failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RelaxError {
    #[error(
        "static equilibrium not reached after {steps} relaxation steps (residual {residual:.3e} > \
         tolerance {tolerance:.1e}); raise particle.max_relaxation_steps or loosen \
         particle.equilibrium_tolerance"
    )]
    NotConverged {
        steps: usize,
        residual: f64,
        tolerance: f64,
    },
    #[error("relaxation diverged (non-finite forces)")]
    Diverged,
    #[error("Newton did not converge (residual {residual:.3e})")]
    NewtonNotConverged { residual: f64 },
    #[error("tangent assembly failed: {0}")]
    TangentAssembly(String),
    #[error("singular tangent: {0}")]
    SingularTangent(String),
    #[error("singular tangent")]
    NonFiniteCorrection,
    #[error("pressure control needs a box periodic in x, y and z")]
    OpenBox,
}

/// Stopping rule of a relaxation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxOptions {
    /// Relative residual tolerance.
    pub tolerance: f64,
    /// Load scale F_ref (N).
    pub force_scale: f64,
    /// Length that converts torques to forces (m), e.g. the sphere spacing.
    pub length_scale: f64,
    pub max_steps: usize,
}

/// How a relaxation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxReport {
    pub steps: usize,
    /// Largest free residual (force, or torque / length scale) over F_ref.
    pub residual: f64,
}

/// An isotropic box degree of freedom at a target pressure (as LAMMPS `fix box/relax iso`):
/// FIRE then minimises the enthalpy H = U + P* V over the positions and the box size
/// L = V^{1/3}, every box step mapping the positions affinely ([`ParticleSystem::stretch_box`]).
/// The generalised force on L is −∂H/∂L = 3 L² (P − P*) with P the virial pressure
/// ([`ParticleSystem::pressure`]): with x = L s, −∂U/∂L at fixed s is Σ_pairs r_ij·f_ij / L =
/// 3 V P / L. A relaxation with pressure control has converged when, besides the force
/// residual, |P − P*| ≤ `tolerance` P*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureControl {
    /// Target pressure P* (Pa, compression positive).
    pub pressure: f64,
    /// Relative pressure tolerance (−).
    pub tolerance: f64,
    /// Fictitious mass of the box size L (N/m, like the particle masses): a bound of the
    /// stiffness ∂²H/∂L², so that the box mode has a frequency ≤ 1 in fictitious time.
    pub box_mass: f64,
}

/// The state of a FIRE relaxation that can be resumed: velocities, time step, mixing and the
/// box rate, so that a caller may run it in rounds (e.g. refreshing the fictitious masses
/// between them) without restarting the dynamics, whose momentum is what makes FIRE fast on
/// the slow modes.
#[derive(Debug, Clone, PartialEq)]
pub struct Fire {
    v: Vec<Vec3>,
    w: Vec<Vec3>,
    dt: f64,
    alpha: f64,
    positive: usize,
    /// dL/dt̃ of the box under [`PressureControl`] (m per unit fictitious time).
    box_rate: f64,
}

const FIRE_ALPHA0: f64 = 0.1;
const FIRE_DT_MAX: f64 = 1.0;

impl Fire {
    /// A relaxation of `n` particles at rest, with the initial FIRE step 0.1 Δt̃_max.
    pub fn new(n: usize) -> Fire {
        Fire {
            v: vec![[0.0; 3]; n],
            w: vec![[0.0; 3]; n],
            dt: 0.1 * FIRE_DT_MAX,
            alpha: FIRE_ALPHA0,
            positive: 0,
            box_rate: 0.0,
        }
    }
}

/// The free part of a force (torque): fixed components removed.
fn free(dirs: &[Vec3], f: Vec3) -> Vec3 {
    Constraint::apply(dirs, [0.0; 3], f)
}

impl ParticleSystem {
    /// Largest free residual relative to `opts.force_scale` at the current forces.
    pub fn residual(&self, opts: &RelaxOptions) -> f64 {
        let p = &self.particles;
        let max = (0..p.len())
            .into_par_iter()
            .with_min_len(MIN_CHUNK)
            .map(|i| {
                let (f, t) = match self.constraint_of(i) {
                    Some(c) => (
                        free(&c.fixed_translation, p.force[i]),
                        free(&c.fixed_rotation, p.torque[i]),
                    ),
                    None => (p.force[i], p.torque[i]),
                };
                norm(f).max(norm(t) / opts.length_scale)
            })
            .reduce(|| 0.0, f64::max);
        max / opts.force_scale
    }

    /// Round-off floor of the residual (relative to `opts.force_scale`): positions carry a
    /// relative error ε, so a bond of stiffness k at distance X from the origin cannot resolve
    /// forces below ~k ε X; the floor is 8 ε k_max X.
    pub fn round_off_floor(&self, opts: &RelaxOptions) -> f64 {
        let k_max = self
            .bonds
            .stiffness
            .iter()
            .map(|s| s.normal.max(s.shear))
            .fold(0.0, f64::max);
        let extent = self
            .particles
            .position
            .iter()
            .map(|x| norm(*x))
            .fold(0.0, f64::max);
        8.0 * f64::EPSILON * k_max * extent / opts.force_scale
    }

    /// Relaxes to static equilibrium with the constrained components held fixed (velocities
    /// of constrained components are zero during relaxation). Velocities are zero on return.
    pub fn relax(&mut self, opts: &RelaxOptions) -> Result<RelaxReport, RelaxError> {
        let (trans, rot) = self.stiffness_row_sums();
        let mass: Vec<f64> = trans
            .iter()
            .map(|&k| if k > 0.0 { k } else { 1.0 })
            .collect();
        self.relax_with_masses(opts, &mass, &rot)
    }

    /// [`ParticleSystem::relax`] on the given fictitious masses m̃ (N/m) and inertias Ĩ
    /// (N·m/rad; 0: the particle does not rotate), e.g. the stiffness row sums at the current
    /// contact overlaps instead of the fixed Hertz estimate of `stiffness_row_sums`.
    pub fn relax_with_masses(
        &mut self,
        opts: &RelaxOptions,
        mass: &[f64],
        inertia: &[f64],
    ) -> Result<RelaxReport, RelaxError> {
        let mut fire = Fire::new(self.particles.len());
        self.fire_steps(&mut fire, opts, mass, inertia, None)
    }

    /// At most `opts.max_steps` FIRE steps from the state `fire` (resumed where the last call
    /// left it), on the masses m̃ and inertias Ĩ of [`ParticleSystem::relax_with_masses`], with
    /// the box size as one more degree of freedom under `pressure` ([`PressureControl`]).
    /// Velocities of the particles are zero on return; `fire` keeps the FIRE velocities.
    pub fn fire_steps(
        &mut self,
        fire: &mut Fire,
        opts: &RelaxOptions,
        mass: &[f64],
        inertia: &[f64],
        pressure: Option<&PressureControl>,
    ) -> Result<RelaxReport, RelaxError> {
        if pressure.is_some() && self.domain.volume().is_none() {
            return Err(RelaxError::OpenBox);
        }
        // Run the whole loop on a pool thread, so the many small parallel loops inside do not
        // each pay the cost of entering the pool.
        rayon::scope(|_| self.fire(fire, opts, mass, inertia, pressure))
    }

    /// 3 L² (P − P*) and L = V^{1/3} of the box under `control` at the current forces, and
    /// whether the pressure is within its tolerance; `(0, 0, true)` without control.
    fn box_force(&self, control: Option<&PressureControl>) -> (f64, f64, bool) {
        let Some(c) = control else {
            return (0.0, 0.0, true);
        };
        let volume = self.domain.volume().expect("checked periodic");
        let excess = self.pressure().expect("checked periodic") - c.pressure;
        let edge = volume.cbrt();
        (
            3.0 * edge * edge * excess,
            edge,
            excess.abs() <= c.tolerance * c.pressure,
        )
    }

    fn fire(
        &mut self,
        fire: &mut Fire,
        opts: &RelaxOptions,
        mass: &[f64],
        inertia: &[f64],
        control: Option<&PressureControl>,
    ) -> Result<RelaxReport, RelaxError> {
        const N_MIN: usize = 5;
        const F_INC: f64 = 1.1;
        const F_DEC: f64 = 0.5;
        const F_ALPHA: f64 = 0.99;
        let n = self.particles.len();
        let lc = opts.length_scale;
        let Fire {
            v,
            w,
            dt,
            alpha,
            positive,
            box_rate,
        } = fire;
        let tolerance = opts.tolerance.max(self.round_off_floor(opts));
        self.compute_forces(false);
        let mut residual = self.residual(opts);
        let (mut box_force, mut edge, mut at_pressure) = self.box_force(control);
        let mut steps = 0;
        while residual > tolerance || !at_pressure {
            if steps >= opts.max_steps {
                return Err(RelaxError::NotConverged {
                    steps,
                    residual,
                    tolerance,
                });
            }
            if !residual.is_finite() {
                return Err(RelaxError::Diverged);
            }
            let p = &self.particles;
            let constraints = &self.constraints;
            let free_loads = |i: usize| -> (Vec3, Vec3) {
                let c = p.constraint[i];
                let t = if inertia[i] > 0.0 {
                    p.torque[i]
                } else {
                    [0.0; 3]
                };
                if c == NO_CONSTRAINT {
                    (p.force[i], t)
                } else {
                    let c = &constraints[c as usize];
                    (
                        free(&c.fixed_translation, p.force[i]),
                        free(&c.fixed_rotation, t),
                    )
                }
            };
            // Power P = F·v + T·ω, and the norms used by the FIRE mixing (torques in force
            // units T/l_c, rates in velocity units ω l_c), summed over fixed chunks of
            // particles and the chunks added in order: the same bits on any number of threads.
            let partial: Vec<(f64, f64, f64)> = (0..n.div_ceil(MIN_CHUNK))
                .into_par_iter()
                .map(|c| {
                    (c * MIN_CHUNK..((c + 1) * MIN_CHUNK).min(n)).fold((0.0, 0.0, 0.0), |acc, i| {
                        let (f, t) = free_loads(i);
                        (
                            acc.0 + dot(f, v[i]) + dot(t, w[i]),
                            acc.1 + dot(v[i], v[i]) + lc * lc * dot(w[i], w[i]),
                            acc.2 + dot(f, f) + dot(t, t) / (lc * lc),
                        )
                    })
                })
                .collect();
            let (mut power, mut vv, mut ff) = partial
                .iter()
                .fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
            if control.is_some() {
                power += box_force * *box_rate;
                vv += *box_rate * *box_rate;
                ff += box_force * box_force;
            }
            if power >= 0.0 {
                let mix = if ff > 0.0 {
                    *alpha * (vv / ff).sqrt()
                } else {
                    0.0
                };
                let keep = 1.0 - *alpha;
                v.par_iter_mut()
                    .zip(w.par_iter_mut())
                    .enumerate()
                    .with_min_len(MIN_CHUNK)
                    .for_each(|(i, (vi, wi))| {
                        let (f, t) = free_loads(i);
                        *vi = add(scale(*vi, keep), scale(f, mix));
                        *wi = add(scale(*wi, keep), scale(t, mix / (lc * lc)));
                    });
                *box_rate = keep * *box_rate + mix * box_force;
                *positive += 1;
                if *positive > N_MIN {
                    *dt = (*dt * F_INC).min(FIRE_DT_MAX);
                    *alpha *= F_ALPHA;
                }
            } else {
                *positive = 0;
                *dt *= F_DEC;
                *alpha = FIRE_ALPHA0;
                v.iter_mut().for_each(|x| *x = [0.0; 3]);
                w.iter_mut().for_each(|x| *x = [0.0; 3]);
                *box_rate = 0.0;
            }
            // Semi-implicit Euler step on the fictitious masses.
            let dt = *dt;
            let pm = &mut self.particles;
            let (force, torque, constraint) = (&pm.force, &pm.torque, &pm.constraint);
            pm.position
                .par_iter_mut()
                .zip(pm.orientation.par_iter_mut())
                .zip(v.par_iter_mut().zip(w.par_iter_mut()))
                .enumerate()
                .with_min_len(MIN_CHUNK)
                .for_each(|(i, ((x, q), (vi, wi)))| {
                    let mut f = force[i];
                    let mut t = if inertia[i] > 0.0 {
                        torque[i]
                    } else {
                        [0.0; 3]
                    };
                    if constraint[i] != NO_CONSTRAINT {
                        let c = &constraints[constraint[i] as usize];
                        f = free(&c.fixed_translation, f);
                        t = free(&c.fixed_rotation, t);
                        *vi = free(&c.fixed_translation, *vi);
                        *wi = free(&c.fixed_rotation, *wi);
                    }
                    *vi = add(*vi, scale(f, dt / mass[i]));
                    if inertia[i] > 0.0 {
                        *wi = add(*wi, scale(t, dt / inertia[i]));
                    }
                    *x = add(*x, scale(*vi, dt));
                    *q = qnormalize(qmul(from_rotation_vector(scale(*wi, dt)), *q));
                });
            if let Some(c) = control {
                *box_rate += box_force * dt / c.box_mass;
                self.stretch_box([1.0 + *box_rate * dt / edge; 3]);
            }
            self.compute_forces(false);
            residual = self.residual(opts);
            (box_force, edge, at_pressure) = self.box_force(control);
            steps += 1;
        }
        let p = &mut self.particles;
        p.velocity.iter_mut().for_each(|x| *x = [0.0; 3]);
        p.angular_velocity.iter_mut().for_each(|x| *x = [0.0; 3]);
        Ok(RelaxReport { steps, residual })
    }
}
