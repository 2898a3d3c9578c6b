//! TexGen import (`[geometry] kind = "texgen"`): the fibers of a textile saved by TexGen as a
//! `.tg3` file (XML, `<TexGenModel><Textile …>`), built by our weave generator.
//!
//! Two kinds of textile are read (the format as TexGen 3 writes it; see README "TexGen import"):
//!
//! 1. A 2-D weave's pattern cell (`<Textile type="CTextileWeave2D">`): `NumXYarns`,
//!    `NumYYarns`, `FabricThickness` T, one `<PatternCell x y>` per crossing holding two
//!    `<PatternElement value>` from the bottom up (1 = the x-yarn, 0 = the y-yarn), and
//!    `<XYarnData|YYarnData Width Height Spacing>` per yarn. TexGen's x-yarns are our warps
//!    (along x), its y-yarns our wefts, so the cell entry P[j][i] = 1 (warp j over weft i) when
//!    the top element of `<PatternCell x=i y=j>` is 1. The weave is then the one of
//!    `kind = "weave"` with that matrix, `warp_yarns` = NumXYarns, `weft_yarns` = NumYYarns,
//!    `warp_spacing` / `weft_spacing` / `yarn_width` / `yarn_height` from the yarn data (one
//!    value per direction, the same width and height in both: our generator has one section),
//!    except the crossing amplitude: TexGen stacks the two yarns of a crossing at T/4 and 3T/4,
//!    so a = T/4 (= h/2, touching sections, for TexGen's default T = 2h; larger T leaves a gap;
//!    T < 2h interpenetrates and is refused). Our cell is placed in our frame (warp j at
//!    y = (j + ½) s_warp, mid-plane z = 0): TexGen's is the same shifted by half a spacing.
//!    `GapSize`, `Resolution`, `Refine` (TexGen's interference correction, which reshapes
//!    sections) and `InPlaneTangents` do not change our geometry. Defects apply as to a weave.
//!
//! 2. Explicit yarns (any other textile with `<Yarn>` elements, e.g. `type="CTextile"`): each
//!    yarn's `<MasterNode Position Tangent Up>` points, its `<Interpolation type Periodic>` and
//!    its constant section (`<YarnSection type="CYarnSectionConstant"><Section
//!    type="CSectionEllipse"|"CSectionLenticular" Width Height>`). The centreline C(τ) is, on
//!    each interval between master nodes P_k and P_{k+1} (τ ∈ [0, 1]):
//!    - `CInterpolationLinear`: the chord P_k + τ (P_{k+1} − P_k);
//!    - `CInterpolationBezier`: the cubic Bézier with control points P_k, P_k + T_k d/3,
//!      P_{k+1} − T_{k+1} d/3, P_{k+1} (d = |P_{k+1} − P_k|), T_k the node's `Tangent` when it is
//!      non-zero, else unit(P_{k+1} − P_{k−1}) (across the ends of a periodic yarn through the
//!      repeat R = P_last − P_first; one-sided at the ends of an open one);
//!    - `CInterpolationCubic`: the C² cubic spline through the nodes in the node parameter,
//!      per coordinate (D_{k−1} + 4 D_k + D_{k+1} = 3 (x_{k+1} − x_{k−1}) for the node
//!      derivatives D_k; periodic with D_0 = D_n for a periodic yarn, natural
//!      (2 D_0 + D_1 = 3 (x_1 − x_0), likewise at the end) for an open one).
//!    The section frame at C: e_t = C'/|C'|, n = the node `Up` (interpolated linearly between
//!    nodes, default +z) made perpendicular to e_t, e_w = e_t × n (as the weave's e_w, n). The
//!    fibers are those of the weave generator's straight yarn (the case's yarn options: explicit
//!    fibers through the yarn generator, or lumped fibers) of the centreline's arc length L,
//!    a point (u, v, s) placed at C(s) + u e_w(s) + v n(s), s the arc length. The point spacing
//!    follows the weave's rule ([`super::weave`]: chords within its sagitta bound on the largest
//!    curvature), and the section must not fold: max over the section of (u k_w + v k_n) < 1,
//!    i.e. √((w/2 k_w)² + (h/2 k_n)²) < 1 for an ellipse, k the curvature vector.
//!
//! Lengths are in the textile's `GeometryScale` (TexGen's default "mm"; "m", "cm", "mm", "um"
//! and "in" are read). The cell size (for the summary's volume fraction and areal density) is the
//! box of a `<Domain type="CDomainPlanes">` with planes normal to ±x and ±y, else the yarns'
//! x and y `<Repeat>` vectors. The fibers' material and fiber model come from the case: TexGen's
//! yarn properties (`FibresPerYarn`, `FibreDiameter`) describe filament counts in the thousands.

use super::weave::{
    self, build_paths, check_twist_stays_in_section, check_yarn_model, error, pattern_cell,
    point_spacing, straight_yarn, yarn_paths, Direction, SectionShape, WeaveError, WeaveLayout,
    WeaveSpec, YarnPath,
};
use super::weave_defects;
use super::{Fiber, FiberSet};
use crate::math::quadrature::gauss_rule;
use crate::math::vector::{add, cross, dot, norm, scale, sub, unit, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The keys of `[geometry] kind = "texgen"`: the file, the textile's name, and the weave's yarn
/// options (`material`, `fibers_per_yarn`, `radius`, `lumped_fibers`, `packing`, `twist`, …,
/// `section` and `defect` for a pattern cell only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TexgenKeys", into = "TexgenKeys")]
pub struct TexgenSpec {
    /// The `.tg3` file, relative to the case file.
    pub path: PathBuf,
    /// The `<Textile name>` to read; needed when the file holds more than one.
    pub textile: Option<String>,
    /// The yarn option keys, as written (checked when the case is read).
    pub options: toml::Table,
}

/// The table as written: the import keys, the rest the weave's yarn options.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TexgenKeys {
    path: PathBuf,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    textile: Option<String>,
    #[serde(flatten)]
    options: toml::Table,
}

impl From<TexgenSpec> for TexgenKeys {
    fn from(spec: TexgenSpec) -> TexgenKeys {
        TexgenKeys {
            path: spec.path,
            textile: spec.textile,
            options: spec.options,
        }
    }
}

/// Keys that the file sets: a case giving one would be overridden.
const FILE_KEYS: [&str; 10] = [
    "pattern",
    "twill",
    "satin_step",
    "satin_harness",
    "warp_yarns",
    "weft_yarns",
    "warp_spacing",
    "weft_spacing",
    "yarn_width",
    "yarn_height",
];

impl TryFrom<TexgenKeys> for TexgenSpec {
    type Error = String;

    fn try_from(keys: TexgenKeys) -> Result<Self, String> {
        if let Some(key) = FILE_KEYS.iter().find(|k| keys.options.contains_key(**k)) {
            return Err(format!(
                "`geometry.{key}` is read from the TexGen file (kind = \"texgen\"): remove it"
            ));
        }
        // The options must read as a weave's keys (unknown keys and types fail here).
        weave_spec(&keys.options, placeholder_cell()).map_err(|m| {
            if m.starts_with("unknown field") {
                format!(
                    "{m}; kind = \"texgen\" reads `path`, `textile` and the yarn options of \
                     kind = \"weave\""
                )
            } else {
                m
            }
        })?;
        Ok(TexgenSpec {
            path: keys.path,
            textile: keys.textile,
            options: keys.options,
        })
    }
}

/// The file's part of a weave spec.
struct CellKeys {
    pattern: Vec<Vec<i64>>,
    warp_yarns: usize,
    weft_yarns: usize,
    warp_spacing: f64,
    weft_spacing: f64,
    yarn_width: f64,
    yarn_height: f64,
}

fn placeholder_cell() -> CellKeys {
    CellKeys {
        pattern: vec![vec![1]],
        warp_yarns: 1,
        weft_yarns: 1,
        warp_spacing: 1.0,
        weft_spacing: 1.0,
        yarn_width: 1.0,
        yarn_height: 0.5,
    }
}

/// The weave spec of the case's yarn options and the file's cell.
fn weave_spec(options: &toml::Table, cell: CellKeys) -> Result<WeaveSpec, String> {
    let mut table = options.clone();
    let pattern = cell
        .pattern
        .iter()
        .map(|row| toml::Value::Array(row.iter().map(|v| toml::Value::Integer(*v)).collect()))
        .collect();
    table.insert("pattern".into(), toml::Value::Array(pattern));
    for (key, n) in [
        ("warp_yarns", cell.warp_yarns),
        ("weft_yarns", cell.weft_yarns),
    ] {
        table.insert(key.into(), toml::Value::Integer(n as i64));
    }
    for (key, v) in [
        ("warp_spacing", cell.warp_spacing),
        ("weft_spacing", cell.weft_spacing),
        ("yarn_width", cell.yarn_width),
        ("yarn_height", cell.yarn_height),
    ] {
        table.insert(key.into(), toml::Value::Float(v));
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())
}

/// A file that cannot be imported: the file, the element (name and line) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {element}: {message}", path.display())]
pub struct TexgenError {
    pub path: PathBuf,
    /// `<Name attr="…">` at line N, or the file as a whole.
    pub element: String,
    pub message: String,
}

/// Reads the textile of `spec` (its path relative to `case_dir`) and builds its fibers and
/// layout. Errors from the weave's keys come back as (key, message).
pub fn generate_texgen(
    spec: &TexgenSpec,
    case_dir: &Path,
) -> Result<(FiberSet, WeaveLayout), ImportError> {
    let path = case_dir.join(&spec.path);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ImportError::File(TexgenError {
            path: path.clone(),
            element: "the file".into(),
            message: format!("cannot read it: {e}"),
        })
    })?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| {
        ImportError::File(TexgenError {
            path: path.clone(),
            element: "the file".into(),
            message: format!("is not well-formed XML: {e}"),
        })
    })?;
    let file = TexgenFile {
        path: &path,
        doc: &doc,
    };
    let textile = file.textile(spec.textile.as_deref())?;
    let scale = file.scale(textile)?;
    let kind = textile.attribute("type").unwrap_or("");
    if kind == "CTextileWeave2D" {
        file.pattern_cell(textile, scale, &spec.options)
    } else if has_child(textile, "Yarn") {
        file.master_node_yarns(textile, scale, &spec.options)
    } else {
        Err(file
            .error(
                textile,
                format!(
                    "a textile of type `{kind}` without <Yarn> elements: the import reads a \
                 CTextileWeave2D pattern cell or explicit yarns (<Yarn> with <MasterNode>s); \
                 save the textile from TexGen with its yarns"
                ),
            )
            .into())
    }
}

/// Why an import failed: the file (element named) or a weave key.
#[derive(Debug, Clone, PartialEq)]
pub enum ImportError {
    File(TexgenError),
    Key(WeaveError),
}

impl From<TexgenError> for ImportError {
    fn from(e: TexgenError) -> ImportError {
        ImportError::File(e)
    }
}

struct TexgenFile<'a, 'input> {
    path: &'a Path,
    doc: &'a roxmltree::Document<'input>,
}

type Node<'a, 'input> = roxmltree::Node<'a, 'input>;

fn has_child(node: Node, name: &str) -> bool {
    node.children().any(|c| c.has_tag_name(name))
}

fn children<'a, 'input>(node: Node<'a, 'input>, name: &'a str) -> Vec<Node<'a, 'input>> {
    node.children().filter(|c| c.has_tag_name(name)).collect()
}

impl<'a, 'input> TexgenFile<'a, 'input> {
    /// An error at `node`: `<Name index="…" name="…">` (line N).
    fn error(&self, node: Node, message: String) -> TexgenError {
        let line = self.doc.text_pos_at(node.range().start).row;
        let mut element = format!("<{}", node.tag_name().name());
        for key in ["index", "name", "type", "x", "y"] {
            if let Some(v) = node.attribute(key) {
                element.push_str(&format!(" {key}=\"{v}\""));
            }
        }
        element.push_str(&format!("> (line {line})"));
        TexgenError {
            path: self.path.to_path_buf(),
            element,
            message,
        }
    }

    /// The attribute `name` of `node`, or an error naming both.
    fn attribute(&self, node: Node<'a, 'input>, name: &str) -> Result<&'a str, TexgenError> {
        node.attribute(name)
            .ok_or_else(|| self.error(node, format!("has no `{name}` attribute")))
    }

    fn number(&self, node: Node<'a, 'input>, name: &str) -> Result<f64, TexgenError> {
        let text = self.attribute(node, name)?;
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                self.error(
                    node,
                    format!("`{name}` = \"{text}\" is not a finite number"),
                )
            })
    }

    fn count(&self, node: Node<'a, 'input>, name: &str) -> Result<usize, TexgenError> {
        let text = self.attribute(node, name)?;
        text.trim().parse::<usize>().map_err(|_| {
            self.error(
                node,
                format!("`{name}` = \"{text}\" is not a whole number ≥ 0"),
            )
        })
    }

    /// A TexGen vector attribute ("x, y, z"); `None` when absent.
    fn vector(&self, node: Node<'a, 'input>, name: &str) -> Result<Option<Vec3>, TexgenError> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        let parts: Vec<f64> = text
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                self.error(
                    node,
                    format!("`{name}` = \"{text}\" is not three numbers \"x, y, z\""),
                )
            })?;
        match parts[..] {
            [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok(Some([x, y, z])),
            _ => Err(self.error(
                node,
                format!("`{name}` = \"{text}\" is not three finite numbers \"x, y, z\""),
            )),
        }
    }

    /// The textile named `name`, or the only one.
    fn textile(&self, name: Option<&str>) -> Result<Node<'a, 'input>, TexgenError> {
        let root = self.doc.root_element();
        if !root.has_tag_name("TexGenModel") {
            return Err(self.error(
                root,
                "the root element is not <TexGenModel>: not a TexGen .tg3 file".into(),
            ));
        }
        let textiles = children(root, "Textile");
        let names: Vec<&str> = textiles
            .iter()
            .map(|t| t.attribute("name").unwrap_or(""))
            .collect();
        match (name, textiles.len()) {
            (_, 0) => Err(self.error(root, "holds no <Textile>".into())),
            (None, 1) => Ok(textiles[0]),
            (None, _) => Err(self.error(
                root,
                format!(
                    "holds {} textiles ({}): name one with `geometry.textile`",
                    textiles.len(),
                    names.join(", ")
                ),
            )),
            (Some(n), _) => textiles
                .iter()
                .find(|t| t.attribute("name") == Some(n))
                .copied()
                .ok_or_else(|| {
                    self.error(
                        root,
                        format!(
                            "has no textile named `{n}` (`geometry.textile`); it holds: {}",
                            names.join(", ")
                        ),
                    )
                }),
        }
    }

    /// Metres per file length unit, from the textile's `GeometryScale` (default mm).
    fn scale(&self, textile: Node) -> Result<f64, TexgenError> {
        match textile.attribute("GeometryScale").unwrap_or("mm").trim() {
            "m" => Ok(1.0),
            "cm" => Ok(1e-2),
            "mm" => Ok(1e-3),
            "um" | "µm" | "micron" => Ok(1e-6),
            "in" | "inch" => Ok(0.0254),
            other => Err(self.error(
                textile,
                format!(
                    "`GeometryScale` = \"{other}\" is not a length unit read here (m, cm, mm, \
                     um, in)"
                ),
            )),
        }
    }

    /// A CTextileWeave2D: its pattern cell and yarn data as a `kind = "weave"` spec.
    fn pattern_cell(
        &self,
        textile: Node<'a, 'input>,
        scale: f64,
        options: &toml::Table,
    ) -> Result<(FiberSet, WeaveLayout), ImportError> {
        let nx = self.count(textile, "NumXYarns")?;
        let ny = self.count(textile, "NumYYarns")?;
        if nx == 0 || ny == 0 {
            return Err(self
                .error(textile, "NumXYarns and NumYYarns must be ≥ 1".into())
                .into());
        }
        let thickness = self.number(textile, "FabricThickness")? * scale;
        // P[j][i] = 1 when x-yarn j is on top at y-yarn i.
        let mut pattern: Vec<Vec<Option<i64>>> = vec![vec![None; ny]; nx];
        let cells = children(textile, "PatternCell");
        if cells.len() != nx * ny {
            return Err(self
                .error(
                    textile,
                    format!(
                        "holds {} <PatternCell>s, expected NumXYarns × NumYYarns = {}",
                        cells.len(),
                        nx * ny
                    ),
                )
                .into());
        }
        for (k, cell) in cells.iter().enumerate() {
            // TexGen writes cell k at x = k mod NumYYarns, y = k div NumYYarns.
            let i = match cell.attribute("x") {
                Some(_) => self.count(*cell, "x")?,
                None => k % ny,
            };
            let j = match cell.attribute("y") {
                Some(_) => self.count(*cell, "y")?,
                None => k / ny,
            };
            if i >= ny || j >= nx {
                return Err(self
                    .error(
                        *cell,
                        format!("is outside the cell of {ny} × {nx} crossings (x < NumYYarns, y < NumXYarns)"),
                    )
                    .into());
            }
            let values: Vec<i64> = children(*cell, "PatternElement")
                .iter()
                .map(|e| match self.attribute(*e, "value")?.trim() {
                    "1" | "true" => Ok(1),
                    "0" | "false" => Ok(0),
                    v => {
                        Err(self.error(*e, format!("`value` = \"{v}\": 1 (x-yarn) or 0 (y-yarn)")))
                    }
                })
                .collect::<Result<_, _>>()?;
            if values.len() != 2 || values[0] == values[1] {
                return Err(self
                    .error(
                        *cell,
                        format!(
                            "holds the stack {values:?} (bottom first): a 2-D weave crossing \
                             is one x-yarn (1) and one y-yarn (0)"
                        ),
                    )
                    .into());
            }
            if pattern[j][i].replace(values[1]).is_some() {
                return Err(self
                    .error(*cell, "repeats a crossing given before".into())
                    .into());
            }
        }
        let pattern: Vec<Vec<i64>> = pattern
            .into_iter()
            .map(|row| row.into_iter().map(|v| v.unwrap_or(0)).collect())
            .collect();
        let x = self.yarn_data(textile, "XYarnData", nx, scale)?;
        let y = self.yarn_data(textile, "YYarnData", ny, scale)?;
        for (what, a, b) in [("Width", x.width, y.width), ("Height", x.height, y.height)] {
            if (a - b).abs() > 1e-9 * a.abs().max(b.abs()) {
                return Err(self
                    .error(
                        textile,
                        format!(
                            "x-yarns and y-yarns have different {what}s ({a:e} m, {b:e} m): \
                             our weave has one yarn section"
                        ),
                    )
                    .into());
            }
        }
        let amplitude = 0.25 * thickness;
        if amplitude < 0.5 * x.height * (1.0 - 1e-9) {
            return Err(self
                .error(
                    textile,
                    format!(
                        "FabricThickness {thickness:e} m is below twice the yarn height \
                         ({:e} m): the crossing yarns, stacked at T/4 and 3T/4, would \
                         interpenetrate (TexGen's Refine reshapes them, the import does not); \
                         set FabricThickness ≥ 2 × Height",
                        2.0 * x.height
                    ),
                )
                .into());
        }
        let spec = weave_spec(
            options,
            CellKeys {
                pattern,
                warp_yarns: nx,
                weft_yarns: ny,
                warp_spacing: x.spacing,
                weft_spacing: y.spacing,
                yarn_width: x.width,
                yarn_height: x.height,
            },
        )
        .map_err(|m| ImportError::Key(error("", m)))?;
        generate_cell(&spec, amplitude).map_err(ImportError::Key)
    }

    /// The one width, height and spacing of a direction's `count` yarn data (m).
    fn yarn_data(
        &self,
        textile: Node<'a, 'input>,
        name: &str,
        count: usize,
        scale: f64,
    ) -> Result<YarnData, TexgenError> {
        let data = children(textile, name);
        if data.len() != count {
            return Err(self.error(
                textile,
                format!(
                    "holds {} <{name}>s, expected {count} (one per yarn)",
                    data.len()
                ),
            ));
        }
        let mut first: Option<YarnData> = None;
        for node in data {
            let d = YarnData {
                width: self.number(node, "Width")? * scale,
                height: self.number(node, "Height")? * scale,
                spacing: self.number(node, "Spacing")? * scale,
            };
            if let Some(f) = &first {
                let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
                if !(same(f.width, d.width)
                    && same(f.height, d.height)
                    && same(f.spacing, d.spacing))
                {
                    return Err(self.error(
                        node,
                        format!(
                            "differs from the first <{name}> (width, height, spacing {:e}, {:e}, \
                             {:e} m): our weave has one width, height and spacing per direction",
                            f.width, f.height, f.spacing
                        ),
                    ));
                }
            } else {
                first = Some(d);
            }
        }
        Ok(first.expect("count ≥ 1"))
    }

    /// Explicit yarns: master nodes, interpolation and constant sections.
    fn master_node_yarns(
        &self,
        textile: Node<'a, 'input>,
        scale: f64,
        options: &toml::Table,
    ) -> Result<(FiberSet, WeaveLayout), ImportError> {
        if options.contains_key("defect") || options.contains_key("section") {
            return Err(ImportError::Key(error(
                if options.contains_key("defect") {
                    "defect"
                } else {
                    "section"
                },
                "is read for a pattern cell (CTextileWeave2D) only: explicit yarns take their \
                 sections from the file and have no defects; remove it"
                    .into(),
            )));
        }
        let base =
            weave_spec(options, placeholder_cell()).map_err(|m| ImportError::Key(error("", m)))?;
        check_yarn_model(&base).map_err(ImportError::Key)?;
        let yarns = children(textile, "Yarn");
        let mut read = Vec::with_capacity(yarns.len());
        for yarn in &yarns {
            read.push(self.yarn(*yarn, scale)?);
        }
        let domain = self.domain(textile, &yarns, scale)?;
        let mut fibers = Vec::new();
        let mut yarn_of_fiber = Vec::new();
        let mut paths = Vec::new();
        let mut centrelines = Vec::new();
        let mut counts = [0usize; 2];
        for (id, (node, yarn)) in yarns.iter().zip(&read).enumerate() {
            let mut spec = base.clone();
            spec.yarn_width = yarn.width;
            spec.yarn_height = yarn.height;
            spec.section = yarn.section;
            let (f, centreline) = yarn.curve.fibers(&spec, id).map_err(|e| match e {
                CurveError::Key(k) => ImportError::Key(k),
                CurveError::Geometry(m) => ImportError::File(self.error(*node, m)),
            })?;
            yarn_of_fiber.extend(std::iter::repeat(id).take(f.len()));
            fibers.extend(f);
            let chord = yarn.curve.chord();
            let direction = if chord[0].abs() >= chord[1].abs() {
                Direction::Warp
            } else {
                Direction::Weft
            };
            let (axis, across) = match direction {
                Direction::Warp => (0, 1),
                Direction::Weft => (1, 0),
            };
            let projected = chord[axis].abs();
            if projected <= 0.0 {
                return Err(self
                    .error(
                        *node,
                        "its master nodes end where they start in x and y: a yarn of a \
                         textile runs along x or y"
                            .into(),
                    )
                    .into());
            }
            let mean =
                |c: usize| centreline.iter().map(|p| p[c]).sum::<f64>() / centreline.len() as f64;
            let index = &mut counts[axis];
            paths.push(YarnPath {
                direction,
                index: *index,
                position: mean(across),
                spacing: projected,
                levels: vec![mean(2)],
                crossings: vec![0.5 * projected],
                binder: false,
            });
            *index += 1;
            centrelines.push(centreline);
        }
        Ok((
            FiberSet { fibers },
            WeaveLayout {
                yarn_of_fiber,
                removed: vec![false; paths.len()],
                paths,
                centrelines,
                domain,
                layers: None,
            },
        ))
    }

    /// One `<Yarn>`: its curve and section (m).
    fn yarn(&self, yarn: Node<'a, 'input>, scale_m: f64) -> Result<ImportedYarn, TexgenError> {
        let interpolation = yarn
            .children()
            .find(|c| c.has_tag_name("Interpolation"))
            .ok_or_else(|| self.error(yarn, "has no <Interpolation>".into()))?;
        let kind = match self.attribute(interpolation, "type")? {
            "CInterpolationLinear" => Interpolation::Linear,
            "CInterpolationBezier" => Interpolation::Bezier,
            "CInterpolationCubic" => Interpolation::Cubic,
            other => {
                return Err(self.error(
                    interpolation,
                    format!(
                        "interpolation `{other}` is not read: use CInterpolationLinear, \
                         CInterpolationBezier or CInterpolationCubic"
                    ),
                ))
            }
        };
        let periodic = match interpolation.attribute("Periodic").unwrap_or("1").trim() {
            "1" | "true" => true,
            "0" | "false" => false,
            v => return Err(self.error(interpolation, format!("`Periodic` = \"{v}\": 1 or 0"))),
        };
        let yarn_section = yarn
            .children()
            .find(|c| c.has_tag_name("YarnSection"))
            .ok_or_else(|| self.error(yarn, "has no <YarnSection>".into()))?;
        if self.attribute(yarn_section, "type")? != "CYarnSectionConstant" {
            return Err(self.error(
                yarn_section,
                "only a constant section (CYarnSectionConstant) is read: our yarns keep one \
                 section along their length"
                    .into(),
            ));
        }
        let section = yarn_section
            .children()
            .find(|c| c.has_tag_name("Section"))
            .ok_or_else(|| self.error(yarn_section, "has no <Section>".into()))?;
        let shape = match self.attribute(section, "type")? {
            "CSectionEllipse" => SectionShape::Ellipse,
            "CSectionLenticular" => {
                let distortion = match section.attribute("Distortion") {
                    Some(_) => self.number(section, "Distortion")?,
                    None => 0.0,
                };
                if distortion != 0.0 {
                    return Err(self.error(
                        section,
                        "a distorted lenticular section (Distortion ≠ 0) is not read".into(),
                    ));
                }
                SectionShape::Lenticular
            }
            other => {
                return Err(self.error(
                    section,
                    format!(
                        "section `{other}` is not read: use CSectionEllipse or \
                         CSectionLenticular"
                    ),
                ))
            }
        };
        let width = self.number(section, "Width")? * scale_m;
        let height = self.number(section, "Height")? * scale_m;
        if !(width > 0.0 && height > 0.0 && height <= width) {
            return Err(self.error(
                section,
                format!(
                    "Width {width:e} m and Height {height:e} m: both must be > 0, Height ≤ Width"
                ),
            ));
        }
        let mut nodes = Vec::new();
        for node in children(yarn, "MasterNode") {
            let position = self
                .vector(node, "Position")?
                .ok_or_else(|| self.error(node, "has no `Position` attribute".into()))?;
            let tangent = self.vector(node, "Tangent")?.unwrap_or([0.0; 3]);
            let up = self.vector(node, "Up")?.unwrap_or([0.0; 3]);
            let position = scale(position, scale_m);
            if nodes
                .last()
                .is_some_and(|last: &MasterNode| last.position == position)
            {
                return Err(self.error(
                    node,
                    "is at the same position as the master node before it".into(),
                ));
            }
            nodes.push(MasterNode {
                position,
                tangent: if norm(tangent) > 0.0 {
                    Some(unit(tangent))
                } else {
                    None
                },
                up: if norm(up) > 0.0 {
                    unit(up)
                } else {
                    [0.0, 0.0, 1.0]
                },
            });
        }
        if nodes.len() < 2 {
            return Err(self.error(
                yarn,
                format!("has {} <MasterNode>s, a yarn needs at least 2", nodes.len()),
            ));
        }
        if periodic && nodes.len() < 3 {
            return Err(self.error(
                yarn,
                "a periodic yarn needs at least 3 master nodes (the last one is the first \
                 shifted by the repeat)"
                    .into(),
            ));
        }
        let curve = Curve::new(&nodes, kind, periodic).map_err(|m| self.error(yarn, m))?;
        Ok(ImportedYarn {
            curve,
            width,
            height,
            section: shape,
        })
    }

    /// The cell size L_x, L_y (m): the domain's planes, else the yarns' repeats.
    fn domain(
        &self,
        textile: Node<'a, 'input>,
        yarns: &[Node<'a, 'input>],
        scale: f64,
    ) -> Result<[f64; 2], TexgenError> {
        if let Some(domain) = textile.children().find(|c| c.has_tag_name("Domain")) {
            if domain.attribute("type") == Some("CDomainPlanes") {
                let mut bounds = [[f64::NEG_INFINITY, f64::INFINITY]; 2];
                for plane in children(domain, "Plane") {
                    let normal = self
                        .vector(plane, "Normal")?
                        .ok_or_else(|| self.error(plane, "has no `Normal`".into()))?;
                    let d = self.number(plane, "d")? * scale;
                    // n · x ≥ d: a lower bound along +axis, an upper one along −axis.
                    for c in 0..2 {
                        let others = (0..3).filter(|&k| k != c).all(|k| normal[k] == 0.0);
                        if others && normal[c] > 0.0 {
                            bounds[c][0] = bounds[c][0].max(d / normal[c]);
                        } else if others && normal[c] < 0.0 {
                            bounds[c][1] = bounds[c][1].min(d / normal[c]);
                        }
                    }
                }
                if bounds
                    .iter()
                    .all(|b| b[1] > b[0] && b[1].is_finite() && b[0].is_finite())
                {
                    return Ok([bounds[0][1] - bounds[0][0], bounds[1][1] - bounds[1][0]]);
                }
            }
        }
        let mut size = [None, None];
        for yarn in yarns {
            for repeat in children(*yarn, "Repeat") {
                let Some(r) = self.vector(repeat, "value")? else {
                    continue;
                };
                for c in 0..2 {
                    if r[c] != 0.0 && r[1 - c] == 0.0 && size[c].is_none() {
                        size[c] = Some(r[c].abs() * scale);
                    }
                }
            }
        }
        match size {
            [Some(x), Some(y)] => Ok([x, y]),
            _ => Err(self.error(
                textile,
                "gives no cell size: add a <Domain type=\"CDomainPlanes\"> with planes normal \
                 to ±x and ±y, or <Repeat>s along x and y to the yarns (the summary's volume \
                 fraction and areal density need it)"
                    .into(),
            )),
        }
    }
}

struct YarnData {
    width: f64,
    height: f64,
    spacing: f64,
}

/// The weave of a pattern cell with crossing amplitude `amplitude` (m) instead of h/2.
pub fn generate_cell(
    spec: &WeaveSpec,
    amplitude: f64,
) -> Result<(FiberSet, WeaveLayout), WeaveError> {
    let cell = pattern_cell(spec)?;
    weave::check(spec, &cell)?;
    let s = spec.warp_spacing.min(spec.weft_spacing);
    let kappa = amplitude * (std::f64::consts::PI / s).powi(2);
    if 0.5 * spec.yarn_height * kappa >= 1.0 {
        return Err(error(
            "path",
            format!(
                "the path's curvature a π²/s² = {kappa:.4e} 1/m (a = FabricThickness/4) with \
                 half-height {} m folds the section over (needs h/2 · κ < 1): lower the \
                 FabricThickness or raise the spacings",
                0.5 * spec.yarn_height
            ),
        ));
    }
    let mut paths = yarn_paths(spec, &cell);
    for path in &mut paths {
        for level in &mut path.levels {
            *level = level.signum() * amplitude;
        }
    }
    let domain = [
        spec.weft_yarns as f64 * spec.weft_spacing,
        spec.warp_yarns as f64 * spec.warp_spacing,
    ];
    weave_defects::check(&spec.defect, spec, domain)?;
    weave_defects::move_crossings(&spec.defect, &mut paths)?;
    build_paths(spec, paths, domain, None)
}

struct MasterNode {
    position: Vec3,
    tangent: Option<Vec3>,
    up: Vec3,
}

struct ImportedYarn {
    curve: Curve,
    width: f64,
    height: f64,
    section: SectionShape,
}

/// How a yarn's centreline runs between its master nodes (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    Linear,
    Bezier,
    Cubic,
}

/// A yarn centreline: one cubic per interval, r(τ) = c₀ + c₁ τ + c₂ τ² + c₃ τ³ (τ ∈ [0, 1]),
/// the master nodes' up vectors, and the arc length at each interval's start.
#[derive(Debug, Clone)]
pub struct Curve {
    cubics: Vec<[Vec3; 4]>,
    ups: Vec<Vec3>,
    /// Arc length at the start of interval k (k = 0..=n), m.
    starts: Vec<f64>,
}

/// Gauss points per interval piece for the arc length.
const LENGTH_RULE: usize = 8;
/// Pieces per interval for the arc length and the curvature scan.
const PIECES: usize = 32;

enum CurveError {
    Key(WeaveError),
    Geometry(String),
}

impl Curve {
    /// The centreline through `nodes` by `kind` (module doc).
    fn new(nodes: &[MasterNode], kind: Interpolation, periodic: bool) -> Result<Curve, String> {
        let p: Vec<Vec3> = nodes.iter().map(|n| n.position).collect();
        let n = p.len() - 1;
        let cubics: Vec<[Vec3; 4]> = match kind {
            Interpolation::Linear => (0..n)
                .map(|k| [p[k], sub(p[k + 1], p[k]), [0.0; 3], [0.0; 3]])
                .collect(),
            Interpolation::Bezier => {
                let repeat = sub(p[n], p[0]);
                let tangent = |k: usize| -> Vec3 {
                    if let Some(t) = nodes[k].tangent {
                        return t;
                    }
                    let prev = match (k, periodic) {
                        (0, true) => sub(p[n - 1], repeat),
                        (0, false) => p[0],
                        _ => p[k - 1],
                    };
                    let next = match (k == n, periodic) {
                        (true, true) => add(p[1], repeat),
                        (true, false) => p[n],
                        _ => p[k + 1],
                    };
                    unit(sub(next, prev))
                };
                (0..n)
                    .map(|k| {
                        let d = norm(sub(p[k + 1], p[k])) / 3.0;
                        let b0 = p[k];
                        let b1 = add(p[k], scale(tangent(k), d));
                        let b2 = sub(p[k + 1], scale(tangent(k + 1), d));
                        let b3 = p[k + 1];
                        bezier_power_basis(b0, b1, b2, b3)
                    })
                    .collect()
            }
            Interpolation::Cubic => {
                let mut cubics = vec![[[0.0; 3]; 4]; n];
                for c in 0..3 {
                    let x: Vec<f64> = p.iter().map(|q| q[c]).collect();
                    let d = spline_derivatives(&x, periodic);
                    for k in 0..n {
                        let (d0, d1) = (d[k], d[(k + 1) % d.len()]);
                        let dx = x[k + 1] - x[k];
                        cubics[k][0][c] = x[k];
                        cubics[k][1][c] = d0;
                        cubics[k][2][c] = 3.0 * dx - 2.0 * d0 - d1;
                        cubics[k][3][c] = -2.0 * dx + d0 + d1;
                    }
                }
                cubics
            }
        };
        let mut starts = vec![0.0];
        for (k, cubic) in cubics.iter().enumerate() {
            let length = piece_length(cubic, 0.0, 1.0);
            if !(length > 0.0) {
                return Err(format!("interval {k} between master nodes has zero length"));
            }
            starts.push(starts[k] + length);
        }
        Ok(Curve {
            cubics,
            ups: nodes.iter().map(|n| n.up).collect(),
            starts,
        })
    }

    /// Arc length L (m).
    pub fn length(&self) -> f64 {
        *self.starts.last().expect("≥ 1 interval")
    }

    /// Last node − first node (the repeat of a periodic yarn).
    fn chord(&self) -> Vec3 {
        let last = self.cubics.last().expect("≥ 1 interval");
        let end = last.iter().fold([0.0; 3], |a, c| add(a, *c));
        sub(end, self.cubics[0][0])
    }

    /// (interval, τ) of arc length s ∈ [0, L].
    fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.cubics.len();
        let k = self.starts[1..n].partition_point(|&start| start <= s);
        let cubic = &self.cubics[k];
        let target = (s - self.starts[k]).max(0.0);
        let span = self.starts[k + 1] - self.starts[k];
        // Newton on s_k(τ) = target (ds/dτ = |r'|), from the proportional guess; bisection
        // bounds keep it in [0, 1].
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut tau = (target / span).clamp(0.0, 1.0);
        for _ in 0..60 {
            let f = piece_length(cubic, 0.0, tau) - target;
            if f.abs() <= 1e-15 * span {
                break;
            }
            if f > 0.0 {
                hi = tau;
            } else {
                lo = tau;
            }
            let next = tau - f / norm(derivative(cubic, tau));
            tau = if next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
        }
        (k, tau)
    }

    /// Point C(s), frame (e_t, e_w, n) and curvature vector at arc length s.
    fn frame(&self, s: f64) -> Result<(Vec3, [Vec3; 3], Vec3), String> {
        let (k, tau) = self.locate(s);
        Ok(self.frame_at(k, tau)?)
    }

    fn frame_at(&self, k: usize, tau: f64) -> Result<(Vec3, [Vec3; 3], Vec3), String> {
        let cubic = &self.cubics[k];
        let d1 = derivative(cubic, tau);
        let d2 = second_derivative(cubic, tau);
        let speed = norm(d1);
        let e_t = scale(d1, 1.0 / speed);
        let up = add(
            scale(self.ups[k], 1.0 - tau),
            scale(self.ups[(k + 1).min(self.ups.len() - 1)], tau),
        );
        let normal = sub(up, scale(e_t, dot(up, e_t)));
        if norm(normal) <= 1e-9 * norm(up) {
            return Err(format!(
                "the master nodes' Up vector is along the yarn in interval {k}: give Up \
                 perpendicular to the yarn"
            ));
        }
        let n = unit(normal);
        let e_w = cross(e_t, n);
        let curvature = scale(sub(d2, scale(e_t, dot(d2, e_t))), 1.0 / (speed * speed));
        Ok((evaluate(cubic, tau), [e_t, e_w, n], curvature))
    }

    /// The yarn's fibers (options and section of `spec`, seed offset `id`) and its centreline
    /// points at the point spacing (module doc).
    fn fibers(&self, spec: &WeaveSpec, id: usize) -> Result<(Vec<Fiber>, Vec<Vec3>), CurveError> {
        // The largest curvature, and the section's fold check, on a scan of every interval.
        let (w, h) = (spec.yarn_width, spec.yarn_height);
        let mut kappa: f64 = 0.0;
        for k in 0..self.cubics.len() {
            for m in 0..=2 * PIECES {
                let (_, [_, e_w, n], c) = self
                    .frame_at(k, m as f64 / (2 * PIECES) as f64)
                    .map_err(CurveError::Geometry)?;
                kappa = kappa.max(norm(c));
                let fold = (0.5 * w * dot(c, e_w)).hypot(0.5 * h * dot(c, n));
                if fold >= 1.0 {
                    return Err(CurveError::Geometry(format!(
                        "the centreline bends too sharply in interval {k} between master nodes \
                         (curvature {:.4e} 1/m): a {w:e} m × {h:e} m section folds over (needs \
                         √((w/2 k_w)² + (h/2 k_n)²) < 1); move the master nodes apart",
                        norm(c)
                    )));
                }
            }
        }
        let length = self.length();
        let dt = if kappa > 0.0 {
            point_spacing(spec, length, kappa).map_err(CurveError::Key)?
        } else {
            point_spacing(spec, length, 1e-300).map_err(CurveError::Key)?
        };
        let straight = straight_yarn(spec, id, length, dt).map_err(CurveError::Key)?;
        if spec.twist != 0.0 {
            check_twist_stays_in_section(spec, &straight).map_err(CurveError::Key)?;
        }
        let place = |u: f64, v: f64, s: f64| -> Result<Vec3, CurveError> {
            let (c, [_, e_w, n], _) = self
                .frame(s.clamp(0.0, length))
                .map_err(CurveError::Geometry)?;
            Ok(add(c, add(scale(e_w, u), scale(n, v))))
        };
        let steps = (length / dt).round() as usize;
        let centreline = (0..=steps)
            .map(|m| place(0.0, 0.0, length * m as f64 / steps as f64))
            .collect::<Result<Vec<_>, _>>()?;
        let fibers = straight
            .into_iter()
            .map(|f| {
                let points = f
                    .points
                    .iter()
                    .map(|p| place(p[0], p[1], p[2]))
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(Fiber { points, ..f })
            })
            .collect::<Result<Vec<_>, CurveError>>()?;
        Ok((fibers, centreline))
    }
}

fn bezier_power_basis(b0: Vec3, b1: Vec3, b2: Vec3, b3: Vec3) -> [Vec3; 4] {
    let mut c = [[0.0; 3]; 4];
    for i in 0..3 {
        c[0][i] = b0[i];
        c[1][i] = 3.0 * (b1[i] - b0[i]);
        c[2][i] = 3.0 * (b0[i] - 2.0 * b1[i] + b2[i]);
        c[3][i] = -b0[i] + 3.0 * b1[i] - 3.0 * b2[i] + b3[i];
    }
    c
}

fn evaluate(c: &[Vec3; 4], t: f64) -> Vec3 {
    let mut p = [0.0; 3];
    for i in 0..3 {
        p[i] = c[0][i] + t * (c[1][i] + t * (c[2][i] + t * c[3][i]));
    }
    p
}

fn derivative(c: &[Vec3; 4], t: f64) -> Vec3 {
    let mut p = [0.0; 3];
    for i in 0..3 {
        p[i] = c[1][i] + t * (2.0 * c[2][i] + 3.0 * t * c[3][i]);
    }
    p
}

fn second_derivative(c: &[Vec3; 4], t: f64) -> Vec3 {
    let mut p = [0.0; 3];
    for i in 0..3 {
        p[i] = 2.0 * c[2][i] + 6.0 * t * c[3][i];
    }
    p
}

/// ∫_{τ0}^{τ1} |r'(τ)| dτ by Gauss–Legendre on [`PIECES`] equal pieces of [0, 1] (the part of
/// them inside [τ0, τ1]).
fn piece_length(c: &[Vec3; 4], t0: f64, t1: f64) -> f64 {
    let rule = gauss_rule(LENGTH_RULE);
    let mut total = 0.0;
    for m in 0..PIECES {
        let a = (m as f64 / PIECES as f64).max(t0);
        let b = ((m + 1) as f64 / PIECES as f64).min(t1);
        if b <= a {
            continue;
        }
        total += (b - a)
            * rule
                .iter()
                .map(|(x, wt)| wt * norm(derivative(c, a + x * (b - a))))
                .sum::<f64>();
    }
    total
}

/// The node derivatives D_k of the C² cubic spline through x_0 … x_n in the node parameter:
/// periodic (n unknowns, D_n = D_0) or natural (n + 1 unknowns) (module doc).
fn spline_derivatives(x: &[f64], periodic: bool) -> Vec<f64> {
    let n = x.len() - 1;
    if periodic {
        let mut a = vec![vec![0.0; n]; n];
        let mut b = vec![0.0; n];
        for i in 0..n {
            a[i][i] += 4.0;
            a[i][(i + 1) % n] += 1.0;
            a[i][(i + n - 1) % n] += 1.0;
            // x_{−1} = x_{n−1} − (x_n − x_0): the node before the first through the repeat.
            let before = if i == 0 {
                x[n - 1] - (x[n] - x[0])
            } else {
                x[i - 1]
            };
            b[i] = 3.0 * (x[i + 1] - before);
        }
        solve(a, b)
    } else {
        let m = n + 1;
        let mut a = vec![vec![0.0; m]; m];
        let mut b = vec![0.0; m];
        for i in 0..m {
            if i == 0 {
                a[0][0] = 2.0;
                a[0][1] = 1.0;
                b[0] = 3.0 * (x[1] - x[0]);
            } else if i == n {
                a[n][n - 1] = 1.0;
                a[n][n] = 2.0;
                b[n] = 3.0 * (x[n] - x[n - 1]);
            } else {
                a[i][i - 1] = 1.0;
                a[i][i] = 4.0;
                a[i][i + 1] = 1.0;
                b[i] = 3.0 * (x[i + 1] - x[i - 1]);
            }
        }
        solve(a, b)
    }
}

/// Solves the (diagonally dominant) system A x = b by Gaussian elimination with partial
/// pivoting.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .expect("non-empty");
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let rest: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - rest) / a[row][row];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(p: Vec3) -> MasterNode {
        MasterNode {
            position: p,
            tangent: None,
            up: [0.0, 0.0, 1.0],
        }
    }

    #[test]
    fn every_interpolation_passes_through_its_nodes() {
        let nodes: Vec<MasterNode> = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.3],
            [2.0, 0.1, 0.0],
            [3.0, 0.0, -0.2],
            [4.0, 0.0, 0.0],
        ]
        .into_iter()
        .map(node)
        .collect();
        for kind in [
            Interpolation::Linear,
            Interpolation::Bezier,
            Interpolation::Cubic,
        ] {
            for periodic in [false, true] {
                let curve = Curve::new(&nodes, kind, periodic).unwrap();
                for (k, n) in nodes.iter().enumerate() {
                    let p = curve.frame(curve.starts[k]).unwrap().0;
                    assert!(
                        norm(sub(p, n.position)) < 1e-12,
                        "{kind:?} {periodic}: node {k} at {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn periodic_cubic_spline_is_c2_across_the_repeat() {
        // z = sin(2π x) sampled at 6 nodes over one repeat: slope and curvature join at the
        // ends, and the spline is close to the sine.
        let nodes: Vec<MasterNode> = (0..=6)
            .map(|k| {
                let x = k as f64 / 6.0;
                node([x, 0.0, 0.05 * (2.0 * std::f64::consts::PI * x).sin()])
            })
            .collect();
        let curve = Curve::new(&nodes, Interpolation::Cubic, true).unwrap();
        let (first, last) = (&curve.cubics[0], curve.cubics.last().unwrap());
        for (a, b) in [
            (derivative(first, 0.0), derivative(last, 1.0)),
            (second_derivative(first, 0.0), second_derivative(last, 1.0)),
        ] {
            assert!(norm(sub(a, b)) < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn arc_length_inverts() {
        let nodes: Vec<MasterNode> = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.4], [2.0, 0.0, 0.0]]
            .into_iter()
            .map(node)
            .collect();
        let curve = Curve::new(&nodes, Interpolation::Bezier, false).unwrap();
        for s in [0.0, 0.3, 1.1, curve.length()] {
            let (k, tau) = curve.locate(s);
            let back = curve.starts[k] + piece_length(&curve.cubics[k], 0.0, tau);
            assert!((back - s).abs() < 1e-12, "{s} -> {back}");
        }
    }
}
