//! The same surface written many ways is one surface, and the analysis
//! gives the same answer for each way of writing it (issue 8, defect 1).

use ctbt::checks::{self, Settings};
use ctbt::internals::dynamics::SurfaceTable;
use ctbt::Design;
use std::time::Duration;

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 2,
    }
}

fn design(text: &str) -> Design {
    Design::new(ctbt::spec::parse_str(text, "surfaces.json").expect("valid spec"))
}

/// Forms of "x below T" (strict or not), and of its complement.
const BELOW: [&str; 9] = [
    "x < T",
    "x <= T",
    "T > x",
    "T >= x",
    "-x >= -T",
    "2*x <= 2*T",
    "not (x > T)",
    "x - T < 0",
    "not (x >= T)",
];
const ABOVE: [&str; 5] = [
    "x > T",
    "x >= T",
    "0.5*x + 0.5*x >= T",
    "(x - T)/4 > 0",
    "x - 20 > 0",
];

#[test]
fn every_written_form_of_x_against_t_is_one_surface() {
    let forms: Vec<&str> = BELOW.iter().chain(&ABOVE).copied().collect();
    let names: Vec<String> = (0..forms.len()).map(|k| format!("\"c{k}\"")).collect();
    let leaves: Vec<String> = forms
        .iter()
        .enumerate()
        .map(|(k, f)| format!(r#""c{k}": {{"condition": "{f}"}}"#))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "forms", "state": ["x"], "input": ["u"], "params": {{"T": 20}},
            "dynamics": {{"x": "u"}}, "domain": {{"x": [0, 40]}},
            "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        names.join(", "),
        leaves.join(", ")
    );
    let d = design(&text);
    let roots = d.model.leaf_predicates();
    let mut table = SurfaceTable::default();
    table.extend(&d.model.pool, &roots);
    assert_eq!(
        table.surfaces.len(),
        1,
        "{} surfaces for {} forms of x ⋈ T",
        table.surfaces.len(),
        forms.len()
    );
    // A genuinely different surface stays different.
    let text = text.replace("\"x - 20 > 0\"", "\"x - 20.5 > 0\"");
    let d = design(&text);
    let roots = d.model.leaf_predicates();
    let mut table = SurfaceTable::default();
    table.extend(&d.model.pool, &roots);
    assert_eq!(table.surfaces.len(), 2);
}

#[test]
fn the_thermostat_answers_the_same_for_every_form() {
    for too_cold in BELOW {
        let text = format!(
            r#"{{"ctbt": 1, "name": "thermostat", "state": ["x"], "input": ["u"], "params": {{"T": 20}},
                "dynamics": {{"x": "u"}}, "domain": {{"x": [0, 40]}},
                "tree": {{"fallback": [{{"sequence": ["too_cold", "heat"]}}, "cool"]}},
                "leaves": {{"too_cold": {{"condition": "{too_cold}"}},
                           "heat": {{"control": {{"u": "1"}}, "success": "x >= T", "exit_time": {{"assume": 20}}}},
                           "cool": {{"control": {{"u": "-1"}}, "success": "{too_cold}", "exit_time": {{"assume": 20}}}}}}}}"#
        );
        let d = design(&text);
        let a = checks::analyse(&d, &settings());
        let edges: Vec<(usize, usize)> = a
            .prepares
            .as_ref()
            .expect("a graph")
            .graph
            .edges
            .iter()
            .map(|e| (e.from, e.to))
            .collect();
        // Leaves in the model's order: too_cold 0, heat 1, cool 2.
        assert!(
            edges.contains(&(1, 2)) && edges.contains(&(2, 1)),
            "`{too_cold}`: heat and cool hand over both ways on x = T, got {edges:?}"
        );
        let report = ctbt::Report::new(&d, &a, Default::default());
        assert_ne!(report.verdict, "proved", "`{too_cold}`");
        assert_ne!(report.verdict, "proved-with-assumptions", "`{too_cold}`");
    }
}

/// Substituting a surface's sign with one shared memo (the abstraction's
/// way: one memo for every root) gives exactly the terms a fresh
/// substitution gives, also chained, and it reaches comparisons inside a
/// numeric `if`.
#[test]
fn a_shared_sign_memo_substitutes_as_a_fresh_one() {
    use ctbt::internals::dynamics::{Sign, SignMemo};
    let conditions = [
        "x < 2",
        "y > x",
        "if(x < 2, y, -y) > 1",
        "(x >= 2 and y < 3) or not (y > x)",
        "x + y <= 4 and (x < 2 or y == 1)",
    ];
    let names: Vec<String> = (0..conditions.len()).map(|k| format!("\"c{k}\"")).collect();
    let leaves: Vec<String> = conditions
        .iter()
        .enumerate()
        .map(|(k, f)| format!(r#""c{k}": {{"condition": "{f}"}}"#))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "signs", "state": ["x", "y"], "input": ["u"],
            "dynamics": {{"x": "u", "y": "u"}}, "domain": {{"x": [0, 4], "y": [0, 4]}},
            "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        names.join(", "),
        leaves.join(", ")
    );
    let d = design(&text);
    let pool = &d.model.pool;
    let roots = d.model.leaf_predicates();
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    let surfaces = table.surfaces.len();
    assert!(surfaces >= 4, "{surfaces} surfaces");
    let mut memo = SignMemo::default();
    let signs = [Sign::Neg, Sign::Zero, Sign::Pos];
    let mut compared = 0;
    for &root in &roots {
        for k in 0..surfaces {
            for s in signs {
                let once = table.at_sign_with(pool, root, k, s, &mut memo);
                assert_eq!(once, table.at_sign(pool, root, k, s));
                for r in 0..surfaces {
                    for t in signs {
                        let twice = table.at_sign_with(pool, once, r, t, &mut memo);
                        assert_eq!(twice, table.at_sign(pool, once, r, t));
                        compared += 1;
                    }
                }
            }
        }
    }
    assert!(compared > 100);
    // Where x < 2 is true, it is true inside the numeric `if` too.
    let (k, below) = (0..surfaces)
        .flat_map(|k| [(k, Sign::Neg), (k, Sign::Pos)])
        .find(|&(k, s)| pool.as_bool(table.at_sign(pool, roots[0], k, s)) == Some(true))
        .expect("the surface of x < 2");
    let above = if below == Sign::Neg {
        Sign::Pos
    } else {
        Sign::Neg
    };
    let inside = table.at_sign(pool, roots[4], k, below);
    assert_eq!(pool.display(inside), "y > 1");
    let inside = table.at_sign(pool, roots[4], k, above);
    assert_eq!(pool.display(inside), "-y > 1");
}
