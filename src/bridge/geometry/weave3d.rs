//! 3-D woven fabric generator (`[geometry] kind = "weave3d"`): straight warp (stuffer) and weft
//! layers stacked alternately, bound through the thickness by binder (z-) yarns.
//!
//! Axes as in the 2-D weave ([`super::weave`]): warps and binders along x, wefts along y, the
//! stack's mid-plane z = 0. Every yarn has the one section w × h (`yarn_width`, `yarn_height`)
//! and the yarn options of the 2-D weave (explicit fibers through the yarn generator, or lumped
//! fibers), placed on its path by [`super::weave::YarnPath::place`].
//!
//! Stack (n = `layers` weft layers, n − 1 warp layers between them, each layer one yarn height h,
//! touching): top of the stack T = (2n − 1) h/2, weft layer l (0 at the top) at
//! z = T − h/2 − 2 l h, warp layer l (0..n − 1) at z = T − 3h/2 − 2 l h. Weft column i at
//! x_i = (i + ½) s_x (s_x = `weft_spacing`, `weft_yarns` columns); in y, columns alternate
//! s_y = `warp_spacing` apart: column 2j (j < `warp_yarns`) holds the n − 1 stuffers, column
//! 2j + 1 the binders, so L_x = n_weft s_x, L_y = 2 n_warp s_y. Stuffers and wefts are straight.
//!
//! A binder's centreline has level L(i) at weft column i, flat over the column's width,
//! x ∈ [x_i − w/2, x_i + w/2], and the cosine path of the 2-D weave between neighbouring columns
//! over the transit g = s_x − w. Levels (the binder touches the yarn it passes):
//! - `orthogonal`: over the top and under the bottom of the stack in turn, L(i) = ±(T + h/2) =
//!   ±n h (+ at even i); `weft_yarns` even.
//! - `layer_to_layer`: n − 1 binders per binder column; binder b binds weft layers b and b + 1
//!   only: over weft b at even i (L = T + h/2 − 2 b h), under weft b + 1 at odd i
//!   (L = T + h/2 − 2 b h − 4 h); `weft_yarns` even.
//! - `angle_interlock`: one binder that crosses the full thickness diagonally over n weft
//!   columns, one layer per column, and back: L(i) = T + h/2 − 2 h min(i mod 2n, 2n − i mod 2n)
//!   (between wefts l − 1 and l at the warp layer's level at column l); `weft_yarns` a multiple
//!   of 2n.
//!
//! Fabric thickness (every architecture, n ≥ 2): the stack plus a binder above and below,
//! t = (2n + 1) h. A binder fits when its section does not fold on the transit's curvature
//! κ = Δ π²/(2 g²) (Δ the level change): h/2 · κ < 1, i.e. g > (π/2) √(h Δ); the built fibers
//! then go through the overlap check.
//!
//! Defects (`[[geometry.defect]]`, [`super::weave3d_defects`]) are placed by column and layer
//! and resolved into the 2-D weave's defects on these paths.
//!
//! The summary is the 2-D weave's ([`super::weave::WeaveSummary`]); `crimp_warp` is the stuffers'
//! (0: straight), `crimp_binder` the binders', `layers` = n.

use super::weave::{self, build_paths, Direction, WeaveError, WeaveLayout, WeaveSpec, YarnPath};
use super::weave3d_defects::{self, Defect3d};
use super::FiberSet;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the binders run through the thickness (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Architecture {
    Orthogonal,
    LayerToLayer,
    AngleInterlock,
}

/// The keys of `[geometry] kind = "weave3d"`: `architecture`, `layers`, the 2-D weave's keys
/// (`yarns`) except its pattern keys, and the 3-D defects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Weave3dKeys", into = "toml::Table")]
pub struct Weave3dSpec {
    pub architecture: Architecture,
    /// Weft layers n (n − 1 warp layers between them), ≥ 2.
    pub layers: usize,
    /// The yarn keys (`warp_yarns` = stuffer columns, `weft_yarns` = weft columns, …); the
    /// pattern is unused, its `defect` empty.
    pub yarns: WeaveSpec,
    /// `[[geometry.defect]]` of a 3-D weave ([`super::weave3d_defects`]).
    pub defect: Vec<Defect3d>,
}

/// The keys as written: the yarn keys without the unused pattern, and the 3-D keys (reads back
/// as the same spec).
impl From<Weave3dSpec> for toml::Table {
    fn from(spec: Weave3dSpec) -> toml::Table {
        let mut table = toml::Table::try_from(&spec.yarns).unwrap_or_default();
        table.remove("pattern");
        table.remove("defect");
        let architecture = match spec.architecture {
            Architecture::Orthogonal => "orthogonal",
            Architecture::LayerToLayer => "layer_to_layer",
            Architecture::AngleInterlock => "angle_interlock",
        };
        table.insert("architecture".into(), architecture.into());
        table.insert("layers".into(), (spec.layers as i64).into());
        if !spec.defect.is_empty() {
            if let Ok(defects) = toml::Value::try_from(&spec.defect) {
                table.insert("defect".into(), defects);
            }
        }
        table
    }
}

/// The table as read: the 3-D keys, the rest read as a 2-D weave's keys.
#[derive(Deserialize)]
struct Weave3dKeys {
    architecture: Architecture,
    layers: usize,
    #[serde(default)]
    defect: Vec<toml::Value>,
    #[serde(flatten)]
    rest: toml::Table,
}

impl TryFrom<Weave3dKeys> for Weave3dSpec {
    type Error = String;

    fn try_from(keys: Weave3dKeys) -> Result<Self, String> {
        let mut rest = keys.rest;
        for key in ["pattern", "twill", "satin_step", "satin_harness"] {
            if rest.contains_key(key) {
                return Err(format!(
                    "`geometry.{key}` is a 2-D weave key (kind = \"weave\"): a 3-D weave's \
                     interlacing is set by `architecture`; remove it"
                ));
            }
        }
        let defect = keys
            .defect
            .into_iter()
            .enumerate()
            .map(|(k, d)| weave3d_defects::read(k, d))
            .collect::<Result<_, _>>()?;
        // A 1 × 1 cell: whole repeats for any yarn count (the 3-D checks set the counts).
        rest.insert(
            "pattern".into(),
            toml::Value::Array(vec![toml::Value::Array(vec![toml::Value::Integer(1)])]),
        );
        let yarns: WeaveSpec =
            toml::Value::Table(rest)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let m = e.message().to_string();
                    if m.starts_with("unknown field") {
                        format!(
                            "{m}; a 3-D weave reads `architecture` and `layers` too, but not the \
                         pattern keys"
                        )
                    } else {
                        m
                    }
                })?;
        Ok(Weave3dSpec {
            architecture: keys.architecture,
            layers: keys.layers,
            yarns,
            defect,
        })
    }
}

impl Weave3dSpec {
    /// Top of the stack T = (2n − 1) h/2 (m).
    pub(crate) fn top(&self) -> f64 {
        (2 * self.layers - 1) as f64 * 0.5 * self.yarns.yarn_height
    }

    /// Binder levels at the weft columns, one row per binder of a binder column (module doc).
    fn binder_levels(&self) -> Vec<Vec<f64>> {
        let (n, h) = (self.layers, self.yarns.yarn_height);
        let over = self.top() + 0.5 * h;
        let columns = 0..self.yarns.weft_yarns;
        match self.architecture {
            Architecture::Orthogonal => vec![columns
                .map(|i| if i % 2 == 0 { over } else { -over })
                .collect()],
            Architecture::LayerToLayer => (0..n - 1)
                .map(|b| {
                    let l = over - 2.0 * b as f64 * h;
                    columns
                        .clone()
                        .map(|i| if i % 2 == 0 { l } else { l - 4.0 * h })
                        .collect()
                })
                .collect(),
            Architecture::AngleInterlock => vec![columns
                .map(|i| {
                    let k = i % (2 * n);
                    over - 2.0 * h * k.min(2 * n - k) as f64
                })
                .collect()],
        }
    }

    /// Binders in each binder column: n − 1 layer-to-layer, else 1.
    pub(crate) fn binders_per_column(&self) -> usize {
        match self.architecture {
            Architecture::LayerToLayer => self.layers - 1,
            _ => 1,
        }
    }

    /// Index among the warp-direction paths of stuffer column j's warp layer l.
    pub(crate) fn stuffer_index(&self, j: usize, l: usize) -> usize {
        j * (self.layers - 1) + l
    }

    /// Index among the warp-direction paths of binder b of binder column j (after the stuffers).
    pub(crate) fn binder_index(&self, j: usize, b: usize) -> usize {
        self.yarns.warp_yarns * (self.layers - 1) + j * self.binders_per_column() + b
    }

    /// Index among the wefts of weft column i's layer l.
    pub(crate) fn weft_index(&self, i: usize, l: usize) -> usize {
        i * self.layers + l
    }

    /// Centres of the weft columns along x and of the stuffer and binder columns along y (m).
    pub(crate) fn columns(&self) -> [Vec<f64>; 2] {
        let s = &self.yarns;
        let at = |count: usize, spacing: f64| -> Vec<f64> {
            (0..count).map(|i| (i as f64 + 0.5) * spacing).collect()
        };
        [
            at(s.weft_yarns, s.weft_spacing),
            at(2 * s.warp_yarns, s.warp_spacing),
        ]
    }

    /// The domain [L_x, L_y] (m).
    pub(crate) fn domain(&self) -> [f64; 2] {
        let s = &self.yarns;
        [
            s.weft_yarns as f64 * s.weft_spacing,
            (2 * s.warp_yarns) as f64 * s.warp_spacing,
        ]
    }

    /// The largest level change Δ of a binder between neighbouring columns (m).
    pub(crate) fn binder_step(&self) -> f64 {
        let h = self.yarns.yarn_height;
        match self.architecture {
            Architecture::Orthogonal => 2.0 * self.layers as f64 * h,
            Architecture::LayerToLayer => 4.0 * h,
            Architecture::AngleInterlock => 2.0 * h,
        }
    }

    /// The key checks that need no building.
    pub fn check(&self) -> Result<(), WeaveError> {
        let s = &self.yarns;
        if self.layers < 2 {
            return Err(weave::error(
                "layers",
                format!(
                    "a 3-D weave needs at least 2 weft layers (a warp layer between them), got \
                     {}; use layers ≥ 2, or kind = \"weave\" for a single-layer fabric",
                    self.layers
                ),
            ));
        }
        weave::check(s, &[vec![1]])?;
        let period = match self.architecture {
            Architecture::AngleInterlock => 2 * self.layers,
            _ => 2,
        };
        if s.weft_yarns % period != 0 {
            return Err(weave::error(
                "weft_yarns",
                format!(
                    "must be a multiple of {period} (a whole binder period: {}), got {}",
                    match self.architecture {
                        Architecture::AngleInterlock => "down the layers and back, 2 × layers",
                        _ => "over the top, under the bottom",
                    },
                    s.weft_yarns
                ),
            ));
        }
        let (w, h) = (s.yarn_width, s.yarn_height);
        let g = s.weft_spacing - w;
        let step = self.binder_step();
        let fold = 0.5 * h * 0.5 * step * (PI / g).powi(2);
        if g <= 0.0 || fold >= 1.0 {
            return Err(weave::error(
                "weft_spacing",
                format!(
                    "the binder cannot fit: its transit between weft columns, weft_spacing − \
                     yarn_width = {g:.4e} m, is too short to take it through {step:.4e} m of \
                     thickness without folding its section (h/2 · κ = {fold:.3} ≥ 1, κ = Δ π²/(2 \
                     g²)); raise weft_spacing above {:.4e} m, lower yarn_width or yarn_height, or \
                     use fewer layers",
                    w + 0.5 * PI * (h * step).sqrt()
                ),
            ));
        }
        weave3d_defects::resolve(self).map(|_| ())
    }

    /// The undisplaced paths: stuffers, binders, then wefts.
    pub fn yarn_paths(&self) -> Vec<YarnPath> {
        let s = &self.yarns;
        let (n, h, w) = (self.layers, s.yarn_height, s.yarn_width);
        let top = self.top();
        let [x_columns, y_columns] = self.columns();
        let straight = |direction, index, position, spacing, crossings: &Vec<f64>, z| YarnPath {
            direction,
            index,
            position,
            spacing,
            levels: vec![z; crossings.len()],
            crossings: crossings.clone(),
            binder: false,
        };
        let mut paths = Vec::new();
        for j in 0..s.warp_yarns {
            for l in 0..n - 1 {
                let z = top - 1.5 * h - 2.0 * l as f64 * h;
                paths.push(straight(
                    Direction::Warp,
                    self.stuffer_index(j, l),
                    y_columns[2 * j],
                    s.weft_spacing,
                    &x_columns,
                    z,
                ));
            }
        }
        let rows = self.binder_levels();
        for j in 0..s.warp_yarns {
            for (b, levels) in rows.iter().enumerate() {
                paths.push(YarnPath {
                    index: self.binder_index(j, b),
                    binder: true,
                    ..flat_over_columns(
                        Direction::Warp,
                        y_columns[2 * j + 1],
                        &x_columns,
                        s.weft_spacing,
                        w,
                        levels,
                    )
                });
            }
        }
        for (i, x) in x_columns.iter().enumerate() {
            for l in 0..n {
                let z = top - 0.5 * h - 2.0 * l as f64 * h;
                paths.push(straight(
                    Direction::Weft,
                    self.weft_index(i, l),
                    *x,
                    s.warp_spacing,
                    &y_columns,
                    z,
                ));
            }
        }
        paths
    }

    /// (fibers, centerline points, the key that sets the size) before generating: a lower bound
    /// (at least 8 points per spacing, breaks add points).
    pub fn size(&self) -> (f64, f64, &'static str) {
        let s = &self.yarns;
        let per_yarn = s.fibers_per_yarn.or(s.lumped_fibers).unwrap_or(1) as f64;
        let binders = self.binder_levels().len() as f64;
        let along_x = s.warp_yarns as f64 * ((self.layers - 1) as f64 + binders);
        let along_y = (s.weft_yarns * self.layers) as f64;
        let (px, py) = (
            8.0 * s.weft_yarns as f64 + 1.0,
            16.0 * s.warp_yarns as f64 + 1.0,
        );
        (
            (along_x + along_y) * per_yarn,
            per_yarn * (along_x * px + along_y * py),
            s.size_key(per_yarn, px.max(py)),
        )
    }
}

/// A path with `levels[k]` over column k (centres `columns`, `spacing` apart), flat over the
/// column's `width` and the cosine path of [`YarnPath::height`] between columns: two crossings
/// a column, half a spacing apart on average (so the projected length is columns × spacing).
/// The binders' path, and the lift of a layer separation.
pub(crate) fn flat_over_columns(
    direction: Direction,
    position: f64,
    columns: &[f64],
    spacing: f64,
    width: f64,
    levels: &[f64],
) -> YarnPath {
    YarnPath {
        direction,
        index: 0,
        position,
        spacing: 0.5 * spacing,
        levels: levels.iter().flat_map(|z| [*z, *z]).collect(),
        crossings: columns
            .iter()
            .flat_map(|c| [c - 0.5 * width, c + 0.5 * width])
            .collect(),
        binder: false,
    }
}

/// Builds the 3-D weave (deterministic for a spec, seed included, on any thread count).
pub fn generate_weave3d(spec: &Weave3dSpec) -> Result<(FiberSet, WeaveLayout), WeaveError> {
    spec.check()?;
    let yarns = WeaveSpec {
        defect: weave3d_defects::resolve(spec)?,
        ..spec.yarns.clone()
    };
    let mut paths = spec.yarn_paths();
    weave3d_defects::move_binder_runs(spec, &mut paths);
    build_paths(&yarns, paths, spec.domain(), Some(spec.layers))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_written_read_back_as_the_same_spec() {
        let text = "architecture = \"layer_to_layer\"\nlayers = 3\nwarp_yarns = 2\n\
                    weft_yarns = 2\nwarp_spacing = 1.0e-4\nweft_spacing = 1.6e-4\n\
                    yarn_width = 6.0e-5\nyarn_height = 2.0e-5\nmaterial = \"IM7\"\n\
                    lumped_fibers = 2\n[[defect]]\nkind = \"broken_warp\"\nwarp = 1\n\
                    binder = 1\nposition = 1.0e-4\ngap = 2.0e-5\n[[defect]]\n\
                    kind = \"separation\"\nply = 2\ngap = 1.0e-5\naxis = \"y\"\n\
                    position = 1.0e-4\nwidth = 2.0e-4\n[[defect]]\nkind = \"wrinkle\"\n\
                    axis = \"x\"\nposition = 1.6e-4\nwidth = 2.0e-4\namplitude = -5.0e-6\n\
                    [[defect]]\nkind = \"pulled_in_filling\"\nweft = 1\nlayer = 2\n\
                    pull_length = 5.0e-5";
        let spec: Weave3dSpec = toml::from_str(text).unwrap();
        assert_eq!(spec.architecture, Architecture::LayerToLayer);
        assert_eq!(spec.defect.len(), 4);
        spec.check().unwrap();
        let written = toml::to_string(&spec).unwrap();
        assert!(!written.contains("pattern"), "{written}");
        let again: Weave3dSpec = toml::from_str(&written).unwrap();
        assert_eq!(again, spec);
    }
}
