//! Direct execution of Definitions 3–4: every node's status from its
//! children's, and the active leaf found by descending from the root.
//! This is the reference the symbolic regions are tested against.

use super::{CompositeKind, NodeId, NodeKind, Status, Tree};

impl Tree {
    /// Fills `out[node]` with r_node(x), given r of every model leaf.
    /// Children have larger ids than parents, so one reverse pass suffices.
    pub fn statuses(&self, leaf_status: &[Status], out: &mut [Status]) {
        for i in (0..self.len()).rev() {
            let n = &self.nodes[i];
            out[i] = match n.kind {
                NodeKind::Leaf(k, _) => leaf_status[k],
                NodeKind::Decorator(d) => d.map(out[n.children[0]]),
                NodeKind::Composite(kind) => {
                    // The first child status that is not `pass`, else
                    // `pass`: folded from the right with selects rather
                    // than an early exit, which mispredicts.
                    let pass = pass_status(kind);
                    n.children.iter().rev().fold(pass, |acc, &c| {
                        let s = out[c];
                        if s != pass {
                            s
                        } else {
                            acc
                        }
                    })
                }
            };
        }
    }

    /// The leaf whose controller u_0(x) is (eqs. 5–6): a Sequence runs its
    /// first child that has not succeeded (else its last), a Fallback its
    /// first child that has not failed (else its last).
    pub fn active_leaf(&self, node_status: &[Status]) -> usize {
        let mut i: NodeId = 0;
        loop {
            let n = &self.nodes[i];
            i =
                match n.kind {
                    NodeKind::Leaf(k, _) => return k,
                    NodeKind::Decorator(_) => n.children[0],
                    NodeKind::Composite(kind) => {
                        let pass = pass_status(kind);
                        let last = n.children[n.children.len() - 1];
                        n.children.iter().rev().fold(last, |acc, &c| {
                            if node_status[c] != pass {
                                c
                            } else {
                                acc
                            }
                        })
                    }
                };
        }
    }
}

/// The child status that makes a composite move on to the next child.
fn pass_status(kind: CompositeKind) -> Status {
    match kind {
        CompositeKind::Sequence => Status::Success,
        CompositeKind::Fallback => Status::Failure,
    }
}
