//! Larger designs for the scaling targets of issue 8 (benches/check.rs and
//! tests/scale.rs): a balanced binary tree whose leaves all run, and random
//! trees over two states whose leaves mostly run.
#![allow(dead_code)]

use super::random::Gen;

/// A balanced binary tree of sequences over 2ᵈ leaves (2ᵈ⁺¹ − 1 nodes): a
/// staircase in the plane. Leaf 2j drives x to j + 1, leaf 2j + 1 drives
/// y to j + 1, each with a progress certificate; the last one brakes so
/// the space stays invariant. Every leaf runs, and the design is proved
/// (N = 2ᵈ).
pub fn staircase(depth: u32) -> String {
    let k = 1usize << depth;
    let top = k / 2 + 1;
    let leaves: Vec<String> = (0..k)
        .map(|i| {
            let (var, n) = if i % 2 == 0 { ("x", i / 2 + 1) } else { ("y", i / 2 + 1) };
            let last = i + 1 == k;
            let drive = if last { format!("{n} + 0.5 - {var}") } else { "1".into() };
            let rate = if last { 0.5 } else { 1.0 };
            let (u, v) = if var == "x" { (drive.as_str(), "0") } else { ("0", drive.as_str()) };
            format!(
                r#""s{i}": {{"control": {{"u": "{u}", "v": "{v}"}}, "success": "{var} >= {n}", "exit_time": {{"progress": {{"V": "{n} - {var}", "rate": {rate}}}}}}}"#
            )
        })
        .collect();
    format!(
        r#"{{"ctbt": 1, "name": "staircase", "state": ["x", "y"], "input": ["u", "v"], "dynamics": {{"x": "u", "y": "v"}},
            "domain": {{"x": [0, {top}], "y": [0, {top}]}}, "tree": {}, "leaves": {{{}}}}}"#,
        halves(0, k),
        leaves.join(", ")
    )
}

fn halves(lo: usize, hi: usize) -> String {
    if hi - lo == 1 {
        return format!("\"s{lo}\"");
    }
    let mid = (lo + hi) / 2;
    format!(
        r#"{{"sequence": [{}, {}]}}"#,
        halves(lo, mid),
        halves(mid, hi)
    )
}

/// A random tree with exactly `n` leaves over x, y ∈ [-1, 1]: sequences and
/// fallbacks of 2–4 children, some `not`s, leaves with constant fields and
/// a success and a failure half-plane of one random linear form, each
/// covering much of the square (so most leaves' operating regions are not
/// empty, unlike uniformly random predicates).
pub fn busy_random(seed: u64, n: usize) -> String {
    let mut g = Gen(seed);
    let mut leaves = Vec::new();
    let tree = busy_tree(&mut g, n, &mut leaves);
    format!(
        r#"{{"ctbt": 1, "name": "busy-random", "state": ["x", "y"], "input": ["u", "v"], "dynamics": {{"x": "u", "y": "v"}},
            "domain": {{"x": [-1, 1], "y": [-1, 1]}}, "tree": {tree}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    )
}

fn busy_tree(g: &mut Gen, n: usize, leaves: &mut Vec<String>) -> String {
    super::random::shape(g, n, 8, leaves, &mut |g, leaves| {
        let name = format!("r{}", leaves.len());
        leaves.push(busy_leaf(g, &name));
        format!("\"{name}\"")
    })
}

fn busy_leaf(g: &mut Gen, name: &str) -> String {
    let (a, b) = loop {
        let (a, b) = (g.coef(), g.coef());
        if a != 0.0 || b != 0.0 {
            break (a, b);
        }
    };
    // Thresholds as fractions of the form's range on the square.
    let range = (a as f64).abs() + (b as f64).abs();
    let hi = (g.below(9) as f64 - 4.0) / 10.0 * range;
    let lo = hi - (1 + g.below(6)) as f64 / 10.0 * range;
    let field = [-1.0, -0.5, 0.0, 0.5, 1.0];
    let (u, v) = (field[g.below(5) as usize], field[g.below(5) as usize]);
    let r = |x: f64| (x * 100.0).round() / 100.0;
    format!(
        r#""{name}": {{"control": {{"u": "{u}", "v": "{v}"}}, "success": "{a} * x + {b} * y >= {}", "failure": "{a} * x + {b} * y <= {}"}}"#,
        r(hi),
        r(lo)
    )
}
