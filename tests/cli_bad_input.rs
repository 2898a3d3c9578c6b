//! Bad input through the CLI, table-driven: every input below must give a clear error naming the
//! key (or argument) and the fix, a non-zero exit, no panic, no hang (each run is killed after
//! `TIME_LIMIT`), no NaN or infinity in any file of the output folder or on stdout, and an earlier
//! `summary.json` in the output folder left untouched. The inputs are grouped by class; every
//! failure is collected and reported at once.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A run that takes longer is a hang.
const TIME_LIMIT: Duration = Duration::from_secs(10);

/// A small cantilever: 20 segments, 4 steps (the base of most case-file variants).
const BASE: &str = r#"name = "bad"
representation = "line"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
[geometry]
kind = "straight_fiber"
length = 1.0e-3
radius = 2.6e-6
segments = 20
material = "IM7"
[test]
kind = "cantilever"
tip_force = 1e-6
steps = 4
"#;

const CANTILEVER: &str = "kind = \"cantilever\"\ntip_force = 1e-6";
const STRAIGHT: &str =
    "kind = \"straight_fiber\"\nlength = 1.0e-3\nradius = 2.6e-6\nsegments = 20\nmaterial = \"IM7\"";

/// BASE with `from` replaced by `to` (`from` must occur).
fn base(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` is not in the base case");
    BASE.replacen(from, to, 1)
}

/// BASE with another `[test]` (the lines after `kind =`, replacing the cantilever keys).
fn test(keys: &str) -> String {
    base(CANTILEVER, keys)
}

/// BASE with the particle representation and `[test]` keys.
fn particle(keys: &str) -> String {
    test(keys).replacen("\"line\"", "\"particle\"", 1)
}

/// BASE with a different `[geometry]` body.
fn geometry(body: &str) -> String {
    base(STRAIGHT, body)
}

/// BASE as a 7-fiber yarn with the yarn_tension test and `extra` appended.
fn yarn(extra: &str) -> String {
    geometry(
        "kind = \"yarn\"\nlength = 2.0e-4\nfibers = 7\nradius = 2.6e-6\nmaterial = \"IM7\"\npacking_fraction = 0.5\nsegment_length = 2.0e-5",
    )
    .replacen(CANTILEVER, "kind = \"yarn_tension\"\nstrain = 0.001", 1)
    .replacen("steps = 4", "steps = 1", 1)
        + extra
}

/// BASE as a 2 × 2 plain weave of lumped fibers, `from` replaced by `to` in the geometry body
/// (the geometry is refused before the test is read).
fn weave(from: &str, to: &str) -> String {
    let body = "kind = \"weave\"\npattern = \"plain\"\nwarp_yarns = 2\nweft_yarns = 2\nwarp_spacing = 1.0e-4\nweft_spacing = 1.0e-4\nyarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\nlumped_fibers = 3";
    assert!(body.contains(from), "`{from}` is not in the weave body");
    geometry(&body.replacen(from, to, 1))
}

/// BASE as a 2-layer orthogonal 3-D weave of lumped fibers, `from` replaced by `to` in the
/// geometry body (the geometry is refused before the test is read).
fn weave3d(from: &str, to: &str) -> String {
    let body = "kind = \"weave3d\"\narchitecture = \"orthogonal\"\nlayers = 2\nwarp_yarns = 2\nweft_yarns = 2\nwarp_spacing = 1.0e-4\nweft_spacing = 1.6e-4\nyarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\nlumped_fibers = 3";
    assert!(body.contains(from), "`{from}` is not in the weave3d body");
    geometry(&body.replacen(from, to, 1))
}

/// BASE as a 60-sphere resin network (particle representation) with `from` replaced by `to`.
fn resin(from: &str, to: &str) -> String {
    let body = "kind = \"resin_network\"\nparticles = 60\ndiameter = 5.0e-6\nmaterial = \"phenolic\"\npressure = 1.0e5\nbonding_radius = 7.5e-6";
    let phenolic = "[[material]]\nname = \"phenolic\"\nyoungs_modulus = 4.0e9\nshear_modulus = 1.5e9\ndensity = 1250.0\n[geometry]";
    let text = geometry(body)
        .replacen("\"line\"", "\"particle\"", 1)
        .replacen("[geometry]", phenolic, 1);
    assert!(text.contains(from), "`{from}` is not in the resin case");
    text.replacen(from, to, 1)
}

/// A capstan case (the validation case, smaller) with `[test]` keys replaced.
fn capstan(from: &str, to: &str) -> String {
    let text = test(
        "kind = \"capstan\"\ncylinder_radius = 1.0e-3\nwrap_angle = 3.141592653589793\nlead_length = 2.0e-4\nlead_segments = 2\narc_segments = 20\ninput_stiffness = 500.0\npull = 4.0e-5",
    ) + "[contact]\nmu_static = 0.3\nmu_kinetic = 0.3\nsearch_margin = 2.0e-6\n";
    assert!(text.contains(from), "`{from}` is not in the capstan case");
    text.replacen(from, to, 1)
}

/// A conductivity case (particle chain) with `extra` appended.
fn conductivity(extra: &str) -> String {
    particle("kind = \"conductivity\"\nt_hot = 400.0\nt_cold = 300.0")
        .replacen(
            "density = 1780.0",
            "density = 1780.0\nconductivity = 5.4",
            1,
        )
        .replacen("steps = 4\n", "", 1)
        + extra
}

/// The conductivity case on lines (nodes and segments) with `extra` appended.
fn line_conductivity(extra: &str) -> String {
    conductivity(extra).replacen("\"particle\"", "\"line\"", 1)
}

/// How a bad input is fed to the CLI.
enum Input {
    /// `fibermech run case.toml --out out` on this case file text.
    Case(String),
    /// A case file with extra files beside it (name, contents).
    CaseWith(String, Vec<(&'static str, String)>),
    /// `fibermech compare case.toml --out out` on this case file text.
    Compare(String),
    /// Command-line arguments; `{case}` is BASE written as case.toml, `{dir}` the scratch folder,
    /// `{out}` the output folder.
    Args(Vec<&'static str>),
}

/// What a run must do.
#[derive(PartialEq)]
enum Expect {
    /// Exit non-zero with every word on stderr.
    Error,
    /// Exit zero with every word on stderr (a warning, e.g. a capped thread count).
    Warning,
}

struct Bad {
    class: &'static str,
    name: &'static str,
    input: Input,
    words: Vec<&'static str>,
    expect: Expect,
}

fn bad(class: &'static str, name: &'static str, input: Input, words: &[&'static str]) -> Bad {
    Bad {
        class,
        name,
        input,
        words: words.to_vec(),
        expect: Expect::Error,
    }
}

fn case(text: String) -> Input {
    Input::Case(text)
}

fn compare(text: String) -> Input {
    Input::Compare(text)
}

fn args(a: &[&'static str]) -> Input {
    Input::Args(a.to_vec())
}

/// A fiber file `fibers.json` with the given fibers (JSON objects), and the base case reading it.
fn fiber_file(fibers: &str) -> Input {
    Input::CaseWith(
        geometry("kind = \"file\"\npath = \"fibers.json\""),
        vec![("fibers.json", format!("{{\"fibers\": [{fibers}]}}"))],
    )
}

fn inputs() -> Vec<Bad> {
    let ei = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(4) / 4.0;
    let huge_tip_force: &'static str =
        Box::leak(format!("tip_force = {:e}", 1e6 * ei / 1e-6).into_boxed_str());
    vec![
        // Malformed TOML.
        bad("malformed", "unclosed_table", case(base("[test]", "[test")), &["malformed"]),
        bad("malformed", "unclosed_string", case(base("name = \"bad\"", "name = \"bad")), &["malformed"]),
        bad("malformed", "duplicate_key", case(base("steps = 4", "steps = 4\nsteps = 5")), &["malformed", "steps"]),
        bad("malformed", "empty_file", case(String::new()), &["malformed", "name"]),
        bad("malformed", "no_test_table", case(base("[test]\nkind = \"cantilever\"\ntip_force = 1e-6\nsteps = 4\n", "")), &["test"]),
        bad("malformed", "no_test_kind", case(base("kind = \"cantilever\"\n", "")), &["test.kind"]),
        // Unknown keys.
        bad("unknown key", "test", case(base("steps = 4", "steps = 4\ntip_forse = 2.0")), &["test.tip_forse"]),
        bad("unknown key", "geometry", case(base("segments = 20", "segments = 20\nlenght = 1.0")), &["lenght"]),
        bad("unknown key", "material", case(base("density = 1780.0", "density = 1780.0\ncolor = 1")), &["color"]),
        bad("unknown key", "top_level", case(base("name = \"bad\"", "name = \"bad\"\nnosuch = 1")), &["nosuch"]),
        bad("unknown key", "table", case(BASE.to_string() + "[solver]\ntolerance = 1.0\n"), &["solver"]),
        bad("unknown key", "line", case(BASE.to_string() + "[line]\nmax_iteration = 4\n"), &["max_iteration"]),
        bad("unknown key", "particle", case(particle("kind = \"tension\"\nstrain = 0.01") + "[particle]\nsphere_spacnig = 1e-5\n"), &["sphere_spacnig"]),
        // Wrong types.
        bad("wrong type", "segments_string", case(base("segments = 20", "segments = \"many\"")), &["geometry.segments"]),
        bad("wrong type", "length_bool", case(base("length = 1.0e-3", "length = true")), &["geometry.length"]),
        bad("wrong type", "yarn_twist_bool", case(yarn("").replacen("segment_length", "twist = true\nsegment_length", 1)), &["geometry.twist"]),
        bad("wrong type", "direction_short", case(base("segments = 20", "segments = 20\ndirection = [1.0, 0.0]")), &["geometry.direction"]),
        bad("wrong type", "steps_float", case(base("steps = 4", "steps = 2.5")), &["test.steps"]),
        bad("wrong type", "steps_negative", case(base("steps = 4", "steps = -1")), &["test.steps"]),
        bad("wrong type", "tip_force_string", case(base("tip_force = 1e-6", "tip_force = \"big\"")), &["test.tip_force"]),
        bad("wrong type", "modulus_string", case(base("youngs_modulus = 276e9", "youngs_modulus = \"stiff\"")), &["youngs_modulus"]),
        bad("wrong type", "representation_number", case(base("representation = \"line\"", "representation = 3")), &["representation"]),
        bad("wrong type", "test_kind_number", case(base("kind = \"cantilever\"", "kind = 3")), &["test.kind"]),
        // Unknown variants.
        bad("unknown variant", "geometry_kind", case(base("kind = \"straight_fiber\"", "kind = \"nosuch\"")), &["geometry.kind", "nosuch"]),
        bad("unknown variant", "representation", case(base("representation = \"line\"", "representation = \"beam\"")), &["representation", "beam"]),
        bad("unknown variant", "test_kind", case(base("kind = \"cantilever\"", "kind = \"tensile\"")), &["test.kind", "capstan"]),
        bad("unknown variant", "damage_law", case(test("kind = \"tension\"\nstrain = 0.01") + "[damage]\nlaw = \"nosuch\"\n"), &["damage.law", "nosuch"]),
        bad("unknown variant", "yarn_packing", case(yarn("").replacen("segment_length", "packing = \"square\"\nsegment_length", 1)), &["geometry.packing", "square"]),
        bad("unknown variant", "grips", case(yarn("").replacen("steps = 1", "steps = 1\ngrips = \"glued\"", 1)), &["test.grips", "glued"]),
        bad("unknown variant", "bond_model", case(particle("kind = \"tension\"\nstrain = 0.01") + "[particle]\nbond_model = \"glue\"\n"), &["particle.bond_model", "glue"]),
        // Negative, zero, NaN and infinite values.
        bad("value", "radius_negative", case(base("radius = 2.6e-6", "radius = -2.6e-6")), &["geometry.radius", "> 0"]),
        bad("value", "length_zero", case(base("length = 1.0e-3", "length = 0.0")), &["geometry.length", "> 0"]),
        bad("value", "segments_zero", case(base("segments = 20", "segments = 0")), &["geometry.segments", "at least 1"]),
        bad("value", "direction_zero", case(base("segments = 20", "segments = 20\ndirection = [0.0, 0.0, 0.0]")), &["geometry.direction"]),
        bad("value", "origin_nan", case(base("segments = 20", "segments = 20\norigin = [nan, 0.0, 0.0]")), &["geometry.origin", "finite"]),
        bad("value", "modulus_nan", case(base("youngs_modulus = 276e9", "youngs_modulus = nan")), &["material[0].youngs_modulus"]),
        bad("value", "density_inf", case(base("density = 1780.0", "density = inf")), &["material[0].density"]),
        bad("value", "tip_force_nan", case(base("tip_force = 1e-6", "tip_force = nan")), &["test.tip_force", "finite"]),
        bad("value", "strain_inf", case(test("kind = \"tension\"\nstrain = inf")), &["test.strain", "finite"]),
        bad("value", "steps_zero", case(base("steps = 4", "steps = 0")), &["test.steps", "at least 1"]),
        bad("value", "force_tolerance_negative", case(BASE.to_string() + "[line]\nforce_tolerance = -1.0\n"), &["line.force_tolerance"]),
        bad("value", "penalty_negative", case(yarn("[contact]\npenalty_stiffness = -1.0\n")), &["contact.penalty_stiffness"]),
        bad("value", "lateral_load_negative", case(yarn("").replacen("steps = 1", "steps = 1\nlateral_load = -1.0", 1)), &["test.lateral_load", "finite and >= 0"]),
        bad("value", "lateral_load_nan", case(yarn("").replacen("steps = 1", "steps = 1\nlateral_load = nan", 1)), &["test.lateral_load", "finite and >= 0"]),
        bad("value", "sphere_spacing_negative", case(particle("kind = \"tension\"\nstrain = 0.01") + "[particle]\nsphere_spacing = -1e-5\n"), &["particle.sphere_spacing"]),
        bad("value", "strain_below_minus_one", case(test("kind = \"tension\"\nstrain = -2.0")), &["test.strain", "-1"]),
        bad("value", "strain_minus_one", case(test("kind = \"tension\"\nstrain = -1.0")), &["test.strain", "-1"]),
        bad("value", "odd_segments_bending", case(test("kind = \"three_point_bending\"\ndeflection = 1e-5").replacen("segments = 20", "segments = 21", 1)), &["geometry.segments", "even"]),
        bad("value", "capstan_wrap_nan", capstan_input("wrap_angle = 3.141592653589793", "wrap_angle = nan"), &["test.wrap_angle"]),
        bad("value", "t_hot_below_t_cold", case(conductivity("").replacen("t_hot = 400.0", "t_hot = 200.0", 1)), &["test.t_hot"]),
        bad("value", "line_t_hot_equals_t_cold", case(line_conductivity("").replacen("t_hot = 400.0", "t_hot = 300.0", 1)), &["test.t_hot", "t_cold"]),
        bad("value", "strain_rate_without_duration", case(conductivity("strain_rate = 10.0\n")), &["test.duration", "strain_rate"]),
        bad("value", "line_strain_rate_without_duration", case(line_conductivity("strain_rate = 10.0\n")), &["test.duration", "strain_rate"]),
        bad("value", "duration_without_strain_rate", case(line_conductivity("duration = 1e-3\n")), &["test.strain_rate", "duration"]),
        bad("value", "strain_rate_nan", case(line_conductivity("strain_rate = nan\nduration = 1e-3\n")), &["test.strain_rate", "finite"]),
        bad("value", "strain_rate_zero", case(conductivity("strain_rate = 0.0\nduration = 1e-3\n")), &["test.strain_rate", "non-zero"]),
        bad("value", "duration_negative", case(line_conductivity("strain_rate = 10.0\nduration = -1e-3\n")), &["test.duration"]),
        bad("value", "strain_rate_compresses_to_zero", case(line_conductivity("strain_rate = -2000.0\nduration = 1e-3\n")), &["test.duration", "zero length"]),
        bad("value", "strain_rate_with_applied_strain", case(line_conductivity("strain_rate = 10.0\nduration = 1e-3\napplied_strain = 0.01\n")), &["test.strain_rate", "applied_strain"]),
        bad("value", "applied_compaction_negative", case(conductivity("applied_compaction = -0.1\n")), &["test.applied_compaction", "[0, 1)"]),
        bad("value", "applied_compaction_one", case(line_conductivity("applied_compaction = 1.0\n")), &["test.applied_compaction", "[0, 1)"]),
        bad("value", "applied_compaction_nan", case(line_conductivity("applied_compaction = nan\n")), &["test.applied_compaction"]),
        bad("value", "strain_rate_with_applied_compaction", case(line_conductivity("strain_rate = 10.0\nduration = 1e-3\napplied_compaction = 0.05\n")), &["test.strain_rate", "applied_compaction"]),
        bad("value", "strain_rate_with_method", case(conductivity("strain_rate = 10.0\nduration = 1e-3\nmethod = \"explicit\"\n")), &["test.method", "remove method"]),
        bad("value", "implicit_timestep_negative", case(line_conductivity("method = \"implicit\"\ntimestep = -1.0\n")), &["test.timestep"]),
        bad("value", "implicit_timestep_nan", case(line_conductivity("method = \"implicit\"\ntimestep = nan\n")), &["test.timestep"]),
        bad("value", "timestep_with_direct", case(line_conductivity("timestep = 1e-3\n")), &["test.timestep", "implicit"]),
        bad("value", "timestep_with_explicit", case(conductivity("method = \"explicit\"\ntimestep = 1e-3\n")), &["test.timestep", "heat.timestep"]),
        bad("value", "line_contact_conductance_negative", case(line_conductivity("contact_conductance = -1.0\n")), &["test.contact_conductance"]),
        bad("value", "line_unknown_key", case(line_conductivity("strain_rat = 10.0\n")), &["test.strain_rat"]),
        bad("value", "line_unknown_method", case(line_conductivity("method = \"implict\"\n")), &["test.method"]),
        bad("value", "strained_heat_capacity_missing", case(line_conductivity("strain_rate = 10.0\nduration = 1e-3\n")), &["heat_capacity", "strain_rate"]),
        bad("value", "material_missing", case(base("material = \"IM7\"", "material = \"T300\"")), &["geometry.material", "T300"]),
        // Memory: refused before anything is allocated.
        bad("memory", "segments", case(base("segments = 20", "segments = 1000000000")), &["geometry.segments", "GB", "available"]),
        bad("memory", "yarn_fibers", case(yarn("").replacen("fibers = 7", "fibers = 1000000000", 1)), &["geometry.fibers", "GB"]),
        bad("memory", "yarn_segment_length", case(yarn("").replacen("segment_length = 2.0e-5", "segment_length = 1e-15", 1)), &["geometry.segment_length", "GB"]),
        bad("memory", "sphere_spacing", case(particle("kind = \"tension\"\nstrain = 0.01") + "[particle]\nsphere_spacing = 1e-12\n"), &["particle.sphere_spacing", "GB"]),
        bad("memory", "heat_spacing", case(conductivity("[heat]\nspacing = 1e-15\n")), &["heat.spacing", "GB"]),
        bad("memory", "capstan_segments", capstan_input("arc_segments = 20", "arc_segments = 1000000000"), &["test.arc_segments", "GB"]),
        bad("memory", "bench_heat", args(&["bench", "heat", "--spheres", "10000000000"]), &["--spheres", "GB"]),
        bad("memory", "bench_line", args(&["bench", "line", "--fibers", "100000", "--segments", "100000"]), &["--segments", "GB"]),
        bad("memory", "bench_particle", args(&["bench", "particle", "--particles", "10000000000"]), &["--particles", "GB"]),
        bad("memory", "bench_yarn", args(&["bench", "yarn", "--fibers", "1000000000"]), &["geometry.fibers", "GB"]),
        // Zero loads.
        bad("zero load", "tension_strain", case(test("kind = \"tension\"\nstrain = 0.0")), &["test.strain", "non-zero"]),
        bad("zero load", "torsion_twist", case(test("kind = \"torsion\"\ntwist = 0.0")), &["test.twist", "non-zero"]),
        bad("zero load", "cantilever_tip_force", case(base("tip_force = 1e-6", "tip_force = 0.0")), &["test.tip_force", "non-zero"]),
        bad("zero load", "bending_deflection", case(test("kind = \"three_point_bending\"\ndeflection = 0.0")), &["test.deflection", "non-zero"]),
        bad("zero load", "yarn_strain", case(yarn("").replacen("strain = 0.001", "strain = 0.0", 1)), &["test.strain", "non-zero"]),
        bad("zero load", "particle_tension", case(particle("kind = \"tension\"\nstrain = 0.0")), &["test.strain", "non-zero"]),
        bad("zero load", "capstan_pull", capstan_input("pull = 4.0e-5", "pull = 0.0"), &["test.pull"]),
        bad("zero load", "contact_press_approach", case(test("kind = \"contact_press\"\ncrossing_angle = 1.0\napproach = 0.0") + "[contact]\n"), &["test.approach"]),
        // Tables given but not used by the study.
        bad("unused table", "damage_particle", case(particle("kind = \"tension\"\nstrain = 0.01") + "[damage]\nlaw = \"critical_force\"\n"), &["[damage]", "representation = \"line\""]),
        bad("unused table", "obstacle_particle", case(particle("kind = \"tension\"\nstrain = 0.01") + "[[obstacle]]\n[obstacle.shape]\nkind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n"), &["[[obstacle]]"]),
        bad("unused table", "particle_line", case(BASE.to_string() + "[particle]\nsphere_spacing = 1e-5\n"), &["[particle]", "representation = \"particle\""]),
        bad("unused table", "line_particle", case(particle("kind = \"tension\"\nstrain = 0.01") + "[line]\nmax_iterations = 10\n"), &["[line]", "representation = \"line\""]),
        bad("unused table", "contact_cantilever", case(BASE.to_string() + "[contact]\n"), &["[contact]", "cantilever"]),
        bad("unused table", "heat_line", case(BASE.to_string() + "[heat]\nspacing = 1e-5\n"), &["[heat]", "conductivity"]),
        bad("unused table", "damage_torsion", case(test("kind = \"torsion\"\ntwist = 0.1") + "[damage]\nlaw = \"critical_force\"\n"), &["[damage]", "torsion"]),
        bad("unused table", "damage_cantilever", case(BASE.to_string() + "[damage]\nlaw = \"critical_force\"\n"), &["[damage]", "cantilever"]),
        bad("unused table", "particle_conductivity", case(conductivity("[particle]\nsphere_spacing = 1e-5\n")), &["[particle]", "conductivity"]),
        bad("unused table", "heat_line_conductivity", case(line_conductivity("[heat]\nspacing = 1e-5\n")), &["[heat]", "representation = \"particle\""]),
        bad("unused table", "contact_particle_conductivity", case(conductivity("[contact]\n")), &["[contact]", "representation = \"line\""]),
        bad("unused table", "particle_line_conductivity", case(line_conductivity("[particle]\nsphere_spacing = 1e-5\n")), &["[particle]", "representation = \"particle\""]),
        bad("unused table", "obstacle_yarn", case(yarn("[[obstacle]]\n[obstacle.shape]\nkind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n")), &["[[obstacle]]", "yarn_tension"]),
        // Absurd inputs and converged states that are not physical.
        bad("absurd", "cantilever_huge_force", case(base("tip_force = 1e-6", huge_tip_force)), &["test.tip_force", "not physical", "axial strain"]),
        bad("absurd", "tension_strain_1e5", case(test("kind = \"tension\"\nstrain = 1e5")), &["test.strain"]),
        bad("absurd", "coordinates_1e300", fiber_file(r#"{"points": [[0,0,0],[1e300,0,0]], "radius": 2.6e-6, "material": "IM7"}"#), &["fibers[0].points", "point 1"]),
        bad("absurd", "slender_fiber", case(base("radius = 2.6e-6", "radius = 1e-15")), &["geometry.radius", "length / radius"]),
        bad("absurd", "capstan_not_sliding", capstan_input("pull = 4.0e-5", "pull = 1e-12"), &["did not slide", "test.pull"]),
        // Missing and unreadable files.
        bad("missing file", "run_case", args(&["run", "{dir}/nosuch.toml", "--out", "{out}"]), &["nosuch.toml", "cannot read"]),
        bad("missing file", "fiber_file", case(geometry("kind = \"file\"\npath = \"nosuch.json\"")), &["geometry.path", "nosuch.json"]),
        bad("missing file", "fiber_file_malformed", Input::CaseWith(geometry("kind = \"file\"\npath = \"fibers.json\""), vec![("fibers.json", "{\"fibers\": [".into())]), &["geometry.path", "malformed"]),
        bad("missing file", "zero_length_segment", fiber_file(r#"{"points": [[0,0,0],[1e-4,0,0],[1e-4,0,0],[2e-4,0,0]], "radius": 2.6e-6, "material": "IM7"}"#), &["geometry.fibers[0].points", "zero length"]),
        bad("missing file", "validate_case", args(&["validate", "{dir}/nosuch.toml"]), &["nosuch.toml", "cannot read"]),
        bad("missing file", "validate_dir", args(&["validate", "--dir", "{dir}/nosuch"]), &["nosuch", "cannot read"]),
        bad("missing file", "plot_folder", args(&["plot", "{dir}/nosuch"]), &["history.csv", "cannot read"]),
        bad("missing file", "export_unwritable", args(&["export-lammps", "{case}", "{case}/deck"]), &["deck"]),
        bad("missing file", "run_out_unwritable", args(&["run", "{case}", "--out", "{case}/out"]), &["cannot"]),
        bad("missing file", "generate_unwritable", args(&["generate", "{case}", "--out", "{case}/fibers.json"]), &["cannot write"]),
        // Command-line arguments.
        bad("cli", "sweep_quantity", args(&["sweep", "{case}", "--set", "test.steps=2", "--quantity", "nosuch"]), &["nosuch", "tip_deflection_m"]),
        bad("cli", "sweep_unknown_key", args(&["sweep", "{case}", "--set", "test.nosuch=1", "--quantity", "tip_deflection_m"]), &["test.nosuch"]),
        bad("cli", "sweep_unknown_table", args(&["sweep", "{case}", "--set", "nosuch.key=1", "--quantity", "tip_deflection_m"]), &["nosuch"]),
        bad("cli", "sweep_no_equals", args(&["sweep", "{case}", "--set", "test.steps", "--quantity", "tip_deflection_m"]), &["--set"]),
        bad("cli", "sweep_bad_value", args(&["sweep", "{case}", "--set", "geometry.segments=-3", "--quantity", "tip_deflection_m"]), &["geometry.segments"]),
        bad("cli", "bench_particle_zero", args(&["bench", "particle", "--particles", "0"]), &["--particles"]),
        bad("cli", "bench_heat_small", args(&["bench", "heat", "--spheres", "2"]), &["3 spheres"]),
        bad("cli", "bench_heat_not_a_number", args(&["bench", "heat", "--spheres", "abc"]), &["--spheres"]),
        bad("cli", "bench_line_zero", args(&["bench", "line", "--fibers", "0"]), &["--fibers"]),
        bad("cli", "bench_line_negative", args(&["bench", "line", "--segments=-5"]), &["--segments"]),
        bad("cli", "bench_yarn_packing", args(&["bench", "yarn", "--fibers", "7", "--packing", "0.95"]), &["packing"]),
        bad("cli", "bench_yarn_strain_nan", args(&["bench", "yarn", "--fibers", "7", "--segments", "10", "--strain", "NaN"]), &["strain"]),
        // Weaves (`[geometry] kind = "weave"`).
        bad("weave", "weave_unknown_key", case(weave("lumped_fibers = 3", "lumped_fibers = 3\nwarp_yarn = 2")), &["geometry", "warp_yarn"]),
        bad("weave", "weave_spacing_nan", case(weave("warp_spacing = 1.0e-4", "warp_spacing = nan")), &["geometry.warp_spacing", "finite"]),
        bad("weave", "weave_spacing_negative", case(weave("weft_spacing = 1.0e-4", "weft_spacing = -1.0e-4")), &["geometry.weft_spacing", "> 0"]),
        bad("weave", "weave_yarn_too_wide", case(weave("yarn_width = 6.0e-5", "yarn_width = 1.2e-4")), &["geometry.yarn_width", "wider than", "≤"]),
        bad("weave", "weave_yarn_too_thick", case(weave("yarn_height = 2.0e-5", "yarn_height = 7.0e-5")), &["geometry.yarn_height", "yarn_width"]),
        bad("weave", "weave_pattern_ragged", case(weave("pattern = \"plain\"", "pattern = [[1, 0], [0]]")), &["geometry.pattern", "not rectangular", "same length"]),
        bad("weave", "weave_pattern_not_binary", case(weave("pattern = \"plain\"", "pattern = [[1, 2], [0, 1]]")), &["geometry.pattern", "holds 2", "0 (weft over warp)"]),
        bad("weave", "weave_pattern_unknown", case(weave("pattern = \"plain\"", "pattern = \"hopsack\"")), &["geometry.pattern", "hopsack", "plain"]),
        bad("weave", "weave_twill_on_plain", case(weave("pattern = \"plain\"", "pattern = \"plain\"\ntwill = [2, 1]")), &["geometry.twill", "pattern = \"twill\""]),
        bad("weave", "weave_satin_step", case(weave("pattern = \"plain\"", "pattern = \"satin\"\nsatin_step = 5")), &["geometry.satin_step", "coprime"]),
        bad("weave", "weave_repeats", case(weave("weft_yarns = 2", "weft_yarns = 3")), &["geometry.weft_yarns", "multiple"]),
        bad("weave", "weave_both_yarn_models", case(weave("lumped_fibers = 3", "lumped_fibers = 3\nfibers_per_yarn = 7\nradius = 2.6e-6")), &["geometry.lumped_fibers", "not both"]),
        bad("weave", "weave_no_yarn_model", case(weave("lumped_fibers = 3", "")), &["geometry.fibers_per_yarn", "lumped_fibers"]),
        bad("weave", "weave_lenticular_explicit", case(weave("lumped_fibers = 3", "fibers_per_yarn = 7\nradius = 2.6e-6\nsection = \"lenticular\"")), &["geometry.section", "lumped_fibers"]),
        bad("weave", "weave_too_many_fibers", case(weave("lumped_fibers = 3", "fibers_per_yarn = 200\nradius = 2.6e-6")), &["geometry.fibers_per_yarn", "packing fraction"]),
        bad("weave", "weave_defect_index", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"missing_pick\"\nweft = 2")), &["geometry.defect[0].weft", "out of range", "0..=1"]),
        bad("weave", "weave_defect_kind", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"hole\"")), &["geometry", "hole", "missing_pick"]),
        bad("weave", "weave_defect_gap_outside", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"broken_warp\"\nwarp = 0\nposition = 1.0e-5\ngap = 5.0e-5")), &["geometry.defect[0].position", "inside the yarn"]),
        bad("weave", "weave_defect_negative", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\naxis = \"x\"\nposition = 1.0e-4\nwidth = -1.0e-4\namplitude = 1.0e-6")), &["geometry.defect[0].width", "> 0"]),
        bad("weave", "weave_defect_wrinkle_folds", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\naxis = \"x\"\nposition = 1.0e-4\nwidth = 1.0e-4\namplitude = 3.0e-5")), &["geometry.defect[0].amplitude", "folds", "lower the amplitude below"]),
        bad("weave", "weave_wide_yarns_interpenetrate", case(weave("yarn_width = 6.0e-5", "yarn_width = 9.0e-5").replacen("lumped_fibers = 3", "fibers_per_yarn = 19\nradius = 2.6e-6", 1)), &["geometry", "overlap", "2s/π", "yarn_width"]),
        // 3-D weaves (`[geometry] kind = "weave3d"`).
        bad("weave", "weave3d_no_layers", case(weave3d("layers = 2", "layers = 0")), &["geometry.layers", "at least 2", "kind = \"weave\""]),
        bad("weave", "weave3d_unknown_architecture", case(weave3d("\"orthogonal\"", "\"triaxial\"")), &["geometry", "triaxial", "orthogonal", "layer_to_layer", "angle_interlock"]),
        bad("weave", "weave3d_binder_cannot_fit", case(weave3d("weft_spacing = 1.6e-4", "weft_spacing = 1.0e-4")), &["geometry.weft_spacing", "binder cannot fit", "raise weft_spacing above"]),
        bad("weave", "weave3d_pattern_key", case(weave3d("layers = 2", "layers = 2\npattern = \"plain\"")), &["geometry.pattern", "architecture", "remove it"]),
        bad("weave", "weave3d_period", case(weave3d("weft_yarns = 2", "weft_yarns = 3")), &["geometry.weft_yarns", "multiple of 2"]),
        bad("weave", "weave3d_unknown_key", case(weave3d("layers = 2", "layers = 2\nlayer = 3")), &["geometry", "layer"]),
        bad("weave", "weave3d_defect_unknown_kind", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"hole\"")), &["geometry.defect[0]", "hole", "wrinkle", "pulled_in_filling"]),
        bad("weave", "weave3d_defect_wrinkle_folds", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\naxis = \"x\"\nposition = 1.6e-4\nwidth = 1.0e-4\namplitude = 2.0e-5")), &["geometry.defect[0].amplitude", "folds", "centre of curvature", "widen width"]),
        bad("weave", "weave3d_defect_wrinkle_outside", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\naxis = \"y\"\nposition = 1.0e-2\nwidth = 1.0e-4\namplitude = 1.0e-6")), &["geometry.defect[0].position", "outside the cell", "move position"]),
        bad("weave", "weave3d_defect_wrinkle_zero", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\naxis = \"x\"\nposition = 1.6e-4\nwidth = 1.0e-4\namplitude = 0.0")), &["geometry.defect[0].amplitude", "not be 0"]),
        bad("weave", "weave3d_defect_wrinkle_no_axis", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"wrinkle\"\nposition = 1.6e-4\nwidth = 1.0e-4\namplitude = 1.0e-6")), &["geometry.defect[0]", "axis"]),
        bad("weave", "weave3d_defect_pull_too_long", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"pulled_in_filling\"\nweft = 0\nlayer = 0\npull_length = 4.0e-4")), &["geometry.defect[0].pull_length", "not shorter than the weft", "missing_pick"]),
        bad("weave", "weave3d_defect_pull_negative", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"pulled_in_filling\"\nweft = 0\nlayer = 0\npull_length = -1.0e-5")), &["geometry.defect[0].pull_length", "> 0"]),
        bad("weave", "weave3d_defect_pull_layer_range", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"pulled_in_filling\"\nweft = 0\nlayer = 2\npull_length = 1.0e-4")), &["geometry.defect[0].layer", "out of range", "2 weft layers", "0..=1"]),
        bad("weave", "weave3d_defect_pull_weft_range", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"pulled_in_filling\"\nweft = 2\nlayer = 0\npull_length = 1.0e-4")), &["geometry.defect[0].weft", "out of range", "2 weft columns", "0..=1"]),
        bad("weave", "weave3d_defect_pull_no_layer", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"pulled_in_filling\"\nweft = 0\npull_length = 1.0e-4")), &["geometry.defect[0]", "layer"]),
        bad("weave", "weave3d_defect_unknown_key", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"missing_pick\"\nweft = 0\nlayer = 0\nyarn = 1")), &["geometry.defect[0]", "yarn"]),
        bad("weave", "weave3d_defect_layer_range", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"missing_pick\"\nweft = 0\nlayer = 2")), &["geometry.defect[0].layer", "out of range", "2 weft layers", "0..=1"]),
        bad("weave", "weave3d_defect_layer_or_binder", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"broken_warp\"\nwarp = 0\nlayer = 0\nbinder = 0\nposition = 1.0e-4\ngap = 2.0e-5")), &["geometry.defect[0].layer", "binder", "not both"]),
        bad("weave", "weave3d_defect_gap_outside", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"broken_fill\"\nweft = 1\nlayer = 0\nposition = 3.9e-4\ngap = 2.0e-5")), &["geometry.defect[0].position", "inside the yarn"]),
        bad("weave", "weave3d_defect_weft_waviness_too_large", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"weft\"\namplitude = 4.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].amplitude", "binder's transit", "folding", "lower the amplitude"]),
        bad("weave", "weave3d_defect_waviness_too_large", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"warp\"\namplitude = 4.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].amplitude", "binder column", "warp_spacing − yarn_width"]),
        bad("weave", "weave3d_defect_binder_waviness_layer", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"warp\"\nbinder = 0\nlayer = 0\namplitude = 1.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].layer", "binder", "not both"]),
        bad("weave", "weave3d_defect_binder_waviness_weft", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"weft\"\nbinder = 0\namplitude = 1.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].binder", "direction = \"warp\""]),
        bad("weave", "weave3d_defect_binder_waviness_range", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"warp\"\nbinder = 1\namplitude = 1.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].binder", "out of range", "binders per column"]),
        bad("weave", "weave3d_defect_binder_waviness_too_large", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"warp\"\nbinder = 0\namplitude = 4.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].amplitude", "binder into the stuffer column", "warp_spacing − yarn_width"]),
        bad("weave", "weave3d_defect_ply_range", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"separation\"\nply = 2\ngap = 1.0e-5\naxis = \"x\"\nposition = 1.0e-4\nwidth = 2.0e-4")), &["geometry.defect[0].ply", "out of range", "0..=1"]),
        bad("weave", "weave3d_defect_region_empty", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"separation\"\nply = 0\ngap = 1.0e-5\naxis = \"x\"\nposition = 1.0e-2\nwidth = 2.0e-4")), &["geometry.defect[0].position", "no yarn", "widen width"]),
        bad("weave", "weave3d_defect_gap_nan", case(weave3d("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"separation\"\nply = 0\ngap = nan\naxis = \"x\"\nposition = 1.0e-4\nwidth = 2.0e-4")), &["geometry.defect[0].gap", "finite"]),
        bad("weave", "weave_waviness_too_large", case(weave("lumped_fibers = 3", "lumped_fibers = 3\n[[geometry.defect]]\nkind = \"waviness\"\ndirection = \"warp\"\namplitude = 8.0e-5\nwavelength = 2.0e-4")), &["geometry.defect[0].amplitude", "half the spacing"]),
        // Resin networks (`[geometry] kind = "resin_network"`): particles, not fibers.
        bad("resin", "resin_line_representation", case(resin("\"particle\"", "\"line\"")), &["representation", "resin_network", "representation = \"particle\""]),
        bad("resin", "resin_fiber_test", case(resin("", "")), &["test.kind", "cantilever", "runs on fibers", "particle network"]),
        bad("resin", "resin_porosity_without_pore_radius", case(resin("bonding_radius = 7.5e-6", "bonding_radius = 7.5e-6\nporosity = 0.1")), &["geometry.pore_radius", "porosity"]),
        bad("resin", "resin_bonding_radius_below_diameter", case(resin("bonding_radius = 7.5e-6", "bonding_radius = 2.0e-6")), &["geometry.bonding_radius", "diameter"]),
        bad("resin", "resin_negative_pressure", case(resin("pressure = 1.0e5", "pressure = -1.0e5")), &["geometry.pressure", "> 0"]),
        bad("resin", "resin_few_particles", case(resin("particles = 60", "particles = 10")), &["geometry.particles", "at least 50"]),
        bad("resin", "resin_unknown_material", case(resin("material = \"phenolic\"\npressure", "material = \"epoxy\"\npressure")), &["geometry.material", "epoxy", "[[material]]"]),
        bad("resin", "resin_poisson_ratio", case(resin("material = \"phenolic\"\npressure", "material = \"IM7\"\npressure")), &["geometry.material", "Poisson ratio", "shear_modulus"]),
        bad("resin", "resin_box_too_small", case(resin("bonding_radius = 7.5e-6", "bonding_radius = 1.2e-5")), &["geometry.particles", "too small", "bonding_radius"]),
        bad("resin", "resin_unknown_key", case(resin("particles = 60", "particles = 60\nbond_radius = 1e-6")), &["geometry", "bond_radius"]),
        // compare: a case that cannot run as one representation says which and why.
        bad("compare", "compare_damage", compare(test("kind = \"tension\"\nstrain = 0.01") + "[damage]\nlaw = \"critical_force\"\n"), &["[damage]", "no particle counterpart", "remove it"]),
        bad("compare", "compare_capstan", compare(capstan("steps = 4", "steps = 4")), &["cannot run as representation = \"particle\"", "capstan"]),
        bad("compare", "compare_yarn_lateral_load", compare(yarn("").replacen("steps = 1", "steps = 1\nlateral_load = 1.0", 1)), &["cannot run as representation = \"particle\"", "test.lateral_load", "representation = \"line\" only"]),
        bad("compare", "compare_yarn_broken", compare(yarn("").replacen("segment_length", "breaks_per_fiber = 2\nbreak_count = \"fixed\"\nsegment_length", 1)), &["cannot run as representation = \"particle\"", "reach neither end"]),
        bad("compare", "compare_yarn_spring_bonds", compare(yarn("[particle]\nbond_model = \"spring\"\n")), &["cannot run as representation = \"particle\"", "bond_model"]),
        bad("compare", "compare_malformed", compare(base("[test]", "[test")), &["malformed"]),
        bad("compare", "compare_unknown_key", compare(base("steps = 4", "steps = 4\ntip_forse = 2.0")), &["representation = \"line\"", "test.tip_forse"]),
        bad("missing file", "compare_case", args(&["compare", "{dir}/nosuch.toml", "--out", "{out}"]), &["nosuch.toml", "cannot read"]),
        bad("missing file", "compare_out_unwritable", args(&["compare", "{case}", "--out", "{case}/out"]), &["cannot"]),
        Bad {
            expect: Expect::Warning,
            ..bad("cli", "bench_particle_threads", args(&["bench", "particle", "--particles", "200", "--steps", "2", "--threads", "100000"]), &["--threads", "available"])
        },
    ]
}

fn capstan_input(from: &str, to: &str) -> Input {
    case(capstan(from, to))
}

/// Whether `text` holds a non-finite number as written by Rust or JSON writers.
fn has_non_finite(text: &str) -> bool {
    ["NaN", "nan", "inf"].iter().any(|w| text.contains(w))
}

/// Runs one bad input; returns what is wrong with its handling (empty: handled well).
fn check(bad: &Bad, root: &Path) -> Vec<String> {
    let dir = root.join(bad.name);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("case.toml");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "previous").unwrap();
    let fill = |a: &str| {
        a.replace("{case}", &case_path.display().to_string())
            .replace("{dir}", &dir.display().to_string())
            .replace("{out}", &out.display().to_string())
    };
    let (arguments, names_case): (Vec<String>, bool) = match &bad.input {
        Input::Compare(text) => {
            std::fs::write(&case_path, text).unwrap();
            (
                fill("compare {case} --out {out}")
                    .split(' ')
                    .map(String::from)
                    .collect(),
                true,
            )
        }
        Input::Case(text) | Input::CaseWith(text, _) => {
            std::fs::write(&case_path, text).unwrap();
            if let Input::CaseWith(_, files) = &bad.input {
                for (name, contents) in files {
                    std::fs::write(dir.join(name), contents).unwrap();
                }
            }
            (
                fill("run {case} --out {out}")
                    .split(' ')
                    .map(String::from)
                    .collect(),
                true,
            )
        }
        Input::Args(a) => {
            std::fs::write(&case_path, BASE).unwrap();
            (a.iter().map(|s| fill(s)).collect(), false)
        }
    };
    let (stdout_path, stderr_path) = (dir.join("stdout.txt"), dir.join("stderr.txt"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(&arguments)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&stdout_path).unwrap())
        .stderr(std::fs::File::create(&stderr_path).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = std::fs::read_to_string(&stdout_path).unwrap_or_default();
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    let mut problems = Vec::new();
    match status {
        None => problems.push(format!("no answer within {TIME_LIMIT:?} (a hang)")),
        Some(s) if bad.expect == Expect::Error && s.success() => {
            problems.push("exit code 0, expected an error".into())
        }
        Some(s) if bad.expect == Expect::Warning && !s.success() => {
            problems.push(format!("exit {s}, expected success with a warning"))
        }
        Some(_) => {}
    }
    if stderr.contains("panicked") || stderr.contains("memory allocation") {
        problems.push("panicked or aborted".into());
    }
    if names_case && !stderr.contains(&case_path.display().to_string()) {
        problems.push("the error does not name the case file".into());
    }
    for w in &bad.words {
        if !stderr.contains(w) {
            problems.push(format!("stderr does not mention `{w}`"));
        }
    }
    if has_non_finite(&stdout) {
        problems.push("stdout holds a NaN or inf".into());
    }
    // The output folder: the earlier summary untouched, nothing else written into it.
    let files: Vec<PathBuf> = std::fs::read_dir(&out)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    if std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .as_deref()
        != Some("previous")
    {
        problems.push("the earlier summary.json was overwritten".into());
    }
    for file in &files {
        if std::fs::read_to_string(file).is_ok_and(|t| has_non_finite(&t)) {
            problems.push(format!("{} holds a NaN or inf", file.display()));
        }
    }
    if files.len() != 1 {
        problems.push(format!("files written into the output folder: {files:?}"));
    }
    if !problems.is_empty() {
        problems.push(format!(
            "stderr: {}",
            stderr.trim().chars().take(600).collect::<String>()
        ));
    }
    problems
}

#[test]
fn every_bad_input_is_refused_clearly() {
    let root = std::env::temp_dir().join(format!("fibermech_bad_{}", std::process::id()));
    let all = inputs();
    assert!(all.len() >= 60, "only {} bad inputs", all.len());
    let mut names: Vec<&str> = all.iter().map(|b| b.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), all.len(), "input names must be unique");
    // Two at a time (the runs are short; most are refused before solving).
    let root = &root;
    let failures: Vec<String> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|w| {
                let part: Vec<&Bad> = all.iter().skip(w).step_by(2).collect();
                scope.spawn(move || {
                    part.into_iter()
                        .flat_map(|b| {
                            check(b, root)
                                .into_iter()
                                .map(|p| format!("[{}] {}: {p}", b.class, b.name))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let _ = std::fs::remove_dir_all(root);
    assert!(
        failures.is_empty(),
        "{} problems in {} bad inputs:\n{}",
        failures.len(),
        all.len(),
        failures.join("\n")
    );
}

#[test]
fn the_base_cases_run() {
    // The bases of the variants above are good input: each runs (so a refusal above is the
    // variant's doing).
    let root = std::env::temp_dir().join(format!("fibermech_good_{}", std::process::id()));
    let mut failures = Vec::new();
    for (name, text) in [
        ("cantilever", BASE.to_string()),
        ("particle", particle("kind = \"tension\"\nstrain = 0.01")),
        ("yarn", yarn("")),
        ("capstan", capstan("steps = 4", "steps = 4")),
        ("conductivity", conductivity("")),
        ("line_conductivity", line_conductivity("")),
    ] {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("case.toml"), &text).unwrap();
        let result = Command::new(env!("CARGO_BIN_EXE_fibermech"))
            .args(["run", "case.toml", "--out", "out"])
            .current_dir(&dir)
            .output()
            .unwrap();
        if !result.status.success() {
            failures.push(format!(
                "{name}: {}",
                String::from_utf8_lossy(&result.stderr)
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
