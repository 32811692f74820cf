//! `ctbt simulate`: flags → runs → JSON/text, optional trajectory CSV.

use super::common::{emit, load};
use super::output::{AtomicFile, Stdout};
use super::{CliError, Common, Format};
use ctbt::report::{
    trajectories_csv_header, trajectory_rows, JsonStream, RunReport, SummaryReport, TextReport,
};
use ctbt::sim::{
    for_each_run, simulate, Run, RunsEnded, Settings, Summariser, Summary, System, Tolerances,
    MAX_SAMPLES,
};
use ctbt::Design;
use ctbt::{Abstraction, Prepares, SolverSettings};
use std::collections::HashSet;
use std::io::{IsTerminal, Write};
use std::ops::ControlFlow;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("start").required(true).args(["from", "samples"])))]
#[command(
    after_help = "Examples:\n  ctbt simulate specs/thermostat.json --from x=10\n  ctbt simulate specs/pendulum-published.json --samples 1000 --seed 7 --format json\n\nSimulation is evidence, never proof. Exit codes: 0 ran, 1 a transition the derived prepares graph excludes (with --check-transitions; a soundness bug), 2 bad input or usage."
)]
pub struct SimulateArgs {
    /// The spec file (docs/spec-format.md); `-` reads it from standard input.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// One run from this state: `name=value,...` naming every state variable.
    #[arg(long, value_name = "STATE", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Monte Carlo: N runs from uniform samples of the domain box ∩ constraint.
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// Seed of the sampler (the same seed gives the same runs at any --jobs).
    #[arg(long, value_name = "S", default_value_t = super::DEFAULT_SEED)]
    pub seed: u64,
    /// Simulated time per run.
    #[arg(
        long,
        value_name = "T",
        default_value_t = super::DEFAULT_HORIZON,
        allow_negative_numbers = true
    )]
    pub horizon: f64,
    /// Relative error tolerance of the integrator.
    #[arg(
        long,
        value_name = "TOL",
        default_value = "1e-8",
        allow_negative_numbers = true
    )]
    pub rtol: f64,
    /// Absolute error tolerance of the integrator.
    #[arg(
        long,
        value_name = "TOL",
        default_value = "1e-10",
        allow_negative_numbers = true
    )]
    pub atol: f64,
    /// End each run when the root first succeeds.
    #[arg(long)]
    pub stop_at_success: bool,
    /// Derive the prepares graph (SMT, `--timeout` per query) and list the
    /// observed transitions it rules out (a soundness bug if any).
    #[arg(long)]
    pub check_transitions: bool,
    /// Write the trajectories as CSV (run, t, state..., leaf) to FILE.
    #[arg(long, value_name = "FILE")]
    pub trajectories: Option<PathBuf>,
    /// Output format (json is streamed run by run).
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    #[command(flatten)]
    pub common: Common,
}

/// Most runs `--trajectories` records: runs are streamed to the CSV, so
/// memory stays bounded; this bounds the file (each run writes every
/// integration step; docs/limits.md).
const MAX_TRAJECTORY_RUNS: usize = 1_000_000;

pub fn run(args: &SimulateArgs) -> Result<i32, CliError> {
    // Every flag is checked before the spec is read; the outputs go to
    // temporary files as the runs are made and are renamed into place only
    // once every run is done.
    let solver = super::common::settings(&args.common)?;
    let jobs = solver.jobs;
    let settings = settings(args)?;
    if let Some(n) = args.samples {
        samples_in_range(n, args.trajectories.is_some())?;
    }
    if let (Some(t), Some(o)) = (&args.trajectories, &args.common.output) {
        if same_file(t, o) {
            return Err(CliError::Usage(format!(
                "error: --trajectories and -o both name {}\n   = help: give two different files",
                t.display()
            )));
        }
    }
    let design = load(&args.spec)?;
    let start = match (&args.from, args.samples) {
        (Some(from), _) => Start::From(parse_from(from, &design)?),
        (None, Some(n)) => Start::Samples(n),
        (None, None) => {
            return Err(CliError::Usage(
                "error: give --from STATE or --samples N".into(),
            ))
        }
    };
    // The graph is derived before the runs, so each run is checked as it
    // comes. Without --check-transitions (or when the abstraction is
    // incomplete) the summary says `unexpected_transitions_checked: false`.
    let allowed = if args.check_transitions {
        prepares_edges(
            &design,
            SolverSettings {
                timeout: solver.timeout,
                jobs,
            },
        )
    } else {
        None
    };
    let sys = System::new(&design);
    let mut outputs = Outputs::open(args, &sys)?;
    let mut summariser = Summariser::new(allowed.as_ref());
    let mut failed = None;
    let mut each = |i: usize, run: Run| {
        summariser.add(i, &run);
        match outputs.add(&sys, i, &run) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                failed = Some(e);
                ControlFlow::Break(())
            }
        }
    };
    match start {
        Start::From(x0) => {
            let _ = each(0, simulate(&sys, &x0, &settings));
        }
        Start::Samples(n) => many(&sys, &settings, n, args.seed, jobs, args.common.quiet, each)?,
    }
    if let Some(e) = failed {
        return Err(e);
    }
    let summary = summariser.finish();
    outputs.finish(&sys, &summary)?;
    // A simulated transition the derived graph rules out is a soundness
    // failure: it fails the command.
    if !summary.unexpected_transitions.is_empty() {
        say!("error: SOUNDNESS BUG: {} simulated transition(s) that the derived prepares graph excludes (see the output); please report it", summary.unexpected_transitions.len());
        return Ok(1);
    }
    Ok(0)
}

/// Where the runs start.
enum Start {
    From(Vec<f64>),
    Samples(usize),
}

/// Where the JSON report streams to.
enum Destination {
    File(AtomicFile),
    Stdout(std::io::BufWriter<Stdout>),
    /// `--quiet` without `-o`.
    Nowhere(std::io::Sink),
}

impl Destination {
    fn open(common: &Common) -> Result<Destination, CliError> {
        Ok(match &common.output {
            Some(path) => Destination::File(AtomicFile::create(path)?),
            None if common.quiet => Destination::Nowhere(std::io::sink()),
            None => Destination::Stdout(std::io::BufWriter::with_capacity(1 << 16, Stdout)),
        })
    }

    fn writer(&mut self) -> &mut dyn Write {
        match self {
            Destination::File(f) => f,
            Destination::Stdout(w) => w,
            Destination::Nowhere(sink) => sink,
        }
    }

    fn error(&self, e: std::io::Error) -> CliError {
        match self {
            Destination::File(f) => f.error(e),
            _ => CliError::Usage(format!("error: cannot write to standard output: {e}")),
        }
    }

    fn finish(self) -> Result<(), CliError> {
        match self {
            Destination::File(f) => f.commit(),
            Destination::Stdout(mut w) => w.flush().map_err(|e| {
                CliError::Usage(format!("error: cannot write to standard output: {e}"))
            }),
            Destination::Nowhere(_) => Ok(()),
        }
    }
}

/// The report (JSON streamed, or the bounded text) and the trajectory CSV,
/// fed one run at a time.
struct Outputs<'a> {
    common: &'a Common,
    csv: Option<AtomicFile>,
    report: Report,
}

enum Report {
    Json(JsonStream, Destination),
    /// The first [`TEXT_RUNS`] runs and the summary: small, written at the end.
    Text(TextReport),
}

/// Runs shown in full by the text report.
const TEXT_RUNS: usize = 20;

impl<'a> Outputs<'a> {
    fn open(args: &'a SimulateArgs, sys: &System) -> Result<Outputs<'a>, CliError> {
        let csv = match &args.trajectories {
            Some(path) => {
                let mut f = AtomicFile::create(path)?;
                f.write_all(trajectories_csv_header(sys).as_bytes())
                    .map_err(|e| f.error(e))?;
                Some(f)
            }
            None => None,
        };
        let report = match args.format {
            Format::Json => {
                let mut to = Destination::open(&args.common)?;
                let stream = JsonStream::begin(to.writer()).map_err(|e| to.error(e))?;
                Report::Json(stream, to)
            }
            Format::Text => Report::Text(TextReport::new(TEXT_RUNS)),
        };
        Ok(Outputs {
            common: &args.common,
            csv,
            report,
        })
    }

    fn add(&mut self, sys: &System, i: usize, run: &Run) -> Result<(), CliError> {
        if let Some(f) = &mut self.csv {
            f.write_all(trajectory_rows(sys, i, run).as_bytes())
                .map_err(|e| f.error(e))?;
        }
        let report = RunReport::new(sys, run);
        match &mut self.report {
            Report::Json(stream, to) => stream.run(to.writer(), &report).map_err(|e| to.error(e)),
            Report::Text(text) => {
                text.add(&report);
                Ok(())
            }
        }
    }

    /// The summary, then every file into place (the CSV first).
    fn finish(self, sys: &System, summary: &Summary) -> Result<(), CliError> {
        let summary = SummaryReport::new(sys, summary);
        let report = match self.report {
            Report::Json(stream, mut to) => {
                stream.end(to.writer(), &summary).map_err(|e| to.error(e))?;
                Ok(to)
            }
            Report::Text(text) => Err(text.finish(&summary)),
        };
        if let Some(f) = self.csv {
            f.commit()?;
        }
        match report {
            Ok(to) => to.finish(),
            Err(text) => emit(self.common, &text),
        }
    }
}

/// `--samples N`: at least one run, at most [`MAX_SAMPLES`] (or
/// [`MAX_TRAJECTORY_RUNS`] when every trajectory is recorded).
fn samples_in_range(n: usize, trajectories: bool) -> Result<(), CliError> {
    if n == 0 {
        return Err(CliError::Usage(
            "error: --samples 0: give at least one run".into(),
        ));
    }
    if n > MAX_SAMPLES {
        return Err(CliError::Usage(format!(
            "error: --samples {n} is more runs than the limit of {MAX_SAMPLES}\n   = help: the runs would take days; split them over several seeds (--seed), which gives independent samples (docs/limits.md)"
        )));
    }
    if trajectories && n > MAX_TRAJECTORY_RUNS {
        return Err(CliError::Usage(format!(
            "error: --samples {n} with --trajectories is more than the limit of {MAX_TRAJECTORY_RUNS} recorded runs\n   = help: every step of every run goes to the CSV; record fewer runs, or drop --trajectories (docs/limits.md)"
        )));
    }
    Ok(())
}

/// Whether two output paths name one file (as written, or once resolved).
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    if a == b {
        return true;
    }
    let resolve = |p: &std::path::Path| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        let dir = dir.map_or_else(|| std::path::PathBuf::from("."), |d| d.to_path_buf());
        dir.canonicalize()
            .ok()
            .zip(p.file_name().map(|n| n.to_owned()))
    };
    matches!((resolve(a), resolve(b)), (Some(x), Some(y)) if x == y)
}

/// The leaf edges of the derived prepares graph, or None (with a warning)
/// when the abstraction may be missing moves.
fn prepares_edges(design: &Design, solver: SolverSettings) -> Option<HashSet<(usize, usize)>> {
    let abs = Abstraction::build(design, solver);
    if let Some(why) = &abs.incomplete {
        say!("warning: transitions not checked: the abstraction is incomplete ({why})");
        return None;
    }
    let leaves: Vec<usize> = (0..design.model.leaves.len()).collect();
    let graph = Prepares::new(&abs, &leaves);
    Some(graph.edges.iter().map(|e| (e.from, e.to)).collect())
}

fn settings(args: &SimulateArgs) -> Result<Settings, CliError> {
    if !(args.horizon.is_finite() && args.horizon > 0.0 && args.horizon <= 1e9) {
        return Err(CliError::Usage(format!(
            "error: --horizon {} is not a time in (0, 1e9]",
            args.horizon
        )));
    }
    let settings = Settings {
        horizon: args.horizon,
        tolerances: Tolerances {
            rtol: args.rtol,
            atol: args.atol,
        },
        record_trajectory: args.trajectories.is_some(),
        stop_at_success: args.stop_at_success,
        ..Settings::default()
    };
    settings
        .validate()
        .map_err(|e| CliError::Usage(format!("error: {e}")))?;
    if args.rtol < 1e-14 {
        return Err(CliError::Usage(format!(
            "error: --rtol {} is below what f64 can deliver (use ≥ 1e-14)",
            args.rtol
        )));
    }
    Ok(settings)
}

/// `n` seeded runs handed to `each` in index order, with a progress bar
/// on a terminal.
fn many(
    sys: &System,
    settings: &Settings,
    n: usize,
    seed: u64,
    jobs: usize,
    quiet: bool,
    each: impl FnMut(usize, Run) -> ControlFlow<()>,
) -> Result<(), CliError> {
    // A bar only on a terminal: never mixed into piped or captured output.
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(n as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs {elapsed} (eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar
    });
    let tick = bar.clone().map(|b| move || b.inc(1));
    let progress: Option<&(dyn Fn() + Sync)> = tick.as_ref().map(|f| f as &(dyn Fn() + Sync));
    let ended = for_each_run(sys, settings, n, seed, jobs, progress, each)
        .map_err(|e| CliError::Usage(format!("error: {e}")))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let RunsEnded::TimeLimit(made) = ended {
        say!("warning: --time-limit passed after {made} of {n} runs; the output covers those (raise --time-limit for all)");
    }
    Ok(())
}

/// `name=value,...` → a state vector in model order.
fn parse_from(text: &str, design: &Design) -> Result<Vec<f64>, CliError> {
    let names: Vec<String> = design
        .model
        .state_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut x: Vec<Option<f64>> = vec![None; names.len()];
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((name, value)) = part.split_once('=') else {
            return Err(CliError::Usage(format!(
                "error: --from: `{part}` is not name=value\n   = help: e.g. --from {}",
                example(&names)
            )));
        };
        let name = name.trim();
        let Some(k) = names.iter().position(|n| n == name) else {
            let help = ctbt::expr::suggest(name, &names)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("the states are {}", names.join(", ")));
            return Err(CliError::Usage(format!(
                "error: --from: `{name}` is not a state variable\n   = help: {help}"
            )));
        };
        let v = super::common::finite_value("--from", name, value)?;
        if x[k].replace(v).is_some() {
            return Err(CliError::Usage(format!(
                "error: --from: `{name}` is given twice"
            )));
        }
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&x)
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| n.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(CliError::Usage(format!(
            "error: --from: no value for {}\n   = help: give every state, e.g. --from {}",
            missing.join(", "),
            example(&names)
        )));
    }
    let x: Vec<f64> = x.into_iter().flatten().collect();
    check_inside(&x, design, &names)?;
    Ok(x)
}

fn example(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("{n}=0"))
        .collect::<Vec<_>>()
        .join(",")
}

/// A run from outside the domain box would end at once; say so instead.
fn check_inside(x: &[f64], design: &Design, names: &[String]) -> Result<(), CliError> {
    for (i, &v) in x.iter().enumerate() {
        if let (Some((lo, hi)), false) = (design.model.domain[i], design.model.periodic[i]) {
            if v < lo || v > hi {
                return Err(CliError::Usage(format!(
                    "error: --from: {}={v} is outside the domain [{lo}, {hi}]",
                    names[i]
                )));
            }
        }
    }
    Ok(())
}
