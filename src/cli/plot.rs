//! `ctbt plot`: flags → [`ctbt::plot::phase_portrait`] → an SVG (or PNG) file.

use super::CliError;
use ctbt::plot::{phase_portrait_with_notes, PlotError, PlotSettings, Role};
use ctbt::Design;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
#[command(
    after_help = "A design with one state is drawn over time, its regions as bands.\n\nExamples:\n  ctbt plot specs/pendulum-repaired.json --x theta --y omega --from theta=3,omega=0 -o portrait.svg\n  ctbt plot specs/pendulum-repaired.json --x theta --y omega --samples 8 --seed 1 -o portrait.png\n  ctbt plot specs/thermostat.json -o thermostat.svg\n\nExit codes: 0 written, 2 bad input or usage."
)]
pub struct PlotArgs {
    /// The spec file (docs/spec-format.md); `-` reads it from standard input.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// The state variable on the horizontal axis (a one-state design: that
    /// state, drawn over time; may be left out).
    #[arg(long, value_name = "VAR", default_value = "")]
    pub x: String,
    /// The state variable on the vertical axis (not for a one-state design).
    #[arg(long, value_name = "VAR", default_value = "")]
    pub y: String,
    /// Values of the other state variables: `name=value,...` (default: the
    /// middle of their domain box).
    #[arg(long, value_name = "STATE", allow_hyphen_values = true)]
    pub at: Option<String>,
    /// A trajectory from this state, `name=value,...` (repeatable); states
    /// not named start at the plane's values.
    #[arg(long, value_name = "STATE", allow_hyphen_values = true)]
    pub from: Vec<String>,
    /// Also N trajectories from uniform samples of the plotted box ∩ constraint.
    #[arg(long, value_name = "N", default_value = "0")]
    pub samples: usize,
    /// Seed of the sampled start states.
    #[arg(long, value_name = "S", default_value_t = super::DEFAULT_SEED)]
    pub seed: u64,
    /// Simulated time per trajectory.
    #[arg(
        long,
        value_name = "T",
        default_value_t = super::DEFAULT_HORIZON,
        allow_negative_numbers = true
    )]
    pub horizon: f64,
    /// Grid cells per axis for the regions and switching surfaces.
    #[arg(long, value_name = "N", default_value = "200")]
    pub resolution: usize,
    /// Arrows per axis of the vector field (0: none).
    #[arg(long, value_name = "N", default_value = "20")]
    pub arrows: usize,
    /// The file to write: SVG, or PNG when the name ends in .png.
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE.svg|FILE.png",
        required = true
    )]
    pub output: PathBuf,
}

/// Most trajectories one picture draws.
const MAX_SAMPLES: usize = 1000;

pub fn run(args: &PlotArgs) -> Result<i32, CliError> {
    let png = picture_is_png(&args.output).map_err(CliError::Usage)?;
    if args.samples > MAX_SAMPLES {
        return Err(CliError::Usage(format!(
            "error: --samples {} must be at most {MAX_SAMPLES}",
            args.samples
        )));
    }
    let settings = PlotSettings {
        x: args.x.clone(),
        y: args.y.clone(),
        at: match &args.at {
            Some(text) => pairs("--at", text)?,
            None => Vec::new(),
        },
        from: args
            .from
            .iter()
            .map(|text| pairs("--from", text))
            .collect::<Result<_, _>>()?,
        samples: args.samples,
        seed: args.seed,
        horizon: args.horizon,
        resolution: args.resolution,
        arrows: args.arrows,
    };
    let model = ctbt::spec::load(&args.spec)?;
    for w in &model.warnings {
        say!(
            "warning: {} ({}:{}:{} at {})",
            w.message,
            w.file,
            w.pos.line,
            w.pos.column,
            w.path
        );
    }
    let design = Design::new(model);
    let (svg, notes) = phase_portrait_with_notes(&design, &settings)
        .map_err(|e| CliError::Usage(format!("error: {}", message(&e))))?;
    for note in notes {
        say!("warning: {note}");
    }
    write_picture(&args.output, &svg, png)?;
    Ok(0)
}

/// Whether a picture file is PNG (`.png`) or SVG (`.svg`); other names are
/// refused, so a picture never lands in a file named for something else.
pub(super) fn picture_is_png(path: &Path) -> Result<bool, String> {
    match picture_extension(path).as_deref() {
        Some("svg") => Ok(false),
        Some("png") => Ok(true),
        _ => Err(format!(
            "error: -o {}: pictures are written as SVG or PNG; give a file name ending in .svg or .png",
            path.display()
        )),
    }
}

/// The lower-cased extension of `path`, if any.
pub(super) fn picture_extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Writes `svg` (atomically), rendered to PNG first when `png`.
pub(super) fn write_picture(path: &Path, svg: &str, png: bool) -> Result<(), CliError> {
    if png {
        let bytes = ctbt::plot::svg_to_png(svg)
            .map_err(|e| CliError::Usage(format!("error: -o {}: {e}", path.display())))?;
        super::output::write_atomic(path, &bytes)
    } else {
        super::output::write_atomic(path, svg.as_bytes())
    }
}

fn flag(role: Role) -> &'static str {
    match role {
        Role::Horizontal => "--x",
        Role::Vertical => "--y",
        Role::Fixed => "--at",
        Role::Start => "--from",
    }
}

/// The library's error in the words of the flags.
fn message(e: &PlotError) -> String {
    match e {
        PlotError::UnknownState { role, name, help } => {
            format!("{}: `{name}` is not a state variable\n   = help: {help}", flag(*role))
        }
        PlotError::NotFinite { role, name } => {
            format!("{}: the value of `{name}` is not a finite number", flag(*role))
        }
        PlotError::FixedAxis(name) => {
            format!("--at: `{name}` is an axis of the plot; fix only the other states")
        }
        PlotError::NeedsTwoAxes { spec, names } => format!(
            "a phase portrait of `{spec}` needs two different state variables: give --x and --y (the states are {names})"
        ),
        PlotError::Invalid(text) => text
            .replace("resolution ", "--resolution ")
            .replace("arrows ", "--arrows ")
            .replace("horizon ", "--horizon "),
        other => other.to_string(),
    }
}

/// `name=value,...` → pairs (names are checked by the library).
fn pairs(flag: &str, text: &str) -> Result<Vec<(String, f64)>, CliError> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((name, value)) = part.split_once('=') else {
            return Err(CliError::Usage(format!(
                "error: {flag}: `{part}` is not name=value"
            )));
        };
        let name = name.trim();
        let v = super::common::finite_value(flag, name, value)?;
        if out.iter().any(|(n, _): &(String, f64)| n == name) {
            return Err(CliError::Usage(format!(
                "error: {flag}: `{name}` is given twice"
            )));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}
