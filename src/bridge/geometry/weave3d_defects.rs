//! Defects of a 3-D weave (`[[geometry.defect]]` of `kind = "weave3d"`): the 2-D weave's
//! defects ([`super::weave_defects`]) placed by column and layer, and the separation of two
//! plies of the stack.
//!
//! Each table is resolved into the 2-D [`Defect`]s on the 3-D weave's yarn paths (their indices:
//! [`Weave3dSpec::stuffer_index`], [`Weave3dSpec::binder_index`], [`Weave3dSpec::weft_index`]),
//! so removal, cutting, in-plane waviness and the crease are the 2-D code's:
//! - `missing_pick`: weft column `weft`, weft layer `layer` (0 at the top) removed;
//! - `broken_fill`: that weft cut, t ∈ (position − gap/2, position + gap/2) along y;
//! - `broken_warp`: stuffer column `warp`, warp layer `layer`, or binder `binder` of binder
//!   column `warp` (0; 0..n − 2 layer-to-layer), cut along x;
//! - `waviness`, `direction = "warp"`: the stuffers of column `yarn` (all when not given) in
//!   warp layer `layer` (all when not given) displaced across their axis by amplitude ·
//!   sin(2π x / wavelength); the wefts are straight, so nothing else moves, and amplitude <
//!   `warp_spacing` − `yarn_width` keeps a stuffer out of the binder columns; with `binder`
//!   (not with `layer`) binder `binder` of binder column `yarn` (all binder columns when not
//!   given) is displaced so instead, the stuffers staying (the same clearance keeps it out of
//!   the stuffer columns; the wefts it passes over and under are straight along y, so it stays
//!   on them);
//!   `direction = "weft"`: the wefts of column `yarn`, layer `layer` (each optional) displaced
//!   along x by amplitude · sin(2π y / wavelength); the stuffers are straight along x (nothing
//!   to move), and a binder's flat run over column i moves with the wavy weft it lies on (its
//!   two crossings shifted by the weft's displacement at the binder's y, as the 2-D
//!   [`super::weave_defects::move_crossings`] does for crossing yarns); its transit shortens by
//!   up to the amplitude and must still fit (the binder fit check on g − amplitude). A wavy
//!   weft that no binder lies on moves alone (the overlap check judges its clearance to the
//!   binders' transits);
//! - `wrinkle`: the 2-D weave's crease on the whole stack (the 2-D [`Defect::Wrinkle`]
//!   unchanged, its map [`super::weave_defects::fabric_map`]): every stuffer, weft of every
//!   layer and binder is laid onto z = f(c) = amplitude · b(c − position) about the stack's
//!   mid-plane z = 0, each point carried along the surface normal, so every ply rises by
//!   `amplitude` at the crease line (f' = 0 there) and nothing moves beyond width/2 from it.
//!   Plies that touched keep their normal distance, so no new overlap: a plain vertical lift
//!   z + f(c) would shear each section and sink touching plies into each other on the slopes by
//!   h (1 − cos θ), tan θ = f'. The fabric stretches along c by 1 − z κ at z off the mid-plane
//!   (κ the crease's curvature, ∫ κ ds = 0 over the crease: a fiber crossing it keeps its
//!   length to first order), one-to-one while (2n + 1) h/2 · 2π² |amplitude| / width² < 1
//!   (checked); the overlap check judges the rest;
//! - `pulled_in_filling`: weft column `weft`, layer `layer` pulled in from the selvedge at
//!   y = L_y by `pull_length`: its last `pull_length` removed (t > L_y − pull_length), the 2-D
//!   cut. The 2-D pick keeps its crimped path up to its new end and the warps keep theirs; a 3-D
//!   weft is straight, so what is left of it stays straight in place, and the stuffers and
//!   binders it no longer reaches keep their paths (as for a missing pick: the fabric set with
//!   the pick in place, and the pull withdrew it afterwards);
//! - `separation`: the stack's plies numbered from the top (ply 2l = weft layer l, ply 2l + 1 =
//!   warp layer l, 0 ≤ `ply` ≤ 2n − 3); a gap opens under ply `ply`, at the plane
//!   z_p = T − (ply + 1) h between it and the next (T the stack's top). Every stuffer and weft
//!   whose centreline is above z_p rises by δ(c) along z, c the coordinate along `axis`;
//!   δ is `gap` · b(c_k − position) at the yarn columns c_k across `axis` (b the raised-cosine
//!   bump of `wrinkle`, `width` wide), flat over each column's width w and the cosine path
//!   between columns (the binders' path shape, [`super::weave3d::flat_over_columns`]), so
//!   touching yarns of the lifted plies rise together at their crossings (a smooth δ(c) would
//!   move a stuffer and the weft it lies on apart or into each other across the weft's width).
//!   Binders follow: a binder rises by δ(c) · clamp((z − z_p)/h + ½, 0, 1), z its centreline's
//!   height: fully where it passes above the plane, not where it passes below (its levels are
//!   h/2 or more from z_p), continuously on the transit. The gap between the two plies'
//!   surfaces is δ: `gap` at a column at `position`.

use super::weave::YarnPath;
use super::weave::{error, Direction, WeaveError};
use super::weave3d::{flat_over_columns, Weave3dSpec};
use super::weave_defects::{
    bump, check_pull, check_wrinkle, cut_inside, finite, positive, Axis, Defect,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One `[[geometry.defect]]` table of a 3-D weave (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Defect3d {
    MissingPick {
        /// Weft column.
        weft: usize,
        /// Weft layer, 0 at the top.
        layer: usize,
    },
    BrokenWarp {
        /// Stuffer column (with `layer`) or binder column (with `binder`).
        warp: usize,
        /// Warp layer of the stuffer, 0 at the top.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        layer: Option<usize>,
        /// Binder of the binder column.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        binder: Option<usize>,
        /// m, along x.
        position: f64,
        /// m.
        gap: f64,
    },
    BrokenFill {
        weft: usize,
        layer: usize,
        /// m, along y.
        position: f64,
        /// m.
        gap: f64,
    },
    Waviness {
        /// "warp" (stuffers, or binders with `binder`) or "weft".
        direction: Direction,
        /// Stuffer, binder or weft column (all when not given).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        yarn: Option<usize>,
        /// Warp or weft layer (all when not given).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        layer: Option<usize>,
        /// Binder of the binder column (`direction = "warp"`): the binder, not the stuffers, is
        /// wavy.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        binder: Option<usize>,
        /// m.
        amplitude: f64,
        /// m.
        wavelength: f64,
    },
    Wrinkle {
        axis: Axis,
        /// m, along `axis`.
        position: f64,
        /// m.
        width: f64,
        /// m (either sign).
        amplitude: f64,
    },
    PulledInFilling {
        weft: usize,
        layer: usize,
        /// m, along y.
        pull_length: f64,
    },
    Separation {
        /// The gap opens under this ply (module doc).
        ply: usize,
        /// m.
        gap: f64,
        axis: Axis,
        /// m, along `axis`.
        position: f64,
        /// m.
        width: f64,
    },
}

/// Reads table `k` of `[[geometry.defect]]`.
pub(crate) fn read(k: usize, table: toml::Value) -> Result<Defect3d, String> {
    table
        .try_into()
        .map_err(|e: toml::de::Error| format!("`geometry.defect[{k}]`: {}", e.message()))
}

/// Checks the defects against the weave and resolves them into 2-D defects on its paths
/// (module doc).
pub(crate) fn resolve(spec: &Weave3dSpec) -> Result<Vec<Defect>, WeaveError> {
    let s = &spec.yarns;
    let n = spec.layers;
    let domain = spec.domain();
    let mut out = Vec::new();
    for (k, d) in spec.defect.iter().enumerate() {
        let key = |name: &str| format!("defect[{k}].{name}");
        let index = |name: &str, i: usize, count: usize, what: &str| {
            if i < count {
                Ok(i)
            } else {
                Err(error(
                    &key(name),
                    format!(
                        "{i} is out of range: the weave has {count} {what} (0..={})",
                        count.saturating_sub(1)
                    ),
                ))
            }
        };
        let weft = |i: usize, l: usize| -> Result<usize, WeaveError> {
            let i = index("weft", i, s.weft_yarns, "weft columns")?;
            let l = index("layer", l, n, "weft layers")?;
            Ok(spec.weft_index(i, l))
        };
        match *d {
            Defect3d::MissingPick { weft: i, layer } => out.push(Defect::MissingPick {
                weft: weft(i, layer)?,
            }),
            Defect3d::BrokenFill {
                weft: i,
                layer,
                position,
                gap,
            } => {
                let weft = weft(i, layer)?;
                cut_inside(&key(""), position, gap, domain[1])?;
                out.push(Defect::BrokenFill {
                    weft,
                    position,
                    gap,
                });
            }
            Defect3d::PulledInFilling {
                weft: i,
                layer,
                pull_length,
            } => {
                let weft = weft(i, layer)?;
                check_pull(&key("pull_length"), pull_length, domain[1])?;
                out.push(Defect::PulledInFilling { weft, pull_length });
            }
            Defect3d::Wrinkle {
                axis,
                position,
                width,
                amplitude,
            } => {
                // The stack and a binder above and below: (2n + 1) h / 2 from the mid-plane.
                let half_thickness = spec.top() + s.yarn_height;
                check_wrinkle(
                    &key(""),
                    axis,
                    [position, width, amplitude],
                    domain[axis.index()],
                    half_thickness,
                )?;
                out.push(Defect::Wrinkle {
                    axis,
                    position,
                    width,
                    amplitude,
                });
            }
            Defect3d::BrokenWarp {
                warp: j,
                layer,
                binder,
                position,
                gap,
            } => {
                let j = index("warp", j, s.warp_yarns, "stuffer and binder columns")?;
                let warp = match (layer, binder) {
                    (Some(l), None) => {
                        spec.stuffer_index(j, index("layer", l, n - 1, "warp layers")?)
                    }
                    (None, Some(b)) => spec.binder_index(
                        j,
                        index("binder", b, spec.binders_per_column(), "binders per column")?,
                    ),
                    _ => {
                        return Err(error(
                            &key("layer"),
                            "give either `layer` (a stuffer's warp layer) or `binder` (a \
                             binder of the binder column), not both or neither"
                                .into(),
                        ))
                    }
                };
                cut_inside(&key(""), position, gap, domain[0])?;
                out.push(Defect::BrokenWarp {
                    warp,
                    position,
                    gap,
                });
            }
            Defect3d::Waviness {
                direction,
                yarn,
                layer,
                binder,
                amplitude,
                wavelength,
            } => {
                positive(&key("amplitude"), amplitude)?;
                positive(&key("wavelength"), wavelength)?;
                let wavy_binder = match (direction, binder, layer) {
                    (_, None, _) => None,
                    (Direction::Warp, Some(b), None) => Some(index(
                        "binder",
                        b,
                        spec.binders_per_column(),
                        "binders per column",
                    )?),
                    (Direction::Weft, Some(_), _) => {
                        return Err(error(
                            &key("binder"),
                            "a binder runs along the warp: give `direction = \"warp\"` with \
                             `binder`"
                                .into(),
                        ))
                    }
                    (Direction::Warp, Some(_), Some(_)) => {
                        return Err(error(
                            &key("layer"),
                            "give either `layer` (a stuffer's warp layer) or `binder` (a \
                             binder of the binder column), not both"
                                .into(),
                        ))
                    }
                };
                let (count, layer_count, what) = match (direction, wavy_binder) {
                    (Direction::Warp, None) => (s.warp_yarns, n - 1, "stuffer columns"),
                    (Direction::Warp, Some(_)) => (s.warp_yarns, 1, "binder columns"),
                    (Direction::Weft, _) => (s.weft_yarns, n, "weft columns"),
                };
                match direction {
                    Direction::Warp => {
                        let clearance = s.warp_spacing - s.yarn_width;
                        let (wavy, next) = match wavy_binder {
                            None => ("stuffer", "binder"),
                            Some(_) => ("binder", "stuffer"),
                        };
                        if amplitude >= clearance {
                            return Err(error(
                                &key("amplitude"),
                                format!(
                                    "{amplitude} m moves a {wavy} into the {next} column next \
                                     to it: lower it below warp_spacing − yarn_width = \
                                     {clearance:e} m"
                                ),
                            ));
                        }
                    }
                    Direction::Weft => {
                        // A binder's flat run follows its weft: its transit shortens by up to
                        // the amplitude and must still fit (h/2 · κ < 1, weave3d).
                        let g = s.weft_spacing - s.yarn_width - amplitude;
                        let fold = 0.25 * s.yarn_height * spec.binder_step() * (PI / g).powi(2);
                        if g <= 0.0 || fold >= 1.0 {
                            return Err(error(
                                &key("amplitude"),
                                format!(
                                    "{amplitude} m shortens a binder's transit to {g:.4e} m, too \
                                     short to cross the thickness without folding its section \
                                     (h/2 · κ = {fold:.3} ≥ 1): lower the amplitude or raise \
                                     weft_spacing"
                                ),
                            ));
                        }
                    }
                }
                let columns = match yarn {
                    Some(j) => {
                        let j = index("yarn", j, count, what)?;
                        j..j + 1
                    }
                    None => 0..count,
                };
                let layers = match layer {
                    Some(l) => {
                        let l = index("layer", l, layer_count, "layers of that direction")?;
                        l..l + 1
                    }
                    None => 0..layer_count,
                };
                for j in columns {
                    for l in layers.clone() {
                        out.push(Defect::Waviness {
                            direction,
                            yarn: Some(match (direction, wavy_binder) {
                                (Direction::Warp, None) => spec.stuffer_index(j, l),
                                (Direction::Warp, Some(b)) => spec.binder_index(j, b),
                                (Direction::Weft, _) => spec.weft_index(j, l),
                            }),
                            amplitude,
                            wavelength,
                        });
                    }
                }
            }
            Defect3d::Separation {
                ply,
                gap,
                axis,
                position,
                width,
            } => {
                let ply = index("ply", ply, 2 * n - 2, "ply interfaces (plies 0..=2n − 2)")?;
                positive(&key("gap"), gap)?;
                finite(&key("position"), position)?;
                positive(&key("width"), width)?;
                let h = s.yarn_height;
                let [x_columns, y_columns] = spec.columns();
                let (columns, spacing) = match axis {
                    Axis::X => (x_columns, s.weft_spacing),
                    Axis::Y => (y_columns, s.warp_spacing),
                };
                let rises: Vec<f64> = columns
                    .iter()
                    .map(|c| gap * bump(c - position, width))
                    .collect();
                if rises.iter().all(|r| *r == 0.0) {
                    return Err(error(
                        &key("position"),
                        format!(
                            "the region {position:e} ± {:e} m along {axis:?} holds no yarn \
                             column (centres {:.4e} … {:.4e} m): move position or widen width",
                            0.5 * width,
                            columns[0],
                            columns[columns.len() - 1]
                        ),
                    ));
                }
                let lift = flat_over_columns(
                    Direction::Warp,
                    0.0,
                    &columns,
                    spacing,
                    s.yarn_width,
                    &rises,
                );
                out.push(Defect::LayerSeparation {
                    plane: spec.top() - (ply + 1) as f64 * h,
                    ramp: h,
                    axis,
                    lift: Box::new(lift),
                });
            }
        }
    }
    Ok(out)
}

/// Moves each binder's flat run over a weft column with the wavy weft it lies on (over or under
/// it: centreline levels h apart), by that weft's displacement at the binder's y (module doc).
pub(crate) fn move_binder_runs(spec: &Weave3dSpec, paths: &mut [YarnPath]) {
    let h = spec.yarns.yarn_height;
    let n = spec.layers;
    let top = spec.top();
    for d in &spec.defect {
        let Defect3d::Waviness {
            direction: Direction::Weft,
            yarn,
            layer,
            amplitude,
            wavelength,
            ..
        } = *d
        else {
            continue;
        };
        let wavy = |l: usize| layer.is_none_or(|w| w == l);
        for binder in paths.iter_mut().filter(|p| p.binder) {
            let shift = amplitude * (2.0 * PI * binder.position / wavelength).sin();
            for i in (0..spec.yarns.weft_yarns).filter(|i| yarn.is_none_or(|y| y == *i)) {
                let level = binder.levels[2 * i];
                let touches = (0..n).filter(|&l| wavy(l)).any(|l| {
                    ((level - (top - 0.5 * h - 2.0 * l as f64 * h)).abs() - h).abs() < 1e-9 * h
                });
                if touches {
                    binder.crossings[2 * i] += shift;
                    binder.crossings[2 * i + 1] += shift;
                }
            }
        }
    }
}
