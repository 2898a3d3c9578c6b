//! The mechanical tests of the case file run on the particle representation: tension,
//! three-point bending, torsion and the cantilever, each load step read at static equilibrium
//! (FIRE relaxation, `particle::relax`), with the same summary keys and history columns as the
//! line solver.

use super::geometry::FiberSet;
use super::particle_model::{build_chain_model, section};
use super::report::{History, StudyError, StudyOutput, HISTORY_COLUMNS};
use crate::case::{Case, TestSpec};
use crate::math::vector::*;
use crate::particle::relax::RelaxOptions;
use crate::particle::state::Constraint;
use crate::particle::system::BondLaw;

/// One equilibrium state of a test.
struct Reading {
    load: f64,
    displacement: f64,
    rotation: f64,
    reaction_force: f64,
    reaction_moment: f64,
    energy: f64,
    iterations: usize,
}

/// The mechanical load of a case.
#[derive(Debug, Clone, Copy)]
enum Load {
    /// Engineering strain (−).
    Tension(f64),
    /// Centre deflection (m).
    Bending(f64),
    /// End rotation (rad).
    Torsion(f64),
    /// Tip force (N).
    Cantilever(f64),
}

/// Runs the case's test on the particle model of `fibers` (one fiber).
pub fn run_particle_test(case: &Case, fibers: &FiberSet) -> Result<StudyOutput, StudyError> {
    run_particle_study(case, fibers, &|_, _| {})
}

/// `run_particle_test` with `progress(step, steps)` called after each load step.
pub fn run_particle_study(
    case: &Case,
    fibers: &FiberSet,
    progress: &dyn Fn(usize, usize),
) -> Result<StudyOutput, StudyError> {
    let test = match case.test {
        TestSpec::Tension { strain, .. } => Load::Tension(strain),
        TestSpec::ThreePointBending { deflection, .. } => Load::Bending(deflection),
        TestSpec::Torsion { twist, .. } => Load::Torsion(twist),
        TestSpec::Cantilever { tip_force, .. } => Load::Cantilever(tip_force),
        TestSpec::Conductivity(_)
        | TestSpec::YarnTension(_)
        | TestSpec::Capstan(_)
        | TestSpec::ContactPress(_) => {
            return Err(StudyError::Input(format!(
                "`{}` is not a mechanical single-fiber particle test (yarn_tension runs with representation = \"line\")",
                case.test.name()
            )))
        }
    };
    if fibers.fibers.len() != 1 {
        return Err(StudyError::Input(format!(
            "the particle {} test needs exactly one fiber, the geometry has {}",
            case.test.name(),
            fibers.fibers.len()
        )));
    }
    let bending = matches!(test, Load::Bending(_));
    if case.particle.bond_model == BondLaw::Spring && !matches!(test, Load::Tension(_)) {
        return Err(StudyError::Input(format!(
            "particle.bond_model = \"spring\" carries no bending or twist, so the {} test has no \
             stiffness: use bond_model = \"rotational\"",
            case.test.name()
        )));
    }
    let mut model = build_chain_model(case, fibers, bending)?;
    let fiber = &fibers.fibers[0];
    let material = case.material(&fiber.material).expect("validated geometry");
    let (area, second_moment, polar) = section(fiber.radius);
    let range = model.fiber_ranges[0].clone();
    let (first, last) = (range.start, range.end - 1);
    let x0 = model.system.particles.position.clone();
    let chord = sub(x0[last], x0[first]);
    let length = norm(chord);
    let axis = scale(chord, 1.0 / length);
    let transverse = transverse_to(axis);
    let binormal = cross(axis, transverse);
    let l0 = model.spacing[0];
    let steps = case.test.steps();
    let tol = case.particle.equilibrium_tolerance;
    let max_steps = case.particle.max_relaxation_steps;
    let mut readings = Vec::with_capacity(steps);
    let sys = &mut model.system;

    // Supports, and the load scale F_ref of the relaxation stopping rule (linear estimate).
    let force_scale: f64;
    match test {
        Load::Tension(strain) => {
            sys.constrain(&[first], Constraint::frozen());
            sys.constrain(&[last], Constraint::frozen());
            force_scale = material.youngs_modulus * area * strain.abs();
        }
        Load::Bending(deflection) => {
            let centre = (first + last) / 2;
            let fixed = |dirs: Vec<Vec3>| Constraint {
                fixed_translation: dirs,
                ..Constraint::default()
            };
            sys.constrain(&[first], fixed(Constraint::AXES.to_vec()));
            sys.constrain(&[last], fixed(vec![transverse, binormal]));
            // The rigid spin about the fiber axis is a mechanism of the simply supported beam;
            // the centre holds it (no moment about the axis arises in bending).
            sys.constrain(
                &[centre],
                Constraint {
                    fixed_translation: vec![transverse],
                    fixed_rotation: vec![axis],
                    ..Constraint::default()
                },
            );
            force_scale =
                48.0 * material.youngs_modulus * second_moment / length.powi(3) * deflection.abs();
        }
        Load::Torsion(twist) => {
            sys.constrain(&[first], Constraint::frozen());
            sys.constrain(
                &[last],
                Constraint {
                    fixed_translation: vec![transverse, binormal],
                    fixed_rotation: Constraint::AXES.to_vec(),
                    ..Constraint::default()
                },
            );
            force_scale = material.shear_modulus * polar / length * twist.abs() / l0;
        }
        Load::Cantilever(tip_force) => {
            sys.constrain(&[first], Constraint::frozen());
            force_scale = tip_force.abs();
        }
    }
    if !(force_scale.is_finite() && force_scale > 0.0) {
        return Err(StudyError::Input(format!(
            "the {} test has a zero load: set a non-zero test value",
            case.test.name()
        )));
    }
    let opts = RelaxOptions {
        tolerance: tol,
        force_scale: force_scale / steps as f64,
        length_scale: l0,
        max_steps,
    };
    let mut previous = x0.clone();
    for step in 1..=steps {
        let lambda = step as f64 / steps as f64;
        // Predictor: extrapolate the free particles from the last two equilibria.
        let current = sys.particles.position.clone();
        for (x, (c, p)) in sys
            .particles
            .position
            .iter_mut()
            .zip(current.iter().zip(&previous))
        {
            *x = add(*c, sub(*c, *p));
        }
        previous = current;
        // Prescribed displacements and rotations of this load step.
        let load = match test {
            Load::Tension(strain) => {
                let u = strain * lambda * length;
                sys.particles.position[first] = x0[first];
                sys.particles.position[last] = add(x0[last], scale(axis, u));
                strain * lambda
            }
            Load::Bending(deflection) => {
                let centre = (first + last) / 2;
                let p = &mut sys.particles.position;
                p[first] = x0[first];
                let slide = dot(sub(p[last], x0[last]), axis);
                p[last] = add(x0[last], scale(axis, slide));
                let c = p[centre];
                let along = sub(c, scale(transverse, dot(sub(c, x0[centre]), transverse)));
                p[centre] = add(along, scale(transverse, deflection * lambda));
                deflection * lambda
            }
            Load::Torsion(twist) => {
                let p = &mut sys.particles.position;
                p[first] = x0[first];
                let slide = dot(sub(p[last], x0[last]), axis);
                p[last] = add(x0[last], scale(axis, slide));
                sys.particles.orientation[first] = IDENTITY;
                sys.particles.orientation[last] = from_rotation_vector(scale(axis, twist * lambda));
                twist * lambda
            }
            Load::Cantilever(tip_force) => {
                sys.particles.position[first] = x0[first];
                sys.external_forces = vec![(last, scale(transverse, tip_force * lambda))];
                tip_force * lambda
            }
        };
        let report = sys
            .solve_static(&opts)
            .map_err(|m| StudyError::Solver(format!("load step {step}/{steps}: {m}")))?;
        let p = &sys.particles;
        let reading = match test {
            Load::Tension(_) => Reading {
                load,
                displacement: dot(sub(p.position[last], x0[last]), axis),
                rotation: 0.0,
                reaction_force: -dot(p.force[last], axis),
                reaction_moment: 0.0,
                energy: sys.bond_energy,
                iterations: report.steps,
            },
            Load::Bending(_) => {
                let centre = (first + last) / 2;
                Reading {
                    load,
                    displacement: dot(sub(p.position[centre], x0[centre]), transverse),
                    rotation: norm(to_rotation_vector(p.orientation[first])),
                    reaction_force: -dot(p.force[centre], transverse),
                    reaction_moment: 0.0,
                    energy: sys.bond_energy,
                    iterations: report.steps,
                }
            }
            Load::Torsion(_) => Reading {
                load,
                displacement: dot(sub(p.position[last], x0[last]), axis),
                rotation: load,
                reaction_force: -dot(p.force[last], axis),
                reaction_moment: -dot(p.torque[last], axis),
                energy: sys.bond_energy,
                iterations: report.steps,
            },
            Load::Cantilever(_) => Reading {
                load,
                displacement: dot(sub(p.position[last], x0[last]), transverse),
                rotation: norm(to_rotation_vector(p.orientation[last])),
                reaction_force: dot(p.force[first], transverse),
                reaction_moment: dot(p.torque[first], binormal),
                energy: sys.bond_energy,
                iterations: report.steps,
            },
        };
        if ![
            reading.displacement,
            reading.reaction_force,
            reading.reaction_moment,
            reading.energy,
        ]
        .iter()
        .all(|v| v.is_finite())
        {
            return Err(StudyError::Solver(format!(
                "load step {step}/{steps}: non-finite state"
            )));
        }
        readings.push(reading);
        progress(step, steps);
    }

    let mut out = StudyOutput {
        history: History::new(&HISTORY_COLUMNS),
        ..StudyOutput::default()
    };
    for (k, r) in readings.iter().enumerate() {
        out.history.push(vec![
            (k + 1) as f64,
            r.load,
            r.displacement,
            r.rotation,
            r.reaction_force,
            r.reaction_moment,
            r.energy,
            r.iterations as f64,
        ]);
    }
    let final_reading = readings.last().expect("steps ≥ 1");
    let first_reading = &readings[0];
    match test {
        Load::Tension(_) => {
            // Least-squares slope through the origin of reaction force vs strain.
            let (sxy, sxx) = readings.iter().fold((0.0, 0.0), |(a, b), r| {
                (a + r.load * r.reaction_force, b + r.load * r.load)
            });
            out.set("youngs_modulus_pa", sxy / sxx / area);
            out.set("reaction_force_n", final_reading.reaction_force);
        }
        Load::Bending(_) => {
            out.set(
                "bending_stiffness_n_per_m",
                first_reading.reaction_force / first_reading.displacement,
            );
            out.set("reaction_force_n", final_reading.reaction_force);
        }
        Load::Torsion(_) => {
            let k = first_reading.reaction_moment / first_reading.load;
            out.set("torsional_stiffness_nm_per_rad", k);
            out.set("shear_modulus_pa", k * length / polar);
            out.set("reaction_moment_nm", final_reading.reaction_moment);
        }
        Load::Cantilever(_) => {
            out.set("tip_deflection_m", final_reading.displacement);
            let p = &model.system.particles;
            out.set(
                "tip_axial_displacement_m",
                dot(sub(p.position[last], x0[last]), axis),
            );
            out.set("tip_rotation_rad", final_reading.rotation);
            out.set("reaction_force_n", final_reading.reaction_force);
        }
    }
    out.set("particles", model.system.particles.len() as f64);
    out.set("bonds", model.system.bonds.len() as f64);
    out.set("sphere_spacing_m", l0);
    out.set(
        "relaxation_steps",
        readings.iter().map(|r| r.iterations).sum::<usize>() as f64,
    );
    Ok(out)
}

/// A unit vector normal to `axis`: ŷ made orthogonal to it, or ẑ when the axis is near ŷ.
pub fn transverse_to(axis: Vec3) -> Vec3 {
    let guess = if axis[1].abs() < 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    unit_or_zero(sub(guess, scale(axis, dot(guess, axis))))
}
