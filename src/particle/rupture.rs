//! Bond rupture: the break value B of a bond from its loads, and LAMMPS's smoothing factor.
//!
//! - Seed criterion (`max`): B = max{0, F_r/F_rc, |F_s|/F_sc, |T_b|/T_bc, |T_t|/T_tc, T/T_c},
//!   T the hotter end's temperature (K).
//! - LAMMPS criterion (`additive`): B = max(0, F_r/F_rc + |F_s|/F_sc + |T_b|/T_bc + |T_t|/T_tc),
//!   F_r signed, so compression lowers B.
//!
//! A bond breaks when B > 1 (seed) or B ≥ 1 (LAMMPS); with smoothing every bond load is scaled
//! by w = 1 − B⁴, so a smoothed tension test peaks at B = 5^(−1/4), F = 0.535 F_rc.

use super::bond::BondMeasures;
use serde::{Deserialize, Serialize};

/// Which break value is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RuptureCriterion {
    /// The seeds' criterion: the largest ratio (temperature included) exceeds 1.
    #[default]
    Max,
    /// LAMMPS bpm/rotational: the sum of the four mechanical ratios reaches 1.
    Additive,
}

/// Critical loads of a bond; `f64::INFINITY` switches a term off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalLoads {
    /// F_rc (N).
    pub normal_force: f64,
    /// F_sc (N).
    pub shear_force: f64,
    /// T_bc (N·m).
    pub bending_torque: f64,
    /// T_tc (N·m).
    pub twisting_torque: f64,
    /// T_c (K).
    pub temperature: f64,
}

impl CriticalLoads {
    pub const UNBREAKABLE: CriticalLoads = CriticalLoads {
        normal_force: f64::INFINITY,
        shear_force: f64::INFINITY,
        bending_torque: f64::INFINITY,
        twisting_torque: f64::INFINITY,
        temperature: f64::INFINITY,
    };
}

/// Which load broke a bond (the largest ratio).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RuptureMode {
    Normal,
    Shear,
    Bending,
    Twisting,
    Temperature,
}

/// The ratios F_r/F_rc, |F_s|/F_sc, |T_b|/T_bc, |T_t|/T_tc, T/T_c with their modes.
#[inline(always)]
fn ratios(m: &BondMeasures, c: &CriticalLoads, temperature: f64) -> [(f64, RuptureMode); 5] {
    [
        (m.normal_force / c.normal_force, RuptureMode::Normal),
        (m.shear_force / c.shear_force, RuptureMode::Shear),
        (m.bending_torque / c.bending_torque, RuptureMode::Bending),
        (m.twisting_torque / c.twisting_torque, RuptureMode::Twisting),
        (temperature / c.temperature, RuptureMode::Temperature),
    ]
}

/// The break value B (≥ 0). `temperature` is the hotter end's T (K); only the `max`
/// criterion reads it.
#[inline(always)]
pub fn break_value(
    m: &BondMeasures,
    c: &CriticalLoads,
    criterion: RuptureCriterion,
    temperature: f64,
) -> f64 {
    let b = match criterion {
        RuptureCriterion::Max => {
            ratios(m, c, temperature)
                .iter()
                .fold(
                    f64::NEG_INFINITY,
                    |largest, &(r, _)| if r > largest { r } else { largest },
                )
        }
        RuptureCriterion::Additive => {
            m.normal_force / c.normal_force
                + m.shear_force / c.shear_force
                + m.bending_torque / c.bending_torque
                + m.twisting_torque / c.twisting_torque
        }
    };
    b.max(0.0)
}

/// The mode of a breaking bond: the load (or temperature) with the largest ratio to its
/// critical value (the first of normal, shear, bending, twisting, temperature on a tie).
pub fn break_mode(m: &BondMeasures, c: &CriticalLoads, temperature: f64) -> RuptureMode {
    let (mut largest, mut mode) = (f64::NEG_INFINITY, RuptureMode::Normal);
    for (ratio, which) in ratios(m, c, temperature) {
        if ratio > largest {
            largest = ratio;
            mode = which;
        }
    }
    mode
}

/// Whether a bond with break value `b` breaks under `criterion`.
#[inline(always)]
pub fn breaks(b: f64, criterion: RuptureCriterion) -> bool {
    match criterion {
        RuptureCriterion::Max => b > 1.0,
        RuptureCriterion::Additive => b >= 1.0,
    }
}

/// LAMMPS smoothing factor w = 1 − B⁴.
#[inline(always)]
pub fn smoothing_factor(b: f64) -> f64 {
    1.0 - b.powi(4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn criteria_differ_as_documented() {
        let m = BondMeasures {
            normal_force: -5.0,
            shear_force: 3.0,
            bending_torque: 0.0,
            twisting_torque: 0.0,
            energy: 0.0,
        };
        let c = CriticalLoads {
            normal_force: 10.0,
            shear_force: 4.0,
            ..CriticalLoads::UNBREAKABLE
        };
        let b = break_value(&m, &c, RuptureCriterion::Max, 300.0);
        assert!((b - 0.75).abs() < 1e-15 && break_mode(&m, &c, 300.0) == RuptureMode::Shear);
        // Compression hides shear in the additive criterion.
        let b = break_value(&m, &c, RuptureCriterion::Additive, 300.0);
        assert!((b - 0.25).abs() < 1e-15);
        // Temperature alone breaks a bond under the seed criterion.
        let hot = CriticalLoads {
            temperature: 250.0,
            ..c
        };
        let b = break_value(&m, &hot, RuptureCriterion::Max, 300.0);
        assert!(breaks(b, RuptureCriterion::Max));
        assert_eq!(break_mode(&m, &hot, 300.0), RuptureMode::Temperature);
    }

    #[test]
    fn smoothed_tension_peaks_at_0_535_frc() {
        // F = F_rc B (1 − B⁴): scan B finely.
        let peak = (0..=100_000)
            .map(|k| {
                let b = k as f64 / 100_000.0;
                b * smoothing_factor(b)
            })
            .fold(0.0, f64::max);
        assert!((peak - 0.8 * 5f64.powf(-0.25)).abs() < 1e-9, "{peak}");
        assert!((peak - 0.535).abs() < 5e-4);
    }
}
