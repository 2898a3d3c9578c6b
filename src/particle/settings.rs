//! The `[particle]` table of a case file: resolution, bond and contact models, time step,
//! damping and the static-equilibrium tolerance. Every key is optional; the defaults run a
//! line-model case file unchanged.

use super::rupture::RuptureCriterion;
use super::system::BondLaw;
use serde::{Deserialize, Serialize};

/// An out-of-range `[particle]` setting; the message names the key and the admissible range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error("`particle.{key}` must be a finite number > 0 (SI units), got {value}")]
    NotPositive { key: &'static str, value: f64 },
    #[error("`particle.{key}` must be a finite number ≥ 0, got {value}")]
    Negative { key: &'static str, value: f64 },
    #[error("`particle.max_relaxation_steps` must be at least 1")]
    NoRelaxationSteps,
    #[error("`particle.contact.poisson_ratio` must lie in (−1, 0.5), got {0}")]
    PoissonRatio(f64),
    #[error("`particle.contact.restitution` must lie in [0, 1], got {0}")]
    Restitution(f64),
    #[error(
        "`particle.contact.{key}` is not used with `particle.contact.damping = \"{damping}\"`{hint}"
    )]
    NotForDamping {
        key: &'static str,
        damping: &'static str,
        hint: &'static str,
    },
    #[error("`particle.contact.damping = \"tsuji\"` needs `particle.contact.restitution` (e, 0 ≤ e ≤ 1)")]
    NoRestitution,
}

/// `[particle]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParticleSettings {
    /// Sphere spacing l₀ along the fiber (m). Default: the centreline's own segment length
    /// (one sphere per line-model node; coarse-grained lumped spheres).
    pub sphere_spacing: Option<f64>,
    /// Sphere diameter (m) for contacts and inertia. Default: the fiber diameter 2r.
    pub sphere_diameter: Option<f64>,
    /// `rotational` (bpm/rotational: stretch, shear, bend, twist) or `spring` (bpm/spring).
    pub bond_model: BondLaw,
    /// Bond damping ratio ζ (−): γ_n = 2ζ√(k_r m*), γ_s = 2ζ√(k_s m*),
    /// γ_r = 4ζ√(k_b I*)/l₀, γ_t = 4ζ√(k_t I*).
    pub bond_damping_ratio: f64,
    /// Bond rupture.
    pub rupture: RuptureSettings,
    /// Contacts between non-bonded spheres.
    pub contact: ContactSettings,
    /// Time step Δt (s) of dynamic runs. Default: 0.5 × the stable estimate.
    pub timestep: Option<f64>,
    /// Viscous damping c (1/s) of dynamic runs: F −= c m v, T −= c I ω.
    pub damping: f64,
    /// Static equilibrium: the largest free residual force ≤ tolerance × the load scale (and
    /// the residual torque ≤ tolerance × load scale × l₀).
    pub equilibrium_tolerance: f64,
    /// Relaxation steps per load step before the solve is declared diverged.
    pub max_relaxation_steps: usize,
}

impl Default for ParticleSettings {
    fn default() -> Self {
        ParticleSettings {
            sphere_spacing: None,
            sphere_diameter: None,
            bond_model: BondLaw::Rotational,
            bond_damping_ratio: 0.0,
            rupture: RuptureSettings::default(),
            contact: ContactSettings::default(),
            timestep: None,
            damping: 0.0,
            equilibrium_tolerance: 1e-8,
            max_relaxation_steps: 2_000_000,
        }
    }
}

/// `[particle.rupture]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuptureSettings {
    /// Bonds break (needs critical loads: the material's `tensile_strength` or the keys below).
    pub enabled: bool,
    /// `max` (seeds: largest ratio > 1) or `additive` (LAMMPS: sum of ratios ≥ 1).
    pub criterion: RuptureCriterion,
    /// LAMMPS smoothing w = 1 − B⁴ on every bond load.
    pub smoothing: bool,
    /// F_rc (N); default σ_c A from the material's `tensile_strength`.
    pub normal_force: Option<f64>,
    /// F_sc (N); default F_rc.
    pub shear_force: Option<f64>,
    /// T_bc (N·m); default σ_c I / r (the bending moment at which the surface reaches σ_c).
    pub bending_torque: Option<f64>,
    /// T_tc (N·m); default σ_c J / r.
    pub twisting_torque: Option<f64>,
    /// T_c (K), the temperature at which a bond fails; default none.
    pub temperature: Option<f64>,
}

impl Default for RuptureSettings {
    fn default() -> Self {
        RuptureSettings {
            enabled: false,
            criterion: RuptureCriterion::Max,
            smoothing: false,
            normal_force: None,
            shear_force: None,
            bending_torque: None,
            twisting_torque: None,
            temperature: None,
        }
    }
}

/// Contact normal spring of `[particle.contact]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ContactModel {
    #[default]
    None,
    Hooke,
    Hertz,
}

/// Normal damping model of `[particle.contact]` (`damping`): Silbert's (LAMMPS's classic
/// `gran/*/history`) or one of LAMMPS `pair granular`'s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactDamping {
    #[default]
    Silbert,
    Velocity,
    MassVelocity,
    Viscoelastic,
    Tsuji,
}

impl ContactDamping {
    pub fn model(self) -> super::granular::Damping {
        use super::granular::Damping;
        match self {
            ContactDamping::Silbert => Damping::Silbert,
            ContactDamping::Velocity => Damping::Velocity,
            ContactDamping::MassVelocity => Damping::MassVelocity,
            ContactDamping::Viscoelastic => Damping::Viscoelastic,
            ContactDamping::Tsuji => Damping::Tsuji,
        }
    }
}

/// `[particle.contact]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSettings {
    /// `none`, `hooke` or `hertz`.
    pub model: ContactModel,
    /// k_n: N/m (hooke) or Pa (hertz). Default: hertz 4/3 E* with E* = E/(2(1 − ν²)); hooke
    /// the Hertz tangent at 1 % overlap, 0.2 E* R*.
    pub normal_stiffness: Option<f64>,
    /// k_t / k_n (−), Silbert et al.'s 2/7.
    pub tangential_stiffness_ratio: f64,
    /// Poisson ratio ν used by the default k_n.
    pub poisson_ratio: f64,
    /// Damping model: `silbert` (default), `velocity`, `mass_velocity`, `viscoelastic`, `tsuji`
    /// (LAMMPS `pair granular` `damping`).
    pub damping: ContactDamping,
    /// Silbert: γ_n (1/s), per unit effective mass. LAMMPS models: η_n0 — `velocity` N·s/m,
    /// `mass_velocity` 1/s, `viscoelastic` 1/(m·s); not used by `tsuji`.
    pub normal_damping: f64,
    /// Silbert only: γ_t (1/s); default γ_n / 2.
    pub tangential_damping: Option<f64>,
    /// LAMMPS models only: x_γt, η_t = x_γt η_n (default 1).
    pub tangential_damping_ratio: Option<f64>,
    /// `tsuji` only: restitution coefficient e (−), α from Tsuji's fit.
    pub restitution: Option<f64>,
    /// LAMMPS `limit_damping`: no attractive normal force from damping. Default: true for
    /// Silbert (the classic behaviour), false for the LAMMPS models (LAMMPS's default).
    pub limit_damping: Option<bool>,
    /// Coulomb friction μ (−).
    pub friction: f64,
    /// Rolling friction μ_r (−).
    pub rolling_friction: f64,
    /// Work of adhesion w (J/m²), DMT cohesion.
    pub cohesion: f64,
    /// Chain neighbours along a fiber without contact (1 → 1-2 only, 3 → 1-2, 1-3, 1-4).
    pub excluded_neighbours: usize,
    /// Verlet skin as a fraction of the sphere diameter (−).
    pub skin: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            model: ContactModel::None,
            normal_stiffness: None,
            tangential_stiffness_ratio: 2.0 / 7.0,
            poisson_ratio: 0.3,
            damping: ContactDamping::Silbert,
            normal_damping: 0.0,
            tangential_damping: None,
            tangential_damping_ratio: None,
            restitution: None,
            limit_damping: None,
            friction: 0.5,
            rolling_friction: 0.0,
            cohesion: 0.0,
            excluded_neighbours: 3,
            skin: 0.2,
        }
    }
}

impl ParticleSettings {
    /// Checks ranges; the error names the key (`particle.…`) and the fix.
    pub fn check(&self) -> Result<(), SettingsError> {
        let positive = |key: &'static str, v: Option<f64>| match v {
            Some(value) if !(value.is_finite() && value > 0.0) => {
                Err(SettingsError::NotPositive { key, value })
            }
            _ => Ok(()),
        };
        let non_negative = |key: &'static str, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(SettingsError::Negative { key, value })
            }
        };
        positive("sphere_spacing", self.sphere_spacing)?;
        positive("sphere_diameter", self.sphere_diameter)?;
        positive("timestep", self.timestep)?;
        positive("equilibrium_tolerance", Some(self.equilibrium_tolerance))?;
        non_negative("bond_damping_ratio", self.bond_damping_ratio)?;
        non_negative("damping", self.damping)?;
        if self.max_relaxation_steps == 0 {
            return Err(SettingsError::NoRelaxationSteps);
        }
        let r = &self.rupture;
        positive("rupture.normal_force", r.normal_force)?;
        positive("rupture.shear_force", r.shear_force)?;
        positive("rupture.bending_torque", r.bending_torque)?;
        positive("rupture.twisting_torque", r.twisting_torque)?;
        positive("rupture.temperature", r.temperature)?;
        let c = &self.contact;
        positive("contact.normal_stiffness", c.normal_stiffness)?;
        if let Some(x) = c.tangential_damping {
            non_negative("contact.tangential_damping", x)?;
        }
        non_negative(
            "contact.tangential_stiffness_ratio",
            c.tangential_stiffness_ratio,
        )?;
        non_negative("contact.normal_damping", c.normal_damping)?;
        non_negative("contact.friction", c.friction)?;
        non_negative("contact.rolling_friction", c.rolling_friction)?;
        non_negative("contact.cohesion", c.cohesion)?;
        positive("contact.skin", Some(c.skin))?;
        if !(c.poisson_ratio > -1.0 && c.poisson_ratio < 0.5) {
            return Err(SettingsError::PoissonRatio(c.poisson_ratio));
        }
        if let Some(x) = c.tangential_damping_ratio {
            non_negative("contact.tangential_damping_ratio", x)?;
        }
        if let Some(e) = c.restitution {
            if !(0.0..=1.0).contains(&e) {
                return Err(SettingsError::Restitution(e));
            }
        }
        let damping = c.damping.model().name();
        let not_for = |key: &'static str, hint: &'static str| SettingsError::NotForDamping {
            key,
            damping,
            hint,
        };
        match c.damping {
            ContactDamping::Silbert => {
                if c.tangential_damping_ratio.is_some() {
                    return Err(not_for(
                        "tangential_damping_ratio",
                        " (Silbert damping takes `tangential_damping`, γ_t in 1/s)",
                    ));
                }
                if c.restitution.is_some() {
                    return Err(not_for(
                        "restitution",
                        " (only `damping = \"tsuji\"` uses it)",
                    ));
                }
            }
            _ => {
                if c.tangential_damping.is_some() {
                    return Err(not_for(
                        "tangential_damping",
                        " (the LAMMPS models take `tangential_damping_ratio`, η_t = x_γt η_n)",
                    ));
                }
                if c.cohesion != 0.0 {
                    return Err(not_for(
                        "cohesion",
                        " (only Silbert damping has DMT cohesion)",
                    ));
                }
                if c.rolling_friction != 0.0 {
                    return Err(not_for(
                        "rolling_friction",
                        " (only Silbert damping has rolling friction)",
                    ));
                }
                if c.damping == ContactDamping::Tsuji {
                    if c.restitution.is_none() {
                        return Err(SettingsError::NoRestitution);
                    }
                    if c.normal_damping != 0.0 {
                        return Err(not_for(
                            "normal_damping",
                            " (Tsuji damping follows from `restitution`)",
                        ));
                    }
                } else if c.restitution.is_some() {
                    return Err(not_for(
                        "restitution",
                        " (only `damping = \"tsuji\"` uses it)",
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ParticleSettings, String> {
        toml::from_str::<ParticleSettings>(text).map_err(|e| e.to_string())
    }

    #[test]
    fn damping_keys_parse_and_bad_values_name_the_key() {
        let s = parse("[contact]\nmodel = \"hertz\"\ndamping = \"tsuji\"\nrestitution = 0.5\n")
            .unwrap();
        assert_eq!(s.contact.damping, ContactDamping::Tsuji);
        assert_eq!(s.check(), Ok(()));
        let s = parse("[contact]\ndamping = \"mass_velocity\"\nnormal_damping = 3.0\nlimit_damping = true\ntangential_damping_ratio = 0.5\n").unwrap();
        assert_eq!(s.check(), Ok(()));
        // Unknown variant: the message shows the key's line and lists the variants.
        let e = parse("[contact]\ndamping = \"dashpot\"\n").unwrap_err();
        for word in [
            "damping",
            "dashpot",
            "silbert",
            "velocity",
            "mass_velocity",
            "viscoelastic",
            "tsuji",
        ] {
            assert!(e.contains(word), "{word} missing in: {e}");
        }
        let check = |text: &str| parse(text).unwrap().check().unwrap_err().to_string();
        let e = check("[contact]\ndamping = \"tsuji\"\n");
        assert!(e.contains("particle.contact.restitution"), "{e}");
        let e = check("[contact]\ndamping = \"tsuji\"\nrestitution = 1.5\n");
        assert!(e.contains("particle.contact.restitution"), "{e}");
        let e = check("[contact]\ndamping = \"velocity\"\ntangential_damping = 2.0\n");
        assert!(e.contains("particle.contact.tangential_damping`"), "{e}");
        let e = check("[contact]\nrestitution = 0.5\n");
        assert!(e.contains("particle.contact.restitution"), "{e}");
        let e = check("[contact]\ndamping = \"viscoelastic\"\ncohesion = 0.1\n");
        assert!(e.contains("particle.contact.cohesion"), "{e}");
        let e = check("[contact]\ndamping = \"velocity\"\ntangential_damping_ratio = -1.0\n");
        assert!(
            e.contains("particle.contact.tangential_damping_ratio"),
            "{e}"
        );
    }
}
