//! Breaks and contact: contact follows the cuts of damaged fibers (a cut segment leaves contact,
//! the pieces on either side are separate fibers for the neighbour exclusion), a yarn with
//! `[damage]` and `[contact]` runs to failure, and a break that the quasi-static path cannot
//! follow (snap-back) is released dynamically with a closed energy balance.

mod common;

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::load_case;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use fibermech::line::contact::interaction::Contact;
use fibermech::line::contact::segment_segment::ContactSettings;
use fibermech::line::damage::{
    advance, advance_observed, Damage, FailureLaw, Softening, StrainWeights,
};
use fibermech::line::model::BeamModel;
use fibermech::material::{CircularSection, Material};
use std::f64::consts::PI;
use std::path::Path;

fn run(path: &str) -> StudyOutput {
    let case = load_case(Path::new(path)).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

/// A fiber folded into a U: segments 0 and 2 lie side by side (axis distance 1.8 r) on either side
/// of segment 1. With `excluded_neighbours = 2` they are neighbours of one fiber and never touch;
/// once segment 1 is cut they are two pieces and press on each other, and the cut segment itself
/// is no longer a contact capsule.
#[test]
fn contact_acts_across_a_cut_and_not_before() {
    let (l, r) = (1.0, 0.1);
    let d = 1.8 * r;
    let points = vec![[-l, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, d, 0.0], [-l, d, 0.0]];
    let material = Material::elastic("test", 1e9, 4e8, 1000.0);
    let section = CircularSection { radius: r };
    let (model, state) = BeamModel::new(&[(points, material.clone(), section, 0.0)]);
    let settings = ContactSettings {
        excluded_neighbours: 2,
        mu_static: 0.0,
        mu_kinetic: 0.0,
        ..ContactSettings::default()
    };
    let mut contact = Contact::new(&model, &state, settings, Vec::new());
    // y force on the nodes of segment 0 (nodes 0, 1) and of segment 2 (nodes 2, 3).
    let forces = |contact: &mut Contact| {
        contact.update_pairs(&model, &state);
        let c = contact.evaluate_forces(&model, &state, 0.0).unwrap();
        let fy = |n: usize| c.force[model.node_dof[n] + 1];
        (fy(0) + fy(1), fy(2) + fy(3), contact.pair_count())
    };
    let (below, above, pairs) = forces(&mut contact);
    assert_eq!(pairs, 0, "excluded neighbours are no candidates");
    assert_eq!((below, above), (0.0, 0.0));
    contact.set_cuts(&model, &[false, true, false]);
    assert_eq!(contact.segments.len(), 2, "the cut segment leaves contact");
    assert_eq!(
        (contact.segments[0].piece, contact.segments[1].piece),
        (0, 1)
    );
    let (below, above, pairs) = forces(&mut contact);
    assert_eq!(pairs, 1);
    // Penalty line load k_n (0.2 r + ḡ/2) on the overlap 0.2 r along the length l (less the end
    // ramps): equal and opposite, pushing the pieces apart.
    assert!(below < 0.0 && above > 0.0, "{below} {above}");
    assert!((below + above).abs() < 1e-12 * above);
    let line_load = settings.penalty_stiffness * (0.2 * r + 0.5 * settings.regularisation_gap);
    assert!(
        above > 0.8 * line_load * l && above <= line_load * l,
        "{above} vs {}",
        line_load * l
    );
}

/// `validation/damage_contact_yarn_tension_im7.toml`: damage and frictional contact together. The
/// core fiber breaks first at strength / E, every fiber breaks once, and after the breaks the
/// pieces still touch their neighbours (active contacts) without interpenetrating beyond the
/// penalty scale.
#[test]
fn yarn_with_damage_and_contact_breaks_and_the_pieces_keep_touching() {
    let start = std::time::Instant::now();
    let out = run("validation/damage_contact_yarn_tension_im7.toml");
    let onset = 5.6e9 / 276e9;
    let first = out.get("first_break_strain").unwrap();
    assert!((first / onset - 1.0).abs() < 0.02, "{first} vs {onset}");
    assert_eq!(out.get("breaks"), Some(7.0));
    let broken = out.history.column("broken").unwrap();
    assert!(broken.windows(2).all(|w| w[1] >= w[0]));
    // After all breaks the yarn carries nothing, but the pieces are in contact.
    assert!(out.get("yarn_force_n").unwrap().abs() < 1e-6 * out.get("peak_force_n").unwrap());
    assert!(out.get("active_contacts").unwrap() > 0.0);
    let overlap = out.get("largest_overlap_m").unwrap();
    assert!(overlap < 0.02 * 2.6e-6, "overlap {overlap} m");
    eprintln!("yarn with damage and contact: {:?}", start.elapsed());
}

const IM7_TENSION: &str = "validation/damage_tension_im7.toml";

/// External work ∫ F du (trapezoid over the history).
fn work(out: &StudyOutput) -> f64 {
    let u = out.history.column("displacement_m").unwrap();
    let f = out.history.column("reaction_force_n").unwrap();
    (1..u.len())
        .map(|k| 0.5 * (f[k] + f[k - 1]) * (u[k] - u[k - 1]))
        .sum()
}

/// The IM7 bar of `damage_tension_im7.toml` stores σ₀² A L/(2E) = 11 G_f A at the peak: the
/// softening snaps back. The break is released dynamically at the fixed grip displacement; the
/// history records the dynamic rows and the load drop, and the energy balance closes:
/// W_ext = U + G_f A + D_damping within 1 %, the damping taking the 10 G_f A the crack does not,
/// and the crack dissipates exactly G_f A (no other segment is damaged by the release's waves).
#[test]
fn snap_back_is_released_dynamically_with_a_closed_energy_balance() {
    let out = run(IM7_TENSION);
    let area = PI * 2.6e-6f64.powi(2);
    let fracture = 1000.0 * area;
    let dissipated = out.get("dissipated_energy_j").unwrap();
    assert!((dissipated / fracture - 1.0).abs() < 1e-9);
    let damping = out.get("damping_energy_j").unwrap();
    let elastic = *out.history.column("energy_j").unwrap().last().unwrap();
    let w = work(&out);
    let balance = w - elastic - dissipated - damping;
    eprintln!(
        "W {w:.6e} J, U {elastic:.3e}, G_f A {fracture:.6e}, damping {damping:.6e}: {balance:.3e}"
    );
    assert!(balance.abs() < 0.01 * w, "{balance} of {w}");
    // The damping takes the stored energy the crack cannot: σ₀² A L/(2E) − G_f A.
    let stored = 5.6e9f64.powi(2) * area * 2e-4 / (2.0 * 276e9);
    assert!(
        (damping / (stored - fracture) - 1.0).abs() < 0.02,
        "{damping}"
    );
    // Dynamic rows: kinetic energy rises and decays at the fixed grip displacement, and the
    // force has dropped to nothing after the release. (Most of the released energy goes into
    // the axial dashpots, the crack's included, as it is released: the kinetic energy peaks at
    // a few per cent of it.)
    let dynamic = out.history.column("dynamic").unwrap();
    let kinetic = out.history.column("kinetic_energy_j").unwrap();
    let u = out.history.column("displacement_m").unwrap();
    let rows: Vec<usize> = (0..dynamic.len()).filter(|&k| dynamic[k] == 1.0).collect();
    assert!(rows.len() > 10);
    assert!(rows.iter().all(|&k| u[k] == u[rows[0]]));
    let peak = rows.iter().map(|&k| kinetic[k]).fold(0.0, f64::max);
    assert!(peak > 1e-3 * (stored - fracture), "peak kinetic {peak}");
    assert!(kinetic[rows[0]] < 0.5 * peak && kinetic[*rows.last().unwrap()] < 1e-3 * peak);
    let forces = out.history.column("reaction_force_n").unwrap();
    let after = rows.last().unwrap() + 1;
    assert_eq!(dynamic[after], 0.0);
    assert!(forces[after].abs() < 1e-6 * out.get("peak_force_n").unwrap());
}

/// Without the fallback (`advance_observed` with no release settings) the same bar goes through its break by the
/// staggered fixed point at fixed load: it ends broken too, but the energy balance misses the
/// released energy (≈ 10 G_f A): there is no quasi-static path through a snap-back.
#[test]
fn without_the_fallback_the_snap_back_energy_is_lost() {
    let (n, length, r) = (20, 2e-4, 2.6e-6);
    let material = Material::elastic("test", 276e9, 16e9, 1780.0);
    let section = CircularSection { radius: r };
    let law = FailureLaw::Cohesive {
        softening: Softening::Bilinear,
        onset_strain: 5.6e9 / 276e9,
        fracture_energy: 1000.0,
    };
    let mut balances = Vec::new();
    for fallback in [false, true] {
        let mut solver = common::bar_in_tension(&material, section, n, length, 0.03 * length);
        let last = solver.model.node_dof[n];
        let mut damage = Damage::new(&solver.model, &[law], StrainWeights::default()).unwrap();
        let (mut w, mut u_old, mut f_old) = (0.0, 0.0, 0.0);
        for k in 1..=30 {
            let target = k as f64 / 30.0;
            loop {
                let step = if fallback {
                    advance(&mut solver, &mut damage, target)
                } else {
                    advance_observed(&mut solver, &mut damage, target, None, &mut |_, _| {})
                }
                .unwrap();
                let u = solver.state.q[last] - length;
                let f = solver.internal_forces().gradient[last];
                // The bar is elastic until the break and carries 1e-8 of its force after it
                // (the cut happens at the start of a step, at the onset displacement).
                if damage.breaks() == 0 {
                    w += 0.5 * (f + f_old) * (u - u_old);
                }
                (u_old, f_old) = (u, f);
                if (target - step.lambda).abs() < 1e-12 {
                    break;
                }
            }
        }
        assert_eq!(damage.breaks(), 1);
        let missing = w
            - solver.internal_forces().energy
            - damage.dissipated_energy(&solver.model)
            - damage.damping_energy();
        eprintln!(
            "fallback {fallback}: W {w:.6e} U {:.3e} D {:.6e} damping {:.6e}",
            solver.internal_forces().energy,
            damage.dissipated_energy(&solver.model),
            damage.damping_energy()
        );
        balances.push(missing / w);
    }
    eprintln!("energy missing from the balance: without / with the fallback {balances:?}");
    assert!(
        balances[0] > 0.8,
        "the fixed-point jump loses the snap-back energy"
    );
    assert!(balances[1].abs() < 0.01);
}

/// `studies/damage_contact_stretch_broken_yarn_im7.toml`: the static re-solve after its 2nd break
/// fails without the fallback (measured: "equilibrium after a stiffness change did not converge
/// … failed 13 times" at λ = 0.848); with the dynamic release the run completes. ~10 s: ignored
/// by default, run with `cargo test --release --test break_contact -- --ignored`.
#[test]
#[ignore]
fn stretch_broken_yarn_with_contact_completes_through_a_dynamic_release() {
    let out = run("studies/damage_contact_stretch_broken_yarn_im7.toml");
    let onset = 5.6e9 / 276e9;
    let first = out.get("first_break_strain").unwrap();
    assert!((first / onset - 1.0).abs() < 0.02, "{first}");
    assert!(out.get("breaks").unwrap() >= 2.0);
    assert!(out.get("damping_energy_j").unwrap() > 0.0);
    let dynamic = out.history.column("dynamic").unwrap();
    assert!(dynamic.iter().any(|&d| d == 1.0), "a dynamic release ran");
    assert!(out.get("active_contacts").unwrap() > 0.0);
    assert!(out.get("largest_overlap_m").unwrap() < 0.02 * 2.6e-6);
}
