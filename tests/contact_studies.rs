//! Contact studies through the full line solver on cases that differ from the validation files
//! (other material, sizes, penalty settings): the capstan belt law and the crossing-angle sweep
//! of two pressed fibers.

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::parse_case;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use std::f64::consts::PI;
use std::path::Path;

const KYNOL: &str = "[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0\n";

fn run(text: &str) -> StudyOutput {
    let case = parse_case(text, Path::new("test.toml")).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

fn geometry(radius: f64, length: f64, segments: usize) -> String {
    format!("[geometry]\nkind = \"straight_fiber\"\nlength = {length:e}\nradius = {radius:e}\nsegments = {segments}\nmaterial = \"kynol\"\n")
}

/// A Kynol fiber a quarter turn over a 2 mm cylinder at μ = 0.1 slides with
/// T_out / T_in = e^{μ π/2} within 2 %.
#[test]
fn capstan_quarter_turn_follows_the_belt_law() {
    let mu = 0.1;
    let theta = 0.5 * PI;
    let text = format!(
        "name = \"capstan\"\nrepresentation = \"line\"\n{KYNOL}{}\
         [contact]\npenalty_stiffness = 1e8\nregularisation_gap = 3e-7\nmu_static = {mu}\n\
         mu_kinetic = {mu}\nstick_stiffness = 1e8\nsearch_margin = 2e-5\n\
         [test]\nkind = \"capstan\"\ncylinder_radius = 2e-3\nwrap_angle = {theta}\n\
         lead_length = 4e-4\nlead_segments = 2\narc_segments = 20\ninput_stiffness = 100.0\n\
         pull = 6e-5\nsteps = 8\n",
        geometry(7e-6, 1e-3, 1)
    );
    let out = run(&text);
    let ratio = out.get("tension_ratio").unwrap();
    let expected = (mu * theta).exp();
    assert_eq!(out.get("expected_ratio").unwrap(), expected);
    assert!(
        out.get("input_displacement_m").unwrap() > 0.0,
        "the fiber slides"
    );
    eprintln!("T_out/T_in = {ratio}, e^(mu theta) = {expected}");
    assert!(
        (ratio / expected - 1.0).abs() < 0.02,
        "T_out/T_in = {ratio}, e^(mu theta) = {expected}"
    );
}

/// Two pressed fibers swept from crossed (90°) to parallel (0°) at a fixed penetration: the total
/// normal force from the solver is a smooth function of the angle (bounded second difference)
/// and meets the crossing integral at 90° and the parallel line load at 0°.
#[test]
fn pressed_fibers_angle_sweep_is_smooth() {
    let force = |deg: f64| {
        let text = format!(
            "name = \"press\"\nrepresentation = \"line\"\n{KYNOL}{}\
             [contact]\npenalty_stiffness = 4e8\nregularisation_gap = 2e-7\nmu_static = 0.0\n\
             mu_kinetic = 0.0\n[test]\nkind = \"contact_press\"\ncrossing_angle = {}\n\
             approach = 6e-7\ninitial_gap = 3e-7\nsteps = 2\n",
            geometry(5e-6, 2e-4, 12),
            deg.to_radians()
        );
        run(&text)
    };
    let crossed = force(90.0);
    let parallel = force(0.0);
    for out in [&crossed, &parallel] {
        let (f, a) = (
            out.get("normal_force_n").unwrap(),
            out.get("analytic_normal_force_n").unwrap(),
        );
        assert!((f / a - 1.0).abs() < 1e-6, "{f} vs analytic {a}");
    }
    // Two uniform sweeps: 1° steps from 90° to 10°, 0.1° steps from 10° to 0° where the
    // contact zone reaches the fiber ends and the force turns over to the line load.
    let sweep = |from: f64, step: f64, n: usize| -> Vec<f64> {
        (0..=n)
            .map(|k| force(from - step * k as f64).get("normal_force_n").unwrap())
            .collect()
    };
    let coarse = sweep(90.0, 1.0, 80);
    let fine = sweep(10.0, 0.1, 100);
    let f_max = fine.iter().cloned().fold(0.0, f64::max);
    let (mut d1, mut d2) = (0.0f64, 0.0f64);
    for forces in [&coarse, &fine] {
        assert!(
            forces.windows(2).all(|w| w[1] >= w[0]),
            "force grows toward parallel"
        );
        for k in 1..forces.len() - 1 {
            d1 = d1.max((forces[k + 1] - forces[k]).abs());
            d2 = d2.max((forces[k + 1] - 2.0 * forces[k] + forces[k - 1]).abs());
        }
    }
    eprintln!(
        "max |dF| / F_max = {:.3e}, max |d2F| / F_max = {:.3e}",
        d1 / f_max,
        d2 / f_max
    );
    assert!(d2 < 5e-3 * f_max, "second difference {d2} vs F_max {f_max}");
}

/// Bad capstan input is an error naming the field, never a panic.
#[test]
fn capstan_bad_input_names_the_field() {
    let base = std::fs::read_to_string("validation/capstan_pi_mu03_im7.toml").unwrap();
    let parse = |text: String| parse_case(&text, Path::new("test.toml"));
    let e = parse(base.replace("pull = 4.0e-5", "pull = 4.0e-5\npul = 1.0")).unwrap_err();
    assert!(e.to_string().contains("pul"), "{e}");
    let e = parse(base.replace("cylinder_radius = 1.0e-3", "cylinder_radius = -1.0")).unwrap_err();
    assert_eq!(e.field, "test.cylinder_radius");
    let start = base.find("[contact]").unwrap();
    let end = base.find("[test]").unwrap();
    let e = parse(format!("{}{}", &base[..start], &base[end..])).unwrap_err();
    assert_eq!(e.field, "contact");
    // A full turn without pitch would overlap itself.
    let case = parse(base.replace(
        "wrap_angle = 3.141592653589793",
        "wrap_angle = 6.283185307179586",
    ))
    .unwrap();
    let e = run_case(&case, &mut Recorder::silent()).unwrap_err();
    assert!(e.to_string().contains("test.pitch"), "{e}");
}

/// Issue 11 item 4: a frictional step whose attempt runs out of Newton iterations just short of
/// its limit resumes from where it stopped instead of starting again from the step's start. The
/// capstan validation case (π wrap, μ = 0.3) with the iteration limit at 11: its second step's
/// first attempt ends at |r| = 1.15e-11 N against 8.7e-12 N. Resumed, the run takes 53 Newton
/// iterations; restarted (before), 77. The answer is the one of the default limit.
#[test]
fn an_exhausted_frictional_attempt_near_its_limit_resumes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/capstan_pi_mu03_im7.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let reference = run(&text);
    let limited = run(&text.replacen("[test]", "[line]\nmax_iterations = 11\n\n[test]", 1));
    let iterations = limited.get("newton_iterations").unwrap();
    assert!(iterations <= 60.0, "{iterations} Newton iterations");
    let (a, b) = (
        limited.get("tension_ratio").unwrap(),
        reference.get("tension_ratio").unwrap(),
    );
    assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
}
