//! The line (beam) representation: fibers as geometrically exact rods, solved implicitly.

pub mod assembly;
pub mod beam;
pub mod bench;
pub mod damage;
pub mod elastica;
pub mod model;
pub mod solver;
pub mod sparse;

// Contact and friction.
pub mod broad_phase;
pub mod contact;
pub mod contact_assembly;
pub mod friction;
pub mod interaction;
pub mod obstacle;
