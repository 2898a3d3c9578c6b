//! fibermech: thermomechanics of fibers, yarns and woven materials.
//!
//! - [`line`]: fibers as geometrically exact beams, solved implicitly (Newton on a sparse tangent).
//! - [`particle`]: fibers as chains of bonded spheres (bonded particle model), explicit dynamics.
//! - [`bridge`]: the shared fiber geometry, its conversion into either representation, and the
//!   studies that work on both (the case file is `bridge::case`).
//! - [`math`]: the numerical vocabulary of every layer (automatic differentiation, small
//!   vectors and quaternions, quadrature).
//! - [`material`]: materials and fiber sections.
//! - [`conduction`]: the heat-conduction network (conductance Laplacian, explicit and implicit
//!   steps, direct steady state) that both representations build.

pub mod bridge;
pub mod cli;
pub mod conduction;
pub mod line;
pub mod material;
pub mod math;
pub mod particle;
