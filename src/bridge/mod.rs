//! The bridge: the shared fiber geometry, its generators, its conversion into the line or the
//! particle representation, and the studies that work on both.

pub mod conductivity;
pub mod contact_tests;
pub mod export_lammps;
pub mod geometry;
pub mod line_tests;
pub mod output;
pub mod overlap;
pub mod packing;
pub mod particle_model;
pub mod particle_tests;
pub mod report;
pub mod study;
pub mod to_line;
pub mod to_particle;
pub mod yarn;
pub mod yarn_tests;
