//! Fixtures shared by the integration tests (each test crate uses some of them).
#![allow(dead_code)]

use fibermech::line::model::{BeamModel, BeamState};
use fibermech::line::solver::{Loading, NewtonSettings, Solver};
use fibermech::material::{CircularSection, Material};

/// A straight untwisted fiber of `n` equal segments along x from the origin to x = `length`.
pub fn straight_fiber(
    material: &Material,
    section: CircularSection,
    n: usize,
    length: f64,
) -> (BeamModel, BeamState) {
    let points: Vec<[f64; 3]> = (0..=n)
        .map(|k| [length * k as f64 / n as f64, 0.0, 0.0])
        .collect();
    BeamModel::new(&[(points, material.clone(), section, 0.0)])
}

/// A straight bar of `n` equal segments along x from the origin, held at x = 0 (position and the
/// first twist) and pulled at x = `length` by `elongation` (m) along x, the far end's y, z held;
/// Newton tolerances tight enough for energy balances.
pub fn bar_in_tension(
    material: &Material,
    section: CircularSection,
    n: usize,
    length: f64,
    elongation: f64,
) -> Solver {
    let (model, state) = straight_fiber(material, section, n, length);
    let last = model.node_dof[n];
    let loading = Loading {
        fixed: vec![0, 1, 2, 3, last + 1, last + 2],
        prescribed: vec![(last, elongation)],
        ..Loading::default()
    };
    let settings = NewtonSettings {
        force_tolerance: 1e-9,
        energy_tolerance: 1e-16,
        max_iterations: 30,
        max_step_cuts: 12,
    };
    Solver::new(model, state, loading, settings)
}
