//! Granular contact between two spheres that are not bonded: the spring–dashpot–slider of
//! Silbert et al., Phys. Rev. E 64, 051302 (2001), as in LAMMPS `gran/hooke/history` and
//! `gran/hertz/history` (with `limit_damping`), plus a constant rolling-resistance torque and
//! DMT cohesion.
//!
//! With overlap δ = R_i + R_j − r, n̂ = (x_i − x_j)/r, effective mass m* and radius R*:
//! - normal: F_n = h (k_n δ − m* γ_n v_n), h = 1 (Hooke) or √(δ R*) (Hertz), clipped at ≥ 0;
//! - tangential: shear displacement ξ integrated from the slip velocity, kept in the tangent
//!   plane, F_t = −h (k_t ξ + m* γ_t v_t), capped at μ F_n (Coulomb; ξ rescaled on sliding);
//! - rolling: T = −μ_r R* F_n ω̂_roll on i (ω̂_roll the unit relative rolling rate), opposite on j;
//! - cohesion: an attractive normal force 2π w R* (DMT pull-off, w the work of adhesion, J/m²).

use crate::math::vector::*;

/// Normal spring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalSpring {
    /// Linear: F = k_n δ (k_n in N/m).
    Hooke,
    /// Hertz: F = k_n δ √(δ R*) (k_n in Pa, = 4/3 E* for elastic spheres).
    Hertz,
}

/// Coefficients of a granular contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    pub spring: NormalSpring,
    /// k_n (N/m for Hooke, Pa for Hertz).
    pub normal_stiffness: f64,
    /// k_t (same units as k_n).
    pub tangential_stiffness: f64,
    /// γ_n (1/s), normal damping per unit effective mass.
    pub normal_damping: f64,
    /// γ_t (1/s), tangential damping per unit effective mass.
    pub tangential_damping: f64,
    /// Coulomb friction coefficient μ (−).
    pub friction: f64,
    /// Rolling friction coefficient μ_r (−).
    pub rolling_friction: f64,
    /// Work of adhesion w (J/m²).
    pub cohesion: f64,
}

/// One sphere of a contact pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub v: Vec3,
    pub omega: Vec3,
    pub radius: f64,
    pub mass: f64,
}

/// Loads of one contact: the force on i (j gets −force) and the torques on i and j.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactLoads {
    pub force_i: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
}

/// Contact loads for `del` = x_i − x_j (minimum image). `shear` is the pair's tangential
/// history ξ (m); it is advanced by `dt` only when `update_history` (not at setup). Returns
/// `None` (and clears the history) when the spheres do not touch.
pub fn contact(
    law: &ContactLaw,
    i: &Sphere,
    j: &Sphere,
    del: Vec3,
    shear: &mut Vec3,
    dt: f64,
    update_history: bool,
) -> Option<ContactLoads> {
    let rsq = dot(del, del);
    let radsum = i.radius + j.radius;
    if rsq >= radsum * radsum {
        *shear = [0.0; 3];
        return None;
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = rinv * rinv;
    let overlap = radsum - r;
    let r_eff = i.radius * j.radius / radsum;
    let m_eff = i.mass * j.mass / (i.mass + j.mass);

    // Relative velocity, normal and tangential parts.
    let vr = sub(i.v, j.v);
    let vnnr = dot(vr, del);
    let vn = scale(del, vnnr * rsqinv);
    let vt = sub(vr, vn);
    let wr = scale(
        add(scale(i.omega, i.radius), scale(j.omega, j.radius)),
        rinv,
    );

    // Normal force per unit length of del (LAMMPS's ccel).
    let h = match law.spring {
        NormalSpring::Hooke => 1.0,
        NormalSpring::Hertz => (overlap * r_eff).sqrt(),
    };
    let damp = m_eff * law.normal_damping * vnnr * rsqinv;
    let ccel = (h * (law.normal_stiffness * overlap * rinv - damp)).max(0.0);

    // Slip velocity at the contact point, and the shear history.
    let vtr = add(vt, cross(del, wr));
    if update_history {
        add_to(shear, scale(vtr, dt));
    }
    let shrmag = norm(*shear);
    let rsht = dot(*shear, del) * rsqinv;
    if update_history {
        *shear = sub(*shear, scale(del, rsht));
    }
    let damp_t = scale(vtr, m_eff * law.tangential_damping);
    let mut fs = scale(add(scale(*shear, law.tangential_stiffness), damp_t), -h);
    let fs_mag = norm(fs);
    let fn_limit = law.friction * (ccel * r).abs();
    if fs_mag > fn_limit {
        if shrmag != 0.0 {
            let ratio = fn_limit / fs_mag;
            let d = scale(damp_t, 1.0 / law.tangential_stiffness);
            *shear = sub(scale(add(*shear, d), ratio), d);
            fs = scale(fs, ratio);
        } else {
            fs = [0.0; 3];
        }
    }

    let n_hat = scale(del, rinv);
    let normal_force = ccel * r;
    let cohesion = 2.0 * std::f64::consts::PI * law.cohesion * r_eff;
    let force_i = add(scale(n_hat, normal_force - cohesion), fs);
    let tor = scale(cross(del, fs), rinv);
    let mut torque_i = scale(tor, -i.radius);
    let mut torque_j = scale(tor, -j.radius);
    if law.rolling_friction > 0.0 {
        let dw = sub(i.omega, j.omega);
        let rolling = sub(dw, scale(n_hat, dot(dw, n_hat)));
        let t = scale(
            unit_or_zero(rolling),
            law.rolling_friction * r_eff * normal_force,
        );
        torque_i = sub(torque_i, t);
        torque_j = add(torque_j, t);
    }
    Some(ContactLoads {
        force_i,
        torque_i,
        torque_j,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rolling_without_slip_has_no_tangential_force() {
        let law = ContactLaw {
            spring: NormalSpring::Hooke,
            normal_stiffness: 1e3,
            tangential_stiffness: 300.0,
            normal_damping: 0.0,
            tangential_damping: 10.0,
            friction: 0.5,
            rolling_friction: 0.0,
            cohesion: 0.0,
        };
        let (r, w) = (0.5, 2.0);
        // i spins about z; its contact point (at −R x̂ from its centre) moves at −R w ŷ,
        // cancelled by the translation v = R w ŷ: the contact point is at rest, as is j.
        let i = Sphere {
            v: [0.0, r * w, 0.0],
            omega: [0.0, 0.0, w],
            radius: r,
            mass: 1.0,
        };
        let j = Sphere {
            v: [0.0; 3],
            omega: [0.0; 3],
            radius: r,
            mass: 1.0,
        };
        let mut shear = [0.0; 3];
        let l = contact(&law, &i, &j, [0.99, 0.0, 0.0], &mut shear, 1e-3, true).unwrap();
        assert!(l.force_i[1].abs() < 1e-12, "{:?}", l.force_i);
        // Sliding (no spin) is resisted.
        let slide = Sphere {
            omega: [0.0; 3],
            ..i
        };
        let l = contact(
            &law,
            &slide,
            &j,
            [0.99, 0.0, 0.0],
            &mut [0.0; 3],
            1e-3,
            true,
        )
        .unwrap();
        assert!(l.force_i[1] < 0.0);
    }
}
