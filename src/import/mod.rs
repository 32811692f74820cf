//! BehaviorTree.CPP XML ↔ ctbt spec (CONTRACT.md "Import").
//!
//! [`bt_cpp`] reads a BehaviorTree.CPP v3 or v4 XML file and a *leaves file*
//! (a spec without `tree`) and returns the spec JSON with `tree` filled in.
//! [`export_bt_cpp`] goes the other way, writing BT.CPP v4 XML.
//!
//! Only nodes with a continuous-time meaning are accepted: `ReactiveSequence`,
//! `ReactiveFallback`, `Inverter`, `ForceSuccess`, `ForceFailure`,
//! `AlwaysSuccess`, `AlwaysFailure`, `SubTree` (inlined) and leaves. Plain
//! `Sequence`/`Fallback` keep memory between ticks and are refused unless
//! [`Options::treat_as_reactive`] is set (then mapped, with a warning). Every
//! other node is refused with its name, line and reason.
//!
//! Decisions:
//! - `AlwaysSuccess`/`AlwaysFailure` become the leaf of that name (by `name`,
//!   else ID) if the leaves file has one; otherwise a condition leaf
//!   `true`/`false` is synthesised (named `AlwaysSuccess`, `AlwaysSuccess_2`,
//!   … so each vertex stays a distinct leaf) and a warning says so.
//! - A leaf used twice is refused (a spec's tree vertices are distinct
//!   leaves): give the XML nodes distinct `name` attributes and the leaves
//!   file one leaf per name, or set [`Options::copy_duplicate_leaves`] to
//!   copy the leaf's definition as `leaf_2`, `leaf_3`, … (with a warning).
//! - A leaves file that already has a `tree` gets it replaced, with a warning
//!   (so a full spec works as a leaves file, e.g. for a round trip).

mod assemble;
mod btcpp;
mod export;
mod scaffold;
mod script;
mod xml;

pub use assemble::{bt_cpp_limited, bt_cpp_with};
pub use btcpp::{
    check_structure, Imported, LeafUse, Limits, Options, Walked, DEFAULT_MAX_NODES, MAX_PROBLEMS,
};
pub use export::export_bt_cpp;
pub use scaffold::{scaffold, Scaffold, PLACEHOLDER};
pub use xml::{tolerant_text, MAX_XML_DEPTH};

use std::fmt;

/// What went wrong, for callers that sort failures (the corpus test does).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The XML is not well-formed.
    Xml,
    /// Well-formed XML that is not a BehaviorTree.CPP file ctbt can read
    /// (no `<root>`, missing `ID`, a missing subtree, an `<include>`, …).
    Structure,
    /// Plain `Sequence`/`Fallback` (memory between ticks).
    Memory,
    /// A node with no continuous-time meaning (retry, parallel, …).
    Unsupported,
    /// A SubTree that includes itself.
    Cycle,
    /// A leaf not in the leaves file.
    UnknownLeaf,
    /// A leaf used at two vertices.
    DuplicateLeaf,
    /// The leaves file (or the resulting spec) is not a valid spec.
    Spec,
    /// The tree exceeds a documented limit (nesting depth, or nodes once
    /// SubTrees are inlined; docs/limits.md).
    Limit,
}

/// A refusal: file, 1-based line and column, message and a suggested fix.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportError {
    pub kind: ErrorKind,
    pub file: String,
    pub line: u32,
    pub column: u32,
    pub message: String,
    pub help: Option<String>,
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}:{}:{}: error: {}",
            self.file, self.line, self.column, self.message
        )?;
        if let Some(h) = &self.help {
            writeln!(f, "  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ImportError {}

/// Every problem an import found, in the order met (XML file first, then
/// the leaves file); never empty.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportErrors(pub Vec<ImportError>);

impl std::ops::Deref for ImportErrors {
    type Target = [ImportError];
    fn deref(&self) -> &[ImportError] {
        &self.0
    }
}

impl fmt::Display for ImportErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for e in &self.0 {
            write!(f, "{e}")?;
        }
        let n = self.0.len();
        if n >= MAX_PROBLEMS {
            writeln!(f, "stopped after {n} problems; fix these and run again")?;
        } else if n > 1 {
            writeln!(f, "{n} problems")?;
        }
        Ok(())
    }
}

impl std::error::Error for ImportErrors {}

impl From<ImportError> for ImportErrors {
    fn from(e: ImportError) -> Self {
        ImportErrors(vec![e])
    }
}

/// A note about an accepted import (e.g. a plain Sequence mapped as reactive).
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    pub file: String,
    pub line: u32,
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: warning: {}", self.file, self.line, self.message)
    }
}

/// Imports BehaviorTree.CPP XML with default [`Options`]; returns the spec
/// JSON (the leaves file with `tree` inserted). Warnings are dropped: use
/// [`bt_cpp_with`] to see them.
pub fn bt_cpp(xml: &str, file: &str, leaves: &str) -> Result<String, ImportErrors> {
    bt_cpp_with(xml, file, leaves, &Options::default()).map(|i| i.spec)
}
