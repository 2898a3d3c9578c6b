//! The 2-D weave generator (`[geometry] kind = "weave"`) and its defects: crimp against the
//! cosine path's arc length (an elliptic integral, computed here by quadrature), no overlapping
//! fibers, the volume fraction against a hand count, and each defect's placement and size.

use fibermech::bridge::geometry::overlap::worst_overlap;
use fibermech::bridge::geometry::weave::{generate_weave, pattern_cell, WeaveLayout, WeaveSpec};
use fibermech::bridge::geometry::FiberSet;
use std::f64::consts::PI;

/// Spacing s, yarn width and height of the test weaves (m).
const S: f64 = 1.0e-4;
const W: f64 = 6.0e-5;
const H: f64 = 2.0e-5;

/// A 4 × 4 weave of `pattern` with `extra` keys (TOML lines).
fn spec(pattern: &str, yarn: &str, extra: &str) -> WeaveSpec {
    let text = format!(
        "pattern = {pattern}\nwarp_yarns = 4\nweft_yarns = 4\nwarp_spacing = {S:e}\n\
         weft_spacing = {S:e}\nyarn_width = {W:e}\nyarn_height = {H:e}\nmaterial = \"IM7\"\n\
         {yarn}\n{extra}"
    );
    toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

const EXPLICIT: &str = "fibers_per_yarn = 19\nradius = 2.6e-6";
const LUMPED_ONE: &str = "lumped_fibers = 1";

fn build(s: &WeaveSpec) -> (FiberSet, WeaveLayout) {
    checked(generate_weave(s))
}

/// A built weave, checked for overlapping fibers.
fn checked(
    built: Result<(FiberSet, WeaveLayout), fibermech::bridge::geometry::weave::WeaveError>,
) -> (FiberSet, WeaveLayout) {
    let built = built.unwrap_or_else(|e| panic!("{}: {}", e.field, e.message));
    assert!(
        worst_overlap(&built.0).is_none(),
        "overlap: {:?}",
        worst_overlap(&built.0)
    );
    built
}

/// Crimp of z = a cos(π x / s) over a half-wave: (1/s) ∫₀ˢ √(1 + (aπ/s)² sin²(πx/s)) dx − 1
/// (a complete elliptic integral of the second kind), by the trapezoidal rule on the periodic
/// integrand (spectrally accurate) with `n` points.
fn cosine_crimp(a: f64, s: f64, n: usize) -> f64 {
    let k = a * PI / s;
    (0..n)
        .map(|i| {
            let x = s * i as f64 / n as f64;
            (1.0 + (k * (PI * x / s).sin()).powi(2)).sqrt()
        })
        .sum::<f64>()
        / n as f64
        - 1.0
}

/// The same by composite Simpson (an independent check of the quadrature).
fn cosine_crimp_simpson(a: f64, s: f64, n: usize) -> f64 {
    let k = a * PI / s;
    let f = |x: f64| (1.0 + (k * (PI * x / s).sin()).powi(2)).sqrt();
    let h = s / n as f64;
    let inner: f64 = (1..n)
        .map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (f(0.0) + f(s) + inner) * h / 3.0 / s - 1.0
}

/// Largest relative shortfall of a polyline with chords of projected length dt on the cosine
/// path: arc − chord ≤ ℓ³κ²/24 per chord of arc ℓ ≤ dt √(1 + (aπ/s)²), κ ≤ aπ²/s².
fn chord_bound(a: f64, s: f64, dt: f64) -> f64 {
    let l = dt * (1.0 + (a * PI / s).powi(2)).sqrt();
    let kappa = a * (PI / s).powi(2);
    (1.0 + (a * PI / s).powi(2)).sqrt() * l * l * kappa * kappa / 24.0
}

#[test]
fn plain_weave_crimp_is_the_cosine_paths_arc_length() {
    let exact = cosine_crimp(H / 2.0, S, 4096);
    assert!((exact - cosine_crimp_simpson(H / 2.0, S, 4096)).abs() < 1e-13);
    // Series check: c ≈ (aπ/s)²/4 − 3 (aπ/s)⁴/64 for small aπ/s.
    let k = H / 2.0 * PI / S;
    assert!((exact - (k * k / 4.0 - 3.0 * k.powi(4) / 64.0)).abs() < k.powi(6) / 10.0);
    for yarn in [EXPLICIT, LUMPED_ONE] {
        let (set, layout) = build(&spec("\"plain\"", yarn, ""));
        let summary = layout.summary(&set, |_| 1780.0);
        let c = &layout.centrelines[0];
        let dt = c[1][0] - c[0][0];
        let bound = chord_bound(H / 2.0, S, dt);
        for crimp in [summary.crimp_warp, summary.crimp_weft] {
            // The polyline is shorter than the arc, by at most the chord bound.
            assert!(crimp <= exact + 1e-14, "{crimp} > {exact}");
            assert!(
                exact - crimp <= bound,
                "{crimp} vs {exact} (bound {bound:e})"
            );
        }
        assert!(
            exact - summary.crimp_warp > 0.0,
            "the chords must shorten the path"
        );
    }
}

/// The summary's volume fraction is the hand count `hand` less the chords' shortfall (at most
/// the relative `bound`), and its areal density ρ v_f t (ρ = 1780 kg/m³).
fn assert_hand_count(
    summary: &fibermech::bridge::geometry::weave::WeaveSummary,
    hand: f64,
    bound: f64,
) {
    let vf = summary.fiber_volume_fraction;
    assert!(
        vf <= hand * (1.0 + 1e-14) && hand - vf <= hand * bound,
        "{vf} vs {hand}"
    );
    let areal = 1780.0 * vf * summary.thickness_m;
    assert!((summary.areal_density_kg_m2 - areal).abs() < 1e-12 * areal);
}

#[test]
fn volume_fraction_matches_a_hand_count() {
    // One lumped fiber per yarn, on the centreline, radius h/2 (the clearance of the section's
    // centre); thickness 2a + h = 2h; 8 yarns of length 4s(1 + c) in a 4s × 4s cell.
    let (set, layout) = build(&spec("\"plain\"", LUMPED_ONE, ""));
    assert_eq!(set.fibers.len(), 8);
    assert!(set.fibers.iter().all(|f| f.radius == H / 2.0));
    let summary = layout.summary(&set, |_| 1780.0);
    assert!((summary.thickness_m - 2.0 * H).abs() < 1e-12 * H);
    let exact = cosine_crimp(H / 2.0, S, 4096);
    let hand = 8.0 * PI * (H / 2.0).powi(2) * 4.0 * S * (1.0 + exact) / (16.0 * S * S * 2.0 * H);
    let dt = layout.centrelines[0][1][0] - layout.centrelines[0][0][0];
    let bound = chord_bound(H / 2.0, S, dt);
    assert_hand_count(&summary, hand, bound);
    assert_eq!((summary.yarns, summary.fibers), (8, 8));
    assert_eq!(summary.segments, set.point_count() - 8);

    // Explicit untwisted fibers: each is an offset curve of the centreline over whole periods,
    // so each is as long as the centreline (to the chords' shortfall at its own curvature).
    let (set, layout) = build(&spec("\"plain\"", EXPLICIT, ""));
    assert_eq!(set.fibers.len(), 8 * 19);
    let centre = layout.crimp(fibermech::bridge::geometry::weave::Direction::Warp);
    for f in &set.fibers {
        let ratio = f.length() / (4.0 * S) - 1.0;
        assert!(
            (ratio - centre).abs() < 4.0 * chord_bound(H / 2.0, S, S / 20.0),
            "{ratio} vs {centre}"
        );
    }
}

#[test]
fn every_pattern_builds_without_overlap() {
    for (pattern, extra, cell) in [
        ("\"plain\"", "", vec![vec![1, 0], vec![0, 1]]),
        ("\"twill\"", "twill = [1, 1]", vec![vec![1, 0], vec![0, 1]]),
        (
            "\"basket\"",
            "",
            vec![
                vec![1, 1, 0, 0],
                vec![1, 1, 0, 0],
                vec![0, 0, 1, 1],
                vec![0, 0, 1, 1],
            ],
        ),
        ("[[1, 0], [0, 1]]", "", vec![vec![1, 0], vec![0, 1]]),
        (
            "[[1, 1, 0, 0], [0, 0, 1, 1]]",
            "",
            vec![vec![1, 1, 0, 0], vec![0, 0, 1, 1]],
        ),
    ] {
        let s = spec(pattern, EXPLICIT, extra);
        assert_eq!(pattern_cell(&s).unwrap(), cell, "{pattern}");
        build(&s);
    }
    // A 2/1 twill: each warp over 2, under 1, shifted by one weft per warp.
    let s = spec("\"twill\"", LUMPED_ONE, "twill = [2, 1]").clone();
    let cell = pattern_cell(&s).unwrap();
    assert_eq!(cell, vec![vec![1, 1, 0], vec![0, 1, 1], vec![1, 0, 1]]);
    // 5-harness satin, step 2: one interlacing per warp and per weft.
    let mut s = spec("\"satin\"", LUMPED_ONE, "satin_step = 2");
    s.warp_yarns = 5;
    s.weft_yarns = 10;
    let cell = pattern_cell(&s).unwrap();
    for j in 0..5 {
        assert_eq!(cell[j].iter().filter(|v| **v == 0).count(), 1);
        assert_eq!(cell.iter().filter(|r| r[j] == 0).count(), 1);
    }
    let (_, layout) = build(&s);
    // Long floats are flat: the satin's crimp is below the plain weave's.
    let plain = cosine_crimp(H / 2.0, S, 4096);
    assert!(layout.crimp(fibermech::bridge::geometry::weave::Direction::Warp) < plain / 2.0);
}

#[test]
fn generation_is_reproducible_and_thread_independent() {
    let s = spec("\"plain\"", EXPLICIT, "packing = \"random\"\nseed = 7");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| generate_weave(&s).unwrap());
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| generate_weave(&s).unwrap());
    assert_eq!(one, two);
    let mut other = s.clone();
    other.seed = 8;
    assert_ne!(generate_weave(&other).unwrap().0, one.0);
}

/// The 4 × 4 plain weave of one lumped fiber per yarn with one defect (its TOML keys).
fn lumped_with(defect: &str) -> (FiberSet, WeaveLayout) {
    build(&spec(
        "\"plain\"",
        LUMPED_ONE,
        &format!("[[defect]]\n{defect}"),
    ))
}

/// Fibers of yarn `id`.
fn of_yarn<'a>(
    set: &'a FiberSet,
    layout: &'a WeaveLayout,
    id: usize,
) -> Vec<&'a fibermech::bridge::geometry::Fiber> {
    set.fibers
        .iter()
        .zip(&layout.yarn_of_fiber)
        .filter(|(_, y)| **y == id)
        .map(|(f, _)| f)
        .collect()
}

#[test]
fn missing_pick_removes_exactly_one_weft() {
    let (base, base_layout) = build(&spec("\"plain\"", EXPLICIT, ""));
    let (set, layout) = build(&spec(
        "\"plain\"",
        EXPLICIT,
        "[[defect]]\nkind = \"missing_pick\"\nweft = 2",
    ));
    // Weft 2 is yarn 4 + 2 = 6.
    assert_eq!(set.fibers.len(), base.fibers.len() - 19);
    assert!(of_yarn(&set, &layout, 6).is_empty());
    assert_eq!(of_yarn(&base, &base_layout, 6).len(), 19);
    for id in (0..8).filter(|i| *i != 6) {
        assert_eq!(of_yarn(&set, &layout, id), of_yarn(&base, &base_layout, id));
    }
    assert_eq!(layout.summary(&set, |_| 1.0).yarns, 7);
    assert_eq!(layout.removed, (0..8).map(|i| i == 6).collect::<Vec<_>>());
}

#[test]
fn broken_yarns_leave_a_gap_of_the_given_size() {
    for (kind, key, index, id, axis) in [
        ("broken_warp", "warp", 1, 1, 0),
        ("broken_fill", "weft", 3, 7, 1),
    ] {
        let extra = format!(
            "[[defect]]\nkind = \"{kind}\"\n{key} = {index}\nposition = 1.3e-4\ngap = 5.0e-5"
        );
        let (set, layout) = build(&spec("\"plain\"", "lumped_fibers = 3", &extra));
        let pieces = of_yarn(&set, &layout, id);
        assert_eq!(pieces.len(), 6, "{kind}: 3 lumps in two pieces each");
        // Lumps lie on the mid-plane of the section (v = 0): their axial coordinate is t.
        for pair in pieces.chunks(2) {
            let end = pair[0].points.last().unwrap()[axis];
            let start = pair[1].points[0][axis];
            assert!((end - (1.3e-4 - 2.5e-5)).abs() < 1e-15, "{end}");
            assert!(
                (start - end - 5.0e-5).abs() < 1e-15,
                "{kind} gap {}",
                start - end
            );
        }
        // Explicit fibers: every fiber cut once.
        let (set, layout) = build(&spec("\"plain\"", EXPLICIT, &extra));
        assert_eq!(of_yarn(&set, &layout, id).len(), 38);
    }
}

#[test]
fn pulled_in_filling_ends_short_of_the_selvedge() {
    let (set, layout) = lumped_with("kind = \"pulled_in_filling\"\nweft = 0\npull_length = 1.5e-4");
    let f = of_yarn(&set, &layout, 4);
    assert_eq!(f.len(), 1);
    let end = f[0].points.last().unwrap()[1];
    assert!((end - (4.0 * S - 1.5e-4)).abs() < 1e-15, "{end}");
}

#[test]
fn waviness_and_wrinkle_displace_the_centreline_by_the_amplitude() {
    let (base, base_layout) = build(&spec("\"plain\"", LUMPED_ONE, ""));
    // In-plane waviness of warp 1 (yarn 1), wavelength 2s: a crest at t = s/2, a sample point.
    let (set, layout) = lumped_with(
        "kind = \"waviness\"\ndirection = \"warp\"\nyarn = 1\namplitude = 1.0e-5\nwavelength = 2.0e-4",
    );
    let moved: Vec<f64> = set.fibers[1]
        .points
        .iter()
        .zip(&base.fibers[1].points)
        .map(|(p, q)| p[1] - q[1])
        .collect();
    let largest = moved.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!((largest - 1.0e-5).abs() < 1e-18, "{largest}");
    // Along e_w = −y for a warp (e_w × e_t = e_z).
    for (p, d) in set.fibers[1].points.iter().zip(&moved) {
        assert!((d + 1.0e-5 * (2.0 * PI * p[0] / 2.0e-4).sin()).abs() < 1e-18);
    }
    // The wefts' crossings with warp 1 moved with it: weft i crosses it at y₁ + d(x_i).
    for weft in &layout.paths[4..] {
        let d = -1.0e-5 * (2.0 * PI * weft.position / 2.0e-4).sin();
        assert!((weft.crossings[1] - (1.5 * S + d)).abs() < 1e-18);
    }
    assert_eq!(set.fibers[0], base.fibers[0]);
    // Crease across x at x = 2s, 1.5s wide at its foot, 8 µm high.
    let (_, layout2) = lumped_with(
        "kind = \"wrinkle\"\naxis = \"x\"\nposition = 2.0e-4\nwidth = 1.5e-4\namplitude = 8.0e-6",
    );
    for (id, (c, c0)) in layout2
        .centrelines
        .iter()
        .zip(&base_layout.centrelines)
        .enumerate()
    {
        for (p, q) in c.iter().zip(c0) {
            let lift = p[2] - q[2];
            assert!(lift <= 8.0e-6 * (1.0 + 1e-12));
            if (q[0] - 2.0e-4).abs() >= 0.75e-4 {
                assert_eq!(p, q);
            }
            // At the crease line the surface is level: the centreline rises by the amplitude.
            if id < 4 && q[0] == 2.0e-4 {
                assert!((lift - 8.0e-6).abs() < 1e-18, "warp {id}: {lift}");
            }
        }
    }
}

#[test]
fn separation_opens_a_gap_between_two_yarns() {
    let (_, base_layout) = build(&spec("\"plain\"", LUMPED_ONE, ""));
    let (_, layout) = lumped_with(
        "kind = \"separation\"\ndirection = \"warp\"\nyarn = 1\ngap = 2.0e-5\nposition = 2.0e-4\nwidth = 2.0e-4",
    );
    // Warps 0 and 1 stay; 2 and 3 move along +y, by the full gap at x = 2s.
    for id in 0..4 {
        let (c, c0) = (&layout.centrelines[id], &base_layout.centrelines[id]);
        let shift = c
            .iter()
            .zip(c0)
            .map(|(p, q)| p[1] - q[1])
            .fold(0.0f64, f64::max);
        let expected = if id >= 2 { 2.0e-5 } else { 0.0 };
        assert!((shift - expected).abs() < 1e-18, "warp {id}: {shift}");
    }
}

#[test]
fn every_defect_builds_with_explicit_fibers_without_overlap() {
    for defect in [
        "kind = \"missing_pick\"\nweft = 1",
        "kind = \"broken_warp\"\nwarp = 0\nposition = 2.0e-4\ngap = 3.0e-5",
        "kind = \"broken_fill\"\nweft = 2\nposition = 1.0e-4\ngap = 3.0e-5",
        "kind = \"waviness\"\ndirection = \"weft\"\namplitude = 5.0e-6\nwavelength = 4.0e-4",
        "kind = \"wrinkle\"\naxis = \"y\"\nposition = 2.0e-4\nwidth = 2.0e-4\namplitude = -1.0e-5",
        "kind = \"pulled_in_filling\"\nweft = 3\npull_length = 1.0e-4",
        "kind = \"separation\"\ndirection = \"weft\"\nyarn = 2\ngap = 1.0e-5\nposition = 2.0e-4\nwidth = 2.0e-4",
    ] {
        let s = spec("\"plain\"", EXPLICIT, &format!("[[defect]]\n{defect}"));
        build(&s);
    }
}

/// Generation and overlap-check times of the benchmark weaves (BENCHMARKS.md): the 4 × 4 plain
/// cell with 19 fibers per yarn and the 16 × 10 cell (10× its segments).
/// `cargo test --release --test weave_geometry bench_weave -- --ignored --nocapture`
#[test]
#[ignore]
fn bench_weave_generation() {
    for (warps, wefts) in [(4, 4), (16, 10)] {
        let mut s = spec("\"plain\"", EXPLICIT, "");
        s.warp_yarns = warps;
        s.weft_yarns = wefts;
        let mut best = [f64::INFINITY; 2];
        let mut segments = 0;
        for _ in 0..5 {
            let t = std::time::Instant::now();
            let (set, _) = generate_weave(&s).unwrap();
            let generate = t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            assert!(worst_overlap(&set).is_none());
            let check = t.elapsed().as_secs_f64();
            best = [best[0].min(generate), best[1].min(check)];
            segments = set.point_count() - set.fibers.len();
        }
        eprintln!(
            "{warps} x {wefts} plain, 19 fibers/yarn: {segments} segments; generate_weave {:.4} s, \
             worst_overlap {:.4} s (best of 5)",
            best[0], best[1]
        );
    }
}

/// The summary keys of every weave.
const SUMMARY_KEYS: [&str; 8] = [
    "crimp_warp",
    "crimp_weft",
    "fiber_volume_fraction",
    "areal_density_kg_m2",
    "thickness_m",
    "yarns",
    "fibers",
    "segments",
];

/// Runs `fibermech generate STUDY --out JSON --vtk VTP`, checks that the summary it prints holds
/// `keys` as numbers, and returns it.
fn generate(
    study: &str,
    json: &std::path::Path,
    vtp: &std::path::Path,
    keys: &[&str],
) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(["generate", study, "--out"])
        .arg(json)
        .arg("--vtk")
        .arg(vtp)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in keys {
        assert!(summary[key].is_number(), "{key} missing: {summary}");
    }
    summary
}

#[test]
fn generate_prints_the_summary_and_writes_yarn_ids() {
    let dir = std::env::temp_dir().join(format!("fibermech_weave_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, vtp) = (dir.join("weave.json"), dir.join("weave.vtp"));
    let summary = generate(
        "studies/weave_plain_4x4_im7.toml",
        &json,
        &vtp,
        &SUMMARY_KEYS,
    );
    assert_eq!(summary["yarns"], 8);
    assert_eq!(summary["fibers"], 8 * 19);
    let exact = cosine_crimp(H / 2.0, S, 4096);
    let crimp = summary["crimp_warp"].as_f64().unwrap();
    assert!(crimp <= exact && exact - crimp < chord_bound(H / 2.0, S, S / 24.0));
    let text = std::fs::read_to_string(&vtp).unwrap();
    for array in ["Name=\"fiber_id\"", "Name=\"yarn_id\"", "Name=\"radius_m\""] {
        assert!(text.contains(array), "{array} missing in the VTK file");
    }
    // The JSON reads back as the same fibers.
    let set = fibermech::bridge::geometry::spec::load_fiber_set(&json).unwrap();
    assert_eq!(set.fibers.len(), 152);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn yarn_generator_options_and_lenticular_lumps_build() {
    // Randomly packed, blended, stretch-broken explicit fibers along the crimped path.
    let s = spec(
        "\"plain\"",
        "fibers_per_yarn = 12\nradius = 2.6e-6",
        "packing = \"random\"\nbreaks_per_fiber = 1.0\nbreak_count = \"fixed\"\nseed = 3\n\
         [blend]\nradius = 2.0e-6\nmaterial = \"Kynol\"\nnumber_fraction = 0.25",
    );
    let (set, layout) = build(&s);
    // 8 yarns × 12 fibers, each broken once: 192 pieces, 3 blend fibers per yarn.
    assert_eq!(set.fibers.len(), 192);
    assert_eq!(
        set.fibers.iter().filter(|f| f.material == "Kynol").count(),
        8 * 3 * 2
    );
    assert_eq!(layout.summary(&set, |_| 1.0).yarns, 8);
    // Twisted fibers circle the yarn axis and leave the flat section: refused, naming twist.
    let mut twisted = s.clone();
    twisted.twist = 200.0;
    let e = generate_weave(&twisted).unwrap_err();
    assert_eq!(e.field, "twist");
    assert!(e.message.contains("out of the"), "{}", e.message);
    // Two lumps across a lenticular section (arcs of radius R = (w² + h²)/(4h)): at u = ±w/4
    // the clearance R − √(u² + (R − h/2)²) is below w/4.
    let mut s = spec("\"plain\"", "lumped_fibers = 2", "section = \"lenticular\"");
    s.section = fibermech::bridge::geometry::weave::SectionShape::Lenticular;
    let (set, _) = build(&s);
    let r = (W * W + H * H) / (4.0 * H);
    let clearance = r - (W / 4.0).hypot(r - H / 2.0);
    assert!(clearance < W / 4.0);
    assert_eq!(set.fibers.len(), 16);
    assert!(set
        .fibers
        .iter()
        .all(|f| (f.radius - clearance).abs() < 1e-18));
}

// ---- 3-D weaves (`[geometry] kind = "weave3d"`) ----

use fibermech::bridge::geometry::weave3d::{generate_weave3d, Weave3dSpec};

/// Spacing between weft columns of the 3-D test weaves (m): the binders' transit is S3 − W.
const S3: f64 = 1.6e-4;

/// A 3-D weave of `architecture` with `layers` weft layers, 2 stuffer columns and `wefts` weft
/// columns, `yarn` keys (TOML lines).
fn spec3d(architecture: &str, layers: usize, wefts: usize, yarn: &str) -> Weave3dSpec {
    let text = format!(
        "architecture = \"{architecture}\"\nlayers = {layers}\nwarp_yarns = 2\nweft_yarns = \
         {wefts}\nwarp_spacing = {S:e}\nweft_spacing = {S3:e}\nyarn_width = {W:e}\nyarn_height \
         = {H:e}\nmaterial = \"IM7\"\n{yarn}"
    );
    toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn build3d(s: &Weave3dSpec) -> (FiberSet, WeaveLayout) {
    checked(generate_weave3d(s))
}

/// The binder's exact crimp, by hand: per weft column a flat run of the yarn width w over the
/// column, and a cosine transit of projected length g = S3 − w through a level change Δ (a
/// half-wave of amplitude Δ/2): (w + g (1 + c(Δ/2, g))) / S3 − 1.
fn binder_crimp(step: f64) -> f64 {
    let g = S3 - W;
    (W + g * (1.0 + cosine_crimp(step / 2.0, g, 4096))) / S3 - 1.0
}

/// The level change of a binder between neighbouring columns (m): orthogonal 2 n h (over the
/// top, under the bottom), layer-to-layer 4 h (over weft b, under weft b + 1), angle interlock
/// 2 h (one layer a column).
fn binder_step(architecture: &str, layers: usize) -> f64 {
    match architecture {
        "orthogonal" => 2.0 * layers as f64 * H,
        "layer_to_layer" => 4.0 * H,
        _ => 2.0 * H,
    }
}

/// Builds every architecture with 2 and 3 layers (`wefts` weft columns, 2 n for the angle
/// interlock's period) and `yarn` keys, and hands each to `f(architecture, layers, fibers,
/// layout)`.
fn each_architecture(
    wefts: usize,
    yarn: &str,
    mut f: impl FnMut(&str, usize, FiberSet, WeaveLayout),
) {
    for architecture in ["orthogonal", "layer_to_layer", "angle_interlock"] {
        for layers in [2, 3] {
            let wefts = if architecture == "angle_interlock" {
                2 * layers
            } else {
                wefts
            };
            let (set, layout) = build3d(&spec3d(architecture, layers, wefts, yarn));
            f(architecture, layers, set, layout);
        }
    }
}

#[test]
fn weave3d_thickness_is_the_stack_formula_and_binder_crimp_the_paths_arc_length() {
    each_architecture(4, LUMPED_ONE, |architecture, layers, set, layout| {
        let summary = layout.summary(&set, |_| 1780.0);
        // 2n − 1 touching layers of height h, a binder of height h above and below.
        let stack = (2 * layers + 1) as f64 * H;
        assert!(
            (summary.thickness_m - stack).abs() < 1e-12 * H,
            "{architecture} {layers}: {} vs {stack}",
            summary.thickness_m
        );
        assert_eq!(summary.layers, Some(layers));
        // Stuffers and wefts are straight (to the polyline's rounding).
        assert!(summary.crimp_warp.abs() < 1e-14 && summary.crimp_weft.abs() < 1e-14);
        let exact = binder_crimp(binder_step(architecture, layers));
        let binder = layout.paths.iter().position(|p| p.binder).unwrap();
        let c = &layout.centrelines[binder];
        let dt = c[1][0] - c[0][0];
        let g = S3 - W;
        let a = binder_step(architecture, layers) / 2.0;
        let bound = chord_bound(a, g, dt) * g / S3;
        let crimp = summary.crimp_binder.unwrap();
        assert!(
            crimp <= exact + 1e-14 && exact - crimp <= bound,
            "{architecture} {layers}: {crimp} vs {exact} (bound {bound:e})"
        );
        assert!(exact > 0.05, "the binders must be crimped: {exact}");
    });
}

#[test]
fn weave3d_volume_fraction_matches_a_hand_count() {
    // Orthogonal, 2 layers, 2 stuffer columns, 4 weft columns, one lumped fiber of radius h/2
    // per yarn on its centreline: 2 stuffers and 2 binders of projected length 4 S3, 8 wefts of
    // length 4 S (2 stuffer + 2 binder columns), in a 4 S3 × 4 S cell 5 h thick.
    let (set, layout) = build3d(&spec3d("orthogonal", 2, 4, LUMPED_ONE));
    assert_eq!(set.fibers.len(), 12);
    assert!(set.fibers.iter().all(|f| f.radius == H / 2.0));
    let summary = layout.summary(&set, |_| 1780.0);
    let (lx, ly) = (4.0 * S3, 4.0 * S);
    let c = binder_crimp(4.0 * H);
    let length = 2.0 * lx + 2.0 * lx * (1.0 + c) + 8.0 * ly;
    let hand = PI * (H / 2.0).powi(2) * length / (lx * ly * 5.0 * H);
    let binder = layout.paths.iter().position(|p| p.binder).unwrap();
    let dt = layout.centrelines[binder][1][0] - layout.centrelines[binder][0][0];
    let bound = chord_bound(2.0 * H, S3 - W, dt);
    assert_hand_count(&summary, hand, bound);
    assert_eq!((summary.yarns, summary.fibers), (12, 12));
}

#[test]
fn weave3d_explicit_fibers_do_not_overlap_in_any_architecture() {
    // build3d checks the overlaps.
    each_architecture(2, EXPLICIT, |architecture, layers, set, layout| {
        let wefts = if architecture == "angle_interlock" {
            2 * layers
        } else {
            2
        };
        let binders = layout.paths.iter().filter(|p| p.binder).count();
        let expected = match architecture {
            "layer_to_layer" => 2 * (layers - 1),
            _ => 2,
        };
        assert_eq!(binders, expected, "{architecture} {layers}");
        let yarns = 2 * (layers - 1) + binders + wefts * layers;
        assert_eq!(set.fibers.len(), 19 * yarns, "{architecture} {layers}");
    });
}

#[test]
fn weave3d_study_generates() {
    let dir = std::env::temp_dir().join(format!("fibermech_weave3d_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, vtp) = (dir.join("w3d.json"), dir.join("w3d.vtp"));
    let keys: Vec<&str> = SUMMARY_KEYS
        .into_iter()
        .chain(["crimp_binder", "layers"])
        .collect();
    let summary = generate("studies/weave3d_orthogonal_im7.toml", &json, &vtp, &keys);
    // 2 stuffers, 2 binders, 8 wefts of 19 fibers.
    assert_eq!(summary["yarns"], 12);
    assert_eq!(summary["fibers"], 12 * 19);
    assert_eq!(summary["layers"], 2);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- defects of 3-D weaves ----
//
// The 2-layer orthogonal cell of `spec3d` (2 stuffer columns, 4 weft columns): yarn ids 0, 1 the
// stuffers of columns 0, 1; 2, 3 the binders; 4 + 2 i + l the weft of column i, layer l.

/// The 2-layer orthogonal cell with `yarn` keys and `defects` (TOML tables).
fn ortho_with(yarn: &str, defects: &str) -> (FiberSet, WeaveLayout) {
    build3d(&spec3d("orthogonal", 2, 4, &format!("{yarn}\n{defects}")))
}

#[test]
fn weave3d_missing_pick_removes_one_weft_of_one_layer() {
    let (base, base_layout) = ortho_with(EXPLICIT, "");
    let (set, layout) = ortho_with(
        EXPLICIT,
        "[[defect]]\nkind = \"missing_pick\"\nweft = 1\nlayer = 1",
    );
    // Weft column 1, layer 1 (the bottom one, z = T − h/2 − 2h = −h, T = 3h/2): yarn 4 + 2 + 1.
    let id = 7;
    assert_eq!(layout.paths[id].position, 1.5 * S3);
    assert!((layout.paths[id].levels[0] + H).abs() < 1e-18);
    assert!(of_yarn(&set, &layout, id).is_empty());
    assert_eq!(of_yarn(&base, &base_layout, id).len(), 19);
    for other in (0..12).filter(|i| *i != id) {
        assert_eq!(
            of_yarn(&set, &layout, other),
            of_yarn(&base, &base_layout, other)
        );
    }
    let (before, after) = (
        base_layout.summary(&base, |_| 1780.0),
        layout.summary(&set, |_| 1780.0),
    );
    let removed: usize = of_yarn(&base, &base_layout, id)
        .iter()
        .map(|f| f.points.len() - 1)
        .sum();
    assert_eq!(after.yarns, before.yarns - 1);
    assert_eq!(after.fibers, before.fibers - 19);
    assert_eq!(after.segments, before.segments - removed);
    assert_eq!(layout.removed, (0..12).map(|i| i == id).collect::<Vec<_>>());
}

#[test]
fn weave3d_broken_stuffer_binder_and_weft_leave_the_gap_at_the_position() {
    let (base, base_layout) = ortho_with("lumped_fibers = 3", "");
    let before = base_layout.summary(&base, |_| 1780.0);
    for (keys, id, axis) in [
        ("kind = \"broken_warp\"\nwarp = 1\nlayer = 0", 1, 0),
        ("kind = \"broken_warp\"\nwarp = 0\nbinder = 0", 2, 0),
        ("kind = \"broken_fill\"\nweft = 2\nlayer = 0", 8, 1),
    ] {
        let (set, layout) = ortho_with(
            "lumped_fibers = 3",
            &format!("[[defect]]\n{keys}\nposition = 1.3e-4\ngap = 5.0e-5"),
        );
        let pieces = of_yarn(&set, &layout, id);
        assert_eq!(pieces.len(), 6, "{keys}: 3 lumps in two pieces each");
        // Lumps lie on the section's mid-line (v = 0): their axial coordinate is t.
        for pair in pieces.chunks(2) {
            let end = pair[0].points.last().unwrap()[axis];
            let start = pair[1].points[0][axis];
            assert!((end - (1.3e-4 - 2.5e-5)).abs() < 1e-15, "{keys}: {end}");
            assert!(
                (start - end - 5.0e-5).abs() < 1e-15,
                "{keys}: gap {}",
                start - end
            );
        }
        let after = layout.summary(&set, |_| 1780.0);
        assert_eq!(
            (after.yarns, after.fibers),
            (before.yarns, before.fibers + 3)
        );
        assert!(after.segments < before.segments, "{keys}");
        for other in (0..12).filter(|i| *i != id) {
            assert_eq!(
                of_yarn(&set, &layout, other),
                of_yarn(&base, &base_layout, other)
            );
        }
    }
}

#[test]
fn weave3d_stuffer_waviness_moves_only_the_stuffer_by_the_amplitude() {
    let (_, base_layout) = ortho_with(LUMPED_ONE, "");
    let (_, layout) = ortho_with(
        LUMPED_ONE,
        "[[defect]]\nkind = \"waviness\"\ndirection = \"warp\"\nyarn = 0\namplitude = 1.0e-5\nwavelength = 3.2e-4",
    );
    for id in 0..12 {
        let shift = layout.centrelines[id]
            .iter()
            .zip(&base_layout.centrelines[id])
            .map(|(p, q)| (p[1] - q[1]).abs() + (p[0] - q[0]).abs() + (p[2] - q[2]).abs())
            .fold(0.0f64, f64::max);
        // The peak of sin(2π x/λ) at x = λ/4 = 80 µm is a centreline point.
        let expected = if id == 0 { 1.0e-5 } else { 0.0 };
        assert!((shift - expected).abs() < 1e-18, "yarn {id}: {shift}");
    }
    // Explicit fibers of every stuffer, both ways round: no overlap (build3d checks).
    ortho_with(
        EXPLICIT,
        "[[defect]]\nkind = \"waviness\"\ndirection = \"warp\"\namplitude = 1.5e-5\nwavelength = 3.2e-4",
    );
}

/// A wavy binder (`binder = 0` of binder column 1, yarn 3 of the 2-layer cell) is displaced
/// across its axis by a sin(2π x/λ) e_w at every centreline point, along its whole path (flat runs
/// and transits), and nothing else moves.
#[test]
fn weave3d_binder_waviness_moves_only_the_binder_across_its_axis() {
    let (a, lambda) = (1.0e-5, 3.2e-4);
    let (_, base_layout) = ortho_with(LUMPED_ONE, "");
    let (_, layout) = ortho_with(
        LUMPED_ONE,
        &format!("[[defect]]\nkind = \"waviness\"\ndirection = \"warp\"\nyarn = 1\nbinder = 0\namplitude = {a:e}\nwavelength = {lambda:e}"),
    );
    assert!(layout.paths[3].binder);
    for id in 0..12 {
        let mut largest = 0.0f64;
        for (p, q) in layout.centrelines[id]
            .iter()
            .zip(&base_layout.centrelines[id])
        {
            // Along the across-direction e_w = −y of a warp-direction path (e_w × e_t = e_z).
            let expected = if id == 3 {
                -a * (2.0 * std::f64::consts::PI * q[0] / lambda).sin()
            } else {
                0.0
            };
            assert!(
                (p[1] - q[1] - expected).abs() < 1e-18,
                "yarn {id} at x = {}: {} vs {expected}",
                q[0],
                p[1] - q[1]
            );
            assert_eq!((p[0], p[2]), (q[0], q[2]), "yarn {id}");
            largest = largest.max((p[1] - q[1]).abs());
        }
        if id == 3 {
            assert!(
                largest > 0.99 * a && largest <= a * (1.0 + 1e-12),
                "{largest}"
            );
        }
    }
}

#[test]
fn weave3d_weft_waviness_moves_the_wefts_and_the_binder_runs_on_them() {
    let (a, lambda) = (1.0e-5, 4.0 * S);
    let (_, base_layout) = ortho_with(LUMPED_ONE, "");
    let (_, layout) = ortho_with(
        LUMPED_ONE,
        &format!("[[defect]]\nkind = \"waviness\"\ndirection = \"weft\"\nyarn = 1\namplitude = {a:e}\nwavelength = {lambda:e}"),
    );
    for id in 0..12 {
        let (c, c0) = (&layout.centrelines[id], &base_layout.centrelines[id]);
        let shift = c
            .iter()
            .zip(c0)
            .map(|(p, q)| (p[0] - q[0]).abs())
            .fold(0.0f64, f64::max);
        // Weft column 1 (yarns 6, 7): the peak of sin(2π y/λ) at y = λ/4 = S is a point.
        let expected = if id == 6 || id == 7 { a } else { 0.0 };
        if id != 2 && id != 3 {
            assert!((shift - expected).abs() < 1e-18, "yarn {id}: {shift}");
        }
    }
    // The binders (y = 1.5 S and 3.5 S) pass under column 1's bottom weft: their flat run there
    // moves by that weft's displacement at their y; the other columns' runs stay.
    for id in [2, 3] {
        let (p, p0) = (&layout.paths[id], &base_layout.paths[id]);
        let d = a * (2.0 * PI * p.position / lambda).sin();
        assert!(d.abs() > 0.5 * a);
        for k in 0..8 {
            let expected = if k == 2 || k == 3 { d } else { 0.0 };
            assert!(
                (p.crossings[k] - p0.crossings[k] - expected).abs() < 1e-18,
                "binder {id}, crossing {k}"
            );
        }
    }
}

#[test]
fn weave3d_separation_opens_the_gap_between_the_plies_surfaces() {
    let gap = 1.0e-5;
    let (base, base_layout) = ortho_with(LUMPED_ONE, "");
    // Under ply 0 (weft layer 0, z = h) above ply 1 (the stuffers, z = 0), centred on weft
    // column 1 (x = 1.5 S3), 4 S3 wide: the bump is 1/2, 1, 1/2, 0 at columns 0..3.
    let (set, layout) = ortho_with(
        LUMPED_ONE,
        &format!(
            "[[defect]]\nkind = \"separation\"\nply = 0\ngap = {gap:e}\naxis = \"x\"\n\
             position = {:e}\nwidth = {:e}",
            1.5 * S3,
            4.0 * S3
        ),
    );
    let one = |id: usize| of_yarn(&set, &layout, id)[0];
    let stuffer = one(0);
    for (column, bump) in [(0, 0.5), (1, 1.0), (2, 0.5), (3, 0.0)] {
        let weft = one(4 + 2 * column);
        let bottom = weft.points[0][2] - weft.radius;
        assert!(weft.points.iter().all(|p| p[2] == weft.points[0][2]));
        let x = (column as f64 + 0.5) * S3;
        let below = stuffer
            .points
            .iter()
            .find(|p| (p[0] - x).abs() < 1e-12 * S3)
            .expect("a stuffer point under the weft column");
        let surface_gap = bottom - (below[2] + stuffer.radius);
        assert!(
            (surface_gap - bump * gap).abs() < 1e-12 * H,
            "column {column}: {surface_gap:e} vs {:e}",
            bump * gap
        );
        // The bottom layer does not move.
        assert_eq!(
            one(5 + 2 * column),
            of_yarn(&base, &base_layout, 5 + 2 * column)[0]
        );
    }
    // The binders follow: over the top at even columns (lifted with the top weft, still on
    // it), under the bottom at odd ones (not moved).
    let binder = one(2);
    for column in 0..4 {
        let x = (column as f64 + 0.5) * S3;
        let p = binder
            .points
            .iter()
            .find(|p| (p[0] - x).abs() < 1e-12 * S3)
            .unwrap();
        let expected = if column % 2 == 0 {
            2.0 * H + 0.5 * gap
        } else {
            -2.0 * H
        };
        assert!(
            (p[2] - expected).abs() < 1e-12 * H,
            "column {column}: {}",
            p[2]
        );
    }
    // The stack is thicker by the binders' rise at columns 0 and 2, gap/2.
    let (before, after) = (
        base_layout.summary(&base, |_| 1780.0),
        layout.summary(&set, |_| 1780.0),
    );
    assert!((after.thickness_m - (5.0 * H + 0.5 * gap)).abs() < 1e-12 * H);
    assert_eq!(
        (after.yarns, after.fibers, after.segments),
        (before.yarns, before.fibers, before.segments)
    );
}

#[test]
fn weave3d_wrinkle_raises_the_whole_stack_by_the_amplitude_at_the_crease() {
    // A crease across x at weft column 2 (x = 2.5 S3, where the binders pass over the top),
    // 2 S3 wide at its foot, h/2 high.
    let (a, width, position) = (1.0e-5, 2.0 * S3, 2.5 * S3);
    let (base, base_layout) = ortho_with(LUMPED_ONE, "");
    let (set, layout) = ortho_with(
        LUMPED_ONE,
        &format!(
            "[[defect]]\nkind = \"wrinkle\"\naxis = \"x\"\nposition = {position:e}\n\
             width = {width:e}\namplitude = {a:e}"
        ),
    );
    // Every yarn (stuffers 0, 1, binders 2, 3, the wefts of both layers 4..11) is laid onto the
    // one surface z = f(x) = a · ½(1 + cos(2π (x − position)/width)), each point carried along
    // its normal: (x, z) ↦ (x − z f'/N, f + z/N), N = √(1 + f'²); nothing moves beyond width/2.
    for id in 0..12 {
        for (p, q) in layout.centrelines[id]
            .iter()
            .zip(&base_layout.centrelines[id])
        {
            let d = q[0] - position;
            if d.abs() > 0.5 * width {
                assert_eq!(p, q, "yarn {id}");
                continue;
            }
            let f = 0.5 * a * (1.0 + (2.0 * PI * d / width).cos());
            let slope = -a * PI / width * (2.0 * PI * d / width).sin();
            let n = (1.0 + slope * slope).sqrt();
            let expected = [q[0] - q[2] * slope / n, q[1], f + q[2] / n];
            for k in 0..3 {
                assert!(
                    (p[k] - expected[k]).abs() < 1e-12 * H,
                    "yarn {id} at x = {:e}: {p:?} vs {expected:?}",
                    q[0]
                );
            }
        }
    }
    // At the crease line every ply rises by the amplitude: the two wefts of column 2 (ids 8, 9,
    // centrelines at x = position).
    for id in [8, 9] {
        for (p, q) in of_yarn(&set, &layout, id)[0]
            .points
            .iter()
            .zip(&of_yarn(&base, &base_layout, id)[0].points)
        {
            assert!((p[2] - q[2] - a).abs() < 1e-12 * a, "weft {id}");
            assert_eq!((p[0], p[1]), (q[0], q[1]));
        }
    }
    // The stack rises by a at the crest and not at all beyond the feet: thickness 5 h + a, less
    // the crest's sampling (the binder's nearest point d ≤ dt/2 from it is lower by
    // a sin²(π d/width) + z (1 − 1/N) ≤ a (π dt/(2 width))² + z (a π/width)² (π dt/width)²/2).
    let (before, after) = (
        base_layout.summary(&base, |_| 1780.0),
        layout.summary(&set, |_| 1780.0),
    );
    let binder = &base_layout.centrelines[2];
    let dt = binder[1][0] - binder[0][0];
    let sampling = a * (PI * dt / (2.0 * width)).powi(2)
        + 2.5 * H * (a * PI / width).powi(2) * (PI * dt / width).powi(2) / 2.0;
    let grown = after.thickness_m - before.thickness_m;
    assert!(
        grown <= a * (1.0 + 1e-12) && a - grown <= sampling,
        "{grown:e} vs {a:e} (sampling {sampling:e})"
    );
    // The stuffers lie on the mid-plane (z = 0 with 2 layers), so they take the crease's own
    // crimp: over its width a cosine half-wave pair of amplitude a/2 (half-period width/2), less
    // the chords' shortfall.
    let stuffer = &base_layout.centrelines[0];
    let dt = stuffer[1][0] - stuffer[0][0];
    let lx = 4.0 * S3;
    let exact = cosine_crimp(0.5 * a, 0.5 * width, 4096) * width / lx;
    let bound = chord_bound(0.5 * a, 0.5 * width, dt) * width / lx;
    assert!(
        after.crimp_warp <= exact + 1e-14 && exact - after.crimp_warp <= bound,
        "{} vs {exact} (bound {bound:e})",
        after.crimp_warp
    );
    assert!(after.crimp_binder.unwrap() > before.crimp_binder.unwrap());
    assert_eq!(after.crimp_weft, before.crimp_weft);
    assert_eq!(
        (after.yarns, after.fibers, after.segments),
        (before.yarns, before.fibers, before.segments)
    );
}

#[test]
fn weave3d_pulled_in_filling_ends_the_weft_short_of_the_selvedge() {
    let (base, base_layout) = ortho_with("lumped_fibers = 3", "");
    let pull = 1.5e-4;
    let (set, layout) = ortho_with(
        "lumped_fibers = 3",
        &format!(
            "[[defect]]\nkind = \"pulled_in_filling\"\nweft = 1\nlayer = 0\npull_length = {pull:e}"
        ),
    );
    // Weft column 1, top layer: yarn 4 + 2 + 0, from y = 0 to L_y − pull, straight in place.
    let id = 6;
    let (pulled, whole) = (of_yarn(&set, &layout, id), of_yarn(&base, &base_layout, id));
    assert_eq!(pulled.len(), 3);
    for (f, g) in pulled.iter().zip(&whole) {
        assert_eq!(f.points[0], g.points[0]);
        let end = f.points.last().unwrap();
        assert!((end[1] - (4.0 * S - pull)).abs() < 1e-15, "{end:?}");
        assert!(f
            .points
            .iter()
            .all(|p| p[0] == g.points[0][0] && p[2] == g.points[0][2]));
        assert!((f.length() - (4.0 * S - pull)).abs() < 1e-15);
    }
    // The stuffers and binders keep their paths, as every other weft.
    for other in (0..12).filter(|i| *i != id) {
        assert_eq!(
            of_yarn(&set, &layout, other),
            of_yarn(&base, &base_layout, other)
        );
    }
    let (before, after) = (
        base_layout.summary(&base, |_| 1780.0),
        layout.summary(&set, |_| 1780.0),
    );
    assert_eq!((after.yarns, after.fibers), (before.yarns, before.fibers));
    assert!(after.segments < before.segments);
    assert_eq!(after.thickness_m, before.thickness_m);
    // The volume lost is the pulled length of the three lumps.
    let lost: f64 = pulled
        .iter()
        .zip(&whole)
        .map(|(f, g)| PI * f.radius * f.radius * (g.length() - f.length()))
        .sum();
    let hand: f64 = whole.iter().map(|g| PI * g.radius * g.radius * pull).sum();
    assert!((lost - hand).abs() < 1e-12 * hand);
    let cell = 4.0 * S3 * 4.0 * S * before.thickness_m;
    assert!(
        (before.fiber_volume_fraction - after.fiber_volume_fraction - hand / cell).abs()
            < 1e-12 * hand / cell
    );
}

#[test]
fn weave3d_every_defect_builds_with_explicit_fibers_without_overlap() {
    // 3 layers: binders of every architecture; build3d checks the overlaps.
    for architecture in ["orthogonal", "layer_to_layer", "angle_interlock"] {
        let wefts = if architecture == "angle_interlock" {
            6
        } else {
            4
        };
        let ly = 4.0 * S;
        for defect in [
            "kind = \"missing_pick\"\nweft = 1\nlayer = 1".to_string(),
            "kind = \"broken_warp\"\nwarp = 0\nlayer = 1\nposition = 2.0e-4\ngap = 3.0e-5".into(),
            "kind = \"broken_warp\"\nwarp = 1\nbinder = 0\nposition = 2.0e-4\ngap = 3.0e-5".into(),
            "kind = \"broken_fill\"\nweft = 0\nlayer = 2\nposition = 1.0e-4\ngap = 3.0e-5".into(),
            "kind = \"waviness\"\ndirection = \"warp\"\nlayer = 1\namplitude = 1.0e-5\nwavelength = 3.2e-4".into(),
            "kind = \"waviness\"\ndirection = \"warp\"\nbinder = 0\namplitude = 1.5e-5\nwavelength = 3.2e-4".into(),
            "kind = \"waviness\"\ndirection = \"weft\"\namplitude = 1.0e-5\nwavelength = 4.0e-4".into(),
            "kind = \"waviness\"\ndirection = \"weft\"\nyarn = 1\nlayer = 0\namplitude = 1.0e-5\nwavelength = 4.0e-4".into(),
            format!("kind = \"separation\"\nply = 1\ngap = 1.0e-5\naxis = \"x\"\nposition = 2.4e-4\nwidth = 4.8e-4"),
            format!("kind = \"separation\"\nply = 2\ngap = 1.5e-5\naxis = \"y\"\nposition = {:e}\nwidth = {:e}", 0.5 * ly, ly),
            "kind = \"wrinkle\"\naxis = \"x\"\nposition = 2.4e-4\nwidth = 4.8e-4\namplitude = 1.0e-5".into(),
            format!("kind = \"wrinkle\"\naxis = \"y\"\nposition = {:e}\nwidth = {:e}\namplitude = -1.0e-5", 0.5 * ly, ly),
            "kind = \"pulled_in_filling\"\nweft = 1\nlayer = 2\npull_length = 1.5e-4".into(),
        ] {
            let s = spec3d(architecture, 3, wefts, &format!("{EXPLICIT}\n[[defect]]\n{defect}"));
            let (set, _) = build3d(&s);
            assert!(!set.fibers.is_empty(), "{architecture}: {defect}");
        }
    }
}
