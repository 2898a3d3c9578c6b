//! Infusion (`[infusion]`, issue 14 item 6): resin spheres packed in the pore space of a fiber
//! geometry with the fibers as fixed obstacles, bonded to each other and to the fibers, and the
//! conductivity of the combined network. The geometry is the validation case's straight carbon
//! fiber in a resin slab (`validation/infused_straight_fiber_phenolic.toml`).

use fibermech::bridge::geometry::infusion::{InfusedResin, InfusionSummary};
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case, LoadedCase};
use fibermech::math::vector::{norm, sub};
use std::path::Path;

fn case_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join("infused_straight_fiber_phenolic.toml");
    std::fs::read_to_string(path).unwrap()
}

fn parse(text: &str) -> LoadedCase {
    parse_case(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn run(case: &LoadedCase) -> StudyOutput {
    run_case(case, &mut Recorder::silent()).unwrap()
}

fn resin(case: &LoadedCase) -> &(InfusedResin, InfusionSummary) {
    case.infusion().expect("an infused case")
}

#[test]
fn the_resin_fills_the_pores_without_entering_the_fiber_and_its_bonds_are_the_pairs_in_reach() {
    let case = parse(&case_text());
    let (infused, summary) = resin(&case);
    let fiber = &case.fibers().fibers[0];
    let r = fiber.radius;
    let radius = infused.radius;
    // Jammed at the target pressure, below the bulk random close packing 0.64 (the fiber and
    // the faces are walls), and the grown diameter near the nominal 3 µm.
    assert!((0.5e5..=1e5).contains(&summary.pressure_pa), "{summary:?}");
    assert!(
        (0.55..0.64).contains(&summary.packing_fraction),
        "{summary:?}"
    );
    assert!(
        (2.0 * radius / 3e-6 - 1.0).abs() < 0.05,
        "grown diameter {}",
        2.0 * radius
    );
    // No resin sphere enters the fiber's cylinder deeper than the Hertz overlap of the packing
    // plus the dimple of the obstacle chain (spacing s = L / round(L / (r/2))).
    let n = (60e-6 / (0.5 * r)).round();
    let s = 60e-6 / n;
    let dimple = r - (r * r - 0.25 * s * s).sqrt();
    assert!(
        summary.max_obstacle_overlap_m < 0.01 * radius,
        "{summary:?}"
    );
    let domain = infused.domain();
    let lz = infused.periodic_box.length[2];
    // Distance from x to the fiber's axis (x = y = 0, 0 ≤ z ≤ 60 µm) over its periodic
    // images: minimum image across, the images ±L_z along.
    let to_axis = |x: [f64; 3]| {
        let d = domain.minimum_image([x[0], x[1], 0.0]);
        [-lz, 0.0, lz]
            .iter()
            .map(|shift| {
                let z = x[2] + shift;
                let dz = (z - z.clamp(0.0, 60e-6)).abs();
                (d[0] * d[0] + d[1] * d[1] + dz * dz).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let deepest = infused
        .positions
        .iter()
        .map(|&x| r + radius - to_axis(x))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        deepest <= summary.max_obstacle_overlap_m + dimple + 1e-15,
        "penetration {deepest:e} m > overlap {:e} + dimple {dimple:e}",
        summary.max_obstacle_overlap_m
    );
    assert!((deepest - summary.max_fiber_penetration_m).abs() < 1e-12 * r);
    // Resin bonds: every pair within R_b' = R_b D_J / D (minimum image), by brute force.
    let reach = 4.5e-6 * 2.0 * radius / 3e-6;
    assert!((infused.bonding_radius - reach).abs() < 1e-15);
    let mut pairs = Vec::new();
    let x = &infused.positions;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            if norm(domain.minimum_image(sub(x[i], x[j]))) <= reach {
                pairs.push([i, j]);
            }
        }
    }
    let mut bonds = infused.bonds.clone();
    bonds.sort();
    assert_eq!(bonds, pairs);
    // Fiber bonds: the spheres whose gap to the fiber is at most that of a bonded pair.
    for (i, x) in x.iter().enumerate() {
        let bond = infused.fiber_bonds.iter().find(|b| b.resin == i);
        let gap = to_axis(*x) - r - radius;
        assert_eq!(
            bond.is_some(),
            gap <= reach - 2.0 * radius,
            "sphere {i}: gap {gap:e}"
        );
        if let Some(b) = bond {
            assert!((b.gap - gap).abs() < 1e-12 * r);
        }
    }
    assert!(summary.fiber_resin_bonds > 0);
    // The volume fractions add up: fiber + resin ≤ 1 and the resin is the packing's share.
    let pore = 1.0 - summary.fiber_volume_fraction;
    assert!(
        (summary.resin_volume_fraction - summary.packing_fraction * pore).abs() < 1e-12,
        "{summary:?}"
    );
}

#[test]
fn the_same_seed_gives_the_same_resin_on_any_thread_count_and_another_seed_another() {
    let text = case_text();
    let build = |threads: usize, text: &str| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| resin(&parse(text)).0.clone())
    };
    let one = build(1, &text);
    let two = build(2, &text);
    assert_eq!(one, two);
    let other = build(2, &text.replace("seed = 1", "seed = 2"));
    assert_ne!(one.positions, other.positions);
}

#[test]
fn an_insulating_fiber_leaves_the_resin_shell_and_the_fiber_bonds_follow_the_series_rule() {
    // The fiber conducts 1e-6 W/(m K): the heat flows through the resin around it, so the
    // composite conducts as the resin over its share of the section, k_eff = (1 − φ_A) κ_r
    // (φ_A = the fiber's share of the box section), less what the particle resin loses at
    // walls: the looser layer at the fiber (no fiber to conduct through here) and the bonds
    // into the held spheres at the end planes (measured: 0.873 of the mixture; 0.94 of its
    // resin share with the carbon fiber of the validation case).
    let text = case_text().replace("conductivity = 6.83", "conductivity = 1e-6");
    let case = parse(&text);
    let out = run(&case);
    let k = out.get("conductivity_w_per_mk").unwrap();
    let section = out.get("box_section_m2").unwrap();
    let fiber = out.get("fiber_section_m2").unwrap();
    let mixture = (fiber * 1e-6 + (section - fiber) * 0.25) / section;
    let ratio = out.get("conductivity_ratio_to_mixture_average").unwrap();
    assert!((k / mixture - ratio).abs() < 1e-9, "{k} {mixture} {ratio}");
    assert!(
        (0.8..1.0).contains(&ratio),
        "resin shell: k = {k}, mixture {mixture}"
    );
    // g_fr = 1 / (1/(2g) + 1/(4 k_f R)) with the calibrated g and the resin radius R.
    let g = out.get("calibration.conductance_w_per_k").unwrap();
    let radius = resin(&case).0.radius;
    let g_fr = 1.0 / (1.0 / (2.0 * g) + 1.0 / (4.0 * 1e-6 * radius));
    let mean = out.get("fiber_bond_conductance_w_per_k").unwrap();
    assert!((mean / g_fr - 1.0).abs() < 1e-12, "{mean} vs {g_fr}");
    // A given fiber bond conductance replaces the rule.
    let text = format!("{text}\n[resin]\nfiber_bond_conductance = 3e-7\n");
    let out = run(&parse(&text));
    let mean = out.get("fiber_bond_conductance_w_per_k").unwrap();
    assert!((mean / 3e-7 - 1.0).abs() < 1e-12, "{mean}");
}

#[test]
fn bad_infusion_keys_are_named() {
    let text = case_text();
    let error = |text: &str| {
        parse_case(text, Path::new("test.toml"))
            .err()
            .unwrap_or_else(|| panic!("accepted:\n{text}"))
            .to_string()
    };
    let e = error(&text.replace("seed = 1", "seed = 1\nspacing = 2"));
    assert!(e.contains("infusion") && e.contains("spacing"), "{e}");
    let e = error(&text.replace("diameter = 3.0e-6", "diameter = -3.0e-6"));
    assert!(e.contains("infusion.diameter"), "{e}");
    let e = error(&text.replace("bonding_radius = 4.5e-6", "bonding_radius = 2e-6"));
    assert!(e.contains("infusion.bonding_radius"), "{e}");
    let e = error(&text.replace(
        "material = \"phenolic\"\ndiameter",
        "material = \"epoxy\"\ndiameter",
    ));
    assert!(
        e.contains("infusion.material") && e.contains("epoxy"),
        "{e}"
    );
    let e = error(&text.replace("margin = 5.0e-6", "margin = nan"));
    assert!(e.contains("infusion.margin"), "{e}");
    let e = error(&text.replace("seed = 1", "seed = 1\nporosity = 0.1"));
    assert!(e.contains("infusion.pore_radius"), "{e}");
    // Deformations are refused (the resin fills the pores of the undeformed fibers).
    let e = error(&text.replace(
        "t_cold = 300.0",
        "t_cold = 300.0\napplied_compaction = 0.05",
    ));
    assert!(e.contains("test.applied_compaction"), "{e}");
    // Only the conductivity test reads [infusion].
    let tension = text
        .replace(
            "kind = \"conductivity\"",
            "kind = \"tension\"\nstrain = 0.01\nsteps = 1",
        )
        .replace("t_hot = 400.0", "")
        .replace("t_cold = 300.0", "");
    let e = error(&tension);
    assert!(e.contains("[infusion]"), "{e}");
    // A fiber bond conductance needs [infusion].
    let network = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation")
        .join("resin_dense_conductivity_phenolic.toml");
    let network = std::fs::read_to_string(network).unwrap();
    let e = error(&format!(
        "{network}\n[resin]\nfiber_bond_conductance = 1e-7\n"
    ));
    assert!(e.contains("resin.fiber_bond_conductance"), "{e}");
    let e = error(&format!(
        "{network}\n[infusion]\nmaterial = \"phenolic\"\ndiameter = 3e-6\npressure = 1e5\nbonding_radius = 4.5e-6\n"
    ));
    assert!(e.contains("infusion") && e.contains("resin_network"), "{e}");
}

#[test]
fn the_line_representation_conducts_in_parallel_too() {
    // The same fiber as line nodes (11 nodes at the segments' ends): the resin bonds to the
    // node nearest each fiber bond's point; the parallel rule holds as on the particle chain.
    let text = case_text().replace("representation = \"particle\"", "representation = \"line\"");
    let out = run(&parse(&text));
    let ratio = out.get("conductivity_ratio_to_mixture_average").unwrap();
    assert!((ratio - 1.0).abs() < 0.03, "{ratio}");
    assert_eq!(out.get("nodes"), Some(11.0 + 846.0));
}

/// The 2 × 2 plain cell of coarse-grained carbon yarns (the weave variants' study cell), dry or
/// infused with `resin_diameter` spheres, its in-plane conductivity along `direction`.
fn weave_case(infused: bool, direction: &str) -> String {
    let mut text = format!(
        "name = \"infused_weave\"\nrepresentation = \"particle\"\n\
         [[material]]\nname = \"phenolic\"\nyoungs_modulus = 4.0e9\nshear_modulus = 1.5e9\n\
         density = 1250.0\nconductivity = 0.25\n\
         [[material]]\nname = \"carbon\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\n\
         density = 1780.0\nconductivity = 6.83\n\
         [geometry]\nkind = \"weave\"\npattern = \"plain\"\nwarp_yarns = 2\nweft_yarns = 2\n\
         warp_spacing = 1.0e-4\nweft_spacing = 1.0e-4\nyarn_width = 6.0e-5\nyarn_height = 2.0e-5\n\
         material = \"carbon\"\nlumped_fibers = 3\n\
         [test]\nkind = \"conductivity\"\nt_hot = 310.0\nt_cold = 300.0\ndirection = \"{direction}\"\n\
         contact_conductance = 1.0e5\n\
         [heat]\nspacing = 1.0e-5\nsphere_diameter = 2.0e-5\n"
    );
    if infused {
        text.push_str(
            "[infusion]\nmaterial = \"phenolic\"\ndiameter = 1.5e-5\npressure = 1.0e5\n\
             bonding_radius = 2.25e-5\nseed = 3\n",
        );
    }
    text
}

#[test]
fn an_infused_weave_conducts_more_than_the_dry_cell_and_at_most_its_parallel_mixture() {
    for direction in ["warp", "through_thickness"] {
        let (dry, wet) = (
            run(&parse(&weave_case(false, direction))),
            run(&parse(&weave_case(true, direction))),
        );
        let get = |out: &StudyOutput, key: &str| {
            out.get(key)
                .unwrap_or_else(|| panic!("{direction}: no {key}"))
        };
        // The resin adds paths in parallel to the yarns (conductances, W/K: the two runs'
        // reference areas and lengths differ) …
        let (g_dry, g_wet) = (
            get(&dry, "conductance_w_per_k"),
            get(&wet, "conductance_w_per_k"),
        );
        assert!(
            g_wet > 1.05 * g_dry,
            "{direction}: {g_wet:e} vs dry {g_dry:e}"
        );
        // … and a composite conducts at most as its parallel (Wiener) mixture.
        let ratio = get(&wet, "conductivity_ratio_to_mixture_average");
        assert!(ratio > 0.0 && ratio <= 1.0, "{direction}: ratio {ratio}");
        assert!(get(&wet, "held_resin_particles") > 0.0);
    }
}
