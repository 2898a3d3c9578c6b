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

use super::case::{Case, CaseError};
use super::convert::export_lammps::{export_lammps, LammpsModel, LammpsRun};
use super::geometry::FiberSet;
use super::output::report::{StudyError, StudyOutput};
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
    /// Runs the study on the case's fibers; `progress(step, steps)` after each load step.
    /// The summary's common keys (`case`, `representation`, `test`) are added by [`run_case`].
    fn run(
        &self,
        case: &Case,
        fibers: &FiberSet,
        progress: &dyn Fn(usize, usize),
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
            let key = e
                .span()
                .and_then(|span| text[..span.start].lines().last().map(|l| l.to_string()))
                .and_then(|line| line.split('=').next().map(|k| k.trim().to_string()))
                .filter(|k| !k.is_empty() && !k.starts_with('['));
            let field = key.map_or("test".to_string(), |k| format!("test.{k}"));
            Err((field, e.message().to_string()))
        }
    }
}

/// Parses a `[test]` table: its `kind` chooses the registry entry, which reads the other keys.
pub fn parse_test(table: &toml::Table) -> Result<(&'static str, Arc<dyn Study>), (String, String)> {
    let known = || {
        REGISTRY
            .iter()
            .map(|s| s.kind)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let kind = match table.get("kind") {
        Some(toml::Value::String(k)) => k.as_str(),
        Some(other) => {
            return Err((
                "test.kind".into(),
                format!("must be a string, one of {}; got {other}", known()),
            ))
        }
        None => {
            return Err((
                "test.kind".into(),
                format!("missing: set kind to one of {}", known()),
            ))
        }
    };
    let entry = REGISTRY.iter().find(|s| s.kind == kind).ok_or_else(|| {
        (
            "test.kind".to_string(),
            format!("unknown test kind `{kind}`: one of {}", known()),
        )
    })?;
    let mut keys = table.clone();
    keys.remove("kind");
    let study = (entry.parse)(&keys)?;
    Ok((entry.kind, study))
}

/// Runs a case end to end; `progress(step, steps)` is called after each load step. The summary
/// starts with the common keys `case`, `representation` and `test`, then the study's own.
pub fn run_case(case: &Case, progress: &dyn Fn(usize, usize)) -> Result<StudyOutput, StudyError> {
    let mut out = case.test.study.run(case, case.fibers(), progress)?;
    let mut summary = serde_json::Map::new();
    summary.insert("case".into(), case.name.clone().into());
    summary.insert("representation".into(), case.representation.name().into());
    summary.insert("test".into(), case.test.kind.into());
    for (key, value) in std::mem::take(&mut out.summary) {
        if !summary.contains_key(&key) {
            summary.insert(key, value);
        }
    }
    out.summary = summary;
    Ok(out)
}

/// Writes the case's bonded particle model as a LAMMPS data file and input script in `dir`,
/// scripted for its test where the study says how ([`Study::lammps_run`]).
pub fn export_lammps_deck(case: &Case, dir: &Path) -> Result<(), StudyError> {
    let model = LammpsModel {
        name: &case.name,
        materials: &case.material,
        settings: &case.particle,
        fibers: case.fibers(),
    };
    let run = case.test.study.lammps_run().unwrap_or(LammpsRun::ModelOnly {
        test: case.test.kind,
    });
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
