//! TexGen import (`[geometry] kind = "texgen"`) of the hand-written `.tg3` files in
//! tests/data/texgen (the XML that TexGen 3 saves): a plain-weave pattern cell is the same
//! geometry as the equivalent `kind = "weave"`, its FabricThickness sets the crossing amplitude
//! (crimp against the cosine path's arc length), master-node yarns follow their nodes and their
//! Bézier centreline (arc length by the Bernstein form here), and bad files are refused naming
//! the file and the element.

use fibermech::bridge::study::parse_case;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const HEAD: &str = r#"name = "texgen"
representation = "line"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
conductivity = 5.4
heat_capacity = 700.0
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
contact_conductance = 1.0e5
"#;

/// A case in tests/data/texgen (file paths relative to it) with these `[geometry]` lines.
fn case(geometry: &str) -> Result<fibermech::bridge::study::LoadedCase, String> {
    let text = format!("{HEAD}[geometry]\n{geometry}\n");
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/texgen/case.toml"
    ));
    parse_case(&text, path).map_err(|e| e.to_string())
}

#[test]
fn a_plain_weave_pattern_cell_is_the_equivalent_weave() {
    let imported =
        case("kind = \"texgen\"\npath = \"plain_4x4.tg3\"\nmaterial = \"IM7\"\nfibers_per_yarn = 7\nradius = 2.6e-6")
            .unwrap();
    // The same cell written as a weave: 0.1 mm spacing, 0.06 × 0.02 mm yarns (GeometryScale mm).
    let weave = case(
        "kind = \"weave\"\npattern = \"plain\"\nwarp_yarns = 4\nweft_yarns = 4\n\
         warp_spacing = 1.0e-4\nweft_spacing = 1.0e-4\nyarn_width = 6.0e-5\nyarn_height = 2.0e-5\n\
         material = \"IM7\"\nfibers_per_yarn = 7\nradius = 2.6e-6",
    )
    .unwrap();
    assert_eq!(imported.fibers(), weave.fibers());
    let (a, b) = (
        imported.weave_summary().unwrap(),
        weave.weave_summary().unwrap(),
    );
    assert_eq!(a, b);
    assert_eq!(a.fibers, 4 * 2 * 7);
    assert!(
        a.crimp_warp > 0.02 && a.fiber_volume_fraction > 0.08,
        "{a:?}"
    );
    assert_eq!(
        imported.weave().unwrap().yarn_of_fiber,
        weave.weave().unwrap().yarn_of_fiber
    );
}

/// Crimp of z = a cos(π x / s) over a half-wave, by the trapezoidal rule on the periodic
/// integrand: (1/s) ∫₀ˢ √(1 + (aπ/s)² sin²(πx/s)) dx − 1.
fn cosine_crimp(a: f64, s: f64) -> f64 {
    let n = 4096;
    let k = a * PI / s;
    (0..n)
        .map(|i| (1.0 + (k * (PI * i as f64 / n as f64).sin()).powi(2)).sqrt())
        .sum::<f64>()
        / n as f64
        - 1.0
}

#[test]
fn fabric_thickness_sets_the_crossing_amplitude() {
    // FabricThickness 0.05 mm with 0.02 mm yarns: crossings at ±T/4 = ±12.5 µm, a 5 µm gap.
    let c = case(
        "kind = \"texgen\"\npath = \"plain_4x4_gap.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 3",
    )
    .unwrap();
    let summary = c.weave_summary().unwrap();
    let (a, s, h) = (0.0125e-3, 0.1e-3, 0.02e-3);
    let exact = cosine_crimp(a, s);
    // The centreline polyline falls short of the arc by at most ℓ²κ²/24 (relative), ℓ its
    // chord's arc ≤ dt √(1 + (aπ/s)²), κ ≤ aπ²/s².
    let points = c.weave().unwrap().centrelines[0].len();
    let dt = 4.0 * s / (points - 1) as f64;
    let slope = (1.0 + (a * PI / s).powi(2)).sqrt();
    let bound = slope * (dt * slope).powi(2) * (a * (PI / s).powi(2)).powi(2) / 24.0;
    for crimp in [summary.crimp_warp, summary.crimp_weft] {
        assert!(
            crimp <= exact && exact - crimp <= bound,
            "{crimp} vs {exact} (bound {bound:e})"
        );
    }
    assert!(exact - summary.crimp_warp < 1e-5);
    // The lumps reach the section's top and bottom at the crossings: t = 2a + h.
    assert!(
        (summary.thickness_m - (2.0 * a + h)).abs() < 1e-12,
        "{}",
        summary.thickness_m
    );
    // Touching sections (T = 2h) give the weave's a = h/2 and a smaller crimp.
    let touching =
        case("kind = \"texgen\"\npath = \"plain_4x4.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 3")
            .unwrap()
            .weave_summary()
            .unwrap();
    let exact_touching = cosine_crimp(0.5 * h, s);
    assert!((touching.crimp_warp - exact_touching).abs() < 1e-5);
    assert!(touching.crimp_warp < summary.crimp_warp);
}

/// A fine polyline of the cubic Bézier with control points b (its Bernstein form).
fn bezier_points(b: [[f64; 3]; 4]) -> Vec<[f64; 3]> {
    let n = 200_000;
    (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            let w = [
                (1.0 - t).powi(3),
                3.0 * (1.0 - t).powi(2) * t,
                3.0 * (1.0 - t) * t * t,
                t.powi(3),
            ];
            let mut p = [0.0; 3];
            for (wk, bk) in w.iter().zip(&b) {
                for c in 0..3 {
                    p[c] += wk * bk[c];
                }
            }
            p
        })
        .collect()
}

fn length(points: &[[f64; 3]]) -> f64 {
    points.windows(2).map(|w| distance(w[0], w[1])).sum()
}

/// Largest curvature of a fine polyline: 2 sin(turn)/|p₂ − p₀| over its triples.
fn max_curvature(points: &[[f64; 3]]) -> f64 {
    points
        .windows(3)
        .map(|w| {
            let (a, b) = (
                [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]],
                [w[2][0] - w[1][0], w[2][1] - w[1][1], w[2][2] - w[1][2]],
            );
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            let sin = distance(cross, [0.0; 3]) / (distance(a, [0.0; 3]) * distance(b, [0.0; 3]));
            2.0 * sin / distance(w[2], w[0])
        })
        .fold(0.0, f64::max)
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance from p to the polyline.
fn to_polyline(p: [f64; 3], line: &[[f64; 3]]) -> f64 {
    line.windows(2)
        .map(|w| {
            let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
            let q = [p[0] - w[0][0], p[1] - w[0][1], p[2] - w[0][2]];
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let t = ((q[0] * d[0] + q[1] * d[1] + q[2] * d[2]) / dd).clamp(0.0, 1.0);
            distance(
                p,
                [w[0][0] + t * d[0], w[0][1] + t * d[1], w[0][2] + t * d[2]],
            )
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn master_node_yarns_follow_their_nodes() {
    // One lumped fiber per yarn lies on the centreline itself.
    let one =
        case("kind = \"texgen\"\npath = \"yarns_2x2.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 1")
            .unwrap();
    let mm = 1e-3;
    let nodes: [[[f64; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [0.35, 0.0, 0.15], [0.7, 0.0, 0.0]],
        [[0.0, 0.35, 0.15], [0.35, 0.35, 0.0], [0.7, 0.35, 0.15]],
        [[0.0, 0.0, 0.15], [0.0, 0.35, 0.0], [0.0, 0.7, 0.15]],
        [[0.35, 0.0, 0.0], [0.35, 0.35, 0.15], [0.35, 0.7, 0.0]],
    ];
    let fibers = &one.fibers().fibers;
    assert_eq!(fibers.len(), 4);
    for (yarn, yarn_nodes) in nodes.iter().enumerate() {
        // Lumped radius = min(w/2, h/2) of the 0.2 × 0.1 mm section.
        assert!((fibers[yarn].radius - 0.05 * mm).abs() < 1e-15);
        for node in yarn_nodes {
            let p = node.map(|c| c * mm);
            let d = to_polyline(p, &fibers[yarn].points);
            assert!(
                d < 1e-3 * fibers[yarn].radius,
                "yarn {yarn}: node {p:?} is {d:e} m off"
            );
        }
    }
    // Yarn 0: Bézier with the nodes' tangents +x: control points P_k + x d/3, P_{k+1} − x d/3.
    let layout = one.weave().unwrap();
    let p: Vec<[f64; 3]> = nodes[0].iter().map(|n| n.map(|c| c * mm)).collect();
    let (mut expected, mut kappa) = (0.0, 0.0f64);
    for k in 0..2 {
        let d = distance(p[k], p[k + 1]) / 3.0;
        let fine = bezier_points([
            p[k],
            [p[k][0] + d, p[k][1], p[k][2]],
            [p[k + 1][0] - d, p[k + 1][1], p[k + 1][2]],
            p[k + 1],
        ]);
        expected += length(&fine);
        kappa = kappa.max(max_curvature(&fine));
    }
    // The centreline's chords (arc ℓ each) fall short by at most ℓ³κ²/24 each.
    let centreline = &layout.centrelines[0];
    let chord = centreline
        .windows(2)
        .map(|w| distance(w[0], w[1]))
        .fold(0.0, f64::max);
    let bound = expected * (chord * kappa).powi(2) / 24.0 * 1.01;
    let polyline = length(centreline);
    assert!(
        polyline <= expected * (1.0 + 1e-12) && expected - polyline <= bound,
        "centreline {polyline} m vs Bézier {expected} m (bound {bound:e} m)"
    );
    // Crimp's projected length: the repeat along x.
    assert!((layout.paths[0].length() - 0.7 * mm).abs() < 1e-15);
    // The cell from the domain planes: 0.7 mm square.
    assert_eq!(layout.domain, [0.7 * mm, 0.7 * mm]);
    let summary = one.weave_summary().unwrap();
    assert_eq!((summary.yarns, summary.fibers), (4, 4));

    // Three lumps per yarn stay in the section around the centreline (half-width 0.1 mm).
    let three =
        case("kind = \"texgen\"\npath = \"yarns_2x2.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 3")
            .unwrap();
    let layout = three.weave().unwrap();
    assert_eq!(three.fibers().fibers.len(), 12);
    for (f, fiber) in three.fibers().fibers.iter().enumerate() {
        let yarn = layout.yarn_of_fiber[f];
        assert_eq!(yarn, f / 3);
        for p in &fiber.points {
            let d = to_polyline(*p, &layout.centrelines[yarn]);
            assert!(
                d <= 0.1 * mm - fiber.radius + 1e-9 * mm,
                "fiber {f}: {d:e} m off"
            );
        }
    }
}

/// Writes `text` as a .tg3 file in the test's temporary folder and reads it as a case.
fn bad_file(name: &str, text: &str) -> String {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("texgen_bad");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(name), text).unwrap();
    let case_text = format!(
        "{HEAD}[geometry]\nkind = \"texgen\"\npath = \"{name}\"\nmaterial = \"IM7\"\nlumped_fibers = 2\n"
    );
    match parse_case(&case_text, &dir.join("case.toml")) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_files_name_the_file_and_the_element() {
    let plain = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/texgen/plain_4x4.tg3"
    ))
    .unwrap();
    let cases = [
        ("missing.tg3", None, "cannot read it"),
        (
            "broken.tg3",
            Some("<TexGenModel><Textile".to_string()),
            "not well-formed XML",
        ),
        (
            "three.tg3",
            Some(plain.replacen(
                "<PatternElement value=\"1\" />",
                "<PatternElement value=\"1\" /><PatternElement value=\"0\" />",
                1,
            )),
            "<PatternCell x=\"0\" y=\"0\"> (line 4): holds the stack [0, 1, 0]",
        ),
        (
            "width.tg3",
            Some(plain.replacen(
                "<XYarnData index=\"2\" Width=\"0.06\"",
                "<XYarnData index=\"2\" Width=\"0.05\"",
                1,
            )),
            "<XYarnData index=\"2\">",
        ),
        (
            "thin.tg3",
            Some(plain.replace("FabricThickness=\"0.04\"", "FabricThickness=\"0.03\"")),
            "would interpenetrate",
        ),
        (
            "unit.tg3",
            Some(plain.replace("GeometryScale=\"mm\"", "GeometryScale=\"furlong\"")),
            "`GeometryScale` = \"furlong\"",
        ),
        (
            "number.tg3",
            Some(plain.replacen("Spacing=\"0.1\"", "Spacing=\"abc\"", 1)),
            "`Spacing` = \"abc\" is not a finite number",
        ),
    ];
    for (name, text, expected) in cases {
        let message = match text {
            Some(t) => bad_file(name, &t),
            None => {
                let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("texgen_bad");
                std::fs::create_dir_all(&dir).unwrap();
                let case_text = format!(
                    "{HEAD}[geometry]\nkind = \"texgen\"\npath = \"{name}\"\nmaterial = \"IM7\"\nlumped_fibers = 2\n"
                );
                parse_case(&case_text, &dir.join("case.toml"))
                    .err()
                    .unwrap()
                    .to_string()
            }
        };
        assert!(
            message.contains("geometry.path") && message.contains(name),
            "{name}: {message}"
        );
        assert!(message.contains(expected), "{name}: {message}");
    }
    // Keys the file sets, and keys a weave does not have.
    let err = case("kind = \"texgen\"\npath = \"plain_4x4.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 2\nwarp_yarns = 4")
        .unwrap_err();
    assert!(
        err.contains("`geometry.warp_yarns` is read from the TexGen file"),
        "{err}"
    );
    let err = case("kind = \"texgen\"\npath = \"plain_4x4.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 2\nlumps = 4")
        .unwrap_err();
    assert!(err.contains("unknown field `lumps`"), "{err}");
    // Explicit yarns take their section from the file.
    let err = case("kind = \"texgen\"\npath = \"yarns_2x2.tg3\"\nmaterial = \"IM7\"\nlumped_fibers = 2\nsection = \"ellipse\"")
        .unwrap_err();
    assert!(err.contains("geometry.section"), "{err}");
}
