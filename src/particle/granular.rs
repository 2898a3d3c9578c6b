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
//!
//! With one of LAMMPS `pair_style granular`'s damping models (`velocity`, `mass_velocity`,
//! `viscoelastic`, `tsuji`; <https://docs.lammps.org/pair_granular.html>) the contact follows
//! `pair granular` instead ([`granular_contact`]): normal `hooke` or `hertz`, damping
//! F_n,damp = −η_n v_n, tangential `linear_history` (Hooke) or `mindlin` (Hertz, k_t a) with
//! η_t = x_γt η_n, Coulomb cap μ |F_n|, optional `limit_damping`.

use crate::math::vector::*;

/// Normal damping model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Damping {
    /// Silbert et al. (2001), LAMMPS `gran/hooke/history`, `gran/hertz/history`:
    /// F_n,damp = −h m* γ_n v_n, F_t,damp = −h m* γ_t v_t (h = 1 or √(δR*)).
    #[default]
    Silbert,
    /// LAMMPS `damping velocity`: η_n = η_n0 (N·s/m).
    Velocity,
    /// LAMMPS `damping mass_velocity`: η_n = η_n0 m* (η_n0 in 1/s).
    MassVelocity,
    /// LAMMPS `damping viscoelastic`: η_n = η_n0 a m*, a = √(δR*) (η_n0 in 1/(m·s)).
    Viscoelastic,
    /// LAMMPS `damping tsuji`: η_n = α (m* F_ne/δ)^½, α from the restitution coefficient.
    Tsuji,
}

impl Damping {
    /// The `particle.contact.damping` name.
    pub fn name(self) -> &'static str {
        match self {
            Damping::Silbert => "silbert",
            Damping::Velocity => "velocity",
            Damping::MassVelocity => "mass_velocity",
            Damping::Viscoelastic => "viscoelastic",
            Damping::Tsuji => "tsuji",
        }
    }
}

/// Tsuji's damping factor α(e) for the restitution coefficient e (0 ≤ e ≤ 1): the polynomial
/// fit α = 1.2728 − 4.2783 e + 11.087 e² − 22.348 e³ + 27.467 e⁴ − 18.022 e⁵ + 4.8218 e⁶
/// (Tsuji, Tanaka & Ishida, Powder Technol. 71, 239 (1992); Marshall, J. Comput. Phys. 228,
/// 1541 (2009), eq. 53), as LAMMPS 22 Jul 2025 `GranSubModDampingTsuji::init` evaluates it
/// (the same grouping of terms; no extra √2 factor in that version — checked against its
/// trajectories, tests/particle_lammps_damping.rs).
pub fn tsuji_alpha(e: f64) -> f64 {
    let mut a = 1.2728 - 4.2783 * e + 11.087 * (e * e);
    a += -22.348 * (e * e * e) + 27.467 * (e * e).powi(2);
    a += -18.022 * ((e * e).powi(2) * e) + 4.8218 * (e * e * e).powi(2);
    a
}

/// Normal damping coefficient η_n (N·s/m) of LAMMPS `pair granular`
/// (<https://docs.lammps.org/pair_granular.html>, "damping" keyword):
/// - `velocity`: η_n = η_n0;
/// - `mass_velocity`: η_n = η_n0 m*;
/// - `viscoelastic`: η_n = η_n0 a m*, a = √(δR*) the contact radius;
/// - `tsuji`: η_n = α √(m* k_n), k_n = F_ne/δ the secant stiffness at the current overlap (k_n
///   for Hooke, k_n a for Hertz), `coefficient` = α ([`tsuji_alpha`]).
///
/// `coefficient` is η_n0 (or α), `f_elastic` the elastic normal force F_ne, `delta` the overlap.
/// Silbert damping has no η_n of this form (it is per unit mass and scaled by h): returns
/// h m* γ_n with h = `contact_radius` for Hertz — pass the spring's h.
pub fn normal_damping_coefficient(
    model: Damping,
    coefficient: f64,
    m_eff: f64,
    contact_radius: f64,
    f_elastic: f64,
    delta: f64,
) -> f64 {
    match model {
        Damping::Velocity => coefficient,
        Damping::MassVelocity => coefficient * m_eff,
        Damping::Viscoelastic => coefficient * m_eff * contact_radius,
        Damping::Tsuji => {
            let k = if delta > 0.0 {
                (f_elastic / delta).max(0.0)
            } else {
                0.0
            };
            coefficient * (m_eff * k).sqrt()
        }
        Damping::Silbert => contact_radius * m_eff * coefficient,
    }
}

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
    /// Normal damping model. For the LAMMPS models `normal_damping` is η_n0 (units of the
    /// model) or, for Tsuji, α; the tangential damping is `tangential_damping` × η_n (x_γt).
    pub damping: Damping,
    /// LAMMPS `limit_damping`: the normal force (elastic + damping) is clipped at ≥ 0.
    pub limit_damping: bool,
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
/// `None` (and clears the history) when the spheres do not touch. Silbert damping follows
/// LAMMPS's classic `gran/*/history`, the other models `pair granular` ([`granular_contact`]).
#[inline(always)]
pub fn contact(
    law: &ContactLaw,
    i: &Sphere,
    j: &Sphere,
    del: Vec3,
    shear: &mut Vec3,
    dt: f64,
    update_history: bool,
) -> Option<ContactLoads> {
    if law.damping == Damping::Silbert {
        classic_contact(law, i, j, del, shear, dt, update_history)
    } else {
        granular_contact(law, i, j, del, shear, dt, update_history)
    }
}

/// Quasi-static contact (load steps read at static equilibrium, no velocities): `law` without
/// its dashpots, the tangential history advanced by the relative tangential displacement of the
/// contact points since the last converged state instead of by v Δt — the backward-Euler return
/// mapping of the Coulomb slider (Simo & Hughes, *Computational Inelasticity*, 1998, §1.2;
/// Wriggers, *Computational Contact Mechanics*, 2006, §5.2), with the spring and cap of `law`:
/// - Δs = Δx_i − Δx_j − (R_i Δθ_i + R_j Δθ_j) × n̂ (its tangential part), Δx, Δθ the
///   displacements and rotation vectors since the converged state, given as the spheres' `v`
///   and `omega` (the "velocity" over a unit pseudo-time step);
/// - ξ_trial = ξ_c (turned into the current tangent plane) + Δs, F_t = −k ξ_trial;
/// - slip when |F_t| > μ F_n: F_t ← μ F_n F_t/|F_t|, ξ = −F_t/k.
///
/// `committed` is ξ_c; returns the loads (`None` when the spheres do not touch) and the history
/// to commit if this state converges (ξ_trial, or the slipped ξ).
pub fn static_contact(
    law: &ContactLaw,
    increment_i: &Sphere,
    increment_j: &Sphere,
    del: Vec3,
    committed: Vec3,
) -> (Option<ContactLoads>, Vec3) {
    let undamped = ContactLaw {
        normal_damping: 0.0,
        tangential_damping: 0.0,
        ..*law
    };
    let mut shear = committed;
    let loads = contact(
        &undamped,
        increment_i,
        increment_j,
        del,
        &mut shear,
        1.0,
        true,
    );
    (loads, shear)
}

/// LAMMPS `pair_style granular` (22 Jul 2025; <https://docs.lammps.org/pair_granular.html>,
/// `GranularModel::calculate_forces`) for normal `hooke`/`hertz`, any damping model but
/// Silbert's, tangential `linear_history` (Hooke) or `mindlin` (Hertz), no rolling/twisting:
/// - n̂ = (x_i − x_j)/r, δ = R_i + R_j − r, a = √(δR*);
/// - F_ne = k_n δ (Hooke) or k_n a δ (Hertz); F_n = F_ne − η_n v_n (η_n from
///   [`normal_damping_coefficient`]), set to 0 if negative with `limit_damping`;
/// - slip velocity v_tr = v_t − (R_i ω_i + R_j ω_j) × n̂; history ξ: rotated into the tangent
///   plane keeping its length when |ξ·n̂| k > 10⁻¹⁰ F_crit, then ξ += Δt v_tr;
/// - F_t = −k ξ − x_γt η_n v_tr with k = k_t (Hooke) or k_t a (Mindlin), capped at
///   F_crit = μ |F_n| (on sliding ξ = −(F_t − F_t,damp)/k);
/// - torques −(R − δ/2) n̂ × F_t on both spheres.
#[inline(always)]
pub fn granular_contact(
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
    let delta = radsum - r;
    let r_eff = i.radius * j.radius / radsum;
    let nx = scale(del, rinv);
    let vr = sub(i.v, j.v);
    let vnnr = dot(vr, nx);
    let vt = sub(vr, scale(nx, vnnr));
    let wr = add(scale(i.omega, i.radius), scale(j.omega, j.radius));
    let vtr = sub(vt, cross(wr, nx));
    let m_eff = i.mass * j.mass / (i.mass + j.mass);
    let a = (delta * r_eff).sqrt();
    let f_elastic = match law.spring {
        NormalSpring::Hooke => law.normal_stiffness * delta,
        NormalSpring::Hertz => law.normal_stiffness * a * delta,
    };
    let eta =
        normal_damping_coefficient(law.damping, law.normal_damping, m_eff, a, f_elastic, delta);
    let mut f_n = f_elastic + (-eta * vnnr);
    if law.limit_damping && f_n < 0.0 {
        f_n = 0.0;
    }
    let f_crit = f_n.abs() * law.friction;
    let k = match law.spring {
        NormalSpring::Hooke => law.tangential_stiffness,
        NormalSpring::Hertz => law.tangential_stiffness * a,
    };
    let damp = law.tangential_damping * eta;
    if update_history {
        let rsht = dot(*shear, nx);
        if rsht.abs() * k > 1e-10 * f_crit {
            let shrmag = norm(*shear);
            let projected = sub(*shear, scale(nx, rsht));
            let prjmag = norm(projected);
            *shear = scale(projected, if prjmag > 0.0 { shrmag / prjmag } else { 0.0 });
        }
        *shear = add(*shear, scale(vtr, dt));
    }
    let fdamp = scale(vtr, -damp);
    let mut fs = add(scale(*shear, -k), fdamp);
    let magfs = norm(fs);
    if magfs > f_crit {
        if norm(*shear) != 0.0 {
            fs = scale(fs, f_crit / magfs);
            *shear = scale(sub(fs, fdamp), -1.0 / k);
        } else {
            fs = [0.0; 3];
        }
    }
    let force_i = add(scale(nx, f_n), fs);
    let tq = neg(cross(nx, fs));
    Some(ContactLoads {
        force_i,
        torque_i: scale(tq, i.radius - 0.5 * delta),
        torque_j: scale(tq, j.radius - 0.5 * delta),
    })
}

/// The classic spring–dashpot–slider (Silbert damping), LAMMPS `gran/hooke/history` and
/// `gran/hertz/history` (`limit_damping` clips the normal force at ≥ 0).
#[inline(always)]
fn classic_contact(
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
    let mut ccel = h * (law.normal_stiffness * overlap * rinv - damp);
    if law.limit_damping {
        ccel = ccel.max(0.0);
    }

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
            damping: Damping::Silbert,
            limit_damping: true,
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

    /// Two spheres approaching head-on along x (no tangential motion): the normal force of each
    /// damping model against the formula worked by hand.
    #[test]
    fn damping_models_normal_force_by_hand() {
        let (ri, rj, mi, mj): (f64, f64, f64, f64) = (0.5, 0.4, 2.0, 3.0);
        let (delta, vn): (f64, f64) = (0.02, -1.5); // overlap, v_n = (v_i − v_j)·n̂ (approaching)
        let m_eff = mi * mj / (mi + mj); // 1.2
        let r_eff = ri * rj / (ri + rj); // 0.2/0.9
        let a = (delta * r_eff).sqrt();
        let i = Sphere {
            v: [vn, 0.0, 0.0],
            omega: [0.0; 3],
            radius: ri,
            mass: mi,
        };
        let j = Sphere {
            v: [0.0; 3],
            omega: [0.0; 3],
            radius: rj,
            mass: mj,
        };
        let del = [ri + rj - delta, 0.0, 0.0];
        for spring in [NormalSpring::Hooke, NormalSpring::Hertz] {
            let kn = 1000.0;
            let fe = match spring {
                NormalSpring::Hooke => kn * delta,
                NormalSpring::Hertz => kn * a * delta,
            };
            let e: f64 = 0.5;
            let alpha = 1.2728 - 4.2783 * e + 11.087 * e.powi(2) - 22.348 * e.powi(3)
                + 27.467 * e.powi(4)
                - 18.022 * e.powi(5)
                + 4.8218 * e.powi(6);
            assert!((tsuji_alpha(e) - alpha).abs() < 1e-14);
            for (model, c, eta) in [
                (Damping::Velocity, 7.0, 7.0),
                (Damping::MassVelocity, 7.0, 7.0 * m_eff),
                (Damping::Viscoelastic, 7.0, 7.0 * m_eff * a),
                (Damping::Tsuji, alpha, alpha * (m_eff * fe / delta).sqrt()),
            ] {
                let law = ContactLaw {
                    spring,
                    normal_stiffness: kn,
                    tangential_stiffness: 300.0,
                    normal_damping: c,
                    tangential_damping: 1.0,
                    friction: 0.5,
                    rolling_friction: 0.0,
                    cohesion: 0.0,
                    damping: model,
                    limit_damping: false,
                };
                let l = contact(&law, &i, &j, del, &mut [0.0; 3], 1e-3, true).unwrap();
                let want = fe - eta * vn;
                assert!(
                    (l.force_i[0] - want).abs() <= 1e-12 * want.abs(),
                    "{model:?} {spring:?}: {} vs {want}",
                    l.force_i[0]
                );
                assert_eq!(l.force_i[1], 0.0);
                // Separating fast: damping pulls; limit_damping clips the total at 0.
                let away = Sphere {
                    v: [1e3, 0.0, 0.0],
                    ..i
                };
                let pulled = contact(&law, &away, &j, del, &mut [0.0; 3], 1e-3, true).unwrap();
                assert!((pulled.force_i[0] - (fe - eta * 1e3)).abs() <= 1e-9 * eta * 1e3);
                let clipped = ContactLaw {
                    limit_damping: true,
                    ..law
                };
                let l = contact(&clipped, &away, &j, del, &mut [0.0; 3], 1e-3, true).unwrap();
                assert_eq!(l.force_i, [0.0; 3]);
            }
        }
    }

    /// Quasi-static friction: two pressed spheres, the first moved tangentially by Δ since the
    /// converged state: F_t = −k_t Δ while k_t Δ < μ F_n (stick), then F_t = μ F_n with the
    /// history left on the cone, ξ = μ F_n / k_t (slip); a rotation of sphere i by Δθ moves its
    /// contact point by −R_i Δθ × n̂.
    #[test]
    fn static_friction_sticks_then_slides() {
        for damping in [Damping::Silbert, Damping::Velocity] {
            let law = ContactLaw {
                spring: NormalSpring::Hooke,
                normal_stiffness: 1e3,
                tangential_stiffness: 400.0,
                normal_damping: 5.0,
                tangential_damping: 5.0,
                friction: 0.5,
                rolling_friction: 0.0,
                cohesion: 0.0,
                damping,
                limit_damping: true,
            };
            let (r, overlap) = (0.5, 0.01);
            let f_n = 1e3 * overlap;
            let del = [2.0 * r - overlap, 0.0, 0.0];
            let at_rest = Sphere {
                v: [0.0; 3],
                omega: [0.0; 3],
                radius: r,
                mass: 1.0,
            };
            let moved = |d: f64| Sphere {
                v: [0.0, d, 0.0],
                ..at_rest
            };
            let stick = 1e-3; // k_t Δ = 0.4 < μ F_n = 5
            let (l, xi) = static_contact(&law, &moved(stick), &at_rest, del, [0.0; 3]);
            let l = l.unwrap();
            assert!(
                (l.force_i[0] - f_n).abs() < 1e-12 * f_n,
                "{damping:?}: no dashpot"
            );
            assert!(
                (l.force_i[1] + 400.0 * stick).abs() < 1e-12,
                "{:?}",
                l.force_i
            );
            assert!((xi[1] - stick).abs() < 1e-15);
            let (l, xi) = static_contact(&law, &moved(1.0), &at_rest, del, [0.0; 3]);
            assert!((l.unwrap().force_i[1] + 0.5 * f_n).abs() < 1e-12);
            assert!((xi[1] - 0.5 * f_n / 400.0).abs() < 1e-12, "{xi:?}");
            // The committed history is kept: no further motion, the same force.
            let (l, _) = static_contact(&law, &at_rest, &at_rest, del, xi);
            assert!((l.unwrap().force_i[1] + 0.5 * f_n).abs() < 1e-12);
            // A rotation of i by Δθ about z: slip −R Δθ ẑ × x̂ = −R Δθ ŷ, so F_t = +k_t R Δθ ŷ.
            let turned = Sphere {
                omega: [0.0, 0.0, stick / r],
                ..at_rest
            };
            let (l, _) = static_contact(&law, &turned, &at_rest, del, [0.0; 3]);
            assert!((l.unwrap().force_i[1] - 400.0 * stick).abs() < 1e-12);
        }
    }
}
