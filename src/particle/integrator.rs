//! Velocity-Verlet time integration of translation and rotation, and the stable time step.
//!
//! Per step: v += ½Δt F/m, ω += ½Δt T/I (torques in the lab frame; spheres are isotropic),
//! x += Δt v, q ← exp(Δt ω) ⊗ q, new forces, second half kick. Constrained velocity components
//! are held at their prescribed values (frozen and prescribed-velocity groups).

use super::cpu::avx2_twin;
use super::neighbor::{moved, Domain};
use super::state::{Constraint, NO_CONSTRAINT};
use super::system::MIN_CHUNK;
use super::system::{AfterGather, BondLaw, ParticleSystem};
use crate::math::vector::*;
use rayon::prelude::*;

/// The unit quaternion exp(φ/2) of the rotation vector φ = Δt ω: [cos(|φ|/2), φ sin(|φ|/2)/|φ|]
/// (`from_rotation_vector`). For |φ|/2 = h ≤ 1/64 — every step of a stable run — by the Taylor
/// series sin h = h(1 − h²/6 + h⁴/120 − h⁶/5040 + h⁸/362880), cos h = 1 − h²/2 + h⁴/24 −
/// h⁶/720 + h⁸/40320 − h¹⁰/3628800 (truncation < h¹⁰/11! and h¹²/12! < 1e-43, within 2 ulp of
/// libm's sin/cos), libm's sincos otherwise.
#[inline(always)]
pub fn exp_rotation(phi: Vec3) -> Quat {
    let angle = norm(phi);
    let half = 0.5 * angle;
    if !(half <= 1.0 / 64.0) || angle < 1e-300 {
        return from_rotation_vector(phi);
    }
    let h2 = half * half;
    let sin_h = half
        * (1.0
            + h2 * (-1.0 / 6.0
                + h2 * (1.0 / 120.0 + h2 * (-1.0 / 5040.0 + h2 * (1.0 / 362880.0)))));
    let cos_h = 1.0
        + h2 * (-0.5
            + h2 * (1.0 / 24.0
                + h2 * (-1.0 / 720.0 + h2 * (1.0 / 40320.0 + h2 * (-1.0 / 3628800.0)))));
    let s = sin_h / angle;
    [cos_h, phi[0] * s, phi[1] * s, phi[2] * s]
}

/// What the first half kick and the drift read per particle.
struct KickDrift<'a> {
    dt: f64,
    constraints: &'a [Constraint],
    force: &'a [Vec3],
    torque: &'a [Vec3],
    mass: &'a [f64],
    inertia: &'a [f64],
    constraint: &'a [u32],
    /// The contact list's build positions and squared move limit, if it has a list.
    built_at: Option<(&'a [Vec3], f64)>,
    domain: &'a Domain,
}

/// Half kick of one particle: v += h F/m, ω += h T/I (for I > 0), then the components held by
/// its constraint, if any, set to their prescribed values.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn half_kick_particle(
    v: &mut Vec3,
    w: &mut Vec3,
    force: Vec3,
    torque: Vec3,
    h: f64,
    mass: f64,
    inertia: f64,
    constraint: Option<&Constraint>,
) {
    *v = add(*v, scale(force, h / mass));
    if inertia > 0.0 {
        *w = add(*w, scale(torque, h / inertia));
    }
    if let Some(c) = constraint {
        *v = Constraint::apply(&c.fixed_translation, c.velocity, *v);
        *w = Constraint::apply(&c.fixed_rotation, c.angular_velocity, *w);
    }
}

/// Drift of one particle: x += Δt v, q ← exp(Δt ω) ⊗ q (normalized).
#[inline(always)]
pub(crate) fn drift_particle(x: &mut Vec3, q: &mut Quat, v: Vec3, w: Vec3, dt: f64) {
    *x = add(*x, scale(v, dt));
    *q = qnormalize(qmul(exp_rotation(scale(w, dt)), *q));
}

avx2_twin! {
/// Particles `first..first + v.len()`: v += ½Δt F/m, ω += ½Δt T/I (constrained components
/// prescribed), x += Δt v, q ← exp(Δt ω) ⊗ q. Returns whether one of them moved beyond the
/// neighbour list's skin ([`moved`]; false without a list).
fn kick_drift_chunk(
    k: &KickDrift,
    first: usize,
    v: &mut [Vec3],
    w: &mut [Vec3],
    x: &mut [Vec3],
    q: &mut [Quat],
) -> bool {
    let (h, dt) = (0.5 * k.dt, k.dt);
    let mut stale = false;
    let particles = v.iter_mut().zip(w).zip(x.iter_mut().zip(q));
    for (o, ((v, w), (x, q))) in particles.enumerate() {
        let i = first + o;
        let constraint = (k.constraint[i] != NO_CONSTRAINT)
            .then(|| &k.constraints[k.constraint[i] as usize]);
        half_kick_particle(v, w, k.force[i], k.torque[i], h, k.mass[i], k.inertia[i], constraint);
        drift_particle(x, q, *v, *w, dt);
        if let Some((x0, limit)) = k.built_at {
            stale |= moved(*x, x0[i], k.domain, limit);
        }
    }
    stale
}
}

impl ParticleSystem {
    fn half_kick(&mut self) {
        let h = 0.5 * self.dt;
        let constraints = &self.constraints;
        let p = &mut self.particles;
        let (force, torque, mass, inertia, constraint) =
            (&p.force, &p.torque, &p.mass, &p.inertia, &p.constraint);
        p.velocity
            .par_iter_mut()
            .zip(p.angular_velocity.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_CHUNK)
            .for_each(|(i, (v, w))| {
                let c =
                    (constraint[i] != NO_CONSTRAINT).then(|| &constraints[constraint[i] as usize]);
                half_kick_particle(v, w, force[i], torque[i], h, mass[i], inertia[i], c);
            });
    }

    fn drift(&mut self) {
        let dt = self.dt;
        let p = &mut self.particles;
        let (v, w) = (&p.velocity, &p.angular_velocity);
        p.position
            .par_iter_mut()
            .zip(p.orientation.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_CHUNK)
            .for_each(|(i, (x, q))| drift_particle(x, q, v[i], w[i], dt));
    }

    /// Evaluates the forces of the initial state (LAMMPS's setup: no breaking, no history).
    pub fn setup(&mut self) {
        self.compute_forces(false);
    }

    /// First half kick and drift in one pass: v += ½Δt F/m, ω += ½Δt T/I (constrained
    /// components prescribed), x += Δt v, q ← exp(Δt ω) ⊗ q — per particle the same operations
    /// in the same order as `half_kick` then `drift`.
    /// Returns whether the contact list is stale after the drift (`None`: no contacts).
    fn kick_drift(&mut self) -> Option<bool> {
        let p = &mut self.particles;
        let n = p.position.len();
        let list = self.contacts.as_ref().map(|c| &c.list);
        let kick = KickDrift {
            dt: self.dt,
            constraints: &self.constraints,
            force: &p.force,
            torque: &p.torque,
            mass: &p.mass,
            inertia: &p.inertia,
            constraint: &p.constraint,
            built_at: list.and_then(|l| l.built_at(n)),
            domain: &self.domain,
        };
        let stale = p
            .velocity
            .par_chunks_mut(MIN_CHUNK)
            .zip(p.angular_velocity.par_chunks_mut(MIN_CHUNK))
            .zip(
                p.position
                    .par_chunks_mut(MIN_CHUNK)
                    .zip(p.orientation.par_chunks_mut(MIN_CHUNK)),
            )
            .enumerate()
            .map(|(chunk, ((v, w), (x, q)))| kick_drift_chunk(&kick, chunk * MIN_CHUNK, v, w, x, q))
            .reduce(|| false, |a, b| a || b);
        list.map(|l| stale || l.built_at(n).is_none())
    }

    /// Moves every wall by Δt times its velocity (after the particles' drift, before the new
    /// forces: LAMMPS evaluates a moving region at the new time step).
    fn move_walls(&mut self) {
        let dt = self.dt;
        for wall in &mut self.walls {
            wall.point = add(wall.point, scale(wall.velocity, dt));
        }
    }

    /// One velocity-Verlet step; forces must be current (call `setup` first). The second half
    /// kick is done in the per-particle gather of the new forces (`compute_forces_kick`), the
    /// neighbour-list check in the drift.
    pub fn verlet_step(&mut self) {
        let stale = self.kick_drift();
        self.move_walls();
        self.step += 1;
        self.compute_forces_kick(true, AfterGather::SecondKick, stale);
    }

    /// The unfused step (half kick, drift, forces, half kick), kept for the test that the fused
    /// step gives the same bits.
    #[doc(hidden)]
    pub fn verlet_step_unfused(&mut self) {
        self.half_kick();
        self.drift();
        self.move_walls();
        self.step += 1;
        self.compute_forces(true);
        self.half_kick();
    }

    /// `steps` velocity-Verlet steps, the same bits as `steps` calls of [`Self::verlet_step`]:
    /// between two steps the gather of one step also does the next step's first half kick and
    /// drift (one pass over the particles per step).
    pub fn run(&mut self, steps: usize) {
        if steps == 0 {
            return;
        }
        // On a pool thread: the parallel loops of each step then enter the pool cheaply.
        rayon::scope(|_| {
            let mut stale = self.kick_drift();
            for s in 1..=steps {
                self.move_walls();
                self.step += 1;
                let after = if s == steps {
                    AfterGather::SecondKick
                } else {
                    AfterGather::SecondKickAndNextDrift
                };
                stale = self.compute_forces_kick(true, after, stale);
            }
        });
    }

    /// Stable time step estimate 2/ω_max (s) from a Gershgorin bound on the bond stiffness
    /// per particle (rotations measured as l₀θ): translation Σ (2 max(k_r, k_s) + k_s)/m,
    /// rotation Σ (|k_s l₀²/4 + k_b| + |k_s l₀²/4 − k_b| + k_s l₀² + 2k_t)/I. Contacts add
    /// 2(k_n + k_t) for Hooke and the Hertz tangent at 5 % overlap.
    pub fn stable_timestep(&self) -> f64 {
        let (trans, rot) = self.stiffness_row_sums();
        let p = &self.particles;
        let mut omega2: f64 = 0.0;
        for i in 0..p.len() {
            omega2 = omega2.max(trans[i] / p.mass[i]);
            if p.inertia[i] > 0.0 {
                omega2 = omega2.max(rot[i] / p.inertia[i]);
            }
        }
        if omega2 > 0.0 {
            2.0 / omega2.sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// Per particle, the Gershgorin row sums of the stiffness for translation (N/m) and
    /// rotation (N·m/rad) used by the stable time step and by mass scaling.
    pub fn stiffness_row_sums(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.particles.len();
        let mut trans = vec![0.0; n];
        let mut rot = vec![0.0; n];
        for (k, pair) in self.bonds.pair.iter().enumerate() {
            if self.bonds.broken[k] {
                continue;
            }
            let s = &self.bonds.stiffness[k];
            let l2 = self.bonds.rest_length[k].powi(2);
            let (t, r) = match self.bond_law {
                BondLaw::Spring => (2.0 * s.normal, 0.0),
                BondLaw::Rotational => (
                    2.0 * s.normal.max(s.shear) + s.shear,
                    (s.shear * l2 / 4.0 + s.bending).abs()
                        + (s.shear * l2 / 4.0 - s.bending).abs()
                        + s.shear * l2
                        + 2.0 * s.twisting,
                ),
            };
            for &i in pair {
                trans[i] += t;
                rot[i] += r;
            }
        }
        if let Some(c) = &self.contacts {
            use super::granular::NormalSpring;
            let p = &self.particles;
            for &[i, j] in &c.list.pairs {
                let (i, j) = (i as usize, j as usize);
                let r_eff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                let h = match c.law.spring {
                    NormalSpring::Hooke => 1.0,
                    NormalSpring::Hertz => 1.5 * (0.05 * r_eff * r_eff).sqrt(),
                };
                let k = 2.0 * h * (c.law.normal_stiffness + c.law.tangential_stiffness);
                for (a, r) in [(i, p.radius[i]), (j, p.radius[j])] {
                    trans[a] += k;
                    rot[a] += k * r * r;
                }
            }
        }
        // Walls: the normal stiffness at an overlap of 0.05 R (as for sphere pairs above), on
        // every sphere (a wall moves between solves, so any sphere may meet it).
        for wall in &self.walls {
            let p = &self.particles;
            for (i, t) in trans.iter_mut().enumerate() {
                let r = p.radius[i];
                *t += super::wall::wall_stiffness(&wall.law, r, 0.05 * r);
            }
        }
        (trans, rot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_rotation_is_from_rotation_vector_to_two_ulp() {
        let mut worst: f64 = 0.0;
        for k in 0..20000 {
            let a = 10f64.powf(-14.0 + 12.5 * k as f64 / 20000.0); // |φ| up to 0.03 (> 2/64)
            let phi = [0.6 * a, -0.48 * a, 0.64 * a];
            let (got, want) = (exp_rotation(phi), from_rotation_vector(phi));
            for c in 0..4 {
                let scale = if c == 0 { 1.0 } else { a };
                worst = worst.max((got[c] - want[c]).abs() / (scale * f64::EPSILON));
            }
        }
        assert!(worst <= 2.0, "{worst} ulp");
        assert_eq!(exp_rotation([0.0; 3]), from_rotation_vector([0.0; 3]));
        assert_eq!(
            exp_rotation([0.5, 0.2, 0.0]),
            from_rotation_vector([0.5, 0.2, 0.0])
        );
    }
}
