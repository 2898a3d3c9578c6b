//! The VTK files read back by VTK's own XML readers (Python `vtk` package): a two-fiber line
//! frame in ASCII and in binary, a particle frame's spheres and bonds, and the `.pvd`
//! collection listing them. `.ci/run` sets FIBERMECH_PYTHON to a venv with `vtk`; without it
//! the test fails under CI (CI set) and is skipped elsewhere.

use fibermech::bridge::output::frames::{line_frame, particle_frame, LineFrame, ParticleFrame};
use fibermech::bridge::output::vtk::{write_pvd, write_vtp, Encoding};
use serde_json::json;
use std::path::PathBuf;
use std::process::Command;

fn python() -> Option<String> {
    match std::env::var("FIBERMECH_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            assert!(
                std::env::var_os("CI").is_none(),
                "FIBERMECH_PYTHON is not set: .ci/run sets it to a Python with the vtk package"
            );
            println!("skipped: FIBERMECH_PYTHON not set");
            None
        }
    }
}

#[test]
fn vtk_reads_line_and_particle_frames_and_the_collection() {
    let Some(python) = python() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("vtk_reader");
    let _ = std::fs::remove_dir_all(&dir);

    // Two fibers: nodes 0-1-2-3 (3 segments) and 4-5 (1 segment).
    let positions: Vec<[f64; 3]> = vec![
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1e-3],
        [0.0, 0.0, 2e-3],
        [0.0, 0.0, 3e-3],
        [1e-4, 0.0, 0.0],
        [1e-4, 0.0, 1.5e-3],
    ];
    let displacement: Vec<[f64; 3]> = (0..6).map(|i| [0.0, 0.0, 1e-7 * i as f64]).collect();
    let nodal_force = vec![
        [0.0, 0.0, -0.125],
        [0.0; 3],
        [0.0; 3],
        [0.0, 0.0, 0.125],
        [0.0; 3],
        [0.0; 3],
    ];
    let segments = [[0, 1], [1, 2], [2, 3], [4, 5]];
    let strain = [1e-4, 1e-4, 1e-4, 0.0];
    let tension = [0.1, 0.2, 0.3, 0.0];
    let frame = LineFrame {
        positions: &positions,
        displacement: &displacement,
        nodal_force: &nodal_force,
        segments: &segments,
        axial_strain: &strain,
        tension_n: &tension,
        bending_moment_nm: &[0.0, 1e-9, 0.0, 0.0],
        twist_moment_nm: &[0.0; 4],
        damage: &[0.0, 0.0, 0.25, 1.0],
        broken: &[false, false, false, true],
        fiber_id: &[0, 0, 0, 1],
        yarn_id: None,
    };
    let line = line_frame(&frame).unwrap();
    write_vtp(&dir.join("line_0000.vtp"), &line, Encoding::Ascii).unwrap();
    write_vtp(&dir.join("line_0001.vtp"), &line, Encoding::Binary).unwrap();

    let spheres = [[0.0, 0.0, 0.0], [0.0, 0.0, 1e-3], [0.0, 0.0, 2e-3]];
    let velocity = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [0.0, 0.0, 1.0]];
    let particles = particle_frame(&ParticleFrame {
        positions: &spheres,
        radius: &[5e-4; 3],
        fiber_id: &[0, 0, 0],
        yarn_id: None,
        velocity: Some(&velocity),
        angular_velocity: Some(&[[0.0; 3]; 3]),
        temperature: None,
        bonds: &[[0, 1], [1, 2]],
        bond_force_n: &[0.75, 0.0],
        bond_broken: &[false, true],
    })
    .unwrap();
    write_vtp(
        &dir.join("spheres.vtp"),
        &particles.spheres,
        Encoding::Binary,
    )
    .unwrap();
    write_vtp(&dir.join("bonds.vtp"), &particles.bonds, Encoding::Ascii).unwrap();

    let pvd = dir.join("line.pvd");
    write_pvd(&pvd, &[(0.0, "line_0000.vtp"), (0.5, "line_0001.vtp")]).unwrap();
    let line_values = json!([
        {"data": "cell", "name": "tension_n", "tuple": 2, "value": [0.3]},
        {"data": "cell", "name": "broken", "tuple": 3, "value": [1.0]},
        {"data": "cell", "name": "fiber_id", "tuple": 3, "value": [1.0]},
        {"data": "point", "name": "displacement", "tuple": 5, "value": [0.0, 0.0, 5e-7]},
        {"data": "point", "name": "nodal_force", "tuple": 3, "value": [0.0, 0.0, 0.125]},
    ]);
    let line_spec = |file: &str, time: f64| {
        json!({"file": file, "time": time, "points": 6, "verts": 0, "lines": 4,
               "values": line_values})
    };
    run_reader(
        &python,
        &dir,
        "line",
        json!({"pvd": pvd, "frames": [line_spec("line_0000.vtp", 0.0), line_spec("line_0001.vtp", 0.5)]}),
    );

    let particle_pvd = dir.join("particles.pvd");
    write_pvd(&particle_pvd, &[(0.0, "spheres.vtp"), (1.0, "bonds.vtp")]).unwrap();
    run_reader(
        &python,
        &dir,
        "particles",
        json!({"pvd": particle_pvd, "frames": [
            {"file": "spheres.vtp", "time": 0.0, "points": 3, "verts": 3, "lines": 0, "values": [
                {"data": "point", "name": "velocity", "tuple": 2, "value": [0.0, 0.0, 1.0]},
                {"data": "point", "name": "bond_count", "tuple": 2, "value": [0.0]},
                {"data": "point", "name": "bond_count", "tuple": 1, "value": [1.0]},
                {"data": "point", "name": "radius", "tuple": 0, "value": [5e-4]},
            ]},
            {"file": "bonds.vtp", "time": 1.0, "points": 3, "verts": 0, "lines": 2, "values": [
                {"data": "cell", "name": "bond_force_n", "tuple": 0, "value": [0.75]},
                {"data": "cell", "name": "broken", "tuple": 1, "value": [1.0]},
            ]},
        ]}),
    );
}

/// Writes the spec, runs tests/vtk_reader.py on it, and fails with the script's message.
fn run_reader(python: &str, dir: &std::path::Path, name: &str, spec: serde_json::Value) {
    let spec_path = dir.join(format!("{name}_spec.json"));
    std::fs::write(&spec_path, spec.to_string()).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/vtk_reader.py");
    let out = Command::new(python)
        .arg(script)
        .arg(&spec_path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && stdout.trim_end().ends_with("ok"),
        "VTK reader on {name}: {}\nstdout: {stdout}\nstderr: {stderr}",
        out.status
    );
}

/// Runs `fibermech run CASE --out OUT --vtk [ENCODING]` and returns the summary.
fn run_with_frames(case: &str, out: &std::path::Path, encoding: &str) -> serde_json::Value {
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/").to_string() + case;
    let result = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args(["run", &case, "--out"])
        .arg(out)
        .args(["--vtk", encoding])
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "{case}: {}",
        String::from_utf8_lossy(&result.stderr)
    );
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Frames written by real runs, read back by VTK: a line tension (ASCII), a particle tension
/// (binary, and its LAMMPS dump), a fiber breaking in tension and a thermal chain, each checked
/// against the physics (E A ε, a broken segment, the series heat flow).
#[test]
fn vtk_reads_the_frames_of_runs() {
    let Some(python) = python() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("vtk_runs");
    let _ = std::fs::remove_dir_all(&dir);
    // IM7, r = 2.6 µm, L = 1 mm, ε = 0.01: N = E A ε.
    let tension = 276e9 * std::f64::consts::PI * 2.6e-6f64.powi(2) * 0.01;

    let line = dir.join("line");
    run_with_frames("line_tension_im7.toml", &line, "ascii");
    run_reader(
        &python,
        &dir,
        "line_run",
        json!({"pvd": line.join("vtk/line.pvd"), "pvd_frames": 11, "frames": [
            {"file": "line_0010.vtp", "time": 10.0, "points": 41, "verts": 0, "lines": 40, "values": [
                {"data": "cell", "name": "tension_n", "tuple": 0, "value": [tension], "tolerance": 1e-9},
                {"data": "cell", "name": "axial_strain", "reduce": "min", "value": [0.01], "tolerance": 1e-9},
                {"data": "point", "name": "displacement", "reduce": "max", "value": [1e-5, 0.0, 0.0], "tolerance": 1e-9},
                {"data": "cell", "name": "broken", "reduce": "max", "value": [0.0]},
            ]},
        ]}),
    );

    let particle = dir.join("particle");
    run_with_frames("particle_tension_im7.toml", &particle, "binary");
    let bonds_spec = json!({"file": "bonds_0005.vtp", "time": 5.0, "points": 41, "verts": 0, "lines": 40, "values": [
        {"data": "cell", "name": "bond_force_n", "reduce": "min", "value": [tension], "tolerance": 1e-6},
        {"data": "cell", "name": "bond_force_n", "reduce": "max", "value": [tension], "tolerance": 1e-6},
    ]});
    run_reader(
        &python,
        &dir,
        "particle_bonds",
        json!({"pvd": particle.join("vtk/bonds.pvd"), "pvd_frames": 6, "frames": [bonds_spec]}),
    );
    run_reader(
        &python,
        &dir,
        "particle_spheres",
        json!({"pvd": particle.join("vtk/spheres.pvd"), "pvd_frames": 6, "frames": [
            {"file": "spheres_0005.vtp", "time": 5.0, "points": 41, "verts": 41, "lines": 0, "values": [
                {"data": "point", "name": "radius", "reduce": "max", "value": [2.6e-6]},
                {"data": "point", "name": "bond_count", "reduce": "sum", "value": [80.0]},
            ]},
        ]}),
    );
    // The LAMMPS dump: six frames of 41 atoms, the chain stretched to L (1 + ε).
    let dump = std::fs::read_to_string(particle.join("atoms.dump")).unwrap();
    assert_eq!(dump.matches("ITEM: TIMESTEP").count(), 6);
    let last = dump.rsplit("ITEM: ATOMS").next().unwrap();
    let x: Vec<f64> = last
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(x.len(), 41);
    let span =
        x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        (span / 1.01e-3 - 1.0).abs() < 1e-9,
        "stretched chain spans {span} m"
    );

    let damage = dir.join("damage");
    run_with_frames("damage_tension_im7.toml", &damage, "binary");
    let frames = std::fs::read_dir(damage.join("vtk")).unwrap().count() - 1;
    let last = format!("line_{:04}.vtp", frames - 1);
    run_reader(
        &python,
        &dir,
        "damage_run",
        json!({"pvd": damage.join("vtk/line.pvd"), "pvd_frames": frames, "frames": [
            {"file": last, "time": (frames - 1) as f64, "points": 21, "verts": 0, "lines": 20, "values": [
                {"data": "cell", "name": "broken", "reduce": "max", "value": [1.0]},
                {"data": "cell", "name": "damage", "reduce": "max", "value": [1.0], "tolerance": 1e-6},
            ]},
        ]}),
    );

    let heat = dir.join("heat");
    let summary = run_with_frames("conductivity_single_chain_im7.toml", &heat, "binary");
    // Rods in series: every bond carries Q = k A ΔT / L between the held faces.
    let length = summary["length_m"].as_f64().unwrap();
    let q = 5.4 * std::f64::consts::PI * 2.6e-6f64.powi(2) * 100.0 / length;
    run_reader(
        &python,
        &dir,
        "heat_links",
        json!({"pvd": heat.join("vtk/links.pvd"), "pvd_frames": 1, "frames": [
            {"file": "links_0000.vtp", "time": 0.0, "points": summary["particles"], "verts": 0,
             "lines": summary["bonds"], "values": [
                {"data": "cell", "name": "heat_flow_w", "reduce": "min", "value": [q], "tolerance": 1e-9},
                {"data": "cell", "name": "heat_flow_w", "reduce": "max", "value": [q], "tolerance": 1e-9},
                {"data": "point", "name": "temperature", "reduce": "max", "value": [400.0]},
                {"data": "point", "name": "temperature", "reduce": "min", "value": [300.0]},
            ]},
        ]}),
    );
}

/// A weave's frames carry `yarn_id`: a particle frame of a 2 × 2 plain weave written by the
/// run recorder (spheres: point data; atoms.dump: a column) and a line frame with the yarn of
/// each segment (cell data), read back by VTK. Warps are yarns 0–1, wefts 2–3.
#[test]
fn vtk_reads_the_yarn_ids_of_a_weave() {
    use fibermech::bridge::convert::particle_model::build_chain_model;
    use fibermech::bridge::study::parse_case;
    use fibermech::bridge::study::record::{frame_settings, Recorder};
    let Some(python) = python() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("vtk_weave");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case = parse_case(
        r#"name = "weave_frames"
representation = "particle"
[[material]]
name = "IM7"
youngs_modulus = 276e9
shear_modulus = 16e9
density = 1780.0
conductivity = 5.4
heat_capacity = 700.0
[geometry]
kind = "weave"
pattern = "plain"
warp_yarns = 2
weft_yarns = 2
warp_spacing = 1.0e-4
weft_spacing = 1.0e-4
yarn_width = 6.0e-5
yarn_height = 2.0e-5
material = "IM7"
lumped_fibers = 2
[particle]
sphere_spacing = 1.0e-5
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
contact_conductance = 1.0e5
strain_rate = 1.0
duration = 1.0e-6
"#,
        &dir.join("case.toml"),
    )
    .unwrap();
    let yarns = case.weave().unwrap().yarn_of_fiber.clone();
    assert_eq!(yarns, [0, 0, 1, 1, 2, 2, 3, 3]);
    let model = build_chain_model(&case.material, &case.particle, case.fibers(), false).unwrap();
    fn quiet(_: fibermech::bridge::study::record::Phase, _: usize, _: usize) {}
    let mut recorder = Recorder::new(&quiet, Some(frame_settings(&dir, false, Some(&yarns))));
    recorder.particles(&model.system).unwrap();
    let n = model.system.particles.len();
    // The last sphere is on the last weft (yarn 3), the first on the first warp (yarn 0).
    run_reader(
        &python,
        &dir,
        "weave_spheres",
        json!({"pvd": dir.join("vtk/spheres.pvd"), "frames": [
            {"file": "spheres_0000.vtp", "time": 0.0, "points": n, "verts": n, "lines": 0, "values": [
                {"data": "point", "name": "yarn_id", "tuple": 0, "value": [0.0]},
                {"data": "point", "name": "yarn_id", "tuple": n - 1, "value": [3.0]},
                {"data": "point", "name": "yarn_id", "reduce": "max", "value": [3.0]},
            ]},
        ]}),
    );
    let dump = std::fs::read_to_string(dir.join("atoms.dump")).unwrap();
    assert!(
        dump.contains("ITEM: ATOMS id type x y z radius vx vy vz yarn_id\n"),
        "{}",
        &dump[..400.min(dump.len())]
    );

    // A line frame of the same fibers: one cell per segment, its fiber's yarn.
    let fibers = &case.fibers().fibers;
    let mut positions = Vec::new();
    let mut segments = Vec::new();
    let mut yarn_id = Vec::new();
    let mut fiber_id = Vec::new();
    for (f, fiber) in fibers.iter().enumerate() {
        let start = positions.len();
        positions.extend_from_slice(&fiber.points);
        for k in 0..fiber.points.len() - 1 {
            segments.push([start + k, start + k + 1]);
            yarn_id.push(yarns[f]);
            fiber_id.push(f);
        }
    }
    let (nodes, cells) = (positions.len(), segments.len());
    let zeros3 = vec![[0.0; 3]; nodes];
    let zeros = vec![0.0; cells];
    let frame = line_frame(&LineFrame {
        positions: &positions,
        displacement: &zeros3,
        nodal_force: &zeros3,
        segments: &segments,
        axial_strain: &zeros,
        tension_n: &zeros,
        bending_moment_nm: &zeros,
        twist_moment_nm: &zeros,
        damage: &zeros,
        broken: &vec![false; cells],
        fiber_id: &fiber_id,
        yarn_id: Some(&yarn_id),
    })
    .unwrap();
    write_vtp(&dir.join("line_0000.vtp"), &frame, Encoding::Binary).unwrap();
    write_pvd(&dir.join("line.pvd"), &[(0.0, "line_0000.vtp")]).unwrap();
    run_reader(
        &python,
        &dir,
        "weave_line",
        json!({"pvd": dir.join("line.pvd"), "frames": [
            {"file": "line_0000.vtp", "time": 0.0, "points": nodes, "verts": 0, "lines": cells, "values": [
                {"data": "cell", "name": "yarn_id", "tuple": 0, "value": [0.0]},
                {"data": "cell", "name": "yarn_id", "tuple": cells - 1, "value": [3.0]},
                {"data": "cell", "name": "yarn_id", "reduce": "sum", "value": [yarn_id.iter().sum::<usize>() as f64]},
            ]},
        ]}),
    );
}

/// The frames of an ablation, read back by VTK: the loose tilted fiber of
/// `validation/ablation_tilted_fiber_im7.toml` leaves whole at step 4 (its 10 segments flagged
/// `ejected`, beside the anchored fiber's 10) and is gone from step 5 on.
#[test]
fn vtk_reads_the_frames_of_an_ablation() {
    let Some(python) = python() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("vtk_ablation");
    let _ = std::fs::remove_dir_all(&dir);
    let run = dir.join("run");
    let summary = run_with_frames("ablation_tilted_fiber_im7.toml", &run, "binary");
    assert_eq!(summary["pieces_ejected"], 1);
    let frame = |step: usize, lines: usize, ejected: f64| {
        json!({"file": format!("ablation_{step:04}.vtp"), "time": step as f64,
               "points": 2 * lines, "verts": 0, "lines": lines, "values": [
            {"data": "cell", "name": "ejected", "reduce": "sum", "value": [ejected]},
            {"data": "point", "name": "radius_m", "reduce": "max", "value": [2.6e-6]},
        ]})
    };
    run_reader(
        &python,
        &dir,
        "ablation_run",
        json!({"pvd": run.join("vtk/ablation.pvd"), "pvd_frames": 11, "frames": [
            frame(3, 20, 0.0), frame(4, 20, 10.0), frame(5, 10, 0.0),
        ]}),
    );
}
