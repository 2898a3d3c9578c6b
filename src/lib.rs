pub mod bridge;
pub mod line;
pub mod particle;
