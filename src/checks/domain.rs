//! `domain.invariance`: the analysed space (box ∩ constraint) must be
//! invariant under the closed loop, per leaf whose cells touch its
//! boundary. Periodic variables wrap and have no faces.

use super::{format_state, Check, CheckKind, Verdict};
use crate::design::Design;
use crate::dynamics::abstraction::{Abstraction, Move, Target};
use crate::dynamics::solve::Answer;

pub(super) fn analyse(design: &Design, abs: &Abstraction, active: &[usize]) -> Vec<Check> {
    active
        .iter()
        .map(|&leaf| per_leaf(design, abs, leaf))
        .collect()
}

fn per_leaf(design: &Design, abs: &Abstraction, leaf: usize) -> Check {
    let name = design.model.leaves[leaf].name.clone();
    let exits: Vec<&Move> = abs
        .moves
        .iter()
        .filter(|m| abs.parts[m.from].leaf == leaf && !matches!(m.target, Target::Part(_)))
        .collect();
    let check = |verdict, witness, detail| {
        Check::new(
            CheckKind::DomainInvariance,
            vec![name.clone()],
            verdict,
            detail,
            "domain".into(),
        )
        .witnessed(witness)
    };
    if let Some(m) = exits
        .iter()
        .find(|m| matches!(m.answer, Answer::Yes(_)))
        .or(exits.first())
    {
        let through = match m.target {
            Target::Face(j, upper) => format!(
                "the {} face of `{}`",
                if upper { "upper" } else { "lower" },
                design.model.state_names()[j]
            ),
            _ => format!(
                "the constraint's surface `{}`",
                design.model.show(m.crossed.term)
            ),
        };
        return match &m.answer {
            Answer::Yes(w) => {
                let rate = super::theorem4::crossing_rate(design, leaf, m, &w.state);
                check(Verdict::Refuted, Some(w.clone()), format!("at {}: {rate}: the controller of `{name}` drives the state out of the analysed space through {through}; results outside it are void", format_state(design, &w.state)))
            }
            Answer::Maybe(why) => check(
                Verdict::Unknown,
                None,
                format!("could not rule out an exit through {through} under `{name}`: {why}"),
            ),
            Answer::No => unreachable!("impossible moves are not kept"),
        };
    }
    if let Some(why) = &abs.incomplete {
        return check(
            Verdict::Unknown,
            None,
            format!("the abstraction is incomplete ({why})"),
        );
    }
    check(
        Verdict::Proved,
        None,
        format!("no state of the analysed space leaves it under `{name}`"),
    )
}
