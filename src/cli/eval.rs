//! `ctbt eval`: states in (streamed), one line or row per state out
//! (streamed), so a million states need seconds and no more memory than one.

use super::common::{load, settings};
use super::output::{cannot_write_stdout, stdout_closed, AtomicFile};
use super::{CliError, Common};
use ctbt::eval::{FieldEvaluator, Point, PointEvaluator};
use ctbt::report::PointReport;
use ctbt::report::{stream, Column, RowFormat, RowWriter, StreamError, Streamed};
use ctbt::spec::StateReader;
use ctbt::Design;
use std::io::{BufRead, Write};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Examples:\n  echo '[{\"x\": 25}]' | ctbt eval specs/thermostat.json --states -\n  ctbt eval specs/kitchen.json --states states.csv --format csv --only active -o active.csv\n\nStates: a JSON array of objects {state: value}, JSON lines (one such object per line) or CSV with a header line of state names, told apart by the first character (`[`, `{`, anything else). JSON lines and CSV are read and written as they are evaluated. Exit codes: 0 evaluated, 2 bad input or usage."
)]
pub struct EvalArgs {
    /// The spec file (docs/spec-format.md); `-` reads it from standard input
    /// (then --states must name a file).
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// The states (JSON array, JSON lines or CSV); `-` reads standard input.
    #[arg(long, value_name = "FILE")]
    pub states: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    pub format: EvalFormat,
    /// Only these columns, comma-separated, in json, jsonl and csv output
    /// (always in the order listed here; all of them by default).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "COLUMNS")]
    pub only: Vec<EvalColumn>,
    /// Write the output to FILE instead of standard output (atomically:
    /// the file appears whole once every state is evaluated).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    // The solver flags every command takes; eval runs no solver, but they
    // are still accepted and checked.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "10",
        allow_negative_numbers = true,
        hide = true
    )]
    pub timeout: f64,
    #[arg(
        long = "time-limit",
        value_name = "SECONDS",
        default_value = "3600",
        allow_negative_numbers = true,
        hide = true
    )]
    pub time_limit: f64,
    #[arg(long, value_name = "N", hide = true)]
    pub jobs: Option<usize>,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq)]
pub enum EvalFormat {
    /// One line per state, for reading.
    Text,
    /// One JSON object per line (JSON Lines).
    Json,
    /// The same as json.
    Jsonl,
    /// A header line, then one row per state.
    Csv,
}

/// The columns of `--only`.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq)]
pub enum EvalColumn {
    /// The state evaluated (CSV: a column per state variable).
    State,
    /// Every node's status: running, success or failure (CSV: status.NODE).
    Status,
    /// The leaf that executing the tree selects.
    Active,
    /// The leaves whose Ω formula holds (CSV: joined by `;`).
    Operating,
    /// The active leaf's inputs (CSV: control.INPUT).
    Control,
    /// dx/dt there (CSV: flow.STATE).
    Flow,
}

impl EvalColumn {
    fn column(self) -> Column {
        match self {
            EvalColumn::State => Column::State,
            EvalColumn::Status => Column::Status,
            EvalColumn::Active => Column::Active,
            EvalColumn::Operating => Column::Operating,
            EvalColumn::Control => Column::Control,
            EvalColumn::Flow => Column::Flow,
        }
    }
}

pub fn run(args: &EvalArgs) -> Result<i32, CliError> {
    let rows = check_flags(args)?;
    let design = load(&args.spec)?;
    let (input, file): (Box<dyn BufRead>, String) = if args.states.as_os_str() == "-" {
        (Box::new(std::io::stdin().lock()), "<stdin>".into())
    } else {
        let f = std::fs::File::open(&args.states).map_err(|e| {
            CliError::Usage(format!("error: cannot read {}: {e}", args.states.display()))
        })?;
        let file = args.states.display().to_string();
        (
            Box::new(std::io::BufReader::with_capacity(1 << 16, f)),
            file,
        )
    };
    let mut states = StateReader::new(input, &file, &design.model.state_names())?;
    let mut sink = Sink::open(args)?;
    let result = match rows {
        Some((format, columns)) => {
            let rows = RowWriter::new(&design, format, &columns);
            stream(&design, &mut states, &rows, &mut sink)
        }
        None => text(&design, &mut states, &mut sink),
    };
    match result {
        Ok(streamed) => {
            sink.finish()?;
            warn_non_finite(&streamed);
        }
        Err(StreamError::Input(e)) => return Err(CliError::Spec(e)),
        Err(StreamError::Output(e)) => sink.failed(e)?,
    }
    Ok(0)
}

/// Values that are not numbers are written as the format allows (`null`
/// in JSON, `NaN`/`inf` in text and CSV) and said once on standard error.
fn warn_non_finite(streamed: &Streamed) {
    let Some(first) = &streamed.first_non_finite else {
        return;
    };
    say!(
        "warning: {} of {} states gave a value that is not a finite number (first: state {}, {} = {}); a term is undefined there (`ctbt check` reports where, as domain.defined) or overflows f64",
        streamed.non_finite,
        streamed.states,
        first.state + 1,
        first.name,
        first.value
    );
}

/// Every flag checked before the spec is read; the row format and columns
/// (`None` for text).
fn check_flags(args: &EvalArgs) -> Result<Option<(RowFormat, Vec<Column>)>, CliError> {
    let common = Common {
        output: args.output.clone(),
        timeout: args.timeout,
        time_limit: args.time_limit,
        jobs: args.jobs,
        quiet: args.quiet,
    };
    settings(&common)?;
    let format = match args.format {
        EvalFormat::Text if !args.only.is_empty() => {
            return Err(CliError::Usage(
                "error: --only chooses the columns of json, jsonl and csv output\n   = help: add --format csv (or jsonl)".into(),
            ))
        }
        EvalFormat::Text => return Ok(None),
        EvalFormat::Json | EvalFormat::Jsonl => RowFormat::JsonLines,
        EvalFormat::Csv => RowFormat::Csv,
    };
    let columns = if args.only.is_empty() {
        Column::ALL.to_vec()
    } else {
        args.only.iter().map(|c| c.column()).collect()
    };
    Ok(Some((format, columns)))
}

/// The text lines of `ctbt eval` (the report's), one per state.
fn text<R: BufRead>(
    design: &Design,
    states: &mut StateReader<R>,
    out: &mut impl Write,
) -> Result<Streamed, StreamError> {
    let mut evaluator = PointEvaluator::new(design);
    let fields = FieldEvaluator::new(design);
    let mut point = Point::new(design);
    let mut streamed = Streamed::default();
    while let Some(state) = states.next_state().map_err(StreamError::Input)? {
        evaluator.evaluate(state, &mut point);
        let report = PointReport::new(design, &fields, state, &point);
        writeln!(out, "{}", report.to_text()).map_err(StreamError::Output)?;
        let control: Vec<f64> = report.control.values().copied().collect();
        let flow: Vec<f64> = report.flow.values().copied().collect();
        streamed.note(design, &control, &flow);
    }
    Ok(streamed)
}

/// Where the output goes: a file written atomically, standard output, or
/// nowhere (`--quiet`).
enum Sink {
    File(AtomicFile),
    Stdout(std::io::BufWriter<std::io::StdoutLock<'static>>),
    Quiet,
}

impl Sink {
    fn open(args: &EvalArgs) -> Result<Sink, CliError> {
        Ok(match (&args.output, args.quiet) {
            (Some(path), _) => Sink::File(AtomicFile::create(path)?),
            (None, true) => Sink::Quiet,
            (None, false) => Sink::Stdout(std::io::BufWriter::with_capacity(
                1 << 16,
                std::io::stdout().lock(),
            )),
        })
    }

    /// Everything written: the file put in place, standard output flushed.
    fn finish(self) -> Result<(), CliError> {
        match self {
            Sink::File(f) => f.commit(),
            Sink::Stdout(mut out) => match out.flush() {
                Err(e) if !stdout_closed(&e) => Err(cannot_write_stdout(e)),
                _ => Ok(()),
            },
            Sink::Quiet => Ok(()),
        }
    }

    /// A write failed: a closed standard output ends the command quietly
    /// (the reader has what it wanted); anything else is an error, and an
    /// output file is not written.
    fn failed(self, e: std::io::Error) -> Result<(), CliError> {
        match self {
            Sink::File(f) => Err(f.error(e)),
            Sink::Stdout(out) => {
                // What is still buffered cannot reach a closed pipe either.
                let _ = out.into_parts();
                if stdout_closed(&e) {
                    Ok(())
                } else {
                    Err(cannot_write_stdout(e))
                }
            }
            Sink::Quiet => Ok(()),
        }
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Stdout(out) => out.write(buf),
            Sink::Quiet => Ok(buf.len()),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.write_all(buf),
            Sink::Stdout(out) => out.write_all(buf),
            Sink::Quiet => Ok(()),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Stdout(out) => out.flush(),
            Sink::Quiet => Ok(()),
        }
    }
}
