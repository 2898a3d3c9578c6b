//! The beam's internal forces and consistent tangent against central finite differences, for
//! random curved, twisted and clamped configurations.

use fibermech::line::assembly::{BeamAssembler, Constraints};
use fibermech::line::model::{BeamModel, BeamState};
use fibermech::material::{CircularSection, Material};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_fiber(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 3]> {
    let mut p = [0.0; 3];
    let mut pts = vec![p];
    for _ in 0..n {
        let step = [
            1.0 + rng.gen_range(-0.3..0.3),
            rng.gen_range(-0.5..0.5),
            rng.gen_range(-0.5..0.5),
        ];
        p = [p[0] + step[0], p[1] + step[1], p[2] + step[2]];
        pts.push(p);
    }
    pts
}

fn check(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let material = Material::elastic("test", 200.0, 70.0, 1.0);
    let section = CircularSection { radius: 0.1 };
    let fibers = vec![
        (random_fiber(&mut rng, 6), material.clone(), section, 0.7),
        (random_fiber(&mut rng, 3), material.clone(), section, -0.2),
    ];
    let (mut model, mut state): (BeamModel, BeamState) = BeamModel::new(&fibers);
    model.clamp(&state, 0, true);
    model.clamp(&state, 1, false);
    // deform: random displacements, twists and clamp rotations, then a reference update elsewhere
    for q in state.q.iter_mut() {
        *q += rng.gen_range(-0.15..0.15);
    }
    let assembler_all = |m: &BeamModel, _s: &BeamState| {
        let (a, t) = BeamAssembler::new(m, Constraints::new(m.dofs, &[]), &[]);
        (a, t)
    };
    let (assembler, mut tangent) = assembler_all(&model, &state);
    let eval = assembler.evaluate(&model, &state, Some(&mut tangent));
    let n = model.dofs;
    let h = 1e-6;
    let mut max_grad_err: f64 = 0.0;
    let mut max_hess_err: f64 = 0.0;
    let scale_g = eval.gradient.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale_h = tangent.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for d in 0..n {
        let mut sp = state.clone();
        let mut sm = state.clone();
        sp.q[d] += h;
        sm.q[d] -= h;
        let ep = assembler.evaluate(&model, &sp, None);
        let em = assembler.evaluate(&model, &sm, None);
        let fd_grad = (ep.energy - em.energy) / (2.0 * h);
        max_grad_err = max_grad_err.max((fd_grad - eval.gradient[d]).abs() / scale_g);
        for r in 0..n {
            let fd = (ep.gradient[r] - em.gradient[r]) / (2.0 * h);
            let k = tangent.position(r, d).map_or(0.0, |p| tangent.values[p]);
            max_hess_err = max_hess_err.max((fd - k).abs() / scale_h);
        }
    }
    assert!(
        max_grad_err < 1e-7,
        "seed {seed}: gradient error {max_grad_err:e}"
    );
    assert!(
        max_hess_err < 1e-7,
        "seed {seed}: tangent error {max_hess_err:e}"
    );
}

#[test]
fn beam_forces_and_tangent_match_finite_differences() {
    for seed in 0..5 {
        check(seed);
    }
}
