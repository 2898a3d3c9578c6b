//! Damage and failure of fibers in the line model: a cohesive (crack-band) softening law or a
//! brittle critical-force criterion, one scalar damage D ∈ [0, 1] per **segment**.
//!
//! Why per segment: the axial strain lives on the segment, and a segment with D = 1 separates its
//! two nodes, so the fiber splits into two pieces there. The segment's stretch stiffness E A and
//! the bending/twist stiffnesses of the (one or two) joints at its ends scale by (1 − D); a joint
//! between two segments takes the smaller integrity min(1 − D_a, 1 − D_b) (`BeamModel::integrity`).
//!
//! Equivalent strain of segment s (documented weights w_b, w_t; defaults 1 and ½):
//!
//!   ε_eq = √( ⟨ε + w_b ε_b⟩₊² + (w_t γ)² ),   ε_b = r |φ_b − φ_b⁰| / l̄,   γ = r |φ_t − φ_t⁰| / l̄,
//!
//! with ε = |e|/l₀ − 1 the segment's axial strain and ε_b, γ the larger surface bending strain and
//! surface shear strain of the joints at its two ends. With the defaults, ε + ε_b is the largest
//! fiber strain of the section (tension side) and γ/2 the principal strain of pure twist.
//!
//! Cohesive law (crack band). The history variable κ = max over time of ε_eq (κ ≥ ε₀); the stress
//! on the envelope is σ(κ) = E κ up to the onset strain ε₀ (strength σ₀ = E ε₀), then
//!
//!   bilinear:    σ = σ₀ (ε_f − κ)/(ε_f − ε₀),  ε_f = 2 G_f / (σ₀ l_e)
//!   exponential: σ = σ₀ exp(−(κ − ε₀)/ε_s),    ε_s = G_f / (σ₀ l_e) − ε₀/2
//!
//! so that the area under σ(ε_eq) times the band volume A l_e is G_f A whatever the segment length
//! l_e = l₀ (mesh objectivity). Damage D = 1 − σ(κ)/(E κ); unloading and reloading follow the
//! damaged secant (1 − D) E (no healing: κ never decreases). Both laws need ε_f > ε₀ (resp.
//! ε_s > 0), i.e. l_e < 2 E G_f / σ₀²; a longer segment is refused with the keys to change. The
//! exponential law is cut where σ has fallen to 10⁻⁶ σ₀. The dissipated energy of a segment is
//! A l_e g(κ), g(κ) = ∫₀^κ σ dε − ½ σ(κ) κ (the area of the law to κ minus the recoverable secant
//! energy); g = G_f / l_e at the cut.
//!
//! Critical-force law (brittle): a segment breaks (D: 0 → 1) when
//! B = max(N/N_c, |M_b|/M_bc, |M_t|/M_tc) ≥ 1, with N = E A ε its axial force and M_b, M_t the
//! largest bending and twisting moments of its end joints; its dissipation is the drop of the
//! elastic energy at fixed load through the cut and the re-equilibration (the stored energy the
//! break releases, which an energy balance W_ext − E_elastic also finds).
//!
//! Localization: a uniform bar has identical segments, and a softening law would then soften all of
//! them at once (dissipating N times G_f A). The physical solution localizes in one band, so each
//! fiber has at most one softening segment at a time: the first to pass onset (the largest
//! ε_eq/ε₀, ties to the lower index); the others stay elastic until it breaks.
//!
//! Stepping (`advance`): D is held fixed in each Newton solve and updated after convergence
//! (staggered). A step that takes a segment past onset (or B past 1) by more than a relative 10⁻⁴
//! is cut back to the onset by secant interpolation of the load factor, so the peak matches the
//! input strength. After each damage update the fixed-load equilibrium is re-solved until D stops
//! changing. A change of stiffness that Newton cannot absorb in one go is applied gradually (the
//! integrity is blended from old to new in halving sub-steps).
//!
//! Under displacement control a snap-back (the stored energy of the rest exceeds G_f A) makes the
//! fixed point unstable (the excess ε_eq − κ grows with κ, here by > 10 % per iteration): no
//! quasi-static path follows. Then,
//! and when Newton cannot reach the equilibrium after a change in two halvings, the break is
//! released dynamically at the fixed load ([`super::release`]: Newmark with mass-proportional
//! damping until the motion has decayed and the static residual converges); the history records
//! the load drop and the dynamic rows, and the damping's dissipation is reported
//! ([`Damage::damping_energy`]). With `release = None` the fixed point is iterated through to the
//! cut at fixed load instead (the quasi-static jump, whose released energy is then unaccounted).
//!
//! A cut segment takes no part in contact, and the pieces on either side of it are separate
//! fibers for contact (`Solver::cut_contact`).
//!
//! Broken segments keep a residual integrity of 10⁻⁸ ([`RESIDUAL_INTEGRITY`]): a piece that lost
//! its supports would otherwise be a rigid-body mode and make the tangent singular; the force it
//! transmits is 10⁻⁸ of an intact one.

use super::model::{BeamModel, BeamState};
use super::release::{release, ReleaseRow, ReleaseSettings};
use super::solver::{SolveError, Solver};
use crate::material::Material;

/// Integrity 1 − D kept by a broken segment so that loose pieces stay determinate.
pub const RESIDUAL_INTEGRITY: f64 = 1e-8;
/// A step may overshoot the onset (ε_eq/ε₀ or B) by this relative amount before it is cut.
pub const ONSET_TOLERANCE: f64 = 1e-4;
/// The staggered damage iteration at fixed load stops when no D changes by more than this.
const DAMAGE_TOLERANCE: f64 = 1e-9;
/// Staggered iterations per load step before the step is reported as not converging.
const MAX_STAGGERED: usize = 2000;
/// A softening fixed point whose excess ε_eq − κ grows by more than this fraction per staggered
/// iteration (secant slope of the excess against κ) is a snap-back released dynamically; a
/// marginal instability (e.g. 0.017 in the three-point bending case) is iterated through at fixed
/// load (a dynamic release from so near an equilibrium only creeps away from it).
const SNAP_BACK_GROWTH: f64 = 0.1;
/// The exponential law is cut where σ/σ₀ has fallen to this.
const EXPONENTIAL_CUT: f64 = 1e-6;

/// Shape of the cohesive softening branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Softening {
    Bilinear,
    Exponential,
}

/// Failure law of a fiber (material and section constants included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureLaw {
    /// Cohesive softening with onset strain ε₀ (−) and fracture energy G_f (J/m²).
    Cohesive {
        softening: Softening,
        onset_strain: f64,
        fracture_energy: f64,
    },
    /// Brittle break at B ≥ 1: critical axial force N_c (N), bending moment M_bc and twisting
    /// moment M_tc (N·m); `f64::INFINITY` disables a mode.
    CriticalForce {
        axial_force: f64,
        bending_moment: f64,
        twist_moment: f64,
    },
}

/// Weights of the surface strains in the equivalent strain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrainWeights {
    pub bending: f64,
    pub twist: f64,
}

impl Default for StrainWeights {
    fn default() -> Self {
        StrainWeights {
            bending: 1.0,
            twist: 0.5,
        }
    }
}

/// The cohesive envelope of one segment (crack band of length l_e); E is the fiber material's
/// (the `material` argument of the methods).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CohesiveLaw {
    pub softening: Softening,
    /// ε₀ (−).
    pub onset_strain: f64,
    /// Bilinear: ε_f, the strain where σ = 0; exponential: ε_s, the decay strain (−).
    pub softening_strain: f64,
    /// G_f / l_e (J/m³): the dissipation density of a complete break.
    pub break_density: f64,
}

impl CohesiveLaw {
    /// The law of a band of length `band_length` (m); an error (the limit on l_e) when the band is
    /// too long for G_f: l_e must be < 2 E G_f / σ₀².
    pub fn new(
        softening: Softening,
        material: &Material,
        onset_strain: f64,
        fracture_energy: f64,
        band_length: f64,
    ) -> Result<CohesiveLaw, String> {
        let youngs_modulus = material.youngs_modulus;
        let strength = youngs_modulus * onset_strain;
        let limit = 2.0 * youngs_modulus * fracture_energy / (strength * strength);
        if band_length >= limit {
            return Err(format!(
                "a segment of {band_length:.4e} m is too long for the crack band: with onset strain \
                 {onset_strain} (strength {strength:.4e} Pa) and fracture energy {fracture_energy} J/m^2 \
                 segments must be shorter than 2 E G_f / sigma0^2 = {limit:.4e} m; raise \
                 `damage.fracture_energy` above {:.4e} J/m^2 or use more segments (`geometry.segments` \
                 or `geometry.segment_length`)",
                band_length * strength * strength / (2.0 * youngs_modulus)
            ));
        }
        let softening_strain = match softening {
            Softening::Bilinear => 2.0 * fracture_energy / (strength * band_length),
            Softening::Exponential => {
                fracture_energy / (strength * band_length) - 0.5 * onset_strain
            }
        };
        Ok(CohesiveLaw {
            softening,
            onset_strain,
            softening_strain,
            break_density: fracture_energy / band_length,
        })
    }

    fn strength(&self, material: &Material) -> f64 {
        material.youngs_modulus * self.onset_strain
    }

    /// History strain at which the segment is cut.
    pub fn cut_strain(&self) -> f64 {
        match self.softening {
            Softening::Bilinear => self.softening_strain,
            Softening::Exponential => {
                self.onset_strain - self.softening_strain * EXPONENTIAL_CUT.ln()
            }
        }
    }

    /// Stress on the envelope σ(κ) (Pa).
    pub fn stress(&self, material: &Material, kappa: f64) -> f64 {
        let (e0, s0) = (self.onset_strain, self.strength(material));
        if kappa <= e0 {
            return material.youngs_modulus * kappa;
        }
        if kappa >= self.cut_strain() {
            return 0.0;
        }
        match self.softening {
            Softening::Bilinear => {
                s0 * (self.softening_strain - kappa) / (self.softening_strain - e0)
            }
            Softening::Exponential => s0 * (-(kappa - e0) / self.softening_strain).exp(),
        }
    }

    /// D(κ) = 1 − σ(κ)/(E κ).
    pub fn damage(&self, material: &Material, kappa: f64) -> f64 {
        if kappa <= self.onset_strain {
            0.0
        } else {
            1.0 - self.stress(material, kappa) / (material.youngs_modulus * kappa)
        }
    }

    /// g(κ) = ∫₀^κ σ dε − ½ σ(κ) κ (J/m³); G_f / l_e once cut.
    pub fn dissipation_density(&self, material: &Material, kappa: f64) -> f64 {
        let (e0, s0) = (self.onset_strain, self.strength(material));
        if kappa <= e0 {
            return 0.0;
        }
        if kappa >= self.cut_strain() {
            return self.break_density;
        }
        let softening_area = match self.softening {
            Softening::Bilinear => {
                let span = self.softening_strain - e0;
                0.5 * s0 / span * (span * span - (self.softening_strain - kappa).powi(2))
            }
            Softening::Exponential => {
                s0 * self.softening_strain * (1.0 - (-(kappa - e0) / self.softening_strain).exp())
            }
        };
        0.5 * s0 * e0 + softening_area - 0.5 * self.stress(material, kappa) * kappa
    }
}

/// The failure law of one segment.
#[derive(Clone, Copy, Debug, PartialEq)]
enum SegmentLaw {
    Cohesive(CohesiveLaw),
    Critical {
        axial_force: f64,
        bending_moment: f64,
        twist_moment: f64,
    },
}

/// What drives a segment toward failure at the current state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentDrive {
    /// ε_eq (−).
    pub equivalent_strain: f64,
    /// Axial force N = (1 − D) E A ε (N).
    pub axial_force: f64,
    /// Largest bending and twisting moment of the end joints (N·m).
    pub bending_moment: f64,
    pub twist_moment: f64,
}

/// Damage state of every segment and the rules that advance it.
#[derive(Clone, Debug, PartialEq)]
pub struct Damage {
    laws: Vec<SegmentLaw>,
    weights: StrainWeights,
    /// (fiber, joint index) of the joints at each segment's ends.
    segment_joints: Vec<Vec<(usize, usize)>>,
    /// History strain κ of each segment (cohesive laws; ε₀ until onset).
    pub kappa: Vec<f64>,
    /// D of each segment.
    pub damage: Vec<f64>,
    pub broken: Vec<bool>,
    /// Elastic energy released at fixed load by brittle cuts (J).
    pub(crate) released: f64,
    /// Energy dissipated by the damping of dynamic releases (J).
    pub(crate) damped: f64,
    /// How a break that the quasi-static path cannot follow is released: dynamically with these
    /// settings (default, from the model), or `None`: no fallback (the staggered fixed point
    /// jumps at fixed load; a failing Newton solve is an error).
    pub release: Option<ReleaseSettings>,
    /// Within one staggered sequence: the last (κ, ε_eq − κ) of each softening segment, for the
    /// secant acceleration of the fixed point ε_eq(κ) = κ.
    previous: Vec<Option<(f64, f64)>>,
}

/// What one damage update changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Change {
    /// Largest increase of a cohesive D.
    pub largest_increment: f64,
    /// New cuts (cohesive and brittle).
    pub breaks: usize,
    /// New brittle cuts.
    pub brittle_breaks: usize,
    /// A softening segment whose excess ε_eq − κ grew with κ at fixed load (by more than
    /// `SNAP_BACK_GROWTH` per iteration): the fixed point κ = ε_eq(κ) is unstable (snap-back), no
    /// quasi-static equilibrium follows.
    pub unstable: bool,
}

impl Damage {
    /// The damage state of `model` with one failure law per fiber; call after the supports'
    /// clamps are attached (their joints count for the end segments). Errors name the keys.
    pub fn new(
        model: &BeamModel,
        laws: &[FailureLaw],
        weights: StrainWeights,
    ) -> Result<Damage, String> {
        let n = model.segments.len();
        let mut segment_laws = Vec::with_capacity(n);
        let mut kappa = vec![0.0; n];
        for (s, seg) in model.segments.iter().enumerate() {
            let material = &model.fibers[seg.fiber].material;
            segment_laws.push(match laws[seg.fiber] {
                FailureLaw::Cohesive {
                    softening,
                    onset_strain,
                    fracture_energy,
                } => {
                    let law = CohesiveLaw::new(
                        softening,
                        material,
                        onset_strain,
                        fracture_energy,
                        seg.rest_length,
                    )
                    .map_err(|e| format!("fiber {} segment {s}: {e}", seg.fiber))?;
                    kappa[s] = onset_strain;
                    SegmentLaw::Cohesive(law)
                }
                FailureLaw::CriticalForce {
                    axial_force,
                    bending_moment,
                    twist_moment,
                } => SegmentLaw::Critical {
                    axial_force,
                    bending_moment,
                    twist_moment,
                },
            });
        }
        let mut segment_joints = vec![Vec::new(); n];
        for (f, block) in model.fibers.iter().enumerate() {
            for (j, joint) in block.joints.iter().enumerate() {
                let (segs, count) = model.joint_segments(f, joint);
                for &s in &segs[..count] {
                    segment_joints[s].push((f, j));
                }
            }
        }
        Ok(Damage {
            laws: segment_laws,
            weights,
            segment_joints,
            kappa,
            damage: vec![0.0; n],
            broken: vec![false; n],
            released: 0.0,
            damped: 0.0,
            release: Some(ReleaseSettings::for_model(model)),
            previous: vec![None; n],
        })
    }

    /// Number of broken segments.
    pub fn breaks(&self) -> usize {
        self.broken.iter().filter(|&&b| b).count()
    }

    /// Energy dissipated by the damping of dynamic releases so far (J), including the kinetic
    /// and elastic energy given up when a settled release returns to static equilibrium.
    pub fn damping_energy(&self) -> f64 {
        self.damped
    }

    /// Forgets the secant history of the staggered fixed point (the next update is a plain
    /// κ ← ε_eq step).
    pub(crate) fn forget_secant(&mut self) {
        self.previous.iter_mut().for_each(|p| *p = None);
    }

    /// Energy dissipated so far (J): Σ A l_e g(κ) over cohesive segments plus the elastic energy
    /// released at fixed positions by brittle cuts.
    pub fn dissipated_energy(&self, model: &BeamModel) -> f64 {
        let mut total = self.released;
        for (s, law) in self.laws.iter().enumerate() {
            if let SegmentLaw::Cohesive(law) = law {
                let seg = &model.segments[s];
                let block = &model.fibers[seg.fiber];
                total += block.section.area()
                    * seg.rest_length
                    * law.dissipation_density(&block.material, self.kappa[s]);
            }
        }
        total
    }

    /// Equivalent strain and forces of segment s at `state`.
    pub fn drive(&self, model: &BeamModel, state: &BeamState, s: usize) -> SegmentDrive {
        let seg = &model.segments[s];
        let block = &model.fibers[seg.fiber];
        let section = block.section;
        let strain = model.strain(state, s);
        let (mut bend_strain, mut shear_strain) = (0.0f64, 0.0f64);
        let (mut bending_moment, mut twist_moment) = (0.0f64, 0.0f64);
        for &(f, j) in &self.segment_joints[s] {
            let joint = &model.fibers[f].joints[j];
            let (ends, count) = model.joint_segments(f, joint);
            if ends[..count].iter().any(|&e| self.broken[e]) {
                continue; // a joint at a cut carries no moment
            }
            let phi = model.joint_angle(state, f, joint);
            let d = [0, 1, 2].map(|c| phi[c] - joint.law.rest_angle[c]);
            let bend = (d[1] * d[1] + d[2] * d[2]).sqrt();
            bend_strain = bend_strain.max(section.radius * bend / joint.voronoi_length);
            shear_strain = shear_strain.max(section.radius * d[0].abs() / joint.voronoi_length);
            let m = joint.law.moment(phi);
            let k = model.joint_integrity(f, joint);
            bending_moment = bending_moment.max(k * (m[1] * m[1] + m[2] * m[2]).sqrt());
            twist_moment = twist_moment.max(k * m[0].abs());
        }
        let tensile = (strain + self.weights.bending * bend_strain).max(0.0);
        SegmentDrive {
            equivalent_strain: tensile.hypot(self.weights.twist * shear_strain),
            axial_force: model.integrity[s]
                * block.material.youngs_modulus
                * section.area()
                * strain,
            bending_moment,
            twist_moment,
        }
    }

    /// Failure index of an intact segment: ε_eq/ε₀ (cohesive) or B (critical force); 0 once the
    /// segment softens or is broken.
    fn onset_index(&self, drive: &SegmentDrive, s: usize) -> f64 {
        if self.broken[s] || self.damage[s] > 0.0 {
            return 0.0;
        }
        match self.laws[s] {
            SegmentLaw::Cohesive(law) => drive.equivalent_strain / law.onset_strain,
            SegmentLaw::Critical {
                axial_force,
                bending_moment,
                twist_moment,
            } => (drive.axial_force / axial_force)
                .max(drive.bending_moment / bending_moment)
                .max(drive.twist_moment / twist_moment),
        }
    }

    /// The largest onset index over intact segments.
    pub fn largest_onset_index(&self, model: &BeamModel, state: &BeamState) -> f64 {
        (0..model.segments.len())
            .map(|s| self.onset_index(&self.drive(model, state, s), s))
            .fold(0.0, f64::max)
    }

    /// One staggered update at the current (converged) state: per fiber, the softening segment
    /// (or, if none, the intact one with the largest onset index ≥ 1) advances its damage.
    /// Writes the new integrities into `solver.model`; brittle cuts add their released energy.
    pub(crate) fn update(&mut self, model: &BeamModel, state: &BeamState) -> (Change, Vec<f64>) {
        let mut integrity = model.integrity.clone();
        let mut change = Change::default();
        for block in &model.fibers {
            let segs = block.segments.clone();
            let softening = segs
                .clone()
                .find(|&s| self.damage[s] > 0.0 && !self.broken[s]);
            let chosen = softening.or_else(|| {
                let mut best: Option<(usize, f64)> = None;
                for s in segs.clone() {
                    let index = self.onset_index(&self.drive(model, state, s), s);
                    if index > 1.0 && best.is_none_or(|(_, b)| index > b) {
                        best = Some((s, index));
                    }
                }
                best.map(|(s, _)| s)
            });
            let Some(s) = chosen else { continue };
            match self.laws[s] {
                SegmentLaw::Cohesive(law) => {
                    let eq = self.drive(model, state, s).equivalent_strain;
                    let (kappa, excess) = (self.kappa[s], eq - self.kappa[s]);
                    if excess <= 0.0 {
                        continue; // unloading or reloading on the damaged secant
                    }
                    // Plain fixed-point step κ ← ε_eq, accelerated when the excess shrinks
                    // (stable softening): 90 % of the way to the secant root of ε_eq(κ) − κ,
                    // so the fixed point is approached from below (D never overshoots).
                    let mut next = eq;
                    if let Some((kp, ep)) = self.previous[s] {
                        let slope = (excess - ep) / (kappa - kp);
                        if kappa > kp && slope < 0.0 {
                            next = next.max(kappa - 0.9 * excess / slope);
                        } else if kappa > kp && slope > SNAP_BACK_GROWTH {
                            change.unstable = true;
                        }
                    }
                    self.previous[s] = Some((kappa, excess));
                    let eq = next.min(law.cut_strain());
                    self.kappa[s] = eq;
                    let d = law.damage(&block.material, eq);
                    change.largest_increment = change.largest_increment.max(d - self.damage[s]);
                    self.damage[s] = d;
                    if eq >= law.cut_strain() {
                        self.damage[s] = 1.0;
                        self.broken[s] = true;
                        change.breaks += 1;
                    }
                }
                SegmentLaw::Critical { .. } => {
                    self.damage[s] = 1.0;
                    self.broken[s] = true;
                    change.breaks += 1;
                    change.brittle_breaks += 1;
                }
            }
            integrity[s] = (1.0 - self.damage[s]).max(RESIDUAL_INTEGRITY);
        }
        (change, integrity)
    }
}

/// What a damaged load step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamageStep {
    pub lambda: f64,
    /// Newton iterations of the step, all staggered re-solves included.
    pub iterations: usize,
    /// Elastic energy at the end of the step (J).
    pub energy: f64,
    /// Broken segments after the step.
    pub breaks: usize,
}

/// Advances `solver` toward load factor `target` with damage and returns at `target` or, earlier,
/// where a segment reaches onset (the step is cut back there by regula falsi, and the state
/// returned before the damage grows, so the caller records the peak; the next call starts with
/// the damage update). At `target` the damage has been updated and the equilibrium re-solved
/// until D is stationary (a snap-back is absorbed there).
pub fn advance(
    solver: &mut Solver,
    damage: &mut Damage,
    target: f64,
) -> Result<DamageStep, SolveError> {
    advance_observed(solver, damage, target, &mut |_, _| {})
}

/// [`advance`], calling `observer` after every time step of a dynamic release.
pub fn advance_observed(
    solver: &mut Solver,
    damage: &mut Damage,
    target: f64,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<DamageStep, SolveError> {
    // A segment left at onset by the previous call (its row recorded) starts damaging here.
    let mut iterations = stagger(solver, damage, observer)?;
    // Regula falsi on the onset index in λ between the last state below onset (`low`) and the
    // last trial above it (`high`).
    // (The saved point includes the committed friction, so a trial past onset leaves no trace.)
    let mut low = (
        solver.checkpoint(),
        damage.largest_onset_index(&solver.model, &solver.state),
    );
    let mut high: Option<(f64, f64)> = None;
    let mut trial = target;
    let mut located = false;
    for _ in 0..=4 * solver.settings.max_step_cuts {
        iterations += solver.solve_to(trial)?.iterations;
        let index = damage.largest_onset_index(&solver.model, &solver.state);
        if index > 1.0 + ONSET_TOLERANCE {
            high = Some((solver.lambda, index));
            solver.restore(&low.0);
        } else if trial == target || index >= 1.0 {
            located = true; // at the target, or the onset located within the tolerance
            break;
        } else {
            low = (solver.checkpoint(), index);
        }
        // Aim at the middle of the accepted band [1, 1 + tolerance].
        let (lambda_high, index_high) = high.expect("a cut has an upper bracket");
        let aim = 1.0 + 0.5 * ONSET_TOLERANCE;
        let lambda_low = solver.lambda;
        let fraction = ((aim - low.1) / (index_high - low.1)).clamp(0.0, 1.0);
        trial = lambda_low + (lambda_high - lambda_low) * fraction;
    }
    if !located {
        // The bracket did not close (a strongly nonlinear index): accept the overshoot.
        let (lambda_high, _) = high.expect("a cut has an upper bracket");
        iterations += solver.solve_to(lambda_high)?.iterations;
    }
    if trial == target {
        iterations += stagger(solver, damage, observer)?;
    }
    Ok(DamageStep {
        lambda: solver.lambda,
        iterations,
        energy: solver.internal_forces().energy,
        breaks: damage.breaks(),
    })
}

/// Staggered damage updates and re-equilibration at the current load until D is stationary.
/// A change the quasi-static path cannot follow (an unstable softening fixed point, or Newton
/// failing to reach the new equilibrium) is released dynamically when `damage.release` is set.
fn stagger(
    solver: &mut Solver,
    damage: &mut Damage,
    observer: &mut dyn FnMut(&Solver, &ReleaseRow),
) -> Result<usize, SolveError> {
    let mut iterations = 0;
    damage.forget_secant();
    for _ in 0..MAX_STAGGERED {
        let (change, integrity) = damage.update(&solver.model, &solver.state);
        if change.largest_increment <= DAMAGE_TOLERANCE && change.breaks == 0 {
            return Ok(iterations);
        }
        if change.breaks > 0 {
            solver.cut_contact(&damage.broken); // the pieces touch as separate fibers
        }
        let settings = damage.release;
        if let (true, Some(settings)) = (change.unstable, settings) {
            iterations += release(solver, damage, integrity, &settings, observer)?.iterations;
            damage.forget_secant();
            continue;
        }
        let before_energy = solver.internal_forces().energy;
        // With a dynamic fallback, a change that Newton cannot absorb in a few halvings of the
        // integrity step is released dynamically rather than crept through.
        let halvings = match settings {
            Some(_) => solver.settings.max_step_cuts.min(2),
            None => solver.settings.max_step_cuts,
        };
        match (
            blend_integrity(solver, integrity.clone(), halvings),
            settings,
        ) {
            (Ok(it), _) => {
                iterations += it;
                if change.brittle_breaks > 0 {
                    // At fixed load the structure's energy drop through the cut is dissipated.
                    damage.released += before_energy - solver.internal_forces().energy;
                }
            }
            (Err(_), Some(settings)) => {
                iterations += release(solver, damage, integrity, &settings, observer)?.iterations;
                damage.forget_secant();
            }
            (Err(e), None) => return Err(e),
        }
    }
    Err(SolveError {
        lambda: solver.lambda,
        message: format!(
            "the damage did not settle in {MAX_STAGGERED} staggered iterations at this load; raise `test.steps`"
        ),
    })
}

/// Moves the model's integrity to `target` and re-solves equilibrium, in halving sub-steps of
/// the integrity when Newton cannot absorb the change at once.
fn blend_integrity(
    solver: &mut Solver,
    target: Vec<f64>,
    max_halvings: usize,
) -> Result<usize, SolveError> {
    let start = solver.model.integrity.clone();
    let (mut done, mut step) = (0.0f64, 1.0f64);
    let mut iterations = 0;
    let mut halvings = 0;
    while done < 1.0 {
        let t = (done + step).min(1.0);
        solver.model.integrity = start
            .iter()
            .zip(&target)
            .map(|(a, b)| a + t * (b - a))
            .collect();
        // Loose pieces move far after a cut: allow more iterations than a load step.
        let settings = solver.settings;
        solver.settings.max_iterations = 4 * settings.max_iterations;
        let result = solver.equilibrate();
        solver.settings = settings;
        match result {
            Ok(report) => {
                iterations += report.iterations;
                done = t;
                step *= 2.0;
            }
            Err(e) => {
                halvings += 1;
                if halvings > max_halvings {
                    return Err(SolveError {
                        lambda: solver.lambda,
                        message: format!(
                            "{}; after a damage change it failed {} times: raise `test.steps` or `line.max_step_cuts`",
                            e.message, halvings
                        ),
                    });
                }
                step *= 0.5;
            }
        }
    }
    Ok(iterations)
}
