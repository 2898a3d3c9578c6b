//! The bridge: the shared fiber geometry, its generators, its conversion into the line or the
//! particle representation, and the studies that work on both.

pub mod geometry;
pub mod particle_model;
pub mod particle_tests;
pub mod report;
pub mod to_particle;
