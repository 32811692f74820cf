//! BehaviorTree.CPP v4 pre- and postconditions (docs/import.md
//! "Preconditions"). BT.CPP checks, when a node is ticked while idle, in
//! this order: `_failureIf` (true → FAILURE), `_successIf` (true →
//! SUCCESS), `_skipIf` (true → SKIPPED), `_while` (false → SKIPPED); while
//! the node is RUNNING only `_while` is checked (false → halt, SKIPPED).
//! The translation reads them at every instant:
//!
//! - `_successIf = b` → `fallback[b, node]`;
//! - `_failureIf = a` → `sequence[not a, node]` (outermost, as it is
//!   checked first);
//! - `_skipIf = c`, `_while = w` → the node's *skip condition*
//!   `!a && !b && (c || !w || skip(node))`, absorbed by the nearest
//!   sequence or fallback above, where a skipped child passes (BT.CPP's
//!   reactive sequence and fallback ignore a SKIPPED child, and return
//!   SKIPPED when every child is skipped, which propagates further up).
//!
//! `_while` is checked at every tick, so its reading is exact. The other
//! three are not checked while the node runs: on a node that can be running
//! their reading is the reactive one (`--treat-as-reactive`).

use super::*;
use crate::knob::Knob;

impl<'a, 'i> Ctx<'a, 'i> {
    /// The node with its preconditions applied, or `None` (with errors).
    pub(super) fn preconditions(&mut self, n: Node<'a, 'i>, conv: Conv) -> Option<Conv> {
        let present: Vec<(&str, &str)> = PRECONDITIONS
            .iter()
            .filter_map(|a| n.attribute(*a).map(|v| (*a, v)))
            .collect();
        if present.is_empty() {
            return Some(conv);
        }
        let shown = Self::show(n, n.attribute("ID").unwrap_or(n.tag_name().name()));
        let mut exprs: HashMap<&str, String> = HashMap::new();
        let mut ok = true;
        for &(attr, text) in &present {
            self.walked.script_names.extend(script::identifiers(text));
            match script::as_expression(text) {
                Ok(e) => {
                    exprs.insert(attr, e);
                }
                Err(reason) => {
                    self.error(
                        n,
                        ErrorKind::Unsupported,
                        format!("{attr}=\"{text}\" of {shown} is not an expression over the state: {reason}"),
                        Some("ctbt translates a precondition whose script is one boolean expression over the design's states and params (docs/import.md#preconditions); rewrite the script, or make the check a Condition leaf".into()),
                    );
                    ok = false;
                }
            }
        }
        ok &= self.latching_allowed(n, &shown, &present, conv.can_run);
        if !ok {
            return None;
        }
        Some(self.apply_preconditions(n, &shown, &present, &exprs, conv))
    }

    /// `_failureIf`/`_successIf`/`_skipIf` on a node that can be running:
    /// allowed (with a warning) under --treat-as-reactive only.
    fn latching_allowed(
        &mut self,
        n: Node,
        shown: &str,
        present: &[(&str, &str)],
        can_run: bool,
    ) -> bool {
        let latched: Vec<String> = present
            .iter()
            .filter(|(a, _)| *a != "_while")
            .map(|(a, _)| format!("`{a}`"))
            .collect();
        if !can_run || latched.is_empty() {
            return true;
        }
        let list = latched.join(", ");
        if self.opts.treat_as_reactive {
            self.warn(
                n,
                format!("{list} of {shown} read as checked at every instant ({}); BT.CPP checks it only when the node starts", Knob::TreatAsReactive),
            );
            return true;
        }
        self.error(
            n,
            ErrorKind::Memory,
            format!("{shown} can be RUNNING, and BT.CPP checks {list} only when the node starts, not while it runs; a continuous-time tree checks it at every instant"),
            Some(format!("pass {} to read {list} as checked at every instant (the running node is interrupted as soon as the script decides), or use `_while`, which BT.CPP checks at every tick", Knob::TreatAsReactive)),
        );
        false
    }

    fn apply_preconditions(
        &mut self,
        n: Node,
        shown: &str,
        present: &[(&str, &str)],
        exprs: &HashMap<&str, String>,
        conv: Conv,
    ) -> Conv {
        let base = self.base_name(n);
        let raw = |attr: &str| present.iter().find(|(a, _)| *a == attr).map_or("", |p| p.1);
        let mut value = conv.value;
        if let Some(b) = exprs.get("_successIf") {
            let what = format!("_successIf=\"{}\" of {shown}", raw("_successIf"));
            let leaf = self.condition_leaf(n, &format!("{base}_successIf"), b.clone(), what);
            value = RawNode::composite(CompositeKind::Fallback, vec![leaf, value]);
        }
        if let Some(a) = exprs.get("_failureIf") {
            let what = format!("_failureIf=\"{}\" of {shown}", raw("_failureIf"));
            let leaf = self.condition_leaf(n, &format!("{base}_failureIf"), a.clone(), what);
            value = RawNode::composite(
                CompositeKind::Sequence,
                vec![RawNode::decorator(DecoratorKind::Not, leaf), value],
            );
        }
        let mut parts: Vec<String> = Vec::new();
        if let Some(c) = exprs.get("_skipIf") {
            parts.push(c.clone());
        }
        if let Some(w) = exprs.get("_while") {
            parts.push(format!("!{w}"));
        }
        if let Some(k) = conv.skip {
            parts.push(format!("({k})"));
        }
        let skip = (!parts.is_empty()).then(|| {
            let mut terms: Vec<String> = ["_failureIf", "_successIf"]
                .iter()
                .filter_map(|a| exprs.get(a).map(|e| format!("!{e}")))
                .collect();
            terms.push(if parts.len() == 1 {
                parts.remove(0)
            } else {
                format!("({})", parts.join(" || "))
            });
            terms.join(" && ")
        });
        Conv {
            value,
            skip,
            can_run: conv.can_run,
        }
    }

    /// Postconditions only assign blackboard entries: dropped (with a
    /// warning) when nothing of the file reads what they assign and it is
    /// no name of the design; refused otherwise, since the translation
    /// would then change what the tree does.
    pub(super) fn postconditions(&mut self, n: Node) {
        let shown = Self::show(n, n.attribute("ID").unwrap_or(n.tag_name().name()));
        for a in n.attributes() {
            let name = a.name();
            if !name.starts_with('_') || PRECONDITIONS.contains(&name) || IGNORED.contains(&name) {
                continue;
            }
            if !POSTCONDITIONS.contains(&name) {
                self.warn(n, format!("attribute `{name}` of {shown} is no BT.CPP v4 pre- or postcondition; ignored"));
                continue;
            }
            let text = a.value();
            let keys = script::assigned_keys(text);
            let read: Vec<&String> = keys
                .iter()
                .filter(|k| self.read_keys.contains(*k) || self.design_names.contains(*k))
                .collect();
            if let Some(k) = read.first() {
                let why = if self.design_names.contains(*k) {
                    "a name of the design (a state, param or define)"
                } else {
                    "read by a script or a `{port}` of this file"
                };
                self.error(
                    n,
                    ErrorKind::Unsupported,
                    format!("{name}=\"{text}\" of {shown} assigns `{k}`, {why}; a continuous-time tree has no blackboard, so what reads it would change meaning"),
                    Some(format!("remove the postcondition, or make what reads `{k}` a condition over the state")),
                );
                continue;
            }
            let list = if keys.is_empty() {
                "nothing".to_string()
            } else {
                keys.iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            self.warn(
                n,
                format!("{name}=\"{text}\" of {shown} dropped: it assigns {list}, which nothing in this file reads, and a postcondition cannot change a node's status"),
            );
        }
    }
}
