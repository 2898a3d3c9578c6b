//! The benchmark drivers behind `fibermech bench` (figures in BENCHMARKS.md).

pub mod heat;
pub mod line;
pub mod particle;
pub mod yarn;
