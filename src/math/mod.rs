//! Numerical vocabulary shared by every layer: forward-mode automatic differentiation, small
//! vectors and quaternions, quadrature rules. Depends on nothing else in the crate.

pub mod ad;
pub mod quadrature;
pub mod vector;
