//! The spec file as written (docs/spec-format.md), before validation.
//! These types are the compatibility promise of the input format.
//!
//! The `///` comments on fields become the descriptions of
//! specs/schema/spec.schema.json (`ctbt schema spec`): write them for users.

use super::model::{CompositeKind, DecoratorKind};
use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

/// A continuous-time behavior tree with its plant: the state, inputs and
/// dynamics, the analysed space, the tree and its leaves. Every expression is
/// a string in ctbt's expression language (docs/spec-format.md).
//
// Serialising writes the fields in this order and leaves out those that are
// at their defaults (empty maps and lists, absent options); `extend` keeps
// the defaults in the JSON Schema, which `skip_serializing_if` hides.
#[derive(Deserialize, Serialize, Debug, Clone, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "ctbt spec (version 1)")]
pub struct RawSpec {
    /// The URI or path of a JSON Schema, for editors (for example
    /// `specs/schema/spec.schema.json`). ctbt ignores it.
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("default" = null))]
    pub schema: Option<String>,
    /// Spec format version; must be 1.
    pub ctbt: u32,
    /// The design's name, printed in reports.
    pub name: String,
    /// Free text about the design; ctbt ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("default" = null))]
    pub description: Option<String>,
    /// Names of the state variables x, in order.
    pub state: Vec<String>,
    /// Names of the control inputs u. Inputs may appear only in `dynamics`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schemars(extend("default" = []))]
    pub input: Vec<String>,
    /// Named constants (finite numbers), usable in every expression.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    #[schemars(extend("default" = {}))]
    pub params: IndexMap<String, f64>,
    /// Named expressions over states and params (and earlier defines), usable
    /// in every later expression as if written out.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    #[schemars(extend("default" = {}))]
    pub define: IndexMap<String, String>,
    /// The plant ẋ = f(x, u): one expression per state variable, over states,
    /// inputs, params and defines.
    pub dynamics: IndexMap<String, String>,
    /// A box [lo, hi] per state variable. Needed for simulation, sampling and
    /// periodic states; the analysis is restricted to it.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    #[schemars(extend("default" = {}))]
    pub domain: IndexMap<String, [f64; 2]>,
    /// State variables that are angles: their `domain` is one period, and a
    /// trajectory leaving one end re-enters at the other.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schemars(extend("default" = []))]
    pub periodic: Vec<String>,
    /// A boolean expression: the analysed space is the domain box where it
    /// holds. ctbt checks that the closed loop cannot leave it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("default" = null))]
    pub constraint: Option<String>,
    /// The controller of condition leaves and the value of every input a leaf's
    /// `control` omits; an input missing here is 0.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    #[schemars(extend("default" = {}))]
    pub idle: IndexMap<String, String>,
    /// The tree: a leaf name, or an object with exactly one of `leaf`,
    /// `sequence`, `fallback`, `not`, `force_success`, `force_failure`.
    /// Ill-formed nodes are reported by ctbt itself, with the node's
    /// position and a fix, rather than as a schema error.
    // (Read into a typed `RawNode` that keeps ill-formed nodes for
    // validation to report.)
    #[schemars(with = "NodeForm")]
    pub tree: RawNode,
    /// The leaves by name: action leaves (`control`, `success`, ...) or
    /// condition leaves (`condition`). Each leaf is used at most once in
    /// `tree`; every leaf is validated even if the tree does not use it.
    pub leaves: IndexMap<String, RawLeaf>,
    /// A claimed "prepares" order: [before, after] pairs of leaves. ctbt
    /// checks it against the order it derives from the dynamics.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schemars(extend("default" = []))]
    pub prepares: Vec<[String; 2]>,
}

/// An action leaf (control + predicates) or a condition leaf.
//
// Serialising writes an action leaf's `control` even when empty (a scaffold
// shows where the controller goes) and a condition leaf's only when it has
// one (which validation then refuses).
#[derive(Deserialize, Debug, Clone, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawLeaf {
    /// Makes this a condition leaf: success where the boolean expression
    /// holds, failure elsewhere, never running, idle controller. A condition
    /// leaf has no other field.
    #[serde(default)]
    pub condition: Option<String>,
    /// The controller u_i(x): one expression per input, over states, params
    /// and defines. Omitted inputs take `idle`.
    #[serde(default)]
    pub control: IndexMap<String, String>,
    /// Where the leaf returns success (boolean expression). Required for an
    /// action leaf.
    #[serde(default)]
    pub success: Option<String>,
    /// Where the leaf returns failure (boolean expression); default `false`.
    #[serde(default)]
    pub failure: Option<String>,
    /// Where the leaf returns running (boolean expression). When omitted it
    /// is everything outside success and failure; when given, ctbt checks
    /// that success, failure and running partition the space.
    #[serde(default)]
    pub running: Option<String>,
    /// How long the leaf may stay active before it hands over or succeeds
    /// (τ_i of Theorem 4): an assumption or a certificate.
    // (`skip_serializing_if` only keeps the schema as it was, without a
    // default: this struct's `Serialize` is written by hand below.)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_time: Option<RawExitTime>,
}

impl RawLeaf {
    /// A condition leaf: success where `expression` holds.
    pub fn condition(expression: impl Into<String>) -> RawLeaf {
        RawLeaf {
            condition: Some(expression.into()),
            ..RawLeaf::default()
        }
    }
}

impl Serialize for RawLeaf {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let write_control = self.condition.is_none() || !self.control.is_empty();
        let mut map = serializer.serialize_map(None)?;
        if let Some(c) = &self.condition {
            map.serialize_entry("condition", c)?;
        }
        if write_control {
            map.serialize_entry("control", &self.control)?;
        }
        let optional = [
            ("success", &self.success),
            ("failure", &self.failure),
            ("running", &self.running),
        ];
        for (key, value) in optional {
            if let Some(v) = value {
                map.serialize_entry(key, v)?;
            }
        }
        if let Some(e) = &self.exit_time {
            map.serialize_entry("exit_time", e)?;
        }
        map.end()
    }
}

/// How a leaf's exit time τ_i (Theorem 4, H2) is obtained.
#[derive(Deserialize, Serialize, Debug, Clone, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum RawExitTime {
    /// τ in seconds (> 0), taken from the spec and reported as an assumption
    /// (verdict `assumed`); ctbt or simulation may still refute it.
    Assume(f64),
    /// A certificate V with dV/dt ≤ −rate wherever the leaf is active
    /// outside the root's success region; τ = (V_hi − V_lo)/rate.
    Progress(RawCertificate),
    /// A certificate V with dV/dt ≤ −rate·V and V ≥ V_lo > 0 wherever the
    /// leaf is active outside the root's success region; τ = ln(V_hi/V_lo)/rate.
    Decay(RawCertificate),
}

/// An exit-time certificate (docs/certificates.md).
#[derive(Deserialize, Serialize, Debug, Clone, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawCertificate {
    /// The certificate function V(x): a continuous expression over states,
    /// params and defines (continuous across the wrap of a periodic state).
    #[serde(rename = "V")]
    pub v: String,
    /// The rate (> 0): c for `progress`, λ for `decay`.
    pub rate: f64,
    /// [V_lo, V_hi]: bounds of V where the leaf is active outside the root's
    /// success region. ctbt checks them; when omitted it tries to compute
    /// them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("default" = null))]
    pub bounds: Option<[f64; 2]>,
}

/// A tree node: a leaf name, `{"leaf": name}`, a composite (`sequence`,
/// `fallback`: an array of at least one child) or a decorator (`not`,
/// `force_success`, `force_failure`: one child). Composites and decorators
/// may carry a `name`, used in reports.
/// For the JSON Schema only (validation reads the JSON by hand to give
/// better messages).
#[derive(JsonSchema)]
#[serde(untagged, deny_unknown_fields)]
#[allow(dead_code)] // never built: it only describes the JSON
enum NodeForm {
    /// A leaf name (a key of `leaves`).
    Name(String),
    /// A leaf, by name.
    Leaf {
        /// A key of `leaves`.
        leaf: String,
    },
    /// Sequence (→): ticks its children in order and returns the first
    /// status that is not success; success when all succeed.
    Sequence {
        /// The children, in order (at least one).
        sequence: Vec<NodeForm>,
        /// A name for reports (default `sequence#<id>`).
        #[serde(default)]
        name: Option<String>,
    },
    /// Fallback (?): ticks its children in order and returns the first
    /// status that is not failure; failure when all fail.
    Fallback {
        /// The children, in order (at least one).
        fallback: Vec<NodeForm>,
        /// A name for reports (default `fallback#<id>`).
        #[serde(default)]
        name: Option<String>,
    },
    /// Inverter: swaps success and failure of its child; running stays
    /// running.
    Not {
        /// The child.
        not: Box<NodeForm>,
        /// A name for reports.
        #[serde(default)]
        name: Option<String>,
    },
    /// Returns success wherever its child returns success or failure;
    /// running stays running.
    ForceSuccess {
        /// The child.
        force_success: Box<NodeForm>,
        /// A name for reports.
        #[serde(default)]
        name: Option<String>,
    },
    /// Returns failure wherever its child returns success or failure;
    /// running stays running.
    ForceFailure {
        /// The child.
        force_failure: Box<NodeForm>,
        /// A name for reports.
        #[serde(default)]
        name: Option<String>,
    },
}

/// A tree node as written: the node forms of docs/spec-format.md, typed.
///
/// Reading never fails on a node's form: a form the format does not allow
/// becomes [`RawNode::Invalid`], which validation reports at its JSON path
/// together with every other problem of the spec (serde's untagged enums
/// would stop at the first and say only "did not match any variant").
/// Writing gives the JSON the node was read from (except for a `name` on a
/// `{"leaf": …}` object, which means nothing and is dropped).
#[derive(Debug, Clone, PartialEq)]
pub enum RawNode {
    /// A leaf by name: `"name"`, or `{"leaf": "name"}` when `keyed`.
    Leaf { leaf: String, keyed: bool },
    /// `{"sequence": [...]}` or `{"fallback": [...]}`.
    Composite {
        kind: CompositeKind,
        children: Vec<RawNode>,
        name: Option<String>,
    },
    /// `{"not": node}`, `{"force_success": node}`, `{"force_failure": node}`.
    Decorator {
        kind: DecoratorKind,
        child: Box<RawNode>,
        name: Option<String>,
    },
    /// A node the format does not allow, kept for validation to report.
    Invalid(InvalidNode),
}

/// What is wrong with a tree node (see [`RawNode::Invalid`]).
#[derive(Debug, Clone, PartialEq)]
pub enum InvalidNode {
    /// Neither a string nor an object.
    NotANode,
    /// An object with `count` node-kind keys instead of one.
    KindCount(usize),
    /// An object whose one key is no node kind.
    UnknownKind(String),
    /// A composite whose value is not an array.
    NotAnArray(CompositeKind),
    /// A composite without children.
    NoChildren(CompositeKind),
    /// `{"leaf": …}` with something other than a string.
    LeafNotAName,
    /// A node whose `name` is not a string; the node itself (read without
    /// its name) may be fine or have problems of its own.
    NameNotAString(Box<RawNode>),
}

/// The key of a composite kind in the JSON.
pub fn composite_key(kind: CompositeKind) -> &'static str {
    match kind {
        CompositeKind::Sequence => "sequence",
        CompositeKind::Fallback => "fallback",
    }
}

/// The key of a decorator kind in the JSON.
pub fn decorator_key(kind: DecoratorKind) -> &'static str {
    match kind {
        DecoratorKind::Not => "not",
        DecoratorKind::ForceSuccess => "force_success",
        DecoratorKind::ForceFailure => "force_failure",
    }
}

/// The keys that make a node, in the order the format lists them.
pub const NODE_KINDS: [&str; 6] = [
    "leaf",
    "sequence",
    "fallback",
    "not",
    "force_success",
    "force_failure",
];

impl RawNode {
    /// A leaf by name, written as a string.
    pub fn leaf(name: impl Into<String>) -> RawNode {
        RawNode::Leaf {
            leaf: name.into(),
            keyed: false,
        }
    }

    /// A sequence or fallback without a name.
    pub fn composite(kind: CompositeKind, children: Vec<RawNode>) -> RawNode {
        RawNode::Composite {
            kind,
            children,
            name: None,
        }
    }

    /// A decorator without a name.
    pub fn decorator(kind: DecoratorKind, child: RawNode) -> RawNode {
        RawNode::Decorator {
            kind,
            child: Box::new(child),
            name: None,
        }
    }

    /// The node with `name` (for reports) if it is a composite or decorator.
    pub fn named(mut self, new: Option<String>) -> RawNode {
        if let RawNode::Composite { name, .. } | RawNode::Decorator { name, .. } = &mut self {
            *name = new;
        }
        self
    }

    /// Reads one node (and its subtree) from JSON; never fails.
    fn from_json(value: serde_json::Value) -> RawNode {
        use serde_json::Value;
        let mut obj = match value {
            Value::String(leaf) => return RawNode::leaf(leaf),
            Value::Object(obj) => obj,
            _ => return RawNode::Invalid(InvalidNode::NotANode),
        };
        let name = obj.shift_remove("name");
        let node = Self::from_object(obj);
        match name {
            None => node,
            Some(Value::String(s)) => node.named(Some(s)),
            Some(_) => RawNode::Invalid(InvalidNode::NameNotAString(Box::new(node))),
        }
    }

    /// A node object without its `name`.
    fn from_object(obj: serde_json::Map<String, serde_json::Value>) -> RawNode {
        use serde_json::Value;
        let invalid = RawNode::Invalid;
        if obj.len() != 1 {
            return invalid(InvalidNode::KindCount(obj.len()));
        }
        let Some((key, value)) = obj.into_iter().next() else {
            return invalid(InvalidNode::KindCount(0));
        };
        let composite = match key.as_str() {
            "sequence" => Some(CompositeKind::Sequence),
            "fallback" => Some(CompositeKind::Fallback),
            _ => None,
        };
        if let Some(kind) = composite {
            return match value {
                Value::Array(items) if items.is_empty() => invalid(InvalidNode::NoChildren(kind)),
                Value::Array(items) => {
                    RawNode::composite(kind, items.into_iter().map(Self::from_json).collect())
                }
                _ => invalid(InvalidNode::NotAnArray(kind)),
            };
        }
        let decorator = match key.as_str() {
            "not" => DecoratorKind::Not,
            "force_success" => DecoratorKind::ForceSuccess,
            "force_failure" => DecoratorKind::ForceFailure,
            "leaf" => {
                return match value {
                    Value::String(leaf) => RawNode::Leaf { leaf, keyed: true },
                    _ => invalid(InvalidNode::LeafNotAName),
                }
            }
            _ => return invalid(InvalidNode::UnknownKind(key)),
        };
        RawNode::decorator(decorator, Self::from_json(value))
    }
}

impl<'de> Deserialize<'de> for RawNode {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        serde_json::Value::deserialize(deserializer).map(RawNode::from_json)
    }
}

impl Serialize for RawNode {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let (key, name) = match self {
            RawNode::Leaf { leaf, keyed: false } => return serializer.serialize_str(leaf),
            RawNode::Leaf { keyed: true, .. } => ("leaf", &None),
            RawNode::Composite { kind, name, .. } => (composite_key(*kind), name),
            RawNode::Decorator { kind, name, .. } => (decorator_key(*kind), name),
            RawNode::Invalid(_) => {
                return Err(serde::ser::Error::custom(
                    "a tree node the spec format does not allow cannot be written",
                ))
            }
        };
        let mut map = serializer.serialize_map(None)?;
        match self {
            RawNode::Leaf { leaf, .. } => map.serialize_entry(key, leaf)?,
            RawNode::Composite { children, .. } => map.serialize_entry(key, children)?,
            RawNode::Decorator { child, .. } => map.serialize_entry(key, child)?,
            RawNode::Invalid(_) => {}
        }
        if let Some(n) = name {
            map.serialize_entry("name", n)?;
        }
        map.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_node_form_reads_and_writes_back_the_same_json() {
        let text = r#"{"sequence":[{"fallback":["a",{"leaf":"b"}],"name":"f"},{"not":"c"},{"force_success":{"force_failure":"d"},"name":"fs"}]}"#;
        let node: RawNode = serde_json::from_str(text).unwrap();
        assert_eq!(serde_json::to_string(&node).unwrap(), text);
    }

    #[test]
    fn ill_formed_nodes_are_kept_typed_and_refuse_to_be_written() {
        let node: RawNode = serde_json::from_str(r#"{"sequnce": ["a"], "name": 3}"#).unwrap();
        let expected = RawNode::Invalid(InvalidNode::NameNotAString(Box::new(RawNode::Invalid(
            InvalidNode::UnknownKind("sequnce".into()),
        ))));
        assert_eq!(node, expected);
        assert!(serde_json::to_string(&node).is_err());
        let empty: RawNode = serde_json::from_str(r#"{"fallback": []}"#).unwrap();
        assert_eq!(
            empty,
            RawNode::Invalid(InvalidNode::NoChildren(CompositeKind::Fallback))
        );
    }

    #[test]
    fn an_action_leaf_writes_its_control_and_a_condition_leaf_does_not() {
        let action = RawLeaf {
            success: Some("x > 1".into()),
            ..RawLeaf::default()
        };
        assert_eq!(
            serde_json::to_string(&action).unwrap(),
            r#"{"control":{},"success":"x > 1"}"#
        );
        let condition = RawLeaf::condition("x < 0");
        assert_eq!(
            serde_json::to_string(&condition).unwrap(),
            r#"{"condition":"x < 0"}"#
        );
        let text = r#"{"control":{"u":"1"},"success":"s","failure":"f","running":"r","exit_time":{"progress":{"V":"x","rate":2.0,"bounds":[0.0,1.0]}}}"#;
        let leaf: RawLeaf = serde_json::from_str(text).unwrap();
        assert_eq!(serde_json::to_string(&leaf).unwrap(), text);
    }
}
