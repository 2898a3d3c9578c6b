//! Line-solver studies against analytic values, run through the library on cases that differ
//! from the validation files (other materials, sizes, loads).

use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use fibermech::bridge::study::{parse_case, LoadedCase};
use fibermech::line::elastica::{elastica_cantilever, elastica_three_point};
use std::path::Path;

fn case(material: &str, geometry: &str, test: &str) -> LoadedCase {
    let text = format!("name = \"t\"\nrepresentation = \"line\"\n{material}\n[geometry]\nkind = \"straight_fiber\"\n{geometry}\n[test]\n{test}\n");
    parse_case(&text, Path::new("test.toml")).unwrap()
}

const KYNOL: &str = "[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0";

fn run(c: &LoadedCase) -> fibermech::bridge::output::report::StudyOutput {
    run_case(c, &mut Recorder::silent()).unwrap()
}

#[test]
fn kynol_tension_torsion_and_bending_match_beam_theory() {
    let (r, l): (f64, f64) = (7e-6, 2e-3);
    let pi = std::f64::consts::PI;
    let (e, g) = (3.8e9, 1.4e9);
    let geo = format!("length = {l}\nradius = {r}\nsegments = 32\nmaterial = \"kynol\"\ndirection = [0.3, -1.0, 0.5]");
    let t = run(&case(
        KYNOL,
        &geo,
        "kind = \"tension\"\nstrain = 0.05\nsteps = 5",
    ));
    let modulus = t.get("youngs_modulus_pa").unwrap();
    assert!((modulus / e - 1.0).abs() < 1e-9, "{modulus}");
    let tors = run(&case(
        KYNOL,
        &geo,
        "kind = \"torsion\"\ntwist = 3.0\nsteps = 6",
    ));
    let kt = tors.get("torsional_stiffness_nm_per_rad").unwrap();
    let expected = g * pi * r.powi(4) / 2.0 / l;
    assert!((kt / expected - 1.0).abs() < 1e-6, "{kt} vs {expected}");
    let bend = run(&case(
        KYNOL,
        &geo,
        "kind = \"three_point_bending\"\ndeflection = 1e-4\nsteps = 5",
    ));
    let kb = bend.get("bending_stiffness_n_per_m").unwrap();
    let expected = 48.0 * e * pi * r.powi(4) / 4.0 / l.powi(3);
    assert!((kb / expected - 1.0).abs() < 0.01, "{kb} vs {expected}");
}

/// Bending stiffness converges to 48 E I / L³ at second order in the segment length.
#[test]
fn bending_converges_at_second_order() {
    let mut errors = Vec::new();
    for n in [10, 20, 40] {
        let geo = format!("length = 1e-3\nradius = 2.6e-6\nsegments = {n}\nmaterial = \"kynol\"");
        let out = run(&case(
            KYNOL,
            &geo,
            "kind = \"three_point_bending\"\ndeflection = 1e-6\nsteps = 1",
        ));
        let expected = 48.0 * 3.8e9 * std::f64::consts::PI * 2.6e-6f64.powi(4) / 4.0 / 1e-9;
        errors.push((out.get("bending_stiffness_n_per_m").unwrap() / expected - 1.0).abs());
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (order - 2.0).abs() < 0.2,
            "observed order {order} from {errors:?}"
        );
    }
}

/// Large-load cantilevers against the elastica (α = F L²/EI = 2 and 10).
#[test]
fn cantilever_matches_the_elastica() {
    let (r, l, e): (f64, f64, f64) = (5e-6, 5e-4, 3.8e9);
    let ei = e * std::f64::consts::PI * r.powi(4) / 4.0;
    let geo = format!("length = {l}\nradius = {r}\nsegments = 40\nmaterial = \"kynol\"\ndirection = [0.0, 0.0, 1.0]");
    for alpha in [2.0, 10.0] {
        let out = run(&case(
            KYNOL,
            &geo,
            &format!(
                "kind = \"cantilever\"\ntip_force = {}\nsteps = 10",
                alpha * ei / (l * l)
            ),
        ));
        let exact = elastica_cantilever(alpha).unwrap();
        let dy = out.get("tip_deflection_m").unwrap() / l;
        let dx = -out.get("tip_axial_displacement_m").unwrap() / l;
        assert!(
            (dy / exact.deflection_ratio - 1.0).abs() < 0.01,
            "α {alpha}: {dy} vs {}",
            exact.deflection_ratio
        );
        assert!(
            (dx / exact.shortening_ratio - 1.0).abs() < 0.01,
            "α {alpha}: {dx} vs {}",
            exact.shortening_ratio
        );
    }
}

/// Three-point bending into the nonlinear range against the pinned–roller elastica.
#[test]
fn three_point_bending_follows_the_elastica() {
    let (r, l, e): (f64, f64, f64) = (7e-6, 2e-3, 3.8e9);
    let ei = e * std::f64::consts::PI * r.powi(4) / 4.0;
    let geo = format!("length = {l}\nradius = {r}\nsegments = 40\nmaterial = \"kynol\"");
    let out = run(&case(
        KYNOL,
        &geo,
        &format!(
            "kind = \"three_point_bending\"\ndeflection = {}\nsteps = 15",
            0.3 * l
        ),
    ));
    let history = &out.history;
    let (d, f) = (
        history.column("displacement_m").unwrap(),
        history.column("reaction_force_n").unwrap(),
    );
    for k in [5, 10, 15] {
        let exact = elastica_three_point(d[k] / l).unwrap().force_ratio * ei / (l * l);
        assert!(
            (f[k] / exact - 1.0).abs() < 0.01,
            "δ/L {}: {} vs {exact}",
            d[k] / l,
            f[k]
        );
    }
}

/// Fine segments far from the origin: 2000 segments of 0.5 µm (shorter than the radius), the fiber
/// starting 1 mm away. The residual's round-off floor E A ε_mach (|x|/l) √n is above 10⁻¹² E A
/// here; Newton must stop there, not fail (it did before the floor scaled with the model).
#[test]
fn a_finely_divided_fiber_far_from_the_origin_converges() {
    let (r, l): (f64, f64) = (2.6e-6, 1e-3);
    let geo = format!(
        "length = {l}\nradius = {r}\nsegments = 2000\nmaterial = \"kynol\"\norigin = [1e-3, -1e-3, 0.0]"
    );
    let t = run(&case(
        KYNOL,
        &geo,
        "kind = \"tension\"\nstrain = 0.002\nsteps = 2",
    ));
    let modulus = t.get("youngs_modulus_pa").unwrap();
    assert!((modulus / 3.8e9 - 1.0).abs() < 1e-7, "{modulus}");
}
