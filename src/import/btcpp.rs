//! BehaviorTree.CPP v3/v4 XML → ctbt spec `tree`: one walk over the XML
//! that records every problem (not just the first), against a leaves file
//! or — for `--scaffold` and for a structure check before a leaves file
//! exists — against none, collecting the leaves it meets instead.

use super::xml::{self, Tolerant};
use super::{script, ErrorKind, ImportError, ImportErrors, Warning};
use crate::knob::Knob;
use crate::spec::raw::{RawLeaf, RawNode};
use crate::spec::MAX_TREE_DEPTH;
use crate::spec::{CompositeKind, DecoratorKind, LeavesFile};
use roxmltree::{Document, Node};
use std::collections::{HashMap, HashSet};

/// Import settings.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Read the nodes that keep memory between ticks (plain and memory
    /// `Sequence`/`Fallback`, Nav2's `PipelineSequence`, `RecoveryNode`,
    /// `RoundRobin`, and `_failureIf`/`_successIf`/`_skipIf` on a node that
    /// can be running) by their reactive reading (docs/import.md), with a
    /// warning each, instead of refusing them.
    pub treat_as_reactive: bool,
    /// A leaf used at a second vertex becomes a copy of its definition named
    /// `leaf_2`, `leaf_3`, … (with a warning) instead of being refused.
    pub copy_duplicate_leaves: bool,
    /// How to name the leaves file in diagnostics (default `leaves`).
    pub leaves_file: Option<String>,
}

/// Bounds on the work an import may do (docs/limits.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most nodes of the tree once every SubTree is inlined (a SubTree used
    /// k times is copied k times, so a small file can describe a huge tree).
    pub max_nodes: usize,
}

/// Default [`Limits::max_nodes`]; `ctbt import bt-cpp --max-nodes N` raises it.
pub const DEFAULT_MAX_NODES: usize = 100_000;

/// Most problems listed for one file; past it the walk stops.
pub const MAX_PROBLEMS: usize = 200;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

/// A successful import.
#[derive(Clone, Debug)]
pub struct Imported {
    /// Pretty spec JSON, accepted by [`crate::spec::parse_str`].
    pub spec: String,
    pub warnings: Vec<Warning>,
}

/// A leaf the walk met (for the scaffold), in order of first use.
#[derive(Clone, Debug, PartialEq)]
pub struct LeafUse {
    /// The leaf's name in the spec: the `name` attribute, else the ID.
    pub name: String,
    pub id: String,
    /// The node as the XML writes it (`<heat>`, `<Action ID="Cooler">`).
    pub shown: String,
    /// Declared a `<Condition>` (never running) rather than an action.
    pub condition: bool,
    /// The node's other attributes (its ports), in document order.
    pub ports: Vec<(String, String)>,
    pub line: u32,
    pub column: u32,
}

/// The names every precondition and postcondition script mentions, in
/// order (the scaffold proposes them as states).
#[derive(Clone, Debug, Default)]
pub struct Walked {
    pub leaves: Vec<LeafUse>,
    pub script_names: Vec<String>,
    pub warnings: Vec<Warning>,
    /// The main tree's ID.
    pub main: String,
}

const CONTINUOUS: &str = "only ReactiveSequence, ReactiveFallback, Inverter, ForceSuccess, ForceFailure, AlwaysSuccess, AlwaysFailure, SubTree and leaves have a continuous-time meaning (docs/import.md)";

/// Why a known BT.CPP node has no continuous-time meaning.
fn refusal_reason(id: &str) -> Option<&'static str> {
    Some(match id {
        "RetryUntilSuccesful" | "RetryUntilSuccessful" | "Retry" | "Repeat" | "RepeatNode"
        | "RetryNode" => {
            "it counts attempts over discrete ticks; a continuous-time tree has no ticks to count"
        }
        "Timeout" | "Delay" | "TimeoutNode" | "DelayNode" => {
            "it depends on wall-clock time; a continuous-time tree's statuses are functions of the state only"
        }
        "Parallel" | "ParallelAll" | "ParallelNode" => {
            "it ticks several children at once with a success threshold; a continuous-time tree has exactly one active leaf"
        }
        "KeepRunningUntilFailure" | "RunOnce" | "Precondition" | "SingleTrigger"
        | "LoopDouble" | "LoopString" | "LoopInt" | "LoopBool" => {
            "its status depends on the history of ticks, not on the current state"
        }
        "Switch2" | "Switch3" | "Switch4" | "Switch5" | "Switch6" | "Switch" | "IfThenElse"
        | "WhileDoElse" | "ManualSelector" | "BlackboardCheckInt" | "BlackboardCheckDouble"
        | "BlackboardCheckString" | "BlackboardCheckBool" => {
            "it branches on blackboard values or with memory; ctbt has no blackboard"
        }
        "DistanceController" | "SpeedController" | "GoalUpdater" | "PathLongerOnApproach" => {
            "this Nav2 node decides from odometry, goals or tick counts kept between ticks, not from the current state"
        }
        _ => return None,
    })
}

/// A node that keeps memory between ticks and has a reactive reading
/// under `--treat-as-reactive` (docs/import.md "Memory nodes").
struct MemoryNode {
    /// The reactive composite it is read as (unused for `RateController`,
    /// which its child replaces).
    kind: CompositeKind,
    reading: &'static str,
    what: &'static str,
    lost: &'static str,
}

fn memory_node(id: &str) -> Option<MemoryNode> {
    const SEQ_LOST: &str = "the resumption of a running child without re-checking the earlier ones";
    Some(match id {
        "SequenceStar" | "SequenceWithMemory" => MemoryNode {
            kind: CompositeKind::Sequence,
            reading: "ReactiveSequence",
            what: "it resumes at the child that was running or failed",
            lost: SEQ_LOST,
        },
        "FallbackStar" | "FallbackWithMemory" => MemoryNode {
            kind: CompositeKind::Fallback,
            reading: "ReactiveFallback",
            what: "it resumes at the child that was running",
            lost: SEQ_LOST,
        },
        "PipelineSequence" => MemoryNode {
            kind: CompositeKind::Sequence,
            reading: "ReactiveSequence",
            what: "it keeps ticking an earlier RUNNING child together with the later children it has reached",
            lost: "the concurrency: where an earlier child is running, it is the only active one and the later children are halted",
        },
        "RoundRobin" => MemoryNode {
            kind: CompositeKind::Fallback,
            reading: "ReactiveFallback",
            what: "each tick starts at the child after the one that last succeeded",
            lost: "the rotation: every instant starts at the first child",
        },
        "RateController" => MemoryNode {
            kind: CompositeKind::Sequence,
            reading: "its child, ticked at every instant",
            what: "after its child succeeds it returns RUNNING until 1/hz seconds have passed",
            lost: "the throttling: the child's status is passed on at every instant",
        },
        "RecoveryNode" => MemoryNode {
            kind: CompositeKind::Fallback,
            reading: "ReactiveFallback(first, ForceFailure(recovery))",
            what: "it counts recoveries up to number_of_retries and runs a recovery to its end without re-checking the first child",
            lost: "the retry bound (recoveries are unbounded) and the latching of a running recovery (the first child is re-checked at every instant)",
        },
        _ => return None,
    })
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    Leaf,
    Control,
    Decorator,
    SubTree,
}

/// A converted node: its spec tree, where BT.CPP would return SKIPPED
/// (a ctbt boolean expression; `None` if never), and whether it can be
/// running.
struct Conv {
    value: RawNode,
    skip: Option<String>,
    can_run: bool,
}

/// The attributes the converter reads itself (not ports).
fn is_meta(attr: &str) -> bool {
    matches!(attr, "ID" | "name") || attr.starts_with('_')
}

const PRECONDITIONS: [&str; 4] = ["_failureIf", "_successIf", "_skipIf", "_while"];
const POSTCONDITIONS: [&str; 4] = ["_onSuccess", "_onFailure", "_post", "_onHalted"];
/// The help of a decorator with other than one child.
const ONE_CHILD: &str = "a decorator takes exactly one child";
/// Underscore attributes that change nothing in a continuous-time tree.
const IGNORED: [&str; 4] = ["_autoremap", "_description", "_uid", "_fullpath"];

/// A synthesised precondition leaf: where it came from, for messages.
pub(super) struct Origin {
    pub line: u32,
    pub column: u32,
    /// What it stands for, for messages (`_successIf="…" of <Action ID="Open">`).
    pub what: String,
}

pub(super) struct Ctx<'a, 'i> {
    src: &'a Tolerant<'a>,
    limits: Limits,
    /// Nodes produced so far (SubTrees counted at every use).
    nodes: usize,
    next_suffix: HashMap<String, usize>,
    file: &'a str,
    opts: &'a Options,
    trees: HashMap<&'a str, Node<'a, 'i>>,
    tree_ids: Vec<String>,
    model: HashMap<String, Kind>,
    /// IDs declared `<Condition>` in TreeNodesModel.
    model_conditions: HashSet<String>,
    /// The leaves file's leaves; `None` for a structure check or scaffold.
    leaves: Option<&'a LeavesFile>,
    known: Vec<String>,
    /// Leaf name → line of first use.
    used: HashMap<String, u32>,
    /// Synthesised leaves: name → definition (`{"condition": …}`).
    synthesised: Vec<(String, RawLeaf)>,
    origins: HashMap<String, Origin>,
    copies: Vec<(String, String)>,
    /// Keys read by a script or a `{key}` port anywhere in the file.
    read_keys: HashSet<String>,
    /// States, params and defines of the leaves file.
    design_names: HashSet<String>,
    walked: Walked,
    errors: Vec<ImportError>,
    /// A limit was hit: stop walking.
    abort: bool,
}

impl<'a, 'i> Ctx<'a, 'i> {
    fn pos(&self, n: Node) -> (u32, u32) {
        self.src.pos(n.range().start)
    }

    /// `base` if free, else a fresh `base_k` (k ≥ 2) not in the leaves file
    /// and not used.
    fn fresh(&mut self, base: &str, allow_base: bool) -> String {
        let taken =
            |s: &Self, n: &str| s.leaves.is_some_and(|l| l.has_leaf(n)) || s.used.contains_key(n);
        if allow_base && !taken(self, base) {
            return base.to_string();
        }
        let k = *self.next_suffix.get(base).unwrap_or(&2);
        let mut k = k;
        loop {
            let name = format!("{base}_{k}");
            k += 1;
            if !taken(self, &name) {
                self.next_suffix.insert(base.to_string(), k);
                return name;
            }
        }
    }

    fn error(&mut self, n: Node, kind: ErrorKind, message: String, help: Option<String>) {
        let (line, column) = self.pos(n);
        if kind == ErrorKind::Limit {
            self.abort = true;
        }
        if self.errors.len() >= MAX_PROBLEMS {
            self.abort = true;
            return;
        }
        self.errors.push(ImportError {
            kind,
            file: self.file.to_string(),
            line,
            column,
            message,
            help,
        });
    }

    fn warn(&mut self, n: Node, message: String) {
        let (line, _) = self.pos(n);
        self.walked.warnings.push(Warning {
            file: self.file.to_string(),
            line,
            message,
        });
    }

    fn children(n: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
        n.children().filter(|c| c.is_element()).collect()
    }

    /// The node's display form: `<Tag>` or `<Tag ID="X">`.
    fn show(n: Node, id: &str) -> String {
        let tag = n.tag_name().name();
        if tag == id {
            format!("<{tag}>")
        } else {
            format!("<{tag} ID=\"{id}\">")
        }
    }

    /// A synthesised condition leaf with expression `expr`.
    fn condition_leaf(&mut self, n: Node, base: &str, expr: String, what: String) -> RawNode {
        let name = self.fresh(base, true);
        let (line, column) = self.pos(n);
        self.used.insert(name.clone(), line);
        self.synthesised
            .push((name.clone(), RawLeaf::condition(expr)));
        self.origins
            .insert(name.clone(), Origin { line, column, what });
        RawNode::leaf(name)
    }

    /// Checks the depth and node limits; false (with an error) past one.
    fn within_limits(&mut self, n: Node, depth: usize, counts: bool) -> bool {
        let tag = n.tag_name().name();
        if depth > MAX_TREE_DEPTH {
            self.error(
                n,
                ErrorKind::Limit,
                format!("<{tag}> is nested deeper than {MAX_TREE_DEPTH} levels (SubTrees inlined)"),
                Some(format!(
                    "ctbt reads trees of at most {MAX_TREE_DEPTH} levels (docs/limits.md); flatten nested nodes of the same kind"
                )),
            );
            return false;
        }
        if counts {
            self.nodes += 1;
        }
        if self.nodes > self.limits.max_nodes {
            let max = self.limits.max_nodes;
            self.error(
                n,
                ErrorKind::Limit,
                format!(
                    "the tree has more than {max} nodes once SubTrees are inlined (every use of a SubTree copies it); <{tag}> is node {}",
                    max + 1
                ),
                Some(format!(
                    "raise the limit with {} N (default {DEFAULT_MAX_NODES}; docs/limits.md) if the tree really is this large",
                    Knob::MaxNodes
                )),
            );
            return false;
        }
        true
    }

    /// The node with its preconditions and postconditions applied.
    fn convert(&mut self, n: Node<'a, 'i>, stack: &mut Vec<String>, depth: usize) -> Option<Conv> {
        if self.abort {
            return None;
        }
        let conv = self.convert_bare(n, stack, depth);
        self.postconditions(n);
        let conv = conv?;
        self.preconditions(n, conv)
    }

    fn convert_bare(
        &mut self,
        n: Node<'a, 'i>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let tag = n.tag_name().name();
        let explicit = match tag {
            "Action" | "Condition" => Some(Kind::Leaf),
            "Control" => Some(Kind::Control),
            "Decorator" => Some(Kind::Decorator),
            "SubTree" | "SubTreePlus" | "SubTreeWrapper" => Some(Kind::SubTree),
            _ => None,
        };
        // A SubTree element is not a node of the result: its body is.
        if !self.within_limits(n, depth, explicit != Some(Kind::SubTree)) {
            return None;
        }
        let id: &str = match explicit {
            Some(_) => match n.attribute("ID") {
                Some(id) => id,
                None => {
                    self.error(
                        n,
                        ErrorKind::Structure,
                        format!("<{tag}> has no ID attribute"),
                        Some(format!("write <{tag} ID=\"NodeName\" .../>")),
                    );
                    return None;
                }
            },
            None => tag,
        };
        if explicit == Some(Kind::SubTree) {
            return self.subtree(n, id, stack, depth);
        }
        if let Some(conv) = self.known_node(n, id, stack, depth) {
            return conv;
        }
        self.other_node(n, id, explicit, stack, depth)
    }

    /// Nodes ctbt knows by ID: `Some(result)`, or `None` if not one.
    fn known_node(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Option<Conv>> {
        let kids = Self::children(n);
        Some(match id {
            "ReactiveSequence" => self.composite(n, id, CompositeKind::Sequence, stack, depth),
            "ReactiveFallback" => self.composite(n, id, CompositeKind::Fallback, stack, depth),
            "Inverter" => self.decorator(n, id, DecoratorKind::Not, stack, depth),
            "ForceSuccess" => self.decorator(n, id, DecoratorKind::ForceSuccess, stack, depth),
            "ForceFailure" => self.decorator(n, id, DecoratorKind::ForceFailure, stack, depth),
            "Sequence" | "Fallback" => {
                if !self.plain_memory_allowed(n, id) {
                    // Still walk the children, for their problems.
                    self.walk_children(&kids, stack, depth);
                    return Some(None);
                }
                let kind = if id == "Sequence" {
                    CompositeKind::Sequence
                } else {
                    CompositeKind::Fallback
                };
                self.composite(n, id, kind, stack, depth)
            }
            "AlwaysSuccess" | "AlwaysFailure" if kids.is_empty() => {
                let name_attr = n.attribute("name").filter(|s| !s.is_empty());
                self.always(n, id, name_attr, id == "AlwaysSuccess")
            }
            _ => {
                let m = memory_node(id)?;
                self.memory(n, id, m, stack, depth)
            }
        })
    }

    /// Plain Sequence/Fallback: allowed under --treat-as-reactive (with a
    /// warning); otherwise an error, and false.
    fn plain_memory_allowed(&mut self, n: Node, id: &str) -> bool {
        let shown = Self::show(n, id);
        let reactive = format!("Reactive{id}");
        if self.opts.treat_as_reactive {
            self.warn(
                n,
                format!(
                    "{shown} read as {reactive} ({}): its memory between ticks is ignored",
                    Knob::TreatAsReactive
                ),
            );
            return true;
        }
        let (line, _) = self.pos(n);
        self.error(
            n,
            ErrorKind::Memory,
            format!(
                "{shown} at line {line} keeps memory between ticks (a running child is resumed without re-checking the earlier ones); a continuous-time tree re-evaluates every child at every instant"
            ),
            Some(format!(
                "use <{reactive}> in the XML, or pass {} to read it as {reactive}",
                Knob::TreatAsReactive
            )),
        );
        false
    }

    /// A memory node with a reactive reading (see [`memory_node`]).
    fn memory(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        m: MemoryNode,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let shown = Self::show(n, id);
        let kids = Self::children(n);
        if !self.opts.treat_as_reactive {
            self.error(
                n,
                ErrorKind::Memory,
                format!(
                    "{shown} keeps state between ticks ({}); a continuous-time tree re-evaluates every child at every instant",
                    m.what
                ),
                Some(format!(
                    "pass {} to read it as {}; what is lost: {} (docs/import.md)",
                    Knob::TreatAsReactive, m.reading, m.lost
                )),
            );
            self.walk_children(&kids, stack, depth);
            return None;
        }
        self.warn(
            n,
            format!(
                "{shown} read as {} ({}); lost: {}",
                m.reading,
                Knob::TreatAsReactive,
                m.lost
            ),
        );
        if id == "RateController" {
            if !self.has_children(n, &shown, 1, ONE_CHILD, stack, depth) {
                return None;
            }
            return self.convert(kids[0], stack, depth + 1);
        }
        if id != "RecoveryNode" {
            return self.composite(n, id, m.kind, stack, depth);
        }
        let two = "a RecoveryNode has exactly two: the action and its recovery";
        if !self.has_children(n, &shown, 2, two, stack, depth) {
            return None;
        }
        let first = self.child_no_skip(n, kids[0], stack, depth);
        let recovery = self.child_no_skip(n, kids[1], stack, depth);
        let (first, recovery) = (first?, recovery?);
        let recovery_value = RawNode::decorator(DecoratorKind::ForceFailure, recovery.value);
        let value = RawNode::composite(CompositeKind::Fallback, vec![first.value, recovery_value]);
        Some(Conv {
            value: value.named(Self::node_name(n)),
            skip: None,
            can_run: first.can_run || recovery.can_run,
        })
    }

    /// A child of a node that gives SKIPPED no reading: refused if it can
    /// be skipped.
    fn child_no_skip(
        &mut self,
        parent: Node,
        c: Node<'a, 'i>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let conv = self.convert(c, stack, depth + 1)?;
        if conv.skip.is_some() {
            let shown = Self::show(
                parent,
                parent.attribute("ID").unwrap_or(parent.tag_name().name()),
            );
            self.error(
                c,
                ErrorKind::Unsupported,
                format!("this child of {shown} can be skipped (by a _skipIf or _while); ctbt reads SKIPPED only inside a sequence or fallback"),
                Some("move the _skipIf/_while to a node under a ReactiveSequence or ReactiveFallback".into()),
            );
            return None;
        }
        Some(conv)
    }

    fn walk_children(&mut self, kids: &[Node<'a, 'i>], stack: &mut Vec<String>, depth: usize) {
        for c in kids {
            let _ = self.convert(*c, stack, depth + 1);
        }
    }

    /// Whether `n` (shown as `shown`) has `want` children; if not, an
    /// error with `help`, and the children walked for their own problems.
    fn has_children(
        &mut self,
        n: Node<'a, 'i>,
        shown: &str,
        want: usize,
        help: &str,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> bool {
        let kids = Self::children(n);
        if kids.len() == want {
            return true;
        }
        let message = format!("{shown} has {} child nodes", kids.len());
        self.error(n, ErrorKind::Structure, message, Some(help.into()));
        self.walk_children(&kids, stack, depth);
        false
    }

    /// The node's `name` attribute, if not empty (the spec node's name).
    fn node_name(n: Node) -> Option<String> {
        n.attribute("name")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
    }

    /// A sequence or fallback: every child converted (all problems listed);
    /// a child that can be skipped gets the parent's neutral status there.
    fn composite(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        kind: CompositeKind,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let kids = Self::children(n);
        if kids.is_empty() {
            let shown = Self::show(n, id);
            self.error(
                n,
                ErrorKind::Structure,
                format!("{shown} has no child nodes"),
                Some("a control node needs at least one child".into()),
            );
            return None;
        }
        let mut cs = Vec::new();
        let mut ok = true;
        let (mut can_run, mut all_skip) = (false, Some(Vec::new()));
        for c in &kids {
            let Some(conv) = self.convert(*c, stack, depth + 1) else {
                ok = false;
                continue;
            };
            can_run |= conv.can_run;
            match (&conv.skip, all_skip.as_mut()) {
                (Some(k), Some(all)) => all.push(k.clone()),
                (None, _) => all_skip = None,
                _ => {}
            }
            cs.push(self.absorb_skip(*c, kind, conv));
        }
        if !ok {
            return None;
        }
        Some(Conv {
            value: RawNode::composite(kind, cs).named(Self::node_name(n)),
            // All children skipped: BT.CPP's sequence and fallback skip too.
            skip: all_skip.map(|ks| and_all(&ks)),
            can_run,
        })
    }

    /// A child that BT.CPP may skip, read in a `kind` parent: where it is
    /// skipped it passes (success in a sequence, failure in a fallback).
    fn absorb_skip(&mut self, c: Node, kind: CompositeKind, conv: Conv) -> RawNode {
        let Some(k) = conv.skip else {
            return conv.value;
        };
        let base = format!("{}_skipped", self.base_name(c));
        let what = "where BT.CPP skips this node".to_string();
        let skipped = self.condition_leaf(c, &base, k, what);
        match kind {
            CompositeKind::Sequence => {
                RawNode::composite(CompositeKind::Fallback, vec![skipped, conv.value])
            }
            CompositeKind::Fallback => RawNode::composite(
                CompositeKind::Sequence,
                vec![RawNode::decorator(DecoratorKind::Not, skipped), conv.value],
            ),
        }
    }

    fn base_name(&self, n: Node) -> String {
        n.attribute("name")
            .filter(|s| !s.is_empty())
            .or_else(|| n.attribute("ID"))
            .unwrap_or(n.tag_name().name())
            .to_string()
    }

    fn decorator(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        kind: DecoratorKind,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let kids = Self::children(n);
        if !self.has_children(n, &Self::show(n, id), 1, ONE_CHILD, stack, depth) {
            return None;
        }
        let child = self.convert(kids[0], stack, depth + 1)?;
        // BT.CPP's decorators return SKIPPED when their child does.
        Some(Conv {
            value: RawNode::decorator(kind, child.value).named(Self::node_name(n)),
            skip: child.skip,
            can_run: child.can_run,
        })
    }

    /// Leaves and user-defined controls/decorators.
    fn other_node(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        explicit: Option<Kind>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let shown = Self::show(n, id);
        let kids = Self::children(n);
        if let Some(reason) = refusal_reason(id) {
            self.error(
                n,
                ErrorKind::Unsupported,
                format!("{shown} has no continuous-time meaning: {reason}"),
                Some(CONTINUOUS.into()),
            );
            self.walk_children(&kids, stack, depth);
            return None;
        }
        let kind = explicit
            .filter(|k| *k != Kind::Leaf)
            .or_else(|| self.model.get(id).copied())
            .unwrap_or(if kids.is_empty() {
                Kind::Leaf
            } else {
                Kind::Control
            });
        match kind {
            Kind::Leaf if kids.is_empty() => self.leaf(n, &shown, id),
            Kind::Leaf => {
                self.error(
                    n,
                    ErrorKind::Structure,
                    format!("leaf {shown} has child nodes"),
                    Some("an Action or Condition has no children".into()),
                );
                None
            }
            Kind::SubTree => {
                // Declared a SubTree in TreeNodesModel: counted as a node,
                // but only its body is one.
                self.nodes -= 1;
                self.subtree(n, id, stack, depth)
            }
            Kind::Control | Kind::Decorator => {
                let what = if kind == Kind::Control {
                    "control node"
                } else {
                    "decorator"
                };
                self.error(
                    n,
                    ErrorKind::Unsupported,
                    format!("{shown} is a {what} ctbt cannot give a continuous-time meaning"),
                    Some(CONTINUOUS.into()),
                );
                self.walk_children(&kids, stack, depth);
                None
            }
        }
    }

    fn subtree(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        if let Some(at) = stack.iter().position(|s| s == id) {
            let mut cycle: Vec<String> = stack[at..].to_vec();
            cycle.push(id.to_string());
            self.error(
                n,
                ErrorKind::Cycle,
                format!("<SubTree ID=\"{id}\"> forms a cycle: {}", cycle.join(" → ")),
                Some("a tree cannot include itself; break the cycle".into()),
            );
            return None;
        }
        let Some(&tree) = self.trees.get(id) else {
            let help = crate::expr::suggest(id, &self.tree_ids)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("trees in this file: {}", self.tree_ids.join(", ")));
            self.error(
                n,
                ErrorKind::Structure,
                format!("<SubTree ID=\"{id}\"> names no <BehaviorTree> of this file"),
                Some(help),
            );
            return None;
        };
        stack.push(id.to_string());
        let v = self.tree_body(tree, stack, depth);
        stack.pop();
        v
    }

    fn tree_body(
        &mut self,
        tree: Node<'a, 'i>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Option<Conv> {
        let kids = Self::children(tree);
        if kids.len() != 1 {
            let id = tree.attribute("ID").unwrap_or("");
            self.error(
                tree,
                ErrorKind::Structure,
                format!("<BehaviorTree ID=\"{id}\"> has {} root nodes", kids.len()),
                Some("a BehaviorTree has exactly one root node".into()),
            );
            self.walk_children(&kids, stack, depth.saturating_sub(1));
            return None;
        }
        self.convert(kids[0], stack, depth)
    }

    /// Records the leaf for the scaffold (first use only).
    fn record_leaf(&mut self, n: Node, name: &str, id: &str, condition: bool) {
        let shown = Self::show(n, id);
        if self.walked.leaves.iter().any(|l| l.name == name) {
            return;
        }
        let (line, column) = self.pos(n);
        let ports = n
            .attributes()
            .filter(|a| !is_meta(a.name()))
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect();
        self.walked.leaves.push(LeafUse {
            name: name.to_string(),
            id: id.to_string(),
            shown,
            condition,
            ports,
            line,
            column,
        });
    }

    fn use_leaf(&mut self, n: Node, shown: &str, name: &str) -> Option<String> {
        let (line, _) = self.pos(n);
        if let Some(first) = self.used.get(name).copied() {
            if self.opts.copy_duplicate_leaves {
                let copy = self.fresh(name, false);
                self.used.insert(copy.clone(), line);
                self.copies.push((copy.clone(), name.to_string()));
                self.warn(n, format!("{shown} uses leaf `{name}` again (first at line {first}); it became a copy `{copy}`"));
                return Some(copy);
            }
            self.error(
                n,
                ErrorKind::DuplicateLeaf,
                format!("{shown} uses leaf `{name}` again (first used at line {first}); each vertex of a ctbt tree is a distinct leaf"),
                Some(format!("give the two nodes distinct name=\"...\" attributes and add a leaf for each to the leaves file (e.g. `{name}_2`)")),
            );
            return None;
        }
        self.used.insert(name.to_string(), line);
        Some(name.to_string())
    }

    fn leaf(&mut self, n: Node, shown: &str, id: &str) -> Option<Conv> {
        let name_attr = n.attribute("name").filter(|s| !s.is_empty());
        let declared_condition =
            n.tag_name().name() == "Condition" || self.model_conditions.contains(id);
        let Some(leaves) = self.leaves else {
            // No leaves file: every leaf is accepted and recorded.
            let name = name_attr.unwrap_or(id).to_string();
            self.record_leaf(n, &name, id, declared_condition);
            let used = self.use_leaf(n, shown, &name)?;
            return Some(Conv {
                value: RawNode::leaf(used),
                skip: None,
                can_run: !declared_condition,
            });
        };
        let candidates: Vec<&str> = name_attr.into_iter().chain([id]).collect();
        if let Some(found) = candidates.iter().find(|c| leaves.has_leaf(c)) {
            let found = found.to_string();
            let condition = leaves.is_condition(&found);
            self.record_leaf(n, &found, id, condition);
            let used = self.use_leaf(n, shown, &found)?;
            return Some(Conv {
                value: RawNode::leaf(used),
                skip: None,
                can_run: !condition,
            });
        }
        self.unknown_leaf(n, shown, &candidates);
        None
    }

    fn unknown_leaf(&mut self, n: Node, shown: &str, candidates: &[&str]) {
        let tried = candidates
            .iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(" or ");
        let suggestion = candidates
            .iter()
            .find_map(|c| crate::expr::suggest(c, &self.known));
        let known = if self.known.len() > 20 {
            format!(
                "{}, … ({} in all)",
                self.known[..20].join(", "),
                self.known.len()
            )
        } else {
            self.known.join(", ")
        };
        let help = match suggestion {
            Some(s) => format!("did you mean `{s}`? known leaves: {known}"),
            None if self.known.is_empty() => {
                format!(
                    "the leaves file has no leaves (write one with {})",
                    Knob::Scaffold
                )
            }
            None => format!("add a leaf {tried} to the leaves file; known leaves: {known}"),
        };
        self.error(
            n,
            ErrorKind::UnknownLeaf,
            format!("{shown} matches no leaf of the leaves file (looked for {tried})"),
            Some(help),
        );
    }

    fn always(
        &mut self,
        n: Node,
        id: &str,
        name_attr: Option<&str>,
        success: bool,
    ) -> Option<Conv> {
        let leaves = self.leaves;
        let conv = |name: String| Conv {
            value: RawNode::leaf(name),
            skip: None,
            can_run: false,
        };
        for c in name_attr.into_iter().chain([id]) {
            if leaves.is_some_and(|l| l.has_leaf(c)) && !self.used.contains_key(c) {
                let (line, _) = self.pos(n);
                self.used.insert(c.to_string(), line);
                return Some(conv(c.to_string()));
            }
        }
        let name = self.fresh(id, true);
        let (line, _) = self.pos(n);
        self.used.insert(name.clone(), line);
        self.synthesised
            .push((name.clone(), RawLeaf::condition(success.to_string())));
        self.warn(
            n,
            format!("<{id}> became the synthesised condition leaf `{name}` (always {success})"),
        );
        Some(conv(name))
    }
}

/// `(a) && (b) && …` (one term: itself).
fn and_all(terms: &[String]) -> String {
    if terms.len() == 1 {
        return terms[0].clone();
    }
    terms
        .iter()
        .map(|t| format!("({t})"))
        .collect::<Vec<_>>()
        .join(" && ")
}

mod conditions;

/// The parsed file: its trees and TreeNodesModel.
pub(super) struct Doc<'a, 'i> {
    trees: HashMap<&'a str, Node<'a, 'i>>,
    order: Vec<String>,
    model: HashMap<String, Kind>,
    model_conditions: HashSet<String>,
    main: String,
    warnings: Vec<Warning>,
}

fn located(
    src: &Tolerant,
    file: &str,
    n: Node,
    kind: ErrorKind,
    message: String,
    help: &str,
) -> ImportError {
    let (line, column) = src.pos(n.range().start);
    ImportError {
        kind,
        file: file.into(),
        line,
        column,
        message,
        help: Some(help.into()),
    }
}

fn structure(file: &str, message: String, help: &str) -> ImportError {
    ImportError {
        kind: ErrorKind::Structure,
        file: file.into(),
        line: 1,
        column: 1,
        message,
        help: Some(help.into()),
    }
}

/// The trees and TreeNodesModel of `<root>`, every problem listed.
fn read_document<'a, 'i>(
    doc: &'a Document<'i>,
    src: &Tolerant,
    file: &str,
) -> Result<Doc<'a, 'i>, Vec<ImportError>> {
    let root = doc.root_element();
    if root.tag_name().name() != "root" {
        let message = format!(
            "the document element is <{}>, not <root>",
            root.tag_name().name()
        );
        return Err(vec![structure(
            file,
            message,
            "a BehaviorTree.CPP file starts with <root BTCPP_format=\"4\">",
        )]);
    }
    let mut d = Doc {
        trees: HashMap::new(),
        order: Vec::new(),
        model: HashMap::new(),
        model_conditions: HashSet::new(),
        main: String::new(),
        warnings: Vec::new(),
    };
    d.warnings.extend(format_warning(root, src, file));
    let mut errors = read_children(root, &mut d, src, file);
    match main_tree(root, &d, src, file) {
        Ok(main) => d.main = main,
        Err(e) => errors.push(e),
    }
    if let Some(w) = main_warning(root, &d, src, file) {
        d.warnings.push(w);
    }
    if errors.is_empty() {
        Ok(d)
    } else {
        Err(errors)
    }
}

/// A warning for a `BTCPP_format` other than 3 or 4.
fn format_warning(root: Node, src: &Tolerant, file: &str) -> Option<Warning> {
    let v = root
        .attribute("BTCPP_format")
        .filter(|v| !matches!(*v, "3" | "4"))?;
    let (line, _) = src.pos(root.range().start);
    Some(Warning {
        file: file.into(),
        line,
        message: format!("BTCPP_format=\"{v}\" is not 3 or 4; read as 4"),
    })
}

/// The trees and TreeNodesModel under `<root>` into `d`; the problems
/// (a tree defined twice, an `<include>`).
fn read_children<'a, 'i>(
    root: Node<'a, 'i>,
    d: &mut Doc<'a, 'i>,
    src: &Tolerant,
    file: &str,
) -> Vec<ImportError> {
    let mut errors = Vec::new();
    for c in root.children().filter(|c| c.is_element()) {
        match c.tag_name().name() {
            "BehaviorTree" => {
                let id = c.attribute("ID").unwrap_or("");
                if d.trees.insert(id, c).is_some() {
                    let message = format!("<BehaviorTree ID=\"{id}\"> is defined twice");
                    errors.push(located(
                        src,
                        file,
                        c,
                        ErrorKind::Structure,
                        message,
                        "give each BehaviorTree a distinct ID",
                    ));
                } else {
                    d.order.push(id.to_string());
                }
            }
            "TreeNodesModel" => read_model(c, d),
            "include" => {
                let path = c.attribute("path").unwrap_or("");
                let message = format!("<include path=\"{path}\"> is not supported");
                errors.push(located(
                    src,
                    file,
                    c,
                    ErrorKind::Structure,
                    message,
                    "paste the included trees into this file",
                ));
            }
            _ => {}
        }
    }
    errors
}

fn read_model(c: Node, d: &mut Doc) {
    for m in c.children().filter(|m| m.is_element()) {
        let kind = match m.tag_name().name() {
            "Action" | "Condition" => Kind::Leaf,
            "Control" => Kind::Control,
            "Decorator" => Kind::Decorator,
            "SubTree" => Kind::SubTree,
            _ => continue,
        };
        if let Some(id) = m.attribute("ID") {
            d.model.insert(id.to_string(), kind);
            if m.tag_name().name() == "Condition" {
                d.model_conditions.insert(id.to_string());
            }
        }
    }
}

fn main_tree(root: Node, d: &Doc, src: &Tolerant, file: &str) -> Result<String, ImportError> {
    if d.order.is_empty() {
        return Err(structure(
            file,
            "the file has no <BehaviorTree>".into(),
            "put the tree in <BehaviorTree ID=\"MainTree\">…</BehaviorTree>",
        ));
    }
    let Some(m) = root.attribute("main_tree_to_execute") else {
        return Ok(d.order[0].clone());
    };
    if d.trees.contains_key(m) {
        return Ok(m.to_string());
    }
    let help = crate::expr::suggest(m, &d.order)
        .map(|s| format!("did you mean `{s}`?"))
        .unwrap_or_else(|| format!("trees in this file: {}", d.order.join(", ")));
    let message = format!("main_tree_to_execute=\"{m}\" names no <BehaviorTree>");
    Err(located(
        src,
        file,
        root,
        ErrorKind::Structure,
        message,
        &help,
    ))
}

fn main_warning(root: Node, d: &Doc, src: &Tolerant, file: &str) -> Option<Warning> {
    if root.attribute("main_tree_to_execute").is_some() || d.order.len() < 2 {
        return None;
    }
    let (line, _) = src.pos(root.range().start);
    Some(Warning {
        file: file.into(),
        line,
        message: format!(
            "no main_tree_to_execute: importing the first tree, `{}`",
            d.order[0]
        ),
    })
}

/// Every key a `{key}` port or a script of the file reads.
fn read_keys(doc: &Document) -> HashSet<String> {
    let mut keys = HashSet::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        for a in n.attributes() {
            let v = a.value().trim();
            if PRECONDITIONS.contains(&a.name()) {
                keys.extend(script::identifiers(v));
            } else if POSTCONDITIONS.contains(&a.name()) {
                // Right-hand sides read too.
                for st in v.split(';') {
                    let rhs = st.rsplit_once('=').map_or(st, |(_, r)| r);
                    keys.extend(script::identifiers(rhs));
                }
            } else if let Some(k) = v.strip_prefix('{').and_then(|v| v.strip_suffix('}')) {
                keys.insert(k.trim().to_string());
            }
        }
    }
    keys
}

/// The main tree converted against `leaves` (or none): the tree, or every
/// problem found.
pub(super) struct WalkOutput {
    pub tree: RawNode,
    pub walked: Walked,
    pub synthesised: Vec<(String, RawLeaf)>,
    pub copies: Vec<(String, String)>,
    origins: HashMap<String, Origin>,
}

impl WalkOutput {
    /// Where a synthesised leaf came from.
    pub(super) fn origin(&self, leaf: &str) -> Option<&Origin> {
        self.origins.get(leaf)
    }
}

/// Parses `xml` tolerantly and walks its main tree.
pub(super) fn walk(
    xml: &str,
    file: &str,
    leaves: Option<&LeavesFile>,
    opts: &Options,
    limits: Limits,
) -> Result<WalkOutput, (Vec<ImportError>, Vec<Warning>)> {
    let src = xml::tolerate(xml, file);
    let mut warnings = src.warnings.clone();
    xml::check_depth(&src, file).map_err(|e| (vec![e], warnings.clone()))?;
    let doc = Document::parse(&src.text)
        .map_err(|e| (vec![not_well_formed(&e, &src, file)], warnings.clone()))?;
    let d = read_document(&doc, &src, file).map_err(|e| (e, warnings.clone()))?;
    warnings.extend(d.warnings);
    let mut ctx = Ctx {
        src: &src,
        limits,
        nodes: 0,
        next_suffix: HashMap::new(),
        file,
        opts,
        trees: d.trees,
        tree_ids: d.order,
        model: d.model,
        model_conditions: d.model_conditions,
        leaves,
        known: leaves.map_or_else(Vec::new, LeavesFile::leaf_names),
        used: HashMap::new(),
        synthesised: Vec::new(),
        origins: HashMap::new(),
        copies: Vec::new(),
        read_keys: read_keys(&doc),
        design_names: leaves.map_or_else(HashSet::new, LeavesFile::declared_names),
        walked: Walked {
            warnings,
            main: d.main.clone(),
            ..Walked::default()
        },
        errors: Vec::new(),
        abort: false,
    };
    let main_node = ctx.trees[d.main.as_str()];
    let mut stack = vec![d.main.clone()];
    let tree = ctx.tree_body(main_node, &mut stack, 0);
    ctx.finish(main_node, tree)
}

/// roxmltree's refusal, at its place in the text as written.
fn not_well_formed(e: &roxmltree::Error, src: &Tolerant, file: &str) -> ImportError {
    let p = e.pos();
    let (line, column) = src.pos_of_row_col(p.row, p.col);
    ImportError {
        kind: ErrorKind::Xml,
        file: file.into(),
        line,
        column,
        message: format!("not well-formed XML: {e}"),
        help: Some("fix the XML (tinyxml2, BehaviorTree.CPP's parser, rejects it too)".into()),
    }
}

impl<'i> Ctx<'_, 'i> {
    /// The walked main tree, or every problem found (a root that can be
    /// skipped among them).
    fn finish(
        mut self,
        main_node: Node<'_, 'i>,
        tree: Option<Conv>,
    ) -> Result<WalkOutput, (Vec<ImportError>, Vec<Warning>)> {
        if let Some(Conv { skip: Some(k), .. }) = &tree {
            let root = Ctx::children(main_node)[0];
            self.error(
                root,
                ErrorKind::Unsupported,
                format!("the root node can be skipped (where {k}); BT.CPP then returns SKIPPED to its caller, which a ctbt tree's root cannot"),
                Some("move the _skipIf/_while below a ReactiveSequence or ReactiveFallback".into()),
            );
        }
        match tree {
            Some(t) if self.errors.is_empty() => Ok(WalkOutput {
                tree: t.value,
                walked: self.walked,
                synthesised: self.synthesised,
                copies: self.copies,
                origins: self.origins,
            }),
            _ => Err((self.errors, self.walked.warnings)),
        }
    }
}

/// The structure check alone, before a leaves file exists: every problem
/// of the XML that no leaves file can fix (every leaf is accepted).
pub fn check_structure(
    xml: &str,
    file: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Walked, ImportErrors> {
    walk(xml, file, None, opts, limits)
        .map(|w| w.walked)
        .map_err(|(e, _)| ImportErrors(e))
}
