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
    /// The load points of the last settled state booked into `external_work`, and there the
    /// right side of the books U + dissipated + damping (J).
    pub(crate) settled: Option<(Vec<(f64, f64)>, f64)>,
    /// Within one staggered sequence: the iterates of each softening segment's fixed point
    /// ε_eq(κ) = κ.
    fixed_points: Vec<Option<FixedPoint>>,
}

/// The iterates of one segment's staggered fixed point ε_eq(κ) = κ at fixed load: κ is a trial
/// value until the sequence settles, bounded below by the history κ it started from.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FixedPoint {
    /// κ when the sequence started: the committed history (κ never falls below it).
    committed: f64,
    /// The last iterate (κ, excess ε_eq − κ) below the fixed point (excess > 0).
    below: Option<(f64, f64)>,
    /// The last iterate above it (excess < 0): an overshoot to be taken back.
    above: Option<(f64, f64)>,
    /// Whether the last iterate was above the fixed point (for the Illinois step).
    last_above: bool,
}

impl FixedPoint {
    /// The next trial κ from the iterate (κ, excess) (module doc of [`Damage::update`]), and
    /// whether the excess grows with κ by more than `SNAP_BACK_GROWTH` (an unstable fixed
    /// point). `plain` = ε_eq, the plain fixed-point step.
    fn next(&mut self, kappa: f64, excess: f64) -> (f64, bool) {
        let plain = kappa + excess;
        let mut unstable = false;
        let is_above = excess <= 0.0;
        // Illinois: when the bracket's other end stays for a second iterate, its excess is
        // halved (plain regula falsi creeps toward the root from one side).
        let repeated = is_above == self.last_above;
        self.last_above = is_above;
        let next = if !is_above {
            if repeated {
                if let Some(above) = self.above.as_mut() {
                    above.1 *= 0.5;
                }
            }
            let next = match (self.below, self.above) {
                // Bracketed: the secant root between this iterate and the overshoot.
                (_, Some(above)) => secant_root((kappa, excess), above),
                (Some((kb, eb)), None) if kappa > kb => {
                    let slope = (excess - eb) / (kappa - kb);
                    unstable = slope > SNAP_BACK_GROWTH;
                    // Stable softening (the excess shrinks): 90 % of the way to the secant root.
                    if slope < 0.0 {
                        plain.max(kappa - 0.9 * excess / slope)
                    } else {
                        plain
                    }
                }
                _ => plain,
            };
            self.below = Some((kappa, excess));
            next
        } else {
            // Past the fixed point: back to the secant root with the last iterate below it,
            // or the plain step, never below the committed history.
            if repeated {
                if let Some(below) = self.below.as_mut() {
                    below.1 *= 0.5;
                }
            }
            self.above = Some((kappa, excess));
            match self.below {
                Some(below) => secant_root(below, (kappa, excess)),
                None => plain,
            }
            .max(self.committed)
        };
        (next, unstable)
    }
}

/// The root of the line through (κ_a, f_a) and (κ_b, f_b), f of opposite signs.
fn secant_root((ka, fa): (f64, f64), (kb, fb): (f64, f64)) -> f64 {
    ka - fa * (kb - ka) / (fb - fa)
}

/// What one damage update changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Change {
    /// Largest change |ΔD| of a cohesive D (within a staggered sequence, a trial κ past the
    /// fixed point is taken back: D may fall to the committed history).
    pub largest_change: f64,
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
            settled: None,
            fixed_points: vec![None; n],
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

    /// Commits the current κ as history and starts a new staggered fixed point (the next
    /// update is a plain κ ← max(κ, ε_eq) step).
    pub(crate) fn commit_history(&mut self) {
        self.fixed_points.iter_mut().for_each(|p| *p = None);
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
    /// Returns the new integrities; brittle cuts add their released energy.
    ///
    /// A cohesive segment solves the fixed point ε_eq(κ) = κ at fixed load over the calls since
    /// [`Damage::commit_history`]: the plain step κ ← ε_eq, accelerated while the excess
    /// ε_eq − κ shrinks (90 % of the way to the secant root, from below), and a trial κ that
    /// overshoots the fixed point (excess < 0 above the committed κ) is taken back to the
    /// secant root of the bracket (regula falsi), never below the committed κ. A κ left past the
    /// fixed point would count as dissipated, by g(κ), energy the structure never released (the
    /// energy books W_ext = U + dissipated + damping would not close).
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
                    let kappa = self.kappa[s];
                    let point = self.fixed_points[s].get_or_insert(FixedPoint {
                        committed: kappa,
                        below: None,
                        above: None,
                        last_above: false,
                    });
                    let excess = eq - kappa;
                    if excess <= 0.0 && kappa <= point.committed {
                        continue; // unloading or reloading on the damaged secant
                    }
                    let (next, unstable) = point.next(kappa, excess);
                    change.unstable |= unstable;
                    let next = next.min(law.cut_strain());
                    self.kappa[s] = next;
                    let d = law.damage(&block.material, next);
                    change.largest_change = change.largest_change.max((d - self.damage[s]).abs());
                    self.damage[s] = d;
                    if next >= law.cut_strain() {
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

#[cfg(test)]
mod tests {
    use super::FixedPoint;

    /// The staggered fixed point ε_eq(κ) = κ converges to the root from the committed κ on a
    /// concave excess (where the secant from below overshoots), takes an overshoot back within
    /// the bracket, and never goes below the committed κ.
    #[test]
    fn fixed_point_takes_overshoots_back_and_keeps_the_history() {
        // ε_eq(κ) = 1.5 + 0.6 κ − 0.05 κ²: excess f(κ) = 1.5 − 0.4 κ − 0.05 κ², concave.
        let equivalent_strain = |k: f64| 1.5 + 0.6 * k - 0.05 * k * k;
        let root = (-0.4 + (0.16f64 + 4.0 * 0.05 * 1.5).sqrt()) / (2.0 * 0.05);
        let committed = 1.0;
        let mut point = FixedPoint {
            committed,
            below: None,
            above: None,
            last_above: false,
        };
        let (mut kappa, mut overshoots) = (committed, 0);
        for _ in 0..60 {
            let excess = equivalent_strain(kappa) - kappa;
            if excess.abs() < 1e-13 {
                break;
            }
            overshoots += usize::from(excess < 0.0);
            kappa = point.next(kappa, excess).0;
            assert!(kappa >= committed);
        }
        assert!((kappa - root).abs() < 1e-12, "{kappa} vs {root}");
        assert!(
            overshoots > 0,
            "the concave case must test the overshoot branch"
        );
        // An overshoot with nothing below it returns to the plain step, not below the history.
        let mut point = FixedPoint {
            committed,
            below: None,
            above: None,
            last_above: false,
        };
        assert_eq!(point.next(1.2, -0.5).0, committed);
    }
}
