//! Export of the bonded particle model to LAMMPS (22 Jul 2025): a data file (`atom_style
//! bpm/sphere`) and an input script with the same `bpm/rotational` bonds and, with
//! `[particle.contact]`, the same granular contact ([`granular_pair`]), so a model — a weave's
//! yarns touching each other included — can be run in both codes (and on many cores with MPI). For a tension case the script also pulls the chain by damped dynamics (fix
//! viscous, fix nve/bpm/sphere, both ends held by `fix setforce`) and prints the modulus.
//!
//! Conventions: SI units; one bond type per distinct set of bond coefficients; tags follow the particle order, reversed
//! within a fiber whose bonds were flipped to keep the rest vector off −z, in the bonds'
//! topological order within a fiber whose bonds turn ([`atom_tags`]: LAMMPS evaluates a bond
//! in the frame of the larger tag, our end b); the density of each atom is set so that
//! LAMMPS's mass ρ π d³/6 is our lumped mass.

use super::network::lowest_box_mode;
use super::particle_model::build_chain_model;
use crate::bridge::case::{material_named, Material};
use crate::bridge::geometry::FiberSet;
use crate::bridge::output::report::StudyError;
use crate::math::vector::*;
use crate::particle::granular::{Damping, NormalSpring};
use crate::particle::settings::ParticleSettings;
use crate::particle::system::{BondLaw, Contacts, ParticleSystem};
use crate::particle::wall::platens;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

/// What the exported input script runs after setting up the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LammpsRun {
    /// Tension of the first fiber to this engineering strain, relaxed by damped dynamics.
    Tension { strain: f64 },
    /// The model alone (`run 0`); the test of this kind is not scripted.
    ModelOnly { test: &'static str },
    /// `weave_compression` by displacement: two rigid platens normal to `axis` (0 x, 2 z), at
    /// the spheres' outer surfaces, closed to `final_thickness` (m) in `steps` load steps, the
    /// fiber end spheres held along the `held` axes; `area` (m²) is the platens' projected
    /// area of the cell (for the pressure).
    Compression {
        axis: usize,
        held: &'static [usize],
        final_thickness: f64,
        steps: usize,
        area: f64,
    },
}

/// Time steps of one load step of the exported press, per period of the slowest bending mode:
/// the platens move at constant speed for `PRESS_RAMP` periods, then hold for `PRESS_HOLD`.
const PRESS_RAMP: f64 = 10.0;
const PRESS_HOLD: f64 = 10.0;

/// The model to export: its name, materials, fibers and `[particle]` settings.
pub struct LammpsModel<'a> {
    pub name: &'a str,
    pub materials: &'a [Material],
    pub settings: &'a ParticleSettings,
    pub fibers: &'a FiberSet,
}

/// LAMMPS atom tags of the particles (1-based), fiber after fiber, such that every bond's end
/// a has the smaller tag: LAMMPS evaluates a bond in the frame of its larger tag, our end b.
/// Within a fiber (a run of equal `particles.fiber`) the tags are a topological order of the
/// bonds a → b, the smallest ready index first: along the fiber where every bond runs forward,
/// against it where every bond was flipped (rest vector off −z), and for a fiber whose bonds
/// turn (a crimped weave yarn, whose rest vectors go up and down) the order that keeps each
/// bond's frame. The exported data file and the run's `atoms.dump` use the same tags.
pub fn atom_tags(sys: &ParticleSystem) -> Vec<u64> {
    let fiber = &sys.particles.fiber;
    let n = fiber.len();
    // Bonds into and out of each particle, within its fiber.
    let mut incoming = vec![0usize; n];
    let mut outgoing: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &[a, b] in &sys.bonds.pair {
        if fiber[a] == fiber[b] {
            incoming[b] += 1;
            outgoing[a].push(b);
        }
    }
    let mut tag = vec![0u64; n];
    let mut next = 1u64;
    let mut start = 0;
    while start < n {
        let end = start
            + fiber[start..]
                .iter()
                .take_while(|&&f| f == fiber[start])
                .count();
        let mut ready: std::collections::BinaryHeap<std::cmp::Reverse<usize>> = (start..end)
            .filter(|&i| incoming[i] == 0)
            .map(std::cmp::Reverse)
            .collect();
        while let Some(std::cmp::Reverse(i)) = ready.pop() {
            tag[i] = next;
            next += 1;
            for &j in &outgoing[i] {
                incoming[j] -= 1;
                if incoming[j] == 0 {
                    ready.push(std::cmp::Reverse(j));
                }
            }
        }
        start = end;
    }
    tag
}

/// Writes `fibermech.data` and `in.fibermech.lmp` into `dir` (created if needed).
pub fn export_lammps(model: &LammpsModel, run: LammpsRun, dir: &Path) -> Result<(), StudyError> {
    let LammpsModel {
        name,
        materials,
        settings,
        fibers,
    } = *model;
    if settings.bond_model != BondLaw::Rotational {
        return Err(StudyError::Input(
            "export-lammps writes bpm/rotational bonds: set particle.bond_model = \"rotational\""
                .into(),
        ));
    }
    let model = build_chain_model(materials, settings, fibers, false)?;
    let sys = &model.system;
    if matches!(run, LammpsRun::Compression { .. }) && sys.contacts.is_none() {
        return Err(StudyError::Input(
            "export-lammps of weave_compression writes granular platens with the spheres' \
             contact law: set particle.contact.model = \"hertz\" or \"hooke\""
                .into(),
        ));
    }
    let p = &sys.particles;
    let n = p.len();
    let tag = atom_tags(sys);
    let lo = (0..3)
        .map(|c| {
            p.position
                .iter()
                .map(|x| x[c])
                .fold(f64::INFINITY, f64::min)
        })
        .collect::<Vec<_>>();
    let hi = (0..3)
        .map(|c| {
            p.position
                .iter()
                .map(|x| x[c])
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect::<Vec<_>>();
    let margin = 2.0 * p.radius.iter().cloned().fold(0.0, f64::max)
        + 0.01 * (0..3).map(|c| hi[c] - lo[c]).fold(0.0, f64::max);
    let (bond_types, bond_type) = bond_types(sys);
    let mut data = String::new();
    let _ = writeln!(data, "# fibermech case `{}`: bonded particle model\n", name);
    let _ = writeln!(data, "{n} atoms\n{} bonds\n1 atom types", sys.bonds.len());
    let _ = writeln!(data, "{} bond types\n", bond_types.len());
    for (c, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(
            data,
            "{:.12e} {:.12e} {axis}lo {axis}hi",
            lo[c] - margin,
            hi[c] + margin
        );
    }
    let _ = writeln!(data, "\nAtoms # bpm/sphere\n");
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| tag[i]);
    for &i in &order {
        let d = 2.0 * p.radius[i];
        let density = p.mass[i] / (PI / 6.0 * d * d * d);
        let x = p.position[i];
        let _ = writeln!(
            data,
            "{} {} 1 {:.12e} {:.12e} {:.15e} {:.15e} {:.15e}",
            tag[i],
            p.fiber[i] + 1,
            d,
            density,
            x[0],
            x[1],
            x[2]
        );
    }
    let _ = writeln!(data, "\nBonds\n");
    for (k, pair) in sys.bonds.pair.iter().enumerate() {
        let (a, b) = (
            tag[pair[0]].min(tag[pair[1]]),
            tag[pair[0]].max(tag[pair[1]]),
        );
        let _ = writeln!(data, "{} {} {a} {b}", k + 1, bond_type[k] + 1);
    }

    let longest_bond = sys.bonds.rest_length.iter().cloned().fold(0.0, f64::max);
    let pair = match &sys.contacts {
        None => format!(
            "special_bonds lj 0 1 1 coul 1 1 1\npair_style zero {:.6e}\npair_coeff * *\n\
             neighbor {:.6e} nsq",
            2.0 * margin,
            0.1 * longest_bond
        ),
        Some(contacts) => granular_pair(contacts, 0.1 * longest_bond)?,
    };
    let mut script = String::new();
    let _ = writeln!(
        script,
        "# fibermech case `{}` exported for LAMMPS 22 Jul 2025 (bond_style bpm/rotational)\n\
         units si\ndimension 3\nboundary s s s\nnewton on off\natom_style bpm/sphere\n\
         atom_modify map array\ncomm_modify vel yes cutoff {:.6e}\nread_data fibermech.data\n\
         {pair}",
        name,
        3.0 * longest_bond,
    );
    let rupture = sys.rupture.enabled;
    let _ = writeln!(
        script,
        "bond_style bpm/rotational smooth {} break {}",
        if sys.rupture.smoothing { "yes" } else { "no" },
        if rupture { "yes" } else { "no" }
    );
    for (t, coefficients) in bond_types.iter().enumerate() {
        let _ = writeln!(script, "bond_coeff {} {coefficients}", t + 1);
    }
    let dt = 0.5 * sys.stable_timestep();
    let heaviest = p.mass.iter().cloned().fold(0.0, f64::max);
    if let LammpsRun::Tension { strain } = run {
        let fiber = &fibers.fibers[0];
        let material = material_named(materials, &fiber.material).expect("validated geometry");
        let range = &model.fiber_ranges[0];
        let (first, last) = (range.start, range.end - 1);
        let chord = sub(p.position[last], p.position[first]);
        let length = norm(chord);
        let axis = scale(chord, 1.0 / length);
        let area = PI * fiber.radius * fiber.radius;
        // Damping near critical for the lowest axial mode (fixed–fixed, ω₁ = π c / L).
        let omega1 = PI * (material.youngs_modulus / material.density).sqrt() / length;
        // 40 periods of the lowest mode, in 20 dump intervals (so the last step is dumped).
        let every = ((40.0 * 2.0 * PI / omega1 / dt) / 20.0).ceil() as usize;
        let steps = 20 * every;
        let u = scale(axis, strain * length);
        let _ = writeln!(
            script,
            "\n# Tension: hold both ends, move the last one by strain * L, relax by damped dynamics.\n\
             group first id {}\ngroup last id {}\n\
             variable strain equal {strain:e}\nvariable area equal {area:e}\n\
             fix hold_first first setforce 0 0 0\nfix hold_last last setforce 0 0 0\n\
             fix damp all viscous {:e}\nfix integrate all nve/bpm/sphere\ntimestep {dt:e}\n\
             {}run 0\ndisplace_atoms last move {:e} {:e} {:e} units box\nrun {steps}\n\
             variable force equal -(f_hold_last[1]*{:e}+f_hold_last[2]*{:e}+f_hold_last[3]*{:e})\n\
             print \"reaction_force_n $(v_force)\"\n\
             print \"youngs_modulus_pa $(v_force/(v_strain*v_area))\"",
            tag[first],
            tag[last],
            2.0 * omega1 * heaviest,
            dump_commands(every),
            u[0],
            u[1],
            u[2],
            axis[0],
            axis[1],
            axis[2]
        );
    } else if let LammpsRun::Compression {
        axis,
        held,
        final_thickness,
        steps,
        area,
    } = run
    {
        let law = sys.contacts.as_ref().expect("checked above").law;
        let walls = platens(&p.position, &p.radius, axis, law);
        let initial = walls[1].point[axis] - walls[0].point[axis];
        if final_thickness >= initial {
            return Err(StudyError::Input(format!(
                "test.final_thickness = {final_thickness:e} m does not compress the spheres: \
                 the platens start {initial:e} m apart (the spheres' surfaces): give a smaller \
                 value"
            )));
        }
        let omega1 = slowest_bending_mode(materials, fibers);
        let period = 2.0 * PI / omega1;
        let ramp = ((PRESS_RAMP * period / dt).ceil() as usize).max(1);
        let every = ramp + ((PRESS_HOLD * period / dt).ceil() as usize).max(1);
        let half_step = 0.5 * (initial - final_thickness) / steps as f64;
        let ends: Vec<u64> = model.end_particles().iter().map(|&i| tag[i]).collect();
        let hold: Vec<&str> = (0..3)
            .map(|c| if held.contains(&c) { "0.0" } else { "NULL" })
            .collect();
        let moved = |v: &str| {
            (0..3)
                .map(|c| if c == axis { v } else { "NULL" })
                .collect::<Vec<_>>()
                .join(" ")
        };
        let style = match law.spring {
            NormalSpring::Hooke => "hooke/history",
            NormalSpring::Hertz => "hertz/history",
        };
        let wall_law = format!(
            "{style} {:e} 0 {:e} 0 0 0{}",
            law.normal_stiffness,
            law.normal_damping,
            if law.limit_damping {
                " limit_damping"
            } else {
                ""
            }
        );
        let _ = writeln!(
            script,
            "\n# weave_compression along {}: two rigid frictionless platens (fix wall/gran/region \
             on moving planes,\n# the spheres' normal law and dashpot: fibermech's particle walls) \
             closed from {initial:e} m to {final_thickness:e} m\n# in {steps} load steps; in each, \
             each platen moves {half_step:e} m at constant speed over {ramp} time steps, then\n\
             # holds for {} (the slowest bending mode, clamped over the longest fiber: ω₁ = \
             {omega1:e} rad/s,\n# {PRESS_RAMP} + {PRESS_HOLD} periods); viscous damping 2 ω₁ m. \
             The fiber end spheres are held along the platens.\n\
             # Each thermo row (every load step): platen separation, mean platen force, pressure, \
             touching spheres.",
            ["x", "y", "z"][axis],
            every - ramp
        );
        for chunk in ends.chunks(500) {
            let ids: Vec<String> = chunk.iter().map(|t| t.to_string()).collect();
            let _ = writeln!(script, "group ends id {}", ids.join(" "));
        }
        let _ = writeln!(
            script,
            "fix hold ends setforce {}\n\
             variable within equal (step-floor(step/{every})*{every})/{ramp}\n\
             variable closure equal {half_step:e}*(floor(step/{every})+ternary(v_within<1.0,v_within,1.0))\n\
             variable lower_move equal v_closure\nvariable upper_move equal -v_closure",
            hold.join(" ")
        );
        for (name, wall) in ["lower", "upper"].iter().zip(&walls) {
            let (x, n) = (wall.point, wall.normal);
            let _ = writeln!(
                script,
                "region {name} plane {:.15e} {:.15e} {:.15e} {} {} {} side in move {} units box\n\
                 fix {name} all wall/gran/region {wall_law} region {name} contacts\n\
                 compute {name}_force all reduce sum f_{name}[{}]\n\
                 compute {name}_contacts all reduce sum f_{name}[1]",
                x[0],
                x[1],
                x[2],
                n[0],
                n[1],
                n[2],
                moved(&format!("v_{name}_move")),
                2 + axis
            );
        }
        let _ = writeln!(
            script,
            "variable thickness equal {initial:.15e}-2*v_closure\n\
             variable platen_force equal 0.5*(c_lower_force-c_upper_force)\n\
             variable pressure equal v_platen_force/{area:e}\n\
             fix damp all viscous {:e}\nfix integrate all nve/bpm/sphere\ntimestep {dt:e}\n\
             thermo_style custom step v_thickness v_platen_force v_pressure c_lower_contacts \
             c_upper_contacts ke\nthermo_modify format float %.10g\nthermo {every}\n\
             {}run {}\nprint \"platen_force_n $(v_platen_force:%.10e)\"\n\
             print \"pressure_pa $(v_pressure:%.10e)\"",
            2.0 * omega1 * heaviest,
            dump_commands(every),
            steps * every
        );
    } else if let LammpsRun::ModelOnly { test } = run {
        let _ = writeln!(
            script,
            "\n# The {test} test is not scripted for LAMMPS; the model above is complete.\n{}run 0",
            dump_commands(1)
        );
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| StudyError::Input(format!("cannot create {}: {e}", dir.display())))?;
    for (name, text) in [("fibermech.data", data), ("in.fibermech.lmp", script)] {
        std::fs::write(dir.join(name), text).map_err(|e| {
            StudyError::Input(format!("cannot write {}: {e}", dir.join(name).display()))
        })?;
    }
    Ok(())
}

/// The slowest bending mode of the fibers (rad/s): the first mode of the longest fiber clamped
/// at both ends, ω₁ = (β₁/L)² √(E I/(ρ A)), β₁ = 4.7300 (Euler–Bernoulli; I/A = r²/4).
fn slowest_bending_mode(materials: &[Material], fibers: &FiberSet) -> f64 {
    fibers
        .fibers
        .iter()
        .map(|f| {
            let m = material_named(materials, &f.material).expect("validated geometry");
            let beta = 4.730_040_745 / f.length();
            beta * beta * 0.5 * f.radius * (m.youngs_modulus / m.density).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The bond types: one per distinct set of `bond_coeff` values (stiffnesses k_r k_s k_t k_b,
/// critical loads, damping; each bond's own, as its stiffness follows its rest length — the
/// chords of a crimped yarn differ), in order of first use; and each bond's type (0-based).
fn bond_types(sys: &ParticleSystem) -> (Vec<String>, Vec<usize>) {
    let big = |v: f64| if v.is_finite() { v } else { 1e300 };
    let mut types: Vec<String> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let of_bond = (0..sys.bonds.len())
        .map(|k| {
            let (s, g, c) = (
                &sys.bonds.stiffness[k],
                &sys.bonds.damping[k],
                &sys.bonds.critical[k],
            );
            let coefficients = format!(
                "{:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                s.normal,
                s.shear,
                s.twisting,
                s.bending,
                big(c.normal_force),
                big(c.shear_force),
                big(c.twisting_torque),
                big(c.bending_torque),
                g.normal,
                g.sliding,
                g.rolling,
                g.twisting
            );
            *index.entry(coefficients.clone()).or_insert_with(|| {
                types.push(coefficients);
                types.len() - 1
            })
        })
        .collect();
    (types, of_bond)
}

/// The granular contact of `[particle.contact]` as LAMMPS commands: `pair_style
/// gran/hooke/history` or `gran/hertz/history` k_n k_t γ_n γ_t μ 1 (Silbert et al. 2001, the
/// law of [`crate::particle::granular::contact`]; `limit_damping` when set), and the chain
/// neighbours without contact as special-bond weights: `excluded_neighbours` = 1, 2, 3 →
/// `special_bonds lj 0 1 1`, `lj 0 0 1`, `lj 0 0 0` (1-2, 1-3, 1-4 pairs along a chain are its
/// index neighbours; `coul 1 1 1` keeps them in the neighbour list, as BPM wants). Binned
/// neighbour lists with `skin` (m), so the deck scales out with MPI.
fn granular_pair(contacts: &Contacts, skin: f64) -> Result<String, StudyError> {
    let law = &contacts.law;
    let refuse = |what: &str| {
        Err(StudyError::Input(format!(
            "export-lammps writes the Silbert contact (gran/hooke/history, gran/hertz/history) \
             only: {what}"
        )))
    };
    if law.damping != Damping::Silbert {
        return refuse(&format!(
            "particle.contact.damping = \"{}\" is not exported; use \"silbert\"",
            law.damping.name()
        ));
    }
    if law.rolling_friction != 0.0 {
        return refuse("particle.contact.rolling_friction has no gran/*/history term; set it to 0");
    }
    if law.cohesion != 0.0 {
        return refuse("particle.contact.cohesion has no gran/*/history term; set it to 0");
    }
    let weights = match contacts.chain_exclusion {
        0 | 1 => "0 1 1",
        2 => "0 0 1",
        3 => "0 0 0",
        n => {
            return Err(StudyError::Input(format!(
                "export-lammps maps particle.contact.excluded_neighbours to LAMMPS special \
                 bonds (1-2, 1-3, 1-4 only): {n} is beyond 3; use at most 3"
            )))
        }
    };
    let style = match law.spring {
        NormalSpring::Hooke => "gran/hooke/history",
        NormalSpring::Hertz => "gran/hertz/history",
    };
    Ok(format!(
        "special_bonds lj {weights} coul 1 1 1\n\
         pair_style {style} {:e} {:e} {:e} {:e} {:e} 1{}\npair_coeff * *\n\
         neighbor {skin:.6e} bin\nneigh_modify every 1 delay 0 check yes",
        law.normal_stiffness,
        law.tangential_stiffness,
        law.normal_damping,
        law.tangential_damping,
        law.friction,
        if law.limit_damping {
            " limit_damping"
        } else {
            ""
        }
    ))
}

/// The dump commands of a deck: every `every` steps an atoms dump in the layout of the
/// `atoms.dump` a particle run writes, and a bonds dump with the same atom columns. LAMMPS's
/// `compute bond/local force` is F·r (N·m, negative in tension) and LAMMPS leaves broken bonds
/// out, so the deck's bonds dump has `force_times_r r` where a run's has `bond_force_n broken`:
/// bond_force_n = −force_times_r / r.
fn dump_commands(every: usize) -> String {
    format!(
        "# Frames for OVITO, as `fibermech run --vtk` writes them.\n\
         compute bond_atoms all property/local batom1 batom2\n\
         compute bond_force all bond/local force dist\n\
         dump atoms all custom {every} atoms.dump id type x y z radius vx vy vz\n\
         dump bonds all local {every} bonds.dump c_bond_atoms[1] c_bond_atoms[2] c_bond_force[*]\n\
         dump_modify bonds colname 1 batom1 colname 2 batom2 colname 3 force_times_r colname 4 r\n"
    )
}

/// What the exported network script runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NetworkDeck {
    /// The box stretched once by `strain` along `axis` (0, 1, 2: x, y, z; uniaxial strain),
    /// relaxed by damped dynamics.
    UniaxialStrain { axis: usize, strain: f64 },
    /// The explicit tension: `steps` time steps of the system's Δt at `strain_rate` (1/s),
    /// viscous damping `damping` c (1/s), thermo every `every` steps.
    ExplicitTension {
        strain_rate: f64,
        damping: f64,
        steps: usize,
        every: usize,
    },
}

/// Writes `fibermech.data` and `in.fibermech.lmp` of a resin network's particle system `sys`
/// (the bonds calibrated, `bridge::study::resin_steps`) into `dir`: the periodic box
/// (`boundary p p p`, a triclinic box with its `xy xz yz` tilts, positions wrapped into it), atom tags = index + 1 (the network's bond ends
/// are ordered by index), the bond types of [`bond_types`]. The script stores the bonds' rest
/// state (`run 0`), stretches the box along `axis` by `strain` (`change_box … remap`, the lateral
/// edges held: uniaxial strain), relaxes by damped dynamics and prints the virial stress σ_aa
/// (`stress_xx_pa`, `stress_yy_pa` or `stress_zz_pa`, LAMMPS's −P_aa) to compare with
/// σ_aa = C_aa ε of the same network (or infused geometry, `bridge::study::infused_stiffness`;
/// a tilted box is stretched along x only). The
/// wrapped positions carry no image flags, so LAMMPS warns of inconsistent image flags: bonds
/// act between nearest images all the same (only unwrapped output would be affected).
/// With [`NetworkDeck::ExplicitTension`] the script runs the explicit `resin_tension` instead
/// (`bridge::study::resin_explicit`): `fix deform … x erate … remap x`, `fix viscous` and
/// `fix viscous/sphere` of the same c (F −= c m v, T −= c I ω), the same time step and step
/// count, σ_xx, σ_yy, σ_zz printed (thermo) at the same steps as our history rows.
pub fn export_network(
    name: &str,
    sys: &ParticleSystem,
    deck: NetworkDeck,
    dir: &Path,
) -> Result<(), StudyError> {
    if sys.bond_law != BondLaw::Rotational {
        return Err(StudyError::Input(
            "export-lammps writes bpm/rotational bonds: set particle.bond_model = \"rotational\""
                .into(),
        ));
    }
    let p = &sys.particles;
    let n = p.len();
    let (lo, length) = (
        sys.domain.lo,
        sys.domain.length.map(|l| l.expect("a periodic network")),
    );
    let (bond_types, bond_type) = bond_types(sys);
    // One atom type per sphere mass (a network: one; an infused geometry: fibers and resin),
    // for a damping proportional to the mass.
    let mut type_mass: Vec<f64> = Vec::new();
    let atom_type: Vec<usize> = p
        .mass
        .iter()
        .map(|&m| {
            type_mass.iter().position(|&t| t == m).unwrap_or_else(|| {
                type_mass.push(m);
                type_mass.len() - 1
            })
        })
        .collect();
    let mut data = String::new();
    let _ = writeln!(
        data,
        "# fibermech case `{name}`: bonded particles in a periodic box\n"
    );
    let _ = writeln!(
        data,
        "{n} atoms\n{} bonds\n{} atom types",
        sys.bonds.len(),
        type_mass.len()
    );
    let _ = writeln!(data, "{} bond types\n", bond_types.len());
    for (c, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(
            data,
            "{:.15e} {:.15e} {axis}lo {axis}hi",
            lo[c],
            lo[c] + length[c]
        );
    }
    if let Some([xy, xz, yz]) = sys.domain.tilt {
        let _ = writeln!(data, "{xy:.15e} {xz:.15e} {yz:.15e} xy xz yz");
    }
    let _ = writeln!(data, "\nAtoms # bpm/sphere\n");
    for (i, t) in atom_type.iter().enumerate() {
        let d = 2.0 * p.radius[i];
        let density = p.mass[i] / (PI / 6.0 * d * d * d);
        let x = sys.domain.wrap(p.position[i]);
        let _ = writeln!(
            data,
            "{} 1 {} {:.12e} {:.12e} {:.15e} {:.15e} {:.15e}",
            i + 1,
            t + 1,
            d,
            density,
            x[0],
            x[1],
            x[2]
        );
    }
    let _ = writeln!(data, "\nBonds\n");
    for (k, pair) in sys.bonds.pair.iter().enumerate() {
        let _ = writeln!(
            data,
            "{} {} {} {}",
            k + 1,
            bond_type[k] + 1,
            pair[0] + 1,
            pair[1] + 1
        );
    }
    let longest_bond = sys.bonds.rest_length.iter().cloned().fold(0.0, f64::max);
    let mut script = String::new();
    let _ = writeln!(
        script,
        "# fibermech case `{name}` exported for LAMMPS 22 Jul 2025 (bond_style bpm/rotational)\n\
         units si\ndimension 3\nboundary p p p\nnewton on off\natom_style bpm/sphere\n\
         atom_modify map array\ncomm_modify vel yes cutoff {:.6e}\nread_data fibermech.data\n\
         special_bonds lj 0 1 1 coul 1 1 1\npair_style zero {:.6e}\npair_coeff * *\n\
         neighbor {:.6e} {}",
        1.6 * longest_bond,
        longest_bond,
        0.1 * longest_bond,
        // The explicit run strains the box by per cent: binned lists for its rebuilds.
        match deck {
            NetworkDeck::UniaxialStrain { .. } => "nsq",
            NetworkDeck::ExplicitTension { .. } => "bin",
        }
    );
    let _ = writeln!(
        script,
        "bond_style bpm/rotational smooth {} break {}",
        if sys.rupture.smoothing { "yes" } else { "no" },
        if sys.rupture.enabled { "yes" } else { "no" }
    );
    for (t, coefficients) in bond_types.iter().enumerate() {
        let _ = writeln!(script, "bond_coeff {} {coefficients}", t + 1);
    }
    match deck {
        NetworkDeck::UniaxialStrain { axis, strain } => {
            assert!(
                axis == 0 || sys.domain.tilt.is_none(),
                "a tilted box is stretched along x"
            );
            let letter = ["x", "y", "z"][axis];
            // Damping near critical for the lowest mode of the box, 80 periods of it; proportional
            // to the mass (rate 2ω₁ on every sphere, `fix viscous … scale`): stable at any mass
            // ratio (2ω₁ Δt ≪ 2).
            let omega1 = lowest_box_mode(sys);
            let scales: String = type_mass
                .iter()
                .enumerate()
                .skip(1)
                .map(|(t, m)| format!(" scale {} {:e}", t + 1, m / type_mass[0]))
                .collect();
            let dt = 0.5 * sys.stable_timestep();
            let every = ((80.0 * 2.0 * PI / omega1 / dt) / 20.0).ceil() as usize;
            let steps = 20 * every;
            let _ = writeln!(
            script,
            "\n# Uniaxial strain: the bonds' rest state, the box stretched along {letter}, damped relaxation.\n\
             fix damp all viscous {:e}{scales}\nfix integrate all nve/bpm/sphere\ntimestep {dt:e}\n\
             compute stress all pressure NULL virial\nthermo_style custom step pe c_stress[{c}]\n\
             thermo {every}\n{}run 0\n\
             change_box all {letter} scale {:.15e}{} remap units box\nrun {steps}\n\
             print \"stress_{letter}{letter}_pa $(-c_stress[{c}])\"",
            2.0 * omega1 * type_mass[0],
            dump_commands(every),
            1.0 + strain,
            // The tilts follow the stretched edge vectors (Domain::stretched).
            sys.domain.tilt.map_or(String::new(), |[xy, xz, _]| format!(
                " xy final {:.15e} xz final {:.15e}",
                (1.0 + strain) * xy,
                (1.0 + strain) * xz
            )),
            c = axis + 1
        );
        }
        NetworkDeck::ExplicitTension {
            strain_rate,
            damping,
            steps,
            every,
        } => {
            // One c m and c I for all atoms (one atom type): the network's spheres are alike.
            let (mass, inertia) = (p.mass[0], p.inertia[0]);
            if p.mass.iter().any(|&m| m != mass) || p.inertia.iter().any(|&i| i != inertia) {
                return Err(StudyError::Input(
                    "export-lammps of the explicit resin_tension needs spheres of one size \
                     and mass (one fix viscous coefficient)"
                        .into(),
                ));
            }
            if sys.domain.tilt.is_some() {
                return Err(StudyError::Input(
                    "export-lammps of the explicit resin_tension is written for an orthogonal \
                     box: remove geometry.tilt_factors"
                        .into(),
                ));
            }
            let _ = writeln!(
                script,
                "\n# Explicit tension (fibermech resin_tension, integrator = \"explicit\"): the box\n\
                 # stretched along x at a constant engineering strain rate, positions remapped,\n\
                 # lateral edges held (uniaxial strain); viscous damping c = {damping:e} 1/s on\n\
                 # translation (c m) and rotation (c I).\n\
                 fix damp all viscous {:e}\nfix spin all viscous/sphere {:e}\n\
                 fix integrate all nve/bpm/sphere\n\
                 fix stretch all deform 1 x erate {strain_rate:e} remap x\ntimestep {:e}\n\
                 compute stress all pressure NULL virial\n\
                 variable strain equal (lx-{:.15e})/{:.15e}\n\
                 variable sxx equal -c_stress[1]\nvariable syy equal -c_stress[2]\n\
                 variable szz equal -c_stress[3]\n\
                 thermo_style custom step v_strain v_sxx v_syy v_szz\nthermo_modify format float %.15e\n\
                 thermo {every}\nrun {steps}",
                damping * mass,
                damping * inertia,
                sys.dt,
                length[0],
                length[0],
            );
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| StudyError::Input(format!("cannot create {}: {e}", dir.display())))?;
    for (file, text) in [("fibermech.data", data), ("in.fibermech.lmp", script)] {
        std::fs::write(dir.join(file), text).map_err(|e| {
            StudyError::Input(format!("cannot write {}: {e}", dir.join(file).display()))
        })?;
    }
    Ok(())
}
