//! The bridge: the shared fiber geometry, its generators, its conversion into the line or the
//! particle representation, and the studies that work on both.

pub mod conductivity;
pub mod geometry;
pub mod report;
pub mod to_particle;
