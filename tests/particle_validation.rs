//! The particle validation cases (validation/particle_*.toml) run through
//! `the study's run` and meet their `[[expected]]` values.

use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{load_case, parse_case};
use std::path::Path;

fn check(file: &str) -> fibermech::bridge::output::report::StudyOutput {
    let path = Path::new("validation").join(file);
    let case = load_case(&path).unwrap();
    let fibers = case.fibers().clone();
    let t = std::time::Instant::now();
    let out = case
        .study
        .run(&case, &fibers, &mut Recorder::silent())
        .unwrap();
    eprintln!(
        "{file}: {:.2} s, {:?}",
        t.elapsed().as_secs_f64(),
        out.summary
    );
    assert!(!case.expected.is_empty());
    for e in &case.expected {
        let got = out.get(&e.quantity).unwrap();
        let rel = (got - e.value).abs() / e.value.abs();
        eprintln!(
            "  {} = {got:e} (expected {:e}, rel. error {rel:.2e})",
            e.quantity, e.value
        );
        assert!(
            rel <= e.tolerance,
            "{file}: {} = {got} vs {} ± {}",
            e.quantity,
            e.value,
            e.tolerance
        );
    }
    out
}

#[test]
fn particle_tension_gives_youngs_modulus() {
    check("particle_tension_im7.toml");
}

#[test]
fn particle_bending_gives_48_ei_over_l3() {
    check("particle_bending_im7.toml");
}

#[test]
fn particle_torsion_gives_gj_over_l() {
    check("particle_torsion_im7.toml");
}

#[test]
fn particle_cantilever_follows_the_elastica_beyond_60_degrees() {
    let out = check("particle_cantilever_im7.toml");
    assert!(out.get("tip_rotation_rad").unwrap() > 60f64.to_radians());
}

#[test]
fn bad_particle_keys_are_named() {
    let path = Path::new("validation/particle_tension_im7.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let e = parse_case(
        &format!("{text}\n[particle]\nsphere_spacnig = 1e-5\n"),
        path,
    )
    .unwrap_err();
    assert!(e.to_string().contains("sphere_spacnig"), "{e}");
    let case = parse_case(
        &format!("{text}\n[particle]\nsphere_spacing = -1e-5\n"),
        path,
    )
    .unwrap();
    let fibers = case.fibers().clone();
    let e = case
        .study
        .run(&case, &fibers, &mut Recorder::silent())
        .unwrap_err()
        .to_string();
    assert!(e.contains("particle.sphere_spacing"), "{e}");
    // Spring bonds carry no twist: a torsion case says so.
    let torsion = Path::new("validation/particle_torsion_im7.toml");
    let text = std::fs::read_to_string(torsion).unwrap();
    let case = parse_case(
        &format!("{text}\n[particle]\nbond_model = \"spring\"\n"),
        torsion,
    )
    .unwrap();
    let e = case
        .study
        .run(&case, &case.fibers().clone(), &mut Recorder::silent())
        .unwrap_err()
        .to_string();
    assert!(e.contains("spring"), "{e}");
}
