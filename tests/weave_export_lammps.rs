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
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::{parse_case, run_case};
use fibermech::particle::state::Constraint;
use fibermech::particle::wall::platens;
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
    let (case_path, deck, script) = export("weave_export_lammps", CASE);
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

/// [`CASE`] pressed through the thickness from touching to 3.6e-5 m in 4 steps.
fn press_case(case: &str) -> String {
    case.split("[test]").next().unwrap().to_string()
        + "[test]\nkind = \"weave_compression\"\nfinal_thickness = 3.6e-5\nsteps = 4\n"
}

/// The pressed weave with Hertz contact (and its dashpot) between finer spheres, frictionless
/// so that the static state is unique.
fn hertz_press_case() -> String {
    press_case(
        &CASE
            .replace("model = \"hooke\"", "model = \"hertz\"")
            .replace("friction = 0.3", "friction = 0.0")
            .replace("sphere_spacing = 1.0e-5", "sphere_spacing = 5.0e-6"),
    )
}

/// Exports `text` as a case in `name` under the test's tmp dir; the deck's directory and script.
fn export(name: &str, text: &str) -> (PathBuf, PathBuf, String) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("case.toml");
    std::fs::write(&case_path, text).unwrap();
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
    (case_path, deck, script)
}

/// Runs `script` (written as `file` in `deck`) in LAMMPS on one MPI task; its stdout.
fn run_lammps(lmp: &str, deck: &Path, file: &str, script: &str) -> String {
    std::fs::write(deck.join(file), script).unwrap();
    let out = Command::new(lmp)
        .args(["-in", file, "-log", "none"])
        .current_dir(deck)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "LAMMPS: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The numbers of the thermo rows after a `Step …` header: one row per line.
fn thermo_rows(stdout: &str) -> Vec<Vec<f64>> {
    let block = stdout.split("   Step ").nth(1).expect("thermo header");
    block
        .lines()
        .skip(1)
        .take_while(|l| !l.starts_with("Loop time"))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// The exported press deck (platens as `fix wall/gran/region` on moving planes, damped
/// dynamics, each load step ramped then held) ends every load step at the static equilibrium
/// of our particle study: same platen separations and platen forces.
#[test]
fn exported_press_deck_reaches_the_particle_study_equilibria() {
    let Some(lmp) = common::lammps() else { return };
    let text = hertz_press_case();
    let (case_path, deck, script) = export("weave_press_lammps", &text);
    assert!(
        script.contains("fix lower all wall/gran/region hertz/history ")
            && script.contains("fix upper all wall/gran/region hertz/history ")
            && script.contains("fix hold ends setforce 0.0 0.0 NULL"),
        "{script}"
    );
    let stdout = run_lammps(&lmp, &deck, "in.fibermech.lmp", &script);
    let rows = thermo_rows(&stdout);
    assert_eq!(rows.len(), 5, "{stdout}");

    let case = parse_case(&text, &case_path).unwrap();
    let out = run_case(&case, &mut Recorder::silent()).unwrap();
    let col = |name: &str| out.history.column(name).unwrap();
    let (h, force) = (col("thickness_m"), col("platen_force_n"));
    let mut worst: f64 = 0.0;
    for (k, row) in rows.iter().enumerate() {
        // step, thickness, platen force, pressure, lower and upper contacts, kinetic energy
        assert!(
            (row[1] / h[k] - 1.0).abs() < 1e-9,
            "step {k}: {} vs {}",
            row[1],
            h[k]
        );
        if k > 0 {
            let e = (row[2] / force[k] - 1.0).abs();
            println!(
                "load step {k}: LAMMPS {:e} N, fibermech {:e} N ({e:.1e})",
                row[2], force[k]
            );
            worst = worst.max(e);
            assert!(row[2] > rows[k - 1][2], "the platen force rises: {rows:?}");
        }
    }
    // Measured (22 Jul 2025, 1 MPI task): 1.1e-7 at the first load step, 2.5e-9 at the last
    // (the relaxation tolerances of both runs).
    assert!(worst < 1e-5, "platen forces differ by {worst:e}");
}

/// The first 2000 steps of the exported press (Hooke contact with a strong dashpot,
/// γ_n = 1e7 1/s) without viscous damping (the deck's `fix viscous` damps with the heaviest
/// sphere's mass, ours per sphere): the platens move at the ramp speed, and the platen force —
/// the wall law with its dashpot on the velocity relative to the moving wall — and the forces
/// on the spheres match our backend's.
#[test]
fn exported_press_deck_moves_the_platens_as_the_particle_backend() {
    let Some(lmp) = common::lammps() else { return };
    let text = press_case(&CASE.replace("normal_damping = 1.0e5", "normal_damping = 1.0e7"));
    let (case_path, deck, script) = export("weave_press_steps_lammps", &text);
    // The rest of the deck's line starting with `prefix`.
    let line = |prefix: &str| -> &str {
        let l = script.lines().find(|l| l.starts_with(prefix)).unwrap();
        &l[prefix.len()..]
    };
    // `variable closure equal {half_step}*(…)`, `variable within equal (…)/{ramp}`.
    let half_step: f64 = line("variable closure equal ")
        .split('*')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let ramp: f64 = line("variable within equal ")
        .rsplit('/')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    const PRESS_STEPS: usize = 2000;
    assert!(PRESS_STEPS as f64 <= ramp, "within the first ramp");
    // The deck without its run and prints, then the undamped steps.
    let compare = script
        .lines()
        .filter(|l| !l.starts_with("run ") && !l.starts_with("print "))
        .collect::<Vec<_>>()
        .join("\n")
        + &format!(
            "\nunfix damp\nundump atoms\nundump bonds\nthermo {PRESS_STEPS}\n\
             thermo_modify format float %.17g\n\
             dump final all custom {PRESS_STEPS} final.dump id x y z vx vy vz fx fy fz\n\
             dump_modify final format float %.17g\nrun {PRESS_STEPS}\n"
        );
    let stdout = run_lammps(&lmp, &deck, "in.compare.lmp", &compare);
    let rows = thermo_rows(&stdout);
    let last = rows.last().unwrap();
    assert_eq!(last[0] as usize, PRESS_STEPS, "{stdout}");

    // Our backend: the study's model, supports and platens, the platens moving at the ramp speed.
    let case = parse_case(&text, &case_path).unwrap();
    let model = build_chain_model(&case.material, &case.particle, case.fibers(), false).unwrap();
    let ends = model.end_particles();
    let mut sys = model.system;
    sys.constrain(
        &ends,
        Constraint {
            fixed_translation: vec![Constraint::AXES[0], Constraint::AXES[1]],
            ..Constraint::default()
        },
    );
    let p = &sys.particles;
    let law = sys.contacts.as_ref().unwrap().law;
    sys.walls = platens(&p.position, &p.radius, 2, law).to_vec();
    sys.dt = line("timestep ").parse().unwrap();
    let speed = half_step / (ramp * sys.dt);
    sys.walls[0].velocity = [0.0, 0.0, speed];
    sys.walls[1].velocity = [0.0, 0.0, -speed];
    let z0 = [sys.walls[0].point[2], sys.walls[1].point[2]];
    sys.setup();
    for _ in 0..PRESS_STEPS {
        sys.verlet_step();
    }
    let travel = half_step * PRESS_STEPS as f64 / ramp;
    assert!(((sys.walls[0].point[2] - z0[0]) / travel - 1.0).abs() < 1e-9);
    assert!(((z0[1] - sys.walls[1].point[2]) / travel - 1.0).abs() < 1e-9);

    let (columns, dump) = last_frame(&deck.join("final.dump"));
    let col = |name: &str| columns.iter().position(|c| c == name).unwrap();
    let tags = atom_tags(&sys);
    let p = &sys.particles;
    let max_force = p
        .force
        .iter()
        .map(|f| f.iter().map(|c| c.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    // LAMMPS's `fix setforce` zeroes the held components of the end spheres' forces (ours
    // leaves the force and holds the velocity): those components are not compared.
    let (mut dx, mut df) = (0.0f64, 0.0f64);
    for (i, tag) in tags.iter().enumerate() {
        let row = &dump[tag];
        for c in 0..3 {
            dx = dx.max((row[col(["x", "y", "z"][c])] - p.position[i][c]).abs());
            if c == 2 || !ends.contains(&i) {
                df = df.max((row[col(["fx", "fy", "fz"][c])] - p.force[i][c]).abs());
            }
        }
    }
    let lowest = (0..p.len())
        .map(|i| sys.walls[0].overlap(p.position[i], p.radius[i]))
        .fold(f64::NEG_INFINITY, f64::max);
    println!("largest overlap with the lower platen {lowest:e} m");
    // The platen force at the last evaluation, with the dashpot on the half-step velocity
    // v − ½Δt F/m (the one the force was evaluated with); and with the dashpot on the
    // spheres' own velocity (a wall at rest in the dashpot), to show the relative velocity
    // matters here.
    let platen = |at_rest: bool| -> f64 {
        let force = |w: usize| -> f64 {
            let mut wall = sys.walls[w];
            if at_rest {
                wall.velocity = [0.0; 3];
            }
            (0..p.len())
                .map(|i| {
                    let v: [f64; 3] = std::array::from_fn(|c| {
                        p.velocity[i][c] - 0.5 * sys.dt * p.force[i][c] / p.mass[i]
                    });
                    wall.force(p.position[i], v, p.radius[i], p.mass[i], true)[2] * wall.normal[2]
                })
                .sum()
        };
        0.5 * (force(0) + force(1))
    };
    let (ours, at_rest) = (platen(false), platen(true));
    let lammps = last[2];
    println!(
        "after {PRESS_STEPS} steps: platens {travel:e} m in; |Δx| {dx:e} m, |ΔF| {df:e} N (largest \
         net force {max_force:e} N); platen force LAMMPS {lammps:e} N, fibermech {ours:e} N \
         (dashpot on the absolute velocity {at_rest:e} N)"
    );
    // Measured (22 Jul 2025, 1 MPI task): platen force to 3.2e-6 (with the dashpot on the
    // absolute velocity 1.6e-3 off), |Δx| 5.8e-6 of the travel, |ΔF| 1.1e-3 of the platen
    // force. The first two steps agree to round-off (1e-10); the rest is the bonds' response,
    // which differs between the codes by ~1e-6 relative per step (the discrepancy of the first
    // test of this file, not found) and grows.
    assert!(
        (lammps / ours - 1.0).abs() < 1e-5,
        "platen force {lammps:e} vs {ours:e} N"
    );
    assert!(
        (lammps / at_rest - 1.0).abs() > 1e-4,
        "the wall's velocity in the dashpot is not seen: {lammps:e} vs {at_rest:e} N"
    );
    assert!(dx <= 1e-4 * travel, "positions differ by {dx:e} m");
    assert!(df <= 1e-2 * ours, "forces differ by {df:e} N");
}

/// A pressure-controlled press cannot be scripted (LAMMPS has no closure search): the export
/// says which key to give instead, exits non-zero and writes no deck.
#[test]
fn export_of_a_pressure_controlled_press_names_the_key() {
    let text = press_case(CASE).replace("final_thickness = 3.6e-5", "pressure = 1.0e5");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("weave_press_pressure_export");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("case.toml");
    std::fs::write(&case_path, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fibermech"))
        .args([
            "export-lammps",
            case_path.to_str().unwrap(),
            dir.join("deck").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("test.final_thickness") && stderr.contains("test.pressure"),
        "{stderr}"
    );
    assert!(!dir.join("deck").exists());
}
