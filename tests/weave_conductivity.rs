//! Weave conductivity (`[test] kind = "conductivity"` with `direction`): a plain-weave cell without
//! contact conduction conducts only along the yarns that reach both end planes, so
//!
//!   k_eff = (L₀ / A_cell) Σ_i k π r_i² / ℓ_i
//!
//! (ℓ_i the path length of fiber i between its innermost hot and cold nodes, L₀ the distance
//! between the held regions, A_cell the cell's section) — on the crimped cosine path
//! ℓ_i ≈ (1 + crimp) L₀, the path-length factor; a tightened cell (its yarns pressed into each
//! other by `weave_tighten`) passes heat from yarn to yarn through the contacts.

use fibermech::bridge::convert::to_particle::fibers_to_chains;
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use std::f64::consts::PI;
use std::path::Path;

const K: f64 = 6.83;

fn material() -> String {
    format!(
        "[[material]]\nname = \"carbon\"\nyoungs_modulus = 230e9\nshear_modulus = 16e9\n\
         density = 1780.0\nconductivity = {K}\n"
    )
}

const WEAVE: &str = "[geometry]\nkind = \"weave\"\npattern = \"plain\"\nwarp_yarns = 2\n\
                     weft_yarns = 2\nwarp_spacing = 1.0e-4\nweft_spacing = 1.0e-4\n\
                     yarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"carbon\"\n\
                     lumped_fibers = 1\n";

fn conductivity_case(representation: &str, geometry: &str, test: &str) -> String {
    format!(
        "name = \"k\"\nrepresentation = \"{representation}\"\n{}{geometry}[test]\n\
         kind = \"conductivity\"\nt_hot = 310.0\nt_cold = 300.0\n{test}\n",
        material()
    )
}

fn run(text: &str, dir: &Path) -> StudyOutput {
    let case = parse_case(text, &dir.join("k.toml")).unwrap_or_else(|e| panic!("{e}"));
    run_case(&case, &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}"))
}

/// k_eff of the contact-free network on `nodes` (per fiber, in order along it) held within
/// `depth` of the bounding planes normal to x: (L₀ / A) Σ k π r² / ℓ_i.
fn series_conductivity(
    nodes: &[Vec<[f64; 3]>],
    fiber_radius: f64,
    node_radius: f64,
    depth: f64,
) -> f64 {
    let all = || nodes.iter().flatten();
    let x_min = all().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let x_max = all().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let hot = |p: &[f64; 3]| p[0] <= x_min + depth;
    let cold = |p: &[f64; 3]| p[0] >= x_max - depth;
    let hot_face = all()
        .filter(|p| hot(p))
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let cold_face = all()
        .filter(|p| cold(p))
        .map(|p| p[0])
        .fold(f64::INFINITY, f64::min);
    let length = cold_face - hot_face;
    let mut conductance_length = 0.0;
    for fiber in nodes {
        let (Some(a), Some(b)) = (fiber.iter().rposition(hot), fiber.iter().position(cold)) else {
            continue;
        };
        let path: f64 = fiber[a..=b]
            .windows(2)
            .map(|w| {
                ((w[1][0] - w[0][0]).powi(2)
                    + (w[1][1] - w[0][1]).powi(2)
                    + (w[1][2] - w[0][2]).powi(2))
                .sqrt()
            })
            .sum();
        conductance_length += PI * fiber_radius * fiber_radius / path;
    }
    let extent = |k: usize, pad: f64| {
        all().map(|p| p[k] + pad).fold(f64::NEG_INFINITY, f64::max)
            - all().map(|p| p[k] - pad).fold(f64::INFINITY, f64::min)
    };
    let area = extent(1, 0.0) * extent(2, node_radius);
    K * length * conductance_length / area
}

#[test]
fn a_weave_without_contact_conduction_conducts_along_the_warps_alone() {
    let dir = std::env::temp_dir();
    for rep in ["line", "particle"] {
        let text = conductivity_case(rep, WEAVE, "direction = \"warp\"");
        let case = parse_case(&text, &dir.join("k.toml")).unwrap();
        let fibers = case.fibers();
        let r = fibers.fibers[0].radius;
        // The network's nodes: the fiber points (lines) or the chains' sphere centres.
        let (nodes, node_radius): (Vec<Vec<[f64; 3]>>, f64) = if rep == "line" {
            (fibers.fibers.iter().map(|f| f.points.clone()).collect(), r)
        } else {
            let chains = fibers_to_chains(fibers, None, None);
            let mut nodes = vec![Vec::new(); fibers.fibers.len()];
            for (p, &f) in chains.positions.iter().zip(&chains.fiber) {
                nodes[f].push(*p);
            }
            (nodes, chains.radii[0])
        };
        let out = run(&text, &dir);
        let k = out.get("conductivity_w_per_mk").unwrap();
        let exact = series_conductivity(&nodes, r, node_radius, 2.0 * node_radius);
        assert!((k / exact - 1.0).abs() < 1e-9, "{rep}: {k} vs {exact}");
        // The wefts reach neither plane: without contact heat they float.
        assert!(out.get("floating_particles").unwrap() > 0.0, "{rep}");
        if rep == "line" {
            // The path-length factor: two warps of πr² over the cell's 2s × 4r section, their
            // paths (1 + crimp) longer than the cell (to the held ends' share of the path).
            let crimp = case.weave_summary().unwrap().crimp_warp;
            let estimate = K * 2.0 * PI * r * r / (2e-4 * 4.0 * r) / (1.0 + crimp);
            assert!((k / estimate - 1.0).abs() < 0.01, "{k} vs {estimate}");
        }
    }
}

#[test]
fn a_tightened_weave_conducts_from_yarn_to_yarn_through_its_contacts() {
    for rep in ["line", "particle"] {
        let dir = std::env::temp_dir().join(format!("fibermech_weave_k_{rep}"));
        std::fs::create_dir_all(&dir).unwrap();
        // Tighten: every yarn end pulled outward by 1 µm.
        let tables = if rep == "line" {
            "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.2\nmu_kinetic = 0.2\n"
        } else {
            "[particle]\nsphere_spacing = 1.0e-5\n[particle.contact]\nmodel = \"hooke\"\nfriction = 0.2\n"
        };
        let tighten = format!(
            "name = \"t\"\nrepresentation = \"{rep}\"\n{}{WEAVE}{tables}[test]\n\
             kind = \"weave_tighten\"\ndisplacement = 1e-6\nsteps = 2\n",
            material()
        );
        let out = run(&tighten, &dir);
        let (_, json) = out
            .files
            .iter()
            .find(|(n, _)| n == "deformed_fibers.json")
            .unwrap();
        std::fs::write(dir.join("deformed_fibers.json"), json).unwrap();
        // The deformed state carries the contact penetrations of its solve; particles: spheres
        // of the fiber diameter every radius, as in the tightening (at the default 2r spacing
        // the crossing spheres miss each other).
        let heat = if rep == "line" {
            ""
        } else {
            "[heat]\nspacing = 1.0e-5\nsphere_diameter = 2.0e-5\n"
        };
        let file = format!(
            "[geometry]\nkind = \"file\"\npath = \"deformed_fibers.json\"\noverlap_tolerance = 0.5\n{heat}"
        );
        let k = |h: f64, direction: &str| {
            let out = run(
                &conductivity_case(
                    rep,
                    &file,
                    &format!("direction = \"{direction}\"\ncontact_conductance = {h:e}"),
                ),
                &dir,
            );
            (
                out.get("conductivity_w_per_mk").unwrap(),
                out.get("contacts").unwrap(),
                out.get("floating_particles").unwrap(),
            )
        };
        for direction in ["warp", "through_thickness"] {
            let (bare, _, _) = k(0.0, direction);
            let (conducting, contacts, floating) = k(1e7, direction);
            assert!(contacts > 0.0, "{rep} {direction}: the pressed yarns touch");
            assert!(
                conducting > bare,
                "{rep} {direction}: {conducting} vs {bare}"
            );
            assert_eq!(floating, 0.0, "{rep} {direction}: every yarn takes part");
        }
    }
}

#[test]
fn weave_direction_input_errors_name_the_key() {
    let dir = std::env::temp_dir();
    let err = |test: &str| {
        parse_case(&conductivity_case("line", WEAVE, test), &dir.join("k.toml")).unwrap_err()
    };
    assert_eq!(err("direction = \"warp\"\naxis = \"x\"").field, "test.axis");
    assert_eq!(err("direction = \"bias\"").field, "test.direction");
    assert_eq!(
        err("direction = \"warp\"\nstrain_rate = 1.0\nduration = 1e-3").field,
        "test.direction"
    );
    assert_eq!(
        err("direction = \"warp\"\nreference_conductivity = -1.0").field,
        "test.reference_conductivity"
    );
}

/// The 3-D defect study (`studies/weave3d_defects/`, 2-layer orthogonal cell, one lumped carbon
/// fiber per yarn) without contact heat: each defect removes exactly the share of the yarns it
/// cuts. Along the warp, k is the series sum over the stuffers and binders that reach both
/// planes (the binders' paths longer by their crimp); along the weft the 8 identical straight
/// wefts carry it (a missing pick or a cut weft: 7/8); through the thickness only the binders
/// do, each through its 3 whole transits between a top and a bottom column (the half transits at
/// the cell's ends x = 0, L_x are dead ends), so a cut transit leaves (1 + 2/3)/2 = 5/6. A
/// pulled-in weft no longer reaches the far plane (7/8 along the weft); a crease lengthens the
/// warp-direction paths (the series sum) and thickens the cell (the wefts' share over a larger
/// section).
#[test]
fn weave3d_defects_remove_the_share_of_the_yarns_they_cut() {
    let dir = std::env::temp_dir();
    let k = |name: &str, direction: &str| -> (f64, Vec<Vec<[f64; 3]>>, f64) {
        let path = format!("studies/weave3d_defects/{name}.toml");
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replacen(
                "contact_conductance = 1.0e5",
                "contact_conductance = 0.0",
                1,
            )
            .replacen(
                "direction = \"warp\"",
                &format!("direction = \"{direction}\""),
                1,
            );
        let case = parse_case(&text, &dir.join("k.toml")).unwrap_or_else(|e| panic!("{e}"));
        let fibers = case.fibers();
        let nodes = fibers.fibers.iter().map(|f| f.points.clone()).collect();
        let out = run(&text, &dir);
        (
            out.get("conductivity_w_per_mk").unwrap(),
            nodes,
            fibers.fibers[0].radius,
        )
    };
    // Implicit steps to |Q_hot − Q_cold| ≤ 1e-6 |Q_hot|.
    let tolerance = 1e-5;
    for name in ["none", "broken_warp", "broken_binder", "wrinkle"] {
        let (k, nodes, r) = k(name, "warp");
        let exact = series_conductivity(&nodes, r, r, 2.0 * r);
        assert!(
            (k / exact - 1.0).abs() < tolerance,
            "{name}: {k} vs {exact}"
        );
    }
    let (weft, flat, r) = k("none", "weft");
    for name in ["missing_pick", "broken_fill", "pulled_in_filling"] {
        let ratio = k(name, "weft").0 / weft;
        assert!((ratio - 7.0 / 8.0).abs() < tolerance, "{name}: {ratio}");
    }
    // The crease lifts the straight wefts whole (their length unchanged): only the section
    // grows, by the thickness max(z + r) − min(z − r) (5 h → 5 h + amplitude).
    let thickness = |nodes: &[Vec<[f64; 3]>]| {
        let z = || nodes.iter().flatten().map(|p| p[2]);
        z().fold(f64::NEG_INFINITY, f64::max) - z().fold(f64::INFINITY, f64::min) + 2.0 * r
    };
    let (wrinkled, creased, _) = k("wrinkle", "weft");
    let expected = thickness(&flat) / thickness(&creased);
    assert!(
        (expected - 1.0 / 1.1).abs() < 1e-9,
        "the crease adds its 10 µm to the 100 µm: {expected}"
    );
    assert!(
        (wrinkled / weft / expected - 1.0).abs() < tolerance,
        "{} vs {expected}",
        wrinkled / weft
    );
    let (through, _, _) = k("none", "through_thickness");
    let ratio = k("broken_binder", "through_thickness").0 / through;
    assert!((ratio - 5.0 / 6.0).abs() < tolerance, "{ratio}");
    assert!(through > 0.0);
}

/// The 3-D defect study's cell compacted (`studies/weave3d_defects/compacted.sh`, here by 5 % in
/// 2 steps): pressed as lines, its deformed fibers read back as a fiber file conduct along the
/// warp without contact heat exactly as the series sum over the deformed stuffers and binders
/// (the file round trip and the conductivity network on a pressed 3-D cell), and with contact
/// heat the pressed yarns touch where the as-generated ones only met to round-off: more
/// conducting contacts, a contact conductance no longer negligible against the yarns'.
#[test]
fn a_compacted_3d_cell_conducts_through_its_deformed_yarns_and_new_contacts() {
    let dir = std::env::temp_dir().join(format!("fibermech-compacted3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let geometry = "[geometry]\nkind = \"weave3d\"\narchitecture = \"orthogonal\"\nlayers = 2\n\
                    warp_yarns = 2\nweft_yarns = 4\nwarp_spacing = 1.0e-4\nweft_spacing = 1.6e-4\n\
                    yarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"carbon\"\n\
                    lumped_fibers = 1\n";
    let press = format!(
        "name = \"press\"\nrepresentation = \"line\"\n{}{geometry}\
         [contact]\npenalty_stiffness = 1e10\nmu_static = 0.2\nmu_kinetic = 0.2\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 9.5e-5\nsteps = 2\n",
        material()
    );
    let pressed = run(&press, &dir);
    let (_, fibers) = pressed
        .files
        .iter()
        .find(|(name, _)| name == "deformed_fibers.json")
        .unwrap();
    std::fs::write(dir.join("deformed_fibers.json"), fibers).unwrap();
    let file = "[geometry]\nkind = \"file\"\npath = \"deformed_fibers.json\"\n\
                overlap_tolerance = 0.5\n";
    let k = |geometry: &str, contact_conductance: f64| {
        let test = format!("direction = \"warp\"\ncontact_conductance = {contact_conductance}");
        run(&conductivity_case("line", geometry, &test), &dir)
    };
    let case = parse_case(
        &conductivity_case("line", file, "direction = \"warp\""),
        &dir.join("k.toml"),
    )
    .unwrap();
    let deformed = case.fibers();
    let nodes: Vec<Vec<[f64; 3]>> = deformed.fibers.iter().map(|f| f.points.clone()).collect();
    let r = deformed.fibers[0].radius;
    let exact = series_conductivity(&nodes, r, r, 2.0 * r);
    let conducted = k(file, 0.0).get("conductivity_w_per_mk").unwrap();
    assert!(
        (conducted / exact - 1.0).abs() < 1e-5,
        "{conducted} vs {exact}"
    );
    let (as_generated, compacted) = (k(geometry, 1.0e5), k(file, 1.0e5));
    let contacts = |out: &StudyOutput| out.get("contacts").unwrap();
    assert!(
        contacts(&compacted) > contacts(&as_generated),
        "{} vs {}",
        contacts(&compacted),
        contacts(&as_generated)
    );
    let yarn_conductance = K * PI * r * r / 1.0e-4; // 0.1 mm of yarn
    let contact_conductance = compacted.get("contact_conductance_w_per_k").unwrap();
    assert!(
        contact_conductance > 0.1 * yarn_conductance,
        "{contact_conductance} vs {yarn_conductance}"
    );
    assert!(as_generated.get("contact_conductance_w_per_k").unwrap() < 1e-12 * yarn_conductance);
}
