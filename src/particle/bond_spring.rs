//! The plain harmonic bond of LAMMPS `bond_style bpm/spring`: a central force
//! F = k_r (r − r₀) along the bond (plus the normal damping of bpm/rotational, γ_n (Δv·r̂) r̂),
//! no torques. Cheap, and enough for fiber tension; it carries no bending or twist.

use super::bond::{BondEnd, BondLoads, BondMeasures};
use crate::math::vector::*;

/// Elastic loads of a spring bond with stiffness `k` (N/m) and rest vector `rest` = x_a − x_b.
pub fn spring_elastic(a: &BondEnd, b: &BondEnd, rest: Vec3, k: f64) -> (BondLoads, BondMeasures) {
    let r_vec = sub(a.x, b.x);
    let r = norm(r_vec);
    let f_r = k * (r - norm(rest));
    // Tension (f_r > 0) pulls b toward a, i.e. along r̂ = (x_a − x_b)/r.
    let force_b = scale(r_vec, f_r / r);
    (
        BondLoads {
            force_a: neg(force_b),
            force_b,
            ..BondLoads::default()
        },
        BondMeasures {
            normal_force: f_r,
            energy: 0.5 * f_r * f_r / k,
            ..BondMeasures::default()
        },
    )
}
