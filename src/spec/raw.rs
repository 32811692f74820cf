//! The spec file as written (docs/spec-format.md), before validation.
//! These types are the compatibility promise of the input format.
//!
//! The `///` comments on fields become the descriptions of
//! specs/schema/spec.schema.json (`ctbt schema spec`): write them for users.

use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::Deserialize;

/// A continuous-time behavior tree with its plant: the state, inputs and
/// dynamics, the analysed space, the tree and its leaves. Every expression is
/// a string in ctbt's expression language (docs/spec-format.md).
#[derive(Deserialize, Debug, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "ctbt spec (version 1)")]
pub struct RawSpec {
    /// The URI or path of a JSON Schema, for editors (for example
    /// `specs/schema/spec.schema.json`). ctbt ignores it.
    #[serde(rename = "$schema", default)]
    #[allow(dead_code)] // accepted for editors, never read
    pub schema: Option<String>,
    /// Spec format version; must be 1.
    pub ctbt: u32,
    /// The design's name, printed in reports.
    pub name: String,
    /// Free text about the design; ctbt ignores it.
    #[serde(default)]
    pub description: Option<String>,
    /// Names of the state variables x, in order.
    pub state: Vec<String>,
    /// Names of the control inputs u. Inputs may appear only in `dynamics`.
    #[serde(default)]
    pub input: Vec<String>,
    /// Named constants (finite numbers), usable in every expression.
    #[serde(default)]
    pub params: IndexMap<String, f64>,
    /// Named expressions over states and params (and earlier defines), usable
    /// in every later expression as if written out.
    #[serde(default)]
    pub define: IndexMap<String, String>,
    /// The plant ẋ = f(x, u): one expression per state variable, over states,
    /// inputs, params and defines.
    pub dynamics: IndexMap<String, String>,
    /// A box [lo, hi] per state variable. Needed for simulation, sampling and
    /// periodic states; the analysis is restricted to it.
    #[serde(default)]
    pub domain: IndexMap<String, [f64; 2]>,
    /// State variables that are angles: their `domain` is one period, and a
    /// trajectory leaving one end re-enters at the other.
    #[serde(default)]
    pub periodic: Vec<String>,
    /// A boolean expression: the analysed space is the domain box where it
    /// holds. ctbt checks that the closed loop cannot leave it.
    #[serde(default)]
    pub constraint: Option<String>,
    /// The controller of condition leaves and the value of every input a leaf's
    /// `control` omits; an input missing here is 0.
    #[serde(default)]
    pub idle: IndexMap<String, String>,
    /// The tree: a leaf name, or an object with exactly one of `leaf`,
    /// `sequence`, `fallback`, `not`, `force_success`, `force_failure`.
    /// Kept as JSON: the node forms are checked by hand for better messages.
    #[schemars(with = "NodeForm")]
    pub tree: serde_json::Value,
    /// The leaves by name: action leaves (`control`, `success`, ...) or
    /// condition leaves (`condition`). Each leaf is used at most once in
    /// `tree`; every leaf is validated even if the tree does not use it.
    pub leaves: IndexMap<String, RawLeaf>,
    /// A claimed "prepares" order: [before, after] pairs of leaves. ctbt
    /// checks it against the order it derives from the dynamics.
    #[serde(default)]
    pub prepares: Vec<[String; 2]>,
}

/// An action leaf (control + predicates) or a condition leaf.
#[derive(Deserialize, Debug, Default, JsonSchema)]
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
    #[serde(default)]
    pub exit_time: Option<RawExitTime>,
}

/// How a leaf's exit time τ_i (Theorem 4, H2) is obtained.
#[derive(Deserialize, Debug, Clone, JsonSchema)]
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
#[derive(Deserialize, Debug, Clone, JsonSchema)]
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
    #[serde(default)]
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
