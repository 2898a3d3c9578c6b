//! The bridge: the shared fiber geometry, the case file, the conversion into the line or the
//! particle representation, and the studies that work on both. Floors, each importing only the
//! ones before it:
//!
//! 0. [`memory`]: memory estimates per representation and the machine's available memory;
//!    [`connectivity`]: which pieces of a body a recession front cuts off (plain graphs);
//! 1. [`output`]: what a study hands back (summary, history) and the writers of result files;
//! 2. [`geometry`]: fiber sets, their generators (straight fibers, yarns) and checks;
//! 3. [`case`]: the case file's shared tables (the `[test]` table is read by its study);
//! 4. [`convert`]: fibers + materials → beam model, particle model, LAMMPS deck;
//! 5. [`study`]: one file per test kind and the registry;
//! 6. [`bench`]: the benchmark drivers;
//! 7. [`compare`]: one case run as lines and as particles, side by side.

pub mod bench;
pub mod case;
pub mod compare;
pub mod connectivity;
pub mod convert;
pub mod geometry;
pub mod memory;
pub mod output;
pub mod study;
