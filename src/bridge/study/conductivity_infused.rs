//! The conductivity study on an infused fiber geometry (`[infusion]`, issue 14 item 6): the
//! held-end network of the fibers ([`ThermalModel`], particle chains or line nodes, with their
//! rods G = k̂ l₀/l² and fiber–fiber contacts) plus the resin spheres as nodes:
//!
//! - **resin–resin bonds** conduct with the bond conductance g calibrated on the dense bulk
//!   reference network of the resin ([`calibrate_on`]: g = 3κ/S, rescaled so the reference
//!   reaches the resin's κ along the axis), so the resin between the fibers is the calibrated
//!   dense resin;
//! - **fiber–resin bonds** join a resin sphere to the node of its fiber nearest the bond's
//!   centerline point, with `resin.fiber_bond_conductance`, or by default the resin half of a
//!   resin bond in series with the constriction (spreading) resistance of a circular contact of
//!   radius a = R (the resin sphere radius) on the fiber, 1/(4 k_f a) (Holm, Electric
//!   Contacts, 1967; Carslaw & Jaeger): g_fr = 1 / (1/(2g) + 1/(4 k_f R)). A carbon fiber
//!   (k_f = 6.83 W/(m·K)) is limited by the resin side (g_fr ≈ 2g), a Kynol fiber
//!   (k_f = 1.9e-4 W/(m·K)) insulates (g_fr ≈ 4 k_f R).
//!
//! The box is periodic across the axis (an array of infused yarns or cells: bonds through the
//! lateral faces conduct) and not along it: bonds through the two faces normal to the axis are
//! dropped, and the resin spheres beyond the fibers' hot and cold faces (the end regions of
//! [`ThermalModel`]) are held with them — the sample sits between two isothermal plates.
//! The reference area is the box section normal to the axis (the composite's conductivity); the
//! ratio to the area average keeps the fibers' area average (the dry yarn's normalisation), and
//! the parallel (Voigt) mixture average Σ k_i A_i ℓ_i/ℓ + κ (A_box − Σ A_i ℓ_i/ℓ) gives
//! `conductivity_ratio_to_mixture_average` (1 for fibers along the axis in a resin that conducts
//! as the dense resin).

use super::conductivity::{heat_error, Conductivity, HeatMethod, ThermalModel};
use super::resin_steps::{calibrate_on, Calibration, Needs};
use crate::bridge::case::{Case, CaseError};
use crate::bridge::geometry::infusion::{InfusedResin, InfusionSummary};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::conduction::{ConductanceNetwork, Link};
use crate::math::vector::{norm, sub};
use std::f64::consts::PI;
use std::path::Path;

/// The keys an infused conductivity run refuses: the fiber–resin bonds' mechanical constants,
/// `infusion.through_axis`, the deformations (the resin fills the pores
/// of the undeformed fibers), strained and transient runs.
pub(crate) fn check(
    test: &Conductivity,
    case: &Case,
    infused: &InfusedResin,
    path: &Path,
) -> Result<(), CaseError> {
    for (key, given) in [
        (
            "fiber_bond_stiffness",
            case.resin.fiber_bond_stiffness.is_some(),
        ),
        (
            "fiber_bond_strength",
            case.resin.fiber_bond_strength.is_some(),
        ),
    ] {
        if given {
            return Err(CaseError::new(
                path,
                &format!("resin.{key}"),
                "is not read by the conductivity test (a mechanical constant of the fiber–resin \
                 bonds: the infused_stiffness test and export-lammps read it); remove it"
                    .into(),
            ));
        }
    }
    if infused.through_axis.is_some() {
        return Err(CaseError::new(
            path,
            "infusion.through_axis",
            "is not read by the conductivity test (it holds the fibers' end planes and the resin \
              beyond them: the box must pad the fibers' ends); remove it"
                .into(),
        ));
    }
    let refused = [
        ("test.applied_strain", test.applied_strain != 0.0),
        ("test.applied_twist", test.applied_twist != 0.0),
        ("test.applied_compaction", test.applied_compaction != 0.0),
        ("test.strain_rate", test.strain_rate.is_some()),
        ("test.duration", test.duration.is_some()),
        ("test.method", test.method != HeatMethod::Direct),
    ];
    if let Some((key, _)) = refused.iter().find(|(_, given)| *given) {
        return Err(CaseError::new(
            path,
            key,
            "is not read with [infusion] (the resin fills the pores of the undeformed fibers; \
             the steady state is solved directly along `axis`); remove it"
                .into(),
        ));
    }
    Ok(())
}

/// What the resin added to a thermal model.
pub(crate) struct ResinHeat {
    pub calibration: Calibration,
    /// Fiber–resin bond conductances (W/K), one per conducting fiber bond.
    pub fiber_bond_conductance: Vec<f64>,
    pub resin_bonds: usize,
    /// Σ k_i A_i ℓ_i/ℓ + κ (A_box − Σ A_i ℓ_i/ℓ) (W·m/K): the parallel mixture.
    pub mixture_conductance: f64,
    pub box_section: f64,
    pub fiber_section: f64,
    pub held_resin: usize,
}

/// Appends the resin of `infused` to `model` (module doc): nodes, bonds, held end regions, the
/// box section as the reference area (unless `test.reference_area`).
pub(crate) fn add_resin(
    model: &mut ThermalModel,
    test: &Conductivity,
    case: &Case,
    fibers: &FiberSet,
    infused: &InfusedResin,
) -> Result<ResinHeat, StudyError> {
    let axis = model.axis;
    let calibration = calibrate_on(
        case,
        &infused.reference,
        &infused.material,
        infused.reference.positions.len(),
        Needs {
            conduction: Some(axis),
            ..Needs::default()
        },
    )?;
    let g = calibration.constants.conductance;
    let n0 = model.positions.len();
    let resin_fiber = fibers.fibers.len();
    let mut links: Vec<Link> = model
        .links
        .iter()
        .zip(&model.conductance)
        .map(|(&[i, j], &g)| Link { i, j, g })
        .collect();
    let mut resin_bonds = 0;
    for &[a, b] in &infused.bonds {
        let (xa, xb) = (infused.positions[a], infused.positions[b]);
        if !infused.crosses(xa, xb, axis) {
            links.push(Link {
                i: n0 + a,
                j: n0 + b,
                g,
            });
            resin_bonds += 1;
        }
    }
    // The nodes of every fiber, for the nearest node of a fiber bond.
    let mut nodes_of = vec![Vec::new(); fibers.fibers.len()];
    for (node, &f) in model.fiber.iter().enumerate() {
        nodes_of[f].push(node);
    }
    let domain = infused.domain();
    let mut fiber_bond_conductance = Vec::new();
    for bond in &infused.fiber_bonds {
        let fiber = &fibers.fibers[bond.fiber];
        let node = *nodes_of[bond.fiber]
            .iter()
            .min_by(|&&p, &&q| {
                let d = |k: usize| norm(domain.minimum_image(sub(model.reference[k], bond.point)));
                d(p).total_cmp(&d(q)).then(p.cmp(&q))
            })
            .expect("a fiber has nodes");
        let x = infused.positions[bond.resin];
        if infused.crosses(x, model.reference[node], axis) {
            continue;
        }
        let g_fr = match case.resin.fiber_bond_conductance {
            Some(g_fr) => g_fr,
            None => {
                let k_f = case
                    .material(&fiber.material)
                    .and_then(|m| m.conductivity)
                    .expect("the fiber model checked the fiber conductivities");
                1.0 / (1.0 / (2.0 * g) + 1.0 / (4.0 * k_f * infused.radius))
            }
        };
        links.push(Link {
            i: n0 + bond.resin,
            j: node,
            g: g_fr,
        });
        fiber_bond_conductance.push(g_fr);
    }
    // Held regions: the resin beyond the fibers' hot and cold faces.
    let face = |set: &[usize], pick: fn(f64, f64) -> f64, start: f64| {
        set.iter()
            .map(|&i| model.reference[i][axis])
            .fold(start, pick)
    };
    let hot_face = face(&model.hot, f64::max, f64::NEG_INFINITY);
    let cold_face = face(&model.cold, f64::min, f64::INFINITY);
    let resin_material = case
        .material(&infused.material)
        .expect("the infusion checked its material");
    let capacity = resin_material.density * resin_material.heat_capacity.unwrap_or(1.0) * 4.0 / 3.0
        * PI
        * infused.radius.powi(3);
    let mut held_resin = 0;
    for (k, x) in infused.positions.iter().enumerate() {
        let i = n0 + k;
        let (hot, cold) = (x[axis] <= hot_face, x[axis] >= cold_face);
        model
            .temperature
            .push(if hot { test.t_hot } else { test.t_cold });
        model.fixed.push(hot || cold);
        if hot {
            model.hot.push(i);
        }
        if cold {
            model.cold.push(i);
        }
        held_resin += usize::from(hot || cold);
        model.capacity.push(capacity);
        model.positions.push(*x);
        model.reference.push(*x);
        model.radius.push(infused.radius);
        model.fiber.push(resin_fiber);
    }
    model.network = ConductanceNetwork::new(model.positions.len(), &links).map_err(heat_error)?;
    model.links = links.iter().map(|l| [l.i, l.j]).collect();
    model.conductance = links.iter().map(|l| l.g).collect();
    let length = infused.periodic_box.length;
    let box_section = length.iter().product::<f64>() / length[axis];
    // Σ π r_i² ℓ_i/ℓ: the area average's fiber section (area_conductance / k̄ per fiber).
    let fiber_section = model.fiber_section;
    let kappa = calibration
        .targets
        .conductivity
        .expect("the calibration checked the conductivity");
    if test.reference_area.is_none() {
        model.reference_area = box_section;
    }
    Ok(ResinHeat {
        mixture_conductance: model.area_conductance + kappa * (box_section - fiber_section),
        calibration,
        fiber_bond_conductance,
        resin_bonds,
        box_section,
        fiber_section,
        held_resin,
    })
}

/// The infused run's own summary keys (module doc; README "Infusion").
pub(crate) fn report(
    heat: &ResinHeat,
    summary: &InfusionSummary,
    test: &Conductivity,
    heat_flow: f64,
    length: f64,
    out: &mut StudyOutput,
) {
    let dt = test.t_hot - test.t_cold;
    out.set(
        "mixture_average_conductivity_w_per_mk",
        heat.mixture_conductance / heat.box_section,
    );
    out.set(
        "conductivity_ratio_to_mixture_average",
        heat_flow * length / (heat.mixture_conductance * dt),
    );
    out.set("box_section_m2", heat.box_section);
    out.set("fiber_section_m2", heat.fiber_section);
    out.count("resin_particles", summary.particles);
    out.count("resin_bonds", heat.resin_bonds);
    out.count("fiber_resin_bonds", heat.fiber_bond_conductance.len());
    out.count("held_resin_particles", heat.held_resin);
    out.set(
        "fiber_bond_conductance_w_per_k",
        heat.fiber_bond_conductance.iter().sum::<f64>()
            / heat.fiber_bond_conductance.len().max(1) as f64,
    );
    out.set("fiber_volume_fraction", summary.fiber_volume_fraction);
    out.set("resin_volume_fraction", summary.resin_volume_fraction);
    out.set("resin_packing_fraction", summary.packing_fraction);
    out.set("mean_bonds_per_particle", summary.mean_bonds_per_particle);
    out.set("resin_diameter_m", summary.resin_diameter_m);
    heat.calibration.report(out);
}
