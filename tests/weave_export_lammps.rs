//! `export-lammps` of a weave: the deck of a 2 × 2 plain weave (one lumped fiber per yarn,
//! bpm/rotational bonds, Silbert granular contact between the yarns) runs in LAMMPS and its
//! first 200 velocity-Verlet steps match our particle backend's, atom by atom (positions to
//! 1e-6 of their travel, velocities to 1e-4 of the largest speed, forces to 1e-3 of the
//! largest force, kinetic energy to 1e-7) with the crossing yarns in contact. The weave is compressed through the
//! thickness and sheared in plane by an initial velocity field, so bonds stretch, bend and twist
//! and the contacts load and slide. Needs LAMMPS (`FIBERMECH_LMP`, set by .ci/run); fails
//! without it under CI.

use fibermech::bridge::convert::export_lammps::atom_tags;
use fibermech::bridge::convert::particle_model::build_chain_model;
use fibermech::bridge::study::parse_case;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

const CASE: &str = r#"name = "weave_export"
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
lumped_fibers = 1
[particle]
sphere_spacing = 1.0e-5
[particle.contact]
model = "hooke"
normal_damping = 1.0e5
friction = 0.3
[test]
kind = "conductivity"
t_hot = 400.0
t_cold = 300.0
contact_conductance = 1.0e5
strain_rate = 1.0
duration = 1.0e-6
"#;

/// Steps compared.
const STEPS: usize = 200;

/// The initial velocity field (m/s): through-thickness compression at 1.25e5 1/s (the
/// crossings, at z = ±a, approach at 2.5 m/s) and an in-plane rotation about the cell centre.
fn velocity(x: [f64; 3]) -> [f64; 3] {
    [
        2.5e4 * (x[1] - 1.0e-4),
        -2.5e4 * (x[0] - 1.0e-4),
        -1.25e5 * x[2],
    ]
}

/// The last frame of a LAMMPS atom dump: column names and rows keyed by atom id.
fn last_frame(path: &Path) -> (Vec<String>, BTreeMap<u64, Vec<f64>>) {
    let (columns, rows) = common::last_dump_frame(path, "ITEM: ATOMS");
    let rows = rows.into_iter().map(|row| (row[0] as u64, row)).collect();
    (columns, rows)
}

#[test]
fn exported_weave_deck_runs_the_same_first_steps_in_lammps() {
    let Some(lmp) = common::lammps() else { return };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("weave_export_lammps");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("case.toml");
    std::fs::write(&case_path, CASE).unwrap();
    let deck = dir.join("deck");
    let out = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args([
            "export-lammps",
            case_path.to_str().unwrap(),
            deck.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "export-lammps: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let script = std::fs::read_to_string(deck.join("in.fibermech.lmp")).unwrap();
    assert!(
        script.contains("pair_style gran/hooke/history ")
            && script.contains(" 3e-1 1 limit_damping")
            && script.contains("special_bonds lj 0 0 0 coul 1 1 1"),
        "{script}"
    );

    // Our particle backend on the same model, and once more without the contacts (to show
    // that they matter in the compared state).
    let case = parse_case(CASE, &case_path).unwrap();
    let run = |with_contacts: bool| {
        let model =
            build_chain_model(&case.material, &case.particle, case.fibers(), false).unwrap();
        let mut sys = model.system;
        if !with_contacts {
            sys.contacts = None;
        }
        let positions = sys.particles.position.clone();
        for (v, x) in sys.particles.velocity.iter_mut().zip(&positions) {
            *v = velocity(*x);
        }
        sys.setup();
        let mut contacts = 0;
        for _ in 0..STEPS {
            sys.verlet_step();
            contacts = contacts.max(sys.active_contacts());
        }
        (sys, contacts)
    };
    let (sys, contacts) = run(true);
    let (frictionless, _) = run(false);
    let final_contacts = sys.active_contacts();
    assert!(final_contacts >= 2, "{final_contacts} contacts at the end");

    // LAMMPS: the same velocities, integrator and time step, after the deck's `run 0`.
    let dynamics = format!(
        "\n# The compared dynamics (tests/weave_export_lammps.rs).\n\
         variable vx atom 2.5e4*(y-1.0e-4)\nvariable vy atom -2.5e4*(x-1.0e-4)\n\
         variable vz atom -1.25e5*z\nvelocity all set v_vx v_vy v_vz\n\
         fix integrate all nve/bpm/sphere\ntimestep {:e}\nundump atoms\nundump bonds\n\
         thermo_style custom step ke\nthermo {STEPS}\n\
         dump final all custom {STEPS} final.dump id x y z vx vy vz fx fy fz\n\
         dump_modify final format float %.17g\nrun {STEPS}\n\
         print \"kinetic_energy_j $(ke)\"\n",
        sys.dt
    );
    std::fs::write(deck.join("in.compare.lmp"), script + &dynamics).unwrap();
    let out = Command::new(&lmp)
        .args(["-in", "in.compare.lmp", "-log", "none"])
        .current_dir(&deck)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "LAMMPS: {stdout}");
    let printed = |key: &str| -> f64 {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} in {stdout}"))
            .trim()
            .parse()
            .unwrap()
    };
    let ke = 0.5
        * sys
            .particles
            .velocity
            .iter()
            .zip(&sys.particles.mass)
            .map(|(v, m)| m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
            .sum::<f64>();
    let lammps_ke = printed("kinetic_energy_j ");

    let (columns, rows) = last_frame(&deck.join("final.dump"));
    let col = |name: &str| columns.iter().position(|c| c == name).unwrap();
    let tags = atom_tags(&sys);
    assert_eq!(rows.len(), tags.len());
    let p = &sys.particles;
    let max_force = p
        .force
        .iter()
        .map(|f| f.iter().map(|c| c.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let max_speed = p
        .velocity
        .iter()
        .map(|v| v.iter().map(|c| c.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let travel = max_speed * sys.dt * STEPS as f64;
    // Largest |LAMMPS − ours| of x, v, F over the atoms.
    let differences = |sys: &fibermech::particle::system::ParticleSystem| {
        let p = &sys.particles;
        let (mut dx, mut dv, mut df) = (0.0f64, 0.0f64, 0.0f64);
        for (i, tag) in tags.iter().enumerate() {
            let row = &rows[tag];
            for c in 0..3 {
                dx = dx.max((row[col(["x", "y", "z"][c])] - p.position[i][c]).abs());
                dv = dv.max((row[col(["vx", "vy", "vz"][c])] - p.velocity[i][c]).abs());
                df = df.max((row[col(["fx", "fy", "fz"][c])] - p.force[i][c]).abs());
            }
        }
        (dx, dv, df)
    };
    let (dx, dv, df) = differences(&sys);
    let (nx, nv, nf) = differences(&frictionless);
    println!(
        "after {STEPS} steps: {final_contacts} contacts (max {contacts}); |Δx| {dx:e} m of \
         travel {travel:e} m, |Δv| {dv:e} of {max_speed:e} m/s, |ΔF| {df:e} of {max_force:e} N; \
         without contacts |Δx| {nx:e}, |Δv| {nv:e}, |ΔF| {nf:e}"
    );
    assert!(
        (lammps_ke / ke - 1.0).abs() < 1e-7,
        "kinetic energy: fibermech {ke} J, LAMMPS {lammps_ke} J"
    );
    // Measured (22 Jul 2025, 1 MPI task): |Δx| 1.2e-14 m (1.3e-7 of the travel), |Δv| 3e-5 of
    // the largest speed, |ΔF| 4e-4 of the largest force, kinetic energy 1.1e-8: the two codes
    // differ by ~1e-6 relative in some bond force components per step (not found yet), which
    // the 200 steps grow.
    assert!(dx <= 1e-6 * travel, "positions differ by {dx:e} m");
    assert!(dv <= 1e-4 * max_speed, "velocities differ by {dv:e} m/s");
    assert!(df <= 1e-3 * max_force, "forces differ by {df:e} N");
    // The contacts are a real part of the compared state: without them the run departs from
    // LAMMPS's by far more than the tolerances.
    assert!(
        nx > 1e3 * dx && nf > 0.1 * max_force,
        "without contacts: |Δx| {nx:e} m, |ΔF| {nf:e} N"
    );
}

/// BENCHMARKS: `export-lammps` of the 4 × 4 plain weave (`studies/weave_plain_4x4_im7.toml`'s
/// cell, 3 lumped fibers per yarn, Hooke contact), and steps per second of the same dynamics in
/// LAMMPS (1 MPI task) and in our particle backend. Run with
/// `cargo test --release --test weave_export_lammps bench -- --ignored --nocapture`.
#[test]
#[ignore]
fn bench_weave_steps_lammps_and_particle_backend() {
    let lmp = std::env::var("FIBERMECH_LMP").expect("FIBERMECH_LMP");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("weave_bench_lammps");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = CASE
        .replace("warp_yarns = 2", "warp_yarns = 4")
        .replace("weft_yarns = 2", "weft_yarns = 4")
        .replace("lumped_fibers = 1", "lumped_fibers = 3");
    let case_path = dir.join("case.toml");
    std::fs::write(&case_path, &text).unwrap();
    let deck = dir.join("deck");
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args([
            "export-lammps",
            case_path.to_str().unwrap(),
            deck.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let export = start.elapsed().as_secs_f64();
    let steps = 20_000;
    let case = parse_case(&text, &case_path).unwrap();
    let mut sys = build_chain_model(&case.material, &case.particle, case.fibers(), false)
        .unwrap()
        .system;
    let positions = sys.particles.position.clone();
    for (v, x) in sys.particles.velocity.iter_mut().zip(&positions) {
        *v = velocity(*x);
    }
    let script = std::fs::read_to_string(deck.join("in.fibermech.lmp")).unwrap();
    let dynamics = format!(
        "\nundump atoms\nundump bonds\nvariable vx atom 2.5e4*(y-1.0e-4)\n\
         variable vy atom -2.5e4*(x-1.0e-4)\nvariable vz atom -1.25e5*z\n\
         velocity all set v_vx v_vy v_vz\nfix integrate all nve/bpm/sphere\ntimestep {:e}\n\
         thermo {steps}\nrun {steps}\n",
        sys.dt
    );
    std::fs::write(deck.join("in.bench.lmp"), script + &dynamics).unwrap();
    let start = std::time::Instant::now();
    let out = Command::new(&lmp)
        .args(["-in", "in.bench.lmp", "-log", "none"])
        .current_dir(&deck)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(out.status.success());
    let lammps = start.elapsed().as_secs_f64();
    sys.setup();
    let start = std::time::Instant::now();
    sys.run(steps);
    let ours = start.elapsed().as_secs_f64();
    println!(
        "{} spheres, {} bonds, {} contacts at the end: export {export:.3} s; {steps} steps: \
         LAMMPS {lammps:.2} s ({:.0} steps/s, incl. start-up), fibermech {ours:.2} s ({:.0} steps/s)",
        sys.particles.len(),
        sys.bonds.len(),
        sys.active_contacts(),
        steps as f64 / lammps,
        steps as f64 / ours
    );
}
