//! The particle representation: fibers as chains of bonded spheres (bonded particle model,
//! LAMMPS `bpm/rotational`), granular contacts between spheres, explicit time integration and
//! damped relaxation to static equilibrium.

pub mod bond;
pub mod bond_rotational;
pub mod bond_spring;
pub mod cpu;
pub mod granular;
pub mod heat;
pub mod integrator;
pub mod neighbor;
pub mod periodic;
pub mod relax;
pub mod rupture;
pub mod settings;
pub mod state;
pub mod static_solve;
pub mod system;
pub mod wall;
