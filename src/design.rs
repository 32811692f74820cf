//! A validated model with its tree and regions: what every analysis reads.

use crate::expr::ExprId;
use crate::regions::Regions;
use crate::spec::Model;
use crate::tree::Tree;

#[derive(Clone, Debug)]
pub struct Design {
    pub model: Model,
    pub tree: Tree,
    pub regions: Regions,
}

impl Design {
    /// Numbers the tree and builds its region formulas.
    pub fn new(mut model: Model) -> Design {
        let tree = Tree::build(&model);
        let mut pool = std::mem::take(&mut model.pool);
        let regions = Regions::compute(&model, &tree, &mut pool);
        model.pool = pool;
        Design {
            model,
            tree,
            regions,
        }
    }

    /// Ω of every model leaf as a state-space predicate, in leaf order.
    pub fn leaf_operating_predicates(&self) -> Vec<ExprId> {
        let omegas: Vec<ExprId> = (0..self.tree.leaf_count())
            .map(|k| self.regions.operating[self.tree.leaf_node(k)])
            .collect();
        self.regions.lower_all(&self.model.pool, &omegas)
    }

    /// The closed-loop field X_k(x) = f(x, u_k(x)) of leaf `k`, one term per state.
    pub fn closed_loop(&self, k: usize) -> Vec<ExprId> {
        let control = &self.model.leaves[k].control;
        let inputs = &self.model.inputs;
        let subst = |v: crate::expr::VarId| inputs.iter().position(|&i| i == v).map(|j| control[j]);
        self.model.pool.substitute_all(&self.model.dynamics, &subst)
    }
}
