use crate::design::Design;
use crate::spec::parse_str;

fn design(tree: &str, leaves: &str) -> Design {
    let text = format!(
        r#"{{"ctbt": 1, "name": "t", "state": ["x"], "dynamics": {{"x": "0"}}, "tree": {tree}, "leaves": {leaves}}}"#
    );
    Design::new(parse_str(&text, "t.json").unwrap())
}

fn show(d: &Design, e: crate::expr::ExprId) -> String {
    d.model.pool.display(e)
}

/// Fig. 2 with every leaf able to fail: the paper's I_i and the corrected Ω_i.
#[test]
fn kitchen_influence_and_operating_regions() {
    let d = design(
        r#"{"sequence": ["go", {"fallback": ["a", "b"]}]}"#,
        r#"{"go": {"success": "x > 1", "failure": "x < -5"}, "a": {"success": "x > 2", "failure": "x < 0"}, "b": {"success": "x > 3", "failure": "x < -1"}}"#,
    );
    let i: Vec<String> = d.regions.influence.iter().map(|&e| show(&d, e)).collect();
    assert_eq!(i, ["true", "true", "S(go)", "S(go)", "S(go) and F(a)"]);
    let o: Vec<String> = d.regions.operating.iter().map(|&e| show(&d, e)).collect();
    assert_eq!(
        o,
        [
            "true",
            "R(go) or F(go)",
            "S(go)",
            "S(go) and (R(a) or S(a))",
            "S(go) and F(a)"
        ]
    );
}

/// Lemmas 1–2 as printed formulas, with the shared prefixes.
#[test]
fn composite_metadata_follows_lemmas_1_and_2() {
    let d = design(
        r#"{"sequence": ["p", {"fallback": ["q", "r"]}]}"#,
        r#"{"p": {"success": "x > 1", "failure": "x < -5"}, "q": {"success": "x > 2", "failure": "x < 0"}, "r": {"success": "x > 3", "failure": "x < -1"}}"#,
    );
    let m = d.regions.metadata[2];
    assert_eq!(show(&d, m.running), "R(q) or R(r) and F(q)");
    assert_eq!(show(&d, m.success), "S(q) or S(r) and F(q)");
    assert_eq!(show(&d, m.failure), "F(q) and F(r)");
    let root = d.regions.metadata[0];
    assert_eq!(show(&d, root.success), "S(p) and (S(q) or S(r) and F(q))");
}

#[test]
fn decorators_rename_statuses() {
    let d = design(
        r#"{"fallback": [{"not": "a"}, {"force_failure": "b"}]}"#,
        r#"{"a": {"success": "x > 2", "failure": "x < 0"}, "b": {"success": "x > 3", "failure": "x < -1"}}"#,
    );
    assert_eq!(show(&d, d.regions.metadata[1].success), "F(a)");
    assert_eq!(show(&d, d.regions.metadata[3].failure), "S(b) or F(b)");
    assert_eq!(show(&d, d.regions.metadata[3].success), "false");
    // b runs where not-a fails, i.e. where a succeeds.
    assert_eq!(show(&d, d.regions.influence[4]), "S(a)");
}

#[test]
fn pendulum_operating_regions_are_eq_24() {
    let d = design(
        r#"{"sequence": ["swing_up", "balance"]}"#,
        r#"{"swing_up": {"success": "x < 0.4"}, "balance": {"success": "x < 0.05"}}"#,
    );
    assert_eq!(show(&d, d.regions.operating[1]), "R(swing_up)");
    // Eq. 24 writes S_1 ∩ (R_2 ∪ S_2), which is S_1 because F_2 = ∅.
    assert_eq!(show(&d, d.regions.operating[2]), "S(swing_up)");
}

#[test]
fn deep_trees_build_linear_size_formulas() {
    let mut tree = String::from("\"l0\"");
    let mut leaves = vec![r#""l0": {"success": "x > 0", "failure": "x < -1"}"#.to_string()];
    for k in 1..150 {
        let kind = if k % 2 == 0 { "sequence" } else { "fallback" };
        tree = format!(r#"{{"{kind}": [{tree}, {{"not": "l{k}"}}]}}"#);
        leaves.push(format!(
            r#""l{k}": {{"success": "x > {k}", "failure": "x < -{k}"}}"#
        ));
    }
    let d = design(&tree, &format!("{{{}}}", leaves.join(", ")));
    assert_eq!(d.tree.leaf_count(), 150);
    // Hash-consing keeps the pool linear in the tree: a few terms per node.
    assert!(
        d.model.pool.len() < 40 * d.tree.len(),
        "pool has {} terms for {} nodes",
        d.model.pool.len(),
        d.tree.len()
    );
}
