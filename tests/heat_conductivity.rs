//! Conductivity study: single chains, stretched chains, 7-fiber yarns (straight, twisted, helical),
//! contact conduction, direct against explicit, and the validation cases.

use fibermech::bridge::geometry::{straight_fiber, Fiber, FiberSet};
use fibermech::bridge::output::report::{StudyError, StudyOutput};
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{load_case, parse_case, LoadedCase};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const KYNOL: &str = r#"
[[material]]
name = "kynol"
youngs_modulus = 3.8e9
shear_modulus = 1.4e9
density = 1270.0
conductivity = 0.2
heat_capacity = 1300.0
"#;

const IM7: &str = r#"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
conductivity = 5.4
heat_capacity = 710.0
"#;

/// A case on one straight fiber of `material` along `direction`; `test` is the body of the
/// `[test]` table after `kind = "conductivity"`, `extra` any further tables.
fn case(
    materials: &str,
    material: &str,
    radius: f64,
    direction: &str,
    test: &str,
    extra: &str,
) -> LoadedCase {
    let text = format!(
        r#"
name = "conductivity"
representation = "particle"
{materials}
[geometry]
kind = "straight_fiber"
length = 1.0e-3
radius = {radius:e}
segments = 1
material = "{material}"
direction = {direction}
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
{test}
{extra}
"#
    );
    parse_case(&text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn run(case: &LoadedCase, fibers: &FiberSet) -> StudyOutput {
    case.study
        .run(case, fibers, &mut Recorder::silent())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn run_own(case: &LoadedCase) -> StudyOutput {
    run(case, &case.fibers().clone())
}

fn k(out: &StudyOutput) -> f64 {
    out.get("conductivity_w_per_mk").unwrap()
}

/// A 1 + 6 yarn along x of `length`: a straight centre fiber and six fibers at radius ρ = 2r
/// (touching the centre), phases kπ/3, wound as stress-free helices with `twist` τ (rad/m):
/// (y, z) = ρ (cos(kπ/3 + τx), sin(kπ/3 + τx)). Each fiber is a polyline of `segments` segments.
/// Helix length factor 1/cos α with tan α = ρτ.
pub fn seven_fiber_yarn(
    radius: f64,
    length: f64,
    twist: f64,
    segments: usize,
    material: &str,
) -> FiberSet {
    let rho = 2.0 * radius;
    let mut fibers = vec![straight_fiber(
        length,
        radius,
        [1.0, 0.0, 0.0],
        [0.0; 3],
        segments,
        material,
    )];
    for k in 0..6 {
        let phase = k as f64 * PI / 3.0;
        let points = (0..=segments)
            .map(|m| {
                let x = length * m as f64 / segments as f64;
                let (s, c) = (phase + twist * x).sin_cos();
                [x, rho * c, rho * s]
            })
            .collect();
        fibers.push(Fiber {
            points,
            radius,
            material: material.to_string(),
            twist: 0.0,
        });
    }
    FiberSet { fibers }
}

fn validation_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("validation")
}

/// The 7-fiber geometries the validation cases read: (file name, yarn). Kynol, r = 7 µm,
/// 1 mm long; straight and with the seeds' twist 0.1 rad/mm.
fn validation_fiber_files() -> Vec<(&'static str, FiberSet)> {
    vec![
        (
            "fibers/yarn7_straight_kynol.json",
            seven_fiber_yarn(7e-6, 1e-3, 0.0, 1, "kynol"),
        ),
        (
            "fibers/yarn7_helix_kynol.json",
            seven_fiber_yarn(7e-6, 1e-3, 100.0, 100, "kynol"),
        ),
    ]
}

/// The committed fiber files are what `seven_fiber_yarn` makes; run with
/// `FIBERMECH_WRITE_FIBERS=1` to (re)write them.
#[test]
fn validation_fiber_files_match_generator() {
    for (name, set) in validation_fiber_files() {
        let path = validation_dir().join(name);
        if std::env::var_os("FIBERMECH_WRITE_FIBERS").is_some() {
            std::fs::write(&path, serde_json::to_string(&set).unwrap()).unwrap();
        }
        let stored = fibermech::bridge::geometry::spec::load_fiber_set(&path).unwrap();
        // serde_json's float parsing may differ from the written value in the last bit.
        let same = stored.fibers.len() == set.fibers.len()
            && stored.fibers.iter().zip(&set.fibers).all(|(a, b)| {
                a.radius == b.radius
                    && a.material == b.material
                    && a.points.len() == b.points.len()
                    && a.points
                        .iter()
                        .flatten()
                        .zip(b.points.iter().flatten())
                        .all(|(x, y)| (x - y).abs() <= 1e-15 * x.abs().max(y.abs()))
            });
        assert!(same, "{name} differs from seven_fiber_yarn: rewrite it");
    }
}

/// Every `validation/conductivity_*.toml` and `validation/line_conductivity_*.toml` case meets
/// its `[[expected]]` values.
#[test]
fn validation_cases_pass() {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(validation_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            (name.starts_with("conductivity_") || name.starts_with("line_conductivity_"))
                && name.ends_with(".toml")
        })
        .collect();
    paths.sort();
    assert!(paths.len() >= 11, "{paths:?}");
    for path in paths {
        let case = load_case(&path).unwrap_or_else(|e| panic!("{e}"));
        let out = run(&case, &case.fibers().clone());
        assert!(!case.expected.is_empty(), "{}", path.display());
        for e in &case.expected {
            let got = out
                .get(&e.quantity)
                .unwrap_or_else(|| panic!("{}: no {}", path.display(), e.quantity));
            let rel = (got - e.value).abs() / e.value.abs();
            println!(
                "{}: {} = {got:.12e}, expected {:.12e}, rel {rel:.2e} (tol {:e})",
                case.name, e.quantity, e.value, e.tolerance
            );
            assert!(
                rel <= e.tolerance,
                "{}: {} = {got}, expected {} ± {}",
                path.display(),
                e.quantity,
                e.value,
                e.tolerance
            );
        }
    }
}

#[test]
fn single_chain_conductivity_is_the_input_conductivity() {
    for (materials, name, radius, k_in, direction, heat) in [
        (IM7, "IM7", 2.6e-6, 5.4, "[1.0, 0.0, 0.0]", ""),
        (
            KYNOL,
            "kynol",
            7e-6,
            0.2,
            "[0.0, 0.0, 1.0]",
            "[heat]\nspacing = 3.3e-6",
        ),
        (
            KYNOL,
            "kynol",
            7e-6,
            0.2,
            "[0.0, -1.0, 0.0]",
            "[heat]\nspacing = 2.0e-5",
        ),
    ] {
        let out = run_own(&case(materials, name, radius, direction, "", heat));
        assert!(
            (k(&out) / k_in - 1.0).abs() < 1e-10,
            "{name} {direction}: {}",
            k(&out)
        );
        assert!(
            (out.get("reference_area_m2").unwrap() / (PI * radius * radius) - 1.0).abs() < 1e-14
        );
        assert!((out.get("length_m").unwrap() / 1e-3 - 1.0).abs() < 1e-12);
        assert_eq!(out.get("steps_to_steady_state"), Some(0.0));
        assert!(out.get("heat_balance").unwrap() < 1e-10);
    }
}

#[test]
fn stretched_chain_loses_conductance_as_the_constant_volume_law_says() {
    let k0 = k(&run_own(&case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        "",
        "",
    )));
    for eps in [0.01f64, 0.05, -0.02, 0.3] {
        let out = run_own(&case(
            IM7,
            "IM7",
            2.6e-6,
            "[1.0, 0.0, 0.0]",
            &format!("applied_strain = {eps}"),
            "",
        ));
        let ratio = k(&out) / k0;
        let expected = (1.0 + eps).powi(-2);
        assert!(
            (ratio / expected - 1.0).abs() < 1e-10,
            "eps {eps}: {ratio} vs {expected}"
        );
    }
}

/// Twisting a straight 1 + 6 bundle by τ stretches each outer bond from l₀ to
/// l = √(l₀² + (2ρ sin(τl₀/2))²), so its conductance falls by l₀²/l² (→ cos²α, tan α = ρτ, as
/// l₀ → 0); the centre fiber is unchanged, all spheres at one axial station stay at one
/// temperature, and contacts carry nothing.
#[test]
fn twisting_a_straight_bundle_lowers_conductivity_by_cos_squared() {
    let (radius, tau) = (7e-6, 1.0e4); // 10 rad/mm: ρτ = 0.14
    let straight = seven_fiber_yarn(radius, 1e-3, 0.0, 1, "kynol");
    let base = case(
        KYNOL,
        "kynol",
        radius,
        "[1.0, 0.0, 0.0]",
        "contact_conductance = 1.0e5",
        "",
    );
    let k_straight = k(&run(&base, &straight));
    assert!((k_straight / 0.2 - 1.0).abs() < 1e-10, "{k_straight}");
    let twisted_case = case(
        KYNOL,
        "kynol",
        radius,
        "[1.0, 0.0, 0.0]",
        &format!("contact_conductance = 1.0e5\napplied_twist = {tau}"),
        "",
    );
    let out = run(&twisted_case, &straight);
    let ratio = k(&out) / k_straight;
    let rho = 2.0 * radius;
    let l0 = 1e-3 / (1e-3f64 / (2.0 * radius)).round();
    let tan_discrete = 2.0 * rho * (0.5 * tau * l0).sin() / l0;
    let exact = (1.0 + 6.0 / (1.0 + tan_discrete.powi(2))) / 7.0;
    let cos2 = 1.0 / (1.0 + (rho * tau).powi(2));
    let continuum = (1.0 + 6.0 * cos2) / 7.0;
    println!("applied twist: ratio {ratio:.9}, discrete law {exact:.9}, (1 + 6 cos²α)/7 = {continuum:.9}");
    assert!(ratio < 1.0);
    assert!((ratio / exact - 1.0).abs() < 1e-11);
    assert!(((1.0 - ratio) / (1.0 - continuum) - 1.0).abs() < 0.005);
}

/// Stress-free helices (the yarn generator's geometry): bonds at rest, each outer fiber a rod of
/// length L / cos α, so its conductance falls by cos α only. The chain follows the helix by
/// chords: n bonds of axial pitch Δx = L/n, each c = √(Δx² + (2ρ sin(τΔx/2))²) long, so the
/// outer fiber conducts k̂ / (n c) and the ratio is (1 + 6 L/(n c))/7 → (1 + 6 cos α)/7.
#[test]
fn helical_yarn_conducts_less_than_straight_bundle_by_path_length() {
    let (radius, tau, length) = (7e-6, 1.0e4, 1e-3);
    let c = case(KYNOL, "kynol", radius, "[1.0, 0.0, 0.0]", "", "");
    let k_straight = k(&run(&c, &seven_fiber_yarn(radius, length, 0.0, 1, "kynol")));
    let k_helix = k(&run(
        &c,
        &seven_fiber_yarn(radius, length, tau, 4000, "kynol"),
    ));
    let rho = 2.0 * radius;
    let cos = 1.0 / (1.0 + (rho * tau).powi(2)).sqrt();
    let n = (length / cos / (2.0 * radius)).round();
    let dx = length / n;
    let chord = (dx * dx + (2.0 * rho * (0.5 * tau * dx).sin()).powi(2)).sqrt();
    let chord_law = (1.0 + 6.0 * length / (n * chord)) / 7.0;
    let path_law = (1.0 + 6.0 * cos) / 7.0;
    let ratio = k_helix / k_straight;
    println!(
        "helix: ratio {ratio:.9}, chords {chord_law:.9}, (1 + 6 cos α)/7 = {path_law:.9}, (1 + 6 cos²α)/7 = {:.9}",
        (1.0 + 6.0 * cos * cos) / 7.0
    );
    assert!(k_helix < k_straight);
    assert!(
        ((1.0 - ratio) / (1.0 - chord_law) - 1.0).abs() < 1e-4,
        "{ratio} vs {chord_law}"
    );
    assert!(
        ((1.0 - ratio) / (1.0 - path_law) - 1.0).abs() < 0.005,
        "{ratio} vs {path_law}"
    );
}

/// Two fibers in series through one contact: A from x = 0 to 0.5 mm (hot end), B from 0.5 mm to
/// 1 mm (cold end) displaced by d < 2R in y, so only their facing end spheres overlap.
/// 1/G = L_A/k̂ + 1/G_c + L_B/k̂, G_c = h π a² or 2 k_c a, a = √(R* δ), R* = R/2, δ = 2R − d.
#[test]
fn contact_conduction_in_series_matches_analytic() {
    let (radius, d) = (2.6e-6, 4.8e-6);
    let a_fiber = straight_fiber(0.5e-3, radius, [1.0, 0.0, 0.0], [0.0; 3], 1, "IM7");
    let b_fiber = straight_fiber(0.5e-3, radius, [1.0, 0.0, 0.0], [0.5e-3, d, 0.0], 1, "IM7");
    let fibers = FiberSet {
        fibers: vec![a_fiber, b_fiber],
    };
    let khat = 5.4 * PI * radius * radius;
    // Sphere radius: half the actual spacing, 0.5 mm over round(0.5 mm / 2r) bonds.
    let r = 0.5 * 0.5e-3 / (0.5e-3 / (2.0 * radius)).round();
    let a = (0.5 * r * (2.0 * r - d)).sqrt();
    for (key, value, g_c) in [
        ("contact_conductance", 2.0e6, 2.0e6 * PI * a * a),
        ("contact_conductivity", 5.0, 2.0 * 5.0 * a),
    ] {
        let c = case(
            IM7,
            "IM7",
            radius,
            "[1.0, 0.0, 0.0]",
            &format!("{key} = {value:e}"),
            "",
        );
        let out = run(&c, &fibers);
        assert_eq!(out.get("contacts"), Some(1.0));
        let g = 1.0 / (0.5e-3 / khat + 1.0 / g_c + 0.5e-3 / khat);
        let conductance = out.get("conductance_w_per_k").unwrap();
        assert!(
            (conductance / g - 1.0).abs() < 1e-10,
            "{key}: {conductance} vs {g}"
        );
    }
    // Without a contact law the hot fiber is cut off from the cold one.
    let out = run(
        &case(IM7, "IM7", radius, "[1.0, 0.0, 0.0]", "", ""),
        &fibers,
    );
    assert_eq!(out.get("contacts"), Some(0.0));
    // Only round-off flows: far below the 1.1e-7 W/K of the connected pair.
    assert!(out.get("conductance_w_per_k").unwrap().abs() < 1e-9 * khat / 1e-3);
}

/// Direct and explicit agree on an asymmetric network: a short IM7 fiber (0.2 mm) passing its
/// heat through one contact into a long one (0.6 mm).
#[test]
fn explicit_time_stepping_agrees_with_direct_solve_through_a_contact() {
    let (radius, d) = (2.6e-6, 4.8e-6);
    let fibers = FiberSet {
        fibers: vec![
            straight_fiber(0.2e-3, radius, [1.0, 0.0, 0.0], [0.0; 3], 1, "IM7"),
            straight_fiber(0.6e-3, radius, [1.0, 0.0, 0.0], [0.2e-3, d, 0.0], 1, "IM7"),
        ],
    };
    let test = "contact_conductance = 2.0e6";
    let direct = run(
        &case(IM7, "IM7", radius, "[1.0, 0.0, 0.0]", test, ""),
        &fibers,
    );
    let explicit_case = case(
        IM7,
        "IM7",
        radius,
        "[1.0, 0.0, 0.0]",
        &format!("{test}\nmethod = \"explicit\""),
        "",
    );
    let explicit = run(&explicit_case, &fibers);
    let rel = (k(&explicit) / k(&direct) - 1.0).abs();
    println!(
        "series: direct {:.12e}, explicit {:.12e} after {} steps: rel {rel:.2e}",
        k(&direct),
        k(&explicit),
        explicit.get("steps_to_steady_state").unwrap()
    );
    assert!(rel < 1e-6, "{rel}");
}

/// Direct and explicit agree on a helical yarn whose overlapping spheres exchange heat.
#[test]
fn explicit_time_stepping_agrees_with_direct_solve() {
    let radius = 7e-6;
    let yarn = seven_fiber_yarn(radius, 0.5e-3, 1.0e4, 200, "kynol");
    let heat = "[heat]\nsphere_diameter = 1.47e-5";
    let test = "contact_conductance = 1.0e5";
    let direct = run(
        &case(KYNOL, "kynol", radius, "[1.0, 0.0, 0.0]", test, heat),
        &yarn,
    );
    let explicit = run(
        &case(
            KYNOL,
            "kynol",
            radius,
            "[1.0, 0.0, 0.0]",
            &format!("{test}\nmethod = \"explicit\"\nflux_tolerance = 1e-6"),
            heat,
        ),
        &yarn,
    );
    assert!(
        direct.get("contacts").unwrap() > 100.0,
        "{:?}",
        direct.summary
    );
    let steps = explicit.get("steps_to_steady_state").unwrap();
    let rel = (k(&explicit) / k(&direct) - 1.0).abs();
    println!(
        "direct {:.12e}, explicit {:.12e} after {steps} steps: rel {rel:.2e}",
        k(&direct),
        k(&explicit)
    );
    assert!(steps > 100.0);
    assert!(rel < 1e-6, "{rel}");
}

#[test]
fn bad_conductivity_input_is_named() {
    let parse = |test: &str, extra: &str| {
        let text = format!(
            "name = \"c\"\nrepresentation = \"particle\"\n{IM7}\n[geometry]\nkind = \"straight_fiber\"\nlength = 1e-3\nradius = 2.6e-6\nsegments = 1\nmaterial = \"IM7\"\n[test]\nkind = \"conductivity\"\n{test}\n{extra}"
        );
        parse_case(&text, Path::new("bad.toml"))
    };
    for (test, extra, field) in [
        ("t_hot = 300.0\nt_cold = 400.0", "", "test.t_hot"),
        ("t_hot = 400.0\nt_cold = -1.0", "", "test.t_cold"),
        (
            "t_hot = 400.0\nt_cold = 300.0\napplied_strain = -1.5",
            "",
            "test.applied_strain",
        ),
        (
            "t_hot = 400.0\nt_cold = 300.0\nflux_tolerance = 0.0",
            "",
            "test.flux_tolerance",
        ),
        (
            "t_hot = 400.0\nt_cold = 300.0\ncontact_conductance = 1.0\ncontact_conductivity = 1.0",
            "",
            "test.contact_conductivity",
        ),
        (
            "t_hot = 400.0\nt_cold = 300.0",
            "[heat]\nspacing = -1e-6",
            "heat.spacing",
        ),
        (
            "t_hot = 400.0\nt_cold = 300.0\nreference_area = nan",
            "",
            "test.reference_area",
        ),
    ] {
        let e = parse(test, extra).unwrap_err();
        assert_eq!(e.field, field, "{e}");
    }
    for (test, extra, key) in [
        (
            "t_hot = 400.0\nt_cold = 300.0\nmethod = \"implict\"",
            "",
            "implict",
        ),
        ("t_hot = 400.0\nt_cold = 300.0\nthot = 1.0", "", "thot"),
        (
            "t_hot = 400.0\nt_cold = 300.0",
            "[heat]\nspacnig = 1e-6",
            "spacnig",
        ),
    ] {
        let e = parse(test, extra).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    // Study-level errors: missing conductivity, unstable time step (on either representation).
    let no_k = IM7.replace("conductivity = 5.4\n", "");
    let c = case(&no_k, "IM7", 2.6e-6, "[1.0, 0.0, 0.0]", "", "");
    match c.study.run(&c, c.fibers(), &mut Recorder::silent()) {
        Err(StudyError::Input(m)) => assert!(m.contains("conductivity"), "{m}"),
        other => panic!("{other:?}"),
    }
    let mut c = case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        "method = \"explicit\"",
        "[heat]\ntimestep = 1.0",
    );
    let fibers = c.fibers().clone();
    match c.study.run(&c, &fibers, &mut Recorder::silent()) {
        Err(StudyError::Input(m)) => assert!(m.contains("heat.timestep"), "{m}"),
        other => panic!("{other:?}"),
    }
    // On lines the fiber is one segment between its two held nodes: no free node, so no
    // stability limit, and the run gives k.
    c.case.representation = fibermech::bridge::case::Representation::Line;
    let out = run(&c, &fibers);
    assert!((k(&out) / 5.4 - 1.0).abs() < 1e-12);
}

/// `cargo test --release --test heat_conductivity bench -- --ignored --nocapture`:
/// direct against explicit for chains of 21, 1,000 and 100,000 spheres (the figures in notes/heat.md).
#[test]
#[ignore]
fn bench_direct_against_explicit() {
    let rows =
        fibermech::bridge::bench::heat::bench_heat(&[21, 1000, 100_000], 20_000_000).unwrap();
    println!(
        "{}",
        fibermech::bridge::bench::heat::heat_bench_markdown(&rows)
    );
}

#[test]
fn bench_runs_on_small_chains() {
    let rows = fibermech::bridge::bench::heat::bench_heat(&[21, 41, 2001], 100_000).unwrap();
    assert_eq!(rows.len(), 3);
    assert!(!rows[0].extrapolated && !rows[1].extrapolated && rows[2].extrapolated);
    // The explicit step count grows as N² (slowest mode 1 − cos(π/(N−1)) ≈ π²/(2(N−1)²)).
    let growth = rows[1].explicit_steps / rows[0].explicit_steps;
    assert!(growth > 3.0 && growth < 5.0, "{growth}");
    assert!(rows[0].relative_difference.unwrap() < 1e-6);
    println!(
        "{}",
        fibermech::bridge::bench::heat::heat_bench_markdown(&rows)
    );
}

/// The explicit transient follows diffusion with α = k / (ρ c_p): from T = T_cold with the hot end
/// switched on, |Q_hot − Q_cold| / Q_hot ≈ 4 e^(−λ₁ t) (the odd sine modes of the step), with
/// λ₁ = π² α / L² for the continuum and (2α/l₀²)(1 − cos(π/n)) for n bonds, so the run stops at
/// t = ln(4/tol) / λ₁ — a check of the lumped heat capacity ρ c_p π r² l₀ per sphere. Stretching by
/// ε lowers every conductance by (1 + ε)⁻² at unchanged capacity: the approach to steady state
/// slows by (1 + ε)² (seed 001: "strain slows approach to steady-state").
#[test]
fn explicit_transient_follows_diffusion_and_strain_slows_it() {
    let tol = 1e-6f64;
    let test = format!("method = \"explicit\"\nflux_tolerance = {tol}");
    let base = case(IM7, "IM7", 2.6e-6, "[1.0, 0.0, 0.0]", &test, "");
    let out = run_own(&base);
    let (steps, dt, t_ss) = (
        out.get("steps_to_steady_state").unwrap(),
        out.get("timestep_s").unwrap(),
        out.get("time_to_steady_state_s").unwrap(),
    );
    let alpha = 5.4 / (1780.0 * 710.0);
    let length = 1e-3;
    let n = (length / 5.2e-6f64).round();
    let l0 = length / n;
    let lambda_discrete = 2.0 * alpha / (l0 * l0) * (1.0 - (PI / n).cos());
    let steps_expected = (4.0 / tol).ln() / -(1.0 - dt * lambda_discrete).ln();
    let t_continuum = (4.0 / tol).ln() * length * length / (PI * PI * alpha);
    println!("explicit: {steps} steps, expected {steps_expected:.0}; t = {t_ss:.6e} s, continuum {t_continuum:.6e} s");
    assert!(
        (steps / steps_expected - 1.0).abs() < 0.01,
        "{steps} vs {steps_expected}"
    );
    assert!(
        (t_ss / t_continuum - 1.0).abs() < 0.01,
        "{t_ss} vs {t_continuum}"
    );
    // History: k(t) from the heat reaching the cold end rises monotonically to k_eff, a row
    // every 1000 steps and one at the end.
    let k_t = out.history.column("conductivity_w_per_mk").unwrap();
    assert_eq!(k_t.len(), steps as usize / 1000 + 1);
    assert!(k_t.windows(2).all(|w| w[1] >= w[0]));
    assert!((k_t.last().unwrap() / k(&out) - 1.0).abs() < tol);
    assert_eq!(out.history.column("time_s").unwrap().last(), Some(&t_ss));
    let eps = 0.1f64;
    let stretched = case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        &format!("{test}\napplied_strain = {eps}"),
        "",
    );
    let t_stretched = run_own(&stretched).get("time_to_steady_state_s").unwrap();
    let slowdown = t_stretched / t_ss;
    println!(
        "strain {eps}: time to steady state x {slowdown:.6}, (1 + eps)^2 = {:.6}",
        (1.0 + eps).powi(2)
    );
    assert!(
        (slowdown / (1.0 + eps).powi(2) - 1.0).abs() < 1e-3,
        "{slowdown}"
    );
}

/// The yarn generator's twisted yarns (stress-free helices about z): each fiber at distance ρ_i
/// from the axis conducts cos α_i = (1 + ρ_i²τ²)^(−1/2) of a straight one, so
/// k_eff / k = Σ_i cos α_i / N for continuous fibers, whatever the packing puts where.
#[test]
fn generated_yarn_conductivity_follows_the_helix_path_length() {
    for (fibers, packing_fraction, twist) in [(7, 0.7, 1.0e4), (19, 0.6, 5.0e3), (7, 0.5, 100.0)] {
        let text = format!(
            r#"
name = "yarn"
representation = "particle"
{KYNOL}
[geometry]
kind = "yarn"
length = 1.0e-3
fibers = {fibers}
radius = 7.0e-6
material = "kynol"
packing_fraction = {packing_fraction}
twist = {twist:e}
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
"#
        );
        let case = parse_case(&text, Path::new("yarn.toml")).unwrap_or_else(|e| panic!("{e}"));
        let yarn = case.fibers().clone();
        let out = run(&case, &yarn);
        assert_eq!(out.summary["axis"], "z");
        let mean_cos = yarn
            .fibers
            .iter()
            .map(|f| {
                let [x, y, _] = f.points[0];
                1.0 / (1.0 + (x * x + y * y) * twist * twist).sqrt()
            })
            .sum::<f64>()
            / fibers as f64;
        let ratio = k(&out) / 0.2;
        println!(
            "yarn {fibers} fibers, τ = {twist:e}: k/k0 = {ratio:.9}, mean cos α = {mean_cos:.9}"
        );
        assert!(ratio < 1.0);
        assert!(
            ((1.0 - ratio) / (1.0 - mean_cos) - 1.0).abs() < 0.01,
            "{ratio} vs {mean_cos}"
        );
    }
}

/// The same case on the other representation (`representation = "line"`).
fn on_lines(case: &LoadedCase) -> LoadedCase {
    let mut line = case.clone();
    line.case.representation = fibermech::bridge::case::Representation::Line;
    line
}

/// Item 2 of issue 12: on contact-free fibers the line network (nodes, segment rods) and the
/// particle chain (spheres at 2r, bond rods) are the same constant-volume rod law, so they agree
/// with each other and with the analytic answers to 1e-6 (both discretize the helices by
/// chords; at τ = 1000 rad/m the chord error sinc²(τ l₀/2) is below 1e-8):
/// - one fiber: k; stretched by ε: k (1 + ε)⁻²;
/// - a straight 1 + 6 bundle twisted by τ (constant volume): k (1 + 6 cos²α)/7;
/// - the 1 + 6 yarn built as stress-free helices: k (1 + 6 cos α)/7, tan α = ρτ, ρ = 2r.
///
/// Derivation (README, "Line conductivity"): a fiber whose rods are at rest along a helix of
/// angle α has length L / cos α, so G_i = k̂ cos α_i / L; twisting a straight fiber stretches
/// each rod by λ = 1/cos α at constant volume, G = k̂ l₀ / l² per rod gives G_i = k̂ cos²α_i / L.
/// Summed over the fibers and normalised by A_ref = Σ π r²: k_eff = k Σ cos^m α_i / N (m = 1
/// helices, m = 2 twisted), for equal radii.
#[test]
fn line_and_particle_agree_without_contact() {
    let radius = 7e-6;
    let (tau, rho) = (1000.0f64, 2.0 * radius);
    let cos_alpha = 1.0 / (1.0 + (rho * tau).powi(2)).sqrt();
    let kynol = 0.2;
    let single = case(IM7, "IM7", 2.6e-6, "[1.0, 0.0, 0.0]", "", "");
    let strained = case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        "applied_strain = 0.02",
        "",
    );
    let twisted = case(
        KYNOL,
        "kynol",
        radius,
        "[1.0, 0.0, 0.0]",
        &format!("applied_twist = {tau}"),
        "",
    );
    let plain = case(KYNOL, "kynol", radius, "[1.0, 0.0, 0.0]", "", "");
    let line_fiber = |r: f64, m: &str| FiberSet {
        fibers: vec![straight_fiber(1e-3, r, [1.0, 0.0, 0.0], [0.0; 3], 40, m)],
    };
    let cases: Vec<(&str, &LoadedCase, FiberSet, f64)> = vec![
        ("single fiber", &single, line_fiber(2.6e-6, "IM7"), 5.4),
        (
            "strained 2 %",
            &strained,
            line_fiber(2.6e-6, "IM7"),
            5.4 / 1.02f64.powi(2),
        ),
        (
            "straight bundle twisted",
            &twisted,
            seven_fiber_yarn(radius, 1e-3, 0.0, 100, "kynol"),
            kynol * (1.0 + 6.0 * cos_alpha * cos_alpha) / 7.0,
        ),
        (
            "helical yarn",
            &plain,
            seven_fiber_yarn(radius, 1e-3, tau, 100, "kynol"),
            kynol * (1.0 + 6.0 * cos_alpha) / 7.0,
        ),
    ];
    for (name, particle_case, fibers, exact) in cases {
        let k_particle = k(&run(particle_case, &fibers));
        let k_line = k(&run(&on_lines(particle_case), &fibers));
        let both = (k_line / k_particle - 1.0).abs();
        let line_err = (k_line / exact - 1.0).abs();
        let particle_err = (k_particle / exact - 1.0).abs();
        println!(
            "{name}: line {k_line:.15e}, particle {k_particle:.15e}, exact {exact:.15e}; \
             line-particle {both:.2e}, line {line_err:.2e}, particle {particle_err:.2e}"
        );
        assert!(
            both < 1e-6 && line_err < 1e-6 && particle_err < 1e-6,
            "{name}"
        );
    }
}

/// Implicit (backward Euler) steps on the line network reach the direct steady state, and the
/// time to steady state agrees with the particle chain's explicit run and with the continuum
/// t = ln(4/tol) L² / (π² α) (τ/50 steps: backward Euler's decay rate ln(1 + λΔt)/Δt is 1 %
/// slow at λΔt = 1/50).
#[test]
fn line_implicit_transient_matches_explicit_particles() {
    let tol = 1e-6f64;
    let particle = case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        &format!("method = \"explicit\"\nflux_tolerance = {tol}"),
        "",
    );
    let line = case(
        IM7,
        "IM7",
        2.6e-6,
        "[1.0, 0.0, 0.0]",
        &format!("method = \"implicit\"\nflux_tolerance = {tol}"),
        "",
    );
    let fibers = FiberSet {
        fibers: vec![straight_fiber(
            1e-3,
            2.6e-6,
            [1.0, 0.0, 0.0],
            [0.0; 3],
            100,
            "IM7",
        )],
    };
    let implicit = run(&on_lines(&line), &fibers);
    let explicit = run_own(&particle);
    let alpha = 5.4 / (1780.0 * 710.0);
    let t_continuum = (4.0f64 / tol).ln() * 1e-6 / (PI * PI * alpha);
    let (t_line, t_particle) = (
        implicit.get("time_to_steady_state_s").unwrap(),
        explicit.get("time_to_steady_state_s").unwrap(),
    );
    println!(
        "implicit line: k {:.12e} in {} steps of {:.3e} s, t = {t_line:.6e} s; explicit \
         particle t = {t_particle:.6e} s; continuum {t_continuum:.6e} s",
        k(&implicit),
        implicit.get("steps_to_steady_state").unwrap(),
        implicit.get("timestep_s").unwrap()
    );
    assert!((k(&implicit) / 5.4 - 1.0).abs() < 2.0 * tol);
    assert!((t_line / t_continuum - 1.0).abs() < 0.03, "{t_line}");
    assert!(
        (t_line / t_particle - 1.0).abs() < 0.03,
        "{t_line} vs {t_particle}"
    );
    let k_t = implicit.history.column("conductivity_w_per_mk").unwrap();
    assert!(k_t.windows(2).all(|w| w[1] >= w[0]));
}

/// With contacts the representations differ: a line finds the contact of two crossing fibers
/// anywhere along their axes (the Hertz point of `validation/line_conductivity_crossed_im7.toml`),
/// while sphere chains touch only where two sphere centres come within 2R: at this crossing the
/// nearest spheres of the two chains miss each other and the particle network has no path.
#[test]
fn crossing_contact_is_found_by_lines_not_by_sphere_chains() {
    let path = validation_dir().join("line_conductivity_crossed_im7.toml");
    let line = load_case(&path).unwrap();
    let mut particle = line.clone();
    particle.case.representation = fibermech::bridge::case::Representation::Particle;
    let (l, p) = (run_own(&line), run_own(&particle));
    println!(
        "crossed pair: line k {:.6e} ({} contact), particle k {:.6e} ({} contacts)",
        k(&l),
        l.get("contacts").unwrap(),
        k(&p),
        p.get("contacts").unwrap()
    );
    assert_eq!(l.get("contacts"), Some(1.0));
    assert_eq!(p.get("contacts"), Some(0.0));
    assert!(k(&p) < 1e-9 * k(&l));
}

/// A soft, conductive fiber 100 µm long (τ = L²/(π²α) = 10 µs) for strained runs.
const SOFT: &str = r#"
[[material]]
name = "soft"
youngs_modulus = 1.0e6
shear_modulus = 4.0e5
density = 1000.0
conductivity = 100.0
heat_capacity = 1000.0
"#;

fn strained_case(representation: &str, rate: f64, duration: f64) -> LoadedCase {
    let text = format!(
        r#"
name = "strained"
representation = "{representation}"
{SOFT}
[geometry]
kind = "straight_fiber"
length = 1.0e-4
radius = 5.0e-6
segments = 10
material = "soft"
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
strain_rate = {rate:e}
duration = {duration:e}
flux_tolerance = 0.05
"#
    );
    parse_case(&text, Path::new("strained.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// Item 4 of issue 12, the seed's trend: straining while the heat flows slows the approach to
/// steady state and lowers the final conductivity as (1 + ε)⁻² (single fiber). Both
/// representations: particles (explicit dynamics and heat in one loop) and lines (quasi-static
/// steps, implicit heat). A run at a negligible rate (ε = 1.5e-7 at the end) is the reference.
#[test]
fn straining_slows_the_approach_and_lowers_k() {
    let duration = 1.5e-4; // 15 τ
    let rate = 0.1 / duration; // ε = 0.1 at the end
    for representation in ["particle", "line"] {
        let still = run_own(&strained_case(representation, 1e-3, duration));
        let pulled = run_own(&strained_case(representation, rate, duration));
        let eps = pulled.get("final_strain").unwrap();
        let k0 = still.get("steady_conductivity_w_per_mk").unwrap();
        let steady = pulled.get("steady_conductivity_w_per_mk").unwrap();
        let (k_still, k_pulled) = (k(&still), k(&pulled));
        let (t_still, t_pulled) = (
            still.get("time_to_steady_state_s").unwrap(),
            pulled.get("time_to_steady_state_s").unwrap(),
        );
        let law = (1.0 + eps).powi(-2);
        println!(
            "{representation}: eps {eps:.12}; steady k / k {:.12} vs (1+eps)^-2 {law:.12}; final \
             transient k ratio {:.6}; time to steady state {t_still:.4e} -> {t_pulled:.4e} s",
            steady / 100.0,
            k_pulled / k_still
        );
        assert!((eps - 0.1).abs() < 1e-12, "{eps}");
        assert!((k0 / 100.0 - 1.0).abs() < 1e-6, "{k0}");
        // The material's k = 100 W/(m K), not the reference run's (its strain is 1.5e-7).
        assert!(
            (steady / 100.0 / law - 1.0).abs() < 1e-9,
            "{}",
            steady / 100.0
        );
        assert!((k_pulled / k_still / law - 1.0).abs() < 0.02);
        assert!(t_pulled > 1.02 * t_still, "{t_pulled} vs {t_still}");
        let strain = pulled.history.column("strain").unwrap();
        assert!(strain.windows(2).all(|w| w[1] > w[0]));
        let k_t = pulled.history.column("conductivity_w_per_mk").unwrap();
        assert!((k_t.last().unwrap() / k_pulled - 1.0).abs() < 0.05);
    }
}

/// A 1 + 6 helical yarn whose outer helices sit δ = 5 nm into the core and into each other
/// (12 line contact zones along the whole length, h = 1e5 W/(m² K)): every fiber has the same
/// temperature profile along z, so the lumped zone links (nearest nodes, which the
/// partition-of-unity blend may place on a neighbouring segment) carry no heat and the line
/// yarn conducts the helix formula k (1 + 6 cos α)/7.
#[test]
fn touching_helical_yarn_contacts_carry_no_heat() {
    let (radius, tau, delta) = (7e-6, 100.0, 5e-9);
    let mut yarn = seven_fiber_yarn(radius, 1e-3, tau, 143, "kynol");
    let rho = 2.0 * radius - delta;
    for fiber in &mut yarn.fibers[1..] {
        for p in &mut fiber.points {
            let scale = rho / (2.0 * radius);
            p[1] *= scale;
            p[2] *= scale;
        }
    }
    let c = case(
        KYNOL,
        "kynol",
        radius,
        "[1.0, 0.0, 0.0]",
        "contact_conductance = 1e5",
        "",
    );
    let out = run(&on_lines(&c), &yarn);
    let cos_alpha = 1.0 / (1.0 + (rho * tau).powi(2)).sqrt();
    let exact = 0.2 * (1.0 + 6.0 * cos_alpha) / 7.0;
    println!(
        "touching helix: k {:.15e}, exact {exact:.15e}, {} zones, A_c {:e} m^2",
        k(&out),
        out.get("contacts").unwrap(),
        out.get("contact_area_m2").unwrap()
    );
    assert_eq!(out.get("contacts"), Some(12.0));
    assert!((k(&out) / exact - 1.0).abs() < 1e-9);
}

/// Line conductivity with contact zones and a strained particle run give the same bits on one
/// and two threads (the contact search, the zone grouping and the heat loops run in a fixed
/// order).
#[test]
fn line_and_strained_results_do_not_depend_on_thread_count() {
    let (radius, tau, delta) = (7e-6, 100.0, 5e-9);
    let mut yarn = seven_fiber_yarn(radius, 1e-3, tau, 143, "kynol");
    for fiber in &mut yarn.fibers[1..] {
        for p in &mut fiber.points {
            let scale = (2.0 * radius - delta) / (2.0 * radius);
            p[1] *= scale;
            p[2] *= scale;
        }
    }
    let c = on_lines(&case(
        KYNOL,
        "kynol",
        radius,
        "[1.0, 0.0, 0.0]",
        "contact_conductance = 1e5\nmethod = \"implicit\"",
        "",
    ));
    let strained = strained_case("particle", 0.1 / 1.5e-4, 1.5e-4);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let line = run(&c, &yarn);
            let particle = run_own(&strained);
            (
                line.get("conductivity_w_per_mk").unwrap().to_bits(),
                line.get("contact_area_m2").unwrap().to_bits(),
                particle.get("conductivity_w_per_mk").unwrap().to_bits(),
                particle
                    .get("steady_conductivity_w_per_mk")
                    .unwrap()
                    .to_bits(),
            )
        })
    };
    assert_eq!(on(1), on(2));
}

/// The seeds' yarn table (issue 12 item 5, `studies/yarn_table_*_dry.toml`): the area average is
/// the hand count Σ k_i A_i / Σ A_i, continuous twisted fibers conduct it (less the helix
/// factor), stretch-broken fibers a fraction set by the contacts, rising with the contact
/// conductance and the compaction, zero without contacts; the order of the seeds' table.
#[test]
fn seed_yarn_table_keeps_the_seeds_order() {
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let study = |name: &str, edit: &dyn Fn(String) -> String| {
        let path = studies.join(format!("yarn_table_{name}_dry.toml"));
        let text = edit(std::fs::read_to_string(&path).unwrap());
        let out = run_own(&parse_case(&text, &path).unwrap_or_else(|e| panic!("{e}")));
        (
            out.get("conductivity_ratio_to_area_average").unwrap(),
            out.get("area_average_conductivity_w_per_mk").unwrap(),
        )
    };
    let same = |t: String| t;
    let (continuous, area_average) = study("continuous", &same);
    // 4 plies of 19 fibers, round(0.5 · 19) = 10 Kynol (r = 7 µm, A = 4 A_c) and 9 carbon each.
    let hand = (36.0 * 6.83 + 40.0 * 0.00019 * 4.0) / (36.0 + 40.0 * 4.0);
    assert!(
        ((area_average - hand) / hand).abs() < 1e-12,
        "{area_average} vs {hand}"
    );
    assert!(continuous > 0.999 && continuous <= 1.0, "{continuous}");
    let broken_with = |h: f64, compaction: f64| {
        study("stretch_broken", &|t: String| {
            t.replace(
                "contact_conductance = 1.0e5",
                &format!("contact_conductance = {h:e}"),
            )
            .replace(
                "applied_compaction = 0.05",
                &format!("applied_compaction = {compaction}"),
            )
        })
        .0
    };
    let broken = broken_with(1e5, 0.05);
    assert!(broken > 0.0 && broken < 0.5 * continuous, "{broken}");
    let (low_h, high_h) = (broken_with(1e4, 0.05), broken_with(1e6, 0.05));
    assert!(
        low_h < broken && broken < high_h,
        "{low_h} {broken} {high_h}"
    );
    let (looser, tighter) = (broken_with(1e5, 0.02), broken_with(1e5, 0.1));
    assert!(
        looser < broken && broken < tighter,
        "{looser} {broken} {tighter}"
    );
    assert!(broken_with(1e5, 0.0) < 1e-9 * broken);
}
