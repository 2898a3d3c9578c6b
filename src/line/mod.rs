//! Fibers as geometrically exact beams, solved implicitly.

// Contact and friction (helper `contact`).
pub mod broad_phase;
pub mod contact;
pub mod contact_assembly;
pub mod dual;
pub mod friction;
pub mod obstacle;
