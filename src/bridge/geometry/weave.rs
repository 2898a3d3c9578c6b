//! 2-D woven fabric generator (`[geometry] kind = "weave"`): warp and weft yarns interlaced by a
//! pattern cell, each yarn's fibers following its crimped path.
//!
//! Axes: warp yarns run along x, weft yarns (picks, fill) along y, the fabric's mid-plane is
//! z = 0. Warp yarn j lies at y_j = (j + ½) s_warp, weft yarn i at x_i = (i + ½) s_weft; the
//! domain is [0, n_weft s_weft] × [0, n_warp s_warp] (`warp_spacing` = s_warp is the distance
//! between neighbouring warps, `weft_spacing` = s_weft between neighbouring wefts).
//!
//! Pattern cell P (TexGen's `PatternCell`): P[j mod rows][i mod cols] = 1 when warp j passes over
//! weft i, 0 when under. At that crossing the warp centreline is at z = +a (over) or −a, the weft
//! at the opposite level, with
//!
//!   a = (h_warp + h_weft) / 4   (= h/2 for the one `yarn_height` h of both directions),
//!
//! so the two sections just touch at the crossing. Between two crossings k, k+1 of a yarn
//! (levels z_k, z_{k+1}, the crossing yarns s apart) the centreline is the cosine path
//!
//!   z(t) = (z_k + z_{k+1})/2 + (z_k − z_{k+1})/2 · cos(π (t − t_k)/(t_{k+1} − t_k)),
//!
//! (t_k = (k + ½) s, so t_{k+1} − t_k = s unless a defect moved a crossing yarn), i.e.
//! z = ±a cos(π t/s) (t from a crossing) where the yarn changes sides and flat where it
//! stays on one side (twill floats, satin). The path is periodic: the interval before the first
//! crossing joins the last crossing's level to the first's.
//!
//! A yarn's fibers come from the yarn generator ([`super::yarn::generate_yarn`]): a straight
//! yarn of the projected length whose elliptical section (semi-axes w/2 across, h/2 through the
//! thickness: `packing_fraction` = N r² / (w h / 4)) holds `fibers_per_yarn` fibers, with all the
//! yarn generator's packing, twist, blend and breaking options. A point (u, v, t) of that straight
//! yarn (u across the width, v through the thickness, t along it) is placed at
//!
//!   x = C(t) + u e_w + v n(t),   n(t) = (e_z − z'(t) e_t) / √(1 + z'(t)²),
//!
//! C the centreline, e_t the yarn's axis, e_w the in-plane direction across it, n the normal of
//! the path in its plane of crimp: the section stays perpendicular to the path. A fiber at offset
//! v is the offset curve of the centreline; its length is ∫ (1 − v κ) ds, so over whole periods
//! (∫ κ ds = 0) every untwisted fiber is as long as the centreline. It needs |v| κ < 1:
//! h/2 · a π²/s² < 1, checked.
//!
//! Coarse-grained yarns (`lumped_fibers` = n instead of `fibers_per_yarn`): n lumped fibers side
//! by side across the width, on the section's mid-line at u_k = −w/2 + (k + ½) w/n, each of
//! radius min(w/(2n), clearance of (u_k, 0) in the section), so a flat yarn is several lines
//! across its width (not one elliptical beam); they touch their neighbours and stay inside the
//! section. Their own contact is the ordinary line–line contact.
//!
//! Defects ([`super::weave_defects`]) remove yarns, cut them, or displace their centrelines.
//!
//! The summary ([`WeaveSummary`]): crimp = centreline polyline length / projected length − 1
//! (mean over the yarns of a direction), fiber volume fraction = Σ π r² ℓ / (L_x L_y t), t the
//! thickness max(z + r) − min(z − r) over the fiber points, areal density Σ ρ π r² ℓ / (L_x L_y).

use super::overlap::OVERLAP_TOLERANCE;
use super::packing::Section;
use super::weave_defects::{self, Defect};
use super::yarn::{generate_yarn, Blend, BreakCount, Packing, YarnSpec};
use super::{Fiber, FiberSet};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The pattern key: a named weave or an explicit cell (rows: warp yarns, columns: weft yarns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PatternKey {
    /// "plain", "twill", "satin" or "basket".
    Name(String),
    /// 1 = warp over weft, 0 = weft over warp.
    Matrix(Vec<Vec<i64>>),
}

/// Shape of a yarn's cross-section.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SectionShape {
    /// (2u/w)² + (2v/h)² ≤ 1.
    #[default]
    Ellipse,
    /// Two circular arcs of radius R = (w² + h²)/(4h) meeting at the yarn edges (TexGen's
    /// lenticular section): |v| ≤ √(R² − u²) − (R − h/2).
    Lenticular,
}

/// The keys of `[geometry] kind = "weave"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeaveSpec {
    /// "plain" | "twill" | "satin" | "basket" | a 0/1 matrix.
    pub pattern: PatternKey,
    /// [over, under] of a twill (pattern = "twill"); default [2, 1].
    #[serde(default)]
    pub twill: Option<[usize; 2]>,
    /// Step of a satin (pattern = "satin"), coprime to the harness count; default 2.
    #[serde(default)]
    pub satin_step: Option<usize>,
    /// Harness count of a satin (cell size, pattern = "satin"); default 5.
    #[serde(default)]
    pub satin_harness: Option<usize>,
    /// Number of warp yarns (a multiple of the cell's rows).
    pub warp_yarns: usize,
    /// Number of weft yarns (a multiple of the cell's columns).
    pub weft_yarns: usize,
    /// Distance between neighbouring warp yarns (m).
    pub warp_spacing: f64,
    /// Distance between neighbouring weft yarns (m).
    pub weft_spacing: f64,
    /// Yarn width w (m), ≤ both spacings.
    pub yarn_width: f64,
    /// Yarn height h (m), < w.
    pub yarn_height: f64,
    /// "ellipse" (default) or "lenticular".
    #[serde(default)]
    pub section: SectionShape,
    /// Fiber material.
    pub material: String,
    /// Explicit fibers per yarn (give this or `lumped_fibers`).
    #[serde(default)]
    pub fibers_per_yarn: Option<usize>,
    /// Fiber radius (m), with `fibers_per_yarn`.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Coarse-grained yarns: lumped fibers across the width (give this or `fibers_per_yarn`).
    #[serde(default)]
    pub lumped_fibers: Option<usize>,
    /// Packing of explicit fibers in the section (yarn generator): "hexagonal" or "random".
    #[serde(default)]
    pub packing: Packing,
    /// Fiber twist about the yarn axis (rad/m), explicit fibers.
    #[serde(default)]
    pub twist: f64,
    /// Blend of a second fiber type (`[geometry.blend]`), explicit fibers.
    #[serde(default)]
    pub blend: Option<Blend>,
    /// Mean breaks per fiber (stretch breaking), explicit fibers.
    #[serde(default)]
    pub breaks_per_fiber: f64,
    /// "poisson" or "fixed".
    #[serde(default)]
    pub break_count: BreakCount,
    /// Axial gap at each break (m).
    #[serde(default)]
    pub break_gap: Option<f64>,
    /// Spacing of the centerline points along a yarn (m); default: the chord stays within
    /// [`SAGITTA_FRACTION`] of the smallest fiber radius of the crimped path, at least 8 points
    /// per spacing.
    #[serde(default)]
    pub segment_length: Option<f64>,
    /// Seed of the random streams (random packing, blends, breaks; yarn k uses seed + k).
    #[serde(default)]
    pub seed: u64,
    /// Defects (`[[geometry.defect]]`).
    #[serde(default)]
    pub defect: Vec<Defect>,
}

/// A weave that cannot be built: the key below `geometry` and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct WeaveError {
    pub field: String,
    pub message: String,
}

pub(crate) fn error(field: &str, message: String) -> WeaveError {
    WeaveError {
        field: field.to_string(),
        message,
    }
}

/// Warp (along x) or weft (along y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Warp,
    Weft,
}

/// One yarn's crimped path: axis, in-plane position, crossing levels.
#[derive(Debug, Clone, PartialEq)]
pub struct YarnPath {
    pub direction: Direction,
    /// Index among the yarns of its direction.
    pub index: usize,
    /// In-plane position across the axis (y of a warp, x of a weft), m.
    pub position: f64,
    /// Distance between the crossing yarns, m.
    pub spacing: f64,
    /// z of the centreline at crossing k, m.
    pub levels: Vec<f64>,
    /// t of crossing k, increasing: (k + ½) spacing unless a defect moved the crossing yarn, m.
    pub crossings: Vec<f64>,
    /// A binder (z-yarn) of a 3-D weave ([`super::weave3d`]): counted in `crimp_binder`, not in
    /// `crimp_warp`.
    pub binder: bool,
}

impl YarnPath {
    /// Projected length n s (m).
    pub fn length(&self) -> f64 {
        self.levels.len() as f64 * self.spacing
    }

    /// Centreline height z(t) and slope z'(t) of the cosine path (module doc) between the
    /// crossings around t, t ∈ [0, length]; periodic across the ends.
    pub fn height(&self, t: f64) -> (f64, f64) {
        let n = self.levels.len();
        let length = self.length();
        // Crossing k at or before t (k = n − 1 shifted by −length before the first).
        let after = self.crossings.partition_point(|c| *c <= t);
        let (k, t_k, t_next) = if after == 0 {
            (n - 1, self.crossings[n - 1] - length, self.crossings[0])
        } else if after == n {
            (n - 1, self.crossings[n - 1], self.crossings[0] + length)
        } else {
            (after - 1, self.crossings[after - 1], self.crossings[after])
        };
        let (z0, z1) = (self.levels[k], self.levels[(k + 1) % n]);
        let span = t_next - t_k;
        let phase = PI * (t - t_k) / span;
        let mean = 0.5 * (z0 + z1);
        let half = 0.5 * (z0 - z1);
        (mean + half * phase.cos(), -half * PI / span * phase.sin())
    }

    /// Largest curvature of the undisplaced centreline, |z_k − z_{k+1}|/2 · π²/(t_{k+1} − t_k)²
    /// over the intervals (the cosine's, at its ends; exact where the slope is small) (1/m).
    pub fn max_curvature(&self) -> f64 {
        let n = self.levels.len();
        (0..n)
            .map(|k| {
                let span = if k + 1 < n {
                    self.crossings[k + 1] - self.crossings[k]
                } else {
                    self.crossings[0] + self.length() - self.crossings[k]
                };
                0.5 * (self.levels[k] - self.levels[(k + 1) % n]).abs() * (PI / span).powi(2)
            })
            .fold(0.0, f64::max)
    }

    /// Axis e_t and in-plane across-direction e_w (e_w × e_t = e_z).
    pub fn axes(&self) -> ([f64; 3], [f64; 3]) {
        match self.direction {
            Direction::Warp => ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
            Direction::Weft => ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
        }
    }

    /// The undisplaced centreline point C(t).
    pub fn centre(&self, t: f64) -> [f64; 3] {
        let (z, _) = self.height(t);
        match self.direction {
            Direction::Warp => [t, self.position, z],
            Direction::Weft => [self.position, t, z],
        }
    }

    /// Places a point (u, v) of the section at t (module doc), the centreline shifted by
    /// `offset`.
    pub fn place(&self, u: f64, v: f64, t: f64, offset: [f64; 3]) -> [f64; 3] {
        let (_, slope) = self.height(t);
        let (e_t, e_w) = self.axes();
        let c = self.centre(t);
        let norm = (1.0 + slope * slope).sqrt();
        let n = [-slope * e_t[0] / norm, -slope * e_t[1] / norm, 1.0 / norm];
        [
            c[0] + offset[0] + u * e_w[0] + v * n[0],
            c[1] + offset[1] + u * e_w[1] + v * n[1],
            c[2] + offset[2] + u * e_w[2] + v * n[2],
        ]
    }
}

/// The pattern cell of a spec: rows = warp yarns, columns = weft yarns, 1 = warp over.
pub fn pattern_cell(spec: &WeaveSpec) -> Result<Vec<Vec<u8>>, WeaveError> {
    let only = |key: &str, given: bool, name: &str| {
        if given {
            Err(error(
                key,
                format!("is read only with pattern = \"{name}\": remove it or change the pattern"),
            ))
        } else {
            Ok(())
        }
    };
    let name = match &spec.pattern {
        PatternKey::Name(n) => n.as_str(),
        PatternKey::Matrix(_) => "",
    };
    if name != "twill" {
        only("twill", spec.twill.is_some(), "twill")?;
    }
    if name != "satin" {
        only("satin_step", spec.satin_step.is_some(), "satin")?;
        only("satin_harness", spec.satin_harness.is_some(), "satin")?;
    }
    let cell = match &spec.pattern {
        PatternKey::Name(n) => match n.as_str() {
            "plain" => vec![vec![1, 0], vec![0, 1]],
            "basket" => {
                let row = |a: u8| vec![a, a, 1 - a, 1 - a];
                vec![row(1), row(1), row(0), row(0)]
            }
            "twill" => {
                let [over, under] = spec.twill.unwrap_or([2, 1]);
                if over == 0 || under == 0 {
                    return Err(error(
                        "twill",
                        format!("[over, under] must both be ≥ 1, got [{over}, {under}]"),
                    ));
                }
                let n = over + under;
                (0..n)
                    .map(|j| (0..n).map(|i| ((i + n - j % n) % n < over) as u8).collect())
                    .collect()
            }
            "satin" => {
                let n = spec.satin_harness.unwrap_or(5);
                let step = spec.satin_step.unwrap_or(2);
                if n < 5 {
                    return Err(error(
                        "satin_harness",
                        format!("a satin needs at least 5 harnesses, got {n}"),
                    ));
                }
                if !(step > 1 && step < n - 1 && gcd(step, n) == 1) {
                    return Err(error(
                        "satin_step",
                        format!(
                            "must be in 2..{} and coprime to satin_harness = {n} (every weft \
                             bound once per repeat), got {step}",
                            n - 2
                        ),
                    ));
                }
                // Warp-faced: warp j goes under weft (j · step) mod n only.
                (0..n)
                    .map(|j| (0..n).map(|i| (i != (j * step) % n) as u8).collect())
                    .collect()
            }
            other => {
                return Err(error(
                    "pattern",
                    format!(
                        "unknown pattern `{other}`: use \"plain\", \"twill\", \"satin\", \
                         \"basket\" or a matrix of 0/1 rows (1 = warp over weft)"
                    ),
                ))
            }
        },
        PatternKey::Matrix(rows) => {
            let cols = rows.first().map_or(0, |r| r.len());
            if rows.is_empty() || cols == 0 {
                return Err(error(
                    "pattern",
                    "the pattern matrix is empty: give rows of 0/1, one per warp yarn".into(),
                ));
            }
            let mut cell = Vec::with_capacity(rows.len());
            for (j, row) in rows.iter().enumerate() {
                if row.len() != cols {
                    return Err(error(
                        "pattern",
                        format!(
                            "the pattern matrix is not rectangular: row {j} has {} entries, row 0 \
                             has {cols}; give every row the same length",
                            row.len()
                        ),
                    ));
                }
                if let Some(v) = row.iter().find(|v| **v != 0 && **v != 1) {
                    return Err(error(
                        "pattern",
                        format!(
                            "row {j} holds {v}: entries are 1 (warp over weft) or 0 (weft over \
                             warp)"
                        ),
                    ));
                }
                cell.push(row.iter().map(|v| *v as u8).collect());
            }
            cell
        }
    };
    Ok(cell)
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl WeaveSpec {
    /// The key checks that need no building (pattern cell, sizes, yarn model, defects).
    pub fn check(&self) -> Result<(), WeaveError> {
        let cell = pattern_cell(self)?;
        check(self, &cell)?;
        let domain = [
            self.weft_yarns as f64 * self.weft_spacing,
            self.warp_yarns as f64 * self.warp_spacing,
        ];
        weave_defects::check(&self.defect, self, domain)
    }

    /// (fibers, centerline points, the key that sets the size) before generating: a lower
    /// bound (breaks add points); `fibers_per_yarn` or `lumped_fibers` when fibers outnumber
    /// the points per fiber, else `segment_length`.
    pub fn size(&self) -> (f64, f64, &'static str) {
        let per_yarn = self.fibers_per_yarn.or(self.lumped_fibers).unwrap_or(1) as f64;
        let points = |s: f64, length: f64| {
            let dt = point_spacing(self, s, amplitude(self) * (PI / s).powi(2)).unwrap_or(s / 8.0);
            (length / dt).round() + 1.0
        };
        let lx = self.weft_yarns as f64 * self.weft_spacing;
        let ly = self.warp_yarns as f64 * self.warp_spacing;
        let warp = self.warp_yarns as f64 * per_yarn;
        let weft = self.weft_yarns as f64 * per_yarn;
        let (pw, pf) = (points(self.weft_spacing, lx), points(self.warp_spacing, ly));
        (
            warp + weft,
            warp * pw + weft * pf,
            self.size_key(per_yarn, pw.max(pf)),
        )
    }

    /// The key that sets a weave's size: `fibers_per_yarn` or `lumped_fibers` when a yarn's
    /// fibers outnumber the points per fiber, else `segment_length`.
    pub(crate) fn size_key(&self, per_yarn: f64, points: f64) -> &'static str {
        if per_yarn < points {
            "segment_length"
        } else if self.lumped_fibers.is_some() {
            "lumped_fibers"
        } else {
            "fibers_per_yarn"
        }
    }
}

/// The crossing amplitude a = (h_warp + h_weft)/4 (m).
pub fn amplitude(spec: &WeaveSpec) -> f64 {
    0.5 * spec.yarn_height
}

/// The undisplaced paths of all yarns: warps 0..n_warp, then wefts (yarn id = position here).
pub fn yarn_paths(spec: &WeaveSpec, cell: &[Vec<u8>]) -> Vec<YarnPath> {
    let a = amplitude(spec);
    let (rows, cols) = (cell.len(), cell[0].len());
    let warps = (0..spec.warp_yarns).map(|j| YarnPath {
        direction: Direction::Warp,
        index: j,
        position: (j as f64 + 0.5) * spec.warp_spacing,
        spacing: spec.weft_spacing,
        levels: (0..spec.weft_yarns)
            .map(|i| if cell[j % rows][i % cols] == 1 { a } else { -a })
            .collect(),
        crossings: (0..spec.weft_yarns)
            .map(|i| (i as f64 + 0.5) * spec.weft_spacing)
            .collect(),
        binder: false,
    });
    let wefts = (0..spec.weft_yarns).map(|i| YarnPath {
        direction: Direction::Weft,
        index: i,
        position: (i as f64 + 0.5) * spec.weft_spacing,
        spacing: spec.warp_spacing,
        levels: (0..spec.warp_yarns)
            .map(|j| if cell[j % rows][i % cols] == 1 { -a } else { a })
            .collect(),
        crossings: (0..spec.warp_yarns)
            .map(|j| (j as f64 + 0.5) * spec.warp_spacing)
            .collect(),
        binder: false,
    });
    warps.chain(wefts).collect()
}

/// The fiber radius of explicit fibers, the largest lumped radius otherwise (m).
fn smallest_radius(spec: &WeaveSpec) -> f64 {
    match (spec.radius, &spec.blend) {
        (Some(r), Some(b)) => r.min(b.radius),
        (Some(r), None) => r,
        _ => lumps(spec)
            .iter()
            .map(|l| l.1)
            .fold(f64::INFINITY, f64::min),
    }
}

/// Checks the keys that need no building; `cell` from [`pattern_cell`].
pub(crate) fn check(spec: &WeaveSpec, cell: &[Vec<u8>]) -> Result<(), WeaveError> {
    let positive = |field: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(error(
                field,
                format!("must be a finite number > 0 (m), got {v}"),
            ))
        }
    };
    for (field, v) in [
        ("warp_spacing", spec.warp_spacing),
        ("weft_spacing", spec.weft_spacing),
        ("yarn_width", spec.yarn_width),
        ("yarn_height", spec.yarn_height),
    ] {
        positive(field, v)?;
    }
    let (rows, cols) = (cell.len(), cell[0].len());
    for (field, n, size, what) in [
        ("warp_yarns", spec.warp_yarns, rows, "rows"),
        ("weft_yarns", spec.weft_yarns, cols, "columns"),
    ] {
        if n == 0 || n % size != 0 {
            return Err(error(
                field,
                format!(
                    "must be a positive multiple of the pattern cell's {size} {what} (whole \
                     repeats), got {n}"
                ),
            ));
        }
    }
    for (field, s) in [
        ("warp_spacing", spec.warp_spacing),
        ("weft_spacing", spec.weft_spacing),
    ] {
        if spec.yarn_width > s {
            return Err(error(
                "yarn_width",
                format!(
                    "{} m is wider than {field} = {s} m: neighbouring yarns would overlap; use \
                     yarn_width ≤ {s} m",
                    spec.yarn_width
                ),
            ));
        }
    }
    if spec.yarn_height >= spec.yarn_width {
        return Err(error(
            "yarn_height",
            format!(
                "{} m is not below yarn_width = {} m: a weave's yarns are flat; use yarn_height < \
                 yarn_width",
                spec.yarn_height, spec.yarn_width
            ),
        ));
    }
    // Offset curves of the section's top and bottom must not fold: h/2 · κ_max < 1.
    let s = spec.warp_spacing.min(spec.weft_spacing);
    let kappa = amplitude(spec) * (PI / s).powi(2);
    if 0.5 * spec.yarn_height * kappa >= 1.0 {
        return Err(error(
            "yarn_height",
            format!(
                "the path's curvature a π²/s² = {kappa:.4e} 1/m with half-height {} m folds the \
                 section over (needs h/2 · κ < 1): lower yarn_height or raise the spacings",
                0.5 * spec.yarn_height
            ),
        ));
    }
    check_yarn_model(spec)
}

/// Checks the yarn model keys (explicit or lumped fibers, their options, `segment_length`),
/// which need no path.
pub(crate) fn check_yarn_model(spec: &WeaveSpec) -> Result<(), WeaveError> {
    let positive = |field: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(error(
                field,
                format!("must be a finite number > 0 (m), got {v}"),
            ))
        }
    };
    match (spec.fibers_per_yarn, spec.lumped_fibers) {
        (Some(_), Some(_)) => {
            return Err(error(
                "lumped_fibers",
                "give either fibers_per_yarn (explicit fibers) or lumped_fibers (coarse-grained), \
                 not both"
                    .into(),
            ))
        }
        (None, None) => {
            return Err(error(
                "fibers_per_yarn",
                "missing: give fibers_per_yarn (with radius) for explicit fibers or \
                 lumped_fibers for coarse-grained yarns"
                    .into(),
            ))
        }
        (Some(n), None) => {
            if n == 0 {
                return Err(error("fibers_per_yarn", "must be at least 1".into()));
            }
            let Some(r) = spec.radius else {
                return Err(error(
                    "radius",
                    "missing: explicit fibers (fibers_per_yarn) need the fiber radius (m)".into(),
                ));
            };
            positive("radius", r)?;
            if spec.section == SectionShape::Lenticular {
                return Err(error(
                    "section",
                    "\"lenticular\" sections are generated for coarse-grained yarns \
                     (lumped_fibers) only: the yarn generator packs elliptical sections; use \
                     section = \"ellipse\" or lumped_fibers"
                        .into(),
                ));
            }
        }
        (None, Some(n)) => {
            if n == 0 {
                return Err(error("lumped_fibers", "must be at least 1".into()));
            }
            for (key, given) in [
                ("radius", spec.radius.is_some()),
                ("blend", spec.blend.is_some()),
                ("twist", spec.twist != 0.0),
                ("breaks_per_fiber", spec.breaks_per_fiber != 0.0),
                ("break_gap", spec.break_gap.is_some()),
                ("packing", spec.packing != Packing::Hexagonal),
            ] {
                if given {
                    return Err(error(
                        key,
                        "is read with explicit fibers (fibers_per_yarn) only; lumped fibers \
                         take their radius from the section: remove it"
                            .into(),
                    ));
                }
            }
        }
    }
    if let Some(l) = spec.segment_length {
        positive("segment_length", l)?;
    }
    Ok(())
}

/// Lumped fibers of a coarse-grained yarn: (u_k, radius_k) across the section (module doc).
fn lumps(spec: &WeaveSpec) -> Vec<(f64, f64)> {
    let n = spec.lumped_fibers.unwrap_or(0);
    let (w, h) = (spec.yarn_width, spec.yarn_height);
    (0..n)
        .map(|k| {
            let u = -0.5 * w + (k as f64 + 0.5) * w / n as f64;
            let clearance = match spec.section {
                SectionShape::Ellipse => Section {
                    a: 0.5 * w,
                    b: 0.5 * h,
                }
                .clearance([u, 0.0]),
                SectionShape::Lenticular => {
                    let r = (w * w + h * h) / (4.0 * h);
                    r - u.hypot(r - 0.5 * h)
                }
            };
            (u, (0.5 * w / n as f64).min(clearance))
        })
        .collect()
}

/// Largest chord deviation from a fiber's crimped path, as a fraction of the smallest radius.
/// Crossing yarns touch at the crossings (a = (h_warp + h_weft)/4) and the chords of both sag
/// toward each other there, so each may deviate by a quarter of the overlap tolerance only.
pub const SAGITTA_FRACTION: f64 = 0.25 * OVERLAP_TOLERANCE;

/// Spacing of the points along a yarn: s/m with m even (crossings are points), ≥ 8, the chord
/// within [`SAGITTA_FRACTION`] of the smallest radius on the fibers' curvature
/// κ/(1 − h/2 κ) (chord deviation Δ² κ/8), κ the centreline's largest curvature (1/m).
pub(crate) fn point_spacing(spec: &WeaveSpec, s: f64, kappa: f64) -> Result<f64, WeaveError> {
    let fiber_kappa = kappa / (1.0 - 0.5 * spec.yarn_height * kappa);
    let finest = (8.0 * SAGITTA_FRACTION * smallest_radius(spec) / fiber_kappa).sqrt();
    let target = match spec.segment_length {
        None => finest,
        Some(l) if l <= finest => l,
        Some(l) => {
            return Err(error(
                "segment_length",
                format!(
                    "{l} m is too coarse for the crimped path: chords would leave the fibers' \
                     path by more than {SAGITTA_FRACTION} of the radius; use segment_length ≤ \
                     {finest:.4e} m"
                ),
            ))
        }
    };
    let mut m = ((s / target).ceil() as usize).max(8);
    m += m % 2;
    Ok(s / m as f64)
}

/// What a generated weave is made of beside its fibers: the yarn of each fiber (index into
/// `paths`), the paths, the centreline samples (with the defects' displacements) of each path,
/// and the domain.
#[derive(Debug, Clone, PartialEq)]
pub struct WeaveLayout {
    pub yarn_of_fiber: Vec<usize>,
    pub paths: Vec<YarnPath>,
    /// Displaced centreline points of each path (also of removed yarns), at the point spacing.
    pub centrelines: Vec<Vec<[f64; 3]>>,
    /// Yarns removed by a defect (missing pick).
    pub removed: Vec<bool>,
    /// Domain size L_x, L_y (m).
    pub domain: [f64; 2],
    /// Weft layers of a 3-D weave (`None`: a 2-D weave).
    pub layers: Option<usize>,
}

/// Builds the weave (deterministic for a spec, seed included, on any thread count).
pub fn generate_weave(spec: &WeaveSpec) -> Result<(FiberSet, WeaveLayout), WeaveError> {
    let cell = pattern_cell(spec)?;
    check(spec, &cell)?;
    let mut paths = yarn_paths(spec, &cell);
    let domain = [
        spec.weft_yarns as f64 * spec.weft_spacing,
        spec.warp_yarns as f64 * spec.warp_spacing,
    ];
    weave_defects::check(&spec.defect, spec, domain)?;
    weave_defects::move_crossings(&spec.defect, &mut paths)?;
    build_paths(spec, paths, domain, None)
}

/// The fibers of every path (the yarn options and defects of `spec`) and the layout.
pub(crate) fn build_paths(
    spec: &WeaveSpec,
    paths: Vec<YarnPath>,
    domain: [f64; 2],
    layers: Option<usize>,
) -> Result<(FiberSet, WeaveLayout), WeaveError> {
    let built: Vec<(Vec<Fiber>, Vec<[f64; 3]>, bool)> = paths
        .par_iter()
        .enumerate()
        .map(|(id, path)| build_yarn(spec, id, path, &paths))
        .collect::<Result<_, _>>()?;
    let mut fibers = Vec::new();
    let mut yarn_of_fiber = Vec::new();
    let mut centrelines = Vec::with_capacity(built.len());
    let mut removed = Vec::with_capacity(built.len());
    for (id, (f, c, r)) in built.into_iter().enumerate() {
        yarn_of_fiber.extend(std::iter::repeat(id).take(f.len()));
        fibers.extend(f);
        centrelines.push(c);
        removed.push(r);
    }
    Ok((
        FiberSet { fibers },
        WeaveLayout {
            yarn_of_fiber,
            paths,
            centrelines,
            removed,
            domain,
            layers,
        },
    ))
}

/// The fibers of one yarn, its displaced centreline, and whether a defect removed it.
fn build_yarn(
    spec: &WeaveSpec,
    id: usize,
    path: &YarnPath,
    paths: &[YarnPath],
) -> Result<(Vec<Fiber>, Vec<[f64; 3]>, bool), WeaveError> {
    let dt = point_spacing(spec, path.spacing, path.max_curvature())?;
    let length = path.length();
    let n = (length / dt).round() as usize;
    let offset = |t: f64| weave_defects::centreline_offset(&spec.defect, path, paths, t);
    let centreline: Vec<[f64; 3]> = (0..=n)
        .map(|m| {
            let t = length * m as f64 / n as f64;
            weave_defects::fabric_map(&spec.defect, path.place(0.0, 0.0, t, offset(t)))
        })
        .collect();
    if weave_defects::removes(&spec.defect, path) {
        return Ok((Vec::new(), centreline, true));
    }
    let straight = straight_yarn(spec, id, length, length / n as f64)?;
    if spec.twist != 0.0 {
        check_twist_stays_in_section(spec, &straight)?;
    }

    let kept = weave_defects::kept_intervals(&spec.defect, path, length);
    let mut fibers = Vec::new();
    for f in straight {
        for &(t0, t1) in &kept {
            let Some(local) = clip(&f.points, t0, t1) else {
                continue;
            };
            let points: Vec<[f64; 3]> = local
                .iter()
                .map(|p| {
                    weave_defects::fabric_map(
                        &spec.defect,
                        path.place(p[0], p[1], p[2], offset(p[2])),
                    )
                })
                .collect();
            let piece = Fiber {
                points,
                radius: f.radius,
                material: f.material.clone(),
                twist: f.twist,
            };
            // A sliver shorter than the fiber's diameter is dropped.
            if piece.length() > 2.0 * piece.radius {
                fibers.push(piece);
            }
        }
    }
    Ok((fibers, centreline, false))
}

/// The straight yarn along z (x across the width, y through the thickness) whose points are
/// carried onto the path: the yarn generator for explicit fibers, the lumps otherwise.
pub(crate) fn straight_yarn(
    spec: &WeaveSpec,
    id: usize,
    length: f64,
    dt: f64,
) -> Result<Vec<Fiber>, WeaveError> {
    let (w, h) = (spec.yarn_width, spec.yarn_height);
    if let (Some(count), Some(radius)) = (spec.fibers_per_yarn, spec.radius) {
        let blend_area = spec.blend.as_ref().map_or(0.0, |b| {
            (b.number_fraction * count as f64).round() * (b.radius.powi(2) - radius.powi(2))
        });
        let fiber_area = PI * (count as f64 * radius * radius + blend_area);
        let yarn = YarnSpec {
            length,
            fibers: count,
            radius,
            material: spec.material.clone(),
            packing_fraction: fiber_area / (0.25 * PI * w * h),
            packing: spec.packing,
            aspect_ratio: h / w,
            twist: spec.twist,
            plies: 1,
            ply_twist: 0.0,
            // Slightly above dt so that ceil(length/segment_length) is the intended count.
            segment_length: Some(dt * (1.0 + 1e-12)),
            blend: spec.blend.clone(),
            breaks_per_fiber: spec.breaks_per_fiber,
            break_count: spec.break_count,
            break_gap: spec.break_gap,
            seed: spec.seed.wrapping_add(id as u64),
        };
        let set = generate_yarn(&yarn).map_err(|e| {
            let field = match e.field {
                "fibers" => "fibers_per_yarn",
                "packing_fraction" => "fibers_per_yarn",
                other => other,
            };
            error(
                field,
                format!(
                    "{} (yarn {id}: {count} fibers in a {w} m × {h} m section, packing fraction \
                     {:.4})",
                    e.message, yarn.packing_fraction
                ),
            )
        })?;
        return Ok(set.fibers);
    }
    let n = (length / dt).round() as usize;
    Ok(lumps(spec)
        .into_iter()
        .map(|(u, r)| Fiber {
            points: (0..=n)
                .map(|m| [u, 0.0, length * m as f64 / n as f64])
                .collect(),
            radius: r,
            material: spec.material.clone(),
            twist: 0.0,
        })
        .collect())
}

/// A twisted fiber circles the yarn axis (the yarn generator's helix), so in a flat section it
/// leaves the section as it turns: every point's disc must stay inside the w × h ellipse.
pub(crate) fn check_twist_stays_in_section(
    spec: &WeaveSpec,
    fibers: &[Fiber],
) -> Result<(), WeaveError> {
    let section = Section {
        a: 0.5 * spec.yarn_width,
        b: 0.5 * spec.yarn_height,
    };
    for f in fibers {
        let outside = f
            .points
            .iter()
            .find(|p| !section.holds_disc([p[0], p[1]], f.radius * (1.0 - 1e-9)));
        if let Some(p) = outside {
            return Err(error(
                "twist",
                format!(
                    "{} rad/m turns a fiber out of the {} m × {} m yarn section ({:.4e} m along \
                     the yarn, at ({:.4e}, {:.4e}) m in the section): twisted fibers circle the \
                     yarn axis and the packing fills the flat section to its edge; lower twist \
                     (0 for untwisted yarns)",
                    spec.twist, spec.yarn_width, spec.yarn_height, p[2], p[0], p[1]
                ),
            ));
        }
    }
    Ok(())
}

/// The part of a polyline (increasing in its third coordinate t) with t ∈ [t0, t1], ends
/// interpolated on the chords; `None` when less than a chord remains.
pub fn clip(points: &[[f64; 3]], t0: f64, t1: f64) -> Option<Vec<[f64; 3]>> {
    let lerp = |a: [f64; 3], b: [f64; 3], t: f64| {
        let f = (t - a[2]) / (b[2] - a[2]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), t]
    };
    let mut out = Vec::new();
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b[2] <= t0 || a[2] >= t1 {
            continue;
        }
        if out.is_empty() {
            out.push(if a[2] < t0 { lerp(a, b, t0) } else { a });
        }
        out.push(if b[2] > t1 { lerp(a, b, t1) } else { b });
    }
    (out.len() >= 2 && out[out.len() - 1][2] > out[0][2]).then_some(out)
}

/// The summary keys of a weave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeaveSummary {
    pub crimp_warp: f64,
    pub crimp_weft: f64,
    /// 3-D weaves: the binders' crimp.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crimp_binder: Option<f64>,
    pub fiber_volume_fraction: f64,
    pub areal_density_kg_m2: f64,
    pub thickness_m: f64,
    pub yarns: usize,
    pub fibers: usize,
    pub segments: usize,
    /// 3-D weaves: weft layers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layers: Option<usize>,
}

impl WeaveLayout {
    /// Crimp of a direction: mean over its yarns (removed ones included: their path is the
    /// pattern's), binders excepted, of centreline polyline length / projected length − 1; 0
    /// without yarns.
    pub fn crimp(&self, direction: Direction) -> f64 {
        self.mean_crimp(|p| p.direction == direction && !p.binder)
    }

    /// Crimp of the binders of a 3-D weave, as [`WeaveLayout::crimp`]; 0 without binders.
    pub fn crimp_binder(&self) -> f64 {
        self.mean_crimp(|p| p.binder)
    }

    fn mean_crimp(&self, of: impl Fn(&YarnPath) -> bool) -> f64 {
        let crimps: Vec<f64> = self
            .paths
            .iter()
            .zip(&self.centrelines)
            .filter(|(p, _)| of(p))
            .map(|(p, c)| path_crimp(c, p.length()))
            .collect();
        if crimps.is_empty() {
            0.0
        } else {
            crimps.iter().sum::<f64>() / crimps.len() as f64
        }
    }

    /// The summary; `density` gives a material's density (kg/m³).
    pub fn summary(&self, fibers: &FiberSet, density: impl Fn(&str) -> f64) -> WeaveSummary {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut volume, mut mass) = (0.0, 0.0);
        for f in &fibers.fibers {
            for p in &f.points {
                lo = lo.min(p[2] - f.radius);
                hi = hi.max(p[2] + f.radius);
            }
            let v = PI * f.radius * f.radius * f.length();
            volume += v;
            mass += density(&f.material) * v;
        }
        let thickness = if hi > lo { hi - lo } else { 0.0 };
        let area = self.domain[0] * self.domain[1];
        let mut yarns: Vec<usize> = self.yarn_of_fiber.clone();
        yarns.dedup();
        WeaveSummary {
            crimp_warp: self.crimp(Direction::Warp),
            crimp_weft: self.crimp(Direction::Weft),
            crimp_binder: self.layers.map(|_| self.crimp_binder()),
            fiber_volume_fraction: if thickness > 0.0 {
                volume / (area * thickness)
            } else {
                0.0
            },
            areal_density_kg_m2: mass / area,
            thickness_m: thickness,
            yarns: yarns.len(),
            fibers: fibers.fibers.len(),
            segments: fibers.point_count() - fibers.fibers.len(),
            layers: self.layers,
        }
    }
}

/// Crimp of a yarn path: its polyline length over its projected length, less 1 (the summary's
/// definition; `weave_tighten` applies it to the deformed yarn paths).
pub fn path_crimp(points: &[[f64; 3]], projected: f64) -> f64 {
    polyline_length(points) / projected - 1.0
}

fn polyline_length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).powi(2)
                + (w[1][1] - w[0][1]).powi(2)
                + (w[1][2] - w[0][2]).powi(2))
            .sqrt()
        })
        .sum()
}
