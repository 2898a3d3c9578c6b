//! Twisted-yarn tension: with the line solver, exterior fibers carry less tension than interior
//! ones and the yarn modulus falls with twist (compared with E_f cos²α_s); with particles, the
//! straight yarn carries N E A ε, the twisted one the line model's modulus, and with granular
//! contact and friction its secant modulus approaches the ideal helical yarn's.

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::parse_case;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use std::path::Path;

/// Runs a yarn case file's text.
fn run(text: &str) -> StudyOutput {
    let case = parse_case(text, Path::new("yarn.toml")).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

fn yarn(twist: f64, contact: bool) -> StudyOutput {
    let contact = if contact {
        "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.2\nmu_kinetic = 0.2\n"
    } else {
        ""
    };
    let text = format!(
        "name = \"y\"\nrepresentation = \"line\"\n[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0\n\
         [geometry]\nkind = \"yarn\"\nlength = 4e-4\nfibers = 7\nradius = 7e-6\nmaterial = \"kynol\"\npacking_fraction = 0.6\ntwist = {twist}\nsegment_length = 1e-5\n\
         {contact}[test]\nkind = \"yarn_tension\"\nstrain = 0.01\nsteps = 2\n"
    );
    run(&text)
}

#[test]
fn exterior_fibers_carry_less_tension_and_the_modulus_falls_with_twist() {
    let mut moduli = Vec::new();
    for twist in [0.0, 2000.0, 4000.0] {
        let out = yarn(twist, twist == 2000.0);
        let fibers = out.summary["fibers"].as_array().unwrap();
        let (centre, outer): (Vec<_>, Vec<_>) = fibers
            .iter()
            .partition(|f| f["radius_position_m"].as_f64().unwrap() < 1e-6);
        let t_centre = centre[0]["tension_n"].as_f64().unwrap();
        for f in &outer {
            let t = f["tension_n"].as_f64().unwrap();
            if twist > 0.0 {
                assert!(
                    t < t_centre,
                    "twist {twist}: outer {t} vs centre {t_centre}"
                );
                assert!(f["length_ratio"].as_f64().unwrap() > 1.0);
            }
        }
        moduli.push(out.get("yarn_modulus_pa").unwrap());
    }
    assert!((moduli[0] / 3.8e9 - 1.0).abs() < 1e-6, "{moduli:?}");
    assert!(moduli[1] < moduli[0] && moduli[2] < moduli[1], "{moduli:?}");
}

/// A 7-fiber IM7 yarn (0.2 mm, one sphere or node every 10 µm) as `representation`, twisted
/// `twist` rad/m at packing 0.75, pulled to 1 % in one step; `contact`: fiber-fiber contact with
/// μ = 0.3 ([contact] for lines, Hooke [particle.contact] for particles).
fn im7_yarn(representation: &str, twist: f64, contact: bool) -> StudyOutput {
    let contact = match (contact, representation) {
        (false, _) => "",
        (true, "line") => "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.3\nmu_kinetic = 0.3\n",
        (true, _) => "[particle.contact]\nmodel = \"hooke\"\nfriction = 0.3\n",
    };
    let text = format!(
        "name = \"y\"\nrepresentation = \"{representation}\"\n[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\n\
         [geometry]\nkind = \"yarn\"\nlength = 2e-4\nfibers = 7\nradius = 2.6e-6\nmaterial = \"IM7\"\npacking_fraction = 0.75\ntwist = {twist}\nsegment_length = 1e-5\n\
         {contact}[test]\nkind = \"yarn_tension\"\nstrain = 0.01\nsteps = 1\n"
    );
    run(&text)
}

/// Particles, no contact, no twist: seven straight chains of springs k_r = E A / l₀ in series
/// carry N E A ε, and each fiber E A ε, to the static-equilibrium tolerance (1e-8 of the load).
#[test]
fn particle_straight_yarn_carries_n_e_a_strain() {
    let out = im7_yarn("particle", 0.0, false);
    let ea = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(2);
    let force = out.get("yarn_force_n").unwrap();
    assert!((force / (7.0 * ea * 0.01) - 1.0).abs() < 1e-6, "{force}");
    assert!((out.get("yarn_modulus_pa").unwrap() / 276e9 - 1.0).abs() < 1e-6);
    for f in out.summary["fibers"].as_array().unwrap() {
        let t = f["tension_n"].as_f64().unwrap();
        assert!((t / (ea * 0.01) - 1.0).abs() < 1e-6, "{t}");
    }
}

/// Particles vs lines on the same twisted helices without contact: a chain of beam-equivalent
/// bonds is a Hermite beam through the line model's nodes, so the yarn modulus agrees to the
/// discretisation of the curved helices (measured 3e-4 at 4 rad/mm, 8e-4 at 12 rad/mm), and the
/// exterior fibers carry less tension than the centre one.
#[test]
fn particle_twisted_yarn_modulus_matches_the_line_model() {
    for twist in [4000.0, 12000.0] {
        let (p, l) = (
            im7_yarn("particle", twist, false),
            im7_yarn("line", twist, false),
        );
        let (ep, el) = (
            p.get("yarn_modulus_pa").unwrap(),
            l.get("yarn_modulus_pa").unwrap(),
        );
        assert!((ep / el - 1.0).abs() < 2e-3, "twist {twist}: {ep} vs {el}");
        let fibers = p.summary["fibers"].as_array().unwrap();
        let tension = |f: &serde_json::Value| f["tension_n"].as_f64().unwrap();
        let centre = fibers
            .iter()
            .find(|f| f["radius_position_m"].as_f64().unwrap() < 1e-7)
            .unwrap();
        for f in fibers
            .iter()
            .filter(|f| f["radius_position_m"].as_f64().unwrap() > 1e-7)
        {
            assert!(tension(f) < tension(centre), "twist {twist}");
        }
    }
}

/// The frictional twisted yarn (12 rad/mm, α_s = 0.064 rad), particles against two physical
/// bounds: the ideal helical yarn (fibers held on their helices, Hearle), E_f (1 + 6 cos²α_s)/7
/// for the centre fiber and six at α_s, is the stiffest a yarn of these helices can be; the
/// contact-free helices, which straighten freely, the softest. With contact and friction the
/// secant modulus to 1 % lies between them and within 2 % of the ideal (measured 0.97 % below:
/// the neighbours start with a gap, packing 0.75 below the hexagonal 0.778), and the grip force
/// agrees with the line model's within 1 % (measured 0.26 %).
#[test]
fn particle_frictional_yarn_approaches_the_helix_estimate() {
    let contact = im7_yarn("particle", 12000.0, true);
    let free = im7_yarn("particle", 12000.0, false);
    let alpha = contact.get("surface_helix_angle_rad").unwrap();
    let ideal = 276e9 * (1.0 + 6.0 * alpha.cos().powi(2)) / 7.0;
    let secant = contact.get("secant_modulus_pa").unwrap();
    let free_secant = free.get("secant_modulus_pa").unwrap();
    assert!(contact.get("active_contacts").unwrap() > 0.0);
    assert!(
        free_secant < secant && secant < ideal,
        "{free_secant} {secant} {ideal}"
    );
    assert!(secant > 0.98 * ideal, "{secant} vs {ideal}");
    let line = im7_yarn("line", 12000.0, true);
    let (fp, fl) = (
        contact.get("yarn_force_n").unwrap(),
        line.get("yarn_force_n").unwrap(),
    );
    assert!((fp / fl - 1.0).abs() < 1e-2, "{fp} vs {fl}");
}

/// The particle yarn's results do not depend on the thread count: 19 twisted fibers with
/// frictional contact (589 spheres, beyond the 512 items of one parallel chunk) give the same
/// summary and history on 1 and 2 threads.
#[test]
fn particle_yarn_is_identical_on_one_and_two_threads() {
    let text = "name = \"y\"\nrepresentation = \"particle\"\n[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\n\
         [geometry]\nkind = \"yarn\"\nlength = 3e-4\nfibers = 19\nradius = 2.6e-6\nmaterial = \"IM7\"\npacking_fraction = 0.7\ntwist = 8000.0\nsegment_length = 1e-5\n\
         [particle.contact]\nmodel = \"hooke\"\nfriction = 0.3\n[test]\nkind = \"yarn_tension\"\nstrain = 0.01\nsteps = 1\n";
    let case = parse_case(text, Path::new("yarn.toml")).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_case(&case, &mut Recorder::silent()).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert!(one.get("particles").unwrap() > 512.0);
    assert!(
        one.get("active_contacts").unwrap() > 0.0,
        "{:?}",
        one.summary
    );
    assert_eq!(one.summary, two.summary);
    assert_eq!(one.history.to_csv(), two.history.to_csv());
}

/// Issue 11 item 4: a 0.5 % frictional load step on the touching 19-fiber bench yarn converges
/// without step cuts (before: 94 Newton iterations in 2 cuts, the iteration cycling at
/// |r| ≈ 5e-7 N through stick/slip switches; now the failed first attempt, 30 iterations, is
/// retried with the residual line search, which converges in 14: 44).
#[test]
fn a_large_frictional_step_converges_without_cuts() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(["bench", "yarn", "--fibers", "19", "--segments", "50"])
        .args(["--strain", "0.005", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bench: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let iterations = bench["newton_iterations"].as_u64().unwrap();
    assert!(iterations <= 50, "{iterations} Newton iterations");
    assert!(bench["active_contacts"].as_u64().unwrap() > 5000, "{bench}");
}
