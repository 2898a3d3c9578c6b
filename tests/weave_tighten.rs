//! Weave tightening (`[test] kind = "weave_tighten"`) on both representations: a 2 × 2 plain-weave
//! cell of one lumped fiber per yarn pulled at every yarn end loses crimp while its yarn tensions
//! rise; pulling the warps alone passes crimp to the wefts (crimp interchange); a straight yarn
//! pulled by u at both ends carries E A (2u / L) exactly, and a force F stretches it by F L / (E A);
//! the deformed fibers are written as a fiber file that `kind = "file"` reads back.

use fibermech::bridge::geometry::spec::load_fiber_set;
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use std::f64::consts::PI;
use std::path::Path;

const E: f64 = 276e9;
const S: f64 = 1.0e-4;

/// The case text: a weave of `cell` (pattern and sizes), the representation's contact tables and
/// the `[test]` keys `test`.
fn case(representation: &str, cell: &str, test: &str) -> String {
    let contact = if representation == "line" {
        "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.2\nmu_kinetic = 0.2\n"
    } else {
        "[particle]\nsphere_spacing = 1.0e-5\n[particle.contact]\nmodel = \"hooke\"\nfriction = 0.2\n"
    };
    format!(
        "name = \"tighten\"\nrepresentation = \"{representation}\"\n[[material]]\nname = \"IM7\"\n\
         youngs_modulus = {E:e}\nshear_modulus = 16e9\ndensity = 1780.0\n\
         [geometry]\nkind = \"weave\"\nwarp_spacing = {S:e}\nweft_spacing = {S:e}\n\
         yarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\nlumped_fibers = 1\n{cell}\n\
         {contact}[test]\nkind = \"weave_tighten\"\n{test}\n"
    )
}

const PLAIN: &str = "pattern = \"plain\"\nwarp_yarns = 2\nweft_yarns = 2";

fn run(text: &str) -> StudyOutput {
    let case = parse_case(text, Path::new("tighten.toml")).unwrap_or_else(|e| panic!("{e}"));
    run_case(&case, &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}"))
}

fn column(out: &StudyOutput, name: &str) -> Vec<f64> {
    let c = out.history.columns.iter().position(|c| c == name).unwrap();
    out.history.rows.iter().map(|r| r[c]).collect()
}

fn strictly(values: &[f64], rising: bool) -> bool {
    values
        .windows(2)
        .all(|w| if rising { w[1] > w[0] } else { w[1] < w[0] })
}

#[test]
fn pulled_plain_weave_loses_crimp_and_gains_tension_on_both_representations() {
    for rep in ["line", "particle"] {
        let out = run(&case(rep, PLAIN, "displacement = 1e-6\nsteps = 4"));
        for key in ["crimp_warp", "crimp_weft", "thickness_m"] {
            let v = column(&out, key);
            assert!(strictly(&v, false), "{rep}: {key} falls: {v:?}");
        }
        for key in ["tension_warp_n", "tension_weft_n"] {
            let v = column(&out, key);
            assert!(strictly(&v, true), "{rep}: {key} rises: {v:?}");
        }
        // Pulled both ways, the cell grows by 2u each way and the mass is spread thinner.
        let density = column(&out, "areal_density_kg_m2");
        let grown = density[0] * S * S * 4.0 / ((2.0 * S + 2e-6) * (2.0 * S + 2e-6));
        assert!(
            (density[4] / grown - 1.0).abs() < 1e-9,
            "{rep}: {} vs {grown}",
            density[4]
        );
        // The deformed fibers, as a fiber file.
        let (_, json) = out
            .files
            .iter()
            .find(|(name, _)| name == "deformed_fibers.json")
            .expect("deformed_fibers.json");
        let dir = std::env::temp_dir().join(format!("fibermech_tighten_{rep}"));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("deformed_fibers.json");
        std::fs::write(&file, json).unwrap();
        let set = load_fiber_set(&file).unwrap();
        assert_eq!(set.fibers.len(), 4);
        let warp = &set.fibers[0].points;
        assert!(
            (warp[0][0] + 1e-6).abs() < 1e-12
                && (warp[warp.len() - 1][0] - 2.0 * S - 1e-6).abs() < 1e-12
        );
    }
    // On lines the unloaded state's crimp is the generator's (the deformed-path reading is its
    // definition): the cosine path's, 0.0242.
    let out = run(&case("line", PLAIN, "displacement = 1e-6\nsteps = 1"));
    let generated = parse_case(
        &case("line", PLAIN, "displacement = 1e-6\nsteps = 1"),
        Path::new("t.toml"),
    )
    .unwrap()
    .weave_summary()
    .unwrap();
    let c = column(&out, "crimp_warp");
    assert!(
        (c[0] / generated.crimp_warp - 1.0).abs() < 1e-12,
        "{} {}",
        c[0],
        generated.crimp_warp
    );
}

#[test]
fn pulling_the_warps_passes_crimp_to_the_free_wefts() {
    for rep in ["line", "particle"] {
        let out = run(&case(
            rep,
            PLAIN,
            "displacement = 1e-6\nsteps = 3\nyarns = \"warp\"",
        ));
        let (warp, weft) = (column(&out, "crimp_warp"), column(&out, "crimp_weft"));
        assert!(strictly(&warp, false), "{rep}: {warp:?}");
        assert!(strictly(&weft, true), "{rep}: {weft:?}");
        // The wefts' ends are free along their axis: they carry no tension but, on lines, the
        // force of the weak holding springs on those ends (`holding_force_n`, 1e-5 of the warps').
        let t = out.get("tension_weft_n").unwrap();
        let held = out.get("holding_force_n").unwrap_or(0.0);
        let warp = out.get("tension_warp_n").unwrap();
        assert!(
            t.abs() <= held + 1e-9 * warp && held < 1e-4 * warp,
            "{rep}: {t} {held}"
        );
    }
}

/// One straight warp (a 1 × 1 cell, warp over, its weft removed), L = s.
const STRAIGHT: &str = "pattern = [[1]]\nwarp_yarns = 1\nweft_yarns = 1\n\
                        [[geometry.defect]]\nkind = \"missing_pick\"\nweft = 0";

#[test]
fn a_straight_yarn_carries_ea_times_its_strain() {
    // Lumped radius h/2 = 1e-5 m.
    let ea = E * PI * 1e-10;
    for rep in ["line", "particle"] {
        let u = 2e-7;
        let out = run(&case(
            rep,
            STRAIGHT,
            &format!("displacement = {u:e}\nsteps = 2\nyarns = \"warp\""),
        ));
        let t = out.get("tension_warp_n").unwrap();
        let exact = ea * 2.0 * u / S;
        // Lines: Newton to round-off; particles: static equilibrium to 1e-8 of the load scale
        // (`particle.equilibrium_tolerance`).
        let tolerance = if rep == "line" { 1e-9 } else { 1e-7 };
        assert!(
            (t / exact - 1.0).abs() < tolerance,
            "{rep}: {t} vs E A eps = {exact}"
        );
        assert!(out.get("crimp_warp").unwrap().abs() < 1e-12);
        // Force control: the tension is the force, the cell grows by F L / (E A).
        let f = 3.0;
        let out = run(&case(
            rep,
            STRAIGHT,
            &format!("force = {f}\nsteps = 2\nyarns = \"warp\""),
        ));
        assert!(
            (out.get("tension_warp_n").unwrap() / f - 1.0).abs() < 1e-6,
            "{rep}"
        );
        let stretch = out.get("cell_x_m").unwrap() - S;
        assert!(
            (stretch / (f * S / ea) - 1.0).abs() < 1e-6,
            "{rep}: {stretch:e}"
        );
    }
}

#[test]
fn bad_weave_tighten_input_names_the_key() {
    let err = |text: String| parse_case(&text, Path::new("t.toml")).unwrap_err();
    let e = err(case(
        "line",
        PLAIN,
        "displacement = 1e-6\nforce = 1.0\nsteps = 2",
    ));
    assert_eq!(e.field, "test.displacement", "{e}");
    let e = err(case("line", PLAIN, "displacement = 0.0\nsteps = 2"));
    assert_eq!(e.field, "test.displacement", "{e}");
    let e = err(case(
        "line",
        PLAIN,
        "displacement = 1e-6\nsteps = 2\nyarns = \"fill\"",
    ));
    assert_eq!(e.field, "test.yarns", "{e}");
    let broken = format!(
        "{PLAIN}\n[[geometry.defect]]\nkind = \"broken_warp\"\nwarp = 0\nposition = 1e-4\ngap = 3e-5"
    );
    let e = err(case("line", &broken, "displacement = 1e-6\nsteps = 2"));
    assert_eq!(e.field, "geometry", "{e}");
    assert!(e.message.contains("continuous"), "{e}");
    let e = err(
        case("line", PLAIN, "displacement = 1e-6\nsteps = 2").replace(
            "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.2\nmu_kinetic = 0.2\n",
            "",
        ),
    );
    assert_eq!(e.field, "contact", "{e}");
}
