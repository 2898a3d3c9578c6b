//! Heat conduction between particles: rod conduction through bonds, conduction through sphere
//! contacts, on the shared conductance network of [`crate::conduction`] (explicit update,
//! implicit steps, direct steady-state solve), re-exported here.
//!
//! - Rod conduction through a bond (constant-volume rod, the seeds' model):
//!   G = k̂ l₀ / l², k̂ = k π r₀² ([`rod_conductance`]).
//! - Contact conduction: G = h π a² (`heat area` in LAMMPS) or G = 2 k a (`heat radius`), with the
//!   contact radius a = √(R* δ), R* = R_i R_j / (R_i + R_j), δ the overlap ([`contact_radius`]).

pub use crate::conduction::{
    end_fluxes, rod_conductance, run_implicit_to_steady_state, run_to_steady_state,
    ConductanceNetwork, ContactLaw, ExplicitRun, HeatError, ImplicitRun, ImplicitStepper, Link,
    TransientResult,
};

/// Contact radius a = √(R* δ) (m) of two spheres of radii `r_i`, `r_j` overlapping by `overlap`
/// δ = r_i + r_j − d (m); zero when they do not overlap.
pub fn contact_radius(r_i: f64, r_j: f64, overlap: f64) -> f64 {
    let effective_radius = r_i * r_j / (r_i + r_j);
    (effective_radius * overlap.max(0.0)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conduction::tests::{chain, run_chain};

    #[test]
    fn contact_laws_match_lammps_definitions() {
        // Equal spheres d = 1 overlapping by 0.05: R* = 0.25, a = √0.0125.
        let a = contact_radius(0.5, 0.5, 0.05);
        assert!((a - 0.0125f64.sqrt()).abs() < 1e-15);
        assert_eq!(contact_radius(0.5, 0.5, -0.1), 0.0);
        let radius = ContactLaw::Radius { k: 1.0 }.conductance(a);
        assert!((radius - 2.0 * a).abs() < 1e-15);
        let area = ContactLaw::Area { h: 3.0 }.conductance(a);
        assert!((area - 3.0 * std::f64::consts::PI * 0.0125).abs() < 1e-15);
    }

    /// LAMMPS peer (`reference/lammps/in.heat_chain.lmp`): 21 spheres d = 1 at spacing 0.95,
    /// contacts `heat radius 1` (G = 2 k a, a = √(δ R*)), m = π/6, c_p = 1, Δt = 0.01, T = 1 and 0
    /// held at the ends, the rest starting at 0, flux balance checked every 1000 steps with
    /// tolerance 1e-6. LAMMPS stopped after 145,000 steps at Q = 2 a / 20.
    #[test]
    fn explicit_chain_matches_lammps_step_count() {
        let a = contact_radius(0.5, 0.5, 0.05);
        let g = ContactLaw::Radius { k: 1.0 }.conductance(a);
        let (net, mut t, fixed) = chain(21, g);
        let capacity = vec![std::f64::consts::PI / 6.0; 21];
        let run = ExplicitRun {
            dt: 0.01,
            tolerance: 1e-6,
            check_every: 1000,
            max_steps: 2_000_000,
        };
        let r = run_chain(&net, &mut t, &capacity, &fixed, &run).unwrap();
        assert_eq!(r.steps, 145_000);
        assert!((r.heat_flow() / (g / 20.0) - 1.0).abs() < 1e-6, "{r:?}");
    }
}
