//! The spec file as written (CONTRACT.md "Spec file"), before validation.
//! These types are the compatibility promise of the input format.

use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::Deserialize;

#[derive(Deserialize, Debug, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "ctbt spec (version 1)")]
pub struct RawSpec {
    pub ctbt: u32,
    pub name: String,
    #[serde(default)]
    pub description: Option<String>,
    pub state: Vec<String>,
    #[serde(default)]
    pub input: Vec<String>,
    #[serde(default)]
    pub params: IndexMap<String, f64>,
    #[serde(default)]
    pub define: IndexMap<String, String>,
    pub dynamics: IndexMap<String, String>,
    #[serde(default)]
    pub domain: IndexMap<String, [f64; 2]>,
    #[serde(default)]
    pub periodic: Vec<String>,
    #[serde(default)]
    pub constraint: Option<String>,
    #[serde(default)]
    pub idle: IndexMap<String, String>,
    /// Kept as JSON: the node forms are checked by hand for better messages.
    #[schemars(with = "NodeForm")]
    pub tree: serde_json::Value,
    pub leaves: IndexMap<String, RawLeaf>,
    #[serde(default)]
    pub prepares: Vec<[String; 2]>,
}

/// An action leaf (control + predicates) or a condition leaf.
#[derive(Deserialize, Debug, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawLeaf {
    #[serde(default)]
    pub condition: Option<String>,
    #[serde(default)]
    pub control: IndexMap<String, String>,
    #[serde(default)]
    pub success: Option<String>,
    #[serde(default)]
    pub failure: Option<String>,
    #[serde(default)]
    pub running: Option<String>,
    #[serde(default)]
    pub exit_time: Option<RawExitTime>,
}

/// How a leaf's exit time τ_i (Theorem 4, H2) is obtained.
#[derive(Deserialize, Debug, Clone, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum RawExitTime {
    /// τ taken from the spec, reported as an assumption.
    Assume(f64),
    /// V̇ ≤ −rate on cl(Ω_i \ S_0).
    Progress(RawCertificate),
    /// V̇ ≤ −rate·V on cl(Ω_i \ S_0).
    Decay(RawCertificate),
}

#[derive(Deserialize, Debug, Clone, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawCertificate {
    #[serde(rename = "V")]
    pub v: String,
    pub rate: f64,
    #[serde(default)]
    pub bounds: Option<[f64; 2]>,
}

/// The node forms of `tree`, for the JSON Schema only (validation reads the
/// JSON by hand to give better messages).
#[derive(JsonSchema)]
#[serde(untagged, deny_unknown_fields)]
#[allow(dead_code)] // never built: it only describes the JSON
enum NodeForm {
    /// A leaf name.
    Name(String),
    Leaf {
        leaf: String,
    },
    Sequence {
        sequence: Vec<NodeForm>,
        #[serde(default)]
        name: Option<String>,
    },
    Fallback {
        fallback: Vec<NodeForm>,
        #[serde(default)]
        name: Option<String>,
    },
    Not {
        not: Box<NodeForm>,
        #[serde(default)]
        name: Option<String>,
    },
    ForceSuccess {
        force_success: Box<NodeForm>,
        #[serde(default)]
        name: Option<String>,
    },
    ForceFailure {
        force_failure: Box<NodeForm>,
        #[serde(default)]
        name: Option<String>,
    },
}
