//! Random designs for property tests and benchmarks: trees with decorators
//! and conditions, leaves with interval and half-plane predicates over
//! x, y ∈ [-1, 1].
#![allow(dead_code)]

use ctbt::Design;

/// A small deterministic generator, so a failing seed reproduces.
pub struct Gen(pub u64);

impl Gen {
    pub fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    pub fn coef(&mut self) -> f64 {
        (self.below(21) as f64 - 10.0) / 10.0
    }
}

/// A random half-plane or interval predicate over x, y ∈ [-1, 1].
fn predicate(g: &mut Gen) -> String {
    match g.below(4) {
        0 => format!("{} * x + {} * y > {}", g.coef(), g.coef(), g.coef()),
        1 => {
            let (a, b) = (g.coef(), g.coef());
            format!("x > {} and x < {}", a.min(b), a.max(b))
        }
        2 => format!("y <= {}", g.coef()),
        _ => "false".to_string(),
    }
}

/// A random tree of about `budget` nodes with decorators; returns the tree
/// JSON and appends its leaves.
pub fn tree(g: &mut Gen, budget: u64, depth: u32, leaves: &mut Vec<String>) -> String {
    if budget <= 1 || depth > 6 || g.below(4) == 0 {
        let name = format!("l{}", leaves.len());
        let leaf = if g.below(4) == 0 {
            format!(
                r#""{name}": {{"condition": "{}"}}"#,
                predicate(g).replace("false", "x > 0")
            )
        } else {
            format!(
                r#""{name}": {{"control": {{"u": "{}"}}, "success": "{}", "failure": "{}"}}"#,
                g.coef(),
                predicate(g),
                predicate(g)
            )
        };
        leaves.push(leaf);
        return format!("\"{name}\"");
    }
    match g.below(5) {
        0 => {
            let kind = ["not", "force_success", "force_failure"][g.below(3) as usize];
            format!(
                r#"{{"{kind}": {}}}"#,
                tree(g, budget - 1, depth + 1, leaves)
            )
        }
        k => {
            let kind = if k % 2 == 0 { "sequence" } else { "fallback" };
            let n = 1 + g.below(3);
            let kids: Vec<String> = (0..n)
                .map(|_| tree(g, (budget - 1) / n, depth + 1, leaves))
                .collect();
            format!(r#"{{"{kind}": [{}]}}"#, kids.join(", "))
        }
    }
}

pub fn random_design(seed: u64, budget: u64) -> Design {
    let mut g = Gen(seed);
    let mut leaves = Vec::new();
    let t = tree(&mut g, budget, 0, &mut leaves);
    design_from(&t, &leaves)
}

pub fn sample(g: &mut Gen) -> [f64; 2] {
    // Grid-aligned samples hit the predicates' boundaries (coefficients are
    // multiples of 0.1) as well as their interiors.
    let mut c = || {
        if g.below(3) == 0 {
            (g.below(21) as f64 - 10.0) / 10.0
        } else {
            (g.below(2001) as f64 - 1000.0) / 1000.0
        }
    };
    [c(), c()]
}

/// A random tree with exactly `n` leaves.
fn tree_of(g: &mut Gen, n: usize, leaves: &mut Vec<String>) -> String {
    shape(g, n, 6, leaves, &mut |g, leaves| tree(g, 1, 0, leaves))
}

/// A random shape of sequences and fallbacks (2–4 children) over exactly
/// `n` leaves made by `leaf`, with a `not` on one composite in `not_one_in`.
pub fn shape(
    g: &mut Gen,
    n: usize,
    not_one_in: u64,
    leaves: &mut Vec<String>,
    leaf: &mut dyn FnMut(&mut Gen, &mut Vec<String>) -> String,
) -> String {
    if n == 1 {
        return leaf(g, leaves);
    }
    let parts = (2 + g.below(3) as usize).min(n);
    let mut sizes = vec![n / parts; parts];
    sizes[0] += n % parts;
    let kind = if g.below(2) == 0 {
        "sequence"
    } else {
        "fallback"
    };
    let kids: Vec<String> = sizes
        .iter()
        .map(|&k| shape(g, k, not_one_in, leaves, leaf))
        .collect();
    let node = format!(r#"{{"{kind}": [{}]}}"#, kids.join(", "));
    if g.below(not_one_in) == 0 {
        format!(r#"{{"not": {node}}}"#)
    } else {
        node
    }
}

/// A random design with exactly `leaves` leaves (for benchmarks).
pub fn design_with_leaves(seed: u64, leaves: usize) -> Design {
    parse(&spec_with_leaves(seed, leaves))
}

/// The spec text of [`design_with_leaves`] (for the CLI).
pub fn spec_with_leaves(seed: u64, leaves: usize) -> String {
    let mut g = Gen(seed);
    let mut out = Vec::new();
    let t = tree_of(&mut g, leaves, &mut out);
    spec_text(&t, &out)
}

fn design_from(t: &str, leaves: &[String]) -> Design {
    parse(&spec_text(t, leaves))
}

fn spec_text(t: &str, leaves: &[String]) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "random", "state": ["x", "y"], "input": ["u"], "dynamics": {{"x": "u", "y": "0"}},
            "domain": {{"x": [-1, 1], "y": [-1, 1]}}, "tree": {t}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    )
}

fn parse(text: &str) -> Design {
    Design::new(
        ctbt::spec::parse_str(text, "random.json").unwrap_or_else(|e| panic!("{e}\n{text}")),
    )
}
