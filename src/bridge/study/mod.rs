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

pub mod line_steps;
pub mod particle_steps;
pub mod record;

use super::case::{Case, CaseError};
use super::convert::export_lammps::{export_lammps, LammpsModel, LammpsRun};
use super::geometry::FiberSet;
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
    /// What `export-lammps` scripts for this test; `None`: the model alone.
    fn lammps_run(&self) -> Option<LammpsRun> {
        None
    }
}

/// The `[test]` keys of a study, read by serde; `KIND` is its `[test] kind`.
pub trait TestKeys: Study + DeserializeOwned + 'static {
    const KIND: &'static str;
}

/// A registry entry: a kind and the parser of its keys.
pub struct StudyKind {
    pub kind: &'static str,
    parse: fn(&toml::Table) -> Result<Arc<dyn Study>, (String, String)>,
}

/// The registry entry of the study with keys `T`.
pub const fn study<T: TestKeys>() -> StudyKind {
    StudyKind {
        kind: T::KIND,
        parse: parse_keys::<T>,
    }
}

/// Reads the keys of `T` from the `[test]` table (without `kind`); an error is (field, message)
/// with the field the offending key when the reader names one.
fn parse_keys<T: TestKeys>(table: &toml::Table) -> Result<Arc<dyn Study>, (String, String)> {
    let text = toml::to_string(table).map_err(|e| ("test".to_string(), e.to_string()))?;
    match toml::from_str::<T>(&text) {
        Ok(keys) => Ok(Arc::new(keys)),
        Err(e) => {
            // The reader's span points into the table's text: its line names the key.
            let key = e.span().and_then(|span| {
                let start = text[..span.start].rfind('\n').map_or(0, |i| i + 1);
                let end = text[span.start..]
                    .find('\n')
                    .map_or(text.len(), |i| span.start + i);
                let key = text[start..end].split('=').next()?.trim();
                (!key.is_empty() && !key.starts_with('[')).then(|| key.to_string())
            });
            let field = key.map_or("test".to_string(), |k| format!("test.{k}"));
            Err((field, e.message().to_string()))
        }
    }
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
    let entry = REGISTRY
        .iter()
        .find(|s| s.kind == case.test.kind)
        .ok_or_else(|| {
            CaseError::new(
                path,
                "test.kind",
                format!("unknown test kind `{}`: one of {}", case.test.kind, known()),
            )
        })?;
    let study = (entry.parse)(&case.test.keys)
        .map_err(|(field, message)| CaseError::new(path, &field, message))?;
    study.check(&case, path)?;
    Ok(LoadedCase {
        case,
        kind: entry.kind,
        study,
    })
}

/// Runs a case end to end, with progress and frames through `recorder`. The summary starts
/// with the common keys `case`, `representation` and `test`, then the study's own.
pub fn run_case(case: &LoadedCase, recorder: &mut Recorder) -> Result<StudyOutput, StudyError> {
    let mut out = case.study.run(case, case.fibers(), recorder)?;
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
    let model = LammpsModel {
        name: &case.name,
        materials: &case.material,
        settings: &case.particle,
        fibers: case.fibers(),
    };
    let run = case
        .study
        .lammps_run()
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

/// `value` finite, else an error naming `field`.
pub fn check_finite(path: &Path, field: &str, value: f64) -> Result<(), CaseError> {
    if !value.is_finite() {
        return Err(CaseError::new(
            path,
            field,
            format!("must be a finite number, got {value}"),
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
