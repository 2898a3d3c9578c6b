//! Contact and friction between beam segments and with rigid obstacles: candidate pairs
//! ([`broad_phase`]), the segment–segment penalty law and its quadrature ([`segment_segment`]),
//! segment–obstacle contact ([`segment_obstacle`]), Coulomb friction with stick springs
//! ([`friction`]), their assembly into forces and tangent entries ([`assembly`]), and the contact
//! set a solver owns ([`interaction`]).

pub mod assembly;
pub mod broad_phase;
pub mod friction;
pub mod interaction;
pub mod segment_obstacle;
pub mod segment_segment;
