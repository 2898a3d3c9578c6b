//! The mechanics of an infused fiber geometry (issue 14 item 6): fiber–resin bonds with their
//! own stiffness and strength (`[resin] fiber_bond_stiffness`, `fiber_bond_strength`), the
//! `infused_stiffness` test on the particle model of a fiber through a periodic resin box, and
//! its `export-lammps` deck run by LAMMPS. The geometry is the validation case's
//! (`validation/infused_stiffness_straight_fiber_phenolic.toml`) or a shorter one of other
//! materials.

use fibermech::bridge::convert::infused_model::BondKind;
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case, LoadedCase};
use std::path::Path;

mod common;

fn case_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join("infused_stiffness_straight_fiber_phenolic.toml");
    std::fs::read_to_string(path).unwrap()
}

/// The validation case with a 30 µm fiber of `fiber` (E, G in Pa) in a resin of E and ν
/// (`[resin]`), plus `resin` lines.
fn other_case(fiber: (f64, f64), resin_e: f64, resin_nu: f64, resin: &str) -> String {
    case_text()
        .replace("length = 60e-6", "length = 30e-6")
        .replace("segments = 10", "segments = 6")
        .replace("youngs_modulus = 276e9", &format!("youngs_modulus = {:e}", fiber.0))
        .replace("shear_modulus = 16e9", &format!("shear_modulus = {:e}", fiber.1))
        .replace(
            "[test]",
            &format!(
                "[resin]\nyoungs_modulus = {resin_e:e}\npoisson_ratio = {resin_nu}\n{resin}\n\n[test]"
            ),
        )
}

fn parse(text: &str) -> LoadedCase {
    parse_case(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn run(text: &str) -> StudyOutput {
    run_case(&parse(text), &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn get(out: &StudyOutput, key: &str) -> f64 {
    out.get(key)
        .unwrap_or_else(|| panic!("no `{key}` in {:?}", out.summary))
}

/// A softer fiber (E_f = 20 GPa: the resin carries a third of the axial load) in a resin with
/// shear bonds (ν = 0.2): the axial modulus is the Voigt mixture, the resin's share of it that
/// of the dense resin within its wall layer; across the fiber the modulus lies below Voigt, and
/// a fiber–resin interface 1000 × softer than the resin bonds leaves holes across (E_t falls by
/// more than 15 %) while the iso-strain axial modulus hardly needs it.
#[test]
fn the_axial_modulus_is_the_voigt_mixture_and_a_soft_interface_opens_holes_across() {
    let bonded = run(&other_case((20e9, 8e9), 3.0e9, 0.2, ""));
    let e_r = get(&bonded, "calibration.dense_youngs_modulus_pa");
    assert!((e_r / 3.0e9 - 1.0).abs() < 1e-6, "{e_r}");
    let phi = get(&bonded, "fiber_volume_fraction");
    let voigt = get(&bonded, "voigt_modulus_pa");
    assert!((voigt / (phi * 20e9 + (1.0 - phi) * e_r) - 1.0).abs() < 1e-12);
    let share = get(&bonded, "resin_share_of_voigt");
    let axial = get(&bonded, "axial_ratio_to_voigt");
    println!("E_f = 20 GPa: E_a/E_V = {axial:.4}, resin share {share:.4}");
    assert!((share - 1.0).abs() < 0.1, "resin share {share}");
    assert!((axial - 1.0).abs() < 0.05, "E_a/E_V {axial}");
    let k_resin = get(&bonded, "calibration.normal_stiffness_n_per_m");
    let k_s = get(&bonded, "calibration.shear_stiffness_n_per_m");
    assert!(k_s > 0.0);
    // Default interface: the resin bonds' constants, and their shear ratio.
    assert_eq!(get(&bonded, "fiber_bond_stiffness_n_per_m"), k_resin);
    assert!((get(&bonded, "fiber_bond_shear_stiffness_n_per_m") / k_s - 1.0).abs() < 1e-12);
    let transverse = get(&bonded, "transverse_youngs_modulus_pa");
    assert!(transverse < voigt);
    let weak = run(&other_case(
        (20e9, 8e9),
        3.0e9,
        0.2,
        &format!("fiber_bond_stiffness = {:e}", 1e-3 * k_resin),
    ));
    let weak_transverse = get(&weak, "transverse_youngs_modulus_pa");
    println!(
        "E_t bonded {transverse:.4e}, weak interface {weak_transverse:.4e}; resin share \
         {share:.4} and {:.4}",
        get(&weak, "resin_share_of_voigt")
    );
    assert!(
        weak_transverse < 0.85 * transverse,
        "{weak_transverse} vs {transverse}"
    );
    assert!((get(&weak, "axial_ratio_to_voigt") / axial - 1.0).abs() < 0.03);
    assert!((get(&weak, "fiber_bond_shear_stiffness_n_per_m") / (1e-3 * k_s) - 1.0).abs() < 1e-12);
}

/// Debonding: with the resin's tensile strength the resin bonds' F_c is calibrated on the dense
/// reference, and the interface defaults to it. The first bond to break under uniaxial stress
/// along the carbon fiber is a resin bond (the fiber carries the load; the interface is hardly
/// strained), across it an interface bond (the stress concentrates at the fiber). An interface
/// 10 × weaker breaks first along the fiber too, at exactly 1/10 of its strain (the break value
/// is ∝ 1/F_c in the same linear state).
#[test]
fn a_weaker_interface_breaks_first() {
    let strong = case_text()
        .replace("length = 60e-6", "length = 30e-6")
        .replace("segments = 10", "segments = 6")
        .replace(
            "density = 1250.0",
            "density = 1250.0\ntensile_strength = 60e6",
        );
    let bonded = run(&strong);
    let fc = get(&bonded, "calibration.critical_force_n");
    let text = |s: &StudyOutput, key: &str| s.summary[key].as_str().unwrap().to_string();
    assert_eq!(text(&bonded, "axial_first_break"), "resin");
    assert_eq!(text(&bonded, "transverse_first_break"), "interface");
    let weak = run(&strong.replace(
        "[test]",
        &format!("[resin]\nfiber_bond_strength = {:e}\n\n[test]", 0.1 * fc),
    ));
    assert_eq!(text(&weak, "axial_first_break"), "interface");
    for dir in ["axial", "transverse"] {
        let key = format!("{dir}_first_break_strain_interface");
        let ratio = get(&weak, &key) / get(&bonded, &key);
        assert!((ratio - 0.1).abs() < 1e-9, "{key}: {ratio}");
        let key = format!("{dir}_first_break_strain_resin");
        assert!((get(&weak, &key) / get(&bonded, &key) - 1.0).abs() < 1e-9);
    }
    println!(
        "first breaks (strain): axial resin {:.4e}, interface {:.4e}; transverse resin {:.4e}, \
         interface {:.4e}",
        get(&bonded, "axial_first_break_strain_resin"),
        get(&bonded, "axial_first_break_strain_interface"),
        get(&bonded, "transverse_first_break_strain_resin"),
        get(&bonded, "transverse_first_break_strain_interface")
    );
}

/// The infused particle model: the fiber closes through the box (one chain sphere dropped, the
/// chain bonds as many as the spheres), one fiber–resin bond per bonded resin sphere with the
/// keys' constants, and the export deck's bond types carry them; LAMMPS (`FIBERMECH_LMP`)
/// relaxes the uniaxial strain along the fiber to our σ_zz = C_zz ε.
#[test]
fn the_exported_infused_deck_gives_the_same_stress_in_lammps() {
    use fibermech::bridge::study::export_lammps_deck;
    use fibermech::bridge::study::infused_stiffness::calibrated_model;
    use fibermech::bridge::study::resin_steps::{NetworkModel, EXPORT_STRAIN};
    let text = case_text().replace(
        "[test]",
        "[resin]\nfiber_bond_stiffness = 5.0e3\nfiber_bond_strength = 2.0e-3\n\n[test]",
    );
    let case = parse(&text);
    let (infused, _) = case.infusion().unwrap();
    let (calibration, model) = calibrated_model(&case, case.fibers()).unwrap();
    let n_fiber = model.fiber_particles;
    assert_eq!(n_fiber, 10, "11 chain spheres, the last the first's image");
    assert_eq!(model.count(BondKind::Fiber), 10);
    assert_eq!(model.count(BondKind::Resin), infused.bonds.len());
    assert_eq!(model.count(BondKind::Interface), infused.fiber_bonds.len());
    for (k, kind) in model.kind.iter().enumerate() {
        let s = &model.system.bonds.stiffness[k];
        let c = &model.system.bonds.critical[k];
        match kind {
            BondKind::Interface => {
                assert_eq!(s.normal, 5.0e3);
                assert_eq!(c.normal_force, 2.0e-3);
                let [a, b] = model.system.bonds.pair[k];
                assert!(a.min(b) < n_fiber && a.max(b) >= n_fiber);
            }
            BondKind::Resin => {
                assert_eq!(s.normal, calibration.constants.normal_stiffness);
                assert!(c.normal_force.is_infinite());
            }
            BondKind::Fiber => assert!(model.system.bonds.pair[k].iter().all(|&i| i < n_fiber)),
        }
    }
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("infused_export");
    let _ = std::fs::remove_dir_all(&dir);
    export_lammps_deck(&case, &dir).unwrap();
    let data = std::fs::read_to_string(dir.join("fibermech.data")).unwrap();
    let script = std::fs::read_to_string(dir.join("in.fibermech.lmp")).unwrap();
    assert!(data.contains(&format!(
        "{} atoms\n{} bonds\n2 atom types",
        model.system.particles.len(),
        model.system.bonds.len()
    )));
    assert!(script.contains("boundary p p p"));
    assert!(script.contains("change_box all z scale"));
    assert!(script.contains("break yes"));
    // The interface bond type: k_n = 5e3 N/m, critical force 2e-3 N (5th coefficient).
    let interface = (1..)
        .map(|t| common::bond_coefficients(&script, t))
        .find(|c| c[0] == 5.0e3)
        .unwrap();
    assert_eq!(interface[4], 2.0e-3);
    let Some(lmp) = common::lammps() else { return };
    let mut network = NetworkModel::from_system(&case, model.system, 2.0 * infused.radius);
    let ours = network.stiffness_columns_at(EXPORT_STRAIN).unwrap()[2][2] * EXPORT_STRAIN;
    let theirs = common::printed(&common::run_exported_deck(&lmp, &dir), "stress_zz_pa");
    println!("σ_zz: LAMMPS {theirs:.9e} Pa, ours {ours:.9e} Pa");
    assert!(
        (theirs / ours - 1.0).abs() < 1e-6,
        "LAMMPS σ_zz {theirs} vs ours {ours}"
    );
}

#[test]
fn bad_input_names_the_key() {
    let text = case_text();
    let error = |text: &str| {
        parse_case(text, Path::new("test.toml"))
            .err()
            .unwrap_or_else(|| panic!("accepted:\n{text}"))
            .to_string()
    };
    let with_resin = |line: &str| text.replace("[test]", &format!("[resin]\n{line}\n\n[test]"));
    let e = error(&with_resin("fiber_bond_stiffness = -1.0"));
    assert!(e.contains("resin.fiber_bond_stiffness"), "{e}");
    let e = error(&with_resin("fiber_bond_strength = nan"));
    assert!(e.contains("resin.fiber_bond_strength"), "{e}");
    let e = error(&with_resin("fiber_bond_conductance = 1e-7"));
    assert!(e.contains("resin.fiber_bond_conductance"), "{e}");
    // The fibers must run through the box along through_axis.
    let e = error(&text.replace("through_axis = \"z\"", "through_axis = \"x\""));
    assert!(e.contains("infusion.through_axis"), "{e}");
    let e = error(&text.replace("through_axis = \"z\"", "through_axis = \"w\""));
    assert!(e.contains("through_axis"), "{e}");
    let e = error(&text.replace("through_axis = \"z\"\n", ""));
    assert!(e.contains("infusion.through_axis"), "{e}");
    let e = error(&text.replace("strain = 1e-5", "strain = -1e-5"));
    assert!(e.contains("test.strain"), "{e}");
    let e = error(&text.replace("representation = \"particle\"", "representation = \"line\""));
    assert!(e.contains("representation"), "{e}");
    // The conductivity test pads the fibers' ends: through_axis is refused there.
    let conductivity = text
        .replace(
            "kind = \"infused_stiffness\"\nstrain = 1e-5",
            "kind = \"conductivity\"\nt_hot = 400.0\nt_cold = 300.0",
        )
        .replace("density = 1780.0", "density = 1780.0\nconductivity = 6.83")
        .replace("density = 1250.0", "density = 1250.0\nconductivity = 0.25");
    let e = error(&conductivity);
    assert!(e.contains("infusion.through_axis"), "{e}");
    // Fiber–resin bond constants need [infusion].
    let network = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join("resin_dense_shear_phenolic.toml");
    let network = std::fs::read_to_string(network).unwrap();
    for key in ["fiber_bond_stiffness", "fiber_bond_strength"] {
        let e = error(&format!("{network}\n[resin]\n{key} = 1e-3\n"));
        assert!(
            e.contains(&format!("resin.{key}")) && e.contains("[infusion]"),
            "{e}"
        );
    }
}
