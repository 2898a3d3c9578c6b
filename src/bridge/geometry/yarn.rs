//! Yarn generator: twisted, multi-ply, blended and stretch-broken yarns as a [`FiberSet`].
//!
//! The yarn axis is z, from z = 0 to z = `length`. Each ply's cross-section is packed with
//! fiber centres cᵢ (hexagonal or random, [`super::packing`]), in an ellipse whose area is the
//! fibers' area over the packing fraction. A fiber at cᵢ = ρ (cos φ₀, sin φ₀) of a ply twisted at
//! τ (rad/m) follows the helix
//!
//!   x(z) = (ρ cos(φ₀ + τ z), ρ sin(φ₀ + τ z), z),   helix angle tan α = ρ τ,
//!
//! so its length over the yarn length is 1/cos α = √(1 + ρ²τ²). With several plies, the ply
//! centres Pₖ sit on a circle of radius R_p and the plies turn about the yarn axis at the ply
//! twist τ_p:
//!
//!   x(z) = R(τ_p z) [Pₖ + R(τ z) cᵢ] + z e_z,
//!
//! with R(θ) the rotation about z. τ is thus the ply's own twist seen in the frame that turns
//! with the plies; opposite signs of τ and τ_p give the usual balanced (S-on-Z) construction.
//!
//! Stretch breaking cuts each fiber at random axial positions into separate fibers with an
//! axial gap `break_gap` at each break. The number of breaks of a fiber is Poisson distributed
//! with mean `breaks_per_fiber` (the breaks of a fiber form a uniform Poisson process along it)
//! or, with `break_count = "fixed"`, exactly `breaks_per_fiber`; positions are uniform along the
//! yarn, redrawn (same count) until every piece is at least `break_gap` long.
//!
//! Everything random (random packing, blend assignment, breaks) comes from one ChaCha8 stream
//! seeded by `seed`: the same case gives the same yarn on every machine.
//!
//! The generator refuses geometry it cannot build without overlap, naming the key and the limit:
//! a packing fraction above the hexagonal lattice's limit, a random packing that does not
//! converge, a twist so large that neighbouring helices intersect, a ply twist that makes the
//! plies' turns collide, a segment length too coarse to follow the helices.

use super::packing::{self, bisect, close_pairs, distance, PackingError, Section};
use super::{Fiber, FiberSet};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// How the fiber centres are placed in a ply's section.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Packing {
    /// Triangular lattice, the sites nearest the centre, spread over the section.
    #[default]
    Hexagonal,
    /// Random centres with overlap removal (seeded).
    Random,
}

/// How many breaks a stretch-broken fiber has.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BreakCount {
    /// Poisson distributed with mean `breaks_per_fiber`.
    #[default]
    Poisson,
    /// Exactly `breaks_per_fiber` (an integer) for every fiber.
    Fixed,
}

/// A second fiber type mixed into the yarn (`[geometry.blend]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Blend {
    /// Radius of the blend fibers (m), > 0.
    pub radius: f64,
    /// Material of the blend fibers.
    pub material: String,
    /// Number fraction of blend fibers in each ply, in [0, 1]; round(fraction · fibers) fibers.
    pub number_fraction: f64,
}

/// The yarn keys of `[geometry] kind = "yarn"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YarnSpec {
    /// Yarn length along z (m).
    pub length: f64,
    /// Fibers per ply (blend fibers included).
    pub fibers: usize,
    /// Fiber radius (m).
    pub radius: f64,
    /// Fiber material.
    pub material: String,
    /// Fiber area / ply section area (−), in (0, 1).
    pub packing_fraction: f64,
    /// `hexagonal` (default) or `random`.
    #[serde(default)]
    pub packing: Packing,
    /// Section semi-axis ratio b/a (−): 1 (default) is circular, otherwise elliptical.
    #[serde(default = "one")]
    pub aspect_ratio: f64,
    /// Twist rate of the fibers about the ply axis (rad/m); default 0.
    #[serde(default)]
    pub twist: f64,
    /// Number of plies (default 1).
    #[serde(default = "one_ply")]
    pub plies: usize,
    /// Twist rate of the plies about the yarn axis (rad/m); default 0; needs plies ≥ 2.
    #[serde(default)]
    pub ply_twist: f64,
    /// Axial spacing of the centerline points (m); default min(length/100, the largest spacing
    /// that follows the helices to 1 % of the radius).
    #[serde(default)]
    pub segment_length: Option<f64>,
    /// A second fiber type (optional).
    #[serde(default)]
    pub blend: Option<Blend>,
    /// Mean number of breaks per fiber (−); default 0 (continuous fibers).
    #[serde(default)]
    pub breaks_per_fiber: f64,
    /// `poisson` (default) or `fixed`.
    #[serde(default)]
    pub break_count: BreakCount,
    /// Axial gap at each break (m); default 3 × the fiber radius; must exceed the fiber diameter
    /// so the two pieces' ends do not overlap.
    #[serde(default)]
    pub break_gap: Option<f64>,
    /// Seed of the random stream (random packing, blend assignment, breaks); default 0.
    #[serde(default)]
    pub seed: u64,
}

fn one() -> f64 {
    1.0
}

fn one_ply() -> usize {
    1
}

/// A yarn that cannot be built: the key at fault and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct YarnError {
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for YarnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for YarnError {}

fn error(field: &'static str, message: String) -> YarnError {
    YarnError { field, message }
}

/// Largest chord deviation from the true fiber path, as a fraction of the smallest radius.
pub const SAGITTA_FRACTION: f64 = 0.01;

/// Default number of segments along the yarn length when the helices allow it.
const DEFAULT_SEGMENTS: f64 = 100.0;

/// One fiber type: radius and material.
#[derive(Debug, Clone, PartialEq)]
struct FiberKind {
    radius: f64,
    material: String,
}

/// A ply: fiber centres in its section and their kinds.
struct Ply {
    centres: Vec<[f64; 2]>,
    kinds: Vec<FiberKind>,
}

/// Builds the yarn. Deterministic for a given spec (seed included). The checks here are the
/// yarn's own limits; `Case::fibers` also runs [`super::overlap::worst_overlap`] on the result.
impl YarnSpec {
    /// (fibers, centerline points, the key that sets the size: `fibers` or `segment_length`),
    /// before generating: a lower bound, as the helices and breaks can only add points.
    pub fn size(&self) -> (f64, f64, &'static str) {
        let fibers = self.fibers as f64 * self.plies as f64;
        let per_fiber = self
            .segment_length
            .map_or(DEFAULT_SEGMENTS, |l| (self.length / l).ceil())
            + 1.0;
        let key = if fibers >= per_fiber {
            "fibers"
        } else {
            "segment_length"
        };
        (fibers, fibers * per_fiber, key)
    }
}

pub fn generate_yarn(spec: &YarnSpec) -> Result<FiberSet, YarnError> {
    check_inputs(spec)?;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let plies: Vec<Ply> = (0..spec.plies)
        .map(|_| pack_ply(spec, &mut rng))
        .collect::<Result<_, _>>()?;
    for ply in &plies {
        check_twist(spec, ply)?;
    }
    let ply_radius = ply_circle_radius(spec, &plies)?;
    let dz = axial_spacing(spec, &plies, ply_radius)?;
    let mut fibers = Vec::new();
    for (k, ply) in plies.iter().enumerate() {
        let angle = 2.0 * PI * k as f64 / spec.plies as f64;
        let centre = [ply_radius * angle.cos(), ply_radius * angle.sin()];
        for (c, kind) in ply.centres.iter().zip(&ply.kinds) {
            let path = |z: f64| {
                let inner = rotate(spec.twist * z, *c);
                let p = rotate(
                    spec.ply_twist * z,
                    [centre[0] + inner[0], centre[1] + inner[1]],
                );
                [p[0], p[1], z]
            };
            let gap = spec.break_gap.unwrap_or(3.0 * kind.radius);
            for (z0, z1) in pieces(spec, gap, &mut rng)? {
                let n = ((z1 - z0) / dz).ceil().max(1.0) as usize;
                fibers.push(Fiber {
                    points: (0..=n)
                        .map(|m| path(z0 + (z1 - z0) * m as f64 / n as f64))
                        .collect(),
                    radius: kind.radius,
                    material: kind.material.clone(),
                    twist: 0.0,
                });
            }
        }
    }
    Ok(FiberSet { fibers })
}

fn check_inputs(spec: &YarnSpec) -> Result<(), YarnError> {
    let positive = |field: &'static str, v: f64, unit: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(error(
                field,
                format!("must be a finite number > 0 ({unit}), got {v}"),
            ))
        }
    };
    positive("length", spec.length, "m")?;
    positive("radius", spec.radius, "m")?;
    positive("aspect_ratio", spec.aspect_ratio, "−")?;
    if spec.fibers == 0 {
        return Err(error("fibers", "must be at least 1".into()));
    }
    if spec.plies == 0 {
        return Err(error("plies", "must be at least 1".into()));
    }
    // One fiber can fill its section; two or more equal discs never exceed π/(2√3).
    let phi = spec.packing_fraction;
    let (admissible, range) = if spec.fibers == 1 {
        (phi > 0.0 && phi <= 1.0, "(0, 1]".to_string())
    } else {
        let limit = PI / (2.0 * 3f64.sqrt());
        (
            phi > 0.0 && phi < limit,
            format!("(0, {limit:.4}) (π/(2√3), hexagonal close packing)"),
        )
    };
    if !admissible {
        return Err(error(
            "packing_fraction",
            format!("fiber area / section area must be in {range}, got {phi}"),
        ));
    }
    for (field, v) in [("twist", spec.twist), ("ply_twist", spec.ply_twist)] {
        if !v.is_finite() {
            return Err(error(field, format!("must be finite (rad/m), got {v}")));
        }
    }
    if spec.plies == 1 && spec.ply_twist != 0.0 {
        return Err(error(
            "ply_twist",
            "a single ply has no ply twist: set plies ≥ 2, or use `twist` for the fibers".into(),
        ));
    }
    if let Some(l) = spec.segment_length {
        positive("segment_length", l, "m")?;
    }
    if let Some(b) = &spec.blend {
        positive("blend.radius", b.radius, "m")?;
        if !(0.0..=1.0).contains(&b.number_fraction) {
            return Err(error(
                "blend.number_fraction",
                format!("must be in [0, 1], got {}", b.number_fraction),
            ));
        }
    }
    let m = spec.breaks_per_fiber;
    if !(m.is_finite() && m >= 0.0) {
        return Err(error(
            "breaks_per_fiber",
            format!("must be a finite number ≥ 0, got {m}"),
        ));
    }
    if spec.break_count == BreakCount::Fixed && m.fract() != 0.0 {
        return Err(error(
            "breaks_per_fiber",
            format!("break_count = \"fixed\" needs a whole number of breaks, got {m}"),
        ));
    }
    if let Some(g) = spec.break_gap {
        positive("break_gap", g, "m")?;
        let diameter = 2.0 * max_radius(spec);
        if g <= diameter {
            return Err(error(
                "break_gap",
                format!(
                    "{g} m is not more than the fiber diameter {diameter} m: the ends of the two \
                     pieces would overlap; use break_gap > {diameter} m"
                ),
            ));
        }
    }
    // Each break takes a gap and leaves a piece at least a gap long.
    let smallest_gap = spec.break_gap.unwrap_or(3.0 * smallest_radius(spec));
    let most = (spec.length / smallest_gap - 1.0) / 2.0;
    if m > most {
        return Err(error(
            "breaks_per_fiber",
            format!(
                "{m} breaks do not fit on a {} m fiber with gaps of {smallest_gap} m (pieces at \
                 least a gap long): at most {:.0}; lower breaks_per_fiber or break_gap",
                spec.length,
                most.floor()
            ),
        ));
    }
    Ok(())
}

fn smallest_radius(spec: &YarnSpec) -> f64 {
    spec.blend
        .as_ref()
        .map_or(spec.radius, |b| b.radius.min(spec.radius))
}

fn max_radius(spec: &YarnSpec) -> f64 {
    spec.blend
        .as_ref()
        .map_or(spec.radius, |b| b.radius.max(spec.radius))
}

/// Fiber kinds of one ply (blend fibers at random sites) and their packing.
fn pack_ply(spec: &YarnSpec, rng: &mut ChaCha8Rng) -> Result<Ply, YarnError> {
    let main = FiberKind {
        radius: spec.radius,
        material: spec.material.clone(),
    };
    let mut kinds = vec![main; spec.fibers];
    if let Some(b) = &spec.blend {
        let count = (b.number_fraction * spec.fibers as f64).round() as usize;
        let mut sites: Vec<usize> = (0..spec.fibers).collect();
        sites.shuffle(rng);
        for &i in &sites[..count] {
            kinds[i] = FiberKind {
                radius: b.radius,
                material: b.material.clone(),
            };
        }
    }
    let radii: Vec<f64> = kinds.iter().map(|k| k.radius).collect();
    let fiber_area: f64 = radii.iter().map(|r| PI * r * r).sum();
    let section = Section::with_area(fiber_area / spec.packing_fraction, spec.aspect_ratio);
    let centres = match spec.packing {
        Packing::Hexagonal => packing::hexagonal(&radii, section),
        Packing::Random => packing::random(&radii, section, spec.twist, rng),
    }
    .map_err(|e| match e {
        PackingError::Hexagonal {
            max_packing_fraction,
        } => error(
            "packing_fraction",
            format!(
                "{} is above what hexagonal packing of {} fibers reaches in this section \
                 (at most {max_packing_fraction:.4}): lower packing_fraction",
                spec.packing_fraction, spec.fibers
            ),
        ),
        PackingError::Random { tries } => error(
            "packing_fraction",
            format!(
                "random packing of {} fibers at {} did not converge in {tries} tries (random \
                 packings jam near 0.8, less in a small section or with twist, since twisted \
                 fibers need (rᵢ + rⱼ)√(1 + τ²ρ²) between centres; twist = {} rad/m): lower \
                 packing_fraction or twist, or use packing = \"hexagonal\"",
                spec.fibers, spec.packing_fraction, spec.twist
            ),
        ),
    })?;
    Ok(Ply { centres, kinds })
}

/// Smallest 3-D distance between the helices z ↦ R(τz) cᵢ + z e_z and z ↦ R(τz) cⱼ + z e_z.
///
/// Shifting along z by Δ, the squared distance is f(Δ) = |cᵢ − R(τΔ) cⱼ|² + Δ², the same at every
/// height; only |Δ| < D = |cᵢ − cⱼ| can beat f(0) = D². Sampled on that interval (at least 32
/// samples per turn 2π/τ), then refined by golden-section search around the best sample.
pub fn helix_distance(ci: [f64; 2], cj: [f64; 2], twist: f64) -> f64 {
    let f = |delta: f64| {
        let r = rotate(twist * delta, cj);
        (ci[0] - r[0]).powi(2) + (ci[1] - r[1]).powi(2) + delta * delta
    };
    let span = distance(&ci, &cj);
    let turns = 2.0 * span * twist.abs() / (2.0 * PI);
    let samples = (32.0 * turns).ceil().clamp(64.0, 1e6) as usize;
    let step = 2.0 * span / samples as f64;
    let best = (0..=samples)
        .map(|k| -span + step * k as f64)
        .min_by(|x, y| f(*x).total_cmp(&f(*y)))
        .unwrap_or(0.0);
    let (mut lo, mut hi) = (best - step, best + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if f(x1) < f(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    f(0.5 * (lo + hi)).min(f(best)).sqrt()
}

/// Rotation of a section point about the axis by `angle`.
fn rotate(angle: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Do the twisted fibers of a ply stay apart? Candidate pairs: section distance D below
/// (rᵢ + rⱼ) √(1 + τ²ρ²) (closer helices in 3-D need such a D, see
/// [`packing::twisted_contact_distance`]).
fn twist_fits(ply: &Ply, twist: f64) -> bool {
    let r_max = ply.kinds.iter().map(|k| k.radius).fold(0.0, f64::max);
    let rho_max = ply
        .centres
        .iter()
        .map(|c| c[0].hypot(c[1]))
        .fold(0.0, f64::max);
    let cutoff = 2.0 * r_max * (1.0 + (twist * rho_max).powi(2)).sqrt() * (1.0 + 1e-9);
    close_pairs(&ply.centres, cutoff).into_iter().all(|(i, j)| {
        let contact = ply.kinds[i].radius + ply.kinds[j].radius;
        helix_distance(ply.centres[i], ply.centres[j], twist) >= contact * (1.0 - 1e-9)
    })
}

fn check_twist(spec: &YarnSpec, ply: &Ply) -> Result<(), YarnError> {
    if twist_fits(ply, spec.twist) {
        return Ok(());
    }
    let limit = largest_passing(spec.twist.abs(), |t| twist_fits(ply, t));
    Err(error(
        "twist",
        format!(
            "{} rad/m makes neighbouring helices intersect at packing_fraction {}: the largest \
             twist for this packing is about {limit:.4e} rad/m; lower twist or packing_fraction \
             (or use packing = \"random\", which spaces twisted fibers for their helix angle)",
            spec.twist, spec.packing_fraction
        ),
    ))
}

/// The largest x in [0, upper] with `passes(x)`, by bisection to 1e-6 of `upper` (assumes
/// `passes(0)`); for error messages.
fn largest_passing(upper: f64, passes: impl Fn(f64) -> bool) -> f64 {
    bisect(0.0, upper, 20, passes)
}

/// Radius of the circle of ply centres: the smallest at which the plies' envelopes (radius
/// R_e = max |cᵢ| + rᵢ) stay apart along the twisted ply axes, i.e. the 3-D distance between
/// any two ply axes is ≥ 2 R_e; R_e / sin(π/n) (touching in the section) without ply twist.
fn ply_circle_radius(spec: &YarnSpec, plies: &[Ply]) -> Result<f64, YarnError> {
    let n = spec.plies;
    if n == 1 {
        return Ok(0.0);
    }
    let envelope = plies
        .iter()
        .flat_map(|p| p.centres.iter().zip(&p.kinds))
        .map(|(c, k)| c[0].hypot(c[1]) + k.radius)
        .fold(0.0, f64::max);
    let radius = |ply_twist: f64| ply_spacing(n, envelope, ply_twist);
    radius(spec.ply_twist).ok_or_else(|| {
        let limit = largest_passing(spec.ply_twist.abs(), |t| radius(t).is_some());
        error(
            "ply_twist",
            format!(
                "{} rad/m makes the plies' turns collide: plies of envelope radius {envelope:.4e} m \
                 overlap at any ply spacing; the largest ply twist for {n} plies is about \
                 {limit:.4e} rad/m",
                spec.ply_twist
            ),
        )
    })
}

/// The smallest ply-circle radius R ≥ R_e / sin(π/n) with ply axes ≥ 2 R_e apart, searched up
/// to 20 × that start (×1.05 steps, then bisection); `None` if the ply twist allows none.
fn ply_spacing(n: usize, envelope: f64, ply_twist: f64) -> Option<f64> {
    let start = envelope / (PI / n as f64).sin();
    let apart = |r: f64| {
        (1..n).all(|k| {
            let angle = 2.0 * PI * k as f64 / n as f64;
            let other = [r * angle.cos(), r * angle.sin()];
            helix_distance([r, 0.0], other, ply_twist) >= 2.0 * envelope * (1.0 - 1e-12)
        })
    };
    if apart(start) {
        return Some(start);
    }
    let growth: f64 = 1.05;
    let mut previous = start;
    for m in 1..=62 {
        let r = start * growth.powi(m);
        if apart(r) {
            return Some(bisect(r, previous, 40, apart));
        }
        previous = r;
    }
    None
}

/// Axial spacing of the centerline points. The chord between points Δz apart deviates from the
/// path by at most max|x''| Δz²/8, with |x''| ≤ R_p τ_p² + ρ_max (τ + τ_p)²; this must stay
/// below `SAGITTA_FRACTION` of the smallest radius.
fn axial_spacing(spec: &YarnSpec, plies: &[Ply], ply_radius: f64) -> Result<f64, YarnError> {
    let rho_max = plies
        .iter()
        .flat_map(|p| &p.centres)
        .map(|c| c[0].hypot(c[1]))
        .fold(0.0, f64::max);
    let r_min = smallest_radius(spec);
    let curvature =
        ply_radius * spec.ply_twist.powi(2) + rho_max * (spec.twist + spec.ply_twist).powi(2);
    let finest = if curvature > 0.0 {
        (8.0 * SAGITTA_FRACTION * r_min / curvature).sqrt()
    } else {
        f64::INFINITY
    };
    match spec.segment_length {
        None => Ok((spec.length / DEFAULT_SEGMENTS).min(finest)),
        Some(l) if l <= finest => Ok(l),
        Some(l) => Err(error(
            "segment_length",
            format!(
                "{l} m is too coarse for the helices: chords would leave the fiber path by more \
                 than {SAGITTA_FRACTION} of the radius; use segment_length ≤ {finest:.4e} m"
            ),
        )),
    }
}

/// The axial intervals [z₀, z₁] of one fiber's pieces after stretch breaking.
fn pieces(spec: &YarnSpec, gap: f64, rng: &mut ChaCha8Rng) -> Result<Vec<(f64, f64)>, YarnError> {
    let count = match spec.break_count {
        BreakCount::Fixed => spec.breaks_per_fiber as usize,
        BreakCount::Poisson => poisson(spec.breaks_per_fiber, rng),
    };
    if count == 0 {
        return Ok(vec![(0.0, spec.length)]);
    }
    const TRIES: usize = 1000;
    // count gaps and count + 1 pieces, each at least a gap long, must fit.
    let tries = if (2 * count + 1) as f64 * gap <= spec.length {
        TRIES
    } else {
        0
    };
    for _ in 0..tries {
        let mut breaks: Vec<f64> = (0..count)
            .map(|_| rng.gen_range(0.0..spec.length))
            .collect();
        breaks.sort_by(f64::total_cmp);
        let mut intervals = Vec::with_capacity(count + 1);
        let mut start = 0.0;
        for &b in &breaks {
            intervals.push((start, b - 0.5 * gap));
            start = b + 0.5 * gap;
        }
        intervals.push((start, spec.length));
        if intervals.iter().all(|(z0, z1)| z1 - z0 >= gap) {
            return Ok(intervals);
        }
    }
    Err(error(
        "breaks_per_fiber",
        format!(
            "could not place {count} breaks with gaps of {gap} m and pieces at least that long on \
             a {} m fiber in {TRIES} tries: lower breaks_per_fiber or break_gap, or lengthen the yarn",
            spec.length
        ),
    ))
}

/// A Poisson(mean) count: arrivals of a unit-rate Poisson process in [0, mean] (exponential
/// gaps −ln u), stable for any mean.
fn poisson(mean: f64, rng: &mut ChaCha8Rng) -> usize {
    let mut t = 0.0;
    let mut count = 0;
    loop {
        let u: f64 = rng.gen();
        t -= (1.0 - u).ln();
        if t > mean {
            return count;
        }
        count += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::geometry::overlap::worst_overlap;

    /// A 1 mm yarn of IM7-like fibers (r = 2.6 µm).
    fn spec(fibers: usize, packing_fraction: f64) -> YarnSpec {
        YarnSpec {
            length: 1e-3,
            fibers,
            radius: 2.6e-6,
            material: "IM7".into(),
            packing_fraction,
            packing: Packing::Hexagonal,
            aspect_ratio: 1.0,
            twist: 0.0,
            plies: 1,
            ply_twist: 0.0,
            segment_length: None,
            blend: None,
            breaks_per_fiber: 0.0,
            break_count: BreakCount::Poisson,
            break_gap: None,
            seed: 1,
        }
    }

    fn axis_distance(p: &[f64; 3]) -> f64 {
        p[0].hypot(p[1])
    }

    /// Fraction of the section covered by the fibers' discs at z = 0, on a fine grid.
    fn covered_fraction(set: &FiberSet, section: Section) -> f64 {
        let n = 500;
        let (mut inside, mut covered) = (0usize, 0usize);
        for i in 0..n {
            for j in 0..n {
                let p = [
                    section.a * (2.0 * (i as f64 + 0.5) / n as f64 - 1.0),
                    section.b * (2.0 * (j as f64 + 0.5) / n as f64 - 1.0),
                ];
                if (p[0] / section.a).powi(2) + (p[1] / section.b).powi(2) > 1.0 {
                    continue;
                }
                inside += 1;
                let hit = set.fibers.iter().any(|f| {
                    let c = f.points[0];
                    (p[0] - c[0]).hypot(p[1] - c[1]) < f.radius
                });
                covered += hit as usize;
            }
        }
        covered as f64 / inside as f64
    }

    #[test]
    fn hexagonal_shells_have_the_right_count_and_no_overlap() {
        for (n, max_fraction) in [(7, 7.0 / 9.0), (19, 19.0 / 25.0), (37, 37.0 / 49.0)] {
            for fraction in [0.5, max_fraction * (1.0 - 1e-9)] {
                let set = generate_yarn(&spec(n, fraction)).unwrap();
                assert_eq!(set.fibers.len(), n);
                assert!(worst_overlap(&set).is_none(), "{n} fibers at {fraction}");
                assert!(set.validate(&["IM7"]).is_ok());
            }
            let e = generate_yarn(&spec(n, max_fraction * 1.01)).unwrap_err();
            assert_eq!(e.field, "packing_fraction");
            assert!(
                e.message.contains(&format!("{max_fraction:.4}")),
                "{}",
                e.message
            );
        }
    }

    #[test]
    fn packing_fraction_is_reached_in_circles_and_ellipses() {
        let mut cases = vec![(spec(19, 0.6), 0.6)];
        let mut random = spec(60, 0.55);
        random.packing = Packing::Random;
        random.aspect_ratio = 0.5;
        random.blend = Some(Blend {
            radius: 4e-6,
            material: "Kynol".into(),
            number_fraction: 0.3,
        });
        cases.push((random.clone(), 0.55));
        let mut ellipse = spec(37, 0.5);
        ellipse.aspect_ratio = 2.0;
        cases.push((ellipse, 0.5));
        for (s, fraction) in cases {
            let set = generate_yarn(&s).unwrap();
            let area: f64 = set.fibers.iter().map(|f| PI * f.radius * f.radius).sum();
            let section = Section::with_area(area / fraction, s.aspect_ratio);
            for f in &set.fibers {
                let c = [f.points[0][0], f.points[0][1]];
                assert!(section.clearance(c) >= f.radius * (1.0 - 1e-9));
            }
            let measured = covered_fraction(&set, section);
            assert!(
                (measured - fraction).abs() < 0.01,
                "{:?}: {measured} vs {fraction}",
                s.packing
            );
            assert!(worst_overlap(&set).is_none());
        }
    }

    #[test]
    fn helices_keep_their_radius_and_helix_angle() {
        let mut s = spec(19, 0.5);
        s.twist = 100.0; // 0.1 rad/mm, the seed's twist
        let set = generate_yarn(&s).unwrap();
        for f in &set.fibers {
            let rho = axis_distance(&f.points[0]);
            for p in &f.points {
                assert!((axis_distance(p) - rho).abs() < 1e-15);
            }
            // Each chord turns by τΔz about the axis; its slope against z is the helix angle
            // up to the chord factor sin(τΔz/2)/(τΔz/2).
            for w in f.points.windows(2) {
                let dz = w[1][2] - w[0][2];
                let across = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                let half = 0.5 * s.twist * dz;
                let expected = rho * s.twist * half.sin() / half;
                assert!((across / dz - expected).abs() < 1e-12);
            }
            // The turn after length L is τL.
            let (a, b) = (f.points[0], f.points[f.points.len() - 1]);
            let turned = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
            if rho > 0.0 {
                assert!((turned - s.twist * s.length).abs() < 1e-9);
            }
        }
        assert!(worst_overlap(&set).is_none());
    }

    #[test]
    fn fiber_to_yarn_length_ratio_is_the_helix_secant() {
        // Large twist on thick fibers so that 1/cos α is far from 1.
        let mut s = spec(19, 0.4);
        s.radius = 1e-4;
        s.length = 0.02;
        s.twist = 800.0;
        let set = generate_yarn(&s).unwrap();
        let mut largest: f64 = 0.0;
        for f in &set.fibers {
            let rho = axis_distance(&f.points[0]);
            let secant = (1.0 + (rho * s.twist).powi(2)).sqrt();
            // Chords shorten the helix by the factor sin(h)/h, h = τΔz/2 (|relative| ≤ h²/6).
            let dz = f.points[1][2] - f.points[0][2];
            let h = 0.5 * s.twist * dz;
            let chord_error = (rho * s.twist).powi(2) / secant.powi(2) * h * h / 6.0;
            let ratio = f.length() / s.length;
            assert!(
                (ratio / secant - 1.0).abs() <= chord_error + 1e-12,
                "ρ = {rho}: {ratio} vs {secant}"
            );
            largest = largest.max(secant);
        }
        assert!(largest > 1.1, "outer fibers should be ≥ 10 % longer");
        assert!(worst_overlap(&set).is_none());
    }

    #[test]
    fn stretch_broken_fibers_average_the_requested_breaks() {
        let mut s = spec(7, 0.5);
        s.twist = 100.0;
        s.breaks_per_fiber = 2.0;
        let seeds = 300;
        let mut breaks = 0;
        for seed in 0..seeds {
            s.seed = seed;
            let set = generate_yarn(&s).unwrap();
            breaks += set.fibers.len() - 7;
            assert!(worst_overlap(&set).is_none());
        }
        // Poisson: the mean over 2100 fibers has a standard deviation √(2/2100) ≈ 0.031.
        let mean = breaks as f64 / (7 * seeds) as f64;
        assert!((mean - 2.0).abs() < 0.13, "mean breaks {mean}");

        s.break_count = BreakCount::Fixed;
        s.break_gap = Some(1e-5);
        let set = generate_yarn(&s).unwrap();
        assert_eq!(set.fibers.len(), 21);
        // Pieces of one fiber: consecutive along z with exactly the gap between them.
        for w in set.fibers.windows(2) {
            let (end, start) = (w[0].points.last().unwrap(), w[1].points[0]);
            if (axis_distance(end) - axis_distance(&start)).abs() < 1e-12 && start[2] > end[2] {
                assert!((start[2] - end[2] - 1e-5).abs() < 1e-15);
                assert_ne!(*end, start);
            }
        }
        let total: f64 = set
            .fibers
            .iter()
            .map(|f| f.points.last().unwrap()[2] - f.points[0][2])
            .sum();
        assert!((total - 7.0 * (1e-3 - 2.0 * 1e-5)).abs() < 1e-15);
    }

    #[test]
    fn seeds_reproduce_and_differ() {
        let mut s = spec(40, 0.5);
        s.packing = Packing::Random;
        s.breaks_per_fiber = 1.5;
        let a = generate_yarn(&s).unwrap();
        assert_eq!(a, generate_yarn(&s).unwrap());
        s.seed = 2;
        let b = generate_yarn(&s).unwrap();
        assert_ne!(a, b);
        assert_ne!(a.fibers[0].points[0], b.fibers[0].points[0]);
    }

    #[test]
    fn plies_are_twisted_about_each_other_without_overlap() {
        let mut s = spec(7, 0.6);
        s.plies = 3;
        let set = generate_yarn(&s).unwrap();
        assert_eq!(set.fibers.len(), 21);
        // Untwisted plies touch: ply centres (the mean of a hexagonal ply) are two envelope
        // radii apart, and no fibers of different plies overlap.
        let centre = |set: &FiberSet, ply: usize, z_index: usize| {
            let fibers = &set.fibers[7 * ply..7 * ply + 7];
            let mean = |c: usize| fibers.iter().map(|f| f.points[z_index][c]).sum::<f64>() / 7.0;
            [mean(0), mean(1)]
        };
        let (p0, p1) = (centre(&set, 0, 0), centre(&set, 1, 0));
        let envelope = set.fibers[..7]
            .iter()
            .map(|f| (f.points[0][0] - p0[0]).hypot(f.points[0][1] - p0[1]) + f.radius)
            .fold(0.0, f64::max);
        assert!((distance(&p0, &p1) - 2.0 * envelope).abs() < 1e-9 * envelope);
        assert!(worst_overlap(&set).is_none());

        s.twist = -200.0;
        s.ply_twist = 300.0;
        let set = generate_yarn(&s).unwrap();
        assert!(worst_overlap(&set).is_none());
        // A ply centre follows the ply helix: it turns by τ_p L.
        let last = set.fibers[0].points.len() - 1;
        let (a, b) = (centre(&set, 0, 0), centre(&set, 0, last));
        let turned = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
        assert!((turned - s.ply_twist * s.length).abs() < 1e-9);
    }

    #[test]
    fn blends_mix_two_fiber_kinds_by_number() {
        // Large blend fibers at random lattice sites spread the lattice: hexagonal blends pack
        // looser than single-radius yarns.
        let mut s = spec(37, 0.4);
        s.blend = Some(Blend {
            radius: 4e-6,
            material: "Kynol".into(),
            number_fraction: 0.25,
        });
        let set = generate_yarn(&s).unwrap();
        let blend: Vec<&Fiber> = set
            .fibers
            .iter()
            .filter(|f| f.material == "Kynol")
            .collect();
        assert_eq!(blend.len(), 9); // round(0.25 · 37)
        assert!(blend.iter().all(|f| f.radius == 4e-6));
        assert!(worst_overlap(&set).is_none());
        assert!(set.validate(&["IM7", "Kynol"]).is_ok());
    }

    #[test]
    fn impossible_yarns_name_the_key() {
        let field = |s: &YarnSpec| generate_yarn(s).unwrap_err().field;
        let mut s = spec(7, 0.5);
        s.radius = -1.0;
        assert_eq!(field(&s), "radius");
        let mut s = spec(19, 0.5);
        s.fibers = 0;
        assert_eq!(field(&s), "fibers");
        assert_eq!(field(&spec(7, 0.95)), "packing_fraction");
        assert_eq!(field(&spec(7, f64::NAN)), "packing_fraction");
        let mut s = spec(19, 0.85);
        s.packing = Packing::Random;
        let e = generate_yarn(&s).unwrap_err();
        assert_eq!(e.field, "packing_fraction");
        assert!(e.message.contains("random packing"), "{}", e.message);
        // Hexagonal at contact: any sizeable twist makes neighbouring helices cross.
        let mut s = spec(7, 0.77);
        s.twist = 1e5;
        let e = generate_yarn(&s).unwrap_err();
        assert_eq!(e.field, "twist");
        // The limit quoted in the message does build.
        let limit: f64 = e
            .message
            .split("about ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        s.twist = 0.99 * limit;
        assert!(generate_yarn(&s).is_ok());
        let mut s = spec(7, 0.5);
        s.plies = 2;
        s.ply_twist = 1e6;
        assert_eq!(field(&s), "ply_twist");
        let mut s = spec(7, 0.5);
        s.ply_twist = 10.0;
        assert_eq!(field(&s), "ply_twist");
        let mut s = spec(7, 0.5);
        s.twist = 1000.0;
        s.segment_length = Some(5e-4);
        assert_eq!(field(&s), "segment_length");
        let mut s = spec(7, 0.5);
        s.breaks_per_fiber = 1.0;
        s.break_gap = Some(4e-6);
        assert_eq!(field(&s), "break_gap");
        s.break_gap = None;
        s.breaks_per_fiber = 1.5;
        s.break_count = BreakCount::Fixed;
        assert_eq!(field(&s), "breaks_per_fiber");
        s.breaks_per_fiber = 200.0;
        assert_eq!(field(&s), "breaks_per_fiber");
        s.breaks_per_fiber = 1e30;
        assert_eq!(field(&s), "breaks_per_fiber");
        s.break_count = BreakCount::Poisson;
        assert_eq!(field(&s), "breaks_per_fiber");
        let mut s = spec(7, 0.5);
        s.blend = Some(Blend {
            radius: 1e-6,
            material: "Kynol".into(),
            number_fraction: 1.5,
        });
        assert_eq!(field(&s), "blend.number_fraction");
    }

    /// Timing of generation and the overlap check on large yarns (`cargo test --release --lib
    /// bench_large_yarns -- --ignored --nocapture`); figures in notes/yarn.md.
    #[test]
    #[ignore]
    fn bench_large_yarns() {
        for (fibers, plies, packing) in [
            (1000, 1, Packing::Random),
            (4000, 1, Packing::Hexagonal),
            (250, 4, Packing::Random),
        ] {
            let mut s = spec(fibers, 0.6);
            s.packing = packing;
            s.plies = plies;
            s.ply_twist = if plies > 1 { 50.0 } else { 0.0 };
            s.twist = -100.0;
            s.length = 1e-2;
            s.segment_length = Some(1e-4);
            s.breaks_per_fiber = 2.0;
            let t = std::time::Instant::now();
            let set = generate_yarn(&s).unwrap();
            let generate = t.elapsed();
            let t = std::time::Instant::now();
            let overlap = worst_overlap(&set);
            let check = t.elapsed();
            let segments = set.point_count() - set.fibers.len();
            eprintln!(
                "{fibers} fibers x {plies} plies ({packing:?}): {} pieces, {segments} segments; \
                 generate {generate:?}, worst_overlap {check:?} ({:?})",
                set.fibers.len(),
                overlap.as_ref().map(|o| o.depth)
            );
            assert!(overlap.is_none());
        }
    }
}
