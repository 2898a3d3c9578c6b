//! Conversion of a fiber set (with its materials) into a representation: beams, bonded particle
//! chains, and the LAMMPS data file and input script of the particle model.

pub mod export_lammps;
pub mod infused_model;
pub mod network;
pub mod particle_model;
pub mod to_line;
pub mod to_particle;
