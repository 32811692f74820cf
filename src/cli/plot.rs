//! `ctbt plot`: flags → [`ctbt::plot::phase_portrait`] → an SVG file.

use super::CliError;
use ctbt::design::Design;
use ctbt::plot::{phase_portrait_with_notes, PlotSettings};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Examples:\n  ctbt plot specs/pendulum-repaired.json --x theta --y omega --from theta=3,omega=0 -o portrait.svg\n  ctbt plot specs/pendulum-repaired.json --x theta --y omega --samples 8 --seed 1 -o portrait.svg\n\nExit codes: 0 written, 2 bad input or usage."
)]
pub struct PlotArgs {
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// The state variable on the horizontal axis.
    #[arg(long, value_name = "VAR")]
    pub x: String,
    /// The state variable on the vertical axis.
    #[arg(long, value_name = "VAR")]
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
    #[arg(long, value_name = "S", default_value = "0")]
    pub seed: u64,
    /// Simulated time per trajectory.
    #[arg(
        long,
        value_name = "T",
        default_value = "20",
        allow_negative_numbers = true
    )]
    pub horizon: f64,
    /// Grid cells per axis for the regions and switching surfaces.
    #[arg(long, value_name = "N", default_value = "200")]
    pub resolution: usize,
    /// Arrows per axis of the vector field (0: none).
    #[arg(long, value_name = "N", default_value = "20")]
    pub arrows: usize,
    /// The SVG file to write.
    #[arg(short = 'o', long = "output", value_name = "FILE.svg", required = true)]
    pub output: PathBuf,
}

/// Most trajectories one picture draws.
const MAX_SAMPLES: usize = 1000;

pub fn run(args: &PlotArgs) -> Result<i32, CliError> {
    let svg_ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if !svg_ext {
        return Err(CliError::Usage(format!(
            "error: -o {}: ctbt plot writes SVG only; give a file name ending in .svg",
            args.output.display()
        )));
    }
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
        eprintln!(
            "warning: {} ({}:{}:{} at {})",
            w.message, w.file, w.pos.line, w.pos.column, w.path
        );
    }
    let mut design = Design::new(model);
    let (svg, notes) = phase_portrait_with_notes(&mut design, &settings)
        .map_err(|e| CliError::Usage(format!("error: {e}")))?;
    for note in notes {
        eprintln!("warning: {note}");
    }
    super::output::write_atomic(&args.output, svg.as_bytes())?;
    Ok(0)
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
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                CliError::Usage(format!(
                    "error: {flag}: `{}` is not a finite number (for `{name}`)",
                    value.trim()
                ))
            })?;
        if out.iter().any(|(n, _): &(String, f64)| n == name) {
            return Err(CliError::Usage(format!(
                "error: {flag}: `{name}` is given twice"
            )));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}
