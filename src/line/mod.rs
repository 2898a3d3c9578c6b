//! The line (beam) representation: fibers as geometrically exact rods, solved implicitly.

pub mod assembly;
pub mod beam;
pub mod damage;
pub mod elastica;
pub mod heat;
pub mod model;
pub mod solver;
pub mod sparse;

pub mod contact;
