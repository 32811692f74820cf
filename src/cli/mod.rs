//! Flags are parsed (clap), validated into library settings before any work
//! starts, and every failure becomes an exit code: 0 the gate passes, 1 a
//! check is refuted or unknown, 2 bad input or usage.

/// `eprintln!` that never panics: a closed or full standard error (a
/// pipe into a program that exited, `2>/dev/full`) loses the message, and
/// the exit code still tells the result.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// `eprint!` that never panics (see [`say!`]).
macro_rules! say_part {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

mod commands;
mod common;
mod eval;
mod import;
mod output;
mod plot;
mod simulate;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// The seed of sampled states when `--seed` is not given (`check
/// --simulate`, `simulate --samples`, `plot --samples`): one default for
/// every command, so the same flags sample the same states everywhere.
pub const DEFAULT_SEED: u64 = 0;

/// Simulated time per run when `--horizon` is not given (`check
/// --simulate`, `simulate`, `plot`); the library's
/// `ctbt::sim::Settings::default()` uses the same.
pub const DEFAULT_HORIZON: f64 = 30.0;

#[derive(Parser, Debug)]
#[command(
    name = "ctbt",
    version,
    about = "Verify continuous-time behavior trees (Sprague & Ögren 2022)"
)]
#[command(
    after_help = "Examples:\n  ctbt check specs/thermostat.json\n  ctbt check specs/*.json --format json -o report.json\n  ctbt regions specs/kitchen.json\n  echo '[{\"x\": 25}]' | ctbt eval specs/thermostat.json --states -\n\nExit codes: 0 every error-severity obligation proved, 1 something refuted or unknown, 2 bad input or usage."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// `check --format`: the report formats.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum CheckFormat {
    /// The report for reading (coloured on a terminal, see --color).
    Text,
    /// The report document (docs/report-format.md); an array for several
    /// specs.
    Json,
    /// SARIF 2.1.0, for code scanning.
    Sarif,
    /// One self-contained HTML page: verdict, checks, witnesses, the
    /// prepares graph and a phase portrait.
    Html,
}

/// `--format` of `regions`, `graph` and `simulate` (each command's own
/// help says what its text is). Each command lists only the formats it
/// writes, so `--help`, completions and clap's refusal agree.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum Format {
    Text,
    Json,
}

/// When `check` colours its text output.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum ColorChoice {
    /// On a terminal, unless NO_COLOR is set (non-empty).
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum SchemaKind {
    Spec,
    Report,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum GraphKind {
    Tree,
    Prepares,
}

#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Write the output to FILE instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Time limit per solver query, in seconds.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "10",
        allow_negative_numbers = true
    )]
    pub timeout: f64,
    /// Time limit for the whole run's solver work, in seconds: once it has
    /// passed, every remaining query is unknown (a timeout), so a CI gate
    /// always ends.
    #[arg(
        long = "time-limit",
        value_name = "SECONDS",
        default_value = "3600",
        allow_negative_numbers = true
    )]
    pub time_limit: f64,
    /// Solver threads (default: the number of cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Print nothing but errors; the exit code tells the result.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run every analysis on each spec; the CI gate.
    Check {
        /// Spec files (docs/spec-format.md); `-` reads one from standard
        /// input.
        #[arg(required = true, value_name = "SPEC")]
        specs: Vec<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: CheckFormat,
        #[command(flatten)]
        common: Common,
        /// Warnings fail the gate too.
        #[arg(long)]
        strict: bool,
        /// Unknown verdicts do not fail the gate.
        #[arg(long)]
        allow_unknown: bool,
        /// Also simulate N runs from random states and report the evidence.
        #[arg(long, value_name = "N", default_value = "0")]
        simulate: usize,
        /// Seed of the simulated states.
        #[arg(long, value_name = "S", default_value_t = DEFAULT_SEED)]
        seed: u64,
        /// Simulated time per run.
        #[arg(long, value_name = "T", default_value_t = DEFAULT_HORIZON)]
        horizon: f64,
        /// Colour the text report: auto (a terminal without NO_COLOR),
        /// always or never.
        #[arg(long, value_enum, value_name = "WHEN", default_value = "auto")]
        color: ColorChoice,
    },
    /// Print pathways, influence and operating regions of every node.
    Regions {
        /// The spec file (docs/spec-format.md); `-` reads it from standard input.
        #[arg(value_name = "SPEC")]
        spec: PathBuf,
        /// Output format (text: for reading).
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        #[command(flatten)]
        common: Common,
    },
    /// The tree or the derived prepares graph, as Graphviz DOT (or JSON).
    Graph {
        /// The spec file (docs/spec-format.md); `-` reads it from standard input.
        #[arg(value_name = "SPEC")]
        spec: PathBuf,
        /// Which graph.
        #[arg(long, value_enum, default_value = "tree")]
        what: GraphKind,
        /// Output format (text: Graphviz DOT, or a picture when -o names a
        /// .svg or .png file).
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        #[command(flatten)]
        common: Common,
    },
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions {
        #[arg(value_enum, value_name = "SHELL")]
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff), e.g. `ctbt man > ctbt.1`.
    Man,
    /// Print the JSON Schema of the spec or the report format.
    Schema {
        #[arg(value_enum)]
        which: SchemaKind,
    },
    /// Evaluate statuses, the active leaf and Ω membership at given states
    /// (JSON, JSON lines or CSV in; text, JSON lines or CSV out, streamed).
    Eval(eval::EvalArgs),
    /// Simulate the closed loop (Filippov solutions) from a state or from
    /// Monte Carlo samples: evidence, not proof.
    Simulate(simulate::SimulateArgs),
    /// An SVG phase portrait over two state variables: operating regions,
    /// switching surfaces, S_0, the vector field and trajectories.
    Plot(plot::PlotArgs),
    /// A spec from a BehaviorTree.CPP XML tree and a leaves file.
    #[command(subcommand)]
    Import(import::ImportCommand),
    /// A spec's tree as BehaviorTree.CPP v4 XML.
    #[command(subcommand)]
    Export(import::ExportCommand),
}

/// A tip for clap's refusal of `--format sarif|html` on a command that
/// does not write it (clap lists the command's own formats): where it is.
fn check_only_format(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let text = |kind| match e.get(kind) {
        Some(ContextValue::String(s)) => Some(s.as_str()),
        _ => None,
    };
    let arg = text(ContextKind::InvalidArg)?;
    let value = text(ContextKind::InvalidValue)?;
    (e.kind() == ErrorKind::InvalidValue
        && arg.starts_with("--format")
        && matches!(value, "sarif" | "html"))
    .then(|| format!("--format {value} is for `ctbt check`"))
}

/// A failure that ends the command with exit code 2.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Spec(#[from] ctbt::spec::SpecError),
}

pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(mut e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            if let Some(tip) = check_only_format(&e) {
                e.insert(
                    clap::error::ContextKind::Suggested,
                    clap::error::ContextValue::StyledStrs(vec![tip.into()]),
                );
            }
            let _ = e.print();
            return code;
        }
    };
    match commands::dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            say_part!("{e}");
            if !e.to_string().ends_with('\n') {
                say!();
            }
            2
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_default_horizon_is_the_librarys() {
        assert_eq!(
            super::DEFAULT_HORIZON,
            ctbt::sim::Settings::default().horizon
        );
    }

    /// Every long flag of the command and its subcommands, at any depth.
    fn long_flags(cmd: &clap::Command, into: &mut Vec<String>) {
        into.extend(
            cmd.get_arguments()
                .filter_map(|a| a.get_long())
                .map(String::from),
        );
        for sub in cmd.get_subcommands() {
            long_flags(sub, into);
        }
    }

    /// The library's messages name flags through `Knob`: each must be one.
    #[test]
    fn every_knob_the_library_names_is_a_flag() {
        let cmd = <super::Cli as clap::CommandFactory>::command();
        let mut flags = Vec::new();
        long_flags(&cmd, &mut flags);
        for knob in ctbt::internals::knob::Knob::ALL {
            assert!(
                flags.iter().any(|f| f == knob.long()),
                "{knob} is named in messages but is no flag of ctbt"
            );
        }
    }
}
