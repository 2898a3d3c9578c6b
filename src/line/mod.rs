//! Fibers as geometrically exact beams, solved implicitly.

// Contact and friction (helper `contact`).
pub mod contact;
pub mod dual;
