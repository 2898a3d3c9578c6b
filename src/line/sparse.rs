//! The sparse tangent and its factorization (faer 0.24): a fixed CSC pattern built once from the
//! element DOF lists, values refilled every Newton iteration, the symbolic analysis reused for as
//! long as the pattern lives; sparse Cholesky (LLᵀ) first, sparse LU when the tangent is not
//! positive definite (compression, buckling). A non-symmetric tangent (friction) is solved by
//! BiCGSTAB right-preconditioned with the Cholesky factor of a symmetric companion matrix on the
//! same pattern (the tangent without the non-symmetric friction terms), falling back to sparse LU
//! when the companion is not positive definite or BiCGSTAB does not converge.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::{ShapeCore, SolveCore};
use faer::matrix_free::bicgstab::{bicgstab, bicgstab_scratch, BicgParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus, LinOp, Precond};
use faer::prelude::*;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, MatRef, Par, Side};
use std::time::Instant;

/// Why a linear solve of the tangent failed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LinearSolveError {
    #[error("symbolic Cholesky: {0}")]
    SymbolicCholesky(String),
    #[error("symbolic LU: {0}")]
    SymbolicLu(String),
    #[error(
        "the tangent is singular (LU failed: {0}); check that every rigid-body motion is constrained"
    )]
    Singular(String),
    #[error("the linear solve gave a non-finite correction (singular tangent)")]
    NonFinite,
    #[error(
        "the block-preconditioned BiCGSTAB did not converge and the Cholesky factor of this \
         contact-coupled tangent would hold {0} values, more than the {1} a direct \
         factorization may: not tried"
    )]
    DirectTooLarge(usize, usize),
}

/// Most values the Cholesky factor of a contact-coupled tangent may hold (V, from the symbolic
/// analysis of its pattern) for the Cholesky fallbacks (the whole companion, the whole matrix)
/// to be tried: 2.4 GB of f64. Beyond it the solve fails and Newton cuts the step.
pub const DIRECT_MAX_VALUES: usize = 300_000_000;
/// LU of a contact-coupled tangent is tried only while `LU_FILL` V ≤ [`DIRECT_MAX_VALUES`]: its
/// pivoting fills in beyond the Cholesky pattern. Measured on the 4 × 4 plain cell of 19 fibers
/// per yarn (354,768 unknowns, 30.2 M nonzeros, V = 2.29e8): LU went from 2.7 GB to the 14 GB
/// cap (more than 6 V) and failed on memory.
pub const LU_FILL: usize = 8;

/// Which factorization solved the last system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factorization {
    Cholesky,
    Lu,
    /// Cholesky-preconditioned BiCGSTAB with this many iterations.
    BiCgStab(usize),
    /// Block-preconditioned BiCGSTAB (this many iterations) on the tangent with a shifted
    /// diagonal, a Levenberg–Marquardt step ([`SparseTangent::solve_shifted`]).
    ShiftedBiCgStab(usize),
}

/// Relative residual ‖K x − b‖/‖b‖ at which BiCGSTAB stops, unless a looser one is set for the
/// next solve ([`SparseTangent::set_iterative_tolerance`]).
pub const BICGSTAB_TOLERANCE: f64 = 1e-10;
/// BiCGSTAB iterations before the solve falls back to sparse LU.
const BICGSTAB_MAX_ITERATIONS: usize = 100;
/// BiCGSTAB iterations with the block-diagonal preconditioner before the whole companion is
/// factorized instead (its iterations are O(n), so more of them pay).
const BLOCK_MAX_ITERATIONS: usize = 200;

/// Seconds spent in each phase, summed over calls.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Beam and contact assembly together (s).
    pub assembly: f64,
    /// The contact part of `assembly` (s).
    pub contact: f64,
    /// Broad-phase pair searches (s).
    pub broad_phase: f64,
    pub symbolic: f64,
    pub factorization: f64,
    pub solve: f64,
    /// Tangent assemblies (count; each refills the whole tangent).
    pub tangent_assemblies: usize,
    /// Broad-phase searches for the candidate contact pairs (count).
    pub pair_searches: usize,
    /// Linear solves K x = b (count; each factorizes the tangent or its companion once).
    pub linear_solves: usize,
    /// Linear solves by sparse LU (count).
    pub lu_solves: usize,
    /// Linear solves by preconditioned BiCGSTAB (count) and their iterations in total.
    pub bicgstab_solves: usize,
    pub bicgstab_iterations: usize,
    /// Of the BiCGSTAB solves, those preconditioned by the block-diagonal (per fiber) factor.
    pub block_preconditioned_solves: usize,
    /// Block-diagonal factors that needed a diagonal shift (the part was not positive definite).
    pub shifted_block_factors: usize,
    /// Linear solves of the tangent with a shifted diagonal (Levenberg–Marquardt steps: no
    /// method solved the tangent itself).
    pub shifted_solves: usize,
}

/// A square sparse matrix with a fixed pattern and cached symbolic factorizations.
pub struct SparseTangent {
    pattern: SymbolicSparseColMat<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    pub values: Vec<f64>,
    /// Whether the matrix is symmetric (Cholesky is tried first); false goes to BiCGSTAB
    /// preconditioned by the Cholesky factor of `companion`, or to LU.
    pub symmetric: bool,
    /// Values of a symmetric positive definite approximation of the matrix on the same pattern
    /// (empty: none); set with [`SparseTangent::split_companion`] before the non-symmetric terms.
    companion: Vec<f64>,
    /// Values of the Cholesky factor of the pattern (symbolic analysis; computed once, for a
    /// contact-coupled pattern whose block-preconditioned solve failed).
    direct_values: Option<usize>,
    /// Pattern and symbolic factorization of the block-diagonal (per fiber) part, when the
    /// matrix couples several blocks (contact); see [`SparseTangent::set_blocks`].
    block_part: Option<BlockPart>,
    llt: Option<SymbolicLlt<usize>>,
    lu: Option<SymbolicLu<usize>>,
    /// Relative residual at which the iterative solves stop.
    iterative_tolerance: f64,
    pub times: PhaseTimes,
}

impl SparseTangent {
    /// Pattern of an n×n matrix holding every (row, col) given (duplicates merged).
    pub fn new(n: usize, entries: Vec<(usize, usize)>) -> SparseTangent {
        SparseTangent::with_positions(n, entries).0
    }

    /// [`SparseTangent::new`], and the value index of every entry given, in their order.
    pub fn with_positions(n: usize, entries: Vec<(usize, usize)>) -> (SparseTangent, Vec<u32>) {
        // Each column's rows bucketed by a counting sort over the columns (every diagonal
        // entry too, so no pivot is structurally missing), as keys row · 2³² + entry index
        // (the diagonal's: u32::MAX), then sorted and deduplicated in place.
        const DIAGONAL: u64 = u32::MAX as u64;
        assert!(
            entries.len() < u32::MAX as usize && n < u32::MAX as usize,
            "a tangent pattern of {} entries over {n} unknowns exceeds 32-bit indices",
            entries.len()
        );
        let mut bucket_start = vec![0usize; n + 1];
        for &(_, c) in &entries {
            bucket_start[c + 1] += 1;
        }
        for c in 0..n {
            bucket_start[c + 1] += bucket_start[c] + 1;
        }
        let mut fill: Vec<usize> = bucket_start[..n].to_vec();
        let mut keys = vec![0u64; bucket_start[n]];
        for (c, next) in fill.iter_mut().enumerate() {
            keys[*next] = (c as u64) << 32 | DIAGONAL;
            *next += 1;
        }
        for (e, &(r, c)) in entries.iter().enumerate() {
            keys[fill[c]] = (r as u64) << 32 | e as u64;
            fill[c] += 1;
        }
        let mut positions = vec![0u32; entries.len()];
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(keys.len());
        for c in 0..n {
            let column = &mut keys[bucket_start[c]..bucket_start[c + 1]];
            column.sort_unstable();
            let mut last = usize::MAX;
            for &key in column.iter() {
                let row = (key >> 32) as usize;
                if row != last {
                    row_idx.push(row);
                    last = row;
                }
                if key & DIAGONAL != DIAGONAL {
                    positions[(key & DIAGONAL) as usize] = (row_idx.len() - 1) as u32;
                }
            }
            col_ptr[c + 1] = row_idx.len();
        }
        row_idx.shrink_to_fit();
        let pattern =
            SymbolicSparseColMat::new_checked(n, n, col_ptr.clone(), None, row_idx.clone());
        let nnz = row_idx.len();
        let tangent = SparseTangent {
            pattern,
            col_ptr,
            row_idx,
            values: vec![0.0; nnz],
            symmetric: true,
            companion: Vec::new(),
            direct_values: None,
            block_part: None,
            llt: None,
            lu: None,
            iterative_tolerance: BICGSTAB_TOLERANCE,
            times: PhaseTimes::default(),
        };
        (tangent, positions)
    }

    /// The relative residual ‖K x − b‖/‖b‖ at which the iterative (BiCGSTAB) solves stop, at least
    /// [`BICGSTAB_TOLERANCE`] (an inexact Newton method loosens it while far from the solution);
    /// the direct solves are exact anyway.
    pub fn set_iterative_tolerance(&mut self, tolerance: f64) {
        self.iterative_tolerance = tolerance.max(BICGSTAB_TOLERANCE);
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

    /// Starts the symmetric companion as a copy of the current (symmetric) values; from then on
    /// [`add`](Self::add) writes to both, [`add_split`](Self::add_split) to each its own part.
    pub fn split_companion(&mut self) {
        self.companion.clone_from(&self.values);
    }

    /// Adds `v` at value index `k` (and to the companion, if split).
    pub fn add(&mut self, k: usize, v: f64) {
        self.values[k] += v;
        if let Some(c) = self.companion.get_mut(k) {
            *c += v;
        }
    }

    /// Adds `v` to the matrix and `v_symmetric` to its companion at value index `k`.
    pub fn add_split(&mut self, k: usize, v: f64, v_symmetric: f64) {
        self.values[k] += v;
        if let Some(c) = self.companion.get_mut(k) {
            *c += v_symmetric;
        }
    }

    /// Adds a dense block over the free indices `free` (`None`: a constrained DOF, skipped):
    /// `values` (row-major, `free.len()`²) to the matrix and `symmetric_values` to its companion,
    /// if split. Rows of a node come in runs (x, y, z), so most entries are found by stepping
    /// from the one before instead of a search. Returns false if an entry is outside the pattern.
    pub fn add_dense_block(
        &mut self,
        free: &[Option<usize>],
        values: &[f64],
        symmetric_values: &[f64],
    ) -> bool {
        let m = free.len();
        let split = !self.companion.is_empty();
        for (c, &col) in free.iter().enumerate() {
            let Some(col) = col else { continue };
            let (start, end) = (self.col_ptr[col], self.col_ptr[col + 1]);
            let mut next = end;
            for (r, &row) in free.iter().enumerate() {
                let Some(row) = row else {
                    next = end;
                    continue;
                };
                let k = if next < end && self.row_idx[next] == row {
                    next
                } else {
                    match self.row_idx[start..end].binary_search(&row) {
                        Ok(p) => start + p,
                        Err(_) => return false,
                    }
                };
                self.values[k] += values[m * r + c];
                if split {
                    self.companion[k] += symmetric_values[m * r + c];
                }
                next = k + 1;
            }
        }
        true
    }

    /// Refuses a direct factorization whose Cholesky factor would hold more than `limit`
    /// values (the pattern's symbolic analysis with faer's default fill-reducing ordering,
    /// computed once per pattern).
    fn direct_allowed(&mut self, limit: usize) -> Result<(), LinearSolveError> {
        let values = match self.direct_values {
            Some(v) => v,
            None => self.direct_factor_values()?,
        };
        if values > limit {
            return Err(LinearSolveError::DirectTooLarge(values, limit));
        }
        Ok(())
    }

    fn direct_factor_values(&mut self) -> Result<usize, LinearSolveError> {
        let t = Instant::now();
        let symbolic = faer::sparse::linalg::cholesky::factorize_symbolic_cholesky(
            self.pattern.as_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| LinearSolveError::SymbolicCholesky(format!("{e:?}")))?;
        self.times.symbolic += t.elapsed().as_secs_f64();
        self.direct_values = Some(symbolic.len_val());
        Ok(symbolic.len_val())
    }

    /// The symbolic Cholesky analysis of the pattern (computed once).
    fn symbolic_llt(&mut self) -> Result<SymbolicLlt<usize>, LinearSolveError> {
        if self.llt.is_none() {
            let t0 = Instant::now();
            self.llt = Some(
                SymbolicLlt::try_new(self.pattern.as_ref(), Side::Lower)
                    .map_err(|e| LinearSolveError::SymbolicCholesky(format!("{e:?}")))?,
            );
            self.times.symbolic += t0.elapsed().as_secs_f64();
        }
        Ok(self.llt.clone().unwrap())
    }

    /// Declares the block (fiber) of every row/column. The matrix is then solved first by
    /// BiCGSTAB preconditioned with the Cholesky factor of its block-diagonal part (each block
    /// banded, so the factor costs O(n), where the factor of the whole contact-coupled matrix
    /// fills in like a 3-D mesh).
    pub fn set_blocks(&mut self, blocks: &[usize]) {
        assert_eq!(blocks.len(), self.dim(), "one block per row");
        let t = Instant::now();
        self.block_part = BlockPart::new(&self.col_ptr, &self.row_idx, blocks);
        self.times.symbolic += t.elapsed().as_secs_f64();
    }

    /// BiCGSTAB preconditioned by the Cholesky factor of the block-diagonal part of the
    /// companion (of the matrix itself when it is symmetric); `None` without a block part (no
    /// blocks declared, or none coupled), with a block that is not positive definite, or without
    /// convergence.
    fn block_preconditioned_bicgstab(&mut self, b: &Col<f64>) -> Option<(Col<f64>, usize)> {
        let part = self.block_part.as_ref()?;
        let source = if self.companion.len() == self.values.len() {
            &self.companion
        } else {
            &self.values
        };
        let t = Instant::now();
        let mut values: Vec<f64> = part.source.iter().map(|&k| source[k]).collect();
        let factorize = |values: &[f64]| {
            let block_matrix = SparseColMatRef::new(part.pattern.as_ref(), values);
            Llt::try_new_with_symbolic(part.symbolic.clone(), block_matrix, Side::Lower).ok()
        };
        let mut factor = factorize(&values);
        if factor.is_none() {
            // Not positive definite: the smallest of BLOCK_SHIFTS that makes it so.
            let diagonal: Vec<f64> = part.diagonal.iter().map(|&k| values[k]).collect();
            for shift in BLOCK_SHIFTS {
                for (&k, d) in part.diagonal.iter().zip(&diagonal) {
                    values[k] = d + shift * d.abs();
                }
                factor = factorize(&values);
                if factor.is_some() {
                    self.times.shifted_block_factors += 1;
                    break;
                }
            }
        }
        self.times.factorization += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let result = bicgstab_solve(
            self.product(),
            &factor?,
            b,
            self.iterative_tolerance,
            BLOCK_MAX_ITERATIONS,
        );
        self.times.solve += t.elapsed().as_secs_f64();
        result
    }

    /// BiCGSTAB on K x = b right-preconditioned by the Cholesky factor of the companion; `None`
    /// when the companion is not positive definite or BiCGSTAB does not converge. (Reusing the
    /// factor across Newton iterations was measured: the extra BiCGSTAB iterations cost about
    /// what the refactorization saves.)
    fn preconditioned_bicgstab(&mut self, b: &Col<f64>) -> Option<(Col<f64>, usize)> {
        let symbolic = self.symbolic_llt().ok()?;
        let t = Instant::now();
        let companion = SparseColMatRef::new(self.pattern.as_ref(), &self.companion);
        let factor = Llt::try_new_with_symbolic(symbolic, companion, Side::Lower).ok();
        self.times.factorization += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let result = bicgstab_solve(
            self.product(),
            &factor?,
            b,
            self.iterative_tolerance,
            BICGSTAB_MAX_ITERATIONS,
        );
        self.times.solve += t.elapsed().as_secs_f64();
        result
    }

    /// y = K x.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.dim()];
        self.product().multiply_add(x, &mut y);
        y
    }

    /// The root mean square of K (s ∘ u) over independent random signs sᵢ = ±1:
    /// yᵢ = (Σⱼ Kᵢⱼ² uⱼ²)^½, since E[sⱼ sₖ] = δⱼₖ. With uⱼ the rounding of each unknown
    /// (one unit in its last place), y is the residual that the rounding of the state alone
    /// leaves: the round-off floor of K δ = −r, measured on the matrix rather than estimated.
    pub fn rounding_response(&self, u: &[f64]) -> Vec<f64> {
        assert_eq!(u.len(), self.dim());
        let mut y2 = vec![0.0; self.dim()];
        for (c, &uc) in u.iter().enumerate() {
            let range = self.col_ptr[c]..self.col_ptr[c + 1];
            for (&row, &value) in self.row_idx[range.clone()].iter().zip(&self.values[range]) {
                y2[row] += (value * uc).powi(2);
            }
        }
        y2.into_iter().map(f64::sqrt).collect()
    }

    /// K as the operator of the iterative solves.
    fn product(&self) -> CscProduct<'_> {
        CscProduct {
            col_ptr: &self.col_ptr,
            row_idx: &self.row_idx,
            values: &self.values,
        }
    }

    /// Solves K x = b: Cholesky, or LU when Cholesky finds the matrix not positive definite; a
    /// non-symmetric matrix with a companion goes to preconditioned BiCGSTAB first.
    /// Errors when every method fails (singular tangent) or the solution is not finite.
    pub fn solve(&mut self, b: &[f64]) -> Result<(Vec<f64>, Factorization), LinearSolveError> {
        self.times.linear_solves += 1;
        let mut rhs = Col::<f64>::from_fn(b.len(), |i| b[i]);
        let mut iterative = self.block_preconditioned_bicgstab(&rhs);
        if iterative.is_some() {
            self.times.block_preconditioned_solves += 1;
        } else {
            // Every fallback factorizes the whole contact-coupled matrix.
            if self.block_part.is_some() {
                self.direct_allowed(DIRECT_MAX_VALUES)?;
            }
            if !self.symmetric && self.companion.len() == self.values.len() {
                iterative = self.preconditioned_bicgstab(&rhs);
            }
        }
        if let Some((x, iterations)) = iterative {
            let x: Vec<f64> = (0..b.len()).map(|i| x[i]).collect();
            if x.iter().all(|v| v.is_finite()) {
                self.times.bicgstab_solves += 1;
                self.times.bicgstab_iterations += iterations;
                return Ok((x, Factorization::BiCgStab(iterations)));
            }
        }
        let llt = if self.symmetric {
            let symbolic = self.symbolic_llt()?;
            let t1 = Instant::now();
            let llt = Llt::try_new_with_symbolic(symbolic, self.matrix(), Side::Lower).ok();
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
                if self.block_part.is_some() {
                    self.direct_allowed(DIRECT_MAX_VALUES / LU_FILL)?;
                }
                let t2 = Instant::now();
                if self.lu.is_none() {
                    self.lu = Some(
                        SymbolicLu::try_new(self.pattern.as_ref())
                            .map_err(|e| LinearSolveError::SymbolicLu(format!("{e:?}")))?,
                    );
                    self.times.symbolic += t2.elapsed().as_secs_f64();
                }
                let t3 = Instant::now();
                let lu = Lu::try_new_with_symbolic(self.lu.clone().unwrap(), self.matrix())
                    .map_err(|e| LinearSolveError::Singular(format!("{e:?}")))?;
                self.times.factorization += t3.elapsed().as_secs_f64();
                let t4 = Instant::now();
                lu.solve_in_place(rhs.as_mut());
                self.times.solve += t4.elapsed().as_secs_f64();
                self.times.lu_solves += 1;
                Factorization::Lu
            }
        };
        let x: Vec<f64> = (0..b.len()).map(|i| rhs[i]).collect();
        if x.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolveError::NonFinite);
        }
        Ok((x, kind))
    }
}

impl SparseTangent {
    /// Solves the diagonally shifted system (K + α D) x = b, D = |diag K|, by BiCGSTAB
    /// preconditioned with the block factor of the companion shifted by the same α D, and
    /// restores the values: the Levenberg–Marquardt step of Newton on a contact-coupled tangent
    /// that no method of [`SparseTangent::solve`] solved (see `Solver::newton`). `None` without
    /// a block part (a tangent without contact coupling that no factorization solved is
    /// singular: a free rigid-body motion) or without convergence.
    pub fn solve_shifted(&mut self, b: &[f64], alpha: f64) -> Option<(Vec<f64>, Factorization)> {
        self.block_part.as_ref()?;
        let diagonal: Vec<usize> = (0..self.dim())
            .map(|c| {
                self.position(c, c)
                    .expect("every diagonal entry is in the pattern")
            })
            .collect();
        let values: Vec<f64> = diagonal.iter().map(|&k| self.values[k]).collect();
        let companion: Vec<f64> = diagonal
            .iter()
            .filter_map(|&k| self.companion.get(k).copied())
            .collect();
        for (i, &k) in diagonal.iter().enumerate() {
            let shift = alpha * values[i].abs();
            self.values[k] = values[i] + shift;
            if let Some(c) = companion.get(i) {
                self.companion[k] = c + shift;
            }
        }
        let solution = self.block_preconditioned_bicgstab(&Col::from_fn(b.len(), |i| b[i]));
        for (i, &k) in diagonal.iter().enumerate() {
            self.values[k] = values[i];
            if let Some(&c) = companion.get(i) {
                self.companion[k] = c;
            }
        }
        let (x, iterations) = solution?;
        let x: Vec<f64> = (0..b.len()).map(|i| x[i]).collect();
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        self.times.shifted_solves += 1;
        self.times.bicgstab_iterations += iterations;
        Some((x, Factorization::ShiftedBiCgStab(iterations)))
    }
}

/// The block-diagonal part of a pattern: the entries whose row and column are in one block.
#[derive(Debug)]
struct BlockPart {
    pattern: SymbolicSparseColMat<usize>,
    /// Index into the full matrix's values of each entry of the part.
    source: Vec<usize>,
    /// Index into the part's values of each diagonal entry.
    diagonal: Vec<usize>,
    symbolic: SymbolicLlt<usize>,
}

/// Diagonal shifts tried, relative to each diagonal entry, when a block-diagonal part is not
/// positive definite (a contact's geometric stiffness in compression can make a fiber's block
/// indefinite): the Cholesky factor of the shifted part A_b + α |diag A_b| is still a preconditioner of
/// the true K (Manteuffel, Math. Comp. 34, 473 (1980): shifted incomplete factorizations), so
/// BiCGSTAB solves K x = b without the full factorization's fill-in.
const BLOCK_SHIFTS: [f64; 4] = [1e-6, 1e-4, 1e-2, 1.0];

impl BlockPart {
    /// `None` when the matrix couples no two blocks (the part is the whole matrix).
    fn new(col_ptr: &[usize], row_idx: &[usize], blocks: &[usize]) -> Option<BlockPart> {
        let n = col_ptr.len() - 1;
        let (mut part_ptr, mut part_rows, mut source) = (vec![0usize], Vec::new(), Vec::new());
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                if blocks[row_idx[k]] == blocks[c] {
                    part_rows.push(row_idx[k]);
                    source.push(k);
                }
            }
            part_ptr.push(part_rows.len());
        }
        if source.len() == row_idx.len() {
            return None;
        }
        let mut diagonal = Vec::with_capacity(n);
        for c in 0..n {
            diagonal.extend((part_ptr[c]..part_ptr[c + 1]).filter(|&k| part_rows[k] == c));
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, part_ptr, None, part_rows);
        let symbolic = SymbolicLlt::try_new(pattern.as_ref(), Side::Lower).ok()?;
        Some(BlockPart {
            pattern,
            source,
            diagonal,
            symbolic,
        })
    }
}

/// x with ‖K x − b‖ ≤ `tolerance` ‖b‖ by BiCGSTAB right-preconditioned with the
/// factor, and the iteration count; `None` without convergence in `max_iterations`.
fn bicgstab_solve(
    matrix: CscProduct<'_>,
    factor: &Llt<usize, f64>,
    b: &Col<f64>,
    tolerance: f64,
    max_iterations: usize,
) -> Option<(Col<f64>, usize)> {
    let n = b.nrows();
    let precond = LltPrecond(factor);
    let mut mem = MemBuffer::new(bicgstab_scratch(
        IdentityPrecond { dim: n },
        &precond,
        matrix,
        1,
        Par::Seq,
    ));
    // faer 0.24 leaves its residual uninitialised with `InitialGuessStatus::Zero`: start from an
    // explicit zero vector instead.
    let mut x = Col::<f64>::zeros(n);
    let info = bicgstab(
        x.as_mat_mut(),
        IdentityPrecond { dim: n },
        &precond,
        matrix,
        b.as_mat(),
        BicgParams {
            initial_guess: InitialGuessStatus::MaybeNonZero,
            rel_tolerance: tolerance,
            max_iters: max_iterations,
            ..Default::default()
        },
        |_| {},
        Par::Seq,
        MemStack::new(&mut mem),
    );
    info.ok().map(|info| (x, info.iter_count))
}

/// A CSC matrix as the operator of BiCGSTAB: y = K x column by column, y_i += K_ic x_c in stored
/// order (the order, and so the bits, of faer's sparse × dense product, on plain slices).
#[derive(Debug, Clone, Copy)]
struct CscProduct<'a> {
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    values: &'a [f64],
}

impl CscProduct<'_> {
    /// y += K x.
    fn multiply_add(&self, x: &[f64], y: &mut [f64]) {
        let n = self.col_ptr.len() - 1;
        assert!(x.len() == n && y.len() == n);
        for (c, &xc) in x.iter().enumerate() {
            let range = self.col_ptr[c]..self.col_ptr[c + 1];
            for (&row, &value) in self.row_idx[range.clone()].iter().zip(&self.values[range]) {
                debug_assert!(row < n);
                // SAFETY: every row index is below n (checked when the pattern was built by
                // `SymbolicSparseColMat::new_checked`), and y.len() == n.
                unsafe { *y.get_unchecked_mut(row) += value * xc };
            }
        }
    }
}

impl LinOp<f64> for CscProduct<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.col_ptr.len() - 1
    }
    fn ncols(&self) -> usize {
        self.col_ptr.len() - 1
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _s: &mut MemStack) {
        for j in 0..rhs.ncols() {
            let x: Vec<f64>;
            let x = match rhs.col(j).try_as_col_major() {
                Some(col) => col.as_slice(),
                None => {
                    x = (0..rhs.nrows()).map(|i| rhs[(i, j)]).collect();
                    &x
                }
            };
            out.rb_mut().col_mut(j).fill(0.0);
            match out.rb_mut().col_mut(j).try_as_col_major_mut() {
                Some(col) => self.multiply_add(x, col.as_slice_mut()),
                None => {
                    let mut values = vec![0.0; out.nrows()];
                    self.multiply_add(x, &mut values);
                    for (i, v) in values.into_iter().enumerate() {
                        out[(i, j)] = v;
                    }
                }
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s)
    }
}

/// A Cholesky factor as a BiCGSTAB preconditioner: x ↦ (L Lᵀ)⁻¹ x.
#[derive(Debug)]
pub struct LltPrecond<'a>(pub &'a Llt<usize, f64>);

impl LinOp<f64> for LltPrecond<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.0.nrows()
    }
    fn ncols(&self) -> usize {
        self.0.ncols()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _s: &mut MemStack) {
        out.copy_from(rhs);
        self.0.solve_in_place_with_conj(Conj::No, out);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s)
    }
}

impl Precond<f64> for LltPrecond<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    /// ‖K x − b‖ ≤ 1.01 × the BiCGSTAB tolerance × ‖b‖.
    fn assert_solved_to_bicgstab_tolerance(k: &SparseTangent, x: &[f64], b: &[f64]) {
        let r = k.multiply(x);
        let b_norm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let r_norm = r
            .iter()
            .zip(b)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(r_norm <= 1.01 * BICGSTAB_TOLERANCE * b_norm, "{r_norm:e}");
    }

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

    /// A non-symmetric matrix K = S + A (S the SPD companion, A a skew friction-like part) is
    /// solved by preconditioned BiCGSTAB to the set tolerance; an indefinite companion falls back
    /// to LU with the same answer.
    #[test]
    fn nonsymmetric_systems_use_preconditioned_bicgstab_then_lu() {
        let n: usize = 40;
        let mut entries = Vec::new();
        for i in 0..n {
            for j in i.saturating_sub(2)..(i + 3).min(n) {
                entries.push((i, j));
            }
        }
        let mut k = SparseTangent::new(n, entries);
        k.symmetric = false;
        let fill = |k: &mut SparseTangent, diagonal: f64| {
            k.values.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..n {
                let d = k.position(i, i).unwrap();
                k.values[d] = diagonal;
                if i + 1 < n {
                    let (a, b) = (k.position(i, i + 1).unwrap(), k.position(i + 1, i).unwrap());
                    k.values[a] = -1.0;
                    k.values[b] = -1.0;
                }
            }
            k.split_companion();
            for i in 0..n.saturating_sub(2) {
                let (a, b) = (k.position(i, i + 2).unwrap(), k.position(i + 2, i).unwrap());
                k.add_split(a, 0.3, 0.0);
                k.add_split(b, -0.3, 0.0);
            }
        };
        fill(&mut k, 2.5);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let (x, kind) = k.solve(&b).unwrap();
        assert!(
            matches!(kind, Factorization::BiCgStab(it) if it > 1 && it < 40),
            "{kind:?}"
        );
        assert_solved_to_bicgstab_tolerance(&k, &x, &b);
        // an indefinite companion: LU
        fill(&mut k, -0.5);
        let (x, kind) = k.solve(&b).unwrap();
        assert_eq!(kind, Factorization::Lu);
        let r = k.multiply(&x);
        assert!(r.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-10));
    }

    /// Two coupled blocks whose block-diagonal part is indefinite (tridiag(−1, 1.9, −1) of 20
    /// has eigenvalues 1.9 − 2 cos(kπ/21), the lowest two negative): the block factor of the
    /// shifted part preconditions BiCGSTAB on the true matrix, without a full factorization.
    #[test]
    fn a_direct_factor_beyond_the_limit_is_refused() {
        // A path graph (tridiagonal) in two blocks: its Cholesky factor has no fill, 2n − 1
        // values under a minimum-degree ordering.
        let n = 40usize;
        let mut entries = Vec::new();
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                entries.push((i, j));
            }
        }
        let mut m = SparseTangent::new(n, entries);
        m.set_blocks(&(0..n).map(|i| i / 20).collect::<Vec<_>>());
        assert!(m.direct_allowed(2 * n - 1).is_ok());
        let e = m.direct_allowed(2 * n - 2).unwrap_err();
        assert!(
            matches!(e, LinearSolveError::DirectTooLarge(v, _) if v == 2 * n - 1),
            "{e}"
        );
        assert!(e.to_string().contains("79 values"), "{e}");
    }

    /// Two chains of 20 unknowns (diagonal 1.9, off-diagonal −1: indefinite, the smallest
    /// eigenvalue 1.9 − 2 cos(π/21) = −0.078), each a block, coupled at four entries (0.05), and
    /// a right-hand side.
    fn two_coupled_indefinite_chains() -> (SparseTangent, Vec<f64>) {
        let (n, half) = (40usize, 20usize);
        let mut entries = Vec::new();
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                entries.push((i, j));
            }
        }
        // Coupling between the blocks: (k, half + k) for k = 0, 5, 10, 15.
        for k in (0..half).step_by(5) {
            entries.push((k, half + k));
            entries.push((half + k, k));
        }
        let mut m = SparseTangent::new(n, entries);
        let blocks: Vec<usize> = (0..n).map(|i| i / half).collect();
        m.set_blocks(&blocks);
        for i in 0..n {
            let d = m.position(i, i).unwrap();
            m.values[d] = 1.9;
            if i + 1 < n && blocks[i] == blocks[i + 1] {
                let (a, b) = (m.position(i, i + 1).unwrap(), m.position(i + 1, i).unwrap());
                m.values[a] = -1.0;
                m.values[b] = -1.0;
            }
        }
        for k in (0..half).step_by(5) {
            let (a, b) = (
                m.position(k, half + k).unwrap(),
                m.position(half + k, k).unwrap(),
            );
            m.values[a] = 0.05;
            m.values[b] = 0.05;
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        (m, b)
    }

    #[test]
    fn an_indefinite_block_part_is_shifted_not_factorized_whole() {
        let (mut m, b) = two_coupled_indefinite_chains();
        let (x, kind) = m.solve(&b).unwrap();
        assert!(matches!(kind, Factorization::BiCgStab(_)), "{kind:?}");
        assert_eq!(m.times.shifted_block_factors, 1);
        assert_eq!(m.times.block_preconditioned_solves, 1);
        assert_eq!(m.times.lu_solves, 0);
        assert_solved_to_bicgstab_tolerance(&m, &x, &b);
    }

    #[test]
    fn a_shifted_solve_solves_the_shifted_system_and_restores_the_tangent() {
        let (mut m, b) = two_coupled_indefinite_chains();
        let before = m.values.clone();
        let alpha = 1e-2;
        let (x, kind) = m.solve_shifted(&b, alpha).unwrap();
        assert!(
            matches!(kind, Factorization::ShiftedBiCgStab(_)),
            "{kind:?}"
        );
        assert_eq!(m.values, before);
        assert_eq!(m.times.shifted_solves, 1);
        let mut r = m.multiply(&x);
        for (i, ri) in r.iter_mut().enumerate() {
            let d = m.values[m.position(i, i).unwrap()];
            *ri += alpha * d.abs() * x[i] - b[i];
        }
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(
            norm(&r) <= 1.01 * BICGSTAB_TOLERANCE * norm(&b),
            "{:e}",
            norm(&r)
        );
        // Not the unshifted solution: K x − b is of the order of the shift.
        let unshifted: Vec<f64> = m.multiply(&x).iter().zip(&b).map(|(a, c)| a - c).collect();
        assert!(norm(&unshifted) > 1e3 * BICGSTAB_TOLERANCE * norm(&b));
        // Without contact coupling (no blocks): no shifted step.
        let mut single = SparseTangent::new(2, vec![(0, 0), (1, 1)]);
        assert!(single.solve_shifted(&[1.0, 1.0], alpha).is_none());
    }

    /// The rounding response is the exact RMS of K (s ∘ u) over all 2ⁿ sign patterns s.
    #[test]
    fn the_rounding_response_is_the_rms_over_every_sign_pattern() {
        let (m, _) = two_coupled_indefinite_chains();
        let n = m.dim();
        let u: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 0.61).cos()).collect();
        let y = m.rounding_response(&u);
        // 2⁴⁰ patterns are too many; rows only see their own columns, so enumerate the signs of
        // each row's columns (≤ 4 of them: the chain's neighbours and the coupling).
        for (i, yi) in y.iter().enumerate() {
            let columns: Vec<usize> = (0..n).filter(|&c| m.position(i, c).is_some()).collect();
            let patterns = 1usize << columns.len();
            let mean_square = (0..patterns)
                .map(|p| {
                    columns
                        .iter()
                        .enumerate()
                        .map(|(b, &c)| {
                            let sign = if p >> b & 1 == 1 { 1.0 } else { -1.0 };
                            sign * m.values[m.position(i, c).unwrap()] * u[c]
                        })
                        .sum::<f64>()
                        .powi(2)
                })
                .sum::<f64>()
                / patterns as f64;
            assert!(
                (yi - mean_square.sqrt()).abs() <= 1e-14 * yi,
                "row {i}: {yi} vs {}",
                mean_square.sqrt()
            );
        }
    }
}
