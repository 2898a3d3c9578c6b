//! Damage and failure in the line model: damaged element forces against finite differences,
//! strength, mesh-objective dissipation from the energy balance, irreversibility (load, unload,
//! reload), the critical-force criterion, and bad input.

mod common;

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use fibermech::bridge::study::{parse_case, LoadedCase};
use fibermech::line::assembly::{BeamAssembler, Constraints};
use fibermech::line::damage::{advance, Damage, FailureLaw, Softening, StrainWeights};
use fibermech::line::model::BeamModel;
use fibermech::line::solver::Solver;
use fibermech::material::{CircularSection, Material};
use std::f64::consts::PI;
use std::path::Path;

/// Kynol: E 3.8 GPa, strength 180 MPa (onset strain 0.047).
const KYNOL: &str = "[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0\ntensile_strength = 180e6";

const IM7: &str = "[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\ntensile_strength = 5.6e9";

fn case(geometry: &str, test: &str, damage: &str) -> Result<LoadedCase, String> {
    let text = format!(
        "name = \"d\"\nrepresentation = \"line\"\n{KYNOL}\n[geometry]\nkind = \"straight_fiber\"\nmaterial = \"kynol\"\n{geometry}\n[test]\n{test}\n[damage]\n{damage}\n"
    );
    parse_case(&text, Path::new("d.toml")).map_err(|e| e.to_string())
}

fn run(c: &LoadedCase) -> Result<StudyOutput, String> {
    run_case(c, &mut Recorder::silent()).map_err(|e| e.to_string())
}

/// External work ∫ F du (trapezoid over the history) minus the final elastic energy.
fn energy_balance(out: &StudyOutput) -> f64 {
    let u = out.history.column("displacement_m").unwrap();
    let f = out.history.column("reaction_force_n").unwrap();
    let work: f64 = (1..u.len())
        .map(|k| 0.5 * (f[k] + f[k - 1]) * (u[k] - u[k - 1]))
        .sum();
    work - out.history.column("energy_j").unwrap().last().unwrap()
}

#[test]
fn damaged_element_forces_and_tangent_match_finite_differences() {
    let material = Material::elastic("test", 200.0, 70.0, 1.0);
    let section = CircularSection { radius: 0.1 };
    let points: Vec<[f64; 3]> = (0..6)
        .map(|k| {
            let s = k as f64;
            [s, 0.3 * (s * 0.9).sin(), 0.2 * s * s * 0.1]
        })
        .collect();
    let (mut model, mut state) = BeamModel::new(&[(points, material.clone(), section, 0.4)]);
    model.clamp(&state, 0, true);
    model.integrity = vec![1.0, 0.35, 0.8, 1e-8, 0.6];
    for (k, q) in state.q.iter_mut().enumerate() {
        *q += 0.05 * ((k as f64) * 1.7).sin();
    }
    let (assembler, mut tangent) =
        BeamAssembler::new(&model, Constraints::new(model.dofs, &[]), &[]);
    let eval = assembler.evaluate(&model, &state, Some(&mut tangent));
    let h = 1e-6;
    let scale_g = eval.gradient.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for d in 0..model.dofs {
        let (mut sp, mut sm) = (state.clone(), state.clone());
        sp.q[d] += h;
        sm.q[d] -= h;
        let (ep, em) = (
            assembler.evaluate(&model, &sp, None),
            assembler.evaluate(&model, &sm, None),
        );
        let fd = (ep.energy - em.energy) / (2.0 * h);
        assert!(
            (fd - eval.gradient[d]).abs() < 1e-6 * scale_g,
            "dof {d}: {fd} vs {}",
            eval.gradient[d]
        );
        for c in 0..model.dofs {
            let fd = (ep.gradient[c] - em.gradient[c]) / (2.0 * h);
            let k = tangent.position(c, d).map_or(0.0, |p| tangent.values[p]);
            assert!(
                (fd - k).abs() < 1e-5 * scale_g.max(1.0),
                "H[{c},{d}]: {fd} vs {k}"
            );
        }
    }
    // Damage scales the energy: integrity 1e-8 on a segment leaves a 1e-8 stretch stiffness.
    let mut intact = model.clone();
    intact.integrity = vec![1.0; 5];
    let e_intact = assembler.evaluate(&intact, &state, None).energy;
    assert!(eval.energy < e_intact);
}

/// Stable softening (no snap-back): the force-displacement curve is traced, the peak stress is
/// the strength and the dissipated energy from the energy balance is G_f A at 20, 40, 80 segments.
#[test]
fn strength_and_mesh_objective_dissipation_from_the_energy_balance() {
    let (r, gf, strength): (f64, f64, f64) = (7e-6, 2000.0, 180e6);
    let area = PI * r * r;
    // The exponential law decays over w = G_f/σ₀ = 11 µm and is cut at 10⁻⁶ σ₀: pull further.
    for (law, strain) in [("bilinear", 0.5), ("exponential", 2.0)] {
        for n in [20, 40, 80] {
            let out = run(&case(
                &format!("length = 1e-4\nradius = {r}\nsegments = {n}"),
                &format!("kind = \"tension\"\nstrain = {strain}\nsteps = 100"),
                &format!("law = \"{law}\"\nfracture_energy = {gf}"),
            )
            .unwrap())
            .unwrap();
            let peak = out.get("strength_pa").unwrap();
            assert!((peak / strength - 1.0).abs() < 0.02, "{law} {n}: {peak}");
            assert_eq!(out.get("breaks"), Some(1.0), "{law} {n}");
            let balance = energy_balance(&out);
            let expected = gf * area;
            eprintln!(
                "{law} {n}: peak {peak:.6e} Pa, balance {balance:.6e} J vs G_f A {expected:.6e} J"
            );
            assert!(
                (balance / expected - 1.0).abs() < 0.05,
                "{law} {n}: balance {balance} vs G_f A {expected}"
            );
            let reported = out.get("dissipated_energy_j").unwrap();
            assert!((reported / expected - 1.0).abs() < 1e-6, "{reported}");
            let broken = out.history.column("broken").unwrap();
            assert_eq!(*broken.last().unwrap(), 1.0);
            assert!(out
                .files
                .iter()
                .any(|(name, text)| name == "fiber_state.csv" && text.lines().count() == n + 1));
        }
    }
}

/// The summary's energy books close: W_ext (trapezoid over the settled states of every step,
/// onset cut-backs and staggered re-equilibrations included) = U + dissipated + damping, within
/// 0.5 %, for both cohesive laws and critical_force in stable softening (three materials,
/// 20–80 segments, coarse and fine load steps), and for snap-backs released dynamically: the IM7
/// bar and the short snap-backs (kynol L = 0.2 mm with G_f = 500 J/m², phenolic 0.5 mm with
/// 100 J/m²), which missed by 6–14 % while the damage of a release step was updated after it.
#[test]
fn energy_books_of_damage_runs_close() {
    const PHENOLIC: &str = "[[material]]\nname = \"phenolic\"\nyoungs_modulus = 4.0e9\nshear_modulus = 1.5e9\ndensity = 1250.0\ntensile_strength = 50e6";
    // material, length (m), radius (m), segments, law, G_f (J/m², - for none), strain, steps;
    // whether the break is released dynamically.
    let runs = [
        ("kynol 1e-4 7e-6 20 bilinear 2000 0.5 100", false),
        ("kynol 1e-4 7e-6 80 bilinear 2000 0.5 100", false),
        ("kynol 1e-4 7e-6 60 exponential 2000 0.5 100", false),
        ("kynol 2e-4 5e-6 30 bilinear 2000 0.4 30", false),
        ("kynol 2e-4 5e-6 30 exponential 2000 0.4 30", false),
        ("phenolic 5e-4 1e-5 40 exponential 2000 0.3 60", false),
        ("kynol 1e-4 7e-6 60 critical_force - 0.5 100", false),
        ("IM7 2e-4 2.6e-6 20 bilinear 1000 0.03 30", true),
        ("kynol 2e-4 5e-6 50 bilinear 500 0.4 30", true),
        ("kynol 2e-4 5e-6 50 exponential 500 0.4 30", true),
        ("phenolic 5e-4 1e-5 40 exponential 100 0.3 60", true),
    ];
    for (run_case, released) in runs {
        let [name, length, radius, n, law, fracture_energy, strain, steps] = run_case
            .split_whitespace()
            .collect::<Vec<_>>()
            .try_into()
            .unwrap();
        let material = match name {
            "kynol" => KYNOL,
            "phenolic" => PHENOLIC,
            _ => IM7,
        };
        let fracture_energy = match fracture_energy {
            "-" => String::new(),
            g => format!("fracture_energy = {g}\n"),
        };
        let text = format!(
            "name = \"d\"\nrepresentation = \"line\"\n{material}\n[geometry]\nkind = \"straight_fiber\"\nmaterial = \"{name}\"\nlength = {length}\nradius = {radius}\nsegments = {n}\n[test]\nkind = \"tension\"\nstrain = {strain}\nsteps = {steps}\n[damage]\nlaw = \"{law}\"\n{fracture_energy}"
        );
        let out = run(&parse_case(&text, Path::new("d.toml")).unwrap()).unwrap();
        let get = |k: &str| out.get(k).unwrap();
        let (work, elastic) = (get("external_work_j"), get("elastic_energy_j"));
        let error = get("energy_balance_error");
        let books = (work - elastic - get("dissipated_energy_j") - get("damping_energy_j")) / work;
        eprintln!("{run_case}: W_ext {work:.6e} J, error {error:.3e}");
        assert!(
            (error - books).abs() < 1e-12,
            "{run_case}: {error} vs {books}"
        );
        assert_eq!(
            elastic,
            *out.history.column("energy_j").unwrap().last().unwrap()
        );
        assert_eq!(
            get("damping_energy_j") > 0.0,
            released,
            "{run_case}: released?"
        );
        assert!(
            error.abs() < 5e-3,
            "{run_case}: energy balance error {error}"
        );
    }
}

fn tension_solver(n: usize, length: f64, strain: f64) -> Solver {
    let material = Material::elastic("test", 3.8e9, 1.4e9, 1270.0);
    let section = CircularSection { radius: 7e-6 };
    common::bar_in_tension(&material, section, n, length, strain * length)
}

/// Load into softening, unload to zero, reload: unloading follows the damaged secant (force
/// proportional to the displacement, damage unchanged), reloading retraces it to the envelope.
#[test]
fn unloading_follows_the_damaged_secant_without_healing() {
    let (n, length, strain) = (10, 1e-4, 0.2);
    let mut solver = tension_solver(n, length, strain);
    let law = FailureLaw::Cohesive {
        softening: Softening::Bilinear,
        onset_strain: 0.04,
        fracture_energy: 2000.0,
    };
    let mut damage = Damage::new(&solver.model, &[law], StrainWeights::default()).unwrap();
    let last = solver.model.node_dof[n];
    let force = |s: &Solver| s.internal_forces().gradient[last];
    let go = |s: &mut Solver, d: &mut Damage, target: f64| {
        while (s.lambda - target).abs() > 1e-12 {
            let step = (target - s.lambda).clamp(-0.02, 0.02);
            advance(s, d, s.lambda + step).unwrap();
        }
    };
    go(&mut solver, &mut damage, 0.5); // ε = 0.1: past the peak at 0.04
    let d_loaded = damage.damage.clone();
    let largest = d_loaded.iter().cloned().fold(0.0, f64::max);
    assert!(largest > 0.1 && largest < 1.0, "softening: D = {largest}");
    assert_eq!(
        d_loaded.iter().filter(|&&d| d > 0.0).count(),
        1,
        "one crack band"
    );
    let (u1, f1) = (0.5 * strain * length, force(&solver));
    for target in [0.3, 0.1, 0.0] {
        go(&mut solver, &mut damage, target);
        assert_eq!(
            damage.damage, d_loaded,
            "no damage growth or healing on unloading"
        );
        let u = target * strain * length;
        let secant = f1 / u1 * u;
        assert!(
            (force(&solver) - secant).abs() < 1e-6 * f1,
            "at λ {target}: {} vs secant {secant}",
            force(&solver)
        );
    }
    go(&mut solver, &mut damage, 0.5);
    assert_eq!(damage.damage, d_loaded);
    assert!((force(&solver) / f1 - 1.0).abs() < 1e-6);
    go(&mut solver, &mut damage, 0.6);
    assert!(damage.damage.iter().cloned().fold(0.0, f64::max) > largest);
    assert!(force(&solver) < f1, "the envelope softens further");
}

/// The brittle criterion: the fiber breaks where B = N / N_c reaches 1, so the peak force is N_c;
/// bending breaks at M_bc.
#[test]
fn critical_force_breaks_when_the_index_reaches_one() {
    let critical = 0.02; // N (the strength would give 180e6 pi r^2 = 0.0277 N)
    let out = run(&case(
        "length = 2e-4\nradius = 7e-6\nsegments = 16",
        "kind = \"tension\"\nstrain = 0.06\nsteps = 7",
        &format!("law = \"critical_force\"\ncritical_axial_force = {critical}"),
    )
    .unwrap())
    .unwrap();
    let peak = out.get("peak_force_n").unwrap();
    assert!((peak / critical - 1.0).abs() < 2e-4, "{peak}");
    assert_eq!(out.get("breaks"), Some(1.0));
    let forces = out.history.column("reaction_force_n").unwrap();
    let broken = out.history.column("broken").unwrap();
    for k in 0..forces.len() {
        if broken[k] == 0.0 {
            assert!(forces[k] <= critical * (1.0 + 2e-4));
        } else {
            assert!(forces[k].abs() < 1e-6 * critical, "drop after the break");
        }
    }
    // The dissipated energy of a brittle break is the elastic energy released: N_c² L / (2 E A).
    let area = PI * 49e-12;
    let released = critical * critical * 2e-4 / (2.0 * 3.8e9 * area);
    let d = out.get("dissipated_energy_j").unwrap();
    assert!((d / released - 1.0).abs() < 1e-3, "{d} vs {released}");
    // Bending: M_b = F L / 4 at the centre reaches M_bc.
    let mbc = 2e-9;
    let out = run(&case(
        "length = 2e-4\nradius = 7e-6\nsegments = 20",
        "kind = \"three_point_bending\"\ndeflection = 1e-5\nsteps = 10",
        &format!("law = \"critical_force\"\ncritical_bending_moment = {mbc}"),
    )
    .unwrap())
    .unwrap();
    assert_eq!(out.get("breaks"), Some(1.0));
    let peak = out.get("peak_force_n").unwrap();
    let small_deflection = 4.0 * mbc / 2e-4;
    assert!(
        (peak / small_deflection - 1.0).abs() < 0.01,
        "{peak} vs {small_deflection}"
    );
}

#[test]
fn bad_damage_input_is_named() {
    let geo = "length = 1e-4\nradius = 7e-6\nsegments = 20";
    let test = "kind = \"tension\"\nstrain = 0.1\nsteps = 5";
    let e = case(geo, test, "law = \"bilinear\"\nfracture_energy = -5.0").unwrap_err();
    assert!(e.contains("damage.fracture_energy"), "{e}");
    let e = case(
        geo,
        test,
        "law = \"bilinear\"\nfracture_energy = 5.0\nonset_strain = 0.0",
    )
    .unwrap_err();
    assert!(e.contains("damage.onset_strain"), "{e}");
    let e = case(geo, test, "law = \"bilinear\"").unwrap_err();
    assert!(e.contains("damage.fracture_energy"), "{e}");
    let e = case(
        geo,
        test,
        "law = \"bilinear\"\nfracture_energy = 5.0\nG_f = 1",
    )
    .unwrap_err();
    assert!(e.contains("G_f"), "{e}");
    let e = case(geo, test, "law = \"plastic\"\nfracture_energy = 5.0").unwrap_err();
    assert!(e.contains("plastic"), "{e}");
    // Too long for G_f: 2 E G_f / σ0² = 2 * 3.8e9 * 5 / (180e6)² = 1.2e-6 m < l_e = 5e-6 m.
    let e =
        run(&case(geo, test, "law = \"exponential\"\nfracture_energy = 5.0").unwrap()).unwrap_err();
    assert!(
        e.contains("damage.fracture_energy") && e.contains("geometry.segments"),
        "{e}"
    );
    // Force control cannot follow softening: the cantilever refuses [damage] on load.
    let e = case(
        geo,
        "kind = \"cantilever\"\ntip_force = 1e-6\nsteps = 5",
        "law = \"critical_force\"",
    )
    .unwrap_err();
    assert!(e.contains("[damage]") && e.contains("tension"), "{e}");
}

/// A twisted yarn pulled to failure: the straight core fiber breaks first at the strength strain,
/// the helical fibers later; the broken count never decreases and the force drops at each break.
#[test]
fn twisted_yarn_breaks_progressively() {
    let text = format!(
        "name = \"y\"\nrepresentation = \"line\"\n{KYNOL}\n[geometry]\nkind = \"yarn\"\nlength = 1e-3\nfibers = 7\nradius = 7e-6\nmaterial = \"kynol\"\npacking_fraction = 0.6\ntwist = 3000.0\nsegment_length = 5e-5\n[test]\nkind = \"yarn_tension\"\nstrain = 0.07\nsteps = 14\n[damage]\nlaw = \"critical_force\"\n"
    );
    let out = run(&parse_case(&text, Path::new("y.toml")).unwrap()).unwrap();
    let onset = 180e6 / 3.8e9;
    let first = out.get("first_break_strain").unwrap();
    assert!((first / onset - 1.0).abs() < 0.02, "{first} vs {onset}");
    assert_eq!(out.get("breaks"), Some(7.0), "every fiber breaks once");
    let broken = out.history.column("broken").unwrap();
    let u = out.history.column("displacement_m").unwrap();
    assert!(broken.windows(2).all(|w| w[1] >= w[0]));
    // at least two distinct strains at which fibers break (progressive, not all at once)
    let mut break_strains: Vec<f64> = (1..broken.len())
        .filter(|&k| broken[k] > broken[k - 1])
        .map(|k| u[k] / 1e-3)
        .collect();
    break_strains.dedup();
    assert!(break_strains.len() >= 2, "{break_strains:?}");
}
