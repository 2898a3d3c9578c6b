//! The implicit dynamic step (Newmark, lumped mass): a cantilever released from a static tip
//! deflection vibrates at its first bending frequency ω₁ = 1.8751² √(E I / (ρ A L⁴)), and without
//! damping the average-acceleration scheme conserves energy.

mod common;

use fibermech::line::solver::{Dynamics, Loading, NewtonSettings, Solver};
use fibermech::material::{CircularSection, Material};

fn released_cantilever(mass_damping: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let (l, r, n) = (1e-3, 5e-6, 20);
    let material = Material::elastic("test", 3.8e9, 1.4e9, 1270.0);
    let section = CircularSection { radius: r };
    let (mut model, state) = common::straight_fiber(&material, section, n, l);
    model.clamp(&state, 0, true);
    let tip_y = model.node_dof[n] + 1;
    let ei = material.youngs_modulus * section.second_moment();
    let loading = Loading {
        fixed: vec![0, 1, 2],
        prescribed: vec![],
        forces: vec![(tip_y, 1e-3 * 3.0 * ei / l.powi(3) * l)],
        springs: vec![],
        ..Loading::default()
    };
    let settings = NewtonSettings {
        force_tolerance: 1e-10,
        energy_tolerance: 1e-20,
        max_iterations: 30,
        max_step_cuts: 4,
    };
    let mut solver = Solver::new(model, state, loading, settings);
    solver.solve_to(1.0).unwrap();
    let omega = 1.8751f64.powi(2) * (ei / (material.density * section.area() * l.powi(4))).sqrt();
    let period = 2.0 * std::f64::consts::PI / omega;
    let dt = period / 400.0;
    let dynamics = Dynamics {
        dt,
        beta: 0.25,
        gamma: 0.5,
        mass_damping,
        axial_damping: 0.0,
    };
    let (mut tip, mut energy) = (Vec::new(), Vec::new());
    for _ in 0..1200 {
        let report = solver.dynamic_step(0.0, &dynamics).unwrap();
        tip.push(solver.state.q[tip_y]);
        energy.push(report.energy + solver.kinetic_energy());
    }
    (tip, energy, period / dt)
}

#[test]
fn released_cantilever_vibrates_at_its_first_frequency() {
    let (tip, energy, steps_per_period) = released_cantilever(0.0);
    // upward zero crossings → period
    let crossings: Vec<f64> = (1..tip.len())
        .filter(|&k| tip[k - 1] < 0.0 && tip[k] >= 0.0)
        .map(|k| (k - 1) as f64 + tip[k - 1] / (tip[k - 1] - tip[k]))
        .collect();
    assert!(crossings.len() >= 2);
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    assert!(
        (measured / steps_per_period - 1.0).abs() < 0.02,
        "period {measured} steps vs {steps_per_period}"
    );
    let (e0, emin, emax) = (
        energy[0],
        energy.iter().cloned().fold(f64::MAX, f64::min),
        energy.iter().cloned().fold(0.0, f64::max),
    );
    assert!((emax - emin) / e0 < 0.01, "energy drifts: {emin} .. {emax}");
}

#[test]
fn mass_damping_dissipates() {
    let (_, energy, _) = released_cantilever(2000.0);
    assert!(
        energy.last().unwrap() < &(0.5 * energy[0]),
        "{} vs {}",
        energy.last().unwrap(),
        energy[0]
    );
    assert!(energy.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)));
}
