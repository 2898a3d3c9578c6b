//! `[test] kind = "ablation"` on both representations against the cases whose mass-loss curve
//! is known exactly: fibers normal to the surface (the front eats them from the end, nothing
//! ejected: augmentation 0), fibers parallel to it (each leaves whole as the front passes its
//! axis: a staircase), a tilted loose fiber (leaves whole when the front first reaches it), a
//! fiber held only by a contact (ejected when the front passes the contact), and a 3-D weave
//! (augmentation > 0).

use fibermech::bridge::geometry::{write_fibers_json, Fiber, FiberSet};
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use std::f64::consts::PI;
use std::path::PathBuf;

const RHO: f64 = 1780.0;
const R: f64 = 5.0e-6;

fn material() -> String {
    format!(
        "[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\n\
         density = {RHO}\n"
    )
}

/// A straight fiber from `a` to `b` in `segments` segments.
fn fiber(a: [f64; 3], b: [f64; 3], segments: usize) -> Fiber {
    let points = (0..=segments)
        .map(|k| {
            let t = k as f64 / segments as f64;
            [0, 1, 2].map(|c| a[c] + t * (b[c] - a[c]))
        })
        .collect();
    Fiber {
        points,
        radius: R,
        material: "IM7".into(),
        twist: 0.0,
    }
}

/// A scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("fibermech-ablation-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs an ablation of `fibers` on `representation` with the `[test]` lines `test` and the
/// extra tables `extra`.
fn ablate(
    name: &str,
    fibers: Vec<Fiber>,
    representation: &str,
    test: &str,
    extra: &str,
) -> StudyOutput {
    let dir = scratch(name);
    let file = dir.join("fibers.json");
    write_fibers_json(&FiberSet { fibers }, &file).unwrap();
    let text = format!(
        "name = \"{name}\"\nrepresentation = \"{representation}\"\n{}\n[geometry]\nkind = \
         \"file\"\npath = \"fibers.json\"\n\n[test]\nkind = \"ablation\"\n{test}\n\n{extra}",
        material()
    );
    let case = parse_case(&text, &dir.join("case.toml")).unwrap_or_else(|e| panic!("{e}"));
    run_case(&case, &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}"))
}

fn column(out: &StudyOutput, name: &str) -> Vec<f64> {
    out.history.column(name).unwrap()
}

fn fiber_mass(length: f64) -> f64 {
    RHO * PI * R * R * length
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * scale
}

/// Four fibers along z, 1 mm long; the top face recedes 0.6 mm over 12 steps.
fn normal_fibers() -> Vec<Fiber> {
    (0..4)
        .map(|k| {
            let x = k as f64 * 4.0 * R;
            fiber([x, 0.0, 0.0], [x, 0.0, 1.0e-3], 20)
        })
        .collect()
}

const NORMAL_TEST: &str = "speed = 1.0e-3\nduration = 0.6\nsteps = 12\nanchor_depth = 1.0e-4";

#[test]
fn fibers_normal_to_the_surface_recede_without_ejection() {
    for representation in ["line", "particle"] {
        let out = ablate(
            &format!("normal-{representation}"),
            normal_fibers(),
            representation,
            NORMAL_TEST,
            "",
        );
        let total = 4.0 * fiber_mass(1.0e-3);
        assert!(close(out.get("total_mass_kg").unwrap(), total, total));
        assert_eq!(out.get("augmentation"), Some(0.0), "{representation}");
        assert_eq!(out.get("ejected_mass_kg"), Some(0.0));
        assert_eq!(out.summary["pieces_ejected"], 0);
        assert_eq!(
            column(&out, "mass_loss_kg"),
            column(&out, "recession_mass_kg")
        );
        let (front, loss) = (
            column(&out, "front_position_m"),
            column(&out, "mass_loss_kg"),
        );
        for (p, m) in front.iter().zip(&loss) {
            // Lines: the front cuts the segments, ρ A p per fiber. Spheres: a sphere goes when
            // the front passes its centre (spacing l₀ = 50 µm; the end spheres carry half).
            // Spheres of radius R start the front R above the top centre.
            let expected = if representation == "line" {
                4.0 * fiber_mass(*p)
            } else if *p < R {
                0.0
            } else {
                let l0 = 5.0e-5;
                let passed = ((p - R) / l0 + 1e-9).floor() + 1.0;
                4.0 * fiber_mass(l0) * (passed - 0.5)
            };
            assert!(
                close(*m, expected, total),
                "{representation}: p = {p}: {m} vs {expected}"
            );
        }
    }
}

/// Five fibers along x at depths 30 µm apart below the top (z = 0).
fn parallel_fibers() -> Vec<Fiber> {
    (0..5)
        .map(|k| {
            let z = -(k as f64) * 3.0e-5;
            fiber([0.0, 0.0, z], [1.0e-3, 0.0, z], 10)
        })
        .collect()
}

#[test]
fn fibers_parallel_to_the_surface_leave_as_a_staircase() {
    for representation in ["line", "particle"] {
        let out = ablate(
            &format!("parallel-{representation}"),
            parallel_fibers(),
            representation,
            "speed = 1.0e-4\nduration = 1.0\nsteps = 25\nanchor_depth = 1.0e-6",
            "",
        );
        let m = fiber_mass(1.0e-3);
        let (front, loss) = (
            column(&out, "front_position_m"),
            column(&out, "mass_loss_kg"),
        );
        for (p, l) in front.iter().zip(&loss) {
            // The front starts at the top fiber's surface, R above its axis; fiber k's axis is
            // passed at p = R + 30 µm k.
            let passed = (0..5)
                .filter(|&k| p + 1e-15 >= R + k as f64 * 3.0e-5)
                .count();
            assert!(
                close(*l, passed as f64 * m, 5.0 * m),
                "{representation}: p = {p}"
            );
        }
        assert_eq!(out.get("augmentation"), Some(0.0));
        assert!(close(*loss.last().unwrap(), 4.0 * m, m));
    }
}

#[test]
fn a_loose_tilted_fiber_leaves_whole_when_the_front_first_reaches_it() {
    // An anchored fiber along x at the bottom and a loose fiber above it, tilted 20 µm over its
    // 1 mm length: the front reaches its high end first and the whole fiber goes.
    let fibers = vec![
        fiber([0.0, 0.0, -1.0e-4], [1.0e-3, 0.0, -1.0e-4], 10),
        fiber([0.0, 0.0, 0.0], [1.0e-3, 0.0, -2.0e-5], 10),
    ];
    for representation in ["line", "particle"] {
        let out = ablate(
            &format!("tilted-{representation}"),
            fibers.clone(),
            representation,
            "speed = 1.0e-5\nduration = 0.8\nsteps = 4\nanchor_depth = 1.0e-6",
            "",
        );
        let m = fiber_mass((1.0e-6 + 4.0e-10_f64).sqrt());
        let loss = column(&out, "mass_loss_kg");
        let recession = column(&out, "recession_mass_kg");
        // The front starts ≈ R above the high end and moves 2 µm a step: at step 3 it has
        // passed the first node (or sphere centre) by ≈ 1 µm, and the whole fiber goes.
        assert_eq!(loss[..3], [0.0; 3], "{representation}");
        assert!(close(loss[3], m, m), "{representation}: {} vs {m}", loss[3]);
        assert!(close(loss[4], m, m), "{representation}");
        assert!(recession[3] < 0.2 * m, "{representation}");
        assert!(out.get("augmentation").unwrap() > 0.0);
        assert_eq!(out.summary["pieces_ejected"], 1);
        assert!(out.get("augmentation_area_kg_s").unwrap() > 0.0);
    }
}

#[test]
fn a_fiber_held_by_a_contact_goes_when_the_front_passes_the_contact() {
    // Fiber A along z (anchored at its bottom), fiber B tilted across it, touching A's surface
    // at depth 50 µm (surface gap 10 nm < the regularisation gap): with contacts connecting, B
    // recedes from its high end until the front passes the contact, then its rest leaves.
    let gap = 1.0e-8;
    let a = fiber([0.0, 0.0, -1.0e-3], [0.0, 0.0, 0.0], 40);
    let slope = 1.0e-4 / 4.0e-4;
    let b = {
        let y = 2.0 * R + gap;
        fiber(
            [-2.0e-4, y, -5.0e-5 + 2.0e-4 * slope],
            [2.0e-4, y, -5.0e-5 - 2.0e-4 * slope],
            16,
        )
    };
    let contact = "[contact]\npenalty_stiffness = 1.0e9\nregularisation_gap = 1.0e-7\n";
    let test = "speed = 1.0e-4\nduration = 1.2\nsteps = 24\nanchor_depth = 1.0e-4";
    let held = ablate(
        "held",
        vec![a.clone(), b.clone()],
        "line",
        test,
        &format!("[ablation]\ncontacts_connect = true\n\n{contact}"),
    );
    assert!(held.summary["contact_links"].as_u64().unwrap() >= 1);
    let loose = ablate("loose", vec![a, b], "line", test, "");
    assert_eq!(loose.summary["contact_links"], 0);
    let (held_loss, loose_loss) = (
        column(&held, "mass_loss_kg"),
        column(&loose, "mass_loss_kg"),
    );
    let mb = fiber_mass(((4.0e-4f64).powi(2) + (1.0e-4f64).powi(2)).sqrt());
    let front = column(&held, "front_position_m");
    // Loose: B leaves whole at the first step (its high end is the body's top).
    assert!(loose_loss[1] >= mb);
    // Held: no ejection while the front is above the contact (B's top is 50 µm above it).
    let ejected = column(&held, "ejected_mass_kg");
    for (k, p) in front.iter().enumerate() {
        if *p > 0.0 && *p < 4.0e-5 {
            assert_eq!(ejected[k], 0.0, "p = {p}");
            assert!(held_loss[k] < loose_loss[k]);
        }
    }
    assert!(
        *ejected.last().unwrap() > 0.3 * mb,
        "the rest of B left: {ejected:?}"
    );
    assert_eq!(held.summary["pieces_ejected"], 1);
}

#[test]
fn a_layer_to_layer_weave_loses_more_than_its_recession() {
    for representation in ["line", "particle"] {
        let dir = scratch(&format!("weave-{representation}"));
        let text = format!(
            "name = \"weave\"\nrepresentation = \"{representation}\"\n{}\n[geometry]\nkind = \
             \"weave3d\"\narchitecture = \"layer_to_layer\"\nlayers = 3\nwarp_yarns = 2\n\
             weft_yarns = 4\nwarp_spacing = 1.0e-4\nweft_spacing = 1.6e-4\nyarn_width = \
             6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\nlumped_fibers = 1\n\n[test]\n\
             kind = \"ablation\"\nspeed = 1.0e-4\nduration = 0.5\nsteps = 20\nanchor_depth = \
             2.0e-5\n",
            material()
        );
        let case = parse_case(&text, &dir.join("case.toml")).unwrap_or_else(|e| panic!("{e}"));
        let out = run_case(&case, &mut Recorder::silent()).unwrap();
        let loss = column(&out, "mass_loss_kg");
        let recession = column(&out, "recession_mass_kg");
        assert!(
            loss.windows(2).all(|w| w[1] >= w[0]),
            "mass loss never falls"
        );
        assert!(loss.iter().zip(&recession).all(|(l, r)| l >= &(r - 1e-18)));
        assert!(out.get("augmentation").unwrap() > 0.0, "{representation}");
        assert!(out.summary["yarns"]["weft"].is_object());
    }
}

#[test]
fn bad_ablation_keys_are_refused_by_name() {
    let dir = scratch("bad");
    write_fibers_json(
        &FiberSet {
            fibers: normal_fibers(),
        },
        &dir.join("fibers.json"),
    )
    .unwrap();
    let case = |test: &str, extra: &str| {
        let text = format!(
            "name = \"bad\"\nrepresentation = \"line\"\n{}\n[geometry]\nkind = \"file\"\npath = \
             \"fibers.json\"\n\n[test]\nkind = \"ablation\"\n{test}\n\n{extra}",
            material()
        );
        parse_case(&text, &dir.join("case.toml"))
            .err()
            .map(|e| e.field)
    };
    let field = |test: &str| case(test, "");
    assert_eq!(
        field("speed = 1.0\nduration = 1.0\nrecession = [[0, 0], [1, 1e-4]]\nsteps = 2\nanchor_depth = 0"),
        Some("test.speed".into())
    );
    assert_eq!(
        field("speed = -1.0\nduration = 1.0\nsteps = 2\nanchor_depth = 0"),
        Some("test.speed".into())
    );
    assert_eq!(
        field("speed = 1.0\nduration = 1.0\nsteps = 2\nanchor_depth = -1"),
        Some("test.anchor_depth".into())
    );
    assert_eq!(
        field("recession = [[0, 0], [1, 1e-4], [0.5, 2e-4]]\nsteps = 2\nanchor_depth = 0"),
        Some("test.recession".into())
    );
    assert_eq!(
        field("normal = [0, 0, 0]\nspeed = 1.0\nduration = 1.0\nsteps = 2\nanchor_depth = 0"),
        Some("test.normal".into())
    );
    assert_eq!(
        case(
            "speed = 1.0\nduration = 1.0\nsteps = 2\nanchor_depth = 0",
            "[ablation]\ncontacts_connect = true"
        ),
        Some("contact".into())
    );
    assert_eq!(
        case(
            "speed = 1.0\nduration = 1.0\nsteps = 2\nanchor_depth = 0",
            "[ablation]\nmin_contact_force = nan"
        ),
        Some("ablation.min_contact_force".into())
    );
    assert_eq!(
        case(
            "speed = 1.0\nduration = 1.0\nsteps = 2\nanchor_depth = 0",
            "[ablation]\ncontact_connect = true"
        ),
        Some("ablation.contact_connect".into())
    );
}

#[test]
fn a_prescribed_recession_history_moves_the_front() {
    let out = ablate(
        "history",
        normal_fibers(),
        "line",
        "recession = [[0.0, 0.0], [0.5, 1.0e-4], [1.0, 5.0e-4]]\nsteps = 4\nanchor_depth = 1.0e-4",
        "",
    );
    let front = column(&out, "front_position_m");
    let expected = [0.0, 0.5e-4, 1.0e-4, 3.0e-4, 5.0e-4];
    for (p, e) in front.iter().zip(expected) {
        assert!((p - e).abs() < 1e-15, "{front:?}");
    }
}
