//! `fibermech compare`: one case run as lines and as particles, side by side.
//!
//! The case file is read once; each run gets it with `representation` set to its own and with
//! the tables of the other representation left out (`[line]`, `[contact]` are read with lines,
//! `[particle]`, `[heat]` with particles: [`table_representation`]), so one file can carry the
//! settings of both. Tables that have no counterpart in the other representation (`[damage]`,
//! `[[obstacle]]`) are refused: the two runs would not be the same physics. Both cases are read
//! and checked before either runs; a run that fails names its representation and why.
//!
//! The comparison: every number both summaries report (nested ones by path, e.g.
//! `fibers[2].tension_n`), with the relative difference
//! (particle − line)/|line|, and per run its wall time, unknowns (degrees of freedom of the model,
//! supports included: 3 per node + 1 twist per segment for beams, 6 per sphere for particles;
//! conductivity: one temperature per node or sphere) and peak resident memory (VmHWM of the
//! process, reset before each run).

use super::case::Representation;
use super::convert::to_line::beam_model;
use super::memory::{peak_resident_bytes, reset_peak_resident};
use super::output::report::StudyOutput;
use super::study::{parse_case, table_representation, LoadedCase};
use serde_json::{json, Map, Value};
use std::path::Path;
use std::time::Instant;

/// The two representations, in the order they run.
pub const REPRESENTATIONS: [Representation; 2] = [Representation::Line, Representation::Particle];

/// Optional tables that only one representation reads and the other has no counterpart for.
const WITHOUT_COUNTERPART: [(&str, &str); 2] = [
    (
        "damage",
        "[damage] (cohesive damage of beams) has no particle counterpart here (particle bonds \
         break by [particle.rupture])",
    ),
    ("obstacle", "[[obstacle]] has no particle counterpart"),
];

/// The case file read as both representations.
pub fn load_both(path: &Path) -> Result<[LoadedCase; 2], String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read the case file: {e}", path.display()))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: malformed case file: {e}", path.display()))?;
    for (key, why) in WITHOUT_COUNTERPART {
        if table.contains_key(key) {
            return Err(format!(
                "{}: {why}, so the line and particle runs would not be the same physics: remove \
                 it to compare",
                path.display()
            ));
        }
    }
    let load = |representation: Representation| {
        let mut own = table.clone();
        own.retain(|key, _| {
            !is_optional_table(key) || table_representation(key).is_none_or(|r| r == representation)
        });
        own.insert("representation".into(), representation.name().into());
        let text = toml::to_string(&own).expect("a parsed table writes back");
        parse_case(&text, path).map_err(|e| {
            format!(
                "the case cannot run as representation = \"{}\": {e}",
                representation.name()
            )
        })
    };
    Ok([load(REPRESENTATIONS[0])?, load(REPRESENTATIONS[1])?])
}

/// The case file's optional tables (see `Case::given`).
fn is_optional_table(key: &str) -> bool {
    matches!(
        key,
        "line" | "particle" | "heat" | "contact" | "obstacle" | "damage" | "resin"
    )
}

/// One representation's run.
#[derive(Debug, Clone)]
pub struct Run {
    pub representation: Representation,
    pub output: StudyOutput,
    /// Wall time of the run (s).
    pub seconds: f64,
    pub unknowns: usize,
    /// Peak resident memory of the process during the run (bytes), where it can be read.
    pub peak_memory_bytes: Option<f64>,
}

/// One shared summary key.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub quantity: String,
    pub line: f64,
    pub particle: f64,
    /// (particle − line)/|line|; `None` when the line value is 0 and the particle value is not.
    pub relative_difference: Option<f64>,
    /// Whether both values are counts (JSON integers), printed as integers.
    pub count: bool,
}

/// A case run as lines and as particles.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub case: String,
    pub test: String,
    pub rows: Vec<Row>,
    /// Line, then particle.
    pub runs: [Run; 2],
}

/// Runs both cases (line first) with `run`; an error names the representation that failed.
pub fn compare(
    cases: &[LoadedCase; 2],
    run: &mut dyn FnMut(&LoadedCase) -> Result<StudyOutput, String>,
) -> Result<Comparison, String> {
    let mut runs = Vec::with_capacity(2);
    for case in cases {
        reset_peak_resident();
        let start = Instant::now();
        let output = run(case).map_err(|e| {
            format!(
                "the {} case `{}` cannot run as representation = \"{}\" (compare needs both \
                 representations): {e}",
                case.kind,
                case.name,
                case.representation.name()
            )
        })?;
        let seconds = start.elapsed().as_secs_f64();
        let peak_memory_bytes = peak_resident_bytes();
        runs.push(Run {
            representation: case.representation,
            unknowns: unknowns(case, &output),
            output,
            seconds,
            peak_memory_bytes,
        });
    }
    let [line, particle]: [Run; 2] = runs.try_into().expect("two runs");
    let rows = shared_rows(&line.output.summary, &particle.output.summary);
    Ok(Comparison {
        case: cases[0].name.clone(),
        test: cases[0].kind.to_string(),
        rows,
        runs: [line, particle],
    })
}

/// Degrees of freedom of the run's model (supports included): beams 3 per node + 1 twist per
/// segment of the case's fibers, particles 6 per sphere of the summary's `particles`;
/// conductivity one temperature per node or sphere.
fn unknowns(case: &LoadedCase, output: &StudyOutput) -> usize {
    let heat = case.kind == "conductivity";
    match case.representation {
        Representation::Particle => {
            let spheres = output.get("particles").unwrap_or(0.0) as usize;
            if heat {
                spheres
            } else {
                6 * spheres
            }
        }
        Representation::Line => match beam_model(&case.material, case.fibers()) {
            Ok((model, _)) if heat => model.node_dof.len(),
            Ok((model, _)) => model.dofs,
            Err(_) => 0,
        },
    }
}

/// Every number both summaries hold at the same place (in the line summary's order), with its
/// relative difference. Nested values are named by their path: `fibers[2].tension_n`.
fn shared_rows(line: &Map<String, Value>, particle: &Map<String, Value>) -> Vec<Row> {
    let mut rows = Vec::new();
    for (key, value) in line {
        if let Some(other) = particle.get(key) {
            shared_values(key.clone(), value, other, &mut rows);
        }
    }
    rows
}

/// The rows of two values at the path `name`: numbers compared, objects by key, arrays by index.
fn shared_values(name: String, line: &Value, particle: &Value, rows: &mut Vec<Row>) {
    match (line, particle) {
        (Value::Number(a), Value::Number(b)) => {
            let (l, p) = (
                a.as_f64().unwrap_or(f64::NAN),
                b.as_f64().unwrap_or(f64::NAN),
            );
            rows.push(Row {
                quantity: name,
                line: l,
                particle: p,
                relative_difference: relative_difference(l, p),
                count: a.is_u64() && b.is_u64(),
            });
        }
        (Value::Object(a), Value::Object(b)) => {
            for (key, value) in a {
                if let Some(other) = b.get(key) {
                    shared_values(format!("{name}.{key}"), value, other, rows);
                }
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                shared_values(format!("{name}[{k}]"), x, y, rows);
            }
        }
        _ => {}
    }
}

/// (particle − line)/|line|: 0 when both are 0, `None` when only the line value is.
pub fn relative_difference(line: f64, particle: f64) -> Option<f64> {
    if line != 0.0 {
        Some((particle - line) / line.abs())
    } else if particle == 0.0 {
        Some(0.0)
    } else {
        None
    }
}

impl Comparison {
    /// The comparison as the JSON of `compare.json` and `compare --json`.
    pub fn to_json(&self) -> Value {
        let quantities: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                json!({"quantity": r.quantity, "line": r.line, "particle": r.particle,
                       "relative_difference": r.relative_difference})
            })
            .collect();
        let run = |r: &Run| {
            json!({"seconds": r.seconds, "unknowns": r.unknowns,
                   "peak_memory_bytes": r.peak_memory_bytes, "summary": r.output.summary})
        };
        json!({
            "case": self.case,
            "test": self.test,
            "quantities": quantities,
            "line": run(&self.runs[0]),
            "particle": run(&self.runs[1]),
        })
    }

    /// The comparison as a text table.
    pub fn table(&self) -> String {
        let mut t = format!(
            "{} ({}): line vs particle\n{:<32} {:>15} {:>15} {:>11}\n",
            self.case, self.test, "quantity", "line", "particle", "rel.diff"
        );
        let mut row = |name: &str, l: String, p: String, d: String| {
            t.push_str(&format!("{name:<32} {l:>15} {p:>15} {d:>11}\n"));
        };
        let diff = |d: Option<f64>| d.map_or("-".to_string(), |d| format!("{d:.2e}"));
        for r in &self.rows {
            let show = |x: f64| {
                if r.count {
                    format!("{x}")
                } else {
                    format!("{x:.6e}")
                }
            };
            row(
                &r.quantity,
                show(r.line),
                show(r.particle),
                diff(r.relative_difference),
            );
        }
        let [l, p] = &self.runs;
        let pair = |f: &dyn Fn(&Run) -> Option<f64>| {
            let (a, b) = (f(l), f(p));
            let d = match (a, b) {
                (Some(a), Some(b)) => diff(relative_difference(a, b)),
                _ => "-".into(),
            };
            let show = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.4}"));
            (show(a), show(b), d)
        };
        let (a, b, d) = pair(&|r| Some(r.seconds));
        row("run time (s)", a, b, d);
        let (_, _, d) = pair(&|r| Some(r.unknowns as f64));
        row(
            "unknowns",
            l.unknowns.to_string(),
            p.unknowns.to_string(),
            d,
        );
        let (a, b, d) = pair(&|r| r.peak_memory_bytes.map(|m| m / 1e6));
        row("peak memory (MB)", a, b, d);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_differences_and_shared_rows() {
        assert_eq!(relative_difference(2.0, 3.0), Some(0.5));
        assert_eq!(relative_difference(-2.0, -3.0), Some(-0.5));
        assert_eq!(relative_difference(0.0, 0.0), Some(0.0));
        assert_eq!(relative_difference(0.0, 1.0), None);
        let line = json!({"case": "c", "f": 1.0, "n": 3, "only_line": 2.0,
                          "fibers": [{"t": 1.0, "s": "x"}, {"t": 2.0}]});
        let particle = json!({"case": "c", "n": 4, "f": 1.5, "only_particle": 1.0,
                              "fibers": [{"t": 1.1}, {"t": 1.8}]});
        let rows = shared_rows(line.as_object().unwrap(), particle.as_object().unwrap());
        let names: Vec<&str> = rows.iter().map(|r| r.quantity.as_str()).collect();
        assert_eq!(names, ["f", "n", "fibers[0].t", "fibers[1].t"]);
        assert!(!rows[0].count && rows[1].count);
        assert!((rows[3].relative_difference.unwrap() + 0.1).abs() < 1e-12);
    }

    #[test]
    fn each_run_reads_its_own_tables() {
        let dir =
            std::env::temp_dir().join(format!("fibermech_compare_unit_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("case.toml");
        let base = "name = \"c\"\nrepresentation = \"line\"\n[[material]]\nname = \"M\"\n\
                    youngs_modulus = 1e9\nshear_modulus = 4e8\ndensity = 1e3\n[geometry]\n\
                    kind = \"straight_fiber\"\nlength = 1e-3\nradius = 1e-5\nsegments = 4\n\
                    material = \"M\"\n[test]\nkind = \"tension\"\nstrain = 0.01\nsteps = 1\n";
        std::fs::write(
            &path,
            format!("{base}[line]\nmax_iterations = 20\n[particle]\nsphere_spacing = 5e-4\n"),
        )
        .unwrap();
        let [line, particle] = load_both(&path).unwrap();
        assert_eq!(line.representation, Representation::Line);
        assert_eq!(particle.representation, Representation::Particle);
        assert_eq!(particle.particle.sphere_spacing, Some(5e-4));
        std::fs::write(&path, format!("{base}[damage]\nlaw = \"critical_force\"\n")).unwrap();
        let e = load_both(&path).unwrap_err();
        assert!(e.contains("[damage]") && e.contains("remove it"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
