//! Steady-state solve: Newton's method on the free degrees of freedom of a bonded system, with
//! the tangent K = −∂F/∂u assembled bond by bond from central differences of the bond law
//! (translations x ± h d, rotations q ← exp(±h d) q, h = 1e-6 l₀ and 1e-6 rad), factorised by
//! sparse LU (faer; the bpm/rotational law is not exactly conservative, so K is not symmetric).
//! A step is halved when it raises ‖R‖ more than a thousandfold. The stopping rule is
//! the one of the FIRE relaxation (`relax`), to which it falls back when Newton fails, e.g.
//! on a singular tangent (a mechanism) or with contacts, whose tangent is not assembled.

use super::bond::BondEnd;
use super::relax::{RelaxError, RelaxOptions, RelaxReport};
use super::state::Constraint;
use super::system::{BondLaw, ParticleSystem, MIN_CHUNK};
use crate::math::vector::*;
use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};
use rayon::prelude::*;

/// One free degree of freedom: a particle, translation or rotation, and its lab direction.
#[derive(Debug, Clone, Copy)]
struct Dof {
    particle: usize,
    rotation: bool,
    dir: Vec3,
}

/// Orthonormal directions spanning the complement of `fixed`.
fn free_directions(fixed: &[Vec3]) -> Vec<Vec3> {
    let mut basis: Vec<Vec3> = fixed.to_vec();
    let mut free = Vec::new();
    for axis in Constraint::AXES {
        let mut d = axis;
        for b in &basis {
            d = sub(d, scale(*b, dot(d, *b)));
        }
        if norm(d) > 1e-8 {
            let d = scale(d, 1.0 / norm(d));
            basis.push(d);
            free.push(d);
        }
    }
    free
}

fn perturbed(end: &BondEnd, dof: &Dof, h: f64) -> BondEnd {
    let mut e = *end;
    if dof.rotation {
        e.q = qnormalize(qmul(from_rotation_vector(scale(dof.dir, h)), e.q));
    } else {
        e.x = add(e.x, scale(dof.dir, h));
    }
    e
}

/// Free unknowns above which [`ParticleSystem::solve_static`] solves Newton's linear systems by
/// conjugate gradients instead of sparse LU: 30,000 (5,000 spheres of 6 unknowns), where the
/// LU of a 3-D network (fill ~N^1.8: 1.6 s at 2,000 spheres, ~100 s and several GB
/// extrapolated at 20,000) costs more than the iterations.
pub const ITERATIVE_UNKNOWNS: usize = 30_000;

/// Relative residual of the conjugate-gradient solve of one Newton correction.
pub const CG_TOLERANCE: f64 = 1e-10;

/// How Newton solves its linear systems K Δ = R.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolver {
    /// Sparse LU of the tangent (faer).
    SparseLu,
    /// Conjugate gradients on the symmetric part ½(K + Kᵀ) of the (finite-difference) tangent,
    /// block-Jacobi preconditioned per sphere ([`crate::math::cg`]), to [`CG_TOLERANCE`]; the
    /// tangent of a stable equilibrium of bonds is symmetric positive definite up to the
    /// difference noise, which Newton's next iteration corrects.
    ConjugateGradient,
    /// Conjugate gradients above [`ITERATIVE_UNKNOWNS`] free unknowns, else sparse LU.
    Automatic,
}

impl ParticleSystem {
    /// Static equilibrium by Newton (falling back to FIRE), the linear solver chosen by the
    /// size ([`LinearSolver::Automatic`]); velocities are zero on return.
    pub fn solve_static(&mut self, opts: &RelaxOptions) -> Result<RelaxReport, RelaxError> {
        self.solve_static_with(opts, LinearSolver::Automatic)
    }

    /// [`ParticleSystem::solve_static`] with the given linear solver.
    pub fn solve_static_with(
        &mut self,
        opts: &RelaxOptions,
        linear: LinearSolver,
    ) -> Result<RelaxReport, RelaxError> {
        if self.contacts.is_none() {
            let saved = (
                self.particles.position.clone(),
                self.particles.orientation.clone(),
            );
            match self.newton(opts, linear) {
                Ok(report) => return Ok(report),
                Err(_) => {
                    self.particles.position = saved.0;
                    self.particles.orientation = saved.1;
                }
            }
        }
        self.relax(opts)
    }

    fn free_dofs(&self) -> (Vec<Dof>, Vec<usize>) {
        let n = self.particles.len();
        let mut dofs = Vec::new();
        let mut start = Vec::with_capacity(n + 1);
        let all = Constraint::AXES.to_vec();
        for i in 0..n {
            start.push(dofs.len());
            let (ft, fr) = match self.constraint_of(i) {
                Some(c) => (c.fixed_translation.clone(), c.fixed_rotation.clone()),
                None => (Vec::new(), Vec::new()),
            };
            // Spring bonds carry no torque: rotations are not unknowns.
            let fr = if self.bond_law == BondLaw::Spring {
                all.clone()
            } else {
                fr
            };
            for (rotation, fixed) in [(false, ft), (true, fr)] {
                for dir in free_directions(&fixed) {
                    dofs.push(Dof {
                        particle: i,
                        rotation,
                        dir,
                    });
                }
            }
        }
        start.push(dofs.len());
        (dofs, start)
    }

    /// Generalised residual force of each free dof (N or N·m), at the current forces.
    fn generalised_forces(&self, dofs: &[Dof]) -> Vec<f64> {
        let p = &self.particles;
        dofs.iter()
            .map(|d| {
                let f = if d.rotation {
                    p.torque[d.particle]
                } else {
                    p.force[d.particle]
                };
                dot(f, d.dir)
            })
            .collect()
    }

    /// The tangent K = −∂F/∂u on the free dofs, by central differences bond by bond.
    fn tangent(&self, dofs: &[Dof], start: &[usize]) -> Vec<Triplet<usize, usize, f64>> {
        let mean_length = self.bonds.rest_length.iter().sum::<f64>() / self.bonds.len() as f64;
        let (h_x, h_r) = (1e-6 * mean_length, 1e-6);
        let per_bond: Vec<Vec<Triplet<usize, usize, f64>>> = (0..self.bonds.len())
            .into_par_iter()
            .with_min_len(MIN_CHUNK / 8)
            .map(|k| {
                let mut out = Vec::new();
                if self.bonds.broken[k] {
                    return out;
                }
                let pair = self.bonds.pair[k];
                let (a, b) = self.bond_ends(k);
                let ends = [a, b];
                for (side_c, &pc) in pair.iter().enumerate() {
                    for col in start[pc]..start[pc + 1] {
                        let dof = &dofs[col];
                        let h = if dof.rotation { h_r } else { h_x };
                        let eval = |s: f64| {
                            let mut e = ends;
                            e[side_c] = perturbed(&ends[side_c], dof, s * h);
                            self.bond_loads_at(k, &e[0], &e[1], false).0
                        };
                        let (plus, minus) = (eval(1.0), eval(-1.0));
                        for (side_r, &pr) in pair.iter().enumerate() {
                            let (fp, tp, fm, tm) = if side_r == 0 {
                                (plus.force_a, plus.torque_a, minus.force_a, minus.torque_a)
                            } else {
                                (plus.force_b, plus.torque_b, minus.force_b, minus.torque_b)
                            };
                            for row in start[pr]..start[pr + 1] {
                                let r = &dofs[row];
                                let (p, m) = if r.rotation { (tp, tm) } else { (fp, fm) };
                                let value = -dot(sub(p, m), r.dir) / (2.0 * h);
                                if value != 0.0 {
                                    out.push(Triplet::new(row, col, value));
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        per_bond.into_iter().flatten().collect()
    }

    fn apply_increment(&mut self, dofs: &[Dof], delta: &[f64], step: f64) {
        let n = self.particles.len();
        let mut rotation = vec![[0.0; 3]; n];
        for (d, &x) in dofs.iter().zip(delta) {
            if d.rotation {
                add_to(&mut rotation[d.particle], scale(d.dir, step * x));
            } else {
                add_to(
                    &mut self.particles.position[d.particle],
                    scale(d.dir, step * x),
                );
            }
        }
        for (q, phi) in self.particles.orientation.iter_mut().zip(&rotation) {
            if *phi != [0.0; 3] {
                *q = qnormalize(qmul(from_rotation_vector(*phi), *q));
            }
        }
    }

    fn newton(
        &mut self,
        opts: &RelaxOptions,
        linear: LinearSolver,
    ) -> Result<RelaxReport, RelaxError> {
        const MAX_ITERATIONS: usize = 60;
        let (dofs, start) = self.free_dofs();
        let iterative = match linear {
            LinearSolver::SparseLu => false,
            LinearSolver::ConjugateGradient => true,
            LinearSolver::Automatic => dofs.len() > ITERATIVE_UNKNOWNS,
        };
        let tolerance = opts.tolerance.max(self.round_off_floor(opts));
        self.compute_forces(false);
        let mut residual = self.residual(opts);
        let mut iterations = 0;
        let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>().sqrt();
        while residual > tolerance {
            if iterations >= MAX_ITERATIONS || !residual.is_finite() {
                return Err(RelaxError::NewtonNotConverged { residual });
            }
            let r = self.generalised_forces(&dofs);
            let triplets = self.tangent(&dofs, &start);
            let delta = if iterative {
                conjugate_gradient_correction(dofs.len(), &start, &triplets, &r)?
            } else {
                let k = SparseColMat::<usize, f64>::try_new_from_triplets(
                    dofs.len(),
                    dofs.len(),
                    &triplets,
                )
                .map_err(|e| RelaxError::TangentAssembly(format!("{e:?}")))?;
                let lu = k
                    .sp_lu()
                    .map_err(|e| RelaxError::SingularTangent(format!("{e:?}")))?;
                let rhs = Col::<f64>::from_fn(dofs.len(), |i| r[i]);
                let delta_col = lu.solve(&rhs);
                (0..dofs.len()).map(|i| delta_col[i]).collect()
            };
            if delta.iter().any(|x| !x.is_finite()) {
                return Err(RelaxError::NonFiniteCorrection);
            }
            // Safeguard: after a large-rotation step the stiff axial terms make ‖R‖ jump before
            // the next iterations bring it down, so a step is accepted unless it raises ‖R‖
            // more than a thousandfold (or is not finite); otherwise it is halved.
            let (x_old, q_old) = (
                self.particles.position.clone(),
                self.particles.orientation.clone(),
            );
            let r_old = norm2(&r);
            let mut step = 1.0;
            loop {
                self.apply_increment(&dofs, &delta, step);
                self.compute_forces(false);
                let r_new = norm2(&self.generalised_forces(&dofs));
                if r_new <= r_old || (r_new.is_finite() && r_new < 1e3 * r_old) || step < 1e-3 {
                    break;
                }
                step *= 0.5;
                self.particles.position.clone_from(&x_old);
                self.particles.orientation.clone_from(&q_old);
            }
            residual = self.residual(opts);
            iterations += 1;
        }
        let p = &mut self.particles;
        p.velocity.iter_mut().for_each(|x| *x = [0.0; 3]);
        p.angular_velocity.iter_mut().for_each(|x| *x = [0.0; 3]);
        Ok(RelaxReport {
            steps: iterations,
            residual,
        })
    }
}

/// Newton's correction K Δ = R by [`LinearSolver::ConjugateGradient`]: the tangent `triplets`
/// (row, column, value) of `n` unknowns symmetrised, the blocks of the preconditioner the
/// unknowns of one sphere (`start[i]..start[i + 1]`, spheres without free unknowns skipped).
fn conjugate_gradient_correction(
    n: usize,
    start: &[usize],
    triplets: &[Triplet<usize, usize, f64>],
    r: &[f64],
) -> Result<Vec<f64>, RelaxError> {
    use crate::math::cg::{conjugate_gradient, BlockJacobi, Csr};
    let mut entries = Vec::with_capacity(2 * triplets.len());
    for t in triplets {
        entries.push((t.row, t.col, 0.5 * t.val));
        entries.push((t.col, t.row, 0.5 * t.val));
    }
    let k = Csr::from_triplets(n, &entries);
    let mut blocks: Vec<usize> = start.iter().copied().filter(|&s| s < n).collect();
    blocks.dedup();
    blocks.push(n);
    let singular = |e: crate::math::cg::CgError| RelaxError::SingularTangent(e.to_string());
    let m = BlockJacobi::new(&k, &blocks).map_err(singular)?;
    let (delta, _) =
        conjugate_gradient(&k, &m, r, CG_TOLERANCE, 10 * n.max(100)).map_err(singular)?;
    Ok(delta)
}
