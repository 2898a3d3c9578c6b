//! The particle state in struct-of-arrays form, and the bond list.

use super::bond::BondEnd;
use super::bond_rotational::{RotationalDamping, RotationalStiffness};
use super::granular::Sphere;
use super::rupture::CriticalLoads;
use crate::math::vector::{Quat, Vec3};

/// Per-particle arrays (SI units), all of the same length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// x (m).
    pub position: Vec<Vec3>,
    /// v (m/s).
    pub velocity: Vec<Vec3>,
    /// ω (rad/s), lab frame.
    pub angular_velocity: Vec<Vec3>,
    /// q, unit quaternion body → lab, (w, x, y, z).
    pub orientation: Vec<Quat>,
    /// Sphere radius R (m), used by contacts.
    pub radius: Vec<f64>,
    /// m (kg).
    pub mass: Vec<f64>,
    /// Moment of inertia I (kg·m²), isotropic.
    pub inertia: Vec<f64>,
    /// T (K).
    pub temperature: Vec<f64>,
    /// Specific heat capacity c_p (J/(kg·K)).
    pub heat_capacity: Vec<f64>,
    /// Index of the fiber a particle belongs to.
    pub fiber: Vec<usize>,
    /// User group bits (which groups a particle belongs to).
    pub group: Vec<u32>,
    /// Index into the constraint table, `NO_CONSTRAINT` for a free particle.
    pub constraint: Vec<u32>,
    /// Force F (N) and torque T (N·m) from the last force evaluation.
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
}

pub const NO_CONSTRAINT: u32 = u32::MAX;

/// Equal-length views of the arrays a force loop reads per particle (x, q, v, ω, R, m). Made
/// inside a loop's task, their lengths are one value, so indexing all of them at one particle
/// costs one bounds check instead of one per array.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<'a> {
    pub position: &'a [Vec3],
    pub orientation: &'a [Quat],
    pub velocity: &'a [Vec3],
    pub angular_velocity: &'a [Vec3],
    pub radius: &'a [f64],
    pub mass: &'a [f64],
}

impl Kinematics<'_> {
    /// Particle i as a bond end.
    #[inline(always)]
    pub fn end(&self, i: usize) -> BondEnd {
        BondEnd {
            x: self.position[i],
            q: self.orientation[i],
            v: self.velocity[i],
            omega: self.angular_velocity[i],
        }
    }

    /// Particle i as a contact sphere.
    #[inline(always)]
    pub fn sphere(&self, i: usize) -> Sphere {
        Sphere {
            v: self.velocity[i],
            omega: self.angular_velocity[i],
            radius: self.radius[i],
            mass: self.mass[i],
        }
    }
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The kinematic arrays, cut to one length.
    #[inline(always)]
    pub fn kinematics(&self) -> Kinematics<'_> {
        let n = self.len();
        Kinematics {
            position: &self.position[..n],
            orientation: &self.orientation[..n],
            velocity: &self.velocity[..n],
            angular_velocity: &self.angular_velocity[..n],
            radius: &self.radius[..n],
            mass: &self.mass[..n],
        }
    }

    /// Appends a particle at rest with identity orientation.
    pub fn push(&mut self, x: Vec3, radius: f64, mass: f64, inertia: f64, fiber: usize) {
        self.position.push(x);
        self.velocity.push([0.0; 3]);
        self.angular_velocity.push([0.0; 3]);
        self.orientation.push(crate::math::vector::IDENTITY);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.temperature.push(0.0);
        self.heat_capacity.push(0.0);
        self.fiber.push(fiber);
        self.group.push(0);
        self.constraint.push(NO_CONSTRAINT);
        self.force.push([0.0; 3]);
        self.torque.push([0.0; 3]);
    }
}

/// Per-bond arrays. End a = `pair[k][0]`, end b = `pair[k][1]` (LAMMPS's larger tag: the bond
/// law is evaluated in b's body frame).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bonds {
    pub pair: Vec<[usize; 2]>,
    /// Rest length l₀ (m).
    pub rest_length: Vec<f64>,
    /// Rest bond vector x_a − x_b at creation (m), in b's body frame — equal to the lab frame,
    /// as bonds are made with identity orientations (LAMMPS's convention).
    pub rest_vector: Vec<Vec3>,
    pub stiffness: Vec<RotationalStiffness>,
    pub damping: Vec<RotationalDamping>,
    pub critical: Vec<CriticalLoads>,
    pub broken: Vec<bool>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.pair.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pair.is_empty()
    }

    /// Adds an intact bond between a and b with its rest state taken from the positions.
    pub fn push(
        &mut self,
        pair: [usize; 2],
        positions: &[Vec3],
        stiffness: RotationalStiffness,
        damping: RotationalDamping,
        critical: CriticalLoads,
    ) {
        let rest = crate::math::vector::sub(positions[pair[0]], positions[pair[1]]);
        self.push_rest(pair, rest, stiffness, damping, critical);
    }

    /// Adds an intact bond between a and b at rest with the bond vector `rest` = x_a − x_b (m),
    /// e.g. its minimum image in a periodic box.
    pub fn push_rest(
        &mut self,
        pair: [usize; 2],
        rest: Vec3,
        stiffness: RotationalStiffness,
        damping: RotationalDamping,
        critical: CriticalLoads,
    ) {
        self.pair.push(pair);
        self.rest_length.push(crate::math::vector::norm(rest));
        self.rest_vector.push(rest);
        self.stiffness.push(stiffness);
        self.damping.push(damping);
        self.critical.push(critical);
        self.broken.push(false);
    }
}

/// A kinematic constraint: the velocity components along `fixed_translation` (orthonormal
/// directions) are held at those of `velocity`, likewise for rotation. A frozen particle has all
/// six components fixed at zero; a prescribed-velocity group has non-zero `velocity`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Constraint {
    pub fixed_translation: Vec<Vec3>,
    pub fixed_rotation: Vec<Vec3>,
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
}

impl Constraint {
    pub const AXES: [Vec3; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// All six components held at rest.
    pub fn frozen() -> Constraint {
        Constraint {
            fixed_translation: Self::AXES.to_vec(),
            fixed_rotation: Self::AXES.to_vec(),
            ..Constraint::default()
        }
    }

    /// Replaces the fixed components of `v` by the prescribed ones.
    pub fn apply(dirs: &[Vec3], prescribed: Vec3, v: Vec3) -> Vec3 {
        use crate::math::vector::{add, dot, scale};
        let mut out = v;
        for &d in dirs {
            out = add(out, scale(d, dot(prescribed, d) - dot(out, d)));
        }
        out
    }
}
