//! Numerical vocabulary shared by every layer: forward-mode automatic differentiation, small
//! vectors and quaternions, quadrature rules, preconditioned conjugate gradients. Depends on nothing else in the crate.

pub mod ad;
pub mod cg;
pub mod quadrature;
pub mod vector;
