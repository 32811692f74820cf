//! `ctbt import bt-cpp` and `ctbt export bt-cpp`: files → library → files.

use super::CliError;
use ctbt::import::{
    bt_cpp_limited, check_structure, export_bt_cpp, scaffold, Limits, Options, DEFAULT_MAX_NODES,
};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum ImportCommand {
    /// BehaviorTree.CPP v3/v4 XML → a ctbt spec (printed as JSON).
    #[command(
        name = "bt-cpp",
        after_help = "Examples:\n  ctbt import bt-cpp tree.xml --scaffold leaves.json\n  ctbt import bt-cpp tree.xml --leaves leaves.json -o spec.json\n  ctbt import bt-cpp nav2.xml --leaves leaves.json --treat-as-reactive\n\nThe leaves file is a spec without `tree`; each Action/Condition is matched to a leaf by its `name` attribute, else its ID. --scaffold writes one with every leaf of the tree and TODO placeholders to fill. Every problem of the files is listed in one run, each at its line:column. v4 preconditions (_failureIf, _successIf, _skipIf, _while) are translated into conditions and fallbacks; see docs/import.md. Exit codes: 0 imported (or scaffold written), 2 bad input or a refused node (nothing written)."
    )]
    BtCpp(ImportArgs),
}

#[derive(clap::Subcommand, Debug)]
pub enum ExportCommand {
    /// A ctbt spec's tree → BehaviorTree.CPP v4 XML.
    #[command(
        name = "bt-cpp",
        after_help = "Example:\n  ctbt export bt-cpp specs/thermostat.json -o thermostat.xml"
    )]
    BtCpp(ExportArgs),
}

#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    #[arg(value_name = "FILE.xml")]
    pub xml: PathBuf,
    /// The leaves file: a spec without `tree` (start one with --scaffold).
    #[arg(
        long,
        value_name = "LEAVES.json",
        required_unless_present = "scaffold",
        conflicts_with = "scaffold"
    )]
    pub leaves: Option<PathBuf>,
    /// Write a leaves file with every leaf of the tree (its ID, position and
    /// ports in the placeholder text) and TODO placeholders to fill, instead
    /// of importing. Refused if the file exists, unless --force.
    #[arg(long, value_name = "LEAVES.json")]
    pub scaffold: Option<PathBuf>,
    /// With --scaffold: overwrite an existing file.
    #[arg(long, requires = "scaffold")]
    pub force: bool,
    /// Read the nodes that keep memory between ticks by their reactive
    /// reading, with a warning each saying what is lost: plain and memory
    /// Sequence/Fallback, Nav2's PipelineSequence, RecoveryNode and
    /// RoundRobin, and _failureIf/_successIf/_skipIf on a node that can be
    /// running (docs/import.md).
    #[arg(long)]
    pub treat_as_reactive: bool,
    /// A leaf used twice becomes a copy `leaf_2` of its definition (with a
    /// warning) instead of a refusal.
    #[arg(long)]
    pub copy_duplicate_leaves: bool,
    /// Most nodes of the tree once SubTrees are inlined (each use of a
    /// SubTree copies it); a larger tree is refused (docs/limits.md).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_NODES)]
    pub max_nodes: usize,
    /// Write the spec to FILE instead of standard output.
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE",
        conflicts_with = "scaffold"
    )]
    pub output: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The spec file (docs/spec-format.md); `-` reads it from standard input.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// Write the XML to FILE instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

fn read(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|e| {
        CliError::Usage(format!(
            "{}: error: cannot read the file: {e}\n  help: check the path",
            path.display()
        ))
    })
}

fn write(output: &Option<PathBuf>, text: &str) -> Result<(), CliError> {
    super::output::emit_to(output.as_deref(), false, text)
}

pub fn import(c: &ImportCommand) -> Result<i32, CliError> {
    let ImportCommand::BtCpp(a) = c;
    if a.max_nodes == 0 {
        return Err(CliError::Usage(
            "error: --max-nodes 0: a tree has at least one node".into(),
        ));
    }
    let xml = read(&a.xml)?;
    let file = a.xml.display().to_string();
    let mut opts = Options {
        treat_as_reactive: a.treat_as_reactive,
        copy_duplicate_leaves: a.copy_duplicate_leaves,
        leaves_file: None,
    };
    let limits = Limits {
        max_nodes: a.max_nodes,
    };
    if let Some(target) = &a.scaffold {
        return write_scaffold(&xml, &file, target, a.force, &opts, limits);
    }
    let Some(leaves_path) = &a.leaves else {
        return Err(CliError::Usage(
            "error: give --leaves LEAVES.json or --scaffold LEAVES.json".into(),
        ));
    };
    opts.leaves_file = Some(leaves_path.display().to_string());
    let leaves = match read(leaves_path) {
        Ok(text) => text,
        // Without a leaves file, still list the XML's own problems.
        Err(e) => return Err(structure_then(&xml, &file, &opts, limits, e)),
    };
    let imported = bt_cpp_limited(&xml, &file, &leaves, &opts, limits)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    print_warnings(&imported.warnings);
    write(&a.output, &imported.spec)?;
    Ok(0)
}

/// The structure check's problems (if any) followed by `e`.
fn structure_then(xml: &str, file: &str, opts: &Options, limits: Limits, e: CliError) -> CliError {
    let CliError::Usage(read_error) = e else {
        return e;
    };
    let mut text = check_structure(xml, file, opts, limits)
        .err()
        .map_or_else(String::new, |p| p.to_string());
    text.push_str(&read_error);
    text.push_str(" (write one with --scaffold LEAVES.json)");
    CliError::Usage(text.trim_end().to_string())
}

fn write_scaffold(
    xml: &str,
    file: &str,
    target: &Path,
    force: bool,
    opts: &Options,
    limits: Limits,
) -> Result<i32, CliError> {
    if target.exists() && !force {
        return Err(CliError::Usage(format!(
            "{}: error: the file exists; a scaffold would overwrite what was filled in\n  help: give another name, or pass --force to overwrite it",
            target.display()
        )));
    }
    let s = scaffold(xml, file, opts, limits).map_err(|e| {
        CliError::Usage(format!(
            "{e}no scaffold written: fix the problems above (or pass the flags they name) and run again"
        ))
    })?;
    print_warnings(&s.warnings);
    super::output::write_atomic(target, s.text.as_bytes())?;
    say!(
        "wrote {} with {} leaves: replace every \"TODO\" value, then run `ctbt import bt-cpp {file} --leaves {}`",
        target.display(),
        s.leaves,
        target.display()
    );
    Ok(0)
}

pub fn export(c: &ExportCommand) -> Result<i32, CliError> {
    let ExportCommand::BtCpp(a) = c;
    let spec = read(&a.spec)?;
    let xml = export_bt_cpp(&spec, &a.spec.display().to_string())
        .map_err(|e| CliError::Usage(e.to_string()))?;
    write(&a.output, &xml)?;
    Ok(0)
}

/// Warnings printed in full before the rest are counted: an XML with tens
/// of thousands of stateful nodes would otherwise bury the result.
const MAX_PRINTED_WARNINGS: usize = 100;

/// The first [`MAX_PRINTED_WARNINGS`] warnings, then how many more.
fn print_warnings(warnings: &[impl std::fmt::Display]) {
    for w in warnings.iter().take(MAX_PRINTED_WARNINGS) {
        say!("{w}");
    }
    if warnings.len() > MAX_PRINTED_WARNINGS {
        say!(
            "warning: {} more warnings like these, not printed",
            warnings.len() - MAX_PRINTED_WARNINGS
        );
    }
}
