//! The failure laws of a segment: the cohesive (crack-band) softening envelope, bilinear or
//! exponential, and the brittle critical-force criterion (see the module doc of
//! [`super`] for the equations).

use crate::material::Material;

/// A segment too long for the crack band of its cohesive law (l_e ≥ 2 E G_f / σ₀²); the message
/// gives the limit and the keys that lift it.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "a segment of {band_length:.4e} m is too long for the crack band: with onset strain \
     {onset_strain} (strength {strength:.4e} Pa) and fracture energy {fracture_energy} J/m^2 \
     segments must be shorter than 2 E G_f / sigma0^2 = {limit:.4e} m; raise \
     `damage.fracture_energy` above {needed_fracture_energy:.4e} J/m^2 or use more segments \
     (`geometry.segments` or `geometry.segment_length`)"
)]
pub struct BandTooLong {
    pub band_length: f64,
    pub onset_strain: f64,
    pub strength: f64,
    pub fracture_energy: f64,
    pub limit: f64,
    pub needed_fracture_energy: f64,
}

/// The exponential law is cut where σ/σ₀ has fallen to this.
const EXPONENTIAL_CUT: f64 = 1e-6;

/// Shape of the cohesive softening branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Softening {
    Bilinear,
    Exponential,
}

/// Failure law of a fiber (material and section constants included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureLaw {
    /// Cohesive softening with onset strain ε₀ (−) and fracture energy G_f (J/m²).
    Cohesive {
        softening: Softening,
        onset_strain: f64,
        fracture_energy: f64,
    },
    /// Brittle break at B ≥ 1: critical axial force N_c (N), bending moment M_bc and twisting
    /// moment M_tc (N·m); `f64::INFINITY` disables a mode.
    CriticalForce {
        axial_force: f64,
        bending_moment: f64,
        twist_moment: f64,
    },
}

/// The cohesive envelope of one segment (crack band of length l_e); E is the fiber material's
/// (the `material` argument of the methods).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CohesiveLaw {
    pub softening: Softening,
    /// ε₀ (−).
    pub onset_strain: f64,
    /// Bilinear: ε_f, the strain where σ = 0; exponential: ε_s, the decay strain (−).
    pub softening_strain: f64,
    /// G_f / l_e (J/m³): the dissipation density of a complete break.
    pub break_density: f64,
}

impl CohesiveLaw {
    /// The law of a band of length `band_length` (m); an error (the limit on l_e) when the band is
    /// too long for G_f: l_e must be < 2 E G_f / σ₀².
    pub fn new(
        softening: Softening,
        material: &Material,
        onset_strain: f64,
        fracture_energy: f64,
        band_length: f64,
    ) -> Result<CohesiveLaw, BandTooLong> {
        let youngs_modulus = material.youngs_modulus;
        let strength = youngs_modulus * onset_strain;
        let limit = 2.0 * youngs_modulus * fracture_energy / (strength * strength);
        if band_length >= limit {
            return Err(BandTooLong {
                band_length,
                onset_strain,
                strength,
                fracture_energy,
                limit,
                needed_fracture_energy: band_length * strength * strength / (2.0 * youngs_modulus),
            });
        }
        let softening_strain = match softening {
            Softening::Bilinear => 2.0 * fracture_energy / (strength * band_length),
            Softening::Exponential => {
                fracture_energy / (strength * band_length) - 0.5 * onset_strain
            }
        };
        Ok(CohesiveLaw {
            softening,
            onset_strain,
            softening_strain,
            break_density: fracture_energy / band_length,
        })
    }

    fn strength(&self, material: &Material) -> f64 {
        material.youngs_modulus * self.onset_strain
    }

    /// History strain at which the segment is cut.
    pub fn cut_strain(&self) -> f64 {
        match self.softening {
            Softening::Bilinear => self.softening_strain,
            Softening::Exponential => {
                self.onset_strain - self.softening_strain * EXPONENTIAL_CUT.ln()
            }
        }
    }

    /// Stress on the envelope σ(κ) (Pa).
    pub fn stress(&self, material: &Material, kappa: f64) -> f64 {
        let (e0, s0) = (self.onset_strain, self.strength(material));
        if kappa <= e0 {
            return material.youngs_modulus * kappa;
        }
        if kappa >= self.cut_strain() {
            return 0.0;
        }
        match self.softening {
            Softening::Bilinear => {
                s0 * (self.softening_strain - kappa) / (self.softening_strain - e0)
            }
            Softening::Exponential => s0 * (-(kappa - e0) / self.softening_strain).exp(),
        }
    }

    /// D(κ) = 1 − σ(κ)/(E κ).
    pub fn damage(&self, material: &Material, kappa: f64) -> f64 {
        if kappa <= self.onset_strain {
            0.0
        } else {
            1.0 - self.stress(material, kappa) / (material.youngs_modulus * kappa)
        }
    }

    /// g(κ) = ∫₀^κ σ dε − ½ σ(κ) κ (J/m³); G_f / l_e once cut.
    pub fn dissipation_density(&self, material: &Material, kappa: f64) -> f64 {
        let (e0, s0) = (self.onset_strain, self.strength(material));
        if kappa <= e0 {
            return 0.0;
        }
        if kappa >= self.cut_strain() {
            return self.break_density;
        }
        let softening_area = match self.softening {
            Softening::Bilinear => {
                let span = self.softening_strain - e0;
                0.5 * s0 / span * (span * span - (self.softening_strain - kappa).powi(2))
            }
            Softening::Exponential => {
                s0 * self.softening_strain * (1.0 - (-(kappa - e0) / self.softening_strain).exp())
            }
        };
        0.5 * s0 * e0 + softening_area - 0.5 * self.stress(material, kappa) * kappa
    }
}

/// The failure law of one segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum SegmentLaw {
    Cohesive(CohesiveLaw),
    Critical {
        axial_force: f64,
        bending_moment: f64,
        twist_moment: f64,
    },
}
