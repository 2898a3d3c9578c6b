//! The line (beam) representation: fibers as geometrically exact rods, solved implicitly.

pub mod beam;
pub mod jet;
