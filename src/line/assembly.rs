//! Global assembly of the beam energy, its gradient (internal forces) and its tangent over the
//! free DOFs. Fibers are assembled in parallel (rayon): each fiber's elements touch only that
//! fiber's DOF block, so each fiber writes a disjoint slice of the gradient and of the CSC values,
//! in a fixed element order, and the result does not depend on the number of threads.

use super::model::{BeamModel, BeamState};
use super::sparse::SparseTangent;
use rayon::prelude::*;

/// Which DOFs are free, and their index in the reduced system.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    /// Free index of each DOF, `u32::MAX` where the DOF is constrained.
    pub free_index: Vec<u32>,
    pub free_count: usize,
}

impl Constraints {
    pub fn new(dofs: usize, constrained: &[usize]) -> Constraints {
        let mut is_constrained = vec![false; dofs];
        for &d in constrained {
            is_constrained[d] = true;
        }
        let mut free_index = vec![u32::MAX; dofs];
        let mut k = 0u32;
        for d in 0..dofs {
            if !is_constrained[d] {
                free_index[d] = k;
                k += 1;
            }
        }
        Constraints {
            free_index,
            free_count: k as usize,
        }
    }

    pub fn free(&self, dof: usize) -> Option<usize> {
        let k = self.free_index[dof];
        (k != u32::MAX).then_some(k as usize)
    }
}

/// Energy and internal-force vector (gradient over all DOFs, constrained ones included: there it
/// is the reaction).
pub struct Evaluation {
    pub energy: f64,
    pub gradient: Vec<f64>,
}

/// Scatter-map entry of an element Hessian entry on a constrained row or column.
const CONSTRAINED: u32 = u32::MAX;

/// The tangent pattern of a model with its constraints, and the per-fiber scatter maps.
pub struct BeamAssembler {
    pub constraints: Constraints,
    /// For each fiber, the CSC value index of every element entry (row-major per element, in
    /// element order; [`CONSTRAINED`] where the row or column DOF is constrained).
    scatter: Vec<Vec<u32>>,
    /// For each fiber, its range in the CSC values.
    value_ranges: Vec<std::ops::Range<usize>>,
}

impl BeamAssembler {
    /// Builds the tangent pattern (free DOFs only) and the scatter maps.
    /// `extra`: further (row, col) entries in full DOF indices (contact pairs) for the pattern.
    pub fn new(
        model: &BeamModel,
        constraints: Constraints,
        extra: &[(usize, usize)],
    ) -> (BeamAssembler, SparseTangent) {
        // At most 6² entries per stretch element and 11² per joint element.
        let element_entries = |f: usize| {
            let block = &model.fibers[f];
            block.segments.len() * 36 + block.joints.len() * 121
        };
        let mut entries: Vec<(usize, usize)> = Vec::with_capacity(
            extra.len() + (0..model.fibers.len()).map(element_entries).sum::<usize>(),
        );
        entries.extend(
            extra
                .iter()
                .filter_map(|&(a, b)| Some((constraints.free(a)?, constraints.free(b)?))),
        );
        // Per fiber, the index in `entries` of every element entry (CONSTRAINED where a DOF is
        // constrained), turned into value indices once the pattern is built.
        let mut scatter: Vec<Vec<u32>> = (0..model.fibers.len())
            .map(|f| {
                let mut map = Vec::with_capacity(element_entries(f));
                model.for_each_element_dofs(f, |dofs| {
                    for &di in dofs {
                        for &dj in dofs {
                            map.push(match (constraints.free(di), constraints.free(dj)) {
                                (Some(i), Some(j)) => {
                                    entries.push((i, j));
                                    (entries.len() - 1) as u32
                                }
                                _ => CONSTRAINED,
                            });
                        }
                    }
                });
                map
            })
            .collect();
        let (tangent, positions) = SparseTangent::with_positions(constraints.free_count, entries);
        for entry in scatter.iter_mut().flatten() {
            if *entry != CONSTRAINED {
                *entry = positions[*entry as usize];
            }
        }
        let value_ranges = model
            .fibers
            .iter()
            .map(|block| {
                let mut free_cols = block.dofs.clone().filter_map(|d| constraints.free(d));
                match (free_cols.next(), free_cols.last()) {
                    (Some(a), Some(b)) => tangent.column_start(a)..tangent.column_start(b + 1),
                    (Some(a), None) => tangent.column_start(a)..tangent.column_start(a + 1),
                    _ => 0..0,
                }
            })
            .collect();
        (
            BeamAssembler {
                constraints,
                scatter,
                value_ranges,
            },
            tangent,
        )
    }

    /// Energy and gradient; with `tangent`, also refills the tangent values.
    pub fn evaluate(
        &self,
        model: &BeamModel,
        state: &BeamState,
        tangent: Option<&mut SparseTangent>,
    ) -> Evaluation {
        let mut gradient = vec![0.0; model.dofs];
        let grad_slices = split_by(&mut gradient, model.fibers.iter().map(|b| b.dofs.clone()));
        let energy: f64 = match tangent {
            Some(tangent) => {
                tangent.values.iter_mut().for_each(|v| *v = 0.0);
                let value_slices = split_by(&mut tangent.values, self.value_ranges.iter().cloned());
                let energies: Vec<f64> = grad_slices
                    .into_par_iter()
                    .zip(value_slices)
                    .enumerate()
                    .map(|(f, (grad, values))| {
                        let (dof0, val0) = (model.fibers[f].dofs.start, self.value_ranges[f].start);
                        let map = &self.scatter[f];
                        let mut k = 0;
                        let mut energy = 0.0;
                        model.for_each_element(state, f, true, |el| {
                            energy += el.energy;
                            let n = el.len;
                            for (a, row) in el.hess[..n].iter().enumerate() {
                                grad[el.dofs[a] - dof0] += el.grad[a];
                                for (&position, &h) in map[k..k + n].iter().zip(&row[..n]) {
                                    if position != CONSTRAINED {
                                        values[position as usize - val0] += h;
                                    }
                                }
                                k += n;
                            }
                        });
                        energy
                    })
                    .collect();
                energies.iter().sum()
            }
            None => {
                let energies: Vec<f64> = grad_slices
                    .into_par_iter()
                    .enumerate()
                    .map(|(f, grad)| {
                        let dof0 = model.fibers[f].dofs.start;
                        let mut energy = 0.0;
                        model.for_each_element(state, f, false, |el| {
                            energy += el.energy;
                            for a in 0..el.len {
                                grad[el.dofs[a] - dof0] += el.grad[a];
                            }
                        });
                        energy
                    })
                    .collect();
                energies.iter().sum()
            }
        };
        Evaluation { energy, gradient }
    }
}

/// Splits `data` into disjoint mutable slices at the given increasing, non-overlapping ranges.
fn split_by<T>(
    data: &mut [T],
    ranges: impl Iterator<Item = std::ops::Range<usize>>,
) -> Vec<&mut [T]> {
    let mut out = Vec::new();
    let mut rest = data;
    let mut offset = 0;
    for r in ranges {
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(r.start - offset);
        let (mid, tail) = tail.split_at_mut(r.end - r.start);
        out.push(mid);
        rest = tail;
        offset = r.end;
    }
    out
}
