//! Seeded mutation fuzzing of the `ctbt` command line (issue 12, items 5
//! and 7): no external fuzzer, a splitmix64 generator of our own, and a
//! mutator over the shipped specs, the JSON fixtures and a slice of the
//! BehaviorTree.CPP XML fixtures, plus mutated flags per command.
//!
//! Every run is a real process of the `ctbt` binary with a wall-clock limit
//! enforced here (spawn, poll, kill). For every run we assert: it ends
//! within the limit, exits 0, 1 or 2 (not by a signal), prints no panic,
//! says why on exit 2, and leaves no `-o`/`--trajectories` file behind on
//! exit 2 (a pre-existing one is unchanged). Separately we count "accepted
//! nonsense": exit 0/1 on an input the generator knows is invalid (broken
//! JSON/XML, a duplicate key, a missing required key, a flag value outside
//! its documented range, docs/limits.md).
//!
//! * `quick` (in `cargo test`): a fixed seed, ~150 runs.
//! * `long` (`#[ignore]`): `CTBT_FUZZ_RUNS` (default 3000) runs from
//!   `CTBT_FUZZ_SEED` (default 1); prints the figures per command.
//!   `cargo test --release --test fuzz_cli -- --ignored --nocapture long`
//!   `CTBT_BIN=/path/to/ctbt` fuzzes that binary instead of this build's
//!   (before/after figures against an older commit).
//!
//! Reproducers of what it found live in tests/fixtures/fuzz/ with a
//! regression test each at the end of this file.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

// ---------------------------------------------------------------- PRNG

/// splitmix64: tiny, seedable, good enough for mutation choices.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 1.0 < p
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

// ---------------------------------------------------------------- corpus

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = rd.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|e| e == ext) {
            out.push(p);
        }
    }
}

struct Corpus {
    /// Specs (JSON with a `tree`).
    specs: Vec<(String, String)>,
    /// Leaves files for `import bt-cpp` (JSON without a `tree`).
    leaves: Vec<(String, String)>,
    xml: Vec<(String, String)>,
}

fn corpus() -> Corpus {
    let mut json = Vec::new();
    files_under(&root().join("specs"), "json", &mut json);
    files_under(&root().join("tests/fixtures"), "json", &mut json);
    let (mut specs, mut leaves) = (Vec::new(), Vec::new());
    for p in json {
        let text = std::fs::read_to_string(&p).unwrap();
        // The SARIF schema (112 KB) and spec/report schemas are not inputs.
        if text.len() > 20_000 || p.to_string_lossy().contains("schema") {
            continue;
        }
        let name = p.strip_prefix(root()).unwrap().display().to_string();
        if text.contains("\"tree\"") {
            specs.push((name, text));
        } else if text.contains("\"leaves\"") {
            leaves.push((name, text));
        }
    }
    let mut xml_files = Vec::new();
    files_under(&root().join("tests/fixtures/btcpp"), "xml", &mut xml_files);
    // A slice: every hand-written fixture and every third corpus file.
    let xml = xml_files
        .into_iter()
        .enumerate()
        .filter(|(i, p)| !p.to_string_lossy().contains("corpus") || i % 3 == 0)
        .map(|(_, p)| {
            let name = p.strip_prefix(root()).unwrap().display().to_string();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    Corpus { specs, leaves, xml }
}

// ---------------------------------------------------------------- JSON model

/// A JSON tree that keeps number text verbatim and allows duplicate keys,
/// so mutations can write `NaN`, `-0`, `1e308` or a key twice.
#[derive(Clone, Debug)]
enum J {
    Null,
    Bool(bool),
    Num(String),
    Str(String),
    Arr(Vec<J>),
    Obj(Vec<(String, J)>),
    /// Raw text spliced in as is.
    Raw(String),
}

fn to_j(v: &serde_json::Value) -> J {
    use serde_json::Value as V;
    match v {
        V::Null => J::Null,
        V::Bool(b) => J::Bool(*b),
        V::Number(n) => J::Num(n.to_string()),
        V::String(s) => J::Str(s.clone()),
        V::Array(a) => J::Arr(a.iter().map(to_j).collect()),
        V::Object(o) => J::Obj(o.iter().map(|(k, v)| (k.clone(), to_j(v))).collect()),
    }
}

fn emit(j: &J, out: &mut String) {
    match j {
        J::Null => out.push_str("null"),
        J::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        J::Num(n) | J::Raw(n) => out.push_str(n),
        J::Str(s) => out.push_str(&serde_json::to_string(s).unwrap()),
        J::Arr(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                emit(x, out);
            }
            out.push(']');
        }
        J::Obj(o) => {
            out.push('{');
            for (i, (k, v)) in o.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&serde_json::to_string(k).unwrap());
                out.push_str(": ");
                emit(v, out);
            }
            out.push('}');
        }
    }
}

/// Paths (child indices) of every node, in pre-order.
fn paths(j: &J, here: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    out.push(here.clone());
    let n = match j {
        J::Arr(a) => a.len(),
        J::Obj(o) => o.len(),
        _ => 0,
    };
    for i in 0..n {
        here.push(i);
        let child = match j {
            J::Arr(a) => &a[i],
            J::Obj(o) => &o[i].1,
            _ => unreachable!(),
        };
        paths(child, here, out);
        here.pop();
    }
}

fn at_mut<'a>(j: &'a mut J, path: &[usize]) -> &'a mut J {
    let mut cur = j;
    for &i in path {
        cur = match cur {
            J::Arr(a) => &mut a[i],
            J::Obj(o) => &mut o[i].1,
            _ => unreachable!(),
        };
    }
    cur
}

/// Names a spec declares, for random expressions and flags.
#[derive(Default, Clone)]
struct Names {
    state: Vec<String>,
    input: Vec<String>,
    params: Vec<String>,
    leaves: Vec<String>,
    domain: Vec<(String, f64, f64)>,
}

fn names_of(text: &str) -> Names {
    let mut n = Names::default();
    let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
        return n;
    };
    let strs = |k: &str| -> Vec<String> {
        v.get(k)
            .and_then(|a| a.as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    };
    let keys = |k: &str| -> Vec<String> {
        v.get(k)
            .and_then(|o| o.as_object())
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default()
    };
    n.state = strs("state");
    n.input = strs("input");
    n.params = keys("params");
    n.params.extend(keys("define"));
    n.leaves = keys("leaves");
    for s in &n.state {
        let b = v
            .get("domain")
            .and_then(|d| d.get(s))
            .and_then(|b| b.as_array());
        let (lo, hi) = match b.map(|b| (b[0].as_f64(), b.get(1).and_then(|x| x.as_f64()))) {
            Some((Some(lo), Some(hi))) => (lo, hi),
            _ => (-1.0, 1.0),
        };
        n.domain.push((s.clone(), lo, hi));
    }
    n
}

const FUNCS1: [&str; 8] = ["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sgn"];
const FUNCS2: [&str; 4] = ["min", "max", "atan2", "sat"];
const NUMBERS: [&str; 12] = [
    "0", "1", "-1", "0.5", "1e308", "1e-308", "-0", "3", "1e300", "2.5e-10", "100", "7",
];

fn num_expr(r: &mut Rng, n: &Names, depth: u32) -> String {
    let mut atoms: Vec<&str> = NUMBERS.to_vec();
    for s in n.state.iter().chain(&n.input).chain(&n.params) {
        atoms.push(s);
    }
    if depth == 0 || r.chance(0.3) {
        return r.pick(&atoms).to_string();
    }
    let d = depth - 1;
    match r.below(9) {
        0 => format!("{}({})", r.pick(&FUNCS1), num_expr(r, n, d)),
        1 => format!(
            "{}({}, {})",
            r.pick(&FUNCS2),
            num_expr(r, n, d),
            num_expr(r, n, d)
        ),
        2 => format!("{} / {}", num_expr(r, n, d), num_expr(r, n, d)),
        3 => format!("({}) ^ {}", num_expr(r, n, d), num_expr(r, n, d)),
        4 => format!("-({})", num_expr(r, n, d)),
        5 => format!(
            "if({}, {}, {})",
            bool_expr(r, n, d),
            num_expr(r, n, d),
            num_expr(r, n, d)
        ),
        6 => format!(
            "clamp({}, {}, {})",
            num_expr(r, n, d),
            num_expr(r, n, d),
            num_expr(r, n, d)
        ),
        _ => format!(
            "{} {} {}",
            num_expr(r, n, d),
            r.pick(&["+", "-", "*"]),
            num_expr(r, n, d)
        ),
    }
}

fn bool_expr(r: &mut Rng, n: &Names, depth: u32) -> String {
    if depth == 0 || r.chance(0.2) {
        return r.pick(&["true", "false"]).to_string();
    }
    let d = depth - 1;
    match r.below(5) {
        0 => format!("not ({})", bool_expr(r, n, d)),
        1 => format!(
            "({}) {} ({})",
            bool_expr(r, n, d),
            r.pick(&["and", "or"]),
            bool_expr(r, n, d)
        ),
        _ => format!(
            "{} {} {}",
            num_expr(r, n, d),
            r.pick(&["<", "<=", ">", ">=", "==", "!="]),
            num_expr(r, n, d)
        ),
    }
}

/// A random expression, sometimes ill-typed or syntactically broken.
fn random_expr(r: &mut Rng, n: &Names) -> String {
    let depth = 1 + r.below(4) as u32;
    let mut e = if r.chance(0.5) {
        num_expr(r, n, depth)
    } else {
        bool_expr(r, n, depth)
    };
    match r.below(12) {
        0 => e.push_str(" )"),
        1 => e = format!("{}{}", "(".repeat(300), e),
        2 => e = "sqrt(".repeat(260) + "1" + &")".repeat(260),
        3 => e.push_str(" + undefined_name"),
        _ => {}
    }
    e
}

/// What the mutation did, for the figures and the nonsense verdict.
#[derive(Clone)]
struct Mutated {
    text: String,
    what: String,
    /// The generator knows ctbt must refuse this input.
    invalid: bool,
}

fn json_depth(text: &str) -> usize {
    let (mut d, mut max, mut in_str, mut esc) = (0usize, 0usize, false, false);
    for c in text.bytes() {
        if in_str {
            match (esc, c) {
                (true, _) => esc = false,
                (false, b'\\') => esc = true,
                (false, b'"') => in_str = false,
                _ => {}
            }
            continue;
        }
        match c {
            b'"' => in_str = true,
            b'[' | b'{' => {
                d += 1;
                max = max.max(d)
            }
            b']' | b'}' => d = d.saturating_sub(1),
            _ => {}
        }
    }
    max
}

/// Does `text` parse as JSON (without risking the test's own stack)?
fn json_ok(text: &str) -> Option<bool> {
    if json_depth(text) > 100 {
        return None;
    }
    Some(serde_json::from_str::<serde_json::Value>(text).is_ok())
}

fn byte_mutation(r: &mut Rng, text: &str) -> (Vec<u8>, String) {
    let mut b = text.as_bytes().to_vec();
    let k = 1 + r.below(3);
    let mut what = Vec::new();
    for _ in 0..k {
        if b.is_empty() {
            break;
        }
        let i = r.below(b.len());
        match r.below(5) {
            0 => {
                b[i] ^= 1 << r.below(8);
                what.push("flip");
            }
            1 => {
                let len = 1 + r.below(16.min(b.len() - i));
                b.drain(i..i + len);
                what.push("delete");
            }
            2 => {
                let len = 1 + r.below(32.min(b.len() - i));
                let chunk = b[i..i + len].to_vec();
                let j = r.below(b.len());
                b.splice(j..j, chunk);
                what.push("duplicate");
            }
            3 => {
                let c = *r.pick(b"{}[]\",:0-.eE\\\x00\xff \n");
                b.insert(i, c);
                what.push("insert");
            }
            _ => {
                b[i] = *r.pick(b"{}[]\",:0-.eE\\ ");
                what.push("replace");
            }
        }
    }
    (b, format!("bytes:{}", what.join("+")))
}

const REQUIRED: [&str; 5] = ["ctbt", "state", "dynamics", "tree", "leaves"];

fn json_mutation(r: &mut Rng, text: &str, names: &Names, is_spec: bool) -> Mutated {
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let mut j = to_j(&v);
    let mut all = Vec::new();
    paths(&j, &mut Vec::new(), &mut all);
    let mut invalid = false;
    let what;
    match r.below(11) {
        0 => {
            // Delete a key of a random object.
            let objs: Vec<_> = all
                .iter()
                .filter(|p| matches!(at_mut(&mut j, p), J::Obj(o) if !o.is_empty()))
                .cloned()
                .collect();
            let p = r.pick(&objs).clone();
            let J::Obj(o) = at_mut(&mut j, &p) else {
                unreachable!()
            };
            let i = r.below(o.len());
            let (k, _) = o.remove(i);
            invalid = p.is_empty() && REQUIRED.contains(&k.as_str()) && (is_spec || k != "tree");
            what = format!("delete-key:{k}");
        }
        1 => {
            // Duplicate a key (same or another value): always refused.
            let objs: Vec<_> = all
                .iter()
                .filter(|p| matches!(at_mut(&mut j, p), J::Obj(o) if !o.is_empty()))
                .cloned()
                .collect();
            let p = r.pick(&objs).clone();
            let J::Obj(o) = at_mut(&mut j, &p) else {
                unreachable!()
            };
            let i = r.below(o.len());
            let dup = o[i].clone();
            let at = r.below(o.len() + 1);
            o.insert(at, dup.clone());
            invalid = true;
            what = format!("duplicate-key:{}", dup.0);
        }
        2 | 3 => {
            // Replace a number (or any scalar) by an extreme literal.
            let nums: Vec<_> = all
                .iter()
                .filter(|p| matches!(at_mut(&mut j, p), J::Num(_)))
                .cloned()
                .collect();
            let targets = if nums.is_empty() { &all } else { &nums };
            let p = r.pick(targets).clone();
            let lit = *r.pick(&[
                "1e308",
                "-1e308",
                "1e309",
                "-0",
                "NaN",
                "Infinity",
                "-Infinity",
                "123456789012345678901234567890123456789",
                "18446744073709551616",
                "-9223372036854775809",
                "4.9e-324",
                "0.1e-400",
                "1.7976931348623157e308",
                "0",
            ]);
            invalid = matches!(lit, "NaN" | "Infinity" | "-Infinity");
            *at_mut(&mut j, &p) = J::Raw(lit.to_string());
            what = format!("number:{lit}");
        }
        4 | 5 | 6 => {
            // Replace a string (usually an expression) by a random expression.
            let strs: Vec<_> = all
                .iter()
                .filter(|p| matches!(at_mut(&mut j, p), J::Str(_)))
                .cloned()
                .collect();
            let e = random_expr(r, names);
            if let Some(p) = (!strs.is_empty()).then(|| r.pick(&strs).clone()) {
                *at_mut(&mut j, &p) = J::Str(e);
            }
            what = "expression".into();
        }
        7 => {
            // Nest a random value deeply in arrays or in `not` decorators.
            let depth = *r.pick(&[10usize, 150, 199, 200, 201, 300, 511, 513, 5000, 100_000]);
            let p = if r.chance(0.5) {
                // The tree, so the depth limit of the tree is probed.
                match &j {
                    J::Obj(o) => o
                        .iter()
                        .position(|(k, _)| k == "tree")
                        .map(|i| vec![i])
                        .unwrap_or_default(),
                    _ => vec![],
                }
            } else {
                r.pick(&all).clone()
            };
            let dec = *r.pick(&["not", "force_success", "force_failure"]);
            let seq = r.chance(0.3);
            let node = at_mut(&mut j, &p);
            let mut inner = std::mem::replace(node, J::Null);
            let mut raw_open = String::new();
            let mut raw_close = String::new();
            for _ in 0..depth {
                if seq {
                    raw_open.push_str("{\"sequence\": [");
                    raw_close.push_str("]}");
                } else {
                    raw_open.push_str(&format!("{{\"{dec}\": "));
                    raw_close.push('}');
                }
            }
            let mut s = String::new();
            emit(&inner, &mut s);
            inner = J::Raw(format!("{raw_open}{s}{raw_close}"));
            *node = inner;
            // A JSON depth past 512 levels is a documented limit.
            invalid = depth * if seq { 2 } else { 1 } > 512;
            what = format!("nest:{depth}");
        }
        8 => {
            let mut s = String::new();
            emit(&j, &mut s);
            let cut = r.below(s.len().max(1));
            s.truncate(s.floor_char_boundary_compat(cut));
            return Mutated {
                text: s,
                what: "truncate".into(),
                invalid: true,
            };
        }
        9 => {
            let mut s = String::new();
            emit(&j, &mut s);
            let tail: &str = *r.pick(&["}", "]", " x", "{}", ",", "\u{0}", " null", "\n// c"]);
            s.push_str(tail);
            return Mutated {
                text: s,
                what: "trailing".into(),
                invalid: true,
            };
        }
        _ => {
            // Change a scalar's type.
            let p = r.pick(&all).clone();
            let repl = match r.below(5) {
                0 => J::Null,
                1 => J::Bool(true),
                2 => J::Arr(vec![]),
                3 => J::Obj(vec![]),
                _ => J::Str(String::new()),
            };
            invalid = p.is_empty(); // the whole document replaced
            *at_mut(&mut j, &p) = repl;
            what = "retype".into();
        }
    }
    let mut s = String::new();
    emit(&j, &mut s);
    Mutated {
        text: s,
        what,
        invalid,
    }
}

trait FloorBoundary {
    fn floor_char_boundary_compat(&self, i: usize) -> usize;
}
impl FloorBoundary for String {
    fn floor_char_boundary_compat(&self, mut i: usize) -> usize {
        while !self.is_char_boundary(i) {
            i -= 1;
        }
        i
    }
}

fn mutate_json(r: &mut Rng, text: &str, names: &Names, is_spec: bool) -> (Vec<u8>, String, bool) {
    match r.below(10) {
        0..=2 => (text.as_bytes().to_vec(), "none".into(), false),
        3 | 4 => {
            let (b, what) = byte_mutation(r, text);
            let invalid = match std::str::from_utf8(&b) {
                Err(_) => true,
                Ok(s) => json_ok(s) == Some(false),
            };
            (b, what, invalid)
        }
        _ => {
            let m = json_mutation(r, text, names, is_spec);
            (m.text.into_bytes(), m.what, m.invalid)
        }
    }
}

// ---------------------------------------------------------------- XML

const XML_TAGS: [&str; 16] = [
    "Sequence",
    "Fallback",
    "ReactiveSequence",
    "ReactiveFallback",
    "Parallel",
    "Inverter",
    "RetryUntilSuccessful",
    "Repeat",
    "ForceSuccess",
    "SubTree",
    "Action",
    "Condition",
    "BehaviorTree",
    "root",
    "heat",
    "NoSuchNode",
];

fn mutate_xml(r: &mut Rng, text: &str) -> (Vec<u8>, String, bool) {
    let ranges: Vec<(usize, usize, String, bool)> = match roxmltree::Document::parse(text) {
        Ok(doc) => doc
            .descendants()
            .filter(|n| n.is_element())
            .map(|n| {
                let rg = n.range();
                let self_closing = text[..rg.end].ends_with("/>");
                (
                    rg.start,
                    rg.end,
                    n.tag_name().name().to_string(),
                    self_closing,
                )
            })
            .collect(),
        Err(_) => vec![],
    };
    let mut s = text.to_string();
    let what;
    match r.below(9) {
        0 => return (s.into_bytes(), "none".into(), false),
        1 => {
            let (b, w) = byte_mutation(r, text);
            let invalid = match std::str::from_utf8(&b) {
                Err(_) => true,
                Ok(t) => roxmltree::Document::parse(t).is_err(),
            };
            return (b, w, invalid);
        }
        _ if ranges.len() < 2 => return (s.into_bytes(), "none".into(), false),
        2 => {
            let (a, b, ref name, _) = ranges[1 + r.below(ranges.len() - 1)];
            s.replace_range(a..b, "");
            what = format!("delete-element:{name}");
        }
        3 => {
            let (a, b, ref name, _) = ranges[1 + r.below(ranges.len() - 1)];
            let copy = s[a..b].to_string();
            let n = *r.pick(&[1usize, 2, 50]);
            s.insert_str(b, &copy.repeat(n));
            what = format!("duplicate-element:{name}x{n}");
        }
        4 | 5 => {
            let (a, b, ref name, sc) = ranges[1 + r.below(ranges.len() - 1)];
            let new = *r.pick(&XML_TAGS);
            if !sc {
                let close = format!("</{name}>");
                if s[..b].ends_with(&close) {
                    s.replace_range(b - close.len()..b, &format!("</{new}>"));
                }
            }
            s.replace_range(a + 1..a + 1 + name.len(), new);
            what = format!("rename:{name}->{new}");
        }
        6 => {
            // Unbalanced: drop an end tag or add a stray open tag.
            let (a, b, ref name, sc) = ranges[1 + r.below(ranges.len() - 1)];
            let close = format!("</{name}>");
            if !sc && s[..b].ends_with(&close) {
                s.replace_range(b - close.len()..b, "");
            } else {
                s.insert_str(a, "<Sequence>");
            }
            what = "unbalanced".into();
            return (s.into_bytes(), what, true);
        }
        7 => {
            let (a, b, _, _) = ranges[1 + r.below(ranges.len() - 1)];
            let depth = *r.pick(&[50usize, 199, 201, 455, 457, 2000, 50_000]);
            let tag = *r.pick(&["Inverter", "Sequence", "ForceSuccess", "Foo"]);
            s.insert_str(b, &format!("</{tag}>").repeat(depth));
            s.insert_str(a, &format!("<{tag}>").repeat(depth));
            what = format!("nest:{tag}x{depth}");
            // docs/limits.md: more than 456 levels of XML are refused (and
            // the test's own parser must not recurse that deep).
            if depth > 400 {
                return (s.into_bytes(), what, depth > 456);
            }
        }
        _ => {
            let cut = s.floor_char_boundary_compat(r.below(s.len()));
            s.truncate(cut);
            what = "truncate".into();
        }
    }
    let invalid = roxmltree::Document::parse(&s).is_err();
    (s.into_bytes(), what, invalid)
}

/// A leaves file with one leaf per name an XML file may look up: every
/// element name, `ID` and `name` attribute that is not a BT.CPP built-in.
fn synthetic_leaves(xml: &str) -> String {
    let mut names = std::collections::BTreeSet::new();
    if let Ok(doc) = roxmltree::Document::parse(xml) {
        for n in doc.descendants().filter(|n| n.is_element()) {
            let tag = n.tag_name().name();
            if !XML_TAGS.contains(&tag) && tag != "TreeNodesModel" {
                names.insert(tag.to_string());
            }
            for a in ["ID", "name"] {
                if let Some(v) = n.attribute(a) {
                    names.insert(v.to_string());
                }
            }
        }
    }
    let leaves: Vec<String> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let leaf = if i % 3 == 0 {
                r#"{"condition": "x > 0"}"#.to_string()
            } else {
                format!(
                    r#"{{"control": {{"u": "{}"}}, "success": "x >= {}"}}"#,
                    if i % 2 == 0 { 1 } else { -1 },
                    i % 5
                )
            };
            format!("{}: {leaf}", serde_json::to_string(n).unwrap())
        })
        .collect();
    format!(
        r#"{{"ctbt": 1, "name": "synthetic", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}}, "domain": {{"x": [-5, 5]}}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    )
}

// ---------------------------------------------------------------- cases

#[derive(Clone)]
struct Case {
    cmd: &'static str,
    /// Files to write into the run's directory before the run.
    files: Vec<(String, Vec<u8>)>,
    /// Arguments; `@` at the start of one is replaced by the run directory.
    args: Vec<String>,
    /// Output files the run may write (relative), with their prior content.
    outputs: Vec<(String, Option<Vec<u8>>)>,
    /// Why ctbt must refuse this case, if the generator knows it must.
    invalid: Option<String>,
    what: String,
    /// The input the mutations started from.
    seed_file: String,
}

const BAD_NUMS: [&str; 16] = [
    "-1",
    "0",
    "-0",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "18446744073709551616",
    "99999999999999999999999999",
    "",
    "abc",
    "0x10",
    "1e-320",
    "5000",
    "1025",
    "  2",
];

fn parse_f(v: &str) -> Option<f64> {
    v.parse::<f64>().ok()
}

/// Is `value` known to be refused for `flag` of `cmd` (docs/limits.md)?
fn flag_invalid(cmd: &str, flag: &str, value: &str) -> bool {
    let f = parse_f(value);
    let u = value.parse::<u64>().ok();
    match flag {
        "--timeout" => !f.is_some_and(|t| t > 0.0 && t <= 86_400.0),
        "--jobs" => !u.is_some_and(|n| (1..=1024).contains(&n)),
        "--samples" if cmd == "simulate" => !u.is_some_and(|n| (1..=1_000_000_000).contains(&n)),
        "--samples" if cmd == "plot" => !u.is_some_and(|n| n <= 1000),
        "--simulate" => !u.is_some_and(|n| n <= 1_000_000_000),
        "--horizon" if cmd == "plot" => !f.is_some_and(|t| t > 0.0 && t <= 1e6),
        "--horizon" => !f.is_some_and(|t| t > 0.0 && t <= 1e9),
        "--seed" => u.is_none(),
        "--resolution" | "--arrows" | "--max-nodes" => u.is_none(),
        "--rtol" | "--atol" => !f.is_some_and(|t| t > 0.0 && t.is_finite()),
        "--format" => {
            !["text", "json", "sarif"].contains(&value) || (value == "sarif" && cmd != "check")
        }
        "--what" => !["tree", "prepares"].contains(&value),
        _ => false,
    }
}

/// Values cheap to run when accepted: a flag mutation must not turn a
/// legitimate run into a legitimately long one (e.g. 10^6 samples).
fn bad_value(r: &mut Rng, flag: &str) -> String {
    match flag {
        "--format" => r
            .pick(&["xml", "JSON", "", "sarif", "json", "text"])
            .to_string(),
        "--what" => r.pick(&["both", "", "Tree"]).to_string(),
        "--samples" | "--simulate" => r
            .pick(&[
                "-1",
                "0",
                "1000000001",
                "10000000000",
                "18446744073709551616",
                "NaN",
                "1.5",
                "",
                "1001",
            ])
            .to_string(),
        "--resolution" | "--arrows" => r
            .pick(&[
                "0",
                "1",
                "-1",
                "",
                "2",
                "18446744073709551615",
                "4294967296",
                "100000",
            ])
            .to_string(),
        "--seed" => r
            .pick(&[
                "-1",
                "18446744073709551615",
                "18446744073709551616",
                "0",
                "1e3",
                "x",
            ])
            .to_string(),
        "--max-nodes" => r
            .pick(&["0", "1", "-1", "18446744073709551615", "3"])
            .to_string(),
        "--timeout" => r
            .pick(&[
                "-1", "0", "-0", "NaN", "inf", "86401", "1e308", "1e-320", "abc", "", "0.000001",
            ])
            .to_string(),
        "--horizon" => r
            .pick(&[
                "-1", "0", "-0", "NaN", "inf", "1e10", "1e308", "1e-300", "abc", "", "1000001",
            ])
            .to_string(),
        _ => r.pick(&BAD_NUMS).to_string(),
    }
}

fn state_assign(r: &mut Rng, n: &Names) -> String {
    let mut parts: Vec<String> = n
        .domain
        .iter()
        .map(|(s, lo, hi)| {
            let v = if r.chance(0.1) {
                r.pick(&["NaN", "1e308", "-inf", "", "x"]).to_string()
            } else {
                format!("{}", (r.range(*lo, *hi) * 100.0).round() / 100.0)
            };
            format!("{s}={v}")
        })
        .collect();
    if r.chance(0.1) && !parts.is_empty() {
        parts.pop();
    }
    if r.chance(0.05) {
        parts.push("nosuch=1".into());
    }
    if parts.is_empty() {
        parts.push("x=1".into());
    }
    parts.join(",")
}

fn states_file(r: &mut Rng, n: &Names) -> (Vec<u8>, bool) {
    let k = 1 + r.below(3);
    let objs: Vec<String> = (0..k)
        .map(|_| {
            let fields: Vec<String> = n
                .domain
                .iter()
                .map(|(s, lo, hi)| {
                    format!("\"{s}\": {}", (r.range(*lo, *hi) * 10.0).round() / 10.0)
                })
                .collect();
            format!("{{{}}}", fields.join(", "))
        })
        .collect();
    let text = format!("[{}]", objs.join(", "));
    if r.chance(0.4) {
        let m = json_mutation(r, &text, n, false);
        (m.text.into_bytes(), m.invalid)
    } else {
        (text.into_bytes(), false)
    }
}

const COMMANDS: [&str; 9] = [
    "check", "regions", "graph", "eval", "simulate", "plot", "import", "export", "schema",
];

fn gen_case(r: &mut Rng, c: &Corpus) -> Case {
    let cmd = *r.pick(&COMMANDS);
    let mut files = Vec::new();
    let mut args: Vec<String> = Vec::new();
    let mut invalid: Option<String> = None;
    let mut outputs = Vec::new();
    let mut what;
    let seed_file;
    let push = |args: &mut Vec<String>, xs: &[&str]| args.extend(xs.iter().map(|s| s.to_string()));

    if cmd == "import" {
        let (name, xml) = r.pick(&c.xml);
        seed_file = name.clone();
        let (xb, xw, xinv) = mutate_xml(r, xml);
        // The shipped leaves file fits the hand-written fixtures; for the
        // corpus files, a leaves file with a leaf for every node name.
        let synthetic = (String::from("synthetic"), synthetic_leaves(xml));
        let (lname, leaves) = if name.contains("corpus") && r.chance(0.8) {
            &synthetic
        } else {
            r.pick(&c.leaves)
        };
        let lnames = names_of(leaves);
        let (lb, lw, linv) = if r.chance(0.3) {
            mutate_json(r, leaves, &lnames, false)
        } else {
            (leaves.as_bytes().to_vec(), "none".into(), false)
        };
        what = format!("xml:{xw} leaves({lname}):{lw}");
        files.push(("tree.xml".into(), xb));
        files.push(("leaves.json".into(), lb));
        push(
            &mut args,
            &[
                "import",
                "bt-cpp",
                "@/tree.xml",
                "--leaves",
                "@/leaves.json",
            ],
        );
        if xinv {
            invalid = Some("malformed XML".into());
        }
        if linv {
            invalid = Some("invalid leaves file".into());
        }
        for f in ["--treat-as-reactive", "--copy-duplicate-leaves"] {
            if r.chance(0.6) {
                push(&mut args, &[f]);
            }
        }
        if r.chance(0.2) {
            let v = bad_value(r, "--max-nodes");
            if flag_invalid(cmd, "--max-nodes", &v) {
                invalid = Some(format!("--max-nodes {v}"));
            }
            args.extend(["--max-nodes".into(), v]);
        }
    } else if cmd == "schema" {
        seed_file = String::new();
        let w = *r.pick(&["spec", "report", "Spec", "", "both"]);
        push(&mut args, &["schema", w]);
        if !["spec", "report"].contains(&w) {
            invalid = Some(format!("schema {w}"));
        }
        if r.chance(0.2) {
            push(&mut args, &["-o", "@/out"]);
            invalid = Some("schema has no -o".into());
        }
        what = format!("schema {w}");
    } else {
        let two_d: Vec<_> = c
            .specs
            .iter()
            .filter(|(_, t)| names_of(t).state.len() >= 2)
            .collect();
        let (name, text) = if cmd == "plot" && r.chance(0.9) {
            *r.pick(&two_d)
        } else {
            r.pick(&c.specs)
        };
        seed_file = name.clone();
        let names = names_of(text);
        let (sb, sw, sinv) = mutate_json(r, text, &names, true);
        what = sw;
        if sinv {
            invalid = Some(format!("spec: {what}"));
        }
        files.push(("spec.json".into(), sb));
        let spec = "@/spec.json".to_string();
        match cmd {
            "export" => push(&mut args, &["export", "bt-cpp", &spec]),
            "plot" => {
                let st = &names.state;
                let (x, y) = match st.len() {
                    0 => ("x".to_string(), "y".to_string()),
                    1 => (st[0].clone(), st[0].clone()),
                    _ => {
                        let i = r.below(st.len());
                        let mut j = r.below(st.len());
                        if j == i && !r.chance(0.1) {
                            j = (i + 1) % st.len();
                        }
                        (st[i].clone(), st[j].clone())
                    }
                };
                // A one-state design is drawn over time: its only state
                // may be named for either axis (src/plot, `axes`).
                if x == y && st.len() >= 2 {
                    invalid = invalid.or(Some("plot --x = --y".into()));
                }
                push(&mut args, &["plot", &spec, "--x", &x, "--y", &y]);
                let res = (5 + r.below(20)).to_string();
                let arr = r.below(6).to_string();
                let smp = r.below(3).to_string();
                let hz = format!("{}", 0.5 + r.below(4) as f64);
                push(
                    &mut args,
                    &[
                        "--resolution",
                        &res,
                        "--arrows",
                        &arr,
                        "--samples",
                        &smp,
                        "--horizon",
                        &hz,
                    ],
                );
                if r.chance(0.3) {
                    let f = state_assign(r, &names);
                    push(&mut args, &["--from", &f]);
                }
                if r.chance(0.2) {
                    let a = state_assign(r, &names);
                    push(&mut args, &["--at", &a]);
                }
            }
            _ => {
                push(&mut args, &[cmd, &spec]);
                let t = *r.pick(&["0.5", "0.2", "1"]);
                let jobs = *r.pick(&["1", "2"]);
                push(&mut args, &["--timeout", t, "--jobs", jobs]);
                if r.chance(0.4) {
                    let f = *r.pick(&["text", "json", "sarif"]);
                    if f == "sarif" && cmd != "check" {
                        invalid = invalid.or(Some("--format sarif".into()));
                    }
                    push(&mut args, &["--format", f]);
                }
                if r.chance(0.1) {
                    push(&mut args, &["-q"]);
                }
                match cmd {
                    "check" => {
                        for f in ["--strict", "--allow-unknown"] {
                            if r.chance(0.2) {
                                push(&mut args, &[f]);
                            }
                        }
                        if r.chance(0.3) {
                            let n = r.below(4).to_string();
                            let s = r.below(100).to_string();
                            push(
                                &mut args,
                                &["--simulate", &n, "--horizon", "2", "--seed", &s],
                            );
                        }
                    }
                    "graph" => {
                        if r.chance(0.5) {
                            push(&mut args, &["--what", "prepares"]);
                        }
                    }
                    "eval" => {
                        if r.chance(0.1) {
                            // A states file that does not exist.
                            push(&mut args, &["--states", "@/nosuch.json"]);
                            invalid = invalid.or(Some("missing states file".into()));
                        } else {
                            let (b, inv) = states_file(r, &names);
                            if inv {
                                invalid = invalid.or(Some("invalid states file".into()));
                            }
                            files.push(("states.json".into(), b));
                            push(&mut args, &["--states", "@/states.json"]);
                        }
                    }
                    "simulate" => {
                        if r.chance(0.5) {
                            let f = state_assign(r, &names);
                            push(&mut args, &["--from", &f]);
                        } else {
                            let n = (1 + r.below(3)).to_string();
                            push(&mut args, &["--samples", &n]);
                        }
                        let hz = format!("{}", 0.5 + r.below(5) as f64);
                        let seed = r.below(1000).to_string();
                        push(&mut args, &["--horizon", &hz, "--seed", &seed]);
                        for f in ["--stop-at-success", "--check-transitions"] {
                            if r.chance(0.2) {
                                push(&mut args, &[f]);
                            }
                        }
                        if r.chance(0.3) {
                            push(&mut args, &["--trajectories", "@/traj.csv"]);
                            outputs.push(("traj.csv".to_string(), None));
                        }
                    }
                    _ => {}
                }
            }
        }
    }

    // -o into the run directory, sometimes over a file that already exists.
    let takes_o = !matches!(cmd, "schema");
    if takes_o && (cmd == "plot" || r.chance(0.6)) {
        let out = if cmd == "plot" && r.chance(0.8) {
            *r.pick(&["out.svg", "sub/out.svg"])
        } else {
            *r.pick(&["out.txt", "out.svg", "sub/out.json"])
        };
        push(&mut args, &["-o", &format!("@/{out}")]);
        let prior = if r.chance(0.3) && !out.starts_with("sub/") {
            let b = b"pre-existing content\n".to_vec();
            files.push((out.to_string(), b.clone()));
            Some(b)
        } else {
            None
        };
        outputs.push((out.to_string(), prior));
    }

    // Flag mutations: replace a value, add a conflict, or an unknown flag.
    if r.chance(0.25) {
        let valued: Vec<usize> = (0..args.len().saturating_sub(1))
            .filter(|&i| {
                args[i].starts_with("--")
                    && !args[i + 1].starts_with("--")
                    && ![
                        "--from",
                        "--at",
                        "--states",
                        "--leaves",
                        "--x",
                        "--y",
                        "--trajectories",
                    ]
                    .contains(&args[i].as_str())
            })
            .collect();
        match r.below(4) {
            0 | 1 if !valued.is_empty() => {
                let i = *r.pick(&valued);
                let flag = args[i].clone();
                let v = bad_value(r, &flag);
                if flag_invalid(cmd, &flag, &v) {
                    invalid = Some(format!("{flag} {v:?}"));
                } else if invalid.as_deref() == Some("--format sarif") && flag == "--format" {
                    // The value that made the case invalid was replaced.
                    invalid = None;
                }
                what.push_str(&format!(" flag:{flag}={v:?}"));
                // `--flag=value` so that `-1` and `` stay values.
                args[i] = format!("{flag}={v}");
                args.remove(i + 1);
            }
            2 => {
                let (conflict, must): (Vec<&str>, bool) = match cmd {
                    "simulate" => (vec!["--samples", "2", "--from", "x=1"], true),
                    "check" | "regions" | "graph" | "eval" => {
                        (vec!["--format", "sarif", "--format", "json"], true)
                    }
                    "plot" => (vec!["--samples", "1001"], true),
                    "import" => (vec!["--leaves", "@/leaves.json"], true),
                    _ => (vec!["-o", "@/a", "-o", "@/b"], true),
                };
                if must {
                    invalid = Some(format!("conflict {}", conflict.join(" ")));
                }
                what.push_str(&format!(" conflict:{}", conflict.join(" ")));
                push(&mut args, &conflict);
            }
            _ => {
                let f = *r.pick(&["--no-such-flag", "--timeout", "-z", "--jobs=1 --jobs=2"]);
                invalid = Some(format!("flag {f}"));
                what.push_str(&format!(" unknown:{f}"));
                args.extend(f.split(' ').map(str::to_string));
            }
        }
    }

    Case {
        cmd,
        files,
        args,
        outputs,
        invalid,
        what,
        seed_file,
    }
}

// ---------------------------------------------------------------- running

const LIMIT: Duration = Duration::from_secs(20);

#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    Exit(i32),
    Signal(i32),
    Hang,
}

struct Run {
    outcome: Outcome,
    /// Standard error without the `CTBT_TRACE` lines.
    stderr: String,
    wall: Duration,
    /// The slowest solver query (`CTBT_TRACE`) less the `--timeout` it ran
    /// under: how far the per-query limit was overshot (negative: within).
    overshoot: Option<f64>,
    /// Findings (bugs) of this run.
    bugs: Vec<String>,
    nonsense: Option<String>,
}

/// The binary under test: `CTBT_BIN` when set (to fuzz another build,
/// e.g. an older commit for before/after figures), else the one cargo built.
fn binary() -> PathBuf {
    std::env::var_os("CTBT_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_ctbt")))
}

fn run_case(case: &Case, dir: &Path) -> Run {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    for (name, bytes) in &case.files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    let d = dir.to_str().unwrap();
    let args: Vec<String> = case.args.iter().map(|a| a.replacen('@', d, 1)).collect();
    let err_path = dir.join(".stderr");
    let start = Instant::now();
    let mut child = Command::new(binary())
        .args(&args)
        .env("NO_COLOR", "1")
        .env("CTBT_TRACE", "1")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let outcome = loop {
        if let Some(st) = child.try_wait().unwrap() {
            use std::os::unix::process::ExitStatusExt;
            break match (st.code(), st.signal()) {
                (Some(c), _) => Outcome::Exit(c),
                (None, Some(s)) => Outcome::Signal(s),
                _ => Outcome::Signal(-1),
            };
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break Outcome::Hang;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let wall = start.elapsed();
    let full = String::from_utf8_lossy(&std::fs::read(&err_path).unwrap_or_default()).into_owned();
    let (stderr, slowest) = split_trace(&full);
    let overshoot = slowest.map(|s| s - timeout_of(&args));
    let mut bugs = Vec::new();
    match &outcome {
        Outcome::Hang => bugs.push(format!("hang (> {LIMIT:?})")),
        Outcome::Signal(s) => bugs.push(format!("killed by signal {s}")),
        Outcome::Exit(c) if ![0, 1, 2].contains(c) => bugs.push(format!("exit code {c}")),
        _ => {}
    }
    // docs/limits.md: a query returns within 2 × --timeout + 0.25 s of
    // wall time whatever z3 does; 3 s of slack for a loaded machine.
    if let Some(s) = slowest {
        let t = timeout_of(&args);
        if s > 2.0 * t + 3.0 {
            bugs.push(format!("a solver query took {s:.2} s under --timeout {t}"));
        }
    }
    if full.contains("panicked at") || full.contains("RUST_BACKTRACE") {
        bugs.push("panic".into());
    }
    if outcome == Outcome::Exit(2) {
        if stderr.trim().is_empty() {
            bugs.push("empty stderr on exit 2".into());
        }
        // docs/verdicts.md: on exit 2 `-o` is left untouched, except that
        // `check --format sarif` records the problem in the SARIF file.
        let sarif = case.cmd == "check"
            && case
                .args
                .windows(2)
                .any(|w| w[0] == "--format" && w[1] == "sarif")
            || case.args.iter().any(|a| a == "--format=sarif");
        for (name, prior) in &case.outputs {
            let now = std::fs::read(dir.join(name)).ok();
            if sarif && name != "traj.csv" {
                if let Some(now) = now.filter(|n| Some(n) != prior.as_ref()) {
                    let log: Result<serde_json::Value, _> = serde_json::from_slice(&now);
                    let ok = log.as_ref().is_ok_and(|l| {
                        l["runs"][0]["invocations"][0]["executionSuccessful"] == false
                    });
                    if !ok {
                        bugs.push(format!(
                            "exit 2 and {name} is not a SARIF log of the failure"
                        ));
                    }
                }
                continue;
            }
            if now != *prior {
                bugs.push(format!(
                    "exit 2 but {name} was {}",
                    if prior.is_some() {
                        "changed"
                    } else {
                        "written"
                    }
                ));
            }
        }
    }
    let nonsense = match (&outcome, &case.invalid) {
        (Outcome::Exit(0 | 1), Some(why)) => Some(why.clone()),
        _ => None,
    };
    Run {
        outcome,
        stderr,
        wall,
        overshoot,
        bugs,
        nonsense,
    }
}

/// Splits the `CTBT_TRACE` lines (`[N ms] answer <- query`) off standard
/// error: (the rest, the slowest query in seconds).
fn split_trace(full: &str) -> (String, Option<f64>) {
    let mut rest = String::new();
    let mut slowest: Option<f64> = None;
    for line in full.lines() {
        let ms = line
            .strip_prefix('[')
            .and_then(|l| l.split_once(" ms] "))
            .and_then(|(ms, _)| ms.parse::<f64>().ok());
        match ms {
            Some(ms) => slowest = Some(slowest.unwrap_or(0.0).max(ms / 1000.0)),
            None => {
                rest.push_str(line);
                rest.push('\n');
            }
        }
    }
    (rest, slowest)
}

/// The `--timeout` a run's queries had (the last one given; 10 s default).
fn timeout_of(args: &[String]) -> f64 {
    let mut t = 10.0;
    for (i, a) in args.iter().enumerate() {
        let v = match a.strip_prefix("--timeout=") {
            Some(v) => Some(v),
            None if a == "--timeout" => args.get(i + 1).map(String::as_str),
            None => None,
        };
        if let Some(v) = v.and_then(|v| v.parse::<f64>().ok()) {
            t = v;
        }
    }
    t
}

#[derive(Default)]
struct Figures {
    tried: usize,
    clean2: usize,
    exit0: usize,
    exit1: usize,
    panics: usize,
    signals: usize,
    hangs: usize,
    other: usize,
    nonsense: usize,
    worst: Duration,
    worst_what: String,
    /// Runs with at least one solver query, and the worst overshoot of the
    /// per-query limit among them (seconds past `--timeout`).
    queried: usize,
    overshoot: Option<f64>,
    overshoot_what: String,
}

struct Report {
    per_cmd: BTreeMap<&'static str, Figures>,
    bugs: Vec<String>,
    nonsense: Vec<String>,
    total: Duration,
}

fn describe(i: usize, seed: u64, case: &Case) -> String {
    format!(
        "seed {seed} case {i}: ctbt {} [{}; from {}]",
        case.args.join(" "),
        case.what,
        case.seed_file
    )
}

/// Where a finding's inputs are kept for reduction (not in the repo).
fn keep(i: usize, seed: u64, case: &Case, dir: &Path) {
    let keep = std::env::temp_dir().join(format!("ctbt-fuzz-findings/{seed}-{i}"));
    let _ = std::fs::create_dir_all(&keep);
    for (name, bytes) in &case.files {
        let p = keep.join(name);
        let _ = std::fs::create_dir_all(p.parent().unwrap());
        let _ = std::fs::write(p, bytes);
    }
    let _ = std::fs::write(keep.join("ARGS"), case.args.join("\n"));
    let _ = std::fs::copy(dir.join(".stderr"), keep.join("stderr"));
}

fn fuzz(seed: u64, runs: usize, threads: usize) -> Report {
    let corpus = corpus();
    let mut r = Rng::new(seed);
    // Generated on a thread with a large stack: the mutated documents are
    // deep, and serde_json/roxmltree recurse.
    let cases: Vec<Case> = std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(256 << 20)
            .spawn_scoped(s, || (0..runs).map(|_| gen_case(&mut r, &corpus)).collect())
            .unwrap()
            .join()
            .unwrap()
    });
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, Run)>> = Mutex::new(Vec::new());
    let base = tempfile::tempdir().unwrap();
    let start = Instant::now();
    std::thread::scope(|s| {
        for t in 0..threads {
            let (cases, next, results) = (&cases, &next, &results);
            let dir = base.path().join(format!("w{t}"));
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= cases.len() {
                    break;
                }
                let run = run_case(&cases[i], &dir);
                if !run.bugs.is_empty() || run.nonsense.is_some() {
                    keep(i, seed, &cases[i], &dir);
                }
                results.lock().unwrap().push((i, run));
            });
        }
    });
    let total = start.elapsed();
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|(i, _)| *i);
    let mut rep = Report {
        per_cmd: BTreeMap::new(),
        bugs: vec![],
        nonsense: vec![],
        total,
    };
    for (i, run) in results {
        let case = &cases[i];
        let f = rep.per_cmd.entry(case.cmd).or_default();
        f.tried += 1;
        match run.outcome {
            Outcome::Exit(0) => f.exit0 += 1,
            Outcome::Exit(1) => f.exit1 += 1,
            Outcome::Exit(2) if !run.stderr.trim().is_empty() => f.clean2 += 1,
            Outcome::Signal(_) => f.signals += 1,
            Outcome::Hang => f.hangs += 1,
            _ => f.other += 1,
        }
        if run.bugs.iter().any(|b| b == "panic") {
            f.panics += 1;
        }
        if run.wall > f.worst {
            f.worst = run.wall;
            f.worst_what = describe(i, seed, case);
        }
        if let Some(o) = run.overshoot {
            f.queried += 1;
            if f.overshoot.is_none_or(|w| o > w) {
                f.overshoot = Some(o);
                f.overshoot_what = describe(i, seed, case);
            }
        }
        if let Some(why) = run.nonsense {
            f.nonsense += 1;
            rep.nonsense.push(format!(
                "{} -> {:?} although {why}",
                describe(i, seed, case),
                run.outcome
            ));
        }
        if !run.bugs.is_empty() {
            let tail: String = run.stderr.chars().take(600).collect();
            rep.bugs.push(format!(
                "{}: {}\n    stderr: {tail}",
                describe(i, seed, case),
                run.bugs.join(", ")
            ));
        }
    }
    rep
}

fn print(rep: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<9} {:>6} {:>7} {:>6} {:>6} {:>6} {:>7} {:>5} {:>5} {:>8} {:>8} {:>7} {:>9}",
        "command",
        "tried",
        "clean2",
        "exit0",
        "exit1",
        "panic",
        "signal",
        "hang",
        "other",
        "nonsense",
        "worst",
        "queried",
        "overshoot"
    );
    let mut all = Figures::default();
    for (cmd, f) in &rep.per_cmd {
        let _ = writeln!(
            s,
            "{:<9} {:>6} {:>7} {:>6} {:>6} {:>6} {:>7} {:>5} {:>5} {:>8} {:>7.2}s {:>7} {:>9}",
            cmd,
            f.tried,
            f.clean2,
            f.exit0,
            f.exit1,
            f.panics,
            f.signals,
            f.hangs,
            f.other,
            f.nonsense,
            f.worst.as_secs_f64(),
            f.queried,
            seconds(f.overshoot)
        );
        all.tried += f.tried;
        all.clean2 += f.clean2;
        all.exit0 += f.exit0;
        all.exit1 += f.exit1;
        all.panics += f.panics;
        all.signals += f.signals;
        all.hangs += f.hangs;
        all.other += f.other;
        all.nonsense += f.nonsense;
        all.worst = all.worst.max(f.worst);
        all.queried += f.queried;
        all.overshoot = match (all.overshoot, f.overshoot) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
    }
    let _ = writeln!(
        s,
        "{:<9} {:>6} {:>7} {:>6} {:>6} {:>6} {:>7} {:>5} {:>5} {:>8} {:>7.2}s {:>7} {:>9}  (total {:.1}s)",
        "all",
        all.tried,
        all.clean2,
        all.exit0,
        all.exit1,
        all.panics,
        all.signals,
        all.hangs,
        all.other,
        all.nonsense,
        all.worst.as_secs_f64(),
        all.queried,
        seconds(all.overshoot),
        rep.total.as_secs_f64()
    );
    for (cmd, f) in &rep.per_cmd {
        let _ = writeln!(
            s,
            "worst {cmd}: {:.2}s {}",
            f.worst.as_secs_f64(),
            f.worst_what
        );
        if f.overshoot.is_some() {
            let _ = writeln!(
                s,
                "worst overshoot {cmd}: {} {}",
                seconds(f.overshoot),
                f.overshoot_what
            );
        }
    }
    for n in &rep.nonsense {
        let _ = writeln!(s, "NONSENSE {n}");
    }
    for b in &rep.bugs {
        let _ = writeln!(s, "BUG {b}");
    }
    s
}

fn seconds(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{x:+.2}s"))
}

fn threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(2)
}

/// Findings already reported (regression tests below, marked `#[ignore]`),
/// so the quick run stays green while they are open: every substring of an
/// entry occurs in the finding's description.
const KNOWN: [&[&str]; 0] = [];

fn unknown_findings(xs: &[String]) -> Vec<&String> {
    xs.iter()
        .filter(|x| !KNOWN.iter().any(|k| k.iter().all(|s| x.contains(s))))
        .collect()
}

/// In `cargo test`: 200 runs from a fixed seed (about 5 s in a debug build
/// on 2 cores). Fails on any bug and on accepted nonsense not yet known.
#[test]
fn quick() {
    let rep = fuzz(12, 200, threads());
    let text = print(&rep);
    eprintln!("{text}");
    assert!(unknown_findings(&rep.bugs).is_empty(), "{text}");
    assert!(unknown_findings(&rep.nonsense).is_empty(), "{text}");
}

#[test]
#[ignore = "long: thousands of runs; CTBT_FUZZ_RUNS, CTBT_FUZZ_SEED"]
fn long() {
    let runs = std::env::var("CTBT_FUZZ_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let seed = std::env::var("CTBT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let rep = fuzz(seed, runs, threads());
    let text = print(&rep);
    eprintln!("{} (seed {seed}, {runs} runs)\n{text}", binary().display());
    assert!(rep.bugs.is_empty(), "{text}");
}

#[test]
fn the_generator_is_deterministic() {
    let c = corpus();
    assert!(c.specs.len() >= 4 && !c.leaves.is_empty() && c.xml.len() >= 10);
    let (mut a, mut b) = (Rng::new(5), Rng::new(5));
    for _ in 0..50 {
        let (x, y) = (gen_case(&mut a, &c), gen_case(&mut b, &c));
        assert_eq!(x.args, y.args);
        assert_eq!(x.files, y.files);
    }
}

// ---------------------------------------------------------------- reproducers

fn fixture(rel: &str) -> PathBuf {
    root().join("tests/fixtures").join(rel)
}

fn ctbt_in(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ctbt"))
        .current_dir(dir)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Found by `quick` (seed 12, case 73): `import bt-cpp` reads its leaves
/// file without the duplicate-key check every other JSON input has, so the
/// second `dynamics` silently wins and the imported spec's field flips sign.
#[test]
fn regression_import_refuses_duplicate_keys_in_the_leaves_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spec.json");
    let (code, err) = ctbt_in(
        dir.path(),
        &[
            "import",
            "bt-cpp",
            fixture("btcpp/v4_compact.xml").to_str().unwrap(),
            "--leaves",
            fixture("fuzz/import-leaves-duplicate-key.json")
                .to_str()
                .unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(2), "stderr: {err}");
    assert!(err.contains("duplicate key \"dynamics\""), "{err}");
    assert!(!out.exists(), "no spec is written on exit 2");
}

/// The same duplicate key in a spec is refused (the behaviour the leaves
/// file should share): guards the reproducer itself.
#[test]
fn a_spec_with_the_reproducers_duplicate_key_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("fuzz/import-leaves-duplicate-key.json")).unwrap();
    let spec = text.replacen("\"leaves\"", "\"tree\": \"heat\", \"leaves\"", 1);
    std::fs::write(dir.path().join("spec.json"), spec).unwrap();
    let (code, err) = ctbt_in(dir.path(), &["check", "spec.json", "--timeout", "0.5"]);
    assert_eq!(code, Some(2), "stderr: {err}");
    assert!(err.contains("duplicate key \"dynamics\""), "{err}");
}

/// docs/verdicts.md: on exit 2, `check --format sarif -o FILE` records the
/// problem in FILE (the one exception the harness allows); any other format
/// leaves a pre-existing FILE untouched.
#[test]
fn exit_2_leaves_output_alone_except_sarif_which_records_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.json"), "{\"ctbt\": 1} x").unwrap();
    for (format, kept) in [("text", true), ("json", true), ("sarif", false)] {
        std::fs::write(dir.path().join("out"), "before").unwrap();
        let (code, err) = ctbt_in(
            dir.path(),
            &["check", "bad.json", "--format", format, "-o", "out"],
        );
        assert_eq!(code, Some(2), "{format}: {err}");
        assert!(err.contains("unexpected content after the end"), "{err}");
        let now = std::fs::read_to_string(dir.path().join("out")).unwrap();
        assert_eq!(now == "before", kept, "{format}: {now}");
        if !kept {
            let log: serde_json::Value = serde_json::from_str(&now).unwrap();
            assert_eq!(
                log["runs"][0]["invocations"][0]["executionSuccessful"],
                false
            );
        }
    }
}
