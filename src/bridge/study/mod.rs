//! The studies: one file per `[test] kind`. A study file owns its `[test]` keys (a serde struct
//! with `deny_unknown_fields`), their checks and the tables it needs, its number of load steps,
//! and its run on either representation; the [`REGISTRY`] below makes it known, one line each.
//!
//! Adding a study: write `bridge/study/my_test.rs` with
//! ```ignore
//! #[derive(Debug, Deserialize)]
//! #[serde(deny_unknown_fields)]
//! pub struct MyTest { pub load: f64, pub steps: usize }
//! impl TestKeys for MyTest { const KIND: &'static str = "my_test"; }
//! impl Study for MyTest { fn check(..), fn steps(..), fn run(..) }
//! ```
//! and add the line `my_test::MyTest,` to `registry!` below (README: "Adding a study").

pub mod conductivity_infused;
pub mod conductivity_network;
pub mod conductivity_strain;
pub mod line_steps;
pub mod particle_steps;
pub mod record;
pub mod resin_explicit;
pub mod resin_steps;

use super::case::{check_memory, read_table, Case, CaseError, Representation};
use super::convert::export_lammps::{export_lammps, LammpsModel, LammpsRun};
use super::convert::particle_model::bond_count;
use super::geometry::FiberSet;
use super::memory::particle_bytes;
use super::output::report::{StudyError, StudyOutput};
use record::Recorder;
use serde::de::DeserializeOwned;
use std::path::Path;
use std::sync::Arc;

/// Declares each study's module and its registry entry: `module::Keys` per line.
macro_rules! registry {
    ($($module:ident :: $keys:ident),* $(,)?) => {
        $(pub mod $module;)*

        /// Every study: `[test] kind` selects the entry of that name.
        pub static REGISTRY: &[StudyKind] = &[$(study::<$module::$keys>()),*];
    };
}

registry! {
    tension::Tension,
    three_point_bending::ThreePointBending,
    torsion::Torsion,
    cantilever::Cantilever,
    conductivity::Conductivity,
    yarn_tension::YarnTension,
    capstan::Capstan,
    contact_press::ContactPress,
    ablation::Ablation,
    weave_tighten::WeaveTighten,
    weave_compression::WeaveCompression,
    resin_tension::ResinTension,
    resin_shear::ResinShear,
    oscillatory_shear::OscillatoryShear,
    infused_stiffness::InfusedStiffness,
}

/// A study: the parsed keys of one `[test]` table, which check the case and run it.
pub trait Study: std::fmt::Debug + Send + Sync {
    /// Checks the keys' values and the tables the study needs; errors name the key
    /// (`test.<key>`, or the table) and the fix.
    fn check(&self, case: &Case, path: &Path) -> Result<(), CaseError>;
    /// Number of load steps (the length of the progress bar).
    fn steps(&self) -> usize;
    /// Runs the study on the case's fibers, reporting progress and frames to `recorder` after
    /// each load step. The summary's common keys (`case`, `representation`, `test`) are added
    /// by [`run_case`].
    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        recorder: &mut Recorder,
    ) -> Result<StudyOutput, StudyError>;
    /// What `export-lammps` scripts for this test of `case` on `fibers`; `None`: the model
    /// alone; an error when the test's keys cannot be scripted.
    fn lammps_run(
        &self,
        _case: &Case,
        _fibers: &FiberSet,
    ) -> Result<Option<LammpsRun>, StudyError> {
        Ok(None)
    }
}

/// The `[test]` keys of a study, read by serde; `KIND` is its `[test] kind`, `TABLES` the
/// optional tables it reads (of `line`, `particle`, `heat`, `contact`, `obstacle`, `damage`;
/// a case giving another is refused), `LOAD` the key of its load (named when a converged state
/// is not physical).
pub trait TestKeys: Study + DeserializeOwned + 'static {
    const KIND: &'static str;
    const TABLES: &'static [&'static str];
    const LOAD: &'static str;
    /// Whether the study runs on a particle geometry (a resin network).
    const PARTICLE_SET: bool = false;
    /// Whether the study runs on fibers.
    const FIBERS: bool = true;
}

/// A registry entry: a kind, the tables it reads, its load key, whether it runs on a particle
/// geometry, and the parser of its keys.
pub struct StudyKind {
    pub kind: &'static str,
    pub tables: &'static [&'static str],
    pub load: &'static str,
    pub particle_set: bool,
    pub fibers: bool,
    parse: fn(&toml::Table) -> Result<Arc<dyn Study>, (String, String)>,
}

/// The registry entry of the study with keys `T`.
pub const fn study<T: TestKeys>() -> StudyKind {
    StudyKind {
        kind: T::KIND,
        tables: T::TABLES,
        load: T::LOAD,
        particle_set: T::PARTICLE_SET,
        fibers: T::FIBERS,
        parse: parse_keys::<T>,
    }
}

/// Reads the keys of `T` from the `[test]` table (without `kind`); an error is (field, message)
/// with the field the offending key when the reader names one.
fn parse_keys<T: TestKeys>(table: &toml::Table) -> Result<Arc<dyn Study>, (String, String)> {
    read_table::<T>(table, "test").map(|keys| Arc::new(keys) as Arc<dyn Study>)
}

/// The registry entry of `kind`.
fn entry(kind: &str) -> Option<&'static StudyKind> {
    REGISTRY.iter().find(|s| s.kind == kind)
}

/// A case with its study: the `[test]` keys read and checked by the study of its kind.
#[derive(Debug, Clone)]
pub struct LoadedCase {
    pub case: Case,
    /// The registry name of the study.
    pub kind: &'static str,
    pub study: Arc<dyn Study>,
}

impl std::ops::Deref for LoadedCase {
    type Target = Case;
    fn deref(&self) -> &Case {
        &self.case
    }
}

/// Reads a case file and its study; every error names the file, the key and the fix.
pub fn load_case(path: &Path) -> Result<LoadedCase, CaseError> {
    with_study(Case::load(path)?, path)
}

/// Parses case-file text and its study; `path` names the file in errors and anchors relative
/// geometry paths.
pub fn parse_case(text: &str, path: &Path) -> Result<LoadedCase, CaseError> {
    with_study(Case::parse(text, path)?, path)
}

/// The study of the case's `[test] kind` reads the `[test]` keys and checks them.
fn with_study(case: Case, path: &Path) -> Result<LoadedCase, CaseError> {
    let known = || {
        REGISTRY
            .iter()
            .map(|s| s.kind)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let entry = entry(&case.test.kind).ok_or_else(|| {
        CaseError::new(
            path,
            "test.kind",
            format!("unknown test kind `{}`: one of {}", case.test.kind, known()),
        )
    })?;
    if case.particle_set().is_some() && !entry.particle_set {
        let network: Vec<&str> = REGISTRY
            .iter()
            .filter(|s| s.particle_set)
            .map(|s| s.kind)
            .collect();
        let runs = if network.is_empty() {
            "no test runs on one yet".to_string()
        } else {
            format!("it runs {}", network.join(", "))
        };
        return Err(CaseError::new(
            path,
            "test.kind",
            format!(
                "the {} test runs on fibers, and `[geometry] kind = \"resin_network\"` is a \
                 particle network: {runs}",
                entry.kind
            ),
        ));
    }
    if case.particle_set().is_none() && !entry.fibers {
        return Err(CaseError::new(
            path,
            "test.kind",
            format!(
                "the {} test runs on a resin network (`[geometry] kind = \"resin_network\"`), \
                 not on fibers",
                entry.kind
            ),
        ));
    }
    let study = (entry.parse)(&case.test.keys)
        .map_err(|(field, message)| CaseError::new(path, &field, message))?;
    study.check(&case, path)?;
    check_tables_used(&case, path, entry)?;
    if case.representation == Representation::Particle && entry.tables.contains(&"particle") {
        let particles: usize = case
            .fibers()
            .fibers
            .iter()
            .map(|f| bond_count(f, &case.particle, false) + 1)
            .sum();
        let field = if case.particle.sphere_spacing.is_some() {
            "particle.sphere_spacing"
        } else {
            "geometry"
        };
        check_particle_memory(path, field, particles as f64)?;
    }
    Ok(LoadedCase {
        case,
        kind: entry.kind,
        study,
    })
}

/// Every optional table the case gives is read: with its representation (`[particle]` and
/// `[heat]` with particles, the rest with lines) and by the study; else an error naming the
/// table, why, and the tests that read it.
fn check_tables_used(case: &Case, path: &Path, entry: &StudyKind) -> Result<(), CaseError> {
    for &table in &case.given {
        let header = if table == "obstacle" {
            "[[obstacle]]".to_string()
        } else {
            format!("[{table}]")
        };
        let readers: Vec<&str> = REGISTRY
            .iter()
            .filter(|s| s.tables.contains(&table))
            .map(|s| s.kind)
            .collect();
        let read_by = if readers.is_empty() {
            "no test reads it".to_string()
        } else {
            format!("read by {}", readers.join(", "))
        };
        if let Some(needs) = table_representation(table).filter(|&r| r != case.representation) {
            return Err(CaseError::new(
                path,
                table,
                format!(
                    "{header} is read only with representation = \"{}\" ({read_by}); remove it \
                     or change the representation",
                    needs.name()
                ),
            ));
        }
        if !entry.tables.contains(&table) {
            return Err(CaseError::new(
                path,
                table,
                format!(
                    "{header} is not used by the {} test ({read_by}); remove it",
                    entry.kind
                ),
            ));
        }
    }
    Ok(())
}

/// The representation that reads the optional table `table`: `[particle]`, `[heat]` and
/// `[resin]` are read with particles, `[ablation]` with either (`None`), the rest (`[line]`, `[contact]`,
/// `[damage]`, `[[obstacle]]`) with lines.
pub fn table_representation(table: &str) -> Option<Representation> {
    match table {
        "particle" | "heat" => Some(Representation::Particle),
        // `[resin]` is read on a network (particles only, refused at `representation`) and
        // with `[infusion]` on either representation.
        "ablation" | "resin" | "infusion" => None,
        _ => Some(Representation::Line),
    }
}

/// Refuses a particle model of `particles` spheres that does not fit in memory, naming `field`
/// (the key that sets the sphere count).
pub fn check_particle_memory(path: &Path, field: &str, particles: f64) -> Result<(), CaseError> {
    check_memory(
        path,
        field,
        particle_bytes(particles),
        &format!("{particles:.2e} particles"),
    )
}

/// Runs a case end to end, with progress and frames through `recorder`. The summary starts
/// with the common keys `case`, `representation` and `test`, then the study's own.
pub fn run_case(case: &LoadedCase, recorder: &mut Recorder) -> Result<StudyOutput, StudyError> {
    // A converged state that is not physical: the study's load is too large.
    let load = entry(case.kind).map_or("the load", |e| e.load);
    let mut out = case
        .study
        .run(case, case.fibers(), recorder)
        .map_err(|e| match e {
            StudyError::Unphysical(m) => StudyError::Input(format!("{m}: lower `{load}`")),
            e => e,
        })?;
    let mut summary = serde_json::Map::new();
    summary.insert("case".into(), case.name.clone().into());
    summary.insert("representation".into(), case.representation.name().into());
    summary.insert("test".into(), case.kind.into());
    for (key, value) in std::mem::take(&mut out.summary) {
        if !summary.contains_key(&key) {
            summary.insert(key, value);
        }
    }
    // No summary value is NaN or ±∞ (serde_json writes those as null): a study leaves a key
    // out when it has no value, so a null here is a failed result, not an output.
    if let Some((key, _)) = summary.iter().find(|(_, v)| contains_null(v)) {
        return Err(StudyError::Solver(format!(
            "the summary value `{key}` is not a finite number: the result is not usable"
        )));
    }
    out.summary = summary;
    Ok(out)
}

/// Whether a JSON value is null or holds one (a non-finite number stored by `StudyOutput::set`).
fn contains_null(value: &serde_json::Value) -> bool {
    match value {
        serde_json::Value::Null => true,
        serde_json::Value::Array(items) => items.iter().any(contains_null),
        serde_json::Value::Object(map) => map.values().any(contains_null),
        _ => false,
    }
}

/// Writes the case's bonded particle model as a LAMMPS data file and input script in `dir`,
/// scripted for its test where the study says how ([`Study::lammps_run`]).
pub fn export_lammps_deck(case: &LoadedCase, dir: &Path) -> Result<(), StudyError> {
    if case.particle_set().is_some() {
        return resin_steps::export_network_deck(case, dir);
    }
    if case.infusion().is_some() {
        return infused_stiffness::export_infused_deck(case, dir);
    }
    let model = LammpsModel {
        name: &case.name,
        materials: &case.material,
        settings: &case.particle,
        fibers: case.fibers(),
    };
    let run = case
        .study
        .lammps_run(case, case.fibers())?
        .unwrap_or(LammpsRun::ModelOnly { test: case.kind });
    export_lammps(&model, run, dir)
}

/// `steps` ≥ 1, else an error naming `test.steps`.
pub fn check_steps(path: &Path, steps: usize) -> Result<(), CaseError> {
    if steps == 0 {
        return Err(CaseError::new(
            path,
            "test.steps",
            "must be at least 1".into(),
        ));
    }
    Ok(())
}

/// The value of the one key given of two alternatives `a` and `b` (`test.<key>`), checked by
/// `check`; an error naming `test.<a>` when neither or both are given, `meaning` saying what each
/// is.
pub fn exactly_one(
    path: &Path,
    (a, value_a): (&str, Option<f64>),
    (b, value_b): (&str, Option<f64>),
    meaning: &str,
    check: impl Fn(&str, f64) -> Result<(), CaseError>,
) -> Result<(), CaseError> {
    match (value_a, value_b) {
        (Some(v), None) => check(&format!("test.{a}"), v),
        (None, Some(v)) => check(&format!("test.{b}"), v),
        _ => Err(CaseError::new(
            path,
            &format!("test.{a}"),
            format!("give exactly one of {a} and {b} ({meaning})"),
        )),
    }
}

/// A load `value` finite and non-zero (a zero load has no response to measure: its stiffness
/// would be 0/0), else an error naming `field`.
pub fn check_load(path: &Path, field: &str, value: f64) -> Result<(), CaseError> {
    if !(value.is_finite() && value != 0.0) {
        return Err(CaseError::new(
            path,
            field,
            format!("must be a finite, non-zero number (the test load), got {value}"),
        ));
    }
    Ok(())
}

/// A strain `value` > −1 (−1 compresses the fiber to zero length), else an error naming `field`.
pub fn check_strain(path: &Path, field: &str, value: f64) -> Result<(), CaseError> {
    check_load(path, field, value)?;
    if value <= -1.0 {
        return Err(CaseError::new(
            path,
            field,
            format!(
                "must be > -1 (a strain of -1 compresses the fiber to zero length), got {value}"
            ),
        ));
    }
    Ok(())
}

/// The case's `[contact]` table, or an error naming the study that needs it.
pub fn require_contact(case: &Case, path: &Path) -> Result<(), CaseError> {
    if case.contact.is_none() {
        return Err(CaseError::new(
            path,
            "contact",
            format!(
                "the {} test needs a [contact] table (penalty law and friction)",
                case.test.kind
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::case::tests::TENSION;

    fn parse(text: &str) -> Result<LoadedCase, CaseError> {
        parse_case(text, Path::new("case.toml"))
    }

    #[test]
    fn the_study_reads_its_keys() {
        let case = parse(TENSION).unwrap();
        assert_eq!(case.kind, "tension");
        assert_eq!(case.study.steps(), 10);
    }

    #[test]
    fn test_key_errors_name_the_key() {
        let e = parse(&TENSION.replace("steps = 10", "steps = 10\nstrian = 2")).unwrap_err();
        assert_eq!(e.field, "test.strian", "{e}");
        let e = parse(&TENSION.replace("strain = 0.01", "strain = \"large\"")).unwrap_err();
        assert_eq!(e.field, "test.strain", "{e}");
        let e = parse(&TENSION.replace("steps = 10", "steps = 0")).unwrap_err();
        assert_eq!(e.field, "test.steps", "{e}");
        let e = parse(&TENSION.replace("kind = \"tension\"", "kind = \"tensile\"")).unwrap_err();
        assert_eq!(e.field, "test.kind");
        assert!(
            e.message.contains("capstan"),
            "the known kinds are listed: {e}"
        );
    }

    #[test]
    fn non_finite_summary_values_are_found() {
        let mut out = StudyOutput::default();
        out.set("finite", 1.0);
        assert!(!out.summary.values().any(contains_null));
        out.set("nan", f64::NAN);
        assert!(contains_null(&out.summary["nan"]));
        let nested = serde_json::json!({"fibers": [{"tension_n": f64::INFINITY}]});
        assert!(contains_null(&nested));
    }

    #[test]
    fn every_summary_starts_with_the_common_keys() {
        let case = parse(&TENSION.replace("steps = 10", "steps = 2")).unwrap();
        let out = run_case(&case, &mut Recorder::silent()).unwrap();
        let keys: Vec<&str> = out.summary.keys().map(String::as_str).collect();
        assert_eq!(keys[..3], ["case", "representation", "test"]);
        assert!(out.summary["segments"].is_u64(), "counts are integers");
    }
}
