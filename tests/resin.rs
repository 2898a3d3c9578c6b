//! The resin network as a material (issue 14 items 4 and 5): the bond constants calibrated on
//! the dense network reproduce E and κ exactly for resins other than the validation cases'
//! (a ν < 1/4 resin with shear bonds, another strength), the Poisson ratio and shear modulus
//! against the affine law, a porous or sparser network keeping the dense network's bond
//! constants (so both its modulus and conductivity fall), and bad input.

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use std::path::Path;

mod common;

/// A 100-sphere network case: `geometry` and `resin` extra lines, the `[test]` table.
fn case(geometry: &str, resin: &str, test: &str) -> String {
    format!(
        "name = \"resin\"\nrepresentation = \"particle\"\n\
         [[material]]\nname = \"resin\"\nyoungs_modulus = 3.0e9\nshear_modulus = 1.2e9\n\
         density = 1200.0\nconductivity = 0.3\ntensile_strength = 80e6\n\
         [geometry]\nkind = \"resin_network\"\nparticles = 100\ndiameter = 4.0e-6\n\
         material = \"resin\"\npressure = 1.0e5\nbonding_radius = 6.0e-6\nseed = 7\n{geometry}\n\
         {resin}\n[test]\n{test}\n"
    )
}

fn run(text: &str) -> StudyOutput {
    let case = parse_case(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    run_case(&case, &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn get(out: &StudyOutput, key: &str) -> f64 {
    out.get(key)
        .unwrap_or_else(|| panic!("no `{key}` in {:?}", out.summary))
}

#[test]
fn a_resin_below_a_quarter_is_reached_with_shear_bonds() {
    // ν = 0.2 < 1/4: k_s/k_n = (1 − 4ν)/(1 + ν) = 1/6. E is exact after the rescaling; the
    // measured ν and G depart from the affine values by the non-affine relaxation only.
    let resin = "[resin]\nyoungs_modulus = 3.5e9\npoisson_ratio = 0.2";
    let out = run(&case("", resin, "kind = \"resin_shear\""));
    assert!((get(&out, "calibration.shear_stiffness_ratio") - 1.0 / 6.0).abs() < 1e-12);
    assert_eq!(out.summary["calibration.poisson_ratio_clamped"], false);
    let e = get(&out, "calibration.dense_youngs_modulus_pa");
    assert!((e / 3.5e9 - 1.0).abs() < 1e-9, "{e}");
    let nu = get(&out, "calibration.dense_poisson_ratio");
    assert!((nu - 0.2).abs() < 0.03, "ν = {nu} against the affine 0.2");
    // Isotropy: G = E/(2(1 + ν)) with the network's own ν (both along x), to the sampling
    // anisotropy of 100 spheres (the three planes' G differ by a few per cent).
    let g = get(&out, "shear_modulus_pa");
    let isotropic = e / (2.0 * (1.0 + nu));
    assert!((g / isotropic - 1.0).abs() < 0.05, "G = {g} vs {isotropic}");
    assert!(get(&out, "shear_modulus_spread_pa") < 0.1 * g);
}

#[test]
fn the_dense_network_reproduces_the_conductivity_of_any_resin() {
    let out = run(&case(
        "",
        "[resin]\nconductivity = 0.17",
        "kind = \"conductivity\"\nt_hot = 301.0\nt_cold = 300.0\naxis = \"y\"",
    ));
    let k = get(&out, "conductivity_w_per_mk");
    assert!((k / 0.17 - 1.0).abs() < 1e-9, "{k}");
    // Calibrated along the test's axis, y.
    assert_eq!(out.summary["axis"], "y");
    // Affine conduction κ = S g/3: the network is within a few per cent of it.
    let f = get(&out, "calibration.conductance_factor");
    assert!((f - 1.0).abs() < 0.05, "{f}");
    let g_affine = 3.0 * 0.17 / get(&out, "calibration.bond_length_moment_per_m");
    assert!((get(&out, "calibration.affine_conductance_w_per_k") / g_affine - 1.0).abs() < 1e-12);
}

#[test]
fn the_dense_network_reproduces_the_strength_it_is_calibrated_to() {
    let out = run(&case(
        "",
        "",
        // Past the peak (ε ≈ 0.026) a remnant of this 100-sphere sample carries 5.8 % of the
        // peak at ε = 0.1 (the pressure-staged packing of seed 7), above the 5 % of failure:
        // stretched to 0.2.
        "kind = \"resin_tension\"\nstrain = 0.2\nsteps = 8",
    ));
    assert!((get(&out, "youngs_modulus_pa") / 3.0e9 - 1.0).abs() < 1e-9);
    let sigma = get(&out, "strength_pa");
    assert!((sigma / 80e6 - 1.0).abs() < 0.01, "{sigma}");
    assert_eq!(out.summary["failed"], true);
    assert!(get(&out, "broken_bonds") > 0.0);
    let strain = get(&out, "failure_strain");
    assert!(
        strain > 0.5 * 80e6 / 3.0e9 && strain < 3.0 * 80e6 / 3.0e9,
        "{strain}"
    );
    // The history reaches the peak and falls past it.
    let stress = out.history.column("stress_pa").unwrap();
    let last = *stress.last().unwrap();
    assert!(last < 0.05 * sigma, "{last}");
}

#[test]
fn pores_and_a_smaller_bonding_radius_keep_the_dense_bonds_and_lower_modulus_and_conductivity() {
    let shear = "kind = \"resin_shear\"";
    let heat = "kind = \"conductivity\"\nt_hot = 301.0\nt_cold = 300.0";
    let reference = "[resin]\ncalibration_bonding_radius = 6.0e-6";
    let dense = (
        run(&case("", reference, shear)),
        run(&case("", reference, heat)),
    );
    let porous_geometry = "porosity = 0.1\npore_radius = 4.0e-6";
    let porous = (
        run(&case(porous_geometry, reference, shear)),
        run(&case(porous_geometry, reference, heat)),
    );
    let sparse = |test: &str| {
        case("", reference, test).replace(
            "bonding_radius = 6.0e-6\nseed",
            "bonding_radius = 5.0e-6\nseed",
        )
    };
    let sparse = (run(&sparse(shear)), run(&sparse(heat)));
    for other in [&porous, &sparse] {
        for key in [
            "calibration.normal_stiffness_n_per_m",
            "calibration.bond_length_moment_per_m",
        ] {
            assert_eq!(get(&other.0, key), get(&dense.0, key), "{key}");
        }
        assert_eq!(
            get(&other.1, "calibration.conductance_w_per_k"),
            get(&dense.1, "calibration.conductance_w_per_k")
        );
        assert!(get(&other.0, "shear_modulus_pa") < get(&dense.0, "shear_modulus_pa"));
        assert!(get(&other.1, "conductivity_w_per_mk") < get(&dense.1, "conductivity_w_per_mk"));
    }
    assert!(get(&sparse.0, "mean_bonds_per_particle") < get(&dense.0, "mean_bonds_per_particle"));
    assert!((get(&porous.0, "porosity") - 0.1).abs() < 0.01);
}

#[test]
fn bad_input_names_the_key() {
    let parse = |text: &str| parse_case(text, Path::new("test.toml"));
    let shear = "kind = \"resin_shear\"";
    let cases = [
        (
            case("", "[resin]\nyoungs_modulu = 3e9", shear),
            "resin.youngs_modulu",
        ),
        (
            case(
                "",
                "[resin]\npoisson_ratio = 0.2\nshear_modulus = 1e9",
                shear,
            ),
            "resin.poisson_ratio",
        ),
        (
            case("", "[resin]\npoisson_ratio = 0.7", shear),
            "resin.poisson_ratio",
        ),
        (
            case("", "[resin]\nconductivity = -1.0", shear),
            "resin.conductivity",
        ),
        (
            case("", "[resin]\ncalibration_bonding_radius = 1e-6", shear),
            "resin.calibration_bonding_radius",
        ),
        (
            case("", "", "kind = \"resin_shear\"\nshear_strain = 0.5"),
            "test.shear_strain",
        ),
        (
            case(
                "",
                "",
                "kind = \"resin_tension\"\nstrain = -0.01\nsteps = 3",
            ),
            "test.strain",
        ),
        (
            case("", "", "kind = \"resin_tension\"\nstrain = 0.01\nsteps = 0"),
            "test.steps",
        ),
        (
            case(
                "",
                "[particle.rupture]\nenabled = true",
                "kind = \"resin_tension\"\nstrain = 0.01\nsteps = 3",
            ),
            "particle.rupture.enabled",
        ),
        (
            case(
                "",
                "",
                "kind = \"conductivity\"\nt_hot = 301.0\nt_cold = 300.0\napplied_strain = 0.01",
            ),
            "test.applied_strain",
        ),
        (
            case("", "", "kind = \"tension\"\nstrain = 0.01\nsteps = 2"),
            "test.kind",
        ),
    ];
    for (text, field) in &cases {
        let e = parse(text).unwrap_err();
        assert_eq!(&e.field, field, "{e}\n{text}");
    }
    // A network test on fibers, and [resin] on a fiber test.
    let fibers = "name = \"f\"\nrepresentation = \"particle\"\n[[material]]\nname = \"A\"\n\
                  youngs_modulus = 1e9\nshear_modulus = 4e8\ndensity = 1000.0\n\
                  [geometry]\nkind = \"straight_fiber\"\nlength = 1e-3\nradius = 1e-5\n\
                  segments = 4\nmaterial = \"A\"\n";
    let e = parse(&format!("{fibers}[test]\nkind = \"resin_shear\"\n")).unwrap_err();
    assert_eq!(e.field, "test.kind", "{e}");
    let e = parse(&format!(
        "{fibers}[resin]\n[test]\nkind = \"tension\"\nstrain = 0.01\nsteps = 2\n"
    ))
    .unwrap_err();
    assert_eq!(e.field, "resin", "{e}");
    // A strength test without a strength: the run says which key to give.
    let text = case("", "", "kind = \"resin_tension\"\nstrain = 0.01\nsteps = 3")
        .replace("tensile_strength = 80e6\n", "");
    let loaded = parse(&text).unwrap();
    let e = run_case(&loaded, &mut Recorder::silent()).unwrap_err();
    assert!(e.to_string().contains("tensile_strength"), "{e}");
}

#[test]
fn generate_writes_a_network_for_paraview() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resin_generate_vtk");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("net.toml");
    std::fs::write(&case_path, case("", "", "kind = \"resin_shear\"")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .arg("generate")
        .arg(&case_path)
        .arg("--out")
        .arg(dir.join("net.json"))
        .arg("--vtk")
        .arg(dir.join("net.vtp"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let spheres = std::fs::read(dir.join("net.vtp")).unwrap();
    let bonds = std::fs::read(dir.join("net_bonds.vtp")).unwrap();
    let header =
        |bytes: &[u8]| String::from_utf8_lossy(&bytes[..bytes.len().min(4000)]).into_owned();
    let (s, b) = (header(&spheres), header(&bonds));
    assert!(
        s.contains("NumberOfPoints=\"100\"") && s.contains("NumberOfVerts=\"100\""),
        "{s}"
    );
    assert!(
        s.contains("Name=\"bond_count\"") && s.contains("Name=\"radius\""),
        "{s}"
    );
    let n_bonds = summary["bonds"].as_u64().unwrap();
    assert!(b.contains(&format!("NumberOfLines=\"{n_bonds}\"")), "{b}");
}

/// `export-lammps` of a network: the deck (periodic box, bonds, calibrated bond coefficients)
/// run by LAMMPS (`FIBERMECH_LMP`; skipped without it outside CI) relaxes a uniaxial strain to
/// the stress of our static solve of the same network, σ_xx = C_xx ε; in an orthogonal and in a
/// triclinic box (`geometry.tilt_factors`: the data file's `xy xz yz` line, the tilts stretched
/// with the box).
#[test]
fn the_exported_network_deck_gives_the_same_stress_in_lammps() {
    use fibermech::bridge::study::export_lammps_deck;
    use fibermech::bridge::study::resin_steps::{calibrate, Needs, NetworkModel, EXPORT_STRAIN};
    let path = Path::new("validation/resin_dense_shear_phenolic.toml");
    let orthogonal = std::fs::read_to_string(path).unwrap();
    let triclinic = orthogonal.replace(
        "[geometry]\n",
        "[geometry]\ntilt_factors = [0.3, -0.2, 0.25]\n",
    );
    assert_ne!(orthogonal, triclinic);
    for (name, text) in [("orthogonal", orthogonal), ("triclinic", triclinic)] {
        let case = parse_case(&text, path).unwrap();
        let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("resin_export_{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        export_lammps_deck(&case, &dir).unwrap();
        let data = std::fs::read_to_string(dir.join("fibermech.data")).unwrap();
        let script = std::fs::read_to_string(dir.join("in.fibermech.lmp")).unwrap();
        let (set, summary) = case.particle_set().unwrap();
        assert!(data.contains(&format!(
            "{} atoms\n{} bonds",
            set.positions.len(),
            set.bonds.len()
        )));
        assert!(script.contains("boundary p p p"));
        assert_eq!(data.contains(" xy xz yz"), name == "triclinic", "{data}");
        // One bond type: every bond has the calibrated k_n (first coefficient).
        let calibration = calibrate(
            &case,
            Needs {
                mechanics: true,
                ..Needs::default()
            },
        )
        .unwrap();
        let coeff = common::bond_coefficients(&script, 1);
        assert!(!script.contains("bond_coeff 2 "));
        assert!((coeff[0] / calibration.constants.normal_stiffness - 1.0).abs() < 1e-6);
        let Some(lmp) = common::lammps() else { return };
        let mut model =
            NetworkModel::new(&case, set, &calibration.constants, summary.packed_particles)
                .unwrap();
        let ours = model.stiffness_columns().unwrap()[0][0] * EXPORT_STRAIN;
        let theirs = common::printed(&common::run_exported_deck(&lmp, &dir), "stress_xx_pa");
        assert!(
            (theirs / ours - 1.0).abs() < 1e-8,
            "{name}: LAMMPS σ_xx {theirs} vs ours {ours}"
        );
    }
}

/// Results do not depend on the thread count: a network's shear and tension (Newton solves,
/// break events) and conductivity through the CLI on 1 and 2 threads write identical summaries
/// and histories.
#[test]
fn network_tests_are_identical_on_one_and_two_threads() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resin_threads");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tests = [
        ("shear", "kind = \"resin_shear\"".to_string()),
        (
            "tension",
            "kind = \"resin_tension\"\nstrain = 0.1\nsteps = 2".to_string(),
        ),
        (
            "heat",
            "kind = \"conductivity\"\nt_hot = 301.0\nt_cold = 300.0".to_string(),
        ),
    ];
    for (name, test) in &tests {
        let case_path = dir.join(format!("{name}.toml"));
        // 60 spheres keep the tension run short.
        let text = case("", "", test).replace("particles = 100", "particles = 60");
        std::fs::write(&case_path, text).unwrap();
        let mut outputs = Vec::new();
        for threads in [1, 2] {
            let out_dir = dir.join(format!("{name}_{threads}"));
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
                .env("RAYON_NUM_THREADS", threads.to_string())
                .arg("run")
                .arg(&case_path)
                .arg("--out")
                .arg(&out_dir)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let read = |f: &str| std::fs::read(out_dir.join(f)).unwrap();
            outputs.push((read("summary.json"), read("history.csv")));
        }
        assert!(outputs[0] == outputs[1], "{name}: 1 and 2 threads differ");
    }
}

/// Oscillatory shear of a network whose dampers are proportional to its springs (bpm/spring,
/// normal damping γ_n = 2ζ√(k_n m*), equal masses: C = τK with τ = 2ζ√(m*/k_n), m* = m/2) is a
/// Kelvin–Voigt solid: G′ = G, G″ = ωτG, tan δ = ωτ at every frequency.
#[test]
fn oscillatory_shear_of_a_spring_network_is_kelvin_voigt() {
    let zeta = 0.3;
    let text = case(
        "",
        &format!("[particle]\nbond_model = \"spring\"\nbond_damping_ratio = {zeta}"),
        "kind = \"oscillatory_shear\"\nfrequencies = [0.1, 1.0, 10.0]",
    );
    let out = run(&text);
    let shear = run(&case(
        "",
        "[particle]\nbond_model = \"spring\"",
        "kind = \"resin_shear\"\nshear_strain = 1e-5",
    ));
    let g = get(&shear, "shear_modulus_pa");
    assert!((get(&out, "storage_modulus_pa") / g - 1.0).abs() < 1e-9);
    let m = get(&out, "particle_mass_kg");
    let k = get(&out, "calibration.normal_stiffness_n_per_m");
    let tau = 2.0 * zeta * (0.5 * m / k).sqrt();
    let f = out.history.column("frequency_hz").unwrap();
    let tan = out.history.column("tan_delta").unwrap();
    let loss = out.history.column("loss_modulus_pa").unwrap();
    assert_eq!(f, [0.1, 1.0, 10.0]);
    for i in 0..3 {
        let omega = 2.0 * std::f64::consts::PI * f[i];
        // Exact but for the geometric nonlinearity of the 1e-5 amplitude.
        assert!(
            (tan[i] / (omega * tau) - 1.0).abs() < 1e-5,
            "{} vs {}",
            tan[i],
            omega * tau
        );
        assert!((loss[i] / (omega * tau * g) - 1.0).abs() < 1e-5);
    }
    // Too fast for the low-frequency limit, or no frequencies: named.
    let fast = case("", "", "kind = \"oscillatory_shear\"\nfrequencies = [1e9]");
    let loaded = parse_case(&fast, Path::new("test.toml")).unwrap();
    let e = run_case(&loaded, &mut Recorder::silent()).unwrap_err();
    assert!(e.to_string().contains("test.frequencies"), "{e}");
    for bad in [
        "frequencies = []",
        "frequencies = [-1.0]",
        "frequencies = [1.0]\namplitude = 0.5",
    ] {
        let text = case("", "", &format!("kind = \"oscillatory_shear\"\n{bad}"));
        let e = parse_case(&text, Path::new("test.toml")).unwrap_err();
        assert!(e.field.starts_with("test."), "{e}");
    }
}
