//! Heat conduction on a network of conductances, shared by both representations: the
//! particle chains (`particle::heat`: bonds and sphere contacts) and the line nodes
//! (`line::heat`: segments and contact zones) are both such networks.
//!
//! Every link between two nodes (particles or line nodes) is a thermal conductance G (W/K): the
//! heat flowing into node i from node j is Q_ij = G_ij (T_j − T_i).
//! - Rod conduction through a bond or a segment (constant-volume rod, the seeds' model):
//!   G = k̂ l₀ / l², k̂ = k π r₀² — stretching a rod lowers its conductance as 1/l².
//! - Contact conduction through a contact of area A_c (or equivalent radius a = √(A_c/π)):
//!   G = h A_c = h π a² (`heat area` in LAMMPS) or G = 2 k a (`heat radius`).
//!
//! Transient: C_i dT_i/dt = Σ_j G_ij (T_j − T_i), C_i the heat capacity of node i, integrated
//! explicitly (forward Euler, ΔT_i = Δt Q_i / C_i) or implicitly (backward Euler,
//! (C/Δt + L_ff) Tⁿ⁺¹_f = C/Δt Tⁿ_f − L_fd T_d, one sparse Cholesky per network); fixed-
//! temperature nodes are reservoirs that are not updated.
//! Steady state: the conductances form a weighted graph Laplacian L; with the fixed nodes
//! eliminated the free block is symmetric positive definite on every piece connected to a fixed
//! node, and `L_ff T_f = −L_fd T_d` is solved by sparse Cholesky (faer).

use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use rayon::prelude::*;
use std::fmt;

/// Below this many particles the heat-flow loop runs sequentially (rayon's overhead would dominate).
const PARALLEL_MIN_PARTICLES: usize = 4096;

/// Rod conductance of a bond (W/K): G = k̂ l₀ / l², with k̂ = k π r₀² (W·m/K) the conductivity
/// times the rest cross-section, l₀ the rest length and l the current length (m).
pub fn rod_conductance(khat: f64, rest_length: f64, length: f64) -> f64 {
    khat * rest_length / (length * length)
}

/// How a contact conducts heat, from its contact radius a (or the equivalent radius √(A_c/π)
/// of a contact zone of area A_c).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// No heat through contacts.
    Insulating,
    /// G = h π a², h the contact conductance (W/(m²·K)); LAMMPS `heat area h`.
    Area { h: f64 },
    /// G = 2 k a, k a conductivity (W/(m·K)); LAMMPS `heat radius k`.
    Radius { k: f64 },
}

impl ContactLaw {
    /// Conductance (W/K) of a contact of radius `a` (m).
    pub fn conductance(&self, a: f64) -> f64 {
        match *self {
            ContactLaw::Insulating => 0.0,
            ContactLaw::Area { h } => h * std::f64::consts::PI * a * a,
            ContactLaw::Radius { k } => 2.0 * k * a,
        }
    }
}

/// One conducting link: particles `i`, `j` and their conductance `g` (W/K).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    pub i: usize,
    pub j: usize,
    pub g: f64,
}

/// Why a heat computation failed.
#[derive(Debug, Clone, PartialEq)]
pub enum HeatError {
    /// Bad input: a non-finite or negative conductance or capacity, an index out of range.
    Input(String),
    /// The linear solve failed or the explicit run did not reach steady state.
    Solver(String),
}

impl fmt::Display for HeatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HeatError::Input(m) | HeatError::Solver(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for HeatError {}

/// The conductance network in compressed adjacency form: for particle i, its neighbours
/// `neighbour[start[i]..start[i+1]]` with conductances `conductance[..]` (each link stored twice).
#[derive(Debug, Clone, PartialEq)]
pub struct ConductanceNetwork {
    start: Vec<usize>,
    neighbour: Vec<usize>,
    conductance: Vec<f64>,
}

/// Links below this fraction of the network's largest conductance are left out: their heat flow
/// is below the round-off of the others', and as connections they would anchor a piece through a
/// pivot of round-off (the Cholesky fails; e.g. crossing yarns of a 3-D weave touching to
/// round-off, 3e-20 W/K beside fibers of 1e-4 W/K). Such a piece floats (its capacity-weighted
/// mean temperature), as one without the link.
pub const NEGLIGIBLE_CONDUCTANCE: f64 = 1e-12;

impl ConductanceNetwork {
    /// Builds the network of `n` particles from its links; links between the same pair add up;
    /// links below [`NEGLIGIBLE_CONDUCTANCE`] × the largest are left out.
    pub fn new(n: usize, links: &[Link]) -> Result<ConductanceNetwork, HeatError> {
        let mut degree = vec![0usize; n + 1];
        for (k, l) in links.iter().enumerate() {
            if l.i >= n || l.j >= n || l.i == l.j {
                return Err(HeatError::Input(format!(
                    "link {k} joins particles {} and {} of a {n}-particle network",
                    l.i, l.j
                )));
            }
            if !(l.g.is_finite() && l.g >= 0.0) {
                return Err(HeatError::Input(format!(
                    "link {k} ({}–{}) has conductance {} W/K; it must be finite and ≥ 0",
                    l.i, l.j, l.g
                )));
            }
        }
        let largest = links.iter().map(|l| l.g).fold(0.0, f64::max);
        let links: Vec<&Link> = links
            .iter()
            .filter(|l| l.g > NEGLIGIBLE_CONDUCTANCE * largest)
            .collect();
        for l in &links {
            degree[l.i + 1] += 1;
            degree[l.j + 1] += 1;
        }
        for i in 0..n {
            degree[i + 1] += degree[i];
        }
        let start = degree;
        let mut fill = start.clone();
        let mut neighbour = vec![0; start[n]];
        let mut conductance = vec![0.0; start[n]];
        for l in &links {
            for (a, b) in [(l.i, l.j), (l.j, l.i)] {
                neighbour[fill[a]] = b;
                conductance[fill[a]] = l.g;
                fill[a] += 1;
            }
        }
        Ok(ConductanceNetwork {
            start,
            neighbour,
            conductance,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn links_of(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.start[i]..self.start[i + 1];
        self.neighbour[r.clone()]
            .iter()
            .copied()
            .zip(self.conductance[r].iter().copied())
    }

    /// Net heat flow into particle i (W): Q_i = Σ_j G_ij (T_j − T_i).
    pub fn heat_flow_into(&self, i: usize, temperature: &[f64]) -> f64 {
        let ti = temperature[i];
        self.links_of(i)
            .map(|(j, g)| g * (temperature[j] - ti))
            .sum()
    }

    /// Net heat flow into every particle (W), written to `q`.
    pub fn heat_flow(&self, temperature: &[f64], q: &mut [f64]) {
        let flow = |(i, qi): (usize, &mut f64)| *qi = self.heat_flow_into(i, temperature);
        if self.len() < PARALLEL_MIN_PARTICLES {
            q.iter_mut().enumerate().for_each(flow);
        } else {
            q.par_iter_mut().enumerate().for_each(flow);
        }
    }

    /// Largest stable explicit time step (s): Δt_max = min over free particles of C_i / Σ_j G_ij.
    /// Forward Euler is stable for Δt ≤ 2/λ_max(C⁻¹L), and Gershgorin bounds
    /// λ_max ≤ max_i 2 Σ_j G_ij / C_i, so Δt_max is stable (and within 2× of the exact limit).
    /// Infinite when no free particle has a link.
    pub fn stable_timestep(&self, capacity: &[f64], fixed: &[bool]) -> f64 {
        (0..self.len())
            .filter(|&i| !fixed[i])
            .map(|i| {
                let d: f64 = self.links_of(i).map(|(_, g)| g).sum();
                if d > 0.0 {
                    capacity[i] / d
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// One explicit step of length `dt`: computes the heat flow into every particle from
    /// `temperature` (written to `q`), then T_i ← T_i + Δt Q_i / C_i for every free particle.
    pub fn explicit_step(
        &self,
        temperature: &mut [f64],
        capacity: &[f64],
        fixed: &[bool],
        dt: f64,
        q: &mut [f64],
    ) {
        self.heat_flow(temperature, q);
        let update = |((t, qi), (c, f)): ((&mut f64, &f64), (&f64, &bool))| {
            if !f {
                *t += dt * qi / c;
            }
        };
        let pairs = temperature
            .iter_mut()
            .zip(q.iter())
            .zip(capacity.iter().zip(fixed.iter()));
        if self.len() < PARALLEL_MIN_PARTICLES {
            pairs.for_each(update);
        } else {
            temperature
                .par_iter_mut()
                .zip(q.par_iter())
                .zip(capacity.par_iter().zip(fixed.par_iter()))
                .for_each(update);
        }
    }

    /// Steady state: solves L_ff T_f = −L_fd T_d for the free temperatures, the fixed ones (`fixed`)
    /// taken from `temperature`, by sparse Cholesky. A piece of the network with no link path to a
    /// fixed particle has no unique steady state of its own; it is set to the capacity-weighted
    /// mean of its current temperatures, which is where the transient takes it (energy is conserved
    /// inside the piece). Returns the number of such floating particles.
    pub fn steady_state(
        &self,
        temperature: &mut [f64],
        capacity: &[f64],
        fixed: &[bool],
    ) -> Result<usize, HeatError> {
        let n = self.len();
        let component = self.components(fixed);
        // Pieces touching a fixed particle are solved; the others float.
        let mut anchored = vec![false; n];
        for i in (0..n).filter(|&i| fixed[i]) {
            for (j, _) in self.links_of(i) {
                if !fixed[j] {
                    anchored[component[j]] = true;
                }
            }
        }
        let mut floating_energy = vec![(0.0, 0.0); n];
        let mut unknown = vec![usize::MAX; n];
        let mut free = Vec::new();
        for i in (0..n).filter(|&i| !fixed[i]) {
            if anchored[component[i]] {
                unknown[i] = free.len();
                free.push(i);
            } else {
                let e = &mut floating_energy[component[i]];
                e.0 += capacity[i] * temperature[i];
                e.1 += capacity[i];
            }
        }
        let floating = n - free.len() - fixed.iter().filter(|&&f| f).count();
        for i in (0..n).filter(|&i| !fixed[i] && unknown[i] == usize::MAX) {
            let (ct, c) = floating_energy[component[i]];
            if c > 0.0 {
                temperature[i] = ct / c;
            }
        }
        if free.is_empty() {
            return Ok(floating);
        }
        let zeros = vec![0.0; free.len()];
        let llt = self.factor_free_block(&free, &unknown, fixed, &zeros)?;
        let rhs = self.fixed_coupling(&free, fixed, temperature);
        let solution = llt.solve(&rhs);
        write_free(&free, &solution, temperature)?;
        Ok(floating)
    }

    /// Sparse Cholesky of the free block L_ff + diag(`extra`) (rows in the order of `free`,
    /// `unknown[i]` the row of node i or usize::MAX): the steady state (`extra` = 0) and the
    /// backward-Euler step (`extra` = C/Δt) factor the same Laplacian.
    fn factor_free_block(
        &self,
        free: &[usize],
        unknown: &[usize],
        fixed: &[bool],
        extra: &[f64],
    ) -> Result<faer::sparse::linalg::solvers::Llt<usize, f64>, HeatError> {
        let mut triplets = Vec::with_capacity(self.neighbour.len() + free.len());
        for (row, &i) in free.iter().enumerate() {
            let mut diagonal = extra[row];
            for (j, g) in self.links_of(i) {
                diagonal += g;
                if !fixed[j] && unknown[j] < row {
                    triplets.push(Triplet::new(row, unknown[j], -g));
                }
            }
            triplets.push(Triplet::new(row, row, diagonal));
        }
        let matrix =
            SparseColMat::<usize, f64>::try_new_from_triplets(free.len(), free.len(), &triplets)
                .map_err(|e| {
                    HeatError::Solver(format!("assembling the conductance matrix: {e:?}"))
                })?;
        matrix.sp_cholesky(Side::Lower).map_err(|e| {
            HeatError::Solver(format!(
                "Cholesky of the conductance matrix failed ({e:?}): a connected piece has \
                 zero total conductance to the fixed nodes"
            ))
        })
    }

    /// −L_fd T_d: the heat flowing into each free node (rows of `free`) from the fixed ones.
    fn fixed_coupling(&self, free: &[usize], fixed: &[bool], temperature: &[f64]) -> Col<f64> {
        let mut rhs = Col::<f64>::zeros(free.len());
        for (row, &i) in free.iter().enumerate() {
            for (j, g) in self.links_of(i) {
                if fixed[j] {
                    rhs[row] += g * temperature[j];
                }
            }
        }
        rhs
    }

    /// Connected pieces of the free particles (links between free particles only): a label per
    /// particle, fixed particles labelled by themselves.
    fn components(&self, fixed: &[bool]) -> Vec<usize> {
        let n = self.len();
        let mut label = vec![usize::MAX; n];
        let mut stack = Vec::new();
        for seed in 0..n {
            if label[seed] != usize::MAX {
                continue;
            }
            label[seed] = seed;
            if fixed[seed] {
                continue;
            }
            stack.push(seed);
            while let Some(i) = stack.pop() {
                for (j, _) in self.links_of(i) {
                    if !fixed[j] && label[j] == usize::MAX {
                        label[j] = seed;
                        stack.push(j);
                    }
                }
            }
        }
        label
    }
}

/// One bond of a periodic conducting network: its particles, conductance g (W/K) and the bond
/// vector r = x_i − x_j in minimum image (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicLink {
    pub i: usize,
    pub j: usize,
    pub g: f64,
    pub r: [f64; 3],
}

/// Effective conductivity of a periodic network under a mean temperature gradient −γ e_axis:
/// T_i = −γ x_i,axis + θ_i with θ periodic; the steady state Σ_j g_ij (T_j − T_i) = 0 gives
/// L θ = γ s, s_i = Σ_j g_ij r_ij,axis (L the conductance Laplacian), solved by sparse
/// Cholesky with one node of every connected piece held at θ = 0 (each piece's s sums to
/// zero, so the choice does not change the fluxes). The mean heat flux q = (1/V) Σ_links
/// g (T_j − T_i) r_ij gives the column κ_·,axis = q/γ (W/(m·K)); with θ = 0 (affine) it is
/// (1/V) Σ g r r_axis, κ = S g/3 for an isotropic network of equal g (S = Σ l²/V).
/// Returns the column and the fluctuation θ per unit gradient (m).
pub fn periodic_conductivity(
    n: usize,
    links: &[PeriodicLink],
    volume: f64,
    axis: usize,
) -> Result<([f64; 3], Vec<f64>), HeatError> {
    let plain: Vec<Link> = links
        .iter()
        .map(|l| Link {
            i: l.i,
            j: l.j,
            g: l.g,
        })
        .collect();
    let network = ConductanceNetwork::new(n, &plain)?;
    let none = vec![false; n];
    let component = network.components(&none);
    let fixed: Vec<bool> = (0..n).map(|i| component[i] == i).collect();
    let mut unknown = vec![usize::MAX; n];
    let mut free = Vec::new();
    for i in (0..n).filter(|&i| !fixed[i]) {
        unknown[i] = free.len();
        free.push(i);
    }
    let mut source = vec![0.0; n];
    for l in links {
        source[l.i] += l.g * l.r[axis];
        source[l.j] -= l.g * l.r[axis];
    }
    let mut theta = vec![0.0; n];
    if !free.is_empty() {
        let zeros = vec![0.0; free.len()];
        let llt = network.factor_free_block(&free, &unknown, &fixed, &zeros)?;
        let rhs = Col::<f64>::from_fn(free.len(), |row| source[free[row]]);
        let solution = llt.solve(&rhs);
        write_free(&free, &solution, &mut theta)?;
    }
    let mut kappa = [0.0; 3];
    for l in links {
        // T_j − T_i per unit gradient: γ r_axis + θ_j − θ_i.
        let drop = l.r[axis] + theta[l.j] - theta[l.i];
        for (k, value) in kappa.iter_mut().enumerate() {
            *value += l.g * drop * l.r[k] / volume;
        }
    }
    Ok((kappa, theta))
}

/// Writes the solved free temperatures back, refusing a non-finite one.
fn write_free(
    free: &[usize],
    solution: &Col<f64>,
    temperature: &mut [f64],
) -> Result<(), HeatError> {
    for (row, &i) in free.iter().enumerate() {
        let t = solution[row];
        if !t.is_finite() {
            return Err(HeatError::Solver(format!(
                "the heat solve gave a non-finite temperature at node {i}"
            )));
        }
        temperature[i] = t;
    }
    Ok(())
}

/// Backward-Euler (implicit) heat steps on a fixed network and time step:
///
///   (C/Δt + L_ff) Tⁿ⁺¹_f = C/Δt Tⁿ_f − L_fd T_d,
///
/// unconditionally stable and first order in Δt; the matrix is factored once (sparse Cholesky)
/// and every step is one forward and back substitution. Every free node needs C_i > 0, so the
/// matrix is positive definite even on pieces with no path to a fixed node.
pub struct ImplicitStepper {
    free: Vec<usize>,
    capacity_over_dt: Vec<f64>,
    coupling: Col<f64>,
    llt: faer::sparse::linalg::solvers::Llt<usize, f64>,
}

impl ImplicitStepper {
    /// Factors C/Δt + L_ff of `network` for the fixed temperatures in `temperature`.
    pub fn new(
        network: &ConductanceNetwork,
        temperature: &[f64],
        capacity: &[f64],
        fixed: &[bool],
        dt: f64,
    ) -> Result<ImplicitStepper, HeatError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(HeatError::Input(format!(
                "implicit time step {dt:e} s must be finite and > 0"
            )));
        }
        let n = network.len();
        let mut unknown = vec![usize::MAX; n];
        let mut free = Vec::new();
        for i in (0..n).filter(|&i| !fixed[i]) {
            if !(capacity[i].is_finite() && capacity[i] > 0.0) {
                return Err(HeatError::Input(format!(
                    "node {i} has heat capacity {} J/K; implicit steps need C > 0",
                    capacity[i]
                )));
            }
            unknown[i] = free.len();
            free.push(i);
        }
        let capacity_over_dt: Vec<f64> = free.iter().map(|&i| capacity[i] / dt).collect();
        let llt = network.factor_free_block(&free, &unknown, fixed, &capacity_over_dt)?;
        let coupling = network.fixed_coupling(&free, fixed, temperature);
        Ok(ImplicitStepper {
            free,
            capacity_over_dt,
            coupling,
            llt,
        })
    }

    /// One step: the free temperatures of `temperature` advance by Δt.
    pub fn step(&self, temperature: &mut [f64]) -> Result<(), HeatError> {
        if self.free.is_empty() {
            return Ok(());
        }
        let mut rhs = self.coupling.clone();
        for (row, &i) in self.free.iter().enumerate() {
            rhs[row] += self.capacity_over_dt[row] * temperature[i];
        }
        self.llt.solve_in_place(rhs.as_mut());
        write_free(&self.free, &rhs, temperature)
    }
}

/// Settings of an explicit run to steady state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExplicitRun {
    /// Time step (s); must not exceed [`ConductanceNetwork::stable_timestep`].
    pub dt: f64,
    /// Steady when |Q_hot − Q_cold| ≤ tolerance · |Q_hot| (LAMMPS's `fix halt` test in
    /// `in.heat_chain.lmp`).
    pub tolerance: f64,
    /// Test the flux balance every this many steps (1 = every step).
    pub check_every: usize,
    /// Give up after this many steps.
    pub max_steps: usize,
}

/// The end of a transient (explicit or implicit) run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientResult {
    /// Steps taken until the flux balance held.
    pub steps: usize,
    /// Heat flow out of the hot group (W) at the last step.
    pub heat_out_of_hot: f64,
    /// Heat flow into the cold group (W) at the last step.
    pub heat_into_cold: f64,
}

impl TransientResult {
    /// The result at `step` if the end fluxes balance: |Q_hot − Q_cold| ≤ tolerance · |Q_hot|.
    pub fn balanced(
        step: usize,
        heat_out_of_hot: f64,
        heat_into_cold: f64,
        tolerance: f64,
    ) -> Option<TransientResult> {
        ((heat_out_of_hot - heat_into_cold).abs() <= tolerance * heat_out_of_hot.abs()).then_some(
            TransientResult {
                steps: step,
                heat_out_of_hot,
                heat_into_cold,
            },
        )
    }

    /// Steady heat flow estimate (W): the mean of the two end fluxes.
    pub fn heat_flow(&self) -> f64 {
        0.5 * (self.heat_out_of_hot + self.heat_into_cold)
    }
}

/// Steps `temperature` explicitly until the heat leaving the `hot` particles and the heat entering
/// the `cold` particles balance (both groups are normally fixed). `observe(step, out_of_hot,
/// into_cold)` is called at every flux check, e.g. to record the approach to steady state.
#[allow(clippy::too_many_arguments)]
pub fn run_to_steady_state(
    network: &ConductanceNetwork,
    temperature: &mut [f64],
    capacity: &[f64],
    fixed: &[bool],
    hot: &[usize],
    cold: &[usize],
    run: &ExplicitRun,
    observe: &mut dyn FnMut(usize, f64, f64),
) -> Result<TransientResult, HeatError> {
    let limit = network.stable_timestep(capacity, fixed);
    if !(run.dt > 0.0 && run.dt <= limit) {
        return Err(HeatError::Input(format!(
            "explicit time step {:e} s is outside (0, {limit:e}] s, the stability limit \
             min C_i / Σ_j G_ij",
            run.dt
        )));
    }
    let mut q = vec![0.0; network.len()];
    let check_every = run.check_every.max(1);
    for step in 1..=run.max_steps {
        network.explicit_step(temperature, capacity, fixed, run.dt, &mut q);
        if step % check_every != 0 {
            continue;
        }
        let out_of_hot = -hot.iter().map(|&i| q[i]).sum::<f64>();
        let into_cold = cold.iter().map(|&i| q[i]).sum::<f64>();
        if !(out_of_hot.is_finite() && into_cold.is_finite()) {
            return Err(HeatError::Solver(format!(
                "explicit heat run diverged at step {step}"
            )));
        }
        observe(step, out_of_hot, into_cold);
        if let Some(done) = TransientResult::balanced(step, out_of_hot, into_cold, run.tolerance) {
            return Ok(done);
        }
    }
    Err(HeatError::Solver(format!(
        "explicit heat run did not reach steady state (flux balance {:e}) in {} steps: \
         raise max_steps, loosen the tolerance, or use the direct solve",
        run.tolerance, run.max_steps
    )))
}

/// Settings of an implicit (backward Euler) run to steady state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitRun {
    /// Time step (s), any positive value (backward Euler is unconditionally stable).
    pub dt: f64,
    /// Steady when |Q_hot − Q_cold| ≤ tolerance · |Q_hot|, as [`ExplicitRun::tolerance`].
    pub tolerance: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
}

/// Heat leaving the `hot` nodes and entering the `cold` nodes (W) at `temperature`.
pub fn end_fluxes(
    network: &ConductanceNetwork,
    temperature: &[f64],
    hot: &[usize],
    cold: &[usize],
) -> (f64, f64) {
    let into = |group: &[usize]| -> f64 {
        group
            .iter()
            .map(|&i| network.heat_flow_into(i, temperature))
            .sum()
    };
    (-into(hot), into(cold))
}

/// Steps `temperature` by backward Euler with `stepper` (one factorization of `network`, see
/// [`ImplicitStepper::new`]) until the heat leaving the `hot` nodes and entering the `cold` nodes
/// (`ends` = (hot, cold)) balance; `observe(step, out_of_hot, into_cold)` is called after every
/// step.
pub fn run_implicit_to_steady_state(
    stepper: &ImplicitStepper,
    network: &ConductanceNetwork,
    temperature: &mut [f64],
    (hot, cold): (&[usize], &[usize]),
    run: &ImplicitRun,
    observe: &mut dyn FnMut(usize, f64, f64),
) -> Result<TransientResult, HeatError> {
    for step in 1..=run.max_steps {
        stepper.step(temperature)?;
        let (out_of_hot, into_cold) = end_fluxes(network, temperature, hot, cold);
        observe(step, out_of_hot, into_cold);
        if let Some(done) = TransientResult::balanced(step, out_of_hot, into_cold, run.tolerance) {
            return Ok(done);
        }
    }
    Err(HeatError::Solver(format!(
        "implicit heat run did not reach steady state (flux balance {:e}) in {} steps of {:e} s: \
         use a larger time step or the direct solve",
        run.tolerance, run.max_steps, run.dt
    )))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn periodic_conductivity_of_a_cubic_lattice_and_a_series_ring() {
        // A simple cubic lattice of spacing a, one bond of g along each axis per node: the
        // fluctuation vanishes by symmetry and κ = g/a (one bond of length a per a² section).
        let (m, a, g) = (3usize, 2.0, 5.0);
        let index = |x: usize, y: usize, z: usize| (x % m) + m * ((y % m) + m * (z % m));
        let mut links = Vec::new();
        for x in 0..m {
            for y in 0..m {
                for z in 0..m {
                    let next = [index(x + 1, y, z), index(x, y + 1, z), index(x, y, z + 1)];
                    for (d, j) in next.into_iter().enumerate() {
                        let mut r = [0.0; 3];
                        r[d] = -a;
                        links.push(PeriodicLink {
                            i: index(x, y, z),
                            j,
                            g,
                            r,
                        });
                    }
                }
            }
        }
        let volume = (m as f64 * a).powi(3);
        let (kappa, _) = periodic_conductivity(m * m * m, &links, volume, 0).unwrap();
        assert!((kappa[0] - g / a).abs() < 1e-12 * g / a, "{kappa:?}");
        assert!(kappa[1].abs() < 1e-12 && kappa[2].abs() < 1e-12);
        // A periodic ring of two conductances in series, g1 and g2 over a period 2a in a
        // section A: κ = (2a/A) g1 g2/(g1 + g2); the fluctuation carries the difference.
        let (g1, g2, section) = (1.0, 3.0, 4.0);
        let ring = [
            PeriodicLink {
                i: 0,
                j: 1,
                g: g1,
                r: [-a, 0.0, 0.0],
            },
            PeriodicLink {
                i: 1,
                j: 0,
                g: g2,
                r: [-a, 0.0, 0.0],
            },
        ];
        let (kappa, _) = periodic_conductivity(2, &ring, 2.0 * a * section, 0).unwrap();
        let exact = 2.0 * a / section * g1 * g2 / (g1 + g2);
        assert!(
            (kappa[0] - exact).abs() < 1e-12 * exact,
            "{kappa:?} vs {exact}"
        );
    }

    /// A chain of `n` particles with equal links `g`, ends held at 1 and 0.
    pub(crate) fn chain(n: usize, g: f64) -> (ConductanceNetwork, Vec<f64>, Vec<bool>) {
        let links: Vec<Link> = (0..n - 1).map(|i| Link { i, j: i + 1, g }).collect();
        let mut t = vec![0.0; n];
        t[0] = 1.0;
        let mut fixed = vec![false; n];
        fixed[0] = true;
        fixed[n - 1] = true;
        (ConductanceNetwork::new(n, &links).unwrap(), t, fixed)
    }

    /// An explicit run of a chain from its first to its last particle.
    pub(crate) fn run_chain(
        net: &ConductanceNetwork,
        t: &mut [f64],
        capacity: &[f64],
        fixed: &[bool],
        run: &ExplicitRun,
    ) -> Result<TransientResult, HeatError> {
        let last = t.len() - 1;
        run_to_steady_state(
            net,
            t,
            capacity,
            fixed,
            &[0],
            &[last],
            run,
            &mut |_, _, _| {},
        )
    }

    #[test]
    fn rod_conductance_follows_constant_volume_law() {
        // k π r0² / l0 at rest; stretched by 1 % the conductance falls by 1/1.01².
        let khat = 5.4 * std::f64::consts::PI * 2.6e-6f64.powi(2);
        let g0 = rod_conductance(khat, 5.2e-6, 5.2e-6);
        assert!((g0 - khat / 5.2e-6).abs() < 1e-15 * g0);
        let g = rod_conductance(khat, 5.2e-6, 5.2e-6 * 1.01);
        assert!((g / g0 - 1.0 / 1.01f64.powi(2)).abs() < 1e-14);
    }

    #[test]
    fn steady_chain_is_linear_and_conserves_flux() {
        let (net, mut t, fixed) = chain(11, 2.0);
        let floating = net.steady_state(&mut t, &[1.0; 11], &fixed).unwrap();
        assert_eq!(floating, 0);
        for (i, ti) in t.iter().enumerate() {
            assert!((ti - (1.0 - i as f64 / 10.0)).abs() < 1e-13, "{i}: {ti}");
        }
        let mut q = vec![0.0; 11];
        net.heat_flow(&t, &mut q);
        assert!((-q[0] - 0.2).abs() < 1e-13 && (q[10] - 0.2).abs() < 1e-13);
        assert!(q[1..10].iter().all(|qi| qi.abs() < 1e-13));
    }

    #[test]
    fn floating_piece_takes_its_mean_temperature() {
        // 0–1–2 anchored chain, 3–4 isolated pair with capacities 1 and 3.
        let links = [
            Link { i: 0, j: 1, g: 1.0 },
            Link { i: 1, j: 2, g: 1.0 },
            Link { i: 3, j: 4, g: 1.0 },
        ];
        let net = ConductanceNetwork::new(5, &links).unwrap();
        let mut t = vec![1.0, 0.0, 0.0, 2.0, 6.0];
        let fixed = [true, false, true, false, false];
        let floating = net
            .steady_state(&mut t, &[1.0, 1.0, 1.0, 1.0, 3.0], &fixed)
            .unwrap();
        assert_eq!(floating, 2);
        assert!((t[1] - 0.5).abs() < 1e-14);
        assert!((t[3] - 5.0).abs() < 1e-14 && (t[4] - 5.0).abs() < 1e-14);
        // The pair touching the held node 2 through a link of round-off (1 + 1e-20 = 1: the
        // Cholesky of the pair's block would meet a zero pivot) or of zero conductance floats
        // as before: the link is left out.
        for g in [1e-20, 0.0] {
            let mut touching = links.to_vec();
            touching.push(Link { i: 2, j: 3, g });
            let net = ConductanceNetwork::new(5, &touching).unwrap();
            let mut t = vec![1.0, 0.0, 0.0, 2.0, 6.0];
            let floating = net
                .steady_state(&mut t, &[1.0, 1.0, 1.0, 1.0, 3.0], &fixed)
                .unwrap();
            assert_eq!(floating, 2, "g = {g}");
            assert!((t[3] - 5.0).abs() < 1e-14 && (t[4] - 5.0).abs() < 1e-14);
        }
    }

    #[test]
    fn stable_timestep_is_stable_and_larger_steps_are_refused() {
        let (net, mut t, fixed) = chain(21, 1.0);
        let capacity = vec![2.0; 21];
        let dt = net.stable_timestep(&capacity, &fixed);
        assert!((dt - 1.0).abs() < 1e-15); // C / (2 G)
        let run = ExplicitRun {
            dt,
            tolerance: 1e-8,
            check_every: 1,
            max_steps: 1_000_000,
        };
        let r = run_chain(&net, &mut t, &capacity, &fixed, &run).unwrap();
        assert!((r.heat_flow() - 0.05).abs() < 1e-8 * 0.05, "{r:?}");
        let too_big = ExplicitRun {
            dt: 1.01 * dt,
            ..run
        };
        let e = run_chain(&net, &mut t, &capacity, &fixed, &too_big);
        assert!(matches!(e, Err(HeatError::Input(_))));
    }

    /// The Gershgorin step is within 2× of the true limit: at 2.1 Δt_max a long chain blows up.
    #[test]
    fn twice_the_stable_step_diverges() {
        let (net, mut t, fixed) = chain(101, 1.0);
        let capacity = vec![1.0; 101];
        let dt = 2.1 * net.stable_timestep(&capacity, &fixed);
        let mut q = vec![0.0; 101];
        for _ in 0..2000 {
            net.explicit_step(&mut t, &capacity, &fixed, dt, &mut q);
        }
        assert!(
            t.iter().any(|ti| ti.is_nan() || ti.abs() >= 1e6),
            "{:?}",
            &t[..5]
        );
    }

    /// Above the parallel threshold, one thread and two threads give bit-identical temperatures.
    #[test]
    fn explicit_steps_do_not_depend_on_thread_count() {
        let n = 3 * PARALLEL_MIN_PARTICLES;
        let (net, t0, fixed) = chain(n, 1.0);
        let capacity: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
        let dt = 0.5 * net.stable_timestep(&capacity, &fixed);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut t, mut q) = (t0.clone(), vec![0.0; n]);
                for _ in 0..50 {
                    net.explicit_step(&mut t, &capacity, &fixed, dt, &mut q);
                }
                t
            })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn bad_links_are_refused() {
        assert!(ConductanceNetwork::new(2, &[Link { i: 0, j: 2, g: 1.0 }]).is_err());
        assert!(ConductanceNetwork::new(
            2,
            &[Link {
                i: 0,
                j: 1,
                g: f64::NAN
            }]
        )
        .is_err());
    }

    /// Backward Euler on one free node between two held ones: T¹ = (C/Δt T⁰ + G T_hot) /
    /// (C/Δt + 2G), by hand.
    #[test]
    fn implicit_step_matches_the_hand_update() {
        let (net, mut t, fixed) = chain(3, 2.0);
        let (c, dt) = (3.0, 0.5);
        let stepper = ImplicitStepper::new(&net, &t, &[c; 3], &fixed, dt).unwrap();
        stepper.step(&mut t).unwrap();
        let expected = (c / dt * 0.0 + 2.0 * 1.0) / (c / dt + 4.0);
        assert!((t[1] - expected).abs() < 1e-15, "{}", t[1]);
    }

    /// Implicit runs reach the direct steady state, with any time step (no stability limit),
    /// and their time to steady state approaches the explicit one as Δt → 0.
    #[test]
    fn implicit_run_reaches_the_direct_steady_state() {
        let (net, t0, fixed) = chain(21, 1.0);
        let capacity = vec![2.0; 21];
        let limit = net.stable_timestep(&capacity, &fixed);
        let run_implicit = |dt: f64| {
            let mut t = t0.clone();
            let run = ImplicitRun {
                dt,
                tolerance: 1e-8,
                max_steps: 1_000_000,
            };
            let stepper = ImplicitStepper::new(&net, &t, &capacity, &fixed, dt).unwrap();
            let r = run_implicit_to_steady_state(
                &stepper,
                &net,
                &mut t,
                (&[0], &[20]),
                &run,
                &mut |_, _, _| {},
            )
            .unwrap();
            (r.heat_flow(), r.steps as f64 * dt)
        };
        for dt in [0.1 * limit, 10.0 * limit, 1000.0 * limit] {
            let (q, _) = run_implicit(dt);
            assert!((q - 0.05).abs() < 1e-8 * 0.05, "dt {dt}: {q}");
        }
        let mut t = t0.clone();
        let explicit = run_to_steady_state(
            &net,
            &mut t,
            &capacity,
            &fixed,
            &[0],
            &[20],
            &ExplicitRun {
                dt: 0.1 * limit,
                tolerance: 1e-8,
                check_every: 1,
                max_steps: 1_000_000,
            },
            &mut |_, _, _| {},
        )
        .unwrap();
        let t_explicit = explicit.steps as f64 * 0.1 * limit;
        let (_, t_implicit) = run_implicit(0.1 * limit);
        assert!(
            (t_implicit / t_explicit - 1.0).abs() < 0.05,
            "{t_implicit} vs {t_explicit}"
        );
    }
}
