//! `[test] kind = "infused_stiffness"`: the elastic moduli of an infused fiber geometry
//! (`[infusion]` with `through_axis`, issue 14 item 6) on its particle model
//! ([`infused_system`]: fiber chains, resin network, fiber–resin bonds) in the periodic box: no
//! grips, three static solves at the box strains ε e_j (`test.strain`, j = x, y, z: the
//! stiffness columns C_ij = σ_ii/ε of `resin_steps`), the compliance S = C⁻¹, the axial modulus
//! E_a = 1/S_aa along the fibers (`through_axis`), the transverse moduli E_t = 1/S_tt across
//! them (uniaxial stress: the other box strains free) and ν_a = −½ (S_ta + S_t'a)/S_aa.
//!
//! The resin bonds are calibrated on the dense bulk reference network of the resin
//! ([`calibrate_on`], `calibration.*`: E_r of the dense reference is the resin's E), the fiber
//! chains' axial modulus is the fiber's E (k_r = EA/l per bond, `bridge::convert::particle_model`).
//! The checks (summary keys):
//!
//! - **iso-strain (Voigt)** along the fibers: the box strain is every fiber's and the resin's,
//!   so E_V = Σ φ_i E_i + (1 − φ_f) E_r (φ_i = π r_i² ℓ_i / V_box, φ_f = Σ φ_i; exact for fibers
//!   and a resin of equal Poisson ratios; Hill, J. Mech. Phys. Solids 12, 199, 1964: the
//!   correction for unequal ones is O(φ(1 − φ)(ν_f − ν_r)²) and raises E).
//!   `axial_ratio_to_voigt` = E_a/E_V, and `resin_share_of_voigt` = (E_a − Σ φ_i E_i) /
//!   ((1 − φ_f) E_r), the resin's part alone (1 for a resin that is the dense resin to the
//!   fiber surface; the wall layer of the packing next to the fibers is looser);
//! - **transverse**: the Reuss (iso-stress) bound 1/E_R = Σ φ_i/E_i + (1 − φ_f)/E_r and the
//!   Voigt bound, `transverse_ratio_to_reuss` = E_t/E_R (Reuss ≤ E_t ≤ Voigt for a composite of
//!   the two continua; the chain fiber is a line of spheres, stiff across only through the
//!   fiber–resin bonds, so E_t can fall below E_R: the summary reports it, it is not forced);
//! - **interface**: `resin.fiber_bond_stiffness` → 0 leaves holes in the resin across the
//!   fibers (E_t falls), while the iso-strain E_a does not need the interface;
//! - **first breaks** (when a bond kind has a finite critical load: the resin bonds' F_c is
//!   calibrated when the resin has a tensile strength, and the interface's defaults to it or is
//!   `resin.fiber_bond_strength`): which kind breaks first under uniaxial stress along and
//!   across the fibers, and at what strain ([`first_breaks`]); nothing is broken.

use super::resin_steps::{calibrate_on, elastic_x, Calibration, Needs, NetworkModel, EXPORT_STRAIN};
use super::{check_strain, Study, TestKeys};
use crate::bridge::case::{Case, CaseError, Representation};
use crate::bridge::convert::export_lammps::{export_network, NetworkDeck};
use crate::bridge::convert::infused_model::{infused_system, BondKind, InfusedModel};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::math::vector::Vec3;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

/// The infused_stiffness keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfusedStiffness {
    /// Box strain of each of the three static solves (−; small: the moduli are the linear
    /// ones).
    pub strain: f64,
}

impl TestKeys for InfusedStiffness {
    const KIND: &'static str = "infused_stiffness";
    const TABLES: &'static [&'static str] = &["particle", "resin", "infusion"];
    const LOAD: &'static str = "test.strain";
}

impl Study for InfusedStiffness {
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError> {
        check_strain(path, "test.strain", self.strain)?;
        if self.strain <= 0.0 {
            return Err(CaseError::new(
                path,
                "test.strain",
                format!("must be > 0, got {}", self.strain),
            ));
        }
        if case.representation != Representation::Particle {
            return Err(CaseError::new(
                path,
                "representation",
                "the infused_stiffness test runs on the particle model (fiber chains bonded to \
                 the resin spheres): set representation = \"particle\""
                    .into(),
            ));
        }
        let Some((infused, _)) = case.infusion() else {
            return Err(CaseError::new(
                path,
                "infusion",
                "the infused_stiffness test needs an [infusion] table (the resin in the \
                 fibers' pore space)"
                    .into(),
            ));
        };
        if infused.through_axis.is_none() {
            return Err(CaseError::new(
                path,
                "infusion.through_axis",
                "the infused_stiffness test strains the periodic box along the fibers: give \
                 through_axis (\"x\", \"y\" or \"z\") so that they run through it"
                    .into(),
            ));
        }
        if case.resin.fiber_bond_conductance.is_some() {
            return Err(CaseError::new(
                path,
                "resin.fiber_bond_conductance",
                "is not read by the infused_stiffness test (isothermal); remove it".into(),
            ));
        }
        Ok(())
    }

    fn steps(&self) -> usize {
        3
    }

    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut super::record::Recorder,
    ) -> Result<StudyOutput, StudyError> {
        let (infused, summary) = case.infusion().expect("checked: [infusion]");
        let axis = infused.through_axis.expect("checked: through_axis");
        let (calibration, model) = calibrated_model(case, fibers)?;
        let counts = [BondKind::Fiber, BondKind::Resin, BondKind::Interface].map(|k| model.count(k));
        let interface = model.interface;
        recorder.particles(&model.system)?;
        let mut network = NetworkModel::from_system(case, model.system, 2.0 * infused.radius);
        let model_kind = model.kind;
        let c = network.stiffness_columns_at(self.strain)?;
        recorder.progress(super::record::Phase::LoadStep, 3, 3);
        let axial = elastic_x(&along(&c, axis));
        let transverse: Vec<f64> = (1..3)
            .map(|k| elastic_x(&along(&c, (axis + k) % 3)).youngs_modulus)
            .collect();
        let transverse = 0.5 * (transverse[0] + transverse[1]);
        // Σ φ_i E_i and Σ φ_i / E_i of the fibers.
        let volume: f64 = infused.periodic_box.length.iter().product();
        let (mut fiber_voigt, mut fiber_reuss, mut phi) = (0.0, 0.0, 0.0);
        for fiber in &fibers.fibers {
            let e = case
                .material(&fiber.material)
                .expect("the chain model checked the fiber materials")
                .youngs_modulus;
            let phi_i = PI * fiber.radius * fiber.radius * fiber.length() / volume;
            phi += phi_i;
            fiber_voigt += phi_i * e;
            fiber_reuss += phi_i / e;
        }
        let e_r = calibration
            .mechanics
            .expect("calibrated: mechanics")
            .dense_youngs_modulus;
        let voigt = fiber_voigt + (1.0 - phi) * e_r;
        let reuss = 1.0 / (fiber_reuss + (1.0 - phi) / e_r);
        let mut out = StudyOutput::default();
        out.set("axial_youngs_modulus_pa", axial.youngs_modulus);
        out.set("axial_poisson_ratio", axial.poisson_ratio);
        out.set("transverse_youngs_modulus_pa", transverse);
        out.set("voigt_modulus_pa", voigt);
        out.set("reuss_modulus_pa", reuss);
        out.set("axial_ratio_to_voigt", axial.youngs_modulus / voigt);
        out.set(
            "resin_share_of_voigt",
            (axial.youngs_modulus - fiber_voigt) / ((1.0 - phi) * e_r),
        );
        out.set("transverse_ratio_to_reuss", transverse / reuss);
        out.set("transverse_ratio_to_voigt", transverse / voigt);
        out.set("fiber_volume_fraction", phi);
        out.set("resin_volume_fraction", summary.resin_volume_fraction);
        out.set("resin_packing_fraction", summary.packing_fraction);
        out.set("resin_diameter_m", summary.resin_diameter_m);
        out.set("mean_bonds_per_particle", summary.mean_bonds_per_particle);
        out.count("resin_particles", summary.particles);
        out.count("fiber_particles", model.fiber_particles);
        out.count("fiber_bonds", counts[0]);
        out.count("resin_bonds", counts[1]);
        out.count("fiber_resin_bonds", counts[2]);
        out.set(
            "fiber_bond_stiffness_n_per_m",
            interface.normal_stiffness,
        );
        out.set("fiber_bond_shear_stiffness_n_per_m", interface.shear_stiffness);
        if network.system.rupture.enabled {
            first_breaks(&mut network, &c, &model_kind, axis, self.strain, &mut out)?;
        }
        out.count("iterations", network.iterations);
        calibration.report(&mut out);
        Ok(out)
    }
}

/// The first breaks under uniaxial stress along the fibers (`axial_`) and across them
/// (`transverse_`, along the next axis): the state ε = S e_d (`strain`/S_dd) of the compliance
/// S = C⁻¹ is solved, and as every break value B grows in proportion to the strain in a linear
/// state (the event-driven breaking of `resin_steps::tension_run`), the first bond of each kind
/// with a finite critical load breaks at ε_d = `strain`/B_max (`<dir>_first_break_strain_<kind>`);
/// `<dir>_first_break` names the kind that breaks first.
fn first_breaks(
    network: &mut NetworkModel,
    c: &[Vec3; 3],
    kinds: &[BondKind],
    axis: usize,
    strain: f64,
    out: &mut StudyOutput,
) -> Result<(), StudyError> {
    let s = inverse(c);
    for (name, d) in [("axial", axis), ("transverse", (axis + 1) % 3)] {
        let e: Vec3 = std::array::from_fn(|i| s[i][d] * strain / s[d][d]);
        network.solve_at(e)?;
        let mut largest = [0.0f64; 3];
        for (k, kind) in kinds.iter().enumerate() {
            let b = network.system.bond_break_value(k);
            largest[*kind as usize] = largest[*kind as usize].max(b);
        }
        let names = ["fiber", "resin", "interface"];
        for (kind, &b) in names.iter().zip(&largest) {
            if b > 0.0 {
                out.set(&format!("{name}_first_break_strain_{kind}"), strain / b);
            }
        }
        let first = (0..3)
            .max_by(|&a, &b| largest[a].total_cmp(&largest[b]))
            .expect("three kinds");
        if largest[first] > 0.0 {
            out.summary
                .insert(format!("{name}_first_break"), names[first].into());
        }
    }
    Ok(())
}

/// The inverse of a 3 × 3 matrix by its cofactors, A⁻¹ = adj(A)/det A.
fn inverse(a: &[Vec3; 3]) -> [Vec3; 3] {
    let cof = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
    };
    let det: f64 = (0..3).map(|j| a[0][j] * cof(0, j)).sum();
    std::array::from_fn(|i| std::array::from_fn(|j| cof(j, i) / det))
}

/// The stiffness columns `c` with the axes relabelled so that `axis` is the first (cyclic
/// order: `axis`, `axis` + 1, `axis` + 2), for [`elastic_x`] along `axis`.
fn along(c: &[Vec3; 3], axis: usize) -> [Vec3; 3] {
    let k = |i: usize| (axis + i) % 3;
    std::array::from_fn(|i| std::array::from_fn(|j| c[k(i)][k(j)]))
}

/// The resin bonds calibrated on the bulk reference of `case`'s `[infusion]` (stiffnesses) and
/// the infused model of `fibers` with them.
pub fn calibrated_model(
    case: &Case,
    fibers: &FiberSet,
) -> Result<(Calibration, InfusedModel), StudyError> {
    let (infused, summary) = case
        .infusion()
        .ok_or_else(|| StudyError::Input("the test runs on an [infusion]".into()))?;
    let material = case
        .material(&infused.material)
        .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", infused.material)))?;
    let strength = case.resin.tensile_strength.is_some() || material.tensile_strength.is_some();
    let calibration = calibrate_on(
        case,
        &infused.reference,
        &infused.material,
        infused.reference.positions.len(),
        Needs {
            mechanics: true,
            strength,
            conduction: None,
        },
    )?;
    let model = infused_system(case, fibers, infused, summary, &calibration.constants)?;
    Ok((calibration, model))
}

/// `export-lammps` of an infused geometry with `through_axis`: its particle model (fiber
/// chains, resin network and fiber–resin bonds, the bond types of their coefficients, the
/// periodic box) with the resin bonds calibrated as the test calibrates them, and a
/// uniaxial-strain script along the fibers ([`export_network`], strain [`EXPORT_STRAIN`]).
pub fn export_infused_deck(case: &Case, dir: &Path) -> Result<(), StudyError> {
    let (infused, _) = case.infusion().expect("an [infusion]");
    let Some(axis) = infused.through_axis else {
        return Err(StudyError::Input(format!(
            "{}: infusion.through_axis: export-lammps of an infused geometry strains its \
             periodic box along the fibers: give through_axis (\"x\", \"y\" or \"z\") so \
             that they run through it",
            case.name
        )));
    };
    let (_, model) = calibrated_model(case, case.fibers())?;
    export_network(
        &case.name,
        &model.system,
        NetworkDeck::UniaxialStrain {
            axis,
            strain: EXPORT_STRAIN,
        },
        dir,
    )
}
