//! The periodic tests of a resin network (issue 14 item 5) and the calibration of its bond
//! constants on the dense reference network (item 4).
//!
//! **Loading.** No grips: the periodic box is deformed by principal engineering strains
//! ε = (ε_x, ε_y, ε_z) (edges L_k = (1 + ε_k) L_k⁰, the box stays orthogonal) and every state
//! is solved to static equilibrium (`ParticleSystem::solve_static`: Newton, FIRE fallback),
//! the stress being the virial stress of the box. A new state starts from the last one with
//! the affine part of the displacement at the new strains and the fluctuation (and the
//! rotations) scaled by |ε_new|/|ε_old|: exact for a linear network under proportional load.
//! One particle of every connected piece of intact bonds is held in translation (the rigid
//! translations are the only zero modes; an unbonded particle is held whole).
//!
//! **Uniaxial stress** (`resin_tension`): the lateral strains are iterated so that
//! σ_yy = σ_zz = 0 (to 1e-6 σ_xx), by Newton with the lateral stiffness of the undamaged network
//! (from three unit-strain solves, which also give E and ν).
//!
//! **Rupture, event by event.** Between two breaks the network is linear elastic, so every
//! bond's break value B grows in proportion to the strain. From an equilibrium at ε_x with
//! largest break value B_max the next bond breaks at ε_x / B_max: the loading goes there (if
//! it comes before the next load step) by a factor 1 + 1e-6 beyond, the bonds past their
//! critical load break (`compute_forces(true)`), and the state is re-solved at the same
//! strain until no more bonds break (a cascade). The peak stress is reached at a break, so
//! the stress–strain curve does not depend on the load steps, and at fixed stiffness it scales
//! exactly with the critical force F_c (in the small-strain limit): the strength calibration
//! is one run.

use crate::bridge::case::{Case, CaseError};
use crate::bridge::convert::network::{
    affine_constants, affine_moduli, bond_length_moment, network_system, shear_ratio,
    BondConstants, ResinTargets,
};
use crate::bridge::geometry::ParticleSet;
use crate::bridge::output::report::{StudyError, StudyOutput};
use crate::conduction::{periodic_conductivity, PeriodicLink};
use crate::math::vector::*;
use crate::particle::neighbor::Domain;
use crate::particle::relax::RelaxOptions;
use crate::particle::state::{Constraint, NO_CONSTRAINT};
use crate::particle::system::ParticleSystem;

/// Relative overshoot of the strain at which the next bond is predicted to break.
const EVENT_OVERSHOOT: f64 = 1e-6;

/// Lateral stresses of a uniaxial state: |σ_yy|, |σ_zz| ≤ this × |σ_xx|.
const LATERAL_TOLERANCE: f64 = 1e-4;

/// Lateral iterations of one uniaxial state.
const MAX_LATERAL_ITERATIONS: usize = 40;

/// Strain of the unit-strain solves (−).
const PROBE_STRAIN: f64 = 1e-5;

/// A tension test stops when the stress has fallen below this fraction of its peak.
pub const FAILURE_FRACTION: f64 = 0.05;

/// The strength calibration stops when the stress has fallen below this fraction of its peak
/// (the peak is behind: a strained brittle network does not regain it).
const CALIBRATION_FAILURE_FRACTION: f64 = 0.5;

/// Break events in one run before it gives up.
const MAX_EVENTS: usize = 20_000;

/// A network in its periodic box with the reference state of the loading.
pub struct NetworkModel {
    pub system: ParticleSystem,
    /// Positions and box at zero strain.
    reference: Vec<Vec3>,
    reference_domain: Domain,
    /// The box's displacement gradient H of the current state (F = I + H, upper triangular).
    gradient: [Vec3; 3],
    /// Static-solve options; the force scale is set per state.
    opts: RelaxOptions,
    /// Sphere diameter of the force scale (m).
    diameter: f64,
    /// Newton (or FIRE) iterations so far.
    pub iterations: usize,
}

/// One equilibrium state of a loading.
#[derive(Debug, Clone, Copy)]
pub struct NetworkState {
    pub strain: Vec3,
    pub stress: [Vec3; 3],
    pub broken: usize,
}

impl NetworkModel {
    /// The model of `set` with bond `constants` (the case's material and `[particle]`).
    pub fn new(
        case: &Case,
        set: &ParticleSet,
        constants: &BondConstants,
        packed: usize,
    ) -> Result<NetworkModel, StudyError> {
        let material = case
            .material(&set.material)
            .ok_or_else(|| StudyError::Input(format!("unknown material `{}`", set.material)))?;
        let system = network_system(set, material, constants, &case.particle, packed);
        let diameter = 2.0 * set.radii.iter().copied().fold(0.0, f64::max);
        Ok(NetworkModel::from_system(case, system, diameter))
    }

    /// The model of any bonded `system` in a periodic box (an infused geometry,
    /// `bridge::convert::infused_model`) at zero strain; `diameter` (m) is the length scale of
    /// the static solves' tolerance.
    pub fn from_system(case: &Case, mut system: ParticleSystem, diameter: f64) -> NetworkModel {
        hold_pieces(&mut system);
        NetworkModel {
            reference: system.particles.position.clone(),
            reference_domain: system.domain,
            gradient: [[0.0; 3]; 3],
            opts: RelaxOptions {
                tolerance: case.particle.equilibrium_tolerance,
                force_scale: 1.0,
                length_scale: diameter,
                max_steps: case.particle.max_relaxation_steps,
            },
            system,
            diameter,
            iterations: 0,
        }
    }

    /// The box strains of the current state: the diagonal of its displacement gradient.
    pub fn strain(&self) -> Vec3 {
        [
            self.gradient[0][0],
            self.gradient[1][1],
            self.gradient[2][2],
        ]
    }

    /// Moves to the box strains `target` (predictor of the module doc) and solves statics.
    pub fn solve_at(&mut self, target: Vec3) -> Result<(), StudyError> {
        let [x, y, z] = target;
        self.solve_at_gradient([[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]])
    }

    /// Moves to the box displacement gradient `target` (H, upper triangular: the box and the
    /// reference positions mapped by F = I + H about the box corner, [`Domain::deformed`]; the
    /// fluctuation of the last state scaled by |H_new|/|H_old|, the predictor of the module
    /// doc) and solves statics.
    pub fn solve_at_gradient(&mut self, target: [Vec3; 3]) -> Result<(), StudyError> {
        let magnitude = |h: &[Vec3; 3]| h.iter().flatten().map(|e| e * e).sum::<f64>().sqrt();
        let old = magnitude(&self.gradient);
        let s = if old > 0.0 {
            magnitude(&target) / old
        } else {
            0.0
        };
        let lo = self.reference_domain.lo;
        let deformation = |h: &[Vec3; 3]| -> [Vec3; 3] {
            std::array::from_fn(|k| {
                std::array::from_fn(|j| if j == k { 1.0 + h[k][j] } else { h[k][j] })
            })
        };
        let (f_old, f_new) = (deformation(&self.gradient), deformation(&target));
        let p = &mut self.system.particles;
        for (i, x) in p.position.iter_mut().enumerate() {
            let d = sub(self.reference[i], lo);
            for k in 0..3 {
                let affine_old = lo[k] + (0..3).map(|j| f_old[k][j] * d[j]).sum::<f64>();
                let affine_new = lo[k] + (0..3).map(|j| f_new[k][j] * d[j]).sum::<f64>();
                x[k] = affine_new + s * (x[k] - affine_old);
            }
        }
        for q in &mut p.orientation {
            *q = from_rotation_vector(scale(to_rotation_vector(*q), s));
        }
        self.system.domain = self.reference_domain.deformed(f_new);
        self.gradient = target;
        let kn = self
            .system
            .bonds
            .stiffness
            .iter()
            .map(|k| k.normal)
            .fold(0.0, f64::max);
        let strain_scale = target.iter().flatten().fold(0.0f64, |m, e| m.max(e.abs()));
        self.opts.force_scale = kn * self.diameter * strain_scale.max(1e-12);
        let report = self.system.solve_static(&self.opts).map_err(|e| {
            StudyError::Solver(format!(
                "the network at the box displacement gradient {target:?} did not reach \
                 equilibrium: {e}"
            ))
        })?;
        self.iterations += report.steps;
        self.system.compute_forces(false);
        Ok(())
    }

    /// The current state: strains, virial stress, broken bonds.
    pub fn state(&self) -> NetworkState {
        NetworkState {
            strain: self.strain(),
            stress: self.system.virial_stress().expect("periodic box"),
            broken: self.system.bonds.broken.iter().filter(|&&b| b).count(),
        }
    }

    /// The largest break value of the intact bonds.
    fn max_break_value(&self) -> f64 {
        (0..self.system.bonds.len())
            .map(|k| self.system.bond_break_value(k))
            .fold(0.0, f64::max)
    }

    /// Breaks the bonds past their critical loads at the current state; how many broke.
    fn break_bonds(&mut self) -> usize {
        let before = self.system.broken_log.len();
        self.system.compute_forces(true);
        let broke = self.system.broken_log.len() - before;
        if broke > 0 {
            hold_pieces(&mut self.system);
        }
        broke
    }

    /// σ_ij per unit ε_j (Pa) from three unit-strain solves of the undamaged network; the
    /// model is back at zero strain afterwards.
    pub fn stiffness_columns(&mut self) -> Result<[Vec3; 3], StudyError> {
        self.stiffness_columns_at(PROBE_STRAIN)
    }

    /// [`Self::stiffness_columns`] from solves at the box strain `strain` (−).
    pub fn stiffness_columns_at(&mut self, strain: f64) -> Result<[Vec3; 3], StudyError> {
        let mut c = [[0.0; 3]; 3];
        for j in 0..3 {
            let mut e = [0.0; 3];
            e[j] = strain;
            self.solve_at(e)?;
            let s = self.state().stress;
            for (i, row) in c.iter_mut().enumerate() {
                row[j] = s[i][i] / strain;
            }
            self.reset();
        }
        Ok(c)
    }

    /// Back to the reference state (intact bonds are kept as they are).
    fn reset(&mut self) {
        self.system.particles.position.clone_from(&self.reference);
        for q in &mut self.system.particles.orientation {
            *q = IDENTITY;
        }
        self.system.domain = self.reference_domain;
        self.gradient = [[0.0; 3]; 3];
    }

    /// Simple shear in the plane (a, b), a < b: the box and the network sheared by
    /// F = I + γ e_a ⊗ e_b (the box becomes triclinic: tilt γ L_b); G = ½(σ_ab + σ_ba)/γ (Pa).
    pub fn simple_shear_modulus(
        &mut self,
        a: usize,
        b: usize,
        gamma: f64,
    ) -> Result<f64, StudyError> {
        assert!(
            a < b,
            "a simple shear of the box keeps F upper triangular: a < b"
        );
        let mut h = [[0.0; 3]; 3];
        h[a][b] = gamma;
        self.solve_at_gradient(h)?;
        let s = self.state().stress;
        self.reset();
        Ok(0.5 * (s[a][b] + s[b][a]) / gamma)
    }

    /// Pure shear in the plane (a, b): ε_a = γ/2, ε_b = −γ/2; G = (σ_aa − σ_bb)/(2γ) (Pa).
    pub fn pure_shear_modulus(
        &mut self,
        a: usize,
        b: usize,
        gamma: f64,
    ) -> Result<f64, StudyError> {
        let mut e = [0.0; 3];
        e[a] = 0.5 * gamma;
        e[b] = -0.5 * gamma;
        self.solve_at(e)?;
        let s = self.state().stress;
        self.reset();
        Ok((s[a][a] - s[b][b]) / (2.0 * gamma))
    }
}

/// Holds one particle of every connected piece of intact bonds in translation (and, when
/// rotations are a zero mode — rotational bonds with k_s = 0 — in rotation); an unbonded
/// particle is frozen.
fn hold_pieces(system: &mut ParticleSystem) {
    let n = system.particles.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut degree = vec![0usize; n];
    for (k, &[a, b]) in system.bonds.pair.iter().enumerate() {
        if system.bonds.broken[k] {
            continue;
        }
        degree[a] += 1;
        degree[b] += 1;
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let spin_free = system.bond_law == crate::particle::system::BondLaw::Rotational
        && system.bonds.stiffness.iter().all(|k| k.shear == 0.0);
    system.constraints.clear();
    system.particles.constraint.fill(NO_CONSTRAINT);
    let translation = Constraint {
        fixed_translation: Constraint::AXES.to_vec(),
        fixed_rotation: if spin_free {
            Constraint::AXES.to_vec()
        } else {
            Vec::new()
        },
        ..Constraint::default()
    };
    let (mut held, mut frozen) = (Vec::new(), Vec::new());
    for (i, &d) in degree.iter().enumerate() {
        if d == 0 {
            frozen.push(i);
        } else if find(&mut parent, i) == i {
            held.push(i);
        }
    }
    system.constrain(&held, translation);
    system.constrain(&frozen, Constraint::frozen());
}

/// Solves the uniaxial-stress state at axial strain `ex`: the lateral strains start in
/// proportion to the last state's (from −ν ε_x at the start) and are iterated to
/// σ_yy = σ_zz = 0 by Newton on the lateral stiffness `lateral` = ∂(σ_yy, σ_zz)/∂(ε_y, ε_z),
/// which Broyden's update keeps current as bonds break.
pub fn uniaxial(
    model: &mut NetworkModel,
    ex: f64,
    lateral: &mut [[f64; 2]; 2],
    poisson_ratio: f64,
) -> Result<NetworkState, StudyError> {
    let old = model.strain();
    let mut e = if old[0] != 0.0 {
        [ex, old[1] * ex / old[0], old[2] * ex / old[0]]
    } else {
        [ex, -poisson_ratio * ex, -poisson_ratio * ex]
    };
    let mut last: Option<([f64; 2], [f64; 2])> = None;
    for _ in 0..MAX_LATERAL_ITERATIONS {
        model.solve_at(e)?;
        let s = model.state().stress;
        let r = [s[1][1], s[2][2]];
        if r[0].abs().max(r[1].abs()) <= LATERAL_TOLERANCE * s[0][0].abs() {
            return Ok(model.state());
        }
        if let Some((e_old, r_old)) = last {
            // Broyden: J += (Δr − J Δe) Δeᵀ / |Δe|².
            let de = [e[1] - e_old[0], e[2] - e_old[1]];
            let dr = [r[0] - r_old[0], r[1] - r_old[1]];
            let d2 = de[0] * de[0] + de[1] * de[1];
            if d2 > 0.0 {
                for a in 0..2 {
                    let miss = dr[a] - lateral[a][0] * de[0] - lateral[a][1] * de[1];
                    for b in 0..2 {
                        lateral[a][b] += miss * de[b] / d2;
                    }
                }
            }
        }
        last = Some(([e[1], e[2]], r));
        let j = *lateral;
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        e[1] -= (j[1][1] * r[0] - j[0][1] * r[1]) / det;
        e[2] -= (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
    }
    Err(StudyError::Solver(format!(
        "the lateral stresses of the uniaxial state at strain {ex:.3e} did not vanish in \
         {MAX_LATERAL_ITERATIONS} iterations"
    )))
}

/// The elastic constants of a network along x from its stiffness columns: E = 1/S_xx,
/// ν_xy = −S_yx/S_xx, ν_xz = −S_zx/S_xx (S = C⁻¹), and the lateral block of C.
pub struct ElasticX {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub lateral: [[f64; 2]; 2],
}

pub fn elastic_x(c: &[Vec3; 3]) -> ElasticX {
    // Solve C e = (1, 0, 0): e = first column of S.
    let m = *c;
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let s00 = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    let s10 = -(m[1][0] * m[2][2] - m[1][2] * m[2][0]) / det;
    let s20 = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    ElasticX {
        youngs_modulus: 1.0 / s00,
        poisson_ratio: -0.5 * (s10 + s20) / s00,
        lateral: [[m[1][1], m[1][2]], [m[2][1], m[2][2]]],
    }
}

/// A uniaxial tension run to failure, break by break.
pub struct TensionRun {
    /// Every equilibrium state: load steps, break events (before the bonds break) and the
    /// states after each cascade.
    pub states: Vec<NetworkState>,
    pub elastic: ElasticX,
    /// Peak σ_xx (Pa) and ε_x at the peak.
    pub strength: f64,
    pub failure_strain: f64,
    /// Whether the stress fell below the failure fraction of the peak within the strain.
    pub failed: bool,
    pub events: usize,
}

/// Stretches `model` along x to `strain` in `steps` load steps (uniaxial stress), breaking
/// bonds event by event; stops once the network has failed (σ_xx below `failure_fraction` of
/// its peak). `step_done(k)` after load step k.
pub fn tension_run(
    model: &mut NetworkModel,
    strain: f64,
    steps: usize,
    failure_fraction: f64,
    mut step_done: impl FnMut(usize, &NetworkModel) -> Result<(), StudyError>,
) -> Result<TensionRun, StudyError> {
    let elastic = elastic_x(&model.stiffness_columns()?);
    let mut lateral = elastic.lateral;
    let nu = elastic.poisson_ratio;
    let mut states = Vec::new();
    let (mut peak, mut at_peak, mut failed, mut events) = (0.0f64, 0.0, false, 0usize);
    let breaks = model.system.rupture.enabled;
    'load: for k in 1..=steps {
        let target = strain * k as f64 / steps as f64;
        loop {
            let ex = model.strain()[0];
            let b = if breaks { model.max_break_value() } else { 0.0 };
            let next = if b > 0.0 && ex > 0.0 {
                ex / b * (1.0 + EVENT_OVERSHOOT)
            } else {
                f64::INFINITY
            };
            // From zero strain the break values are not known yet: a first elastic state.
            let first = if ex == 0.0 {
                PROBE_STRAIN
            } else {
                f64::INFINITY
            };
            let to = next.min(target).min(first);
            let state = uniaxial(model, to, &mut lateral, nu)?;
            states.push(state);
            if state.stress[0][0] > peak {
                peak = state.stress[0][0];
                at_peak = to;
            }
            let mut broke = 0;
            if breaks {
                loop {
                    let n = model.break_bonds();
                    if n == 0 {
                        break;
                    }
                    broke += n;
                    events += 1;
                    if events > MAX_EVENTS {
                        return Err(StudyError::Solver(format!(
                            "more than {MAX_EVENTS} break events: the network breaks bond by \
                             bond without failing; lower test.strain"
                        )));
                    }
                    match uniaxial(model, to, &mut lateral, nu) {
                        Ok(_) => {}
                        // A network falling apart has no uniaxial state: it has failed.
                        Err(_) if peak > 0.0 => {
                            failed = true;
                            break;
                        }
                        Err(e) => return Err(e),
                    }
                }
            }
            if broke > 0 {
                let after = model.state();
                states.push(after);
                if failed || after.stress[0][0] < failure_fraction * peak {
                    failed = true;
                    step_done(k, model)?;
                    break 'load;
                }
            }
            if to >= target {
                break;
            }
        }
        step_done(k, model)?;
    }
    Ok(TensionRun {
        states,
        elastic,
        strength: peak,
        failure_strain: at_peak,
        failed,
        events,
    })
}

/// Effective conductivity κ_xx… column along `axis` of a network with bond conductance `g`.
pub fn network_conductivity(set: &ParticleSet, g: f64, axis: usize) -> Result<Vec3, StudyError> {
    let domain = set.domain();
    let links: Vec<PeriodicLink> = set
        .bonds
        .iter()
        .map(|&[i, j]| PeriodicLink {
            i,
            j,
            g,
            r: domain.minimum_image(sub(set.positions[i], set.positions[j])),
        })
        .collect();
    let volume = set.periodic_box.length.iter().product::<f64>();
    periodic_conductivity(set.positions.len(), &links, volume, axis)
        .map(|(kappa, _)| kappa)
        .map_err(|e| StudyError::Solver(format!("network conductivity: {e}")))
}

/// What a study needs calibrated: the stiffnesses, the strength (with the stiffnesses), the
/// conductance along an axis (the study's own: the dense network is exact along it).
#[derive(Debug, Clone, Copy, Default)]
pub struct Needs {
    pub mechanics: bool,
    pub strength: bool,
    pub conduction: Option<usize>,
}

/// The stiffness calibration and what the dense network reaches with it.
#[derive(Debug, Clone, Copy)]
pub struct Mechanics {
    /// E_target / E of the dense network with the affine stiffnesses.
    pub stiffness_factor: f64,
    /// E, ν and G of the dense network with the calibrated stiffnesses (measured; G the mean
    /// of the pure-shear moduli of the three coordinate planes).
    pub dense_youngs_modulus: f64,
    pub dense_poisson_ratio: f64,
    pub dense_shear_modulus: f64,
    /// Affine G of the calibrated stiffnesses.
    pub affine_shear_modulus: f64,
}

/// The bond constants of a network, calibrated on its dense reference (module doc of
/// `bridge::convert::network`), with the figures of the calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub targets: ResinTargets,
    pub affine: BondConstants,
    pub constants: BondConstants,
    pub bond_length_moment: f64,
    pub shear_ratio: f64,
    pub clamped: bool,
    pub reference_bonds_per_particle: f64,
    pub mechanics: Option<Mechanics>,
    pub strength_factor: Option<f64>,
    pub conductance_factor: Option<f64>,
}

/// Pure-shear strain of the shear solves (−).
pub const SHEAR_PROBE: f64 = 1e-5;

/// The calibration of `needs` ([`calibrate`]) and the case's network with the calibrated bond
/// constants (breakable only if `needs.strength` calibrated a critical force).
pub fn calibrated_model(
    case: &Case,
    needs: Needs,
) -> Result<(Calibration, NetworkModel), StudyError> {
    let calibration = calibrate(case, needs)?;
    let (set, summary) = case.particle_set().expect("checked: a network");
    let model = NetworkModel::new(case, set, &calibration.constants, summary.packed_particles)?;
    Ok((calibration, model))
}

/// Calibrates the bond constants on the case's dense reference network: the affine law, then
/// with `needs.mechanics` one set of unit-strain solves rescales k_n, k_s to the target E;
/// with `needs.strength` one tension run to failure along x (with the rescaled stiffnesses)
/// rescales F_c to σ_c; with `needs.conduction` one conductivity solve along its axis rescales
/// g to κ. What is not
/// needed keeps its affine value (F_c: unbreakable).
pub fn calibrate(case: &Case, needs: Needs) -> Result<Calibration, StudyError> {
    let (set, summary) = case
        .particle_set()
        .ok_or_else(|| StudyError::Input("the test runs on a resin network".into()))?;
    let reference = case.reference_network().expect("a network has a reference");
    calibrate_on(
        case,
        reference,
        &set.material,
        summary.packed_particles,
        needs,
    )
}

/// [`calibrate`] on a given dense `reference` network of the resin `material` (a name), whose
/// spheres share the box volume of `packed` spheres (the masses of the mechanical runs): the
/// bulk reference of an infused geometry (`[infusion]`).
pub fn calibrate_on(
    case: &Case,
    reference: &ParticleSet,
    material: &str,
    packed: usize,
    needs: Needs,
) -> Result<Calibration, StudyError> {
    let material = case
        .material(material)
        .ok_or_else(|| StudyError::Input(format!("unknown material `{material}`")))?;
    let targets = ResinTargets::new(&case.resin, material)?;
    if needs.strength && targets.tensile_strength.is_none() {
        return Err(StudyError::Input(
            "the test breaks bonds: give `resin.tensile_strength` or the material's \
             tensile_strength (Pa)"
                .into(),
        ));
    }
    if needs.conduction.is_some() && targets.conductivity.is_none() {
        return Err(StudyError::Input(
            "the conductivity test needs `resin.conductivity` or the material's conductivity \
             (W/(m K))"
                .into(),
        ));
    }
    let (r, clamped) = shear_ratio(targets.poisson_ratio);
    let mechanical = needs.mechanics || needs.strength;
    if clamped && mechanical {
        eprintln!(
            "warning: the resin's Poisson ratio {:.3} is above 1/4, the largest a network of \
             normal and shear bonds reaches affinely: k_s = 0 (ν = 1/4 affinely); the summary \
             reports the shear modulus reached (calibration.dense_shear_modulus_pa)",
            targets.poisson_ratio
        );
    }
    let affine = affine_constants(reference, &targets);
    let s = bond_length_moment(reference);
    let elastic = |c: BondConstants| BondConstants {
        critical_force: f64::INFINITY,
        ..c
    };
    let mut constants = elastic(affine);
    let mechanics = if mechanical {
        let mut dense = NetworkModel::new(case, reference, &elastic(affine), packed)?;
        let measured = elastic_x(&dense.stiffness_columns()?);
        let stiffness_factor = targets.youngs_modulus / measured.youngs_modulus;
        constants.normal_stiffness *= stiffness_factor;
        constants.shear_stiffness *= stiffness_factor;
        let mut calibrated = NetworkModel::new(case, reference, &constants, packed)?;
        let dense_elastic = elastic_x(&calibrated.stiffness_columns()?);
        let mut g = 0.0;
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            g += calibrated.pure_shear_modulus(a, b, SHEAR_PROBE)? / 3.0;
        }
        let (_, affine_g, _) =
            affine_moduli(s, constants.normal_stiffness, constants.shear_stiffness);
        Some(Mechanics {
            stiffness_factor,
            dense_youngs_modulus: dense_elastic.youngs_modulus,
            dense_poisson_ratio: dense_elastic.poisson_ratio,
            dense_shear_modulus: g,
            affine_shear_modulus: affine_g,
        })
    } else {
        None
    };
    let strength_factor = if needs.strength {
        let sigma = targets.tensile_strength.expect("checked");
        let breaking = BondConstants {
            critical_force: affine.critical_force,
            ..constants
        };
        let mut run_model = NetworkModel::new(case, reference, &breaking, packed)?;
        let strain = 20.0 * sigma / targets.youngs_modulus;
        let run = tension_run(
            &mut run_model,
            strain,
            20,
            CALIBRATION_FAILURE_FRACTION,
            |_, _| Ok(()),
        )?;
        if !run.failed {
            return Err(StudyError::Solver(format!(
                "the dense network did not fail by strain {strain:.3e} in the strength \
                 calibration"
            )));
        }
        let factor = sigma / run.strength;
        constants.critical_force = affine.critical_force * factor;
        Some(factor)
    } else {
        None
    };
    let conductance_factor = if let Some(axis) = needs.conduction {
        let kappa = targets.conductivity.expect("checked");
        let measured = network_conductivity(reference, affine.conductance, axis)?[axis];
        let factor = kappa / measured;
        constants.conductance = affine.conductance * factor;
        Some(factor)
    } else {
        None
    };
    Ok(Calibration {
        targets,
        affine,
        constants,
        bond_length_moment: s,
        shear_ratio: r,
        clamped,
        reference_bonds_per_particle: 2.0 * reference.bonds.len() as f64
            / reference.positions.len() as f64,
        mechanics,
        strength_factor,
        conductance_factor,
    })
}

impl Calibration {
    /// The `calibration.*` summary keys.
    pub fn report(&self, out: &mut StudyOutput) {
        let t = &self.targets;
        let c = &self.constants;
        out.set(
            "calibration.reference_bonds_per_particle",
            self.reference_bonds_per_particle,
        );
        out.set(
            "calibration.bond_length_moment_per_m",
            self.bond_length_moment,
        );
        if let Some(m) = &self.mechanics {
            out.set("calibration.target_youngs_modulus_pa", t.youngs_modulus);
            out.set("calibration.target_poisson_ratio", t.poisson_ratio);
            out.set("calibration.shear_stiffness_ratio", self.shear_ratio);
            out.summary.insert(
                "calibration.poisson_ratio_clamped".into(),
                self.clamped.into(),
            );
            out.set(
                "calibration.affine_normal_stiffness_n_per_m",
                self.affine.normal_stiffness,
            );
            out.set("calibration.stiffness_factor", m.stiffness_factor);
            out.set("calibration.normal_stiffness_n_per_m", c.normal_stiffness);
            out.set("calibration.shear_stiffness_n_per_m", c.shear_stiffness);
            out.set(
                "calibration.dense_youngs_modulus_pa",
                m.dense_youngs_modulus,
            );
            out.set("calibration.dense_poisson_ratio", m.dense_poisson_ratio);
            out.set("calibration.dense_shear_modulus_pa", m.dense_shear_modulus);
            out.set(
                "calibration.affine_shear_modulus_pa",
                m.affine_shear_modulus,
            );
        }
        if let (Some(f), Some(sigma)) = (self.strength_factor, t.tensile_strength) {
            out.set("calibration.target_tensile_strength_pa", sigma);
            out.set(
                "calibration.affine_critical_force_n",
                self.affine.critical_force,
            );
            out.set("calibration.strength_factor", f);
            out.set("calibration.critical_force_n", c.critical_force);
        }
        if let (Some(f), Some(kappa)) = (self.conductance_factor, t.conductivity) {
            out.set("calibration.target_conductivity_w_per_mk", kappa);
            out.set(
                "calibration.affine_conductance_w_per_k",
                self.affine.conductance,
            );
            out.set("calibration.conductance_factor", f);
            out.set("calibration.conductance_w_per_k", c.conductance);
        }
    }
}

/// The network's own figures in a study's summary: particles, bonds, ⟨N⟩, porosity.
pub fn network_summary(case: &Case, out: &mut StudyOutput) {
    if let Some((set, summary)) = case.particle_set() {
        out.count("particles", set.positions.len());
        out.count("bonds", set.bonds.len());
        out.set("mean_bonds_per_particle", summary.mean_bonds_per_particle);
        out.set("porosity", summary.porosity);
        out.set("packing_fraction", summary.packing_fraction);
    }
}

/// The `[particle]` keys a network test reads: `bond_model`, `bond_damping_ratio`,
/// `rupture.criterion`, `rupture.smoothing`, `timestep`, `damping`, `equilibrium_tolerance`,
/// `max_relaxation_steps`. The others are fiber-chain or contact settings, or set by the
/// calibration (the critical loads): an error names the key.
pub fn check_network_settings(case: &Case, path: &std::path::Path) -> Result<(), CaseError> {
    let p = &case.particle;
    let r = &p.rupture;
    let contact_default = crate::particle::settings::ContactSettings::default();
    let unused = [
        (
            "particle.sphere_spacing",
            p.sphere_spacing.is_some(),
            "the network's spheres are packed",
        ),
        (
            "particle.sphere_diameter",
            p.sphere_diameter.is_some(),
            "the network's spheres are packed (geometry.diameter)",
        ),
        (
            "particle.contact",
            p.contact != contact_default,
            "the bonded network has no contacts",
        ),
        (
            "particle.rupture.enabled",
            r.enabled,
            "resin_tension always breaks bonds, the other network tests never",
        ),
        (
            "particle.rupture.normal_force",
            r.normal_force.is_some(),
            "the critical loads are calibrated from resin.tensile_strength",
        ),
        (
            "particle.rupture.shear_force",
            r.shear_force.is_some(),
            "the critical loads are calibrated from resin.tensile_strength",
        ),
        (
            "particle.rupture.bending_torque",
            r.bending_torque.is_some(),
            "the critical loads are calibrated from resin.tensile_strength",
        ),
        (
            "particle.rupture.twisting_torque",
            r.twisting_torque.is_some(),
            "the critical loads are calibrated from resin.tensile_strength",
        ),
        (
            "particle.rupture.temperature",
            r.temperature.is_some(),
            "the network tests are isothermal",
        ),
    ];
    for (key, given, why) in unused {
        if given {
            return Err(CaseError::new(
                path,
                key,
                format!(
                    "is not read by the {} test on a resin network ({why}); remove it",
                    case.test.kind
                ),
            ));
        }
    }
    Ok(())
}

/// Uniaxial strain of the exported network deck (−).
pub const EXPORT_STRAIN: f64 = 1e-5;

/// `export-lammps` of a network: its particle system with the bonds calibrated as the case's
/// test calibrates them (the strength too for `resin_tension`; the conductance is not
/// exported) and a uniaxial-strain script ([`crate::bridge::convert::export_lammps::export_network`]);
/// an explicit `resin_tension` exports its own run
/// ([`crate::bridge::study::resin_tension::export_explicit_deck`]).
pub fn export_network_deck(case: &Case, dir: &std::path::Path) -> Result<(), StudyError> {
    if let Some(done) = super::resin_tension::export_explicit_deck(case, dir) {
        return done;
    }
    let needs = Needs {
        mechanics: true,
        strength: case.test.kind == "resin_tension",
        conduction: None,
    };
    let calibration = calibrate(case, needs)?;
    let (set, summary) = case.particle_set().expect("a network");
    let model = NetworkModel::new(case, set, &calibration.constants, summary.packed_particles)?;
    crate::bridge::convert::export_lammps::export_network(
        &case.name,
        &model.system,
        crate::bridge::convert::export_lammps::NetworkDeck::UniaxialStrain {
            axis: 0,
            strain: EXPORT_STRAIN,
        },
        dir,
    )
}

/// Dissipation D = uᵀ C u (W·s, per unit time at unit rate) of the bond dampers when every
/// sphere moves with the velocity of its displacement from the reference state (the relative
/// velocity of a bond's ends is r − r₀, r in minimum image; the angular velocities the
/// rotation vectors of the orientations). For a small oscillation ε(t) = ε̂ sin ωt much slower
/// than the bonds (ω√(m/k) ≪ 1) the velocity field is ω cos ωt times this displacement field,
/// so ω D π is the energy the dampers dissipate per cycle (bpm/spring: normal damping only).
pub fn damping_dissipation(system: &ParticleSystem) -> f64 {
    use crate::particle::bond::BondAxis;
    use crate::particle::bond_rotational::rotational_damping;
    let spring = system.bond_law == crate::particle::system::BondLaw::Spring;
    let mut dissipation = 0.0;
    for k in 0..system.bonds.len() {
        if system.bonds.broken[k] {
            continue;
        }
        let (mut a, mut b) = system.bond_ends(k);
        a.v = sub(sub(a.x, b.x), system.bonds.rest_vector[k]);
        b.v = [0.0; 3];
        a.omega = to_rotation_vector(a.q);
        b.omega = to_rotation_vector(b.q);
        let mut g = system.bonds.damping[k];
        if spring {
            g.sliding = 0.0;
            g.rolling = 0.0;
            g.twisting = 0.0;
        }
        let loads = rotational_damping(&a, &b, &BondAxis::between(&a, &b), &g);
        dissipation -=
            dot(loads.force_a, a.v) + dot(loads.torque_a, a.omega) + dot(loads.torque_b, b.omega);
    }
    dissipation
}
