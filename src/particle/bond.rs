//! What every bond law takes and returns: the two ends' kinematics in, forces and torques on
//! both ends out, plus the load measures the rupture criterion needs.

use crate::math::vector::{add, norm, scale, sub, Quat, Vec3};

/// Kinematic state of one bond end (lab frame, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondEnd {
    /// Position x (m).
    pub x: Vec3,
    /// Orientation q, body → lab.
    pub q: Quat,
    /// Velocity v (m/s).
    pub v: Vec3,
    /// Angular velocity ω (rad/s).
    pub omega: Vec3,
}

/// The bond vector r = x_a − x_b with its length |r| and direction r̂ = r/|r|, formed once
/// per bond and shared by the elastic and the damping terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondAxis {
    pub vector: Vec3,
    pub length: f64,
    pub unit: Vec3,
}

impl BondAxis {
    #[inline(always)]
    pub fn between(a: &BondEnd, b: &BondEnd) -> BondAxis {
        let vector = sub(a.x, b.x);
        let length = norm(vector);
        BondAxis {
            vector,
            length,
            unit: scale(vector, 1.0 / length),
        }
    }
}

/// Forces (N) and torques (N·m) a bond puts on its ends a and b.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BondLoads {
    pub force_a: Vec3,
    pub torque_a: Vec3,
    pub force_b: Vec3,
    pub torque_b: Vec3,
}

impl BondLoads {
    pub fn plus(self, o: BondLoads) -> BondLoads {
        BondLoads {
            force_a: add(self.force_a, o.force_a),
            torque_a: add(self.torque_a, o.torque_a),
            force_b: add(self.force_b, o.force_b),
            torque_b: add(self.torque_b, o.torque_b),
        }
    }

    pub fn scaled(self, w: f64) -> BondLoads {
        BondLoads {
            force_a: scale(self.force_a, w),
            torque_a: scale(self.torque_a, w),
            force_b: scale(self.force_b, w),
            torque_b: scale(self.torque_b, w),
        }
    }
}

/// The elastic load carried by a bond, as the rupture criterion sees it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BondMeasures {
    /// Normal force F_r (N), signed: > 0 in tension.
    pub normal_force: f64,
    /// |F_s| (N), both shear parts.
    pub shear_force: f64,
    /// |T_b| (N·m).
    pub bending_torque: f64,
    /// |T_t| (N·m).
    pub twisting_torque: f64,
    /// Elastic energy stored in the bond (J): ½F_r²/k_r + ½|F_s|²/k_s + ½k_b θ² + ½k_t ψ².
    pub energy: f64,
}
