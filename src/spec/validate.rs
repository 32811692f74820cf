//! Raw spec → [`Model`]: every name bound, every expression parsed and
//! type-checked, every problem reported with its place and a fix.

use super::diag::{Diagnostic, Snippet};
use super::model::*;
use super::raw::{
    composite_key, decorator_key, InvalidNode, RawCertificate, RawExitTime, RawLeaf, RawNode,
    RawSpec, NODE_KINDS,
};
use super::source::{index_path, key_path, SourceMap};
use crate::expr::{self, ExprId, ExprPool, Node, Resolve, Resolved, Type, VarId, VarKind};
use indexmap::IndexMap;
use std::collections::{HashMap, HashSet};

/// Deepest tree accepted (levels of composites and decorators).
pub const MAX_TREE_DEPTH: usize = 200;

/// Spec format versions this build reads.
pub const SPEC_VERSION: u32 = 1;

const RESERVED: [&str; 5] = ["and", "or", "not", "true", "false"];

/// What an expression may mention where it stands.
#[derive(Clone, Copy, PartialEq)]
enum Scope {
    /// Predicates, controls, defines: a function of the state only.
    State,
    /// Dynamics f(x, u): the inputs too.
    Dynamics,
}

struct Names<'a> {
    vars: &'a HashMap<String, VarId>,
    kinds: &'a HashMap<String, VarKind>,
    defines: &'a IndexMap<String, ExprId>,
    /// Values of the defines that are constant.
    values: &'a HashMap<String, f64>,
    /// Defines declared later than the one being parsed.
    later: &'a HashSet<String>,
    scope: Scope,
}

impl Resolve for Names<'_> {
    fn resolve(&self, name: &str) -> Resolved {
        if let Some(&e) = self.defines.get(name) {
            return Resolved::Term(e);
        }
        if self.later.contains(name) {
            return Resolved::Forbidden(
                "defines are read in order and this one comes later; move it above".into(),
            );
        }
        match (self.vars.get(name), self.kinds.get(name)) {
            (Some(_), Some(VarKind::Input)) if self.scope == Scope::State => Resolved::Forbidden(
                "inputs may appear only in `dynamics`; controllers, predicates and defines are functions of the state".into(),
            ),
            (Some(&v), _) => Resolved::Var(v),
            _ => Resolved::Unknown,
        }
    }

    fn candidates(&self) -> Vec<String> {
        // Only names allowed here: an input is no fix where inputs are refused.
        let allowed = |n: &&String| {
            self.scope != Scope::State
                || !matches!(self.kinds.get(n.as_str()), Some(VarKind::Input))
        };
        self.vars
            .keys()
            .filter(allowed)
            .chain(self.defines.keys())
            .cloned()
            .collect()
    }

    fn value(&self, name: &str) -> Option<f64> {
        self.values.get(name).copied()
    }
}

struct Validator<'a> {
    file: &'a str,
    source: &'a SourceMap,
    errors: Vec<Diagnostic>,
    warnings: Vec<Diagnostic>,
    pool: ExprPool,
    vars: HashMap<String, VarId>,
    kinds: HashMap<String, VarKind>,
    defines: IndexMap<String, ExprId>,
    /// Values of the constant defines (parameters and literals only).
    define_values: HashMap<String, f64>,
    /// The leaves the tree uses (a hash set: large trees load in linear time).
    used_leaves: HashSet<String>,
    /// See [`Model::written`].
    written: HashMap<ExprId, String>,
}

/// What every node of the tree is validated against, and the leaves met
/// so far (in pre-order: a leaf's index is its place in the model).
struct TreeContext<'r> {
    raw_leaves: &'r IndexMap<String, RawLeaf>,
    inputs: &'r [VarId],
    idle: &'r [ExprId],
    leaves: Vec<Leaf>,
}

/// Validates a deserialised spec. `file` names it in diagnostics.
pub fn validate(raw: RawSpec, file: &str, source: SourceMap) -> Result<Model, Vec<Diagnostic>> {
    let mut v = Validator::new(file, &source);
    v.version(raw.ctbt);
    let states = v.declare_all(&raw.state, "state", VarKind::State);
    let inputs = v.declare_all(&raw.input, "input", VarKind::Input);
    for (name, value) in &raw.params {
        v.declare(name, &key_path("params", name), VarKind::Param(*value));
    }
    v.defines(&raw.define);
    let dynamics = v.per_state(&raw.dynamics, &states, "dynamics");
    let idle = v.idle(&raw.idle, &inputs);
    let (domain, periodic) = v.domain(&raw, &states);
    let constraint = raw
        .constraint
        .as_deref()
        .and_then(|c| v.expr(c, "constraint", Scope::State, Type::Boolean));
    let mut cx = TreeContext {
        raw_leaves: &raw.leaves,
        inputs: &inputs,
        idle: &idle,
        leaves: Vec::new(),
    };
    let tree = v.tree(&raw.tree, "tree", 0, &mut cx);
    let leaves = cx.leaves;
    v.unused_leaves(&raw.leaves, &inputs, &idle);
    let prepares = v.prepares(&raw.prepares, &leaves);
    if !v.errors.is_empty() {
        return Err(v.errors);
    }
    let tree = tree.ok_or_else(Vec::new)?;
    let (pool, warnings, written) = (v.pool, v.warnings, v.written);
    Ok(Model {
        name: raw.name,
        description: raw.description,
        file: file.to_string(),
        pool,
        states,
        inputs,
        dynamics,
        idle,
        domain,
        periodic,
        constraint,
        leaves,
        tree,
        prepares,
        source: source.clone(),
        warnings,
        written,
    })
}

impl<'a> Validator<'a> {
    fn new(file: &'a str, source: &'a SourceMap) -> Self {
        Validator {
            file,
            source,
            errors: vec![],
            warnings: vec![],
            pool: ExprPool::new(),
            vars: HashMap::new(),
            kinds: HashMap::new(),
            defines: IndexMap::new(),
            define_values: HashMap::new(),
            used_leaves: HashSet::new(),
            written: HashMap::new(),
        }
    }

    /// The spec's `ctbt` version is the one this ctbt reads.
    fn version(&mut self, version: u32) {
        if version != SPEC_VERSION {
            self.error(
                "ctbt",
                format!("unsupported spec version {version}"),
                Some(format!(
                    "this ctbt reads version {SPEC_VERSION}; write \"ctbt\": {SPEC_VERSION}"
                )),
            );
        }
    }

    /// A warning for each leaf the tree does not use; each is validated all
    /// the same: a broken leaf is an error wherever it stands (and `ctbt
    /// import` copies leaves files whole).
    fn unused_leaves(
        &mut self,
        leaves: &IndexMap<String, RawLeaf>,
        inputs: &[VarId],
        idle: &[ExprId],
    ) {
        for (name, raw_leaf) in leaves {
            if !self.used_leaves.contains(name) {
                self.warn(
                    &key_path("leaves", name),
                    format!("leaf `{name}` is not used in the tree"),
                );
                let _ = self.leaf(name, raw_leaf, inputs, idle);
            }
        }
    }

    fn diag(&self, path: &str, message: String, help: Option<String>) -> Diagnostic {
        Diagnostic {
            file: self.file.to_string(),
            pos: self.source.nearest(path),
            path: path.to_string(),
            message,
            help,
            snippet: None,
        }
    }

    fn error(&mut self, path: &str, message: String, help: Option<String>) {
        let d = self.diag(path, message, help);
        self.errors.push(d);
    }

    fn warn(&mut self, path: &str, message: String) {
        let d = self.diag(path, message, None);
        self.warnings.push(d);
    }

    fn declare_all(&mut self, names: &[String], what: &str, kind: VarKind) -> Vec<VarId> {
        names
            .iter()
            .enumerate()
            .filter_map(|(i, n)| self.declare(n, &index_path(what, i), kind))
            .collect()
    }

    fn declare(&mut self, name: &str, path: &str, kind: VarKind) -> Option<VarId> {
        let valid = name
            .chars()
            .next()
            .is_some_and(|c| c.is_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_alphanumeric() || c == '_');
        if !valid {
            self.error(
                path,
                format!("`{name}` is not a valid name"),
                Some("names start with a letter or `_` and contain letters, digits and `_`".into()),
            );
            return None;
        }
        if RESERVED.contains(&name) || expr::is_function(name) {
            self.error(
                path,
                format!("`{name}` is reserved"),
                Some("choose another name".into()),
            );
            return None;
        }
        if self.kinds.contains_key(name) {
            self.error(
                path,
                format!("`{name}` is declared twice"),
                Some("state, input, parameter and define names share one namespace".into()),
            );
            return None;
        }
        if let VarKind::Param(value) = kind {
            if !value.is_finite() {
                self.error(
                    path,
                    format!("parameter `{name}` is not a finite number"),
                    None,
                );
            }
        }
        let id = self.pool.add_var(name, kind);
        self.vars.insert(name.to_string(), id);
        self.kinds.insert(name.to_string(), kind);
        Some(id)
    }

    fn defines(&mut self, raw: &IndexMap<String, String>) {
        let mut later: HashSet<String> = raw.keys().cloned().collect();
        for (name, text) in raw {
            later.remove(name);
            let path = key_path("define", name);
            if self.kinds.contains_key(name) || self.defines.contains_key(name) {
                self.error(
                    &path,
                    format!("`{name}` is declared twice"),
                    Some("state, input, parameter and define names share one namespace".into()),
                );
                continue;
            }
            if RESERVED.contains(&name.as_str()) || expr::is_function(name) {
                self.error(
                    &path,
                    format!("`{name}` is reserved"),
                    Some("choose another name".into()),
                );
                continue;
            }
            let names = Names {
                vars: &self.vars,
                kinds: &self.kinds,
                defines: &self.defines,
                values: &self.define_values,
                later: &later,
                scope: Scope::State,
            };
            match expr::parse_value(text, &self.pool, &names) {
                Ok(expr::ParsedValue { term: e, value, .. }) => {
                    // A term stands for its define's name in messages, unless
                    // it is a constant or a bare name (an alias).
                    let alias = matches!(self.pool.node(e), Node::Var(_) | Node::Num(_));
                    if value.is_none() && !alias {
                        self.written.entry(e).or_insert_with(|| name.clone());
                    }
                    self.defines.insert(name.clone(), e);
                    if let Some(x) = value {
                        self.define_values.insert(name.clone(), x);
                    }
                }
                Err(err) => self.expr_error(&path, text, err),
            }
        }
    }

    fn expr_error(&mut self, path: &str, text: &str, err: expr::ParseError) {
        let mut d = self.diag(path, err.message, err.help);
        d.snippet = Some(Snippet {
            text: text.to_string(),
            column: err.column,
            width: err.width,
        });
        self.errors.push(d);
    }

    /// Parses an expression of type `ty` at JSON path `path`.
    fn expr(&mut self, text: &str, path: &str, scope: Scope, ty: Type) -> Option<ExprId> {
        let none = HashSet::new();
        let names = Names {
            vars: &self.vars,
            kinds: &self.kinds,
            defines: &self.defines,
            values: &self.define_values,
            later: &none,
            scope,
        };
        match expr::parse_strict(text, &self.pool, &names, ty) {
            Ok(e) => {
                self.written
                    .entry(e)
                    .or_insert_with(|| text.trim().to_string());
                Some(e)
            }
            Err(err) => {
                self.expr_error(path, text, err);
                None
            }
        }
    }

    /// One numeric term per state, from a map keyed by state names.
    fn per_state(
        &mut self,
        raw: &IndexMap<String, String>,
        states: &[VarId],
        what: &str,
    ) -> Vec<ExprId> {
        let names: Vec<String> = states
            .iter()
            .map(|s| self.pool.var(*s).name.clone())
            .collect();
        self.unknown_keys(raw.keys(), &names, what, "state variable");
        let mut out = Vec::new();
        for name in &names {
            match raw.get(name) {
                Some(text) => {
                    let e = self.expr(text, &key_path(what, name), Scope::Dynamics, Type::Number);
                    out.push(e.unwrap_or_else(|| self.pool.num(0.0)));
                }
                None => {
                    self.error(
                        what,
                        format!("state `{name}` has no dynamics"),
                        Some(format!(
                            "add \"{name}\": \"...\" to `{what}` (write \"0\" for a constant)"
                        )),
                    );
                }
            }
        }
        out
    }

    fn unknown_keys<'k>(
        &mut self,
        keys: impl Iterator<Item = &'k String>,
        known: &[String],
        what: &str,
        kind: &str,
    ) {
        let set: HashSet<&String> = known.iter().collect();
        for k in keys {
            if !set.contains(k) {
                let help = expr::suggest(k, known)
                    .map(|s| format!("did you mean `{s}`?"))
                    .or_else(|| Some(format!("known: {}", known.join(", "))));
                self.error(
                    &key_path(what, k),
                    format!(
                        "`{k}` is not {} {kind}",
                        if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
                            "an"
                        } else {
                            "a"
                        }
                    ),
                    help,
                );
            }
        }
    }

    fn idle(&mut self, raw: &IndexMap<String, String>, inputs: &[VarId]) -> Vec<ExprId> {
        self.controls(raw, inputs, "idle", None)
    }

    /// One control term per input; `fallback` supplies omitted ones (the
    /// idle controller), else 0.
    fn controls(
        &mut self,
        raw: &IndexMap<String, String>,
        inputs: &[VarId],
        path: &str,
        fallback: Option<&[ExprId]>,
    ) -> Vec<ExprId> {
        let names: Vec<String> = inputs
            .iter()
            .map(|s| self.pool.var(*s).name.clone())
            .collect();
        self.unknown_keys(raw.keys(), &names, path, "input");
        let mut out = Vec::new();
        for (k, name) in names.iter().enumerate() {
            let e = match raw.get(name) {
                Some(text) => self.expr(text, &key_path(path, name), Scope::State, Type::Number),
                None => fallback.and_then(|f| f.get(k).copied()),
            };
            out.push(e.unwrap_or_else(|| self.pool.num(0.0)));
        }
        out
    }

    fn domain(&mut self, raw: &RawSpec, states: &[VarId]) -> (Vec<Option<(f64, f64)>>, Vec<bool>) {
        let names: Vec<String> = states
            .iter()
            .map(|s| self.pool.var(*s).name.clone())
            .collect();
        self.unknown_keys(raw.domain.keys(), &names, "domain", "state variable");
        let mut domain = Vec::new();
        for name in &names {
            let b = raw.domain.get(name).map(|[lo, hi]| (*lo, *hi));
            if let Some((lo, hi)) = b {
                if !(lo.is_finite() && hi.is_finite()) || lo > hi {
                    self.error(
                        &key_path("domain", name),
                        format!("the domain of `{name}` is [{lo}, {hi}]"),
                        Some("give finite bounds [lo, hi] with lo <= hi".into()),
                    );
                }
            }
            domain.push(b);
        }
        let mut periodic = vec![false; names.len()];
        for (i, p) in raw.periodic.iter().enumerate() {
            let path = index_path("periodic", i);
            match names.iter().position(|n| n == p) {
                Some(k) if domain[k].is_some() => periodic[k] = true,
                Some(_) => self.error(&path, format!("periodic `{p}` has no domain"), Some(format!("give its period as \"domain\": {{\"{p}\": [-3.141592653589793, 3.141592653589793]}}"))),
                None => {
                    let help = expr::suggest(p, &names).map(|s| format!("did you mean `{s}`?"));
                    self.error(&path, format!("`{p}` is not a state variable"), help);
                }
            }
        }
        (domain, periodic)
    }

    /// The tree node at `path`, `depth` levels below the root.
    fn tree(
        &mut self,
        node: &RawNode,
        path: &str,
        depth: usize,
        cx: &mut TreeContext,
    ) -> Option<NodeSpec> {
        if depth > MAX_TREE_DEPTH {
            self.error(
                path,
                format!("the tree is deeper than {MAX_TREE_DEPTH} levels"),
                Some("flatten nested sequences or fallbacks of the same kind".into()),
            );
            return None;
        }
        match node {
            RawNode::Leaf { leaf, keyed } => {
                let at = if *keyed {
                    key_path(path, "leaf")
                } else {
                    path.to_string()
                };
                self.leaf_ref(leaf, &at, cx)
            }
            RawNode::Composite {
                kind,
                children,
                name,
            } => self.composite(*kind, children, name, path, depth, cx),
            RawNode::Decorator { kind, child, name } => {
                let child_path = key_path(path, decorator_key(*kind));
                let child = self.tree(child, &child_path, depth + 1, cx)?;
                Some(NodeSpec::Decorator {
                    kind: *kind,
                    name: name.clone(),
                    child: Box::new(child),
                    path: path.to_string(),
                })
            }
            RawNode::Invalid(problem) => self.invalid_node(problem, path, depth, cx),
        }
    }

    fn composite(
        &mut self,
        kind: CompositeKind,
        children: &[RawNode],
        name: &Option<String>,
        path: &str,
        depth: usize,
        cx: &mut TreeContext,
    ) -> Option<NodeSpec> {
        let child_path = key_path(path, composite_key(kind));
        let children: Vec<Option<NodeSpec>> = children
            .iter()
            .enumerate()
            .map(|(i, c)| self.tree(c, &index_path(&child_path, i), depth + 1, cx))
            .collect();
        Some(NodeSpec::Composite {
            kind,
            name: name.clone(),
            children: children.into_iter().collect::<Option<Vec<_>>>()?,
            path: path.to_string(),
        })
    }

    /// Reports a node the format does not allow (and validates what it
    /// holds that is well formed).
    fn invalid_node(
        &mut self,
        problem: &InvalidNode,
        path: &str,
        depth: usize,
        cx: &mut TreeContext,
    ) -> Option<NodeSpec> {
        let (at, message, help) = match problem {
            InvalidNode::NameNotAString(node) => {
                self.error(
                    &key_path(path, "name"),
                    "a node name must be a string".into(),
                    None,
                );
                return self.tree(node, path, depth, cx);
            }
            InvalidNode::NotANode => (
                path.to_string(),
                "a tree node must be a leaf name or an object".into(),
                Some(FORMS.into()),
            ),
            InvalidNode::KindCount(n) => (
                path.to_string(),
                format!("a tree node needs exactly one of `leaf`, `sequence`, `fallback`, `not`, `force_success`, `force_failure`; found {n}"),
                Some(FORMS.into()),
            ),
            InvalidNode::NotAnArray(kind) => {
                let key = composite_key(*kind);
                (
                    key_path(path, key),
                    format!("`{key}` takes an array of child nodes"),
                    None,
                )
            }
            InvalidNode::NoChildren(kind) => {
                let key = composite_key(*kind);
                (
                    key_path(path, key),
                    format!("a `{key}` needs at least one child"),
                    None,
                )
            }
            InvalidNode::LeafNotAName => (
                key_path(path, "leaf"),
                "`leaf` takes a leaf name".into(),
                None,
            ),
            InvalidNode::UnknownKind(other) => {
                let forms = NODE_KINDS.map(String::from);
                let help = expr::suggest(other, &forms)
                    .map(|s| format!("did you mean `{s}`?"))
                    .unwrap_or_else(|| FORMS.into());
                (
                    key_path(path, other),
                    format!("unknown node kind `{other}`"),
                    Some(help),
                )
            }
        };
        self.error(&at, message, help);
        None
    }

    fn leaf_ref(&mut self, name: &str, path: &str, cx: &mut TreeContext) -> Option<NodeSpec> {
        let Some(raw) = cx.raw_leaves.get(name) else {
            let known: Vec<String> = cx.raw_leaves.keys().cloned().collect();
            let help = expr::suggest(name, &known)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| {
                    format!(
                        "define it under `leaves`; known leaves: {}",
                        known.join(", ")
                    )
                });
            self.error(path, format!("unknown leaf `{name}`"), Some(help));
            return None;
        };
        if self.used_leaves.contains(name) {
            self.error(
                path,
                format!("leaf `{name}` is used twice in the tree"),
                Some("each tree vertex is one node: define a second leaf with its own name".into()),
            );
            return None;
        }
        // Marked used even when invalid: its errors are reported once.
        self.used_leaves.insert(name.to_string());
        let leaf = self.leaf(name, raw, cx.inputs, cx.idle)?;
        cx.leaves.push(leaf);
        Some(NodeSpec::Leaf {
            leaf: cx.leaves.len() - 1,
            path: path.to_string(),
        })
    }

    fn leaf(
        &mut self,
        name: &str,
        raw: &RawLeaf,
        inputs: &[VarId],
        idle: &[ExprId],
    ) -> Option<Leaf> {
        let path = key_path("leaves", name);
        let p = |k: &str| key_path(&path, k);
        if let Some(cond) = &raw.condition {
            let extra = !raw.control.is_empty()
                || raw.success.is_some()
                || raw.failure.is_some()
                || raw.running.is_some()
                || raw.exit_time.is_some();
            if extra {
                self.error(&path, format!("condition leaf `{name}` also has action fields"), Some("a condition has only `condition`; write an action leaf with `success`/`failure` instead".into()));
            }
            let success = self.expr(cond, &p("condition"), Scope::State, Type::Boolean)?;
            let failure = self.pool.not(success);
            return Some(Leaf {
                name: name.into(),
                kind: LeafKind::Condition,
                control: idle.to_vec(),
                success,
                failure,
                running: None,
                exit_time: None,
                path,
            });
        }
        let control = self.controls(&raw.control, inputs, &p("control"), Some(idle));
        let Some(success_text) = &raw.success else {
            self.error(
                &path,
                format!("leaf `{name}` has no `success`"),
                Some("add \"success\": \"<condition>\" (or make it a `condition` leaf)".into()),
            );
            return None;
        };
        let success = self.expr(success_text, &p("success"), Scope::State, Type::Boolean);
        let failure = match &raw.failure {
            Some(f) => self.expr(f, &p("failure"), Scope::State, Type::Boolean),
            None => Some(self.pool.bool(false)),
        };
        let running = raw
            .running
            .as_ref()
            .map(|r| self.expr(r, &p("running"), Scope::State, Type::Boolean));
        let exit_time = raw
            .exit_time
            .as_ref()
            .and_then(|e| self.exit_time(e, &p("exit_time")));
        Some(Leaf {
            name: name.into(),
            kind: LeafKind::Action,
            control,
            success: success?,
            failure: failure?,
            running: running.flatten(),
            exit_time,
            path,
        })
    }

    fn exit_time(&mut self, raw: &RawExitTime, path: &str) -> Option<ExitTime> {
        match raw {
            RawExitTime::Assume(tau) if tau.is_finite() && *tau > 0.0 => {
                Some(ExitTime::Assume(*tau))
            }
            RawExitTime::Assume(tau) => {
                self.error(
                    &key_path(path, "assume"),
                    format!("assumed exit time {tau} is not a positive number"),
                    Some("give τ > 0 in seconds".into()),
                );
                None
            }
            RawExitTime::Progress(c) => self
                .certificate(c, &key_path(path, "progress"))
                .map(ExitTime::Progress),
            RawExitTime::Decay(c) => self
                .certificate(c, &key_path(path, "decay"))
                .map(ExitTime::Decay),
        }
    }

    fn certificate(&mut self, raw: &RawCertificate, path: &str) -> Option<Certificate> {
        let v = self.expr(&raw.v, &key_path(path, "V"), Scope::State, Type::Number);
        if !(raw.rate.is_finite() && raw.rate > 0.0) {
            self.error(
                &key_path(path, "rate"),
                format!("rate {} is not a positive number", raw.rate),
                None,
            );
            return None;
        }
        let bounds = raw.bounds.map(|[lo, hi]| (lo, hi));
        if let Some((lo, hi)) = bounds {
            if lo > hi {
                self.error(
                    &key_path(path, "bounds"),
                    format!("bounds [{lo}, {hi}] have lo > hi"),
                    None,
                );
            }
        }
        Some(Certificate {
            v: v?,
            rate: raw.rate,
            bounds,
        })
    }

    fn prepares(&mut self, raw: &[[String; 2]], leaves: &[Leaf]) -> Vec<(usize, usize)> {
        let names: Vec<String> = leaves.iter().map(|l| l.name.clone()).collect();
        let index: HashMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let mut out = Vec::new();
        for (i, [a, b]) in raw.iter().enumerate() {
            let mut find = |n: &String, k: usize| {
                let found = index.get(n.as_str()).copied();
                if found.is_none() {
                    let help = expr::suggest(n, &names).map(|s| format!("did you mean `{s}`?"));
                    self.error(
                        &index_path(&index_path("prepares", i), k),
                        format!("`{n}` is not a leaf of the tree"),
                        help,
                    );
                }
                found
            };
            if let (Some(x), Some(y)) = (find(a, 0), find(b, 1)) {
                out.push((x, y));
            }
        }
        out
    }
}

const FORMS: &str = "node forms: \"leaf_name\", {\"leaf\": name}, {\"sequence\": [..]}, {\"fallback\": [..]}, {\"not\": node}, {\"force_success\": node}, {\"force_failure\": node}";

#[cfg(test)]
mod tests {
    /// Every ill-formed node of a tree is reported, in pre-order, at its
    /// JSON path and position, together with the leaves' own problems.
    #[test]
    fn every_tree_problem_is_reported_in_order_at_its_path() {
        let text = r#"{"ctbt": 1, "name": "t", "state": ["x"], "dynamics": {"x": "0"},
 "tree": {"sequence": [{"name": 1}, {"fallback": [], "name": "x"}, null, "nope", {"leaf": 3}, {"sequnce": ["a"]}, {"not": "c"}]},
 "leaves": {"a": {"success": "x > 1"}, "c": {"success": "x > 3", "failure": "x < zz"}}}"#;
        let errors = super::super::parse_str(text, "t.json")
            .unwrap_err()
            .diagnostics;
        let got: Vec<(&str, usize, usize)> = errors
            .iter()
            .map(|d| (d.path.as_str(), d.pos.line, d.pos.column))
            .collect();
        assert_eq!(
            got,
            [
                ("tree.sequence[0].name", 2, 33),
                ("tree.sequence[0]", 2, 24),
                ("tree.sequence[1].fallback", 2, 50),
                ("tree.sequence[2]", 2, 68),
                ("tree.sequence[3]", 2, 74),
                ("tree.sequence[4].leaf", 2, 91),
                ("tree.sequence[5].sequnce", 2, 107),
                ("leaves.c.failure", 3, 77),
            ]
        );
        assert!(errors[6].help.as_deref() == Some("did you mean `sequence`?"));
        assert!(errors[1].message.ends_with("found 0"));
    }
}
