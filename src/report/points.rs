//! `ctbt eval`: one object per state.

use crate::design::Design;
use crate::eval::{FieldEvaluator, Point};
use indexmap::IndexMap;
use serde::Serialize;

#[derive(Serialize, Debug, Clone)]
pub struct PointReport {
    pub state: IndexMap<String, f64>,
    pub status: IndexMap<String, String>,
    /// The leaf direct execution (Definitions 3–4) selects.
    pub active: String,
    /// Leaves whose Ω formula holds.
    pub operating: Vec<String>,
    /// u_active(x).
    pub control: IndexMap<String, f64>,
    /// f(x, u_active(x)).
    pub flow: IndexMap<String, f64>,
}

impl PointReport {
    pub fn new(
        design: &Design,
        fields: &FieldEvaluator,
        state: &[f64],
        point: &Point,
    ) -> PointReport {
        let leaf = |k: usize| design.model.leaves[k].name.clone();
        let names = design.model.state_names();
        let (control, flow) = fields.evaluate(point.active, state);
        PointReport {
            state: names
                .iter()
                .map(|n| n.to_string())
                .zip(state.iter().copied())
                .collect(),
            status: (0..design.tree.len())
                .map(|i| {
                    (
                        design.tree.node(i).name.clone(),
                        point.node_status[i].name().to_string(),
                    )
                })
                .collect(),
            active: leaf(point.active),
            operating: point.operating.iter().map(|&k| leaf(k)).collect(),
            control: design
                .model
                .input_names()
                .iter()
                .map(|n| n.to_string())
                .zip(control)
                .collect(),
            flow: names.iter().map(|n| n.to_string()).zip(flow).collect(),
        }
    }

    pub fn to_text(&self) -> String {
        let state: Vec<String> = self
            .state
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let flow: Vec<String> = self
            .flow
            .iter()
            .map(|(k, v)| format!("d{k}/dt = {v}"))
            .collect();
        format!(
            "{}: active {} (Ω holds for: {}); {}",
            state.join(", "),
            self.active,
            self.operating.join(", "),
            flow.join(", ")
        )
    }
}
