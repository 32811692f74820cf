//! One function per command, each: validate flags → library call → output.

use super::common::{emit, json_error, load, settings};
use super::output::print_stdout;
use super::{CheckFormat, CliError, ColorChoice, Command, Common, Format, GraphKind};
use ctbt::checks::{self, Settings};
use ctbt::report::{render_text_coloured, Gate, HtmlPictures, RegionsReport, Report, SarifLog};
use ctbt::sim::MAX_SAMPLES;
use ctbt::Design;
use std::path::Path;

pub fn dispatch(command: Command) -> Result<i32, CliError> {
    match command {
        Command::Check {
            specs,
            format,
            common,
            strict,
            allow_unknown,
            simulate,
            seed,
            horizon,
            color,
        } => {
            let evidence = Evidence {
                runs: simulate,
                seed,
                horizon,
            };
            check(
                &specs,
                format,
                &common,
                Gate {
                    strict,
                    allow_unknown,
                },
                evidence,
                color,
            )
        }
        Command::Regions {
            spec,
            format,
            common,
        } => regions(&spec, format, &common),
        Command::Graph {
            spec,
            what,
            format,
            common,
        } => graph(&spec, what, format, &common),
        Command::Completions { shell } => {
            let mut cmd = <super::Cli as clap::CommandFactory>::command();
            let mut out = Vec::new();
            clap_complete::generate(shell, &mut cmd, "ctbt", &mut out);
            print_stdout(&String::from_utf8_lossy(&out))?;
            Ok(0)
        }
        Command::Man => {
            let cmd = <super::Cli as clap::CommandFactory>::command();
            let mut out = Vec::new();
            clap_mangen::Man::new(cmd).render(&mut out).map_err(|e| {
                CliError::Usage(format!("error: cannot render the manual page: {e}"))
            })?;
            print_stdout(&String::from_utf8_lossy(&out))?;
            Ok(0)
        }
        Command::Schema { which } => {
            let schema = match which {
                super::SchemaKind::Spec => ctbt::report::spec_schema(),
                super::SchemaKind::Report => ctbt::report::report_schema(),
            };
            print_stdout(&schema.map_err(json_error)?)?;
            Ok(0)
        }
        Command::Eval(args) => super::eval::run(&args),
        Command::Simulate(args) => super::simulate::run(&args),
        Command::Plot(args) => super::plot::run(&args),
        Command::Import(c) => super::import::import(&c),
        Command::Export(c) => super::import::export(&c),
    }
}

/// Whether `check` colours its text: `always`/`never` as asked; `auto` only
/// when writing to a terminal (not `-o FILE`) and NO_COLOR is unset or empty.
fn use_colour(color: ColorChoice, common: &Common) -> bool {
    use std::io::IsTerminal;
    match color {
        ColorChoice::Always => true,
        ColorChoice::Never => false,
        ColorChoice::Auto => {
            common.output.is_none()
                && std::io::stdout().is_terminal()
                && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
        }
    }
}

/// What `check --simulate` asks for.
struct Evidence {
    runs: usize,
    seed: u64,
    horizon: f64,
}

impl Evidence {
    /// The flags are usable (checked before any spec is read).
    fn validate(&self) -> Result<(), CliError> {
        if !(self.horizon.is_finite() && self.horizon > 0.0 && self.horizon <= 1e9) {
            return Err(CliError::Usage(format!(
                "error: --horizon {} is not a time in (0, 1e9]",
                self.horizon
            )));
        }
        if self.runs > MAX_SAMPLES {
            return Err(CliError::Usage(format!(
                "error: --simulate {} is more runs than the limit of {MAX_SAMPLES}\n   = help: the runs would take days; split them over several seeds (--seed), which gives independent samples (docs/limits.md)",
                self.runs
            )));
        }
        Ok(())
    }
}

/// What one `check` asks, the same for every spec.
struct CheckRun<'a> {
    format: CheckFormat,
    common: &'a Common,
    gate: Gate,
    evidence: &'a Evidence,
    settings: &'a Settings,
}

/// What `check` has made so far: a report per spec read, the HTML
/// pictures and SARIF results, and whether any spec was bad input.
struct Checked {
    reports: Vec<Report>,
    pictures: Vec<HtmlPictures>,
    sarif: SarifLog,
    bad_input: bool,
}

fn check(
    specs: &[std::path::PathBuf],
    format: CheckFormat,
    common: &Common,
    gate: Gate,
    evidence: Evidence,
    color: ColorChoice,
) -> Result<i32, CliError> {
    let settings = settings(common)?;
    let colour = use_colour(color, common);
    evidence.validate()?;
    let run = CheckRun {
        format,
        common,
        gate,
        evidence: &evidence,
        settings: &settings,
    };
    let mut checked = Checked {
        reports: Vec::new(),
        pictures: Vec::new(),
        sarif: SarifLog::new(),
        bad_input: false,
    };
    for path in specs {
        run.spec(path, &mut checked)?;
    }
    let out = checked.render(format, colour)?;
    // A report missing a spec that could not be read must not replace a
    // complete one: `-o` is left untouched on bad input (SARIF excepted:
    // it reports unreadable specs as tool notifications).
    match &common.output {
        Some(path) if checked.bad_input && format != CheckFormat::Sarif => {
            say!(
                "error: {} not written: a spec could not be read (see above)",
                path.display()
            );
        }
        _ => emit(common, &out)?,
    }
    Ok(if checked.bad_input {
        2
    } else if checked.reports.iter().all(|r| r.passes(gate)) {
        0
    } else {
        1
    })
}

impl CheckRun<'_> {
    /// The spec at `path` checked into `checked`: its report, or (bad
    /// input) its error on standard error and in the SARIF log.
    fn spec(&self, path: &Path, checked: &mut Checked) -> Result<(), CliError> {
        let mut design = match load(path) {
            Ok(design) => design,
            Err(e) => {
                say_part!("{e}");
                if let CliError::Spec(e) = &e {
                    checked.sarif.add_failure(&path.display().to_string(), e);
                }
                checked.bad_input = true;
                return Ok(());
            }
        };
        let name = design.model.name.clone();
        // An empty analysed space or P is bad input (exit 2).
        let analysis = match with_progress(self.common, &name, || {
            checks::analyse_checked(&mut design, self.settings)
        }) {
            Ok(a) => a,
            Err(e) => {
                say_part!("{e}");
                checked.sarif.add_failure(&path.display().to_string(), &e);
                checked.bad_input = true;
                return Ok(());
            }
        };
        let mut analysis = analysis;
        // Evidence wins over assumptions: a contradicted assumed τ
        // is refuted before the report and its verdict are made.
        let sim = if self.evidence.runs > 0 {
            let jobs = self.settings.jobs;
            let sim = simulate_evidence(&mut design, &analysis, self.evidence, jobs)?;
            checks::apply_evidence(&design, &mut analysis, &sim);
            Some(sim)
        } else {
            None
        };
        if self.format == CheckFormat::Sarif {
            checked.sarif.add(&design, &analysis);
        }
        if self.format == CheckFormat::Html {
            checked
                .pictures
                .push(ctbt::report::html_pictures(&mut design, &analysis));
        }
        let report = Report::new(&design, &analysis, self.gate).with_evidence(sim.as_ref());
        checked.reports.push(report);
        Ok(())
    }
}

impl Checked {
    /// The document of every report in `format`.
    fn render(&self, format: CheckFormat, colour: bool) -> Result<String, CliError> {
        let reports = &self.reports;
        Ok(match format {
            CheckFormat::Text => {
                let mut text = reports
                    .iter()
                    .map(|r| render_text_coloured(r, colour))
                    .collect::<Vec<_>>()
                    .join("\n");
                if reports.len() > 1 {
                    text += &summary_line(reports);
                }
                text
            }
            CheckFormat::Json if reports.len() == 1 => reports[0].to_json().map_err(json_error)?,
            CheckFormat::Json => ctbt::report::reports_json(reports).map_err(json_error)?,
            CheckFormat::Sarif => self.sarif.to_json().map_err(json_error)?,
            CheckFormat::Html => ctbt::report::render_html(reports, &self.pictures),
        })
    }
}

/// "summary: 3 specs: 1 proved, 2 refuted" after several reports.
fn summary_line(reports: &[ctbt::Report]) -> String {
    let mut counts: Vec<(String, usize)> = Vec::new();
    for r in reports {
        let v = r.verdict.to_string();
        match counts.iter_mut().find(|(k, _)| *k == v) {
            Some((_, n)) => *n += 1,
            None => counts.push((v, 1)),
        }
    }
    let parts: Vec<String> = counts.iter().map(|(v, n)| format!("{n} {v}")).collect();
    format!("\nsummary: {} specs: {}\n", reports.len(), parts.join(", "))
}

/// Runs `work` with a spinner on stderr that counts solver queries; only on
/// a terminal and without `--quiet`.
fn with_progress<T>(common: &Common, name: &str, work: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    if common.quiet || !std::io::stderr().is_terminal() {
        return work();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    let start = ctbt::queries_started();
    let done = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                bar.set_message(format!(
                    "checking {name}: {} solver queries",
                    ctbt::queries_started() - start
                ));
                bar.tick();
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            bar.finish_and_clear();
        });
        let result = work();
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        result
    })
}

/// Monte Carlo evidence checked against the derived prepares graph and the
/// assumed exit times.
fn simulate_evidence(
    design: &Design,
    analysis: &checks::Analysis,
    e: &Evidence,
    jobs: usize,
) -> Result<ctbt::sim::Evidence, CliError> {
    let allowed: Option<std::collections::HashSet<(usize, usize)>> = analysis
        .prepares
        .as_ref()
        .map(|p| p.graph.edges.iter().map(|x| (x.from, x.to)).collect());
    let assumed: Vec<Option<f64>> = analysis
        .tau
        .iter()
        .map(|(t, v)| {
            if *v == checks::Verdict::Assumed {
                *t
            } else {
                None
            }
        })
        .collect();
    let mut assumed = assumed;
    assumed.resize(design.model.leaves.len(), None);
    let result = ctbt::sim::evidence(
        design,
        e.runs,
        e.seed,
        e.horizon,
        jobs,
        allowed.as_ref(),
        &assumed,
    )
    .map_err(|err| {
        CliError::Usage(format!(
            "error: cannot simulate {}: {err}",
            design.model.file
        ))
    })?;
    if result.unexpected_transition_count > 0 {
        say!("error: SOUNDNESS BUG: {} simulated transition(s) that the derived prepares graph excludes (see the report); please report it", result.unexpected_transition_count);
    }
    if result.contradicted_assumption_count > 0 {
        say!(
            "error: {} assumed exit time(s) contradicted by simulation (see the report)",
            result.contradicted_assumption_count
        );
    }
    if result.runs < result.asked {
        say!(
            "warning: --time-limit passed after {} of {} simulated runs; the evidence covers those (raise --time-limit for all)",
            result.runs,
            result.asked
        );
    }
    Ok(result)
}

fn graph(spec: &Path, what: GraphKind, format: Format, common: &Common) -> Result<i32, CliError> {
    let settings = settings(common)?;
    let design = load(spec)?;
    let graph = match what {
        GraphKind::Tree => ctbt::report::tree_graph(&design),
        GraphKind::Prepares => {
            let analysis = checks::analyse_checked(&design, &settings)?;
            ctbt::report::prepares_graph(&design, &analysis)
        }
    };
    // `-o FILE.svg` / `-o FILE.png` draws the graph; otherwise DOT (text) or JSON.
    if let (Format::Text, Some(path)) = (format, common.output.as_deref()) {
        if let Some(ext @ ("svg" | "png")) = super::plot::picture_extension(path).as_deref() {
            super::plot::write_picture(path, &graph.to_svg(&design.model.name), ext == "png")?;
            return Ok(0);
        }
    }
    let out = match format {
        Format::Text => graph.to_dot(&design.model.name),
        Format::Json => graph.to_json().map_err(json_error)?,
    };
    emit(common, &out)?;
    Ok(0)
}

fn regions(spec: &Path, format: Format, common: &Common) -> Result<i32, CliError> {
    let settings = settings(common)?;
    let design = load(spec)?;
    RegionsReport::check_size(&design).map_err(CliError::Usage)?;
    checks::preflight(&design, &settings)?;
    let active = checks::active_leaves(&design, &settings);
    let report = RegionsReport::new(&design, &active);
    let out = match format {
        Format::Text => report.to_text(),
        Format::Json => report.to_json().map_err(json_error)?,
    };
    emit(common, &out)?;
    Ok(0)
}
