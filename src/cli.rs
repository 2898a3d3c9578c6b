//! The command line: parse, run, report. Studies live in `bridge`; this module only dispatches
//! and writes files.

use crate::bridge::case::{Case, CaseError};
use crate::bridge::geometry::ParticleSet;
use crate::bridge::memory::{check_fits, geometry_bytes, line_bytes, particle_bytes};
use crate::bridge::output::files::ResultFolder;
use crate::bridge::output::report::{History, StudyError, StudyOutput};
use crate::bridge::output::OutputError;
use crate::bridge::study::record::{frame_settings, FrameSettings, Phase, Recorder};
use crate::bridge::study::{load_case, parse_case, run_case, LoadedCase};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use std::cell::Cell;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "fibermech",
    version,
    about = "Thermomechanics of fibers, yarns and woven materials"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one case file; writes DIR/summary.json and DIR/history.csv.
    Run {
        case: PathBuf,
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Also plot the run's curves into OUT (as `fibermech plot OUT`).
        #[arg(long)]
        plot: bool,
        /// Also write frames for ParaView (OUT/vtk/*.pvd, binary unless `--vtk ascii`) and, for
        /// particle runs, LAMMPS dumps for OVITO (OUT/atoms.dump, OUT/bonds.dump).
        #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "binary")]
        vtk: Option<VtkEncoding>,
    },
    /// Run every case under validation/ (or the given case files) and print simulated vs
    /// expected values.
    Validate {
        /// Case files to run instead of every case in --dir.
        cases: Vec<PathBuf>,
        /// Folder of validation case files.
        #[arg(long, default_value = "validation")]
        dir: PathBuf,
        /// Also write each case's outputs to OUT/<case file name>/, with ParaView frames and
        /// LAMMPS dumps as `run --vtk` writes them.
        #[arg(long)]
        out: Option<PathBuf>,
        /// With --out: leave out the frames and dumps (summary and history only).
        #[arg(long, requires = "out")]
        no_vtk: bool,
        /// Print the table as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a case several times with one key changed, e.g. `--set geometry.segments=10,20,40`,
    /// and print the chosen summary quantities for each value.
    Sweep {
        case: PathBuf,
        /// KEY=V1,V2,... (a dotted case-file key and the values to try).
        #[arg(long)]
        set: String,
        /// Summary keys to print (comma separated).
        #[arg(long)]
        quantity: String,
        #[arg(long)]
        json: bool,
    },
    /// Run a case as lines and as particles and print every shared summary quantity side by
    /// side with the relative difference, the run time, unknowns and memory of each; writes
    /// OUT/compare.json and each run's summary and history (OUT/line/, OUT/particle/).
    Compare {
        case: PathBuf,
        #[arg(long, default_value = "compare")]
        out: PathBuf,
        /// Print the comparison as JSON (the content of compare.json).
        #[arg(long)]
        json: bool,
    },
    /// Plot a run's curves: PNG and SVG of history.csv in DIR (and the per-fiber tension of a
    /// yarn run), written into DIR.
    Plot { dir: PathBuf },
    /// Write the fiber geometry of a case (generated or read) as a JSON fiber file; a weave also
    /// prints its summary (JSON) on stdout. A resin network is written as its particles, box
    /// and bonds (JSON), its summary (packing fraction, contacts and bonds per particle,
    /// porosity) on stdout.
    Generate {
        case: PathBuf,
        #[arg(long, default_value = "fibers.json")]
        out: PathBuf,
        /// Also write the fibers as a VTK PolyData file (one polyline per fiber; cell data
        /// fiber_id, radius_m and, for a weave, yarn_id); a resin network as its spheres
        /// (point data radius, bond_count) and `<stem>_bonds.vtp` (one line per bond).
        #[arg(long)]
        vtk: Option<PathBuf>,
    },
    /// Write a LAMMPS data file and input script that run the case's bonded particle model.
    ExportLammps { case: PathBuf, dir: PathBuf },
    /// Performance benchmarks.
    Bench {
        #[command(subcommand)]
        which: Bench,
    },
}

/// How VTK frames encode their arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum VtkEncoding {
    /// Base64 inline binary (smaller, exact).
    Binary,
    /// Numbers as text (exact: shortest round-trip form).
    Ascii,
}

#[derive(Subcommand)]
enum Bench {
    /// Parallel fibers in one system, one tension step: time per Newton iteration.
    Line {
        #[arg(long, default_value_t = 100)]
        fibers: usize,
        #[arg(long, default_value_t = 1000)]
        segments: usize,
        #[arg(long)]
        json: bool,
    },
    /// Twisted frictional yarn, one load step: time per step and per Newton iteration by phase.
    Yarn {
        #[arg(long, default_value_t = 37)]
        fibers: usize,
        #[arg(long, default_value_t = 500)]
        segments: usize,
        /// Fiber area fraction of the hexagonal packing; 0.75 (the default) puts neighbouring
        /// fibers in contact for 7, 37 and 127 fibers (hexagonal limits 0.778, 0.755, 0.751).
        #[arg(long, default_value_t = 0.75)]
        packing: f64,
        /// Yarn strain of the load step (one step; stick/slip switching grows with it).
        #[arg(long, default_value_t = 0.005)]
        strain: f64,
        #[arg(long)]
        json: bool,
    },
    /// Bonded-particle fiber bundle (bpm/rotational bonds, Hertz + Mindlin contacts): particle-steps/s.
    Particle {
        #[arg(long, default_value_t = 20_000)]
        particles: usize,
        #[arg(long, default_value_t = 1000)]
        steps: usize,
        /// Worker threads (0 = all cores).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long)]
        json: bool,
    },
    /// Steady-state heat: direct sparse solve vs explicit stepping for chains of N spheres.
    Heat {
        /// Chain sizes (comma separated).
        #[arg(long, default_value = "21,1000,100000", value_delimiter = ',')]
        spheres: Vec<usize>,
        /// Explicit runs longer than this are extrapolated from the measured time per step.
        #[arg(long, default_value_t = 20_000_000)]
        max_explicit_steps: usize,
        #[arg(long)]
        json: bool,
    },
}

/// Why a command failed; printed as `error: …` with a non-zero exit.
#[derive(Debug, thiserror::Error)]
enum CliError {
    /// The case file: its path, the key and the fix.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A study stopped (bad input or a solver failure), for the case file (or benchmark) `path`.
    #[error("{}: {source}", path.display())]
    Study { path: PathBuf, source: StudyError },
    /// The result files could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A command-line value or a file named on the command line: what is wrong and the fix.
    #[error("{0}")]
    Command(String),
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    cap_global_threads();
    let result = match cli.command {
        Command::Run {
            case,
            out,
            plot,
            vtk,
        } => run(&case, &out, plot, vtk),
        Command::Validate {
            cases,
            dir,
            out,
            no_vtk,
            json,
        } => validate(&cases, &dir, out.as_deref(), !no_vtk, json),
        Command::Sweep {
            case,
            set,
            quantity,
            json,
        } => sweep(&case, &set, &quantity, json),
        Command::Bench {
            which:
                Bench::Line {
                    fibers,
                    segments,
                    json,
                },
        } => bench_line(fibers, segments, json),
        Command::Bench {
            which:
                Bench::Heat {
                    spheres,
                    max_explicit_steps,
                    json,
                },
        } => bench_heat(&spheres, max_explicit_steps, json),
        Command::Bench {
            which:
                Bench::Particle {
                    particles,
                    steps,
                    threads,
                    json,
                },
        } => bench_particle(particles, steps, threads, json),
        Command::Bench {
            which:
                Bench::Yarn {
                    fibers,
                    segments,
                    packing,
                    strain,
                    json,
                },
        } => bench_yarn(fibers, segments, packing, strain, json),
        Command::Compare { case, out, json } => compare(&case, &out, json),
        Command::Generate { case, out, vtk } => generate(&case, &out, vtk.as_deref()),
        Command::Plot { dir } => plot(&dir),
        Command::ExportLammps { case, dir } => export_lammps(&case, &dir),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Cores this machine offers (`std::thread::available_parallelism`, 1 when unknown).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A thread count asked for by `source` (0 = all cores), capped at the available cores with a
/// warning on stderr: more threads than cores only slow the run down (and 100 000 of them hang it).
fn capped_threads(requested: usize, source: &str) -> usize {
    let cores = cores();
    if requested == 0 {
        cores
    } else if requested > cores {
        eprintln!(
            "warning: {source} = {requested} exceeds the {cores} cores available \
             (std::thread::available_parallelism); using {cores} threads"
        );
        cores
    } else {
        requested
    }
}

/// `RAYON_NUM_THREADS` above the available cores: the global pool gets the cores instead.
fn cap_global_threads() {
    let requested = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok());
    if let Some(requested) = requested.filter(|&n| n > cores()) {
        let threads = capped_threads(requested, "RAYON_NUM_THREADS");
        // Fails only when the pool was built already, which main has not done.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global();
    }
}

/// An argument error when a benchmark of `bytes` (`what`) does not fit in memory.
fn bench_fits(bytes: f64, what: &str, arguments: &str) -> Result<(), CliError> {
    check_fits(bytes, what)
        .map_err(|m| CliError::Command(format!("{arguments}: the benchmark {m}")))
}

/// Runs a case with a progress bar on stderr (shown once a run has taken a second, and only on
/// a terminal): the case, its phase (load step k of n, compaction, dynamic release, explicit
/// heat step), and the ETA of the phase. Frames go where `frames` says.
fn run_with_progress(
    case: &LoadedCase,
    path: &Path,
    frames: Option<FrameSettings>,
) -> Result<StudyOutput, CliError> {
    let bar = ProgressBar::hidden();
    let terminal = std::io::stderr().is_terminal();
    let start = Instant::now();
    // The phase shown, and when it started with how many steps done (for the ETA).
    let shown = Cell::new(None::<(Phase, Instant, usize)>);
    let tick = |phase: Phase, done: usize, total: usize| {
        if !terminal || start.elapsed().as_secs_f64() < 1.0 {
            return;
        }
        let (since, done_before) = match shown.get() {
            Some((p, since, before)) if p == phase => (since, before),
            _ => {
                let template = if total > 0 {
                    "{msg} {pos}/{len} [{bar:30}] {elapsed} elapsed{prefix}"
                } else {
                    "{msg} {pos} {spinner} {elapsed} elapsed"
                };
                bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
                (Instant::now(), done.saturating_sub(1))
            }
        };
        // ETA from the pace of this phase so far (the first step of a shown phase counts).
        let pace = since.elapsed().as_secs_f64() / (done - done_before.min(done)).max(1) as f64;
        let eta = if total > done && done > done_before {
            format!(", ETA {:.0} s", pace * (total - done) as f64)
        } else {
            String::new()
        };
        bar.set_message(format!("{}: {}", case.name, phase.label()));
        bar.set_prefix(eta);
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if shown.get().is_none() {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        shown.set(Some((phase, since, done_before)));
    };
    let mut recorder = Recorder::new(&tick, frames);
    let out = run_case(case, &mut recorder).map_err(|source| CliError::Study {
        path: path.to_path_buf(),
        source,
    });
    bar.finish_and_clear();
    out
}

/// Runs `case` into the result folder `out_dir` (replaced only when the run succeeds), with
/// frames when `vtk` is given.
fn run_into(
    case: &LoadedCase,
    path: &Path,
    out_dir: &Path,
    vtk: Option<VtkEncoding>,
) -> Result<StudyOutput, CliError> {
    let folder = ResultFolder::create(out_dir)?;
    let yarns = case.weave().map(|w| w.yarn_of_fiber.as_slice());
    let frames = vtk.map(|e| frame_settings(folder.path(), e == VtkEncoding::Ascii, yarns));
    let out = run_with_progress(case, path, frames)?;
    folder.commit(&out)?;
    Ok(out)
}

fn run(
    case_path: &Path,
    out_dir: &Path,
    plot: bool,
    vtk: Option<VtkEncoding>,
) -> Result<ExitCode, CliError> {
    let case = load_case(case_path)?;
    let start = Instant::now();
    run_into(&case, case_path, out_dir, vtk)?;
    if plot {
        let written = write_plots(out_dir)?;
        if written.is_empty() {
            eprintln!("{}: no history column changes, no plot", case.name);
        }
    }
    eprintln!(
        "{}: done in {:.2} s, results in {}",
        case.name,
        start.elapsed().as_secs_f64(),
        out_dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// One row of the validation table.
struct Row {
    case: String,
    quantity: String,
    simulated: f64,
    expected: f64,
    tolerance: f64,
    error: String,
}

impl Row {
    fn relative_error(&self) -> f64 {
        (self.simulated - self.expected).abs() / self.expected.abs()
    }
    fn pass(&self) -> bool {
        self.error.is_empty() && self.relative_error() <= self.tolerance
    }
}

fn validate(
    cases: &[PathBuf],
    dir: &Path,
    out: Option<&Path>,
    vtk: bool,
    json: bool,
) -> Result<ExitCode, CliError> {
    let files: Vec<PathBuf> = if cases.is_empty() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| {
                CliError::Command(format!(
                    "cannot read validation folder {}: {e}",
                    dir.display()
                ))
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        files
    } else {
        cases.to_vec()
    };
    if files.is_empty() {
        return Err(CliError::Command(format!(
            "no case files (*.toml) in {}",
            dir.display()
        )));
    }
    let mut rows = Vec::new();
    for path in &files {
        let start = Instant::now();
        let result = load_case(path)
            .map_err(CliError::from)
            .and_then(|case| {
                if case.expected.is_empty() {
                    return Err(CliError::Command(format!(
                        "{}: a validation case needs at least one [[expected]] table",
                        path.display()
                    )));
                }
                let output = match out {
                    Some(base) => {
                        let folder = base.join(path.file_stem().unwrap_or_default());
                        run_into(&case, path, &folder, vtk.then_some(VtkEncoding::Binary))?
                    }
                    None => run_with_progress(&case, path, None)?,
                };
                Ok((case, output))
            })
            .map_err(|e| e.to_string());
        match result {
            Ok((case, output)) => {
                for e in &case.expected {
                    let (simulated, error) = match output.get(&e.quantity) {
                        Some(v) => (v, String::new()),
                        None => (f64::NAN, format!("summary has no `{}`", e.quantity)),
                    };
                    rows.push(Row {
                        case: case.name.clone(),
                        quantity: e.quantity.clone(),
                        simulated,
                        expected: e.value,
                        tolerance: e.tolerance,
                        error,
                    });
                }
            }
            Err(message) => {
                eprintln!("error: {message}");
                rows.push(Row {
                    case: path
                        .file_stem()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into(),
                    quantity: "-".into(),
                    simulated: f64::NAN,
                    expected: f64::NAN,
                    tolerance: 0.0,
                    error: message,
                })
            }
        }
        eprintln!(
            "  {} ({:.2} s)",
            path.display(),
            start.elapsed().as_secs_f64()
        );
    }
    let failed = rows.iter().filter(|r| !r.pass()).count();
    if json {
        let table: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({"case": r.case, "quantity": r.quantity, "simulated": r.simulated, "expected": r.expected,
                       "relative_error": r.relative_error(), "tolerance": r.tolerance, "pass": r.pass(), "error": r.error})
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&table).unwrap());
    } else {
        println!(
            "{:<34} {:<34} {:>14} {:>14} {:>10} {:>9}  pass",
            "case", "quantity", "simulated", "expected", "rel.error", "tol"
        );
        // A case that failed has no numbers: "-" (never a NaN in the table).
        let number = |x: f64, width: usize, digits: usize| {
            if x.is_finite() {
                format!("{x:>width$.digits$e}")
            } else {
                format!("{:>width$}", "-")
            }
        };
        for r in &rows {
            println!(
                "{:<34} {:<34} {} {} {} {:>9.1e}  {}{}",
                r.case,
                r.quantity,
                number(r.simulated, 14, 6),
                number(r.expected, 14, 6),
                number(r.relative_error(), 10, 2),
                r.tolerance,
                if r.pass() { "yes" } else { "NO" },
                if r.error.is_empty() {
                    String::new()
                } else {
                    format!("  ({})", r.error)
                }
            );
        }
        println!("{} of {} checks passed", rows.len() - failed, rows.len());
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn sweep(case_path: &Path, set: &str, quantity: &str, json: bool) -> Result<ExitCode, CliError> {
    let command = CliError::Command;
    let (key, values) = set
        .split_once('=')
        .ok_or_else(|| command("--set takes KEY=V1,V2,...".into()))?;
    let text = std::fs::read_to_string(case_path)
        .map_err(|e| command(format!("cannot read {}: {e}", case_path.display())))?;
    let base: toml::Table = text
        .parse()
        .map_err(|e| command(format!("{}: malformed case file: {e}", case_path.display())))?;
    let quantities: Vec<&str> = quantity.split(',').collect();
    let mut results = Vec::new();
    for value in values.split(',') {
        let mut table = base.clone();
        let parsed: toml::Value = format!("v = {value}")
            .parse::<toml::Table>()
            .map(|t| t["v"].clone())
            .unwrap_or_else(|_| toml::Value::String(value.into()));
        set_key(&mut table, key, parsed).map_err(|e| command(format!("--set {key}: {e}")))?;
        let case = parse_case(&toml::to_string(&table).unwrap(), case_path)?;
        let out = run_with_progress(&case, case_path, None)?;
        if let Some(missing) = quantities.iter().find(|q| out.get(q).is_none()) {
            let known: Vec<&str> = out
                .summary
                .iter()
                .filter(|(_, v)| v.is_number())
                .map(|(k, _)| k.as_str())
                .collect();
            return Err(command(format!(
                "--quantity {missing}: not a summary value of {}; one of {}",
                case_path.display(),
                known.join(", ")
            )));
        }
        let row: Vec<f64> = quantities
            .iter()
            .map(|q| out.get(q).unwrap_or(f64::NAN))
            .collect();
        results.push((value.to_string(), row));
    }
    if json {
        let table: Vec<_> = results
            .iter()
            .map(|(v, row)| {
                let mut m = serde_json::Map::new();
                m.insert(key.into(), v.clone().into());
                for (q, x) in quantities.iter().zip(row) {
                    m.insert(q.to_string(), json!(x));
                }
                m
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&table).unwrap());
    } else {
        println!(
            "{key:>20} {}",
            quantities
                .iter()
                .map(|q| format!("{q:>32}"))
                .collect::<String>()
        );
        for (v, row) in &results {
            println!(
                "{v:>20} {}",
                row.iter()
                    .map(|x| format!("{x:>32.9e}"))
                    .collect::<String>()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Sets the dotted `key` in `table`; the error says which table is missing.
fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), CliError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts
        .pop()
        .ok_or_else(|| CliError::Command("empty key".into()))?;
    let mut t = table;
    for p in parts {
        t = t
            .get_mut(p)
            .and_then(|v| v.as_table_mut())
            .ok_or_else(|| CliError::Command(format!("no table `{p}` in the case file")))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

fn bench_line(fibers: usize, segments: usize, json: bool) -> Result<ExitCode, CliError> {
    let total = fibers as f64 * segments as f64;
    bench_fits(
        geometry_bytes(total + fibers as f64) + line_bytes(total),
        &format!("{total:.2e} segments as beams"),
        &format!("--fibers {fibers} × --segments {segments}"),
    )?;
    let report = crate::bridge::bench::line::tension_bench(fibers, segments)
        .map_err(|e| CliError::Command(e.to_string()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report).unwrap());
    } else {
        println!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_heat(
    spheres: &[usize],
    max_explicit_steps: usize,
    json: bool,
) -> Result<ExitCode, CliError> {
    use crate::bridge::bench::heat::{bench_heat, heat_bench_markdown};
    for &n in spheres {
        bench_fits(
            particle_bytes(n as f64),
            &format!("{n} spheres"),
            &format!("--spheres {n}"),
        )?;
    }
    let rows = bench_heat(spheres, max_explicit_steps).map_err(|source| CliError::Study {
        path: "bench heat".into(),
        source,
    })?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).expect("plain numbers encode")
        );
    } else {
        println!("{}", heat_bench_markdown(&rows));
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_particle(
    particles: usize,
    steps: usize,
    threads: usize,
    json: bool,
) -> Result<ExitCode, CliError> {
    if particles == 0 || steps == 0 {
        return Err(CliError::Command(
            "--particles and --steps must be at least 1".into(),
        ));
    }
    bench_fits(
        particle_bytes(particles as f64),
        &format!("{particles} particles"),
        &format!("--particles {particles}"),
    )?;
    let threads = capped_threads(threads, "--threads");
    let report = crate::bridge::bench::particle::bench_bundle(particles, steps, threads);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("plain numbers encode")
        );
    } else {
        println!(
            "particle bench: {} particles, {} bonds, {} steps, {} threads: {:.3} s, {:.3e} particle-steps/s, {:.0} B/particle, {} broken bonds",
            report.particles, report.bonds, report.steps, report.threads, report.seconds,
            report.particle_steps_per_second, report.bytes_per_particle, report.broken_bonds
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `fibermech plot DIR`: the default curves of DIR/history.csv, and the per-fiber tension of a
/// yarn summary, as PNG + SVG beside them.
fn plot(dir: &Path) -> Result<ExitCode, CliError> {
    let written = write_plots(dir)?;
    if written.is_empty() {
        return Err(CliError::Command(format!(
            "{}: no column of history.csv changes, nothing to plot",
            dir.join("history.csv").display()
        )));
    }
    for file in &written {
        println!("{}", file.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The plots of the run folder `dir`; the files written.
fn write_plots(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    use crate::bridge::output::plot::{plot_per_fiber, write_default_plots};
    let path = dir.join("history.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::Command(format!(
            "cannot read {}: {e} (give the output folder of a run)",
            path.display()
        ))
    })?;
    let history = History::from_csv(&text, &path.display().to_string())?;
    let mut written = write_default_plots(dir, &history.columns, &history.rows)?;
    let summary: Option<serde_json::Value> = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let tensions: Option<Vec<f64>> =
        summary
            .as_ref()
            .and_then(|s| s["fibers"].as_array())
            .map(|fibers| {
                fibers
                    .iter()
                    .filter_map(|f| f["tension_n"].as_f64())
                    .collect()
            });
    if let Some(t) = tensions.filter(|t| !t.is_empty()) {
        written.extend(plot_per_fiber(
            &t,
            "fiber tension (N)",
            &dir.join("fiber_tension"),
        )?);
    }
    Ok(written)
}

/// `fibermech compare CASE`: both representations, the table (or JSON) on stdout, the folder
/// `out` (compare.json, line/, particle/) replaced only when both runs succeed.
fn compare(case_path: &Path, out: &Path, json: bool) -> Result<ExitCode, CliError> {
    use crate::bridge::compare::{compare, load_both};
    use crate::bridge::output::files::write_result_folder;
    let cases = load_both(case_path).map_err(CliError::Command)?;
    let folder = ResultFolder::create(out)?;
    let mut run = |case: &LoadedCase| {
        run_with_progress(case, case_path, None).map_err(|e| match e {
            CliError::Study { source, .. } => source.to_string(),
            e => e.to_string(),
        })
    };
    let comparison = compare(&cases, &mut run)
        .map_err(|e| CliError::Command(format!("{}: {e}", case_path.display())))?;
    let table = comparison.to_json();
    let text = serde_json::to_string_pretty(&table).expect("plain numbers encode");
    folder.commit_with(|dir| {
        for r in &comparison.runs {
            write_result_folder(&r.output, &dir.join(r.representation.name()))?;
        }
        let path = dir.join("compare.json");
        std::fs::write(&path, &text).map_err(|e| OutputError::io(&path, e))
    })?;
    if json {
        println!("{text}");
    } else {
        print!("{}", comparison.table());
    }
    Ok(ExitCode::SUCCESS)
}

/// A resin network for ParaView: the spheres at `path` (vertex cells, point data `radius`,
/// `fiber_id` = 0, `bond_count`) and the bonds beside it as `<stem>_bonds.vtp` (line cells; a
/// bond across a periodic face is drawn between the two unwrapped centres).
fn write_network_vtk(set: &ParticleSet, path: &Path) -> Result<(), CliError> {
    use crate::bridge::output::frames::{particle_frame, ParticleFrame};
    use crate::bridge::output::vtk::{write_vtp, Encoding};
    let zeros = vec![0.0; set.bonds.len()];
    let intact = vec![false; set.bonds.len()];
    let frame = particle_frame(&ParticleFrame {
        positions: &set.positions,
        radius: &set.radii,
        fiber_id: &vec![0; set.positions.len()],
        yarn_id: None,
        velocity: None,
        angular_velocity: None,
        temperature: None,
        bonds: &set.bonds,
        bond_force_n: &zeros,
        bond_broken: &intact,
    })
    .map_err(|e| CliError::Command(e.to_string()))?;
    let stem = path
        .file_stem()
        .map_or("network".into(), |s| s.to_string_lossy());
    let bonds_path = path.with_file_name(format!("{stem}_bonds.vtp"));
    write_vtp(path, &frame.spheres, Encoding::Binary)
        .and_then(|_| write_vtp(&bonds_path, &frame.bonds, Encoding::Binary))
        .map_err(|e| CliError::Command(e.to_string()))
}

fn generate(case_path: &Path, out: &Path, vtk: Option<&Path>) -> Result<ExitCode, CliError> {
    let case = Case::load(case_path)?;
    if let Some((set, summary)) = case.particle_set() {
        if let Some(path) = vtk {
            write_network_vtk(set, path)?;
        }
        let text = serde_json::to_string(set).expect("plain numbers encode");
        std::fs::write(out, text)
            .map_err(|e| CliError::Command(format!("cannot write {}: {e}", out.display())))?;
        println!(
            "{}",
            serde_json::to_string_pretty(summary).expect("plain numbers encode")
        );
        eprintln!(
            "{} particles, {} bonds written to {}",
            set.positions.len(),
            set.bonds.len(),
            out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let fibers = case.fibers();
    crate::bridge::geometry::write_fibers_json(fibers, out)
        .map_err(|e| CliError::Command(e.to_string()))?;
    if let Some(path) = vtk {
        let yarns = case.weave().map(|w| w.yarn_of_fiber.as_slice());
        crate::bridge::output::frames::geometry_frame(fibers, yarns)
            .and_then(|data| {
                crate::bridge::output::vtk::write_vtp(
                    path,
                    &data,
                    crate::bridge::output::vtk::Encoding::Binary,
                )
            })
            .map_err(|e| CliError::Command(e.to_string()))?;
    }
    if let Some(summary) = case.weave_summary() {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).expect("plain numbers encode")
        );
    }
    if let Some((resin, summary)) = case.infusion() {
        let stem = out
            .file_stem()
            .map_or("fibers".into(), |s| s.to_string_lossy());
        let resin_path = out.with_file_name(format!("{stem}_resin.json"));
        let text = serde_json::to_string(resin).expect("plain numbers encode");
        std::fs::write(&resin_path, text).map_err(|e| {
            CliError::Command(format!("cannot write {}: {e}", resin_path.display()))
        })?;
        if let Some(path) = vtk {
            let stem = path
                .file_stem()
                .map_or("fibers".into(), |s| s.to_string_lossy());
            let network = ParticleSet {
                positions: resin.positions.clone(),
                radii: vec![resin.radius; resin.positions.len()],
                material: resin.material.clone(),
                periodic_box: resin.periodic_box,
                bonds: resin.bonds.clone(),
            };
            write_network_vtk(&network, &path.with_file_name(format!("{stem}_resin.vtp")))?;
        }
        println!(
            "{}",
            serde_json::to_string_pretty(summary).expect("plain numbers encode")
        );
        eprintln!(
            "{} resin particles, {} resin bonds, {} fiber-resin bonds written to {}",
            resin.positions.len(),
            resin.bonds.len(),
            resin.fiber_bonds.len(),
            resin_path.display()
        );
    }
    eprintln!(
        "{} fibers, {} points written to {}",
        fibers.fibers.len(),
        fibers.point_count(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn export_lammps(case_path: &Path, dir: &Path) -> Result<ExitCode, CliError> {
    let case = load_case(case_path)?;
    crate::bridge::study::export_lammps_deck(&case, dir).map_err(|source| CliError::Study {
        path: case_path.to_path_buf(),
        source,
    })?;
    eprintln!(
        "LAMMPS data file and input script written to {}",
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn bench_yarn(
    fibers: usize,
    segments: usize,
    packing: f64,
    strain: f64,
    json: bool,
) -> Result<ExitCode, CliError> {
    let r = crate::bridge::bench::yarn::bench_yarn(fibers, segments, packing, strain).map_err(
        |source| CliError::Study {
            path: "bench yarn".into(),
            source,
        },
    )?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&r).expect("plain numbers encode")
        );
    } else {
        println!(
            "yarn bench: {} fibers x {} segments, {} contact pairs ({} touching), {} Newton iterations, step {:.3} s\n  broad phase {:.4} s; per iteration: contact {:.4} s, beam {:.4} s, factorization {:.4} s, solve {:.4} s\n  linear solves: {} BiCGSTAB ({:.1} iterations on average; {} preconditioned per fiber), {} LU",
            r.fibers, r.segments_per_fiber, r.contact_pairs, r.active_contacts, r.newton_iterations, r.step_s, r.broad_phase_s,
            r.contact_assembly_s_per_iteration, r.beam_assembly_s_per_iteration, r.factorization_s_per_iteration, r.solve_s_per_iteration,
            r.bicgstab_solves, r.bicgstab_mean_iterations, r.block_preconditioned_solves, r.lu_solves
        );
    }
    Ok(ExitCode::SUCCESS)
}
