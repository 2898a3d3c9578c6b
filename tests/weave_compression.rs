//! `[test] kind = "weave_compression"` on both representations: a plain-weave unit cell pressed
//! through its thickness compacts (thickness falls as the pressure rises, the fiber volume
//! fraction rises, contacts grow), the pressure-controlled press meets the analytic laws of a
//! straight fiber between platens (the penalty law on lines, Hertz sphere–plane on particles) at
//! other sizes and stiffnesses than the validation cases, the deformed fibers come back as a fiber
//! file, and bad keys name the field.

use fibermech::bridge::geometry::spec::load_fiber_set;
use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use std::path::Path;

const IM7: &str = "[[material]]\nname = \"IM7\"\nyoungs_modulus = 276e9\nshear_modulus = 16e9\ndensity = 1780.0\n";
const KYNOL: &str = "[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0\n";

/// A 2 × 2 plain-weave cell of IM7 yarns, one lumped fiber per yarn.
const WEAVE: &str =
    "[geometry]\nkind = \"weave\"\npattern = \"plain\"\nwarp_yarns = 2\nweft_yarns = 2\n\
    warp_spacing = 1.0e-4\nweft_spacing = 1.0e-4\nyarn_width = 6.0e-5\nyarn_height = 2.0e-5\n\
    material = \"IM7\"\nlumped_fibers = 1\n";

fn run(text: &str) -> StudyOutput {
    let case = parse_case(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    run_case(&case, &mut Recorder::silent()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The compaction curve of a history: strictly thinner, strictly higher pressure and volume
/// fraction at every step, platen contacts never fewer, and more fiber–fiber contacts at the end
/// than at the first loaded step.
fn assert_compacts(out: &StudyOutput) {
    let col = |name: &str| out.history.column(name).unwrap();
    let (h, p, vf) = (
        col("thickness_m"),
        col("pressure_pa"),
        col("fiber_volume_fraction"),
    );
    let (fibers, platens) = (col("fiber_contacts"), col("platen_contacts"));
    eprintln!("thickness {h:?}\npressure {p:?}\nfiber contacts {fibers:?}\nplaten {platens:?}");
    for k in 1..h.len() {
        assert!(h[k] < h[k - 1], "thickness falls: {h:?}");
        assert!(p[k] > p[k - 1], "pressure rises: {p:?}");
        assert!(vf[k] > vf[k - 1], "volume fraction rises: {vf:?}");
        assert!(platens[k] >= platens[k - 1], "platen contacts: {platens:?}");
    }
    let n = h.len() - 1;
    assert!(fibers[n] > fibers[1], "fiber contacts grow: {fibers:?}");
    assert!(platens[n] > platens[1], "platen contacts grow: {platens:?}");
    // The volume fraction is the fiber volume over the platen area times the separation.
    let v = out.get("fiber_volume_m3").unwrap() / out.get("platen_area_m2").unwrap();
    assert!((vf[n] * h[n] / v - 1.0).abs() < 1e-12);
    assert_eq!(out.get("final_thickness_m").unwrap(), h[n]);
}

/// The deformed fibers of a run as a fiber file, read back as `[geometry] kind = "file"` reads it.
fn deformed(out: &StudyOutput) -> fibermech::bridge::geometry::FiberSet {
    let (_, text) = out
        .files
        .iter()
        .find(|(name, _)| name == "deformed_fibers.json")
        .expect("deformed_fibers.json");
    let dir = std::env::temp_dir().join(format!("fibermech-press-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("deformed_fibers.json");
    std::fs::write(&path, text).unwrap();
    load_fiber_set(&path).unwrap()
}

/// Lines with friction: the cell pressed from touching to 3.5e-5 m compacts, the deformed
/// fibers are thinner than the initial cell (and penetrate the platens, a penalty law), keep
/// their count and yarns, and the holding springs carry a negligible force.
#[test]
fn plain_weave_cell_compacts_as_lines() {
    let text = format!(
        "name = \"press\"\nrepresentation = \"line\"\n{IM7}{WEAVE}\
         [contact]\nmu_static = 0.2\nmu_kinetic = 0.2\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 3.5e-5\nsteps = 4\n"
    );
    let out = run(&text);
    assert_compacts(&out);
    let force = out.get("platen_force_n").unwrap();
    assert!(out.get("holding_force_n").unwrap() < 1e-3 * force);
    let set = deformed(&out);
    assert_eq!(set.fibers.len(), 4);
    let top = set
        .fibers
        .iter()
        .flat_map(|f| f.points.iter().map(move |p| p[2] + f.radius))
        .fold(f64::NEG_INFINITY, f64::max);
    let bottom = set
        .fibers
        .iter()
        .flat_map(|f| f.points.iter().map(move |p| p[2] - f.radius))
        .fold(f64::INFINITY, f64::min);
    // The platens end 3.5e-5 m apart and the penalty law lets the surfaces into them (by
    // p/k − ḡ/2 at a line load p): the deformed extent lies between that and the initial one.
    let thickness = top - bottom;
    let initial = out.get("initial_thickness_m").unwrap();
    assert!(thickness > 3.5e-5 && thickness < initial, "{thickness}");
    let (_, yarns) = out
        .files
        .iter()
        .find(|(name, _)| name == "deformed_yarns.csv")
        .unwrap();
    assert_eq!(yarns, "fiber,yarn\n0,0\n1,1\n2,2\n3,3\n");
}

/// The 2-layer orthogonal 3-D cell of the 3-D defect study (one lumped fiber per yarn, straight
/// yarns touching to round-off) pressed by 5 % as lines with friction. Its first step used to stall
/// at 1.45 × the estimated round-off floor (`roundoff_floors`) and fail after 12 step cuts; the
/// floor measured on the tangent (the rounding response) accepts it, and the cell compacts.
#[test]
fn orthogonal_3d_cell_compacts_as_lines() {
    let text = format!(
        "name = \"press3d\"\nrepresentation = \"line\"\n{IM7}\
         [geometry]\nkind = \"weave3d\"\narchitecture = \"orthogonal\"\nlayers = 2\n\
         warp_yarns = 2\nweft_yarns = 4\nwarp_spacing = 1.0e-4\nweft_spacing = 1.6e-4\n\
         yarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\nlumped_fibers = 1\n\
         [contact]\npenalty_stiffness = 1e10\nmu_static = 0.2\nmu_kinetic = 0.2\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 9.5e-5\nsteps = 2\n"
    );
    let out = run(&text);
    assert_compacts(&out);
    assert!(out.get("holding_force_n").unwrap() < 1e-3 * out.get("platen_force_n").unwrap());
}

/// A search for the candidate contact pairs within a Newton solve costs no second tangent
/// assembly: a line-search trial that takes a node beyond the pairs' reach is evaluated with the
/// pairs found at the trial itself. Before, the trial was evaluated with the old list (which can
/// miss the contacts it makes), accepted, and evaluated again after the search: on this cell
/// (lumped fibers, 4 steps, friction, every correction taken whole) 25 assemblies for 17 Newton
/// iterations, now 21 with the same equilibria. The bound: one assembly per iteration, one at
/// each step's start and the first step's tangent predictor; the case searches the pairs
/// within its solves (more searches than one per step and the initial one).
#[test]
fn pair_searches_within_a_solve_cost_no_extra_assembly() {
    let text = format!(
        "name = \"press\"\nrepresentation = \"line\"\n{IM7}{WEAVE}\
         [contact]\nmu_static = 0.2\nmu_kinetic = 0.2\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 3.5e-5\nsteps = 4\n"
    );
    let out = run(&text);
    let count = |key: &str| out.get(key).unwrap() as usize;
    let (iterations, assemblies, searches) = (
        count("newton_iterations"),
        count("tangent_assemblies"),
        count("pair_searches"),
    );
    let steps = 4;
    eprintln!("{iterations} iterations, {assemblies} assemblies, {searches} pair searches");
    assert!(
        searches > steps + 1,
        "pairs searched within the solves: {searches}"
    );
    assert!(
        assemblies <= iterations + steps + 1,
        "{assemblies} tangent assemblies for {iterations} Newton iterations in {steps} steps"
    );
}

/// Particles (Hertz contacts with friction, Hertz walls): the same cell compacts.
#[test]
fn plain_weave_cell_compacts_as_particles() {
    let text = format!(
        "name = \"press\"\nrepresentation = \"particle\"\n{IM7}{WEAVE}\
         [particle]\nsphere_spacing = 5.0e-6\n\
         [particle.contact]\nmodel = \"hertz\"\nfriction = 0.3\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 3.6e-5\nsteps = 4\n"
    );
    let out = run(&text);
    assert_compacts(&out);
    let set = deformed(&out);
    assert_eq!(set.fibers.len(), 4);
}

/// In plane (`final_length`): the cell shortened as a whole — the platens on the warp ends, the
/// wefts' ends carried affinely about the mid-plane, two confinement platens on the faces. On
/// both representations the length falls while the platen pressure and the warp crimp rise at
/// every step, and the y of every end is held. Lines grip the warp ends: each moves with its
/// platen, by exactly Δ/2 (a penalty end-on contact let them sink 8–13 µm into the platens of
/// the carbon cell, which then shortened 2 % instead of 13.7 %), and each weft end lands where
/// the affine map of the faces puts it, x − x_m = (x₀ − x_m)(L₀ − Δ)/L₀ (L₀ the warp ends'
/// extent). Particles push the warp end spheres by Hertz walls; their weft ends follow the
/// platen separation h, x − x_m = (x₀ − x_m) h / h₀. The confinement pressure rises over the
/// run, and at every step except where the warps snap to a shorter bow (their crimp rising more
/// than 1.2 × in the step before), which may relieve the frictionless guide (lines, the fourth
/// step: crimp +0.0055 after +0.0040, confinement pressure −0.8 %). `clamped`: the z of the ends
/// moves with the clamp (else held), and the confinement pressure need not rise.
fn assert_compacts_in_plane(out: &StudyOutput, text: &str, gripped: bool, clamped: bool) -> usize {
    let col = |name: &str| out.history.column(name).unwrap();
    let (h, p, pc, crimp) = (
        col("thickness_m"),
        col("pressure_pa"),
        col("confinement_pressure_pa"),
        col("crimp_warp"),
    );
    eprintln!("length {h:?}\npressure {p:?}\nconfinement {pc:?}\ncrimp {crimp:?}");
    for k in 1..h.len() {
        assert!(h[k] < h[k - 1], "length falls: {h:?}");
        assert!(p[k] > p[k - 1], "pressure rises: {p:?}");
        let snap = k > 1 && crimp[k] - crimp[k - 1] > 1.2 * (crimp[k - 1] - crimp[k - 2]);
        assert!(
            clamped || snap || pc[k] > pc[k - 1],
            "confinement pressure rises: {pc:?}"
        );
        assert!(crimp[k] > crimp[k - 1], "warp crimp rises: {crimp:?}");
    }
    let n = h.len() - 1;
    assert!(
        clamped || pc[n] > pc[1],
        "confinement pressure rises: {pc:?}"
    );
    assert_eq!(out.get("crimp_warp").unwrap(), crimp[n]);
    let closure = h[0] - h[n];
    let case = parse_case(text, Path::new("test.toml")).unwrap();
    let (before, after) = (&case.fibers().fibers, deformed(out).fibers);
    let extent = |pad: f64| {
        let lo = before
            .iter()
            .flat_map(|f| f.points.iter().map(move |p| p[0] - pad * f.radius))
            .fold(f64::INFINITY, f64::min);
        let hi = before
            .iter()
            .flat_map(|f| f.points.iter().map(move |p| p[0] + pad * f.radius))
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    // The platens' mid-plane: the cell's x centre (the weave's surface extent, symmetric).
    let (lo, hi) = extent(1.0);
    let middle = 0.5 * (lo + hi);
    let (node_lo, node_hi) = extent(0.0);
    let ratio = if gripped {
        (node_hi - node_lo - closure) / (node_hi - node_lo)
    } else {
        h[n] / h[0]
    };
    let mut wefts = 0;
    for (f0, f1) in before.iter().zip(&after) {
        // (generated, deformed) end points: a particle chain has its own point count.
        let ends = [
            (f0.points[0], f1.points[0]),
            (
                f0.points[f0.points.len() - 1],
                f1.points[f1.points.len() - 1],
            ),
        ];
        if f0.points[0][0] - f0.radius > lo + f0.radius {
            wefts += 1;
            for (p0, p1) in ends {
                let expected = middle + (p0[0] - middle) * ratio;
                assert!(
                    (p1[0] - expected).abs() < 1e-12 * hi,
                    "weft end {} vs {expected}",
                    p1[0]
                );
            }
        } else if gripped {
            for (p0, p1) in ends {
                let expected = p0[0] + (middle - p0[0]).signum() * 0.5 * closure;
                assert!(
                    (p1[0] - expected).abs() < 1e-12 * hi,
                    "warp end {} vs {expected}: gripped by its platen",
                    p1[0]
                );
            }
        }
        // y of every end held, z too without a clamp.
        for (p0, p1) in ends {
            assert!(
                (p1[1] - p0[1]).abs() < 1e-15,
                "end y {} vs {}",
                p1[1],
                p0[1]
            );
            assert!(
                clamped || (p1[2] - p0[2]).abs() < 1e-15,
                "end z {} vs {}",
                p1[2],
                p0[2]
            );
        }
    }
    wefts
}

const IN_PLANE: &str = "[test]\nkind = \"weave_compression\"\ndirection = \"in_plane\"\n\
     final_length = 2.16e-4\nsteps = 4\n";
const LINES: &str = "representation = \"line\"\n[contact]\nmu_static = 0.2\nmu_kinetic = 0.2\n";
const PARTICLES: &str = "representation = \"particle\"\n[particle]\nsphere_spacing = 1.0e-5\n\
     [particle.contact]\nmodel = \"hertz\"\nfriction = 0.3\n";

#[test]
fn plain_weave_cell_compacts_in_plane_as_lines() {
    let text = format!("name = \"press\"\n{LINES}{IM7}{WEAVE}{IN_PLANE}");
    let out = run(&text);
    assert_eq!(assert_compacts_in_plane(&out, &text, true, false), 2);
    let force = out.get("platen_force_n").unwrap();
    assert!(out.get("holding_force_n").unwrap() < 1e-3 * force);
    assert_guide_holds(&out, &text, GUIDE_PENETRATION);
    // The fibers' own contact law (lines: the default penalty 1e9 N/m²) let these warps 0.245
    // of their radius into the guide: it was stiffened.
    assert!(out.get("guide_stiffenings").unwrap() > 0.0);
}

/// The default `guide_penetration`: the largest penetration of a fiber's surface into the
/// confinement guide, as a fraction of its radius.
const GUIDE_PENETRATION: f64 = 0.01;

/// The confinement guide holds the thickness: every deformed fiber's surface lies within
/// `fraction` of its radius of the guide's planes, measured from the fiber file against the
/// planes themselves (`confinement_gap_m` apart about the mid-plane of the initial fibers'
/// surfaces: the guide moves symmetrically, if at all). The summary's `guide_penetration` is
/// that largest fraction. Returns it.
fn assert_guide_holds(out: &StudyOutput, text: &str, fraction: f64) -> f64 {
    let case = parse_case(text, Path::new("test.toml")).unwrap();
    let z_surface = |set: &[fibermech::bridge::geometry::Fiber], side: f64| {
        set.iter()
            .flat_map(|f| {
                f.points
                    .iter()
                    .map(move |p| side * (p[2] + side * f.radius))
            })
            .fold(f64::NEG_INFINITY, f64::max)
            * side
    };
    let before = &case.fibers().fibers;
    let middle = 0.5 * (z_surface(before, -1.0) + z_surface(before, 1.0));
    let half = 0.5 * out.get("confinement_gap_m").unwrap();
    let (lo, hi) = (middle - half, middle + half);
    let after = deformed(out).fibers;
    let depth = after
        .iter()
        .flat_map(|f| {
            f.points
                .iter()
                .map(move |p| ((lo - (p[2] - f.radius)).max(p[2] + f.radius - hi)) / f.radius)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!("guide penetration {depth} of the radius, planes {lo:e} … {hi:e}");
    assert!(depth <= fraction, "{depth} of the radius into the guide");
    let reported = out.get("guide_penetration").unwrap();
    assert!((reported - depth).abs() <= 1e-9, "{reported} vs {depth}");
    depth
}

/// The in-plane line press's confinement platens are a lubricated anti-buckling guide (as the
/// particles' walls): normal penalty, no friction. The cell shortened 2 % bows its warps into
/// a soft guide (the confinement pressure rises) but no two fibers touch at any step, so μ = 0.2
/// acts nowhere and the press must give the frictionless press's history — to the Newton
/// tolerance, 1e-9. The first three steps of the in-plane tests (to 217.05 µm; at the fourth
/// the warps snap to a shorter bow, and the two solves may land on different branches). With
/// friction on the guide the warps slid against it (the carbon cell of the seeds' in-plane
/// variant: ~10⁵ quadrature points whose stick/slip cycled Newton, which failed after 12 step
/// cuts) and the platen force here differed.
#[test]
fn in_plane_guide_carries_no_friction() {
    // The guide as soft as the fibers' own penalty (`guide_penetration` 0.99: never stiffened,
    // the warps 0.245 of their radius into it): the rigid guide holds the warps onto the wefts,
    // whose contacts (80, 313, 492 at the three steps) would bring in the fibers' friction.
    let press = IN_PLANE.replace(
        "final_length = 2.16e-4\nsteps = 4",
        "final_length = 2.1705e-4\nsteps = 3\nguide_penetration = 0.99",
    );
    let text = format!("name = \"press\"\n{LINES}{IM7}{WEAVE}{press}");
    let frictional = run(&text);
    let frictionless = run(&text.replace("0.2\n", "0.0\n"));
    let col = |out: &StudyOutput, name: &str| out.history.column(name).unwrap();
    let contacts = col(&frictional, "fiber_contacts");
    assert!(contacts.iter().all(|&c| c == 0.0), "{contacts:?}");
    let guide = col(&frictional, "confinement_pressure_pa");
    assert!(
        guide[guide.len() - 1] > 0.0,
        "the warps press the guide: {guide:?}"
    );
    for name in ["platen_force_n", "confinement_pressure_pa", "crimp_warp"] {
        let (a, b) = (col(&frictional, name), col(&frictionless, name));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(f64::MIN_POSITIVE),
                "{name}: {a:?} with μ = 0.2 vs {b:?} without"
            );
        }
    }
}

/// Particles (Hertz contacts with friction, Hertz walls): the same in-plane compaction. Here
/// no sphere pair of different fibers overlaps at any step: the shortened warps bow outward
/// onto the confinement walls, away from the wefts (README, weave_compression).
#[test]
fn plain_weave_cell_compacts_in_plane_as_particles() {
    let text = format!("name = \"press\"\n{PARTICLES}{IM7}{WEAVE}{IN_PLANE}");
    let out = run(&text);
    assert_eq!(assert_compacts_in_plane(&out, &text, false, false), 2);
    assert_guide_holds(&out, &text, GUIDE_PENETRATION);
    // The fibers' own contact law (lines: the default penalty 1e9 N/m²) let these warps 0.245
    // of their radius into the guide: it was stiffened.
    assert!(out.get("guide_stiffenings").unwrap() > 0.0);
}

/// `confinement_pressure`: the clamp presses the cell first (row 0) and holds its pressure at
/// every step to the clamp tolerance 5 % (a row off by more only where the pressure jumped
/// across the target at one gap, counted in `clamp_jumps`); the clamp closes on the fabric
/// (its gap below the fibers' initial z extent + 2ḡ, the free press's fixed gap), the gap
/// follows the fabric (the shortened warps lift it), and the ends' z moves with it. Lines:
/// the clamp presses the crossings into contact at row 0 (none without it).
fn assert_clamp_holds(text: &str, pressure: f64, gripped: bool) -> StudyOutput {
    let out = run(text);
    assert_eq!(assert_compacts_in_plane(&out, text, gripped, true), 2);
    assert_guide_holds(&out, text, GUIDE_PENETRATION);
    let free = run(&text.replace(&format!("confinement_pressure = {pressure:e}\n"), ""));
    let col = |out: &StudyOutput, name: &str| out.history.column(name).unwrap();
    let (pc, gap) = (
        col(&out, "confinement_pressure_pa"),
        col(&out, "confinement_gap_m"),
    );
    eprintln!("clamp gap {gap:?}");
    let off = pc
        .iter()
        .filter(|&&p| (p / pressure - 1.0).abs() > 0.05)
        .count();
    assert!(off <= out.get("clamp_jumps").unwrap() as usize, "{pc:?}");
    let fixed = col(&free, "confinement_gap_m");
    assert!(fixed.iter().all(|&g| g == fixed[0]), "{fixed:?}");
    assert!(gap[0] < fixed[0], "the clamp closes: {gap:?} vs {fixed:?}");
    assert!(
        gap.iter().any(|&g| g != gap[0]),
        "the gap follows the fabric: {gap:?}"
    );
    assert_eq!(out.get("confinement_gap_m").unwrap(), gap[gap.len() - 1]);
    if gripped {
        let (with, without) = (col(&out, "fiber_contacts"), col(&free, "fiber_contacts"));
        assert!(
            with[0] > 0.0 && without[0] == 0.0,
            "{with:?} vs {without:?}"
        );
    }
    out
}

#[test]
fn clamp_holds_its_pressure_in_plane_as_lines() {
    let clamp = IN_PLANE.replace("steps = 4", "steps = 4\nconfinement_pressure = 1e6");
    let text = format!("name = \"press\"\n{LINES}{IM7}{WEAVE}{clamp}");
    assert_clamp_holds(&text, 1e6, true);
}

#[test]
fn clamp_holds_its_pressure_in_plane_as_particles() {
    let clamp = IN_PLANE.replace("steps = 4", "steps = 4\nconfinement_pressure = 1e6");
    let text = format!("name = \"press\"\n{PARTICLES}{IM7}{WEAVE}{clamp}");
    assert_clamp_holds(&text, 1e6, false);
}

/// Pressure control on lines: a Kynol fiber pressed to P has the separation of the penalty law
/// at p = P A / L (A = (L + 2r) 2r, the fibers' projected surface): h = 2r + 2 (ḡ/2 − p/k), to
/// the pressure tolerance 1e-3.
#[test]
fn pressure_control_meets_the_penalty_law() {
    let (r, length, k, gap) = (5e-6, 5e-4, 5e8, 2e-7);
    let area = (length + 2.0 * r) * 2.0 * r;
    let line_load = k * 1.7e-7; // g = ḡ/2 − p/k = −7e-8 m: past g = 0
    let pressure = line_load * length / area;
    let text = format!(
        "name = \"press\"\nrepresentation = \"line\"\n{KYNOL}\
         [geometry]\nkind = \"straight_fiber\"\nlength = {length:e}\nradius = {r:e}\nsegments = 10\nmaterial = \"kynol\"\n\
         [contact]\npenalty_stiffness = {k:e}\nregularisation_gap = {gap:e}\nmu_static = 0.0\nmu_kinetic = 0.0\n\
         [test]\nkind = \"weave_compression\"\npressure = {pressure:e}\nsteps = 3\n"
    );
    let out = run(&text);
    let got = out.get("final_pressure_pa").unwrap();
    assert!((got / pressure - 1.0).abs() <= 1e-3, "{got} vs {pressure}");
    let expected = 2.0 * r + 2.0 * (0.5 * gap - line_load / k);
    let h = out.get("final_thickness_m").unwrap();
    let slack = 2.0 * 1e-3 * line_load / k;
    assert!((h - expected).abs() <= slack, "{h} vs {expected}");
    // Every step meets its share of the pressure.
    let p = out.history.column("pressure_pa").unwrap();
    for (step, value) in p.iter().enumerate().skip(1) {
        let target = pressure * step as f64 / 3.0;
        assert!((value / target - 1.0).abs() <= 1e-3, "step {step}: {value}");
    }
}

/// Pressure control on particles: 11 spheres of a Kynol fiber between Hertz walls, each carrying
/// F = P A / 11 at the overlap δ = (F / (k_n √R))^{2/3}: h = 2r − 2δ.
#[test]
fn pressure_control_meets_the_hertz_wall_law() {
    let (r, length, k): (f64, f64, f64) = (5e-6, 5e-4, 2e10);
    let area = (length + 2.0 * r) * 2.0 * r;
    let delta: f64 = 5e-8;
    let per_sphere = k * r.sqrt() * delta.powf(1.5);
    let pressure = 11.0 * per_sphere / area;
    let text = format!(
        "name = \"press\"\nrepresentation = \"particle\"\n{KYNOL}\
         [geometry]\nkind = \"straight_fiber\"\nlength = {length:e}\nradius = {r:e}\nsegments = 10\nmaterial = \"kynol\"\n\
         [particle.contact]\nmodel = \"hertz\"\nnormal_stiffness = {k:e}\n\
         [test]\nkind = \"weave_compression\"\npressure = {pressure:e}\nsteps = 2\n"
    );
    let out = run(&text);
    let got = out.get("final_pressure_pa").unwrap();
    assert!((got / pressure - 1.0).abs() <= 1e-3, "{got} vs {pressure}");
    let h = out.get("final_thickness_m").unwrap();
    let expected = 2.0 * r - 2.0 * delta;
    assert!(
        (h - expected).abs() <= 2.0 * delta * 1e-3,
        "{h} vs {expected}"
    );
    assert_eq!(out.get("platen_contacts").unwrap(), 22.0);
}

/// Bad keys name the field: neither or both loads, a negative thickness, a particle case without
/// granular contacts, line-only keys with particles, and a thickness that does not compress.
#[test]
fn bad_weave_compression_input_names_the_field() {
    let base = format!(
        "name = \"press\"\nrepresentation = \"line\"\n{IM7}{WEAVE}[contact]\n\
         [test]\nkind = \"weave_compression\"\nfinal_thickness = 3.5e-5\nsteps = 2\n"
    );
    let parse = |text: &str| parse_case(text, Path::new("test.toml"));
    let e = parse(&base.replace("final_thickness = 3.5e-5\n", "")).unwrap_err();
    assert_eq!(e.field, "test.final_thickness", "{e}");
    let e = parse(&base.replace("steps = 2", "steps = 2\npressure = 1e5")).unwrap_err();
    assert_eq!(e.field, "test.final_thickness", "{e}");
    let e = parse(&base.replace("3.5e-5", "-1.0")).unwrap_err();
    assert_eq!(e.field, "test.final_thickness", "{e}");
    // The in-plane press takes final_length, the through-thickness one final_thickness.
    let in_plane = base.replace("steps = 2", "steps = 2\ndirection = \"in_plane\"");
    let e = parse(&in_plane).unwrap_err();
    assert_eq!(e.field, "test.final_thickness", "{e}");
    assert!(e.to_string().contains("final_length"), "{e}");
    let e = parse(
        &in_plane
            .replace("final_thickness", "final_length")
            .replace("3.5e-5", "-1.0"),
    )
    .unwrap_err();
    assert_eq!(e.field, "test.final_length", "{e}");
    let e = parse(&base.replace("steps = 2", "steps = 2\nfinal_length = 2e-4")).unwrap_err();
    assert_eq!(e.field, "test.final_length", "{e}");
    // The clamp belongs to the in-plane press only, and presses with a positive pressure.
    let e = parse(&base.replace("steps = 2", "steps = 2\nconfinement_pressure = 1e6")).unwrap_err();
    assert_eq!(e.field, "test.confinement_pressure", "{e}");
    assert!(e.to_string().contains("in_plane"), "{e}");
    let clamped = in_plane
        .replace("final_thickness", "final_length")
        .replace("3.5e-5", "2.1e-4");
    for bad in ["-1e6", "nan", "0.0"] {
        let e = parse(&clamped.replace(
            "steps = 2",
            &format!("steps = 2\nconfinement_pressure = {bad}"),
        ))
        .unwrap_err();
        assert_eq!(e.field, "test.confinement_pressure", "{bad}: {e}");
    }
    assert!(parse(&clamped.replace("steps = 2", "steps = 2\nconfinement_pressure = 1e6")).is_ok());
    // The guide's bound: a fraction of the radius in (0, 1), in plane on lines only.
    for bad in ["-0.1", "nan", "0.0", "1.0"] {
        let e = parse(&clamped.replace(
            "steps = 2",
            &format!("steps = 2\nguide_penetration = {bad}"),
        ))
        .unwrap_err();
        assert_eq!(e.field, "test.guide_penetration", "{bad}: {e}");
    }
    assert!(parse(&clamped.replace("steps = 2", "steps = 2\nguide_penetration = 0.05")).is_ok());
    let e = parse(&base.replace("steps = 2", "steps = 2\nguide_penetration = 0.05")).unwrap_err();
    assert_eq!(e.field, "test.guide_penetration", "{e}");
    let e = parse(&base.replace("steps = 2", "steps = 2\ndirection = \"sideways\"")).unwrap_err();
    assert!(e.field.starts_with("test"), "{e}");
    let e = parse(&base.replace("[contact]\n", "")).unwrap_err();
    assert_eq!(e.field, "contact", "{e}");
    let particle = base
        .replace("\"line\"", "\"particle\"")
        .replace("[contact]\n", "");
    let e = parse(&particle).unwrap_err();
    assert_eq!(e.field, "particle.contact.model", "{e}");
    let e =
        parse(&particle.replace("steps = 2", "steps = 2\nholding_stiffness = 1.0")).unwrap_err();
    assert_eq!(e.field, "test.holding_stiffness", "{e}");
    let case = parse(&base.replace("3.5e-5", "1.0e-3")).unwrap();
    let e = run_case(&case, &mut Recorder::silent()).unwrap_err();
    assert!(e.to_string().contains("test.final_thickness"), "{e}");
}

/// Through the CLI with `--vtk`: the validation fiber's run writes the line frames and the
/// platens' outlines (one frame per step and the initial one) beside the fiber file.
#[test]
fn cli_run_writes_platen_frames_and_the_fiber_file() {
    let dir = std::env::temp_dir().join(format!("fibermech-press-cli-{}", std::process::id()));
    let case = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("validation/weave_compression_fiber_line_im7.toml");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(["run", "--vtk", "ascii", "--out"])
        .arg(&dir)
        .arg(&case)
        .status()
        .unwrap();
    assert!(status.success());
    let series = std::fs::read_to_string(dir.join("vtk/platens.pvd")).unwrap();
    assert_eq!(series.matches("<DataSet").count(), 5, "{series}");
    assert!(dir.join("vtk/line.pvd").exists());
    let set = load_fiber_set(&dir.join("deformed_fibers.json")).unwrap();
    assert_eq!(set.fibers.len(), 1);
    assert_eq!(set.fibers[0].points.len(), 21);
}
