//! One function per command, each: validate flags → library call → output.

use super::output::{emit_to, print_stdout};
use super::{CheckFormat, CliError, ColorChoice, Command, Common, Format, GraphKind};
use ctbt::checks::{self, Settings};
use ctbt::report::{render_text_coloured, Gate, JsonError, RegionsReport, Report, SarifLog};
use ctbt::Design;
use std::path::Path;
use std::time::Duration;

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

/// Largest number of simulated runs (`simulate --samples`, `check
/// --simulate`; runs are streamed, the limit bounds the time).
use ctbt::sim::MAX_SAMPLES;

/// The one place the common flags (`--timeout`, `--time-limit`, `--jobs`)
/// become settings; every command calls it before any work, whether or not
/// it ends up using them, so a bad flag is exit 2 everywhere.
pub(super) fn settings(common: &Common) -> Result<Settings, CliError> {
    if !(common.timeout.is_finite() && common.timeout > 0.0 && common.timeout <= 86_400.0) {
        return Err(CliError::Usage(format!(
            "error: --timeout {} is not a number of seconds in (0, 86400]",
            common.timeout
        )));
    }
    if !(common.time_limit.is_finite() && common.time_limit > 0.0 && common.time_limit <= 604_800.0)
    {
        return Err(CliError::Usage(format!(
            "error: --time-limit {} is not a number of seconds in (0, 604800]",
            common.time_limit
        )));
    }
    ctbt::set_run_deadline(std::time::Instant::now() + Duration::from_secs_f64(common.time_limit));
    let jobs = common
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 || jobs > 1024 {
        return Err(CliError::Usage(format!(
            "error: --jobs {jobs} must be between 1 and 1024"
        )));
    }
    let jobs = cap_jobs(jobs);
    Ok(Settings {
        timeout: Duration::from_secs_f64(common.timeout),
        jobs,
    })
}

/// Memory a solver thread may need (z3 contexts on hard queries).
const MEMORY_PER_JOB: u64 = 512 * 1024 * 1024;

/// `--jobs` capped by the available memory (Linux: MemAvailable), with a
/// warning: one z3 context per job.
fn cap_by_memory(jobs: usize) -> usize {
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
                .map(|kb| kb * 1024)
        });
    let Some(bytes) = available else { return jobs };
    let fit = usize::try_from((bytes / MEMORY_PER_JOB).max(1)).unwrap_or(usize::MAX);
    if jobs > fit {
        eprintln!(
            "warning: --jobs {jobs} needs more memory than is available ({} MiB); using {fit}",
            bytes / (1024 * 1024)
        );
        fit
    } else {
        jobs
    }
}

/// `--jobs` above the available cores is capped, with a warning.
pub(super) fn cap_jobs(jobs: usize) -> usize {
    let jobs = cap_by_memory(jobs);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if jobs > cores {
        eprintln!(
            "warning: --jobs {jobs} is more than the {cores} available core(s); using {cores}"
        );
        cores
    } else {
        jobs
    }
}

pub(super) fn load(path: &Path) -> Result<Design, CliError> {
    let model = ctbt::spec::load(path)?;
    for w in &model.warnings {
        eprintln!(
            "warning: {} ({}:{}:{} at {})",
            w.message, w.file, w.pos.line, w.pos.column, w.path
        );
    }
    let design = Design::new(model);
    // A cyclic claimed `prepares` order is bad input for every command.
    checks::claimed_order(&design)?;
    Ok(design)
}

/// The command's output to `-o FILE` (written atomically) or standard output.
pub(super) fn emit(common: &Common, text: &str) -> Result<(), CliError> {
    emit_to(common.output.as_deref(), common.quiet, text)
}

/// A document the report could not serialise: exit code 2 with its
/// message, never an empty document.
pub(super) fn json_error(e: JsonError) -> CliError {
    CliError::Usage(e.to_string())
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
    if !(evidence.horizon.is_finite() && evidence.horizon > 0.0 && evidence.horizon <= 1e9) {
        return Err(CliError::Usage(format!(
            "error: --horizon {} is not a time in (0, 1e9]",
            evidence.horizon
        )));
    }
    if evidence.runs > MAX_SAMPLES {
        return Err(CliError::Usage(format!(
            "error: --simulate {} is more runs than the limit of {MAX_SAMPLES}\n   = help: the runs would take days; split them over several seeds (--seed), which gives independent samples (docs/limits.md)",
            evidence.runs
        )));
    }
    let mut reports = Vec::new();
    let mut pictures = Vec::new();
    let mut sarif = SarifLog::new();
    let mut bad_input = false;
    for path in specs {
        match load(path) {
            Ok(design) => {
                let name = design.model.name.clone();
                // An empty analysed space or P is bad input (exit 2).
                let analysis = match with_progress(common, &name, || {
                    checks::analyse_checked(&design, &settings)
                }) {
                    Ok(a) => a,
                    Err(e) => {
                        eprint!("{e}");
                        sarif.add_failure(&path.display().to_string(), &e);
                        bad_input = true;
                        continue;
                    }
                };
                let mut analysis = analysis;
                // Evidence wins over assumptions: a contradicted assumed τ
                // is refuted before the report and its verdict are made.
                let sim = if evidence.runs > 0 {
                    let sim = simulate_evidence(&design, &analysis, &evidence, settings.jobs)?;
                    checks::apply_evidence(&design, &mut analysis, &sim);
                    Some(sim)
                } else {
                    None
                };
                if format == CheckFormat::Sarif {
                    sarif.add(&design, &analysis);
                }
                if format == CheckFormat::Html {
                    pictures.push(ctbt::report::html_pictures(&design, &analysis));
                }
                reports.push(Report::new(&design, &analysis, gate).with_evidence(sim.as_ref()));
            }
            Err(e) => {
                eprint!("{e}");
                if let CliError::Spec(e) = &e {
                    sarif.add_failure(&path.display().to_string(), e);
                }
                bad_input = true;
            }
        }
    }
    let out = match format {
        CheckFormat::Text => {
            let mut text = reports
                .iter()
                .map(|r| render_text_coloured(r, colour))
                .collect::<Vec<_>>()
                .join("\n");
            if reports.len() > 1 {
                text += &summary_line(&reports);
            }
            text
        }
        CheckFormat::Json if reports.len() == 1 => reports[0].to_json().map_err(json_error)?,
        CheckFormat::Json => ctbt::report::reports_json(&reports).map_err(json_error)?,
        CheckFormat::Sarif => sarif.to_json().map_err(json_error)?,
        CheckFormat::Html => ctbt::report::render_html(&reports, &pictures),
    };
    // A report missing a spec that could not be read must not replace a
    // complete one: `-o` is left untouched on bad input (SARIF excepted:
    // it reports unreadable specs as tool notifications).
    match &common.output {
        Some(path) if bad_input && format != CheckFormat::Sarif => {
            eprintln!(
                "error: {} not written: a spec could not be read (see above)",
                path.display()
            );
        }
        _ => emit(common, &out)?,
    }
    Ok(if bad_input {
        2
    } else if reports.iter().all(|r| r.passes(gate)) {
        0
    } else {
        1
    })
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
        eprintln!("error: SOUNDNESS BUG: {} simulated transition(s) that the derived prepares graph excludes (see the report); please report it", result.unexpected_transition_count);
    }
    if result.contradicted_assumption_count > 0 {
        eprintln!(
            "error: {} assumed exit time(s) contradicted by simulation (see the report)",
            result.contradicted_assumption_count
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
