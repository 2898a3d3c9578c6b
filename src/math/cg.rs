//! Block-Jacobi preconditioned conjugate gradients (Hestenes & Stiefel 1952; Saad, *Iterative
//! Methods for Sparse Linear Systems*, 2nd ed., 2003, Alg. 9.1) on a sparse symmetric positive
//! definite matrix in compressed rows: a linear solve whose memory and cost grow linearly with
//! the matrix (times the iterations, ~√κ), where a sparse LU of a 3-D network fills in as
//! ~N^1.8. Shared numerics (imports nothing of the crate): the particle statics use it, the
//! line model may.
//!
//! Bits do not depend on the thread count: the product is parallel by rows (each row summed in
//! its own order), the inner products are summed in index order.

use rayon::prelude::*;

/// A square sparse matrix in compressed sparse rows, duplicates summed.
#[derive(Debug, Clone, PartialEq)]
pub struct Csr {
    row_start: Vec<usize>,
    col: Vec<usize>,
    value: Vec<f64>,
}

/// Why a conjugate-gradient solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CgError {
    #[error("a diagonal block of the preconditioner is not positive definite (block {0})")]
    IndefiniteBlock(usize),
    #[error("the matrix is not positive definite (pᵀAp = {0:.3e} ≤ 0)")]
    Indefinite(f64),
    #[error("conjugate gradients did not converge in {iterations} iterations (relative residual {residual:.3e})")]
    NotConverged { iterations: usize, residual: f64 },
}

impl Csr {
    /// The n × n matrix of the entries (row, column, value), duplicates summed.
    pub fn from_triplets(n: usize, entries: &[(usize, usize, f64)]) -> Csr {
        let mut sorted: Vec<(usize, usize, f64)> = entries.to_vec();
        sorted.sort_by_key(|a| (a.0, a.1));
        let mut row_start = vec![0usize; n + 1];
        let (mut col, mut value): (Vec<usize>, Vec<f64>) = (Vec::new(), Vec::new());
        let mut last: Option<(usize, usize)> = None;
        for (r, c, v) in sorted {
            if last == Some((r, c)) {
                *value.last_mut().expect("an entry") += v;
            } else {
                col.push(c);
                value.push(v);
                row_start[r + 1] += 1;
                last = Some((r, c));
            }
        }
        for r in 0..n {
            row_start[r + 1] += row_start[r];
        }
        Csr {
            row_start,
            col,
            value,
        }
    }

    /// Rows (= columns).
    pub fn dim(&self) -> usize {
        self.row_start.len() - 1
    }

    /// A x.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        (0..self.dim())
            .into_par_iter()
            .with_min_len(256)
            .map(|r| {
                (self.row_start[r]..self.row_start[r + 1])
                    .map(|k| self.value[k] * x[self.col[k]])
                    .sum()
            })
            .collect()
    }

    /// The entry (r, c), 0 if not stored.
    fn get(&self, r: usize, c: usize) -> f64 {
        let cols = &self.col[self.row_start[r]..self.row_start[r + 1]];
        cols.binary_search(&c)
            .map_or(0.0, |k| self.value[self.row_start[r] + k])
    }
}

/// The block-Jacobi preconditioner M⁻¹ = diag(A_bb)⁻¹ over the diagonal blocks
/// `blocks[b]..blocks[b + 1]` of A (e.g. the 6 unknowns of one sphere), each inverted by its
/// Cholesky factor.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockJacobi {
    blocks: Vec<usize>,
    /// Row-major inverse of each block.
    inverse: Vec<Vec<f64>>,
}

impl BlockJacobi {
    /// The preconditioner of `a` on the block starts `blocks` (first 0, last a.dim()).
    pub fn new(a: &Csr, blocks: &[usize]) -> Result<BlockJacobi, CgError> {
        let inverse = (0..blocks.len() - 1)
            .map(|b| {
                let (start, m) = (blocks[b], blocks[b + 1] - blocks[b]);
                let block: Vec<f64> = (0..m * m)
                    .map(|k| a.get(start + k / m, start + k % m))
                    .collect();
                invert_spd(&block, m).ok_or(CgError::IndefiniteBlock(b))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(BlockJacobi {
            blocks: blocks.to_vec(),
            inverse,
        })
    }

    /// M⁻¹ r.
    pub fn apply(&self, r: &[f64]) -> Vec<f64> {
        let mut z = vec![0.0; r.len()];
        for (b, inv) in self.inverse.iter().enumerate() {
            let (start, end) = (self.blocks[b], self.blocks[b + 1]);
            let m = end - start;
            for i in 0..m {
                z[start + i] = (0..m).map(|j| inv[i * m + j] * r[start + j]).sum();
            }
        }
        z
    }
}

/// The inverse of the symmetric positive definite m × m matrix `a` (row major) by its
/// Cholesky factor L (A = L Lᵀ, A⁻¹ = L⁻ᵀ L⁻¹); `None` if a pivot is not positive.
fn invert_spd(a: &[f64], m: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * m + k] * l[j * m + k]).sum();
            if i == j {
                let pivot = a[i * m + i] - s;
                if pivot.is_nan() || pivot <= 0.0 {
                    return None;
                }
                l[i * m + i] = pivot.sqrt();
            } else {
                l[i * m + j] = (0.5 * (a[i * m + j] + a[j * m + i]) - s) / l[j * m + j];
            }
        }
    }
    // Columns of L⁻¹ by forward substitution, then A⁻¹ = L⁻ᵀ L⁻¹.
    let mut li = vec![0.0; m * m];
    for c in 0..m {
        for i in c..m {
            let s: f64 = (c..i).map(|k| l[i * m + k] * li[k * m + c]).sum();
            li[i * m + c] = ((if i == c { 1.0 } else { 0.0 }) - s) / l[i * m + i];
        }
    }
    let mut inv = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            inv[i * m + j] = (i.max(j)..m).map(|k| li[k * m + i] * li[k * m + j]).sum();
        }
    }
    Some(inv)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves A x = b from x = 0 by conjugate gradients preconditioned with `m` until
/// ‖b − A x‖ ≤ `tolerance` ‖b‖; returns x and the iterations. Refuses a direction of
/// non-positive curvature (A not positive definite) and gives up after `max_iterations`.
pub fn conjugate_gradient(
    a: &Csr,
    m: &BlockJacobi,
    b: &[f64],
    tolerance: f64,
    max_iterations: usize,
) -> Result<(Vec<f64>, usize), CgError> {
    let n = b.len();
    let mut x = vec![0.0; n];
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        return Ok((x, 0));
    }
    let mut r = b.to_vec();
    let mut z = m.apply(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for iteration in 1..=max_iterations {
        let ap = a.multiply(&p);
        let curvature = dot(&p, &ap);
        if curvature.is_nan() || curvature <= 0.0 {
            return Err(CgError::Indefinite(curvature));
        }
        let alpha = rz / curvature;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        if dot(&r, &r).sqrt() <= tolerance * b_norm {
            return Ok((x, iteration));
        }
        z = m.apply(&r);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    Err(CgError::NotConverged {
        iterations: max_iterations,
        residual: dot(&r, &r).sqrt() / b_norm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-D Laplacian with a spring to ground at each end (SPD, tridiagonal 2, −1), whose
    /// solution of A x = (1, …, 1) is the parabola x_i = (i + 1)(n − i)/2.
    #[test]
    fn solves_the_grounded_spring_chain() {
        let n = 50;
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i, 2.0));
            if i + 1 < n {
                entries.push((i, i + 1, -1.0));
                entries.push((i + 1, i, -0.5));
                entries.push((i + 1, i, -0.5));
            }
        }
        let a = Csr::from_triplets(n, &entries);
        let blocks: Vec<usize> = (0..=n / 2).map(|b| 2 * b).collect();
        let m = BlockJacobi::new(&a, &blocks).unwrap();
        let (x, iterations) = conjugate_gradient(&a, &m, &vec![1.0; n], 1e-12, 1000).unwrap();
        assert!(iterations <= n, "{iterations}");
        for (i, xi) in x.iter().enumerate() {
            let exact = ((i + 1) * (n - i)) as f64 / 2.0;
            assert!((xi - exact).abs() < 1e-9 * exact, "{i}: {xi} vs {exact}");
        }
        // An indefinite matrix is refused, not solved.
        let b = Csr::from_triplets(2, &[(0, 0, 1.0), (1, 1, -1.0)]);
        assert_eq!(
            BlockJacobi::new(&b, &[0, 1, 2]).unwrap_err(),
            CgError::IndefiniteBlock(1)
        );
    }
}
