//! BehaviorTree.CPP v3/v4 XML → ctbt spec `tree`.

use super::{ErrorKind, ImportError, Warning};
use crate::spec::MAX_TREE_DEPTH;
use roxmltree::{Document, Node};
use serde_json::{json, Map, Value};
use std::collections::HashMap;

/// Import settings.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Map plain `Sequence`/`Fallback` to reactive ones (with a warning)
    /// instead of refusing them.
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

const CONTINUOUS: &str = "only ReactiveSequence, ReactiveFallback, Inverter, ForceSuccess, ForceFailure, AlwaysSuccess, AlwaysFailure, SubTree and leaves have a continuous-time meaning";

/// Why a known BT.CPP node has no continuous-time meaning.
fn refusal_reason(id: &str) -> Option<&'static str> {
    Some(match id {
        "SequenceStar" | "SequenceWithMemory" | "FallbackStar" | "ReactiveSequenceStar"
        | "FallbackWithMemory" => {
            "it keeps memory between ticks (it resumes at the child that was running); a continuous-time tree re-evaluates every child at every instant"
        }
        "RetryUntilSuccesful" | "RetryUntilSuccessful" | "Retry" | "Repeat" | "RepeatNode"
        | "RetryNode" => {
            "it counts attempts over discrete ticks; a continuous-time tree has no ticks to count"
        }
        "Timeout" | "Delay" | "RateController" | "TimeoutNode" | "DelayNode" => {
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
        "PipelineSequence" | "RecoveryNode" | "RoundRobin" | "DistanceController"
        | "SpeedController" | "GoalUpdater" | "PathLongerOnApproach" => {
            "this Nav2 control node keeps state between ticks"
        }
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

struct Ctx<'a, 'i> {
    /// Byte offset of the start of every line, for positions in O(log n)
    /// (roxmltree's `text_pos_at` rescans the text from the start).
    lines: &'a LineIndex<'i>,
    limits: Limits,
    /// Nodes produced so far (SubTrees counted at every use).
    nodes: usize,
    /// Next free suffix per base name for synthesised and copied leaves, so
    /// naming the k-th copy does not retry the k - 1 names before it.
    next_suffix: HashMap<String, usize>,
    file: &'a str,
    opts: &'a Options,
    trees: HashMap<&'a str, Node<'a, 'i>>,
    tree_ids: Vec<String>,
    /// IDs declared in TreeNodesModel, with their kind.
    model: HashMap<String, Kind>,
    leaves: &'a Map<String, Value>,
    known: Vec<String>,
    /// Leaf name → line of first use.
    used: HashMap<String, u32>,
    synthesised: Vec<(String, bool)>,
    /// Copies of duplicated leaves: (new name, original).
    copies: Vec<(String, String)>,
    warnings: Vec<Warning>,
}

impl<'a, 'i> Ctx<'a, 'i> {
    fn pos(&self, n: Node) -> (u32, u32) {
        self.lines.pos(n.range().start)
    }

    /// A fresh name `base_k` (k ≥ 2) not in the leaves file and not used.
    fn fresh(&mut self, base: &str) -> String {
        let k = self.next_suffix.entry(base.to_string()).or_insert(2);
        loop {
            let name = format!("{base}_{k}");
            *k += 1;
            if !self.leaves.contains_key(&name) && !self.used.contains_key(&name) {
                return name;
            }
        }
    }

    fn err(&self, n: Node, kind: ErrorKind, message: String, help: Option<String>) -> ImportError {
        let (line, column) = self.pos(n);
        ImportError {
            kind,
            file: self.file.to_string(),
            line,
            column,
            message,
            help,
        }
    }

    fn warn(&mut self, n: Node, message: String) {
        let (line, _) = self.pos(n);
        self.warnings.push(Warning {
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

    fn convert(
        &mut self,
        n: Node<'a, 'i>,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Result<Value, ImportError> {
        let tag = n.tag_name().name();
        if depth > MAX_TREE_DEPTH {
            return Err(self.err(
                n,
                ErrorKind::Limit,
                format!("<{tag}> is nested deeper than {MAX_TREE_DEPTH} levels (SubTrees inlined)"),
                Some(format!(
                    "ctbt reads trees of at most {MAX_TREE_DEPTH} levels (docs/limits.md); flatten nested nodes of the same kind"
                )),
            ));
        }
        let subtree_tag = matches!(tag, "SubTree" | "SubTreePlus" | "SubTreeWrapper");
        // A SubTree element is not a node of the result: its body is.
        if !subtree_tag {
            self.nodes += 1;
        }
        if self.nodes > self.limits.max_nodes {
            let max = self.limits.max_nodes;
            return Err(self.err(
                n,
                ErrorKind::Limit,
                format!(
                    "the tree has more than {max} nodes once SubTrees are inlined (every use of a SubTree copies it); <{tag}> is node {}",
                    max + 1
                ),
                Some(format!(
                    "raise the limit with --max-nodes N (default {DEFAULT_MAX_NODES}; docs/limits.md) if the tree really is this large"
                )),
            ));
        }
        let explicit = match tag {
            "Action" | "Condition" => Some(Kind::Leaf),
            "Control" => Some(Kind::Control),
            "Decorator" => Some(Kind::Decorator),
            "SubTree" | "SubTreePlus" | "SubTreeWrapper" => Some(Kind::SubTree),
            _ => None,
        };
        let id: &str = match explicit {
            Some(_) => n.attribute("ID").ok_or_else(|| {
                self.err(
                    n,
                    ErrorKind::Structure,
                    format!("<{tag}> has no ID attribute"),
                    Some(format!("write <{tag} ID=\"NodeName\" .../>")),
                )
            })?,
            None => tag,
        };
        let shown = Self::show(n, id);
        let name_attr = n.attribute("name").filter(|s| !s.is_empty());
        let kids = Self::children(n);
        if explicit == Some(Kind::SubTree) {
            return self.subtree(n, id, stack, depth);
        }
        let (line, _) = self.pos(n);
        let composite = |key: &str, this: &mut Self, stack: &mut Vec<String>| {
            if kids.is_empty() {
                return Err(this.err(
                    n,
                    ErrorKind::Structure,
                    format!("{shown} has no child nodes"),
                    Some("a control node needs at least one child".into()),
                ));
            }
            let mut cs = Vec::new();
            for c in &kids {
                cs.push(this.convert(*c, stack, depth + 1)?);
            }
            let mut m = Map::new();
            m.insert(key.into(), Value::Array(cs));
            if let Some(nm) = name_attr {
                m.insert("name".into(), nm.into());
            }
            Ok(Value::Object(m))
        };
        let decorator = |key: &str, this: &mut Self, stack: &mut Vec<String>| {
            if kids.len() != 1 {
                return Err(this.err(
                    n,
                    ErrorKind::Structure,
                    format!("{shown} has {} child nodes", kids.len()),
                    Some("a decorator takes exactly one child".into()),
                ));
            }
            let mut m = Map::new();
            m.insert(key.into(), this.convert(kids[0], stack, depth + 1)?);
            if let Some(nm) = name_attr {
                m.insert("name".into(), nm.into());
            }
            Ok(Value::Object(m))
        };
        match id {
            "ReactiveSequence" => return composite("sequence", self, stack),
            "ReactiveFallback" => return composite("fallback", self, stack),
            "Inverter" => return decorator("not", self, stack),
            "ForceSuccess" => return decorator("force_success", self, stack),
            "ForceFailure" => return decorator("force_failure", self, stack),
            "Sequence" | "Fallback" => {
                let reactive = format!("Reactive{id}");
                if !self.opts.treat_as_reactive {
                    return Err(self.err(
                        n,
                        ErrorKind::Memory,
                        format!(
                            "{shown} at line {line} keeps memory between ticks (a running child is resumed without re-checking the earlier ones); a continuous-time tree re-evaluates every child at every instant"
                        ),
                        Some(format!(
                            "use <{reactive}> in the XML, or pass --treat-as-reactive to read it as {reactive}"
                        )),
                    ));
                }
                self.warn(
                    n,
                    format!("{shown} read as {reactive} (--treat-as-reactive): its memory between ticks is ignored"),
                );
                let key = if id == "Sequence" {
                    "sequence"
                } else {
                    "fallback"
                };
                return composite(key, self, stack);
            }
            "AlwaysSuccess" | "AlwaysFailure" if kids.is_empty() => {
                return Ok(self.always(n, id, name_attr, id == "AlwaysSuccess"));
            }
            _ => {}
        }
        if let Some(reason) = refusal_reason(id) {
            return Err(self.err(
                n,
                ErrorKind::Unsupported,
                format!("{shown} has no continuous-time meaning: {reason}"),
                Some(CONTINUOUS.into()),
            ));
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
            Kind::Leaf if kids.is_empty() => self.leaf(n, &shown, id, name_attr),
            Kind::Leaf => Err(self.err(
                n,
                ErrorKind::Structure,
                format!("leaf {shown} has child nodes"),
                Some("an Action or Condition has no children".into()),
            )),
            Kind::SubTree => {
                // Declared a SubTree in TreeNodesModel: counted above as a
                // node, but only its body is one.
                self.nodes -= 1;
                self.subtree(n, id, stack, depth)
            }
            Kind::Control | Kind::Decorator => Err(self.err(
                n,
                ErrorKind::Unsupported,
                format!(
                    "{shown} is a {} ctbt cannot give a continuous-time meaning",
                    if kind == Kind::Control {
                        "control node"
                    } else {
                        "decorator"
                    }
                ),
                Some(CONTINUOUS.into()),
            )),
        }
    }

    fn subtree(
        &mut self,
        n: Node<'a, 'i>,
        id: &str,
        stack: &mut Vec<String>,
        depth: usize,
    ) -> Result<Value, ImportError> {
        if let Some(at) = stack.iter().position(|s| s == id) {
            let mut cycle: Vec<String> = stack[at..].to_vec();
            cycle.push(id.to_string());
            return Err(self.err(
                n,
                ErrorKind::Cycle,
                format!("<SubTree ID=\"{id}\"> forms a cycle: {}", cycle.join(" → ")),
                Some("a tree cannot include itself; break the cycle".into()),
            ));
        }
        let Some(&tree) = self.trees.get(id) else {
            let help = crate::expr::suggest(id, &self.tree_ids)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("trees in this file: {}", self.tree_ids.join(", ")));
            return Err(self.err(
                n,
                ErrorKind::Structure,
                format!("<SubTree ID=\"{id}\"> names no <BehaviorTree> of this file"),
                Some(help),
            ));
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
    ) -> Result<Value, ImportError> {
        let kids = Self::children(tree);
        if kids.len() != 1 {
            let id = tree.attribute("ID").unwrap_or("");
            return Err(self.err(
                tree,
                ErrorKind::Structure,
                format!("<BehaviorTree ID=\"{id}\"> has {} root nodes", kids.len()),
                Some("a BehaviorTree has exactly one root node".into()),
            ));
        }
        self.convert(kids[0], stack, depth)
    }

    fn use_leaf(&mut self, n: Node, shown: &str, name: &str) -> Result<Value, ImportError> {
        let (line, _) = self.pos(n);
        if let Some(first) = self.used.get(name).copied() {
            if self.opts.copy_duplicate_leaves {
                let copy = self.fresh(name);
                self.used.insert(copy.clone(), line);
                self.copies.push((copy.clone(), name.to_string()));
                self.warn(n, format!("{shown} uses leaf `{name}` again (first at line {first}); it became a copy `{copy}`"));
                return Ok(Value::String(copy));
            }
            return Err(self.err(
                n,
                ErrorKind::DuplicateLeaf,
                format!("{shown} uses leaf `{name}` again (first used at line {first}); each vertex of a ctbt tree is a distinct leaf"),
                Some(format!("give the two nodes distinct name=\"...\" attributes and add a leaf for each to the leaves file (e.g. `{name}_2`)")),
            ));
        }
        self.used.insert(name.to_string(), line);
        Ok(Value::String(name.to_string()))
    }

    fn leaf(
        &mut self,
        n: Node,
        shown: &str,
        id: &str,
        name_attr: Option<&str>,
    ) -> Result<Value, ImportError> {
        let candidates: Vec<&str> = name_attr.into_iter().chain([id]).collect();
        if let Some(found) = candidates.iter().find(|c| self.leaves.contains_key(**c)) {
            let found = found.to_string();
            return self.use_leaf(n, shown, &found);
        }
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
            None if self.known.is_empty() => "the leaves file has no leaves".into(),
            None => format!("add a leaf {tried} to the leaves file; known leaves: {known}"),
        };
        Err(self.err(
            n,
            ErrorKind::UnknownLeaf,
            format!("{shown} matches no leaf of the leaves file (looked for {tried})"),
            Some(help),
        ))
    }

    fn always(&mut self, n: Node, id: &str, name_attr: Option<&str>, success: bool) -> Value {
        for c in name_attr.into_iter().chain([id]) {
            if self.leaves.contains_key(c) && !self.used.contains_key(c) {
                let (line, _) = self.pos(n);
                self.used.insert(c.to_string(), line);
                return Value::String(c.to_string());
            }
        }
        let name = if self.leaves.contains_key(id) || self.used.contains_key(id) {
            self.fresh(id)
        } else {
            id.to_string()
        };
        let (line, _) = self.pos(n);
        self.used.insert(name.clone(), line);
        self.synthesised.push((name.clone(), success));
        self.warn(
            n,
            format!(
                "<{id}> became the synthesised condition leaf `{name}` (always {})",
                success
            ),
        );
        Value::String(name)
    }
}

fn structure(file: &str, message: String, help: Option<String>) -> ImportError {
    ImportError {
        kind: ErrorKind::Structure,
        file: file.into(),
        line: 1,
        column: 1,
        message,
        help,
    }
}

/// Deepest element nesting read: roxmltree's tokenizer recurses once per
/// level, so deeper XML is refused before it is parsed. A tree of
/// [`MAX_TREE_DEPTH`] levels needs a few more (root, BehaviorTree).
pub const MAX_XML_DEPTH: usize = 2 * MAX_TREE_DEPTH + 56;

/// Refuses XML that nests elements deeper than [`MAX_XML_DEPTH`]: an
/// iterative scan of tags (comments, CDATA, processing instructions,
/// DOCTYPE and quoted attribute values skipped). Malformed XML is left to
/// roxmltree's messages.
fn check_xml_depth(xml: &str, file: &str, lines: &LineIndex) -> Result<(), ImportError> {
    let b = xml.as_bytes();
    let find = |from: usize, pat: &str| {
        xml.get(from..)
            .and_then(|rest| rest.find(pat))
            .map_or(b.len(), |k| from + k + pat.len())
    };
    let (mut i, mut depth) = (0usize, 0usize);
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, "-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, "]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, "?>");
        } else if rest.starts_with(b"<!") {
            // DOCTYPE, possibly with an internal subset in brackets.
            let mut brackets = 0usize;
            let mut quote = None;
            i += 2;
            while i < b.len() {
                match (quote, b[i]) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, c @ (b'"' | b'\'')) => quote = Some(c),
                    (None, b'[') => brackets += 1,
                    (None, b']') => brackets = brackets.saturating_sub(1),
                    (None, b'>') if brackets == 0 => break,
                    _ => {}
                }
                i += 1;
            }
            i += 1;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, ">");
        } else {
            let start = i;
            let mut quote = None;
            i += 1;
            while i < b.len() {
                match (quote, b[i]) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, c @ (b'"' | b'\'')) => quote = Some(c),
                    (None, b'>') => break,
                    _ => {}
                }
                i += 1;
            }
            let self_closing = i > start && b.get(i - 1) == Some(&b'/');
            i += 1;
            if !self_closing {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    let (line, column) = lines.pos(start);
                    return Err(ImportError {
                        kind: ErrorKind::Limit,
                        file: file.into(),
                        line,
                        column,
                        message: format!("the XML nests elements deeper than {MAX_XML_DEPTH} levels"),
                        help: Some(format!(
                            "ctbt reads trees of at most {MAX_TREE_DEPTH} levels (docs/limits.md); flatten nested nodes of the same kind"
                        )),
                    });
                }
            }
        }
    }
    Ok(())
}

/// Line starts of a text, for 1-based (line, column in characters) of a
/// byte offset in O(log n), as roxmltree's `text_pos_at` reports them.
struct LineIndex<'i> {
    text: &'i str,
    starts: Vec<usize>,
}

impl<'i> LineIndex<'i> {
    fn new(text: &'i str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { text, starts }
    }

    fn pos(&self, byte: usize) -> (u32, u32) {
        let line = self.starts.partition_point(|&s| s <= byte).max(1) - 1;
        let start = self.starts[line];
        let column = self
            .text
            .get(start..byte.min(self.text.len()))
            .map_or(0, |s| s.chars().count());
        (line as u32 + 1, column as u32 + 1)
    }
}

/// Imports BehaviorTree.CPP XML (v3 or v4) against a leaves file, with the
/// default [`Limits`].
pub fn bt_cpp_with(
    xml: &str,
    file: &str,
    leaves_text: &str,
    opts: &Options,
) -> Result<Imported, ImportError> {
    bt_cpp_limited(xml, file, leaves_text, opts, Limits::default())
}

/// [`bt_cpp_with`] with explicit [`Limits`].
pub fn bt_cpp_limited(
    xml: &str,
    file: &str,
    leaves_text: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Imported, ImportError> {
    let leaves_file = opts.leaves_file.clone().unwrap_or_else(|| "leaves".into());
    let leaves_err = |message: String, help: Option<String>| ImportError {
        kind: ErrorKind::Spec,
        file: leaves_file.clone(),
        line: 1,
        column: 1,
        message,
        help,
    };
    // The leaves file is spec JSON: the same strict scan (duplicate keys,
    // trailing content, depth) before serde, which keeps the last of two
    // equal keys silently.
    if let Err(errors) = crate::spec::source::scan(leaves_text) {
        if let Some(e) = errors.into_iter().next() {
            return Err(ImportError {
                line: e.pos.line as u32,
                column: e.pos.column as u32,
                ..leaves_err(e.message, e.help)
            });
        }
    }
    let mut spec: Map<String, Value> = match serde_json::from_str::<Value>(leaves_text) {
        Ok(Value::Object(m)) => m,
        Ok(_) => {
            return Err(leaves_err(
                "the leaves file is not a JSON object".into(),
                Some("write a spec without `tree`".into()),
            ))
        }
        Err(e) => {
            return Err(ImportError {
                line: e.line() as u32,
                column: e.column() as u32,
                ..leaves_err(format!("the leaves file is not JSON: {e}"), None)
            })
        }
    };
    let empty = Map::new();
    let leaves = match spec.get("leaves") {
        Some(Value::Object(m)) => m.clone(),
        None => empty,
        Some(_) => {
            return Err(leaves_err(
                "`leaves` in the leaves file is not an object".into(),
                Some("write \"leaves\": {\"name\": {...}}".into()),
            ))
        }
    };

    let lines = LineIndex::new(xml);
    check_xml_depth(xml, file, &lines)?;
    let doc = Document::parse(xml).map_err(|e| {
        let p = e.pos();
        ImportError {
            kind: ErrorKind::Xml,
            file: file.into(),
            line: p.row,
            column: p.col,
            message: format!("not well-formed XML: {e}"),
            help: Some("fix the XML (BehaviorTree.CPP would reject it too)".into()),
        }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "root" {
        return Err(structure(
            file,
            format!(
                "the document element is <{}>, not <root>",
                root.tag_name().name()
            ),
            Some("a BehaviorTree.CPP file starts with <root BTCPP_format=\"4\">".into()),
        ));
    }
    let mut warnings = Vec::new();
    match root.attribute("BTCPP_format") {
        None | Some("3") | Some("4") => {}
        Some(v) => {
            let p = doc.text_pos_at(root.range().start);
            warnings.push(Warning {
                file: file.into(),
                line: p.row,
                message: format!("BTCPP_format=\"{v}\" is not 3 or 4; read as 4"),
            });
        }
    }
    let mut trees: HashMap<&str, Node> = HashMap::new();
    let mut order = Vec::new();
    let mut model = HashMap::new();
    let pos = |n: Node| doc.text_pos_at(n.range().start);
    for c in root.children().filter(|c| c.is_element()) {
        match c.tag_name().name() {
            "BehaviorTree" => {
                let id = c.attribute("ID").unwrap_or("");
                if trees.insert(id, c).is_some() {
                    let p = pos(c);
                    return Err(ImportError {
                        kind: ErrorKind::Structure,
                        file: file.into(),
                        line: p.row,
                        column: p.col,
                        message: format!("<BehaviorTree ID=\"{id}\"> is defined twice"),
                        help: Some("give each BehaviorTree a distinct ID".into()),
                    });
                }
                order.push(id.to_string());
            }
            "TreeNodesModel" => {
                for m in c.children().filter(|m| m.is_element()) {
                    let kind = match m.tag_name().name() {
                        "Action" | "Condition" => Kind::Leaf,
                        "Control" => Kind::Control,
                        "Decorator" => Kind::Decorator,
                        "SubTree" => Kind::SubTree,
                        _ => continue,
                    };
                    if let Some(id) = m.attribute("ID") {
                        model.insert(id.to_string(), kind);
                    }
                }
            }
            "include" => {
                let p = pos(c);
                return Err(ImportError {
                    kind: ErrorKind::Structure,
                    file: file.into(),
                    line: p.row,
                    column: p.col,
                    message: format!(
                        "<include path=\"{}\"> is not supported",
                        c.attribute("path").unwrap_or("")
                    ),
                    help: Some("paste the included trees into this file".into()),
                });
            }
            _ => {}
        }
    }
    if order.is_empty() {
        return Err(structure(
            file,
            "the file has no <BehaviorTree>".into(),
            Some("put the tree in <BehaviorTree ID=\"MainTree\">…</BehaviorTree>".into()),
        ));
    }
    let main = match root.attribute("main_tree_to_execute") {
        Some(m) => {
            if !trees.contains_key(m) {
                let help = crate::expr::suggest(m, &order)
                    .map(|s| format!("did you mean `{s}`?"))
                    .unwrap_or_else(|| format!("trees in this file: {}", order.join(", ")));
                let p = pos(root);
                return Err(ImportError {
                    kind: ErrorKind::Structure,
                    file: file.into(),
                    line: p.row,
                    column: p.col,
                    message: format!("main_tree_to_execute=\"{m}\" names no <BehaviorTree>"),
                    help: Some(help),
                });
            }
            m.to_string()
        }
        None => {
            if order.len() > 1 {
                let p = pos(root);
                warnings.push(Warning {
                    file: file.into(),
                    line: p.row,
                    message: format!(
                        "no main_tree_to_execute: importing the first tree, `{}`",
                        order[0]
                    ),
                });
            }
            order[0].clone()
        }
    };
    let known: Vec<String> = leaves.keys().cloned().collect();
    let mut ctx = Ctx {
        lines: &lines,
        limits,
        nodes: 0,
        next_suffix: HashMap::new(),
        file,
        opts,
        trees,
        tree_ids: order,
        model,
        leaves: &leaves,
        known,
        used: HashMap::new(),
        synthesised: Vec::new(),
        copies: Vec::new(),
        warnings,
    };
    let main_node = ctx.trees[main.as_str()];
    let mut stack = vec![main.clone()];
    let tree = ctx.tree_body(main_node, &mut stack, 0)?;

    // The leaves file with `tree` inserted before `leaves`.
    if spec.contains_key("tree") {
        ctx.warnings.push(Warning {
            file: leaves_file.clone(),
            line: 1,
            message: "the leaves file already has a `tree`; it is replaced".into(),
        });
    }
    spec.shift_remove("tree");
    let mut leaves_out = leaves.clone();
    for (name, success) in &ctx.synthesised {
        leaves_out.insert(name.clone(), json!({"condition": success.to_string()}));
    }
    for (copy, orig) in &ctx.copies {
        leaves_out.insert(copy.clone(), leaves[orig].clone());
    }
    let mut out = Map::new();
    let mut placed = false;
    for (k, v) in std::mem::take(&mut spec) {
        if k == "leaves" {
            out.insert("tree".into(), tree.clone());
            out.insert("leaves".into(), Value::Object(leaves_out.clone()));
            placed = true;
        } else {
            out.insert(k, v);
        }
    }
    if !placed {
        out.insert("tree".into(), tree);
        out.insert("leaves".into(), Value::Object(leaves_out));
    }
    let text = serde_json::to_string_pretty(&Value::Object(out)).unwrap_or_default() + "\n";
    // The result must be a valid spec: report the leaves file's problems here.
    if let Err(e) = crate::spec::parse_str(&text, &leaves_file) {
        let d = e.diagnostics.first();
        let more = e.diagnostics.len().saturating_sub(1);
        return Err(ImportError {
            kind: ErrorKind::Spec,
            file: leaves_file.clone(),
            line: 1,
            column: 1,
            message: format!(
                "the imported spec is not valid: {}{}{}",
                d.map_or(String::new(), |d| d.message.clone()),
                d.filter(|d| !d.path.is_empty())
                    .map_or(String::new(), |d| format!(" (at {})", d.path)),
                if more > 0 {
                    format!(" (and {more} more)")
                } else {
                    String::new()
                }
            ),
            help: d.and_then(|d| d.help.clone()).or(Some(
                "run `ctbt check` on the leaves file with a tree to see every problem".into(),
            )),
        });
    }
    Ok(Imported {
        spec: text,
        warnings: ctx.warnings,
    })
}
