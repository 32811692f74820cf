//! The report: a compatibility promise (CONTRACT.md "Report"), kept apart
//! from the internal check types so those can change freely.
//!
//! Invariant: only `report` knows the report JSON and the text layout.

pub(crate) mod evidence;
mod graph;
mod graph_svg;
mod html;
mod points;
mod regions;
pub(crate) mod rows;
mod sarif;
pub(crate) mod simulation;
mod text;

use crate::checks::{Analysis, Check, CheckKind, Engine, Severity, Verdict};
use crate::design::Design;
use crate::knob::Knob;
use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::Serialize;

pub use evidence::{
    ContradictedAssumption, ContradictedLeaf, Evidence, LeafExitTimes, UnexpectedTransition,
};
pub use graph::{longest_chain, prepares_graph, tree_graph, GraphNode, GraphReport};
pub use html::{html_pictures, render_html, HtmlPictures};
pub use points::PointReport;
pub use regions::{NodeRegions, RegionsReport};
pub use rows::{csv_field, stream, Column, NonFinite, RowFormat, RowWriter, StreamError, Streamed};
pub use sarif::{artifact_uri, SarifLog};
pub use simulation::{
    trajectories_csv, trajectories_csv_header, trajectory_rows, JsonStream, RepulsiveReport,
    RunReport, SimReport, SlidingReport, SummaryReport, TextReport, TransitionReport,
    UnexpectedReport,
};
pub use text::{render_text, render_text_coloured};

/// Report format version.
pub const REPORT_VERSION: u32 = 1;

/// The report of `ctbt check --format json` for one spec
/// (docs/report-format.md).
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct Report {
    /// Report format version (1).
    pub ctbt_report: u32,
    /// The spec's `name`.
    pub spec: String,
    /// The spec file (extension to v1).
    pub file: String,
    /// The overall verdict over the checks that count (error severity, or
    /// all with `--strict`): `proved`, `proved-with-assumptions`, `refuted`
    /// or `unknown` (docs/verdicts.md).
    pub verdict: OverallVerdict,
    /// Every tree node, in pre-order (root first, id 0).
    pub nodes: Vec<NodeReport>,
    /// P: the leaves whose operating region is non-empty, i.e. that can ever
    /// run, in tree order.
    pub active_leaves: Vec<String>,
    /// Every proof obligation with its verdict.
    pub checks: Vec<CheckReport>,
    /// The prepares graph derived from the dynamics; absent when it was not
    /// computed (see `not_run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prepares: Option<PreparesReport>,
    /// The bounds of Theorem 4 (N, t′, τ per leaf); absent when they were
    /// not computed (see `not_run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsReport>,
    /// Monte Carlo evidence (`ctbt check --simulate N`): never a proof.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evidence: Option<evidence::Evidence>,
    /// Contract checks this run did not decide (extension to v1; empty
    /// when every analysis ran).
    pub not_run: Vec<NotRun>,
    /// Solver queries made (extension to v1).
    pub queries: usize,
    /// Solver wall-clock time summed over queries, in ms (extension to v1).
    pub solver_millis: u64,
    /// Non-fatal findings about the spec itself (extension to v1).
    pub spec_warnings: Vec<String>,
}

/// One tree node.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct NodeReport {
    /// Pre-order number; the root is 0.
    pub id: usize,
    /// The leaf name, the composite's or decorator's `name`, or `<kind>#<id>`.
    pub name: String,
    /// `sequence`, `fallback`, `not`, `force_success`, `force_failure`,
    /// `action` or `condition`.
    pub kind: NodeType,
    /// The parent's id; null for the root.
    pub parent: Option<usize>,
    /// The children's ids, in order.
    pub children: Vec<usize>,
    /// True when the node's success can reach the root unchanged: no right
    /// uncle has a Sequence parent.
    pub success_pathway: bool,
    /// True when the node's failure can reach the root unchanged: no right
    /// uncle has a Fallback parent.
    pub failure_pathway: bool,
}

/// One proof obligation.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct CheckReport {
    /// The obligation, e.g. `leaf.partition` or `theorem4.invariance`
    /// (docs/verdicts.md lists them all).
    pub check: CheckKind,
    /// What it is about: leaf or node names (one, or two for a surface
    /// between two leaves' regions).
    pub subject: Vec<String>,
    /// `proved`, `refuted`, `unknown`, or `assumed` (`theorem4.exit_time`
    /// only).
    pub verdict: CheckVerdict,
    /// A state (value per state variable) where the obligation fails,
    /// certified over the reals; only on refuted checks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub witness: Option<IndexMap<String, f64>>,
    /// How the witness is certified over the reals: `point` (the condition
    /// holds at the printed state, by outward-rounded intervals), `box` (a
    /// real state where it holds lies within `witness_within` of the
    /// printed one) or `exact` (exact rational arithmetic at the printed
    /// state). Absent for simulation evidence, which certifies nothing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub witness_certified: Option<WitnessCertified>,
    /// With `witness_certified: box`: the box's half-width per coordinate,
    /// relative to max(1, |x|).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub witness_within: Option<f64>,
    /// What was shown, or why it failed, or why it is unknown.
    pub detail: String,
    /// `error` (fails the gate when refuted or unknown) or `warning`
    /// (fails it only with `--strict`).
    pub severity: Severity,
    /// What decided it: `z3` (a solver query, or the abstraction's moves
    /// that z3 decided), `intervals` (interval propagation before z3),
    /// `exact` (exact rational arithmetic: affine queries on a line or at a
    /// point, swept cell by cell, no z3),
    /// `graph` (a cycle search of the prepares graph), `syntax` (the terms
    /// alone), `spec` (an exit time the spec assumes) or `simulation`
    /// (evidence that refuted an assumption).
    pub engine: Engine,
    /// Wall-clock time spent on this check, in milliseconds.
    pub millis: u64,
}

/// The prepares graph: which leaf can hand over to which.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct PreparesReport {
    /// [from, to]: the closed loop of `from` can move the state into the
    /// operating region of `to`.
    pub edges: Vec<[String; 2]>,
    /// The graph has no cycle; null when undecided.
    pub acyclic: Option<bool>,
    /// Every leaf without outgoing edges (a sink) lies in the root's success
    /// region S_0; null when undecided.
    pub sinks_in_success: Option<bool>,
    /// The spec's `prepares` order agrees with the derived graph; null when
    /// undecided (and when acyclicity is undecided).
    pub claimed_order_holds: Option<bool>,
    /// `claimed`, `derived` or `tree-order` (extension to v1).
    pub order: String,
    /// False when the abstraction is incomplete (some moves undecided, e.g.
    /// on a timeout): `edges` are only those found, and `acyclic`,
    /// `sinks_in_success` and `claimed_order_holds` are null unless a
    /// witnessed fact decides them (extension to v1).
    pub edges_complete: bool,
}

/// The bounds of Theorem 4.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct BoundsReport {
    /// The largest number of leaves on a chain of the prepares order: at
    /// most N − 1 switches of the active leaf before success.
    #[serde(rename = "N")]
    pub n: usize,
    /// t′, an upper bound on the time to reach S_0: the largest sum of τ over
    /// a chain. Written as a number at least the computed (upward rounded)
    /// value; null when unknown.
    pub t_prime: Option<f64>,
    /// `proved` (every premise and τ proved), `assumed` (some τ assumed) or
    /// `unknown`.
    pub t_prime_verdict: BoundSource,
    /// The exit time τ of every active leaf.
    pub tau: IndexMap<String, TauReport>,
    /// N and t′ for runs in which each leaf acts first (chains that start there).
    pub per_leaf: IndexMap<String, LeafBounds>,
}

/// One leaf's exit time τ.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct TauReport {
    /// An upper bound in seconds, rounded upward; null when unknown.
    pub value: Option<f64>,
    /// `proved`, `assumed` or `unknown`.
    pub source: BoundSource,
}

/// N and t′ for runs in which one leaf acts first.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct LeafBounds {
    /// The most leaves on a chain that starts at this leaf.
    #[serde(rename = "N")]
    pub n: usize,
    /// The largest Σ τ over those chains (upper bound); null when unknown.
    pub t_prime: Option<f64>,
}

/// A contract check that was not decided because its premises failed.
#[derive(Serialize, Debug, Clone, JsonSchema)]
pub struct NotRun {
    /// The check's name.
    pub check: CheckKind,
    /// Why it was not run.
    pub reason: String,
}

/// The overall verdict of a report (docs/verdicts.md): `proved`,
/// `proved-with-assumptions`, `refuted` or `unknown`.
#[derive(Serialize, Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum OverallVerdict {
    Proved,
    ProvedWithAssumptions,
    Refuted,
    Unknown,
}

/// The verdict of one check: `proved`, `refuted`, `unknown`, or `assumed`
/// (`theorem4.exit_time` only).
#[derive(Serialize, Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum CheckVerdict {
    Proved,
    Refuted,
    Unknown,
    Assumed,
}

/// How a witness is certified over the reals (see `CheckReport`).
#[derive(Serialize, Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum WitnessCertified {
    Point,
    Box,
    Exact,
}

/// The report's provenance fields of a check's witness.
fn provenance(c: &Check) -> (Option<WitnessCertified>, Option<f64>) {
    use crate::checks::Provenance;
    match c.provenance.filter(|_| c.witness.is_some()) {
        None => (None, None),
        Some(Provenance::Point) => (Some(WitnessCertified::Point), None),
        Some(Provenance::Box(delta)) => (Some(WitnessCertified::Box), Some(delta)),
        Some(Provenance::Exact) => (Some(WitnessCertified::Exact), None),
    }
}

/// How a bound is known: `proved`, `assumed` or `unknown`.
#[derive(Serialize, Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum BoundSource {
    Proved,
    Assumed,
    Unknown,
}

/// What a node is: a composite, a decorator or a leaf (`leaf` only in the
/// prepares graph, whose nodes are the leaves that run).
#[derive(Serialize, Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NodeType {
    Sequence,
    Fallback,
    Not,
    ForceSuccess,
    ForceFailure,
    Action,
    Condition,
    Leaf,
}

impl NodeType {
    pub fn name(self) -> &'static str {
        match self {
            NodeType::Sequence => "sequence",
            NodeType::Fallback => "fallback",
            NodeType::Not => "not",
            NodeType::ForceSuccess => "force_success",
            NodeType::ForceFailure => "force_failure",
            NodeType::Action => "action",
            NodeType::Condition => "condition",
            NodeType::Leaf => "leaf",
        }
    }
}

impl From<crate::tree::NodeKind> for NodeType {
    fn from(kind: crate::tree::NodeKind) -> NodeType {
        use crate::spec::{CompositeKind, DecoratorKind, LeafKind};
        use crate::tree::NodeKind;
        match kind {
            NodeKind::Composite(CompositeKind::Sequence) => NodeType::Sequence,
            NodeKind::Composite(CompositeKind::Fallback) => NodeType::Fallback,
            NodeKind::Decorator(DecoratorKind::Not) => NodeType::Not,
            NodeKind::Decorator(DecoratorKind::ForceSuccess) => NodeType::ForceSuccess,
            NodeKind::Decorator(DecoratorKind::ForceFailure) => NodeType::ForceFailure,
            NodeKind::Leaf(_, LeafKind::Action) => NodeType::Action,
            NodeKind::Leaf(_, LeafKind::Condition) => NodeType::Condition,
        }
    }
}

impl OverallVerdict {
    pub fn name(self) -> &'static str {
        match self {
            OverallVerdict::Proved => "proved",
            OverallVerdict::ProvedWithAssumptions => "proved-with-assumptions",
            OverallVerdict::Refuted => "refuted",
            OverallVerdict::Unknown => "unknown",
        }
    }
}

impl From<Verdict> for CheckVerdict {
    fn from(v: Verdict) -> CheckVerdict {
        match v {
            Verdict::Proved => CheckVerdict::Proved,
            Verdict::Refuted => CheckVerdict::Refuted,
            Verdict::Unknown => CheckVerdict::Unknown,
            Verdict::Assumed => CheckVerdict::Assumed,
        }
    }
}

impl CheckVerdict {
    pub fn name(self) -> &'static str {
        Verdict::from(self).name()
    }
}

impl From<CheckVerdict> for Verdict {
    fn from(v: CheckVerdict) -> Verdict {
        match v {
            CheckVerdict::Proved => Verdict::Proved,
            CheckVerdict::Refuted => Verdict::Refuted,
            CheckVerdict::Unknown => Verdict::Unknown,
            CheckVerdict::Assumed => Verdict::Assumed,
        }
    }
}

impl From<Verdict> for BoundSource {
    /// A bound is only proved or assumed; anything else leaves it unknown.
    fn from(v: Verdict) -> BoundSource {
        match v {
            Verdict::Proved => BoundSource::Proved,
            Verdict::Assumed => BoundSource::Assumed,
            _ => BoundSource::Unknown,
        }
    }
}

impl BoundSource {
    pub fn name(self) -> &'static str {
        match self {
            BoundSource::Proved => "proved",
            BoundSource::Assumed => "assumed",
            BoundSource::Unknown => "unknown",
        }
    }
}

/// Display and comparison with the printed names, for text and for
/// library users who compare with strings (`report.verdict == "proved"`).
macro_rules! named {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.pad(self.name())
            }
        }
        impl PartialEq<&str> for $t {
            fn eq(&self, other: &&str) -> bool {
                self.name() == *other
            }
        }
        impl PartialEq<str> for $t {
            fn eq(&self, other: &str) -> bool {
                self.name() == other
            }
        }
    )*};
}
named!(OverallVerdict, CheckVerdict, BoundSource, NodeType);

/// The internal names the report prints as strings: each serialises as its
/// `name()`, and its schema is the `enum` of every name (one list, in
/// `checks`).
macro_rules! string_enum {
    ($t:ty, $schema:literal, $description:expr) => {
        impl Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }
        impl JsonSchema for $t {
            fn schema_name() -> std::borrow::Cow<'static, str> {
                $schema.into()
            }
            fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
                let names: Vec<&str> = <$t>::ALL.iter().map(|k| k.name()).collect();
                schemars::json_schema!({ "description": $description, "type": "string", "enum": names })
            }
        }
    };
}
string_enum!(
    CheckKind,
    "CheckKind",
    "The proof obligation's id (docs/verdicts.md lists what each decides)."
);
string_enum!(
    Engine,
    "Engine",
    "What decided the verdict (for an unknown, what was deciding it when it stopped): `z3` (the solver), `intervals` (ctbt's interval arithmetic), `exact` (exact rational arithmetic, the line sweep), `graph` (the prepares graph), `syntax` (the terms alone), `spec` (taken from the spec) or `simulation` (evidence refuting an assumption)."
);
string_enum!(
    Severity,
    "Severity",
    format!(
        "`error` fails the gate when not proved; `warning` only with `{}`.",
        Knob::Strict
    )
);

/// How the gate treats unknowns and warnings.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gate {
    /// Every obligation must be proved, warnings included.
    pub strict: bool,
    /// Unknown verdicts do not fail the gate.
    pub allow_unknown: bool,
}

/// The overall verdict over the checks that count.
pub fn overall(checks: &[Check], strict: bool) -> OverallVerdict {
    let counted = || {
        checks
            .iter()
            .filter(|c| strict || c.severity() == Severity::Error)
    };
    if counted().any(|c| c.verdict == Verdict::Refuted) {
        OverallVerdict::Refuted
    } else if counted().any(|c| c.verdict == Verdict::Unknown) {
        OverallVerdict::Unknown
    } else if counted().any(|c| c.verdict == Verdict::Assumed) {
        OverallVerdict::ProvedWithAssumptions
    } else {
        OverallVerdict::Proved
    }
}

impl Report {
    pub fn new(design: &Design, analysis: &Analysis, gate: Gate) -> Report {
        let tree = &design.tree;
        let nodes = (0..tree.len())
            .map(|i| {
                let n = tree.node(i);
                NodeReport {
                    id: i,
                    name: n.name.clone(),
                    kind: n.kind.into(),
                    parent: n.parent,
                    children: n.children.clone(),
                    success_pathway: tree.success_pathway(i),
                    failure_pathway: tree.failure_pathway(i),
                }
            })
            .collect();
        let names = design.model.state_names();
        let checks = analysis
            .checks
            .iter()
            .map(|c| CheckReport {
                check: c.name,
                subject: c.subject.clone(),
                verdict: c.verdict.into(),
                witness: c.witness.as_ref().map(|w| {
                    names
                        .iter()
                        .map(|n| n.to_string())
                        .zip(w.iter().copied())
                        .collect()
                }),
                witness_certified: provenance(c).0,
                witness_within: provenance(c).1,
                detail: c.detail.clone(),
                severity: c.severity(),
                engine: c.engine,
                millis: c.millis,
            })
            .collect();
        Report {
            ctbt_report: REPORT_VERSION,
            spec: design.model.name.clone(),
            file: design.model.file.clone(),
            verdict: overall(&analysis.checks, gate.strict),
            nodes,
            active_leaves: analysis
                .active_leaves
                .iter()
                .map(|&k| design.model.leaves[k].name.clone())
                .collect(),
            checks,
            prepares: analysis
                .prepares
                .as_ref()
                .map(|p| prepares_report(design, p, analysis.abstraction_incomplete.is_none())),
            bounds: analysis
                .bounds
                .as_ref()
                .map(|b| bounds_report(design, analysis, b)),
            evidence: None,
            not_run: analysis
                .not_run
                .iter()
                .map(|(check, reason)| NotRun {
                    check: *check,
                    reason: reason.clone(),
                })
                .collect(),
            queries: analysis.queries,
            solver_millis: analysis.solver_millis,
            spec_warnings: design
                .model
                .warnings
                .iter()
                .map(|w| format!("{}: {}", w.path, w.message))
                .collect(),
        }
    }

    /// The report with Monte Carlo evidence (`ctbt check --simulate N`).
    pub fn with_evidence(mut self, evidence: Option<&crate::sim::evidence::Evidence>) -> Report {
        self.evidence = evidence.map(evidence::Evidence::from);
        self
    }

    /// True if the gate passes (exit code 0). Evidence that contradicts the
    /// analysis (a transition the prepares graph excludes, an exit time
    /// above an assumed τ) fails it whatever the verdict.
    pub fn passes(&self, gate: Gate) -> bool {
        if let Some(e) = &self.evidence {
            if e.unexpected_transition_count > 0 || e.contradicted_assumption_count > 0 {
                return false;
            }
        }
        match self.verdict {
            OverallVerdict::Proved | OverallVerdict::ProvedWithAssumptions => true,
            OverallVerdict::Unknown => gate.allow_unknown,
            OverallVerdict::Refuted => false,
        }
    }

    /// The report as pretty JSON, with a final newline.
    pub fn to_json(&self) -> Result<String, JsonError> {
        pretty(self)
    }
}

fn prepares_report(
    design: &Design,
    p: &crate::checks::PreparesResult,
    complete: bool,
) -> PreparesReport {
    let name = |k: usize| design.model.leaves[k].name.clone();
    PreparesReport {
        edges: p
            .graph
            .edges
            .iter()
            .map(|e| [name(e.from), name(e.to)])
            .collect(),
        acyclic: p.acyclic,
        sinks_in_success: p.sinks_in_success,
        claimed_order_holds: p.claimed_order_holds,
        order: match p.order_source {
            crate::checks::OrderSource::Claimed => "claimed",
            crate::checks::OrderSource::Derived => "derived",
            crate::checks::OrderSource::TreeOrder => "tree-order",
        }
        .into(),
        edges_complete: complete,
    }
}

fn bounds_report(design: &Design, analysis: &Analysis, b: &crate::checks::Bounds) -> BoundsReport {
    let name = |k: usize| design.model.leaves[k].name.clone();
    let upper = |t: Option<f64>| t.map(crate::checks::upward::printable_upper);
    BoundsReport {
        n: b.n,
        t_prime: upper(b.t_prime),
        t_prime_verdict: b.t_prime_verdict.into(),
        tau: analysis
            .active_leaves
            .iter()
            .map(|&k| {
                (
                    name(k),
                    TauReport {
                        value: upper(analysis.tau[k].0),
                        source: analysis.tau[k].1.into(),
                    },
                )
            })
            .collect(),
        per_leaf: b
            .per_leaf
            .iter()
            .map(|c| {
                (
                    name(c.leaf),
                    LeafBounds {
                        n: c.n,
                        t_prime: upper(c.t_prime),
                    },
                )
            })
            .collect(),
    }
}

impl GraphReport {
    /// The graph as pretty JSON, with a final newline (here, not in
    /// `graph.rs`: every JSON document goes through `pretty`).
    pub fn to_json(&self) -> Result<String, JsonError> {
        pretty(self)
    }
}

impl RegionsReport {
    /// The regions as pretty JSON, with a final newline.
    pub fn to_json(&self) -> Result<String, JsonError> {
        pretty(self)
    }
}

/// Several reports (`ctbt check A B --format json`): an array, with a
/// final newline.
pub fn reports_json(reports: &[Report]) -> Result<String, JsonError> {
    pretty(reports)
}

/// The JSON Schema of the spec format (`ctbt schema spec`).
pub fn spec_schema() -> Result<String, JsonError> {
    let mut schema = schemars::schema_for!(crate::spec::raw::RawSpec);
    describe_variant_keys(&mut schema);
    pretty(&schema)
}

/// An exit time is `{"assume": τ}`, `{"progress": …}` or `{"decay": …}`:
/// schemars puts each variant's doc on the one-key object, so an editor
/// hovering the key shows nothing. The key gets the variant's description.
fn describe_variant_keys(schema: &mut schemars::Schema) {
    let variants = schema
        .pointer_mut("/$defs/RawExitTime/oneOf")
        .and_then(|v| v.as_array_mut());
    for variant in variants.into_iter().flatten() {
        let Some(description) = variant.get("description").cloned() else {
            continue;
        };
        let keys = variant
            .get_mut("properties")
            .and_then(|p| p.as_object_mut());
        for key in keys.into_iter().flat_map(|k| k.values_mut()) {
            if let Some(key) = key.as_object_mut() {
                key.entry("description")
                    .or_insert_with(|| description.clone());
            }
        }
    }
}

/// The JSON Schema of `ctbt check --format json` (`ctbt schema report`):
/// one report object for one spec, an array of them for several (so the
/// root is a `oneOf`, with the object under `$defs/Report`).
pub fn report_schema() -> Result<String, JsonError> {
    use serde_json::{json, Map, Value};
    let mut report = match schemars::schema_for!(Report).to_value() {
        Value::Object(o) => o,
        _ => Map::new(),
    };
    let mut defs = match report.remove("$defs") {
        Some(Value::Object(d)) => d,
        _ => Map::new(),
    };
    let dialect = report.remove("$schema");
    report.remove("title");
    defs.insert("Report".into(), Value::Object(report));
    let mut root = Map::new();
    if let Some(dialect) = dialect {
        root.insert("$schema".into(), dialect);
    }
    root.insert("title".into(), json!("Report"));
    root.insert(
        "description".into(),
        json!(format!("The report of `ctbt check {} json` (docs/report-format.md): one object for one spec, an array of them, in the order given, for several.", Knob::Format)),
    );
    root.insert(
        "oneOf".into(),
        json!([
            {"$ref": "#/$defs/Report"},
            {
                "description": format!("Several specs (`ctbt check A B {} json`): one report per spec that could be read, in the order given.", Knob::Format),
                "type": "array",
                "items": {"$ref": "#/$defs/Report"}
            }
        ]),
    );
    root.insert("$defs".into(), Value::Object(defs));
    pretty(&schemars::Schema::from(root))
}

/// A document that could not be serialised: the CLI says so and exits 2
/// instead of writing an empty or partial document.
#[derive(Debug, thiserror::Error)]
#[error("error: cannot write the {what} as JSON: {source}")]
pub struct JsonError {
    what: &'static str,
    source: serde_json::Error,
}

/// What a serialised value is called in an error message.
trait Document: Serialize {
    const WHAT: &'static str;
}

impl Document for Report {
    const WHAT: &'static str = "report";
}
impl Document for [Report] {
    const WHAT: &'static str = "reports";
}
impl Document for schemars::Schema {
    const WHAT: &'static str = "schema";
}
impl Document for GraphReport {
    const WHAT: &'static str = "graph";
}
impl Document for RegionsReport {
    const WHAT: &'static str = "regions report";
}
impl Document for serde_json::Value {
    const WHAT: &'static str = "SARIF log";
}
impl Document for simulation::RunReport {
    const WHAT: &'static str = "simulated run";
}
impl Document for simulation::SummaryReport {
    const WHAT: &'static str = "simulation summary";
}
impl Document for simulation::SimReport {
    const WHAT: &'static str = "simulation report";
}

/// Pretty JSON with a final newline: the one serialiser of every report.
fn pretty<T: Document + ?Sized>(value: &T) -> Result<String, JsonError> {
    serde_json::to_string_pretty(value)
        .map(|text| text + "\n")
        .map_err(|source| JsonError {
            what: T::WHAT,
            source,
        })
}

/// Pretty JSON without the final newline (pieces of a streamed document).
fn pretty_piece<T: Document + ?Sized>(value: &T) -> Result<String, JsonError> {
    pretty(value).map(|mut text| {
        text.pop();
        text
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value serde cannot write (a map with non-string keys would do the
    /// same): the error names the document instead of yielding "".
    struct Unwritable;

    impl Serialize for Unwritable {
        fn serialize<S: serde::Serializer>(&self, _: S) -> Result<S::Ok, S::Error> {
            Err(serde::ser::Error::custom("no JSON form"))
        }
    }

    impl Document for Unwritable {
        const WHAT: &'static str = "test document";
    }

    #[test]
    fn a_serialisation_failure_is_an_error_that_names_the_document() {
        let e = pretty(&Unwritable).expect_err("must fail");
        assert_eq!(
            e.to_string(),
            "error: cannot write the test document as JSON: no JSON form"
        );
        assert!(pretty_piece(&Unwritable).is_err());
    }

    #[test]
    fn documents_end_in_one_newline_and_pieces_in_none() {
        let v = serde_json::json!({"a": [1, 2]});
        assert_eq!(
            pretty(&v).unwrap(),
            "{\n  \"a\": [\n    1,\n    2\n  ]\n}\n"
        );
        assert_eq!(
            pretty_piece(&v).unwrap(),
            "{\n  \"a\": [\n    1,\n    2\n  ]\n}"
        );
    }
}
