//! Weave defects (`[[geometry.defect]]`): yarns removed, cut, or displaced, each placed by yarn
//! index or position (m) and sized in metres.
//!
//! Every defect acts on a yarn's path (see [`super::weave`]) in one of four ways:
//! - removal: `missing_pick` removes weft yarn `weft` (all its fibers); the warps keep the
//!   pattern's path, as if the pick had been there when the fabric set.
//! - cutting, in the yarn's projected coordinate t (x of a warp, y of a weft): `broken_warp` /
//!   `broken_fill` remove t ∈ (position − gap/2, position + gap/2) from yarn `warp` / `weft`;
//!   `pulled_in_filling` removes the last `pull_length` of weft `weft` (t > L_y − pull_length:
//!   the pick was pulled in from the selvedge at y = L_y).
//! - displacement of the centreline (the section moves rigidly with it):
//!   - `waviness`: in-plane, across the yarn (along e_w), d(t) = amplitude · sin(2π t / wavelength),
//!     for yarn `yarn` of `direction` (all yarns of that direction when `yarn` is not given);
//!     the crossing yarns' crossings with it move with it (crossing k of a yarn at in-plane
//!     position p moves by d(p) along that yarn), so their paths still pass over or under it;
//!   - `separation`: a gap opens between yarn `yarn` and yarn `yarn` + 1 of `direction`: every
//!     point on the far side of the line midway between them (all later yarns of that
//!     direction, and the part of each crossing yarn beyond the line) moves away by
//!     gap · b(t − position), b the raised-cosine bump of `wrinkle` (below), along the separated yarns' axis (`position`,
//!     `width` along it), the full `gap` at `position`.
//! - bending of the whole fabric: `wrinkle` (crease) lays the flat fabric onto the surface
//!   z = f(c) = amplitude · b(c − position), c the coordinate along `axis` (x or y), b the
//!   raised-cosine bump b(d) = ½ (1 + cos(2π d / width)) for |d| ≤ width/2, 0 beyond: a point at
//!   height z above the mid-plane goes to the point z along the surface's unit normal,
//!   (c, z) ↦ (c − z f'/√(1 + f'²), f + z/√(1 + f'²)), so the yarns' sections turn with the
//!   fabric and their touching crossings stay touching; the mid-plane rises by exactly
//!   `amplitude` at `position`, and nothing moves beyond width/2 from it. The map is one-to-one
//!   while the fabric's half thickness (a + h/2) stays inside the crease's radius of curvature,
//!   (a + h/2) · 2π² |amplitude| / width² < 1 ([`check_wrinkle`]).

use super::weave::{error, Direction, WeaveError, WeaveSpec, YarnPath};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Coordinate axis in the fabric plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
}

impl Axis {
    /// The coordinate index: 0 for x, 1 for y.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One `[[geometry.defect]]` table; `kind` selects it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Defect {
    MissingPick {
        weft: usize,
    },
    BrokenWarp {
        warp: usize,
        /// m, along x.
        position: f64,
        /// m.
        gap: f64,
    },
    BrokenFill {
        weft: usize,
        /// m, along y.
        position: f64,
        /// m.
        gap: f64,
    },
    Waviness {
        direction: Direction,
        #[serde(default)]
        yarn: Option<usize>,
        /// m.
        amplitude: f64,
        /// m.
        wavelength: f64,
    },
    Wrinkle {
        axis: Axis,
        /// m.
        position: f64,
        /// m.
        width: f64,
        /// m (either sign).
        amplitude: f64,
    },
    PulledInFilling {
        weft: usize,
        /// m.
        pull_length: f64,
    },
    Separation {
        direction: Direction,
        yarn: usize,
        /// m.
        gap: f64,
        /// m, along the separated yarns.
        position: f64,
        /// m.
        width: f64,
    },
    /// A 3-D weave's `separation` ([`super::weave3d_defects`]), not a case key: every yarn
    /// whose centreline is above z = `plane` rises by `lift`'s height at its coordinate along
    /// `axis` (a binder by that times its ramp r(z) = clamp((z − plane)/`ramp` + ½, 0, 1)).
    #[serde(skip)]
    LayerSeparation {
        /// m.
        plane: f64,
        /// m.
        ramp: f64,
        axis: Axis,
        /// The rise (m) along `axis` as a path's height: flat over the yarn columns.
        lift: Box<YarnPath>,
    },
}

impl Defect {
    /// A broken yarn's (direction, index, position, gap); `None` for other defects.
    pub fn broken(&self) -> Option<(Direction, usize, f64, f64)> {
        match *self {
            Defect::BrokenWarp {
                warp,
                position,
                gap,
            } => Some((Direction::Warp, warp, position, gap)),
            Defect::BrokenFill {
                weft,
                position,
                gap,
            } => Some((Direction::Weft, weft, position, gap)),
            _ => None,
        }
    }
}

/// The raised-cosine bump b(d) = ½ (1 + cos(2π d / width)) on |d| ≤ width/2, else 0.
pub fn bump(d: f64, width: f64) -> f64 {
    if d.abs() <= 0.5 * width {
        0.5 * (1.0 + (2.0 * PI * d / width).cos())
    } else {
        0.0
    }
}

/// `key` must be a finite number > 0 (m).
pub(crate) fn positive(key: &str, v: f64) -> Result<(), WeaveError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(error(
            key,
            format!("must be a finite number > 0 (m), got {v}"),
        ))
    }
}

/// `key` must be finite (m).
pub(crate) fn finite(key: &str, v: f64) -> Result<(), WeaveError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(error(key, format!("must be finite (m), got {v}")))
    }
}

/// A cut of `gap` at `position` must lie inside a yarn of projected length `length`; `prefix`
/// is the defect's key with a trailing dot (`defect[k].`).
pub(crate) fn cut_inside(
    prefix: &str,
    position: f64,
    gap: f64,
    length: f64,
) -> Result<(), WeaveError> {
    finite(&format!("{prefix}position"), position)?;
    positive(&format!("{prefix}gap"), gap)?;
    if position - 0.5 * gap <= 0.0 || position + 0.5 * gap >= length {
        return Err(error(
            &format!("{prefix}position"),
            format!(
                "the gap [{:.4e}, {:.4e}] m must lie inside the yarn (0, {length:e}) m: move \
                 position or shorten gap",
                position - 0.5 * gap,
                position + 0.5 * gap
            ),
        ));
    }
    Ok(())
}

/// A wrinkle's keys (`prefix` = `defect[k].`): `position` finite, `width` > 0, `amplitude`
/// finite and not 0, the region position ± width/2 reaching into the cell (0, `length`) along
/// `axis`, and a crease that does not fold a fabric reaching `half_thickness` from its
/// mid-plane. The normals of z = f(c) = amplitude · b(c − position) meet at 1/κ from the
/// surface, κ = |f''| / (1 + f'²)^{3/2} ≤ 2π² |amplitude| / width² (reached at the crest and at
/// the feet, where f' = 0), and the map of a point z off the mid-plane stretches the fabric
/// along c by 1 − z κ: it is one-to-one while half_thickness · 2π² |amplitude| / width² < 1.
pub(crate) fn check_wrinkle(
    prefix: &str,
    axis: Axis,
    [position, width, amplitude]: [f64; 3],
    length: f64,
    half_thickness: f64,
) -> Result<(), WeaveError> {
    finite(&format!("{prefix}position"), position)?;
    positive(&format!("{prefix}width"), width)?;
    finite(&format!("{prefix}amplitude"), amplitude)?;
    if amplitude == 0.0 {
        return Err(error(
            &format!("{prefix}amplitude"),
            "must not be 0 (m)".into(),
        ));
    }
    if position + 0.5 * width <= 0.0 || position - 0.5 * width >= length {
        return Err(error(
            &format!("{prefix}position"),
            format!(
                "the crease {position:e} ± {:e} m along {axis:?} lies outside the cell (0, \
                 {length:e}) m and would move nothing: move position or widen width",
                0.5 * width
            ),
        ));
    }
    let fold = half_thickness * 2.0 * PI * PI * amplitude.abs() / (width * width);
    if fold >= 1.0 {
        return Err(error(
            &format!("{prefix}amplitude"),
            format!(
                "{amplitude} m over width {width} m folds the fabric: its outer surface, \
                 {half_thickness:.4e} m from the mid-plane, passes the crease's centre of \
                 curvature (half thickness · 2π² |amplitude| / width² = {fold:.3} ≥ 1); lower \
                 the amplitude below {:.4e} m or widen width",
                width * width / (2.0 * PI * PI * half_thickness)
            ),
        ));
    }
    Ok(())
}

/// A pull of `pull_length` (key `key`) must be > 0 and shorter than the weft (`length`, m).
pub(crate) fn check_pull(key: &str, pull_length: f64, length: f64) -> Result<(), WeaveError> {
    positive(key, pull_length)?;
    if pull_length >= length {
        return Err(error(
            key,
            format!(
                "{pull_length} m is not shorter than the weft ({length} m): use missing_pick to \
                 remove the whole pick"
            ),
        ));
    }
    Ok(())
}

/// Checks indices, sizes and positions against the weave (`domain` = [L_x, L_y], m).
pub fn check(defects: &[Defect], spec: &WeaveSpec, domain: [f64; 2]) -> Result<(), WeaveError> {
    for (k, d) in defects.iter().enumerate() {
        let key = |name: &str| format!("defect[{k}].{name}");
        let index = |name: &str, i: usize, n: usize, what: &str| {
            if i < n {
                Ok(())
            } else {
                Err(error(
                    &key(name),
                    format!(
                        "{what} {i} is out of range: the weave has {n} {what} yarns (0..={})",
                        n.saturating_sub(1)
                    ),
                ))
            }
        };
        let positive = |name: &str, v: f64| positive(&key(name), v);
        let finite = |name: &str, v: f64| finite(&key(name), v);
        let cut_inside =
            |position: f64, gap: f64, length: f64| cut_inside(&key(""), position, gap, length);
        let count = |dir: Direction| match dir {
            Direction::Warp => spec.warp_yarns,
            Direction::Weft => spec.weft_yarns,
        };
        match d {
            Defect::MissingPick { weft } => index("weft", *weft, spec.weft_yarns, "weft")?,
            Defect::BrokenWarp { .. } | Defect::BrokenFill { .. } => {
                let (direction, yarn, position, gap) = d.broken().expect("a broken yarn");
                let (name, axis) = match direction {
                    Direction::Warp => ("warp", 0),
                    Direction::Weft => ("weft", 1),
                };
                index(name, yarn, count(direction), name)?;
                cut_inside(position, gap, domain[axis])?;
            }
            Defect::Waviness {
                direction,
                yarn,
                amplitude,
                wavelength,
            } => {
                if let Some(y) = yarn {
                    index("yarn", *y, count(*direction), "such")?;
                }
                positive("amplitude", *amplitude)?;
                positive("wavelength", *wavelength)?;
            }
            Defect::Wrinkle {
                axis,
                position,
                width,
                amplitude,
            } => check_wrinkle(
                &key(""),
                *axis,
                [*position, *width, *amplitude],
                domain[axis.index()],
                // The crossings' centrelines at ±a, their sections h/2 beyond.
                super::weave::amplitude(spec) + 0.5 * spec.yarn_height,
            )?,
            Defect::PulledInFilling { weft, pull_length } => {
                index("weft", *weft, spec.weft_yarns, "weft")?;
                check_pull(&key("pull_length"), *pull_length, domain[1])?;
            }
            Defect::Separation {
                direction,
                yarn,
                gap,
                position,
                width,
            } => {
                let n = count(*direction);
                if *yarn + 1 >= n {
                    return Err(error(
                        &key("yarn"),
                        format!(
                            "the gap opens between yarn {yarn} and the next: yarn must be in \
                             0..={} for {n} yarns",
                            n.saturating_sub(2)
                        ),
                    ));
                }
                positive("gap", *gap)?;
                finite("position", *position)?;
                positive("width", *width)?;
            }
            // Built and checked by the 3-D weave.
            Defect::LayerSeparation { .. } => {}
        }
    }
    Ok(())
}

/// Moves the crossings of the yarns that cross a wavy yarn (module doc); refuses a waviness
/// that would reorder a yarn's crossings.
pub fn move_crossings(defects: &[Defect], paths: &mut [YarnPath]) -> Result<(), WeaveError> {
    let original = paths.to_vec();
    for (k, d) in defects.iter().enumerate() {
        let Defect::Waviness {
            direction,
            yarn,
            amplitude,
            wavelength,
        } = *d
        else {
            continue;
        };
        for wavy in original
            .iter()
            .filter(|p| p.direction == direction && yarn.is_none_or(|y| y == p.index))
        {
            let (_, e_w) = wavy.axes();
            for other in paths.iter_mut().filter(|p| p.direction != direction) {
                let (e_t, _) = other.axes();
                let along: f64 = (0..3).map(|c| e_t[c] * e_w[c]).sum();
                let shift = along * amplitude * (2.0 * PI * other.position / wavelength).sin();
                other.crossings[wavy.index] += shift;
            }
        }
        for p in paths.iter() {
            let length = p.length();
            let ordered = p.crossings.windows(2).all(|w| w[1] > w[0])
                && p.crossings[0] > 0.0
                && p.crossings[p.crossings.len() - 1] < length;
            if !ordered {
                return Err(error(
                    &format!("defect[{k}].amplitude"),
                    format!(
                        "{amplitude} m moves a wavy yarn past its neighbour's crossing (spacing \
                         {} m): lower the amplitude below half the spacing",
                        p.spacing
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The wrinkles' bending of the fabric applied to a point (module doc).
pub fn fabric_map(defects: &[Defect], p: [f64; 3]) -> [f64; 3] {
    let mut p = p;
    for d in defects {
        let Defect::Wrinkle {
            axis,
            position,
            width,
            amplitude,
        } = *d
        else {
            continue;
        };
        let c = axis.index();
        let offset = p[c] - position;
        if offset.abs() > 0.5 * width {
            continue;
        }
        let f = amplitude * bump(offset, width);
        let slope = -amplitude * PI / width * (2.0 * PI * offset / width).sin();
        let norm = (1.0 + slope * slope).sqrt();
        let z = p[2];
        p[c] -= z * slope / norm;
        p[2] = f + z / norm;
    }
    p
}

/// Does a defect remove this yarn entirely?
pub fn removes(defects: &[Defect], path: &YarnPath) -> bool {
    defects.iter().any(|d| {
        matches!(d, Defect::MissingPick { weft } if path.direction == Direction::Weft && path.index == *weft)
    })
}

/// The intervals of t ∈ [0, length] where the yarn's fibers remain after the cuts.
pub fn kept_intervals(defects: &[Defect], path: &YarnPath, length: f64) -> Vec<(f64, f64)> {
    let mut kept: Vec<(f64, f64)> = vec![(0.0, length)];
    for d in defects {
        let cut = match *d {
            Defect::BrokenWarp { .. } | Defect::BrokenFill { .. } => match d.broken() {
                Some((direction, yarn, position, gap))
                    if path.direction == direction && path.index == yarn =>
                {
                    (position - 0.5 * gap, position + 0.5 * gap)
                }
                _ => continue,
            },
            Defect::PulledInFilling { weft, pull_length }
                if path.direction == Direction::Weft && path.index == weft =>
            {
                (length - pull_length, f64::INFINITY)
            }
            _ => continue,
        };
        kept = kept
            .into_iter()
            .flat_map(|(a, b)| {
                [(a, b.min(cut.0)), (a.max(cut.1), b)]
                    .into_iter()
                    .filter(|(lo, hi)| hi > lo)
            })
            .collect();
    }
    kept
}

/// Displacement of yarn `path`'s centreline at t by the displacing defects (module doc);
/// `paths` are all yarns (for the separation line).
pub fn centreline_offset(
    defects: &[Defect],
    path: &YarnPath,
    paths: &[YarnPath],
    t: f64,
) -> [f64; 3] {
    let mut offset = [0.0; 3];
    let centre = path.centre(t);
    let (_, e_w) = path.axes();
    for d in defects {
        match *d {
            Defect::Waviness {
                direction,
                yarn,
                amplitude,
                wavelength,
            } if direction == path.direction && yarn.is_none_or(|y| y == path.index) => {
                let s = amplitude * (2.0 * PI * t / wavelength).sin();
                for c in 0..3 {
                    offset[c] += s * e_w[c];
                }
            }
            Defect::Separation {
                direction,
                yarn,
                gap,
                position,
                width,
            } => {
                // The line midway between yarn and yarn + 1 of `direction`.
                let of = |i: usize| {
                    paths
                        .iter()
                        .find(|p| p.direction == direction && p.index == i)
                        .map_or(0.0, |p| p.position)
                };
                let line = 0.5 * (of(yarn) + of(yarn + 1));
                // (across-coordinate of the point, coordinate along the separated yarns, the
                // in-plane unit vector across them).
                let (across, along, normal) = match direction {
                    Direction::Warp => (centre[1], centre[0], [0.0, 1.0, 0.0]),
                    Direction::Weft => (centre[0], centre[1], [1.0, 0.0, 0.0]),
                };
                if across > line {
                    let s = gap * bump(along - position, width);
                    for c in 0..3 {
                        offset[c] += s * normal[c];
                    }
                }
            }
            Defect::LayerSeparation {
                plane,
                ramp,
                axis,
                ref lift,
            } => {
                let rise = if path.binder {
                    ((centre[2] - plane) / ramp + 0.5).clamp(0.0, 1.0)
                } else if centre[2] > plane {
                    1.0
                } else {
                    0.0
                };
                offset[2] += rise * lift.height(centre[axis.index()]).0;
            }
            _ => {}
        }
    }
    offset
}
