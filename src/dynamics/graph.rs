//! The prepares graph: the abstraction quotiented by active leaf (an edge
//! i → j when some cell of leaf i can move to a cell of leaf j), its
//! reachability order, and longest chains (Theorem 4's N and t′).

use super::abstraction::{Abstraction, Target};
use super::solve::{Answer, Witness};
use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};

#[derive(Clone, Debug)]
pub struct Edge {
    pub from: usize,
    pub to: usize,
    /// A certified crossing state, when the move is certain.
    pub witness: Option<Witness>,
}

/// Leaf-level transitions (model leaf indices).
#[derive(Clone, Debug)]
pub struct Prepares {
    pub leaves: Vec<usize>,
    pub edges: Vec<Edge>,
}

impl Prepares {
    pub fn new(abs: &Abstraction, leaves: &[usize]) -> Prepares {
        let mut edges: Vec<Edge> = Vec::new();
        for m in &abs.moves {
            let Target::Part(to) = m.target else { continue };
            let (i, j) = (abs.parts[m.from].leaf, abs.parts[to].leaf);
            if i == j {
                continue;
            }
            let witness = match &m.answer {
                Answer::Yes(w) => Some(w.clone()),
                _ => None,
            };
            match edges.iter_mut().find(|e| e.from == i && e.to == j) {
                Some(e) => {
                    if e.witness.is_none() {
                        e.witness = witness;
                    }
                }
                None => edges.push(Edge {
                    from: i,
                    to: j,
                    witness,
                }),
            }
        }
        edges.sort_by_key(|e| (e.from, e.to));
        Prepares {
            leaves: leaves.to_vec(),
            edges,
        }
    }

    /// A cycle of leaves (first leaf repeated at the end) whose every edge
    /// is witnessed, if any; else a cycle through unwitnessed edges (with
    /// `false`). Cycles are real: found as a shortest path back to the
    /// start inside a strongly connected component (petgraph).
    pub fn cycle(&self, n: usize) -> Option<(Vec<usize>, bool)> {
        if let Some(c) = self.cycle_among(n, true) {
            return Some((c, true));
        }
        self.cycle_among(n, false).map(|c| (c, false))
    }

    fn cycle_among(&self, n: usize, witnessed_only: bool) -> Option<Vec<usize>> {
        let mut g: DiGraph<usize, ()> = DiGraph::new();
        let nodes: Vec<NodeIndex> = (0..n).map(|k| g.add_node(k)).collect();
        for e in self
            .edges
            .iter()
            .filter(|e| !witnessed_only || e.witness.is_some())
        {
            g.add_edge(nodes[e.from], nodes[e.to], ());
        }
        for scc in tarjan_scc(&g) {
            let members: Vec<NodeIndex> = scc.clone();
            for &a in &members {
                for b in g.neighbors(a) {
                    if !members.contains(&b) {
                        continue;
                    }
                    if a == b {
                        return Some(vec![g[a], g[a]]);
                    }
                    // A shortest path b → a closes the cycle a → b → … → a.
                    let found = petgraph::algo::astar(&g, b, |x| x == a, |_| 1usize, |_| 0);
                    if let Some((_, path)) = found {
                        let mut cycle = vec![g[a]];
                        cycle.extend(path.iter().map(|&x| g[x]));
                        return Some(cycle);
                    }
                }
            }
        }
        None
    }

    /// The edges along a leaf cycle.
    pub fn cycle_edges(&self, cycle: &[usize]) -> Vec<&Edge> {
        cycle
            .windows(2)
            .filter_map(|w| self.edges.iter().find(|e| e.from == w[0] && e.to == w[1]))
            .collect()
    }

    /// `reach[i][j]`: j is reachable from i (reflexive). A search from
    /// each leaf, O(n·(n + edges)): Warshall's closure was O(n³) on a chain
    /// (every earlier row reaches each k), 5·10⁸ steps for 1 000 leaves.
    pub fn reachability(&self, n: usize) -> Vec<Vec<bool>> {
        let mut next = vec![Vec::new(); n];
        for e in &self.edges {
            next[e.from].push(e.to);
        }
        let mut stack = Vec::new();
        (0..n)
            .map(|i| {
                let mut row = vec![false; n];
                row[i] = true;
                stack.push(i);
                while let Some(k) = stack.pop() {
                    for &j in &next[k] {
                        if !row[j] {
                            row[j] = true;
                            stack.push(j);
                        }
                    }
                }
                row
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::{Edge, Prepares};

    /// Warshall's closure, the definition the search must agree with.
    fn closure(n: usize, edges: &[(usize, usize)]) -> Vec<Vec<bool>> {
        let mut reach = vec![vec![false; n]; n];
        for (i, row) in reach.iter_mut().enumerate() {
            row[i] = true;
        }
        for &(a, b) in edges {
            reach[a][b] = true;
        }
        for k in 0..n {
            for i in 0..n {
                for j in 0..n {
                    reach[i][j] |= reach[i][k] && reach[k][j];
                }
            }
        }
        reach
    }

    #[test]
    fn reachability_is_the_transitive_closure() {
        let mut seed = 0x5EED_u64;
        let mut next = |m: u64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) % m
        };
        for _ in 0..200 {
            let n = 1 + next(12) as usize;
            let edges: Vec<(usize, usize)> = (0..next(30))
                .map(|_| (next(n as u64) as usize, next(n as u64) as usize))
                .collect();
            let graph = Prepares {
                leaves: (0..n).collect(),
                edges: edges
                    .iter()
                    .map(|&(from, to)| Edge {
                        from,
                        to,
                        witness: None,
                    })
                    .collect(),
            };
            assert_eq!(graph.reachability(n), closure(n, &edges), "{edges:?}");
        }
    }
}
