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
