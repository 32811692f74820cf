use super::*;
use crate::spec::parse_str;

pub(crate) fn kitchen_like() -> Model {
    let text = r#"{"ctbt": 1, "name": "k", "state": ["x"], "dynamics": {"x": "0"},
      "tree": {"sequence": ["go", {"fallback": ["a", "b"]}]},
      "leaves": {"go": {"success": "x > 1"}, "a": {"success": "x > 2", "failure": "x < 0"},
                 "b": {"success": "x > 3", "failure": "x < -1"}}}"#;
    parse_str(text, "k.json").unwrap()
}

#[test]
fn kitchen_pathways_match_the_paper() {
    let t = Tree::build(&kitchen_like());
    let s: Vec<NodeId> = (0..t.len()).filter(|&i| t.success_pathway(i)).collect();
    let f: Vec<NodeId> = (0..t.len()).filter(|&i| t.failure_pathway(i)).collect();
    assert_eq!(s, vec![0, 2, 3, 4]);
    assert_eq!(f, vec![0, 1, 2, 4]);
    assert_eq!(t.node(2).name, "fallback#2");
    assert_eq!(t.left_uncles(4), vec![1, 3]);
    assert_eq!(t.right_uncles(1), vec![2]);
    assert_eq!(t.right_uncles(3), vec![4]);
    assert!(t.right_uncles(4).is_empty());
}

#[test]
fn not_swaps_the_pathway_polarity() {
    let text = r#"{"ctbt": 1, "name": "n", "state": ["x"], "dynamics": {"x": "0"},
      "tree": {"sequence": [{"not": "a"}, "b"]},
      "leaves": {"a": {"success": "x > 2", "failure": "x < 0"}, "b": {"success": "x > 3"}}}"#;
    let t = Tree::build(&parse_str(text, "n.json").unwrap());
    // a's failure is not's success, which the sequence hands to b.
    assert_eq!(
        t.terminal(2),
        Terminal {
            running: true,
            success: true,
            failure: false
        }
    );
    assert_eq!(
        t.terminal(1),
        Terminal {
            running: true,
            success: false,
            failure: true
        }
    );
}

#[test]
fn execution_follows_definitions_3_and_4() {
    let t = Tree::build(&kitchen_like());
    let mut out = vec![Status::Running; t.len()];
    use Status::*;
    t.statuses(&[Success, Failure, Running], &mut out);
    assert_eq!(out, vec![Running, Success, Running, Failure, Running]);
    assert_eq!(t.active_leaf(&out), 2);
    t.statuses(&[Failure, Failure, Running], &mut out);
    assert_eq!(t.active_leaf(&out), 0);
    assert_eq!(out[0], Failure);
}

/// Siblings by stored position agree with a search of the parent's list.
#[test]
fn sibling_positions_match_the_parent_lists() {
    for src in [
        r#"{"fallback": [{"sequence": ["a", "b", "c"]}, "d", {"not": "e"}]}"#,
        r#"{"sequence": ["a", {"fallback": ["b", "c"]}, "d", "e"]}"#,
    ] {
        let leaves: String = ["a", "b", "c", "d", "e"]
            .map(|l| format!(r#""{l}": {{"success": "x > 1"}}"#))
            .join(", ");
        let text = format!(
            r#"{{"ctbt": 1, "name": "s", "state": ["x"], "dynamics": {{"x": "0"}}, "tree": {src}, "leaves": {{{leaves}}}}}"#
        );
        let t = Tree::build(&parse_str(&text, "s.json").unwrap());
        for i in 0..t.len() {
            let Some(p) = t.node(i).parent else { continue };
            let ch = &t.node(p).children;
            let k = ch.iter().position(|&c| c == i).expect("a child");
            assert_eq!(t.node(i).sibling, k);
            assert_eq!(t.left_siblings(i), &ch[..k]);
            assert_eq!(t.right_siblings(i), &ch[k + 1..]);
        }
    }
}
