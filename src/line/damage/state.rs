//! The damage state of every segment (history strain κ, D, cuts, dissipated energies), the
//! equivalent strain that drives it, and the staggered update at a converged state.

use super::law::{BandTooLong, CohesiveLaw, FailureLaw, SegmentLaw};
use crate::line::model::{BeamModel, BeamState};

/// Integrity 1 − D kept by a broken segment so that loose pieces stay determinate.
pub const RESIDUAL_INTEGRITY: f64 = 1e-8;
/// A step may overshoot the onset (ε_eq/ε₀ or B) by this relative amount before it is cut.
pub const ONSET_TOLERANCE: f64 = 1e-4;
/// A softening fixed point whose excess ε_eq − κ grows by more than this fraction per staggered
/// iteration (secant slope of the excess against κ) is a snap-back released dynamically; a
/// marginal instability (e.g. 0.017 in the three-point bending case) is iterated through at fixed
/// load (a dynamic release from so near an equilibrium only creeps away from it).
const SNAP_BACK_GROWTH: f64 = 0.1;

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

/// A failure law that does not fit a segment, naming the fiber and segment.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("fiber {fiber} segment {segment}: {source}")]
pub struct DamageError {
    pub fiber: usize,
    pub segment: usize,
    pub source: BandTooLong,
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
    /// Work of the loads over the load steps of the damaged stepping (J), see
    /// [`Damage::external_work`].
    pub(crate) external_work: f64,
    /// The load points of the last settled state booked into `external_work`.
    pub(crate) settled_load: Option<Vec<(f64, f64)>>,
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
    ) -> Result<Damage, DamageError> {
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
                    .map_err(|source| DamageError {
                        fiber: seg.fiber,
                        segment: s,
                        source,
                    })?;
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
            external_work: 0.0,
            settled_load: None,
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

    /// Work done by the loads (prescribed DOFs through their reactions, dead forces) since the
    /// first damaged step (J): the trapezoid over consecutive settled states (after the
    /// staggered updates of each call of `advance`, D stationary). With U the elastic energy, the books of a run
    /// are W_ext = U + [`Damage::dissipated_energy`] + [`Damage::damping_energy`].
    pub fn external_work(&self) -> f64 {
        self.external_work
    }

    /// Whether a segment softens (0 < D, not cut).
    pub(crate) fn softening(&self) -> bool {
        self.damage
            .iter()
            .zip(&self.broken)
            .any(|(&d, &b)| d > 0.0 && !b)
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
