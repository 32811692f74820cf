//! `ctbt import bt-cpp` and `ctbt export bt-cpp`: files → library → files.

use super::CliError;
use ctbt::import::{bt_cpp_limited, export_bt_cpp, Limits, Options, DEFAULT_MAX_NODES};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum ImportCommand {
    /// BehaviorTree.CPP v3/v4 XML → a ctbt spec (printed as JSON).
    #[command(
        name = "bt-cpp",
        after_help = "Examples:\n  ctbt import bt-cpp tree.xml --leaves leaves.json -o spec.json\n  ctbt import bt-cpp tree.xml --leaves leaves.json --treat-as-reactive\n\nThe leaves file is a spec without `tree`; each Action/Condition is matched to a leaf by its `name` attribute, else its ID. Exit codes: 0 imported, 2 bad input or a refused node."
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
    /// The leaves file: a spec without `tree`.
    #[arg(long, value_name = "LEAVES.json")]
    pub leaves: PathBuf,
    /// Read plain Sequence/Fallback as ReactiveSequence/ReactiveFallback
    /// (their memory between ticks is ignored; a warning says so).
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
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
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
    let leaves = read(&a.leaves)?;
    let opts = Options {
        treat_as_reactive: a.treat_as_reactive,
        copy_duplicate_leaves: a.copy_duplicate_leaves,
        leaves_file: Some(a.leaves.display().to_string()),
    };
    let limits = Limits {
        max_nodes: a.max_nodes,
    };
    let imported = bt_cpp_limited(&xml, &a.xml.display().to_string(), &leaves, &opts, limits)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    for w in &imported.warnings {
        eprintln!("{w}");
    }
    write(&a.output, &imported.spec)?;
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
