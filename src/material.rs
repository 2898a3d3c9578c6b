//! Materials and fiber sections: the constants every representation reads.
//!
//! A [`Material`] is the case file's `[[material]]` table (moduli, density, and the optional
//! thermal and strength data). A fiber's [`CircularSection`] gives the section properties of a
//! solid circle of radius r: A = π r², I = π r⁴/4 (bending), J = π r⁴/2 (polar, torsion).

use serde::{Deserialize, Serialize};

/// A material; the three moduli and density are required, the rest are needed only by the studies
/// that use them (heat, damage), which say so when they are missing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    /// E (Pa), axial Young's modulus.
    pub youngs_modulus: f64,
    /// G (Pa), shear modulus (torsion).
    pub shear_modulus: f64,
    /// ρ (kg/m³).
    pub density: f64,
    /// k (W/(m·K)), axial thermal conductivity.
    #[serde(default)]
    pub conductivity: Option<f64>,
    /// c_p (J/(kg·K)).
    #[serde(default)]
    pub heat_capacity: Option<f64>,
    /// Tensile strength σ_c (Pa).
    #[serde(default)]
    pub tensile_strength: Option<f64>,
    /// Strain to failure (−).
    #[serde(default)]
    pub strain_to_failure: Option<f64>,
}

impl Material {
    /// An elastic material with only the required constants (no thermal or strength data).
    pub fn elastic(name: &str, youngs_modulus: f64, shear_modulus: f64, density: f64) -> Material {
        Material {
            name: name.to_string(),
            youngs_modulus,
            shear_modulus,
            density,
            conductivity: None,
            heat_capacity: None,
            tensile_strength: None,
            strain_to_failure: None,
        }
    }
}

/// A solid circular fiber section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircularSection {
    /// Radius r (m).
    pub radius: f64,
}

impl CircularSection {
    /// A = π r².
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.radius.powi(2)
    }
    /// I = π r⁴ / 4.
    pub fn second_moment(&self) -> f64 {
        std::f64::consts::PI * self.radius.powi(4) / 4.0
    }
    /// J = π r⁴ / 2.
    pub fn polar_moment(&self) -> f64 {
        std::f64::consts::PI * self.radius.powi(4) / 2.0
    }
}
