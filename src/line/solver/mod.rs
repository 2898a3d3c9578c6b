//! The implicit solver: quasi-static Newton–Raphson with load/displacement stepping, a line
//! search, convergence on both the residual-force and the energy norm, and automatic step cutting;
//! and an implicit dynamic step (Newmark, lumped mass, Rayleigh damping) on the same machinery.
//!
//! Static equilibrium at load factor λ: r(q) = ∇E(q) − λ F = 0 on the free DOFs, with constrained
//! DOFs held at q₀ + λ Δ. Newton: K δ = −r, K = ∇²E (sparse, factorized by faer), q ← q + α δ
//! with α from a backtracking line search on ‖r‖ and the potential Π = E − λ F·q.
//! Converged when ‖r‖ ≤ max(tol_f (‖λF‖ + ‖reactions‖), 1e-12 max EA) and
//! |δ·r| ≤ tol_e max(|δ₁·r₁|, E) (δ₁ the first correction of the step, E the elastic energy; or δ
//! at the round-off of the positions);
//! angular residuals are scaled by 1/l̄ (moment → force) in the norms.

pub mod dynamic;
pub mod loading;
pub mod newmark;
pub mod newton;
pub mod settings;
pub mod system;

pub use loading::{AxisPull, Loading};
pub use newmark::{axial_damping_power, AxialDashpot, Dynamics};
pub use settings::{NewtonSettings, SolveError, StepError, StepReport};
pub use system::{Checkpoint, Solver};
