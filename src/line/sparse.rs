//! The sparse tangent and its factorization (faer 0.24): a fixed CSC pattern built once from the
//! element DOF lists, values refilled every Newton iteration, the symbolic analysis reused for as
//! long as the pattern lives; sparse Cholesky (LLᵀ) first, sparse LU when the tangent is not
//! positive definite (compression, buckling, non-symmetric friction terms).

use faer::prelude::*;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::Side;
use std::time::Instant;

/// Which factorization solved the last system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factorization {
    Cholesky,
    Lu,
}

/// Seconds spent in each phase, summed over calls.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    pub assembly: f64,
    pub symbolic: f64,
    pub factorization: f64,
    pub solve: f64,
}

/// A square sparse matrix with a fixed pattern and cached symbolic factorizations.
pub struct SparseTangent {
    pattern: SymbolicSparseColMat<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    pub values: Vec<f64>,
    /// Whether the matrix is symmetric (Cholesky is tried first); false goes straight to LU.
    pub symmetric: bool,
    llt: Option<SymbolicLlt<usize>>,
    lu: Option<SymbolicLu<usize>>,
    pub times: PhaseTimes,
}

impl SparseTangent {
    /// Pattern of an n×n matrix holding every (row, col) given (duplicates merged).
    pub fn new(n: usize, entries: Vec<(usize, usize)>) -> SparseTangent {
        // rows of each column (every diagonal entry too, so no pivot is structurally missing)
        let mut columns: Vec<Vec<u32>> = (0..n).map(|c| vec![c as u32]).collect();
        for (r, c) in entries {
            columns[c].push(r as u32);
        }
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::new();
        for (c, rows) in columns.iter_mut().enumerate() {
            rows.sort_unstable();
            rows.dedup();
            row_idx.extend(rows.iter().map(|&r| r as usize));
            col_ptr[c + 1] = row_idx.len();
        }
        let pattern =
            SymbolicSparseColMat::new_checked(n, n, col_ptr.clone(), None, row_idx.clone());
        let nnz = row_idx.len();
        SparseTangent {
            pattern,
            col_ptr,
            row_idx,
            values: vec![0.0; nnz],
            symmetric: true,
            llt: None,
            lu: None,
            times: PhaseTimes::default(),
        }
    }

    pub fn dim(&self) -> usize {
        self.col_ptr.len() - 1
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Index into `values` of entry (row, col); `None` if not in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        self.row_idx[range.clone()]
            .binary_search(&row)
            .ok()
            .map(|k| range.start + k)
    }

    /// First value index of column `col` (columns are stored contiguously).
    pub fn column_start(&self, col: usize) -> usize {
        self.col_ptr[col]
    }

    fn matrix(&self) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(self.pattern.as_ref(), &self.values)
    }

    /// y = K x.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.dim()];
        for c in 0..self.dim() {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                y[self.row_idx[k]] += self.values[k] * x[c];
            }
        }
        y
    }

    /// Solves K x = b: Cholesky, or LU when Cholesky finds the matrix not positive definite or
    /// the matrix is marked non-symmetric.
    /// Errors when both fail (singular tangent) or the solution is not finite.
    pub fn solve(&mut self, b: &[f64]) -> Result<(Vec<f64>, Factorization), String> {
        let mut rhs = Col::<f64>::from_fn(b.len(), |i| b[i]);
        let llt = if self.symmetric {
            let t0 = Instant::now();
            if self.llt.is_none() {
                self.llt = Some(
                    SymbolicLlt::try_new(self.pattern.as_ref(), Side::Lower)
                        .map_err(|e| format!("symbolic Cholesky: {e:?}"))?,
                );
                self.times.symbolic += t0.elapsed().as_secs_f64();
            }
            let t1 = Instant::now();
            let llt =
                Llt::try_new_with_symbolic(self.llt.clone().unwrap(), self.matrix(), Side::Lower)
                    .ok();
            self.times.factorization += t1.elapsed().as_secs_f64();
            llt
        } else {
            None
        };
        let kind = match llt {
            Some(llt) => {
                let t2 = Instant::now();
                llt.solve_in_place(rhs.as_mut());
                self.times.solve += t2.elapsed().as_secs_f64();
                Factorization::Cholesky
            }
            None => {
                let t2 = Instant::now();
                if self.lu.is_none() {
                    self.lu = Some(
                        SymbolicLu::try_new(self.pattern.as_ref())
                            .map_err(|e| format!("symbolic LU: {e:?}"))?,
                    );
                    self.times.symbolic += t2.elapsed().as_secs_f64();
                }
                let t3 = Instant::now();
                let lu = Lu::try_new_with_symbolic(self.lu.clone().unwrap(), self.matrix())
                    .map_err(|e| format!("the tangent is singular (LU failed: {e:?}); check that every rigid-body motion is constrained"))?;
                self.times.factorization += t3.elapsed().as_secs_f64();
                let t4 = Instant::now();
                lu.solve_in_place(rhs.as_mut());
                self.times.solve += t4.elapsed().as_secs_f64();
                Factorization::Lu
            }
        };
        let x: Vec<f64> = (0..b.len()).map(|i| rhs[i]).collect();
        if x.iter().any(|v| !v.is_finite()) {
            return Err("the linear solve gave a non-finite correction (singular tangent)".into());
        }
        Ok((x, kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_indefinite_systems() {
        // 1-D Laplacian (SPD) and the same with a negative diagonal entry (indefinite → LU)
        let n = 5;
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i));
            if i + 1 < n {
                entries.push((i, i + 1));
                entries.push((i + 1, i));
            }
        }
        let mut k = SparseTangent::new(n, entries);
        for i in 0..n {
            let d = k.position(i, i).unwrap();
            k.values[d] = 2.0;
            if i + 1 < n {
                let a = k.position(i, i + 1).unwrap();
                let b = k.position(i + 1, i).unwrap();
                k.values[a] = -1.0;
                k.values[b] = -1.0;
            }
        }
        let b = vec![1.0; n];
        let (x, kind) = k.solve(&b).unwrap();
        assert_eq!(kind, Factorization::Cholesky);
        let r = k.multiply(&x);
        assert!(r.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-12));
        let d = k.position(2, 2).unwrap();
        k.values[d] = -3.0;
        let (x, kind) = k.solve(&b).unwrap();
        assert_eq!(kind, Factorization::Lu);
        let r = k.multiply(&x);
        assert!(r.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-12));
    }
}
