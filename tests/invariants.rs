//! The architecture's invariants that a scan of the source can check
//! (ARCHITECTURE.md "Invariants"): which modules may name which crates, and
//! that only building the model borrows the design or its pool mutably
//! (with a compile-level check of the same: analysis on a `&Design`).
//! Comment lines are skipped: the invariants are about code, and a comment
//! may well say why a module does *not* use a crate.

mod common;

use common::sources::{rust_files, sources};
use std::path::Path;

/// A crate and the parts of src/ (directories end in `/`) that may use it.
struct Confined {
    name: &'static str,
    allowed: &'static [&'static str],
    why: &'static str,
}

const CONFINED: [Confined; 4] = [
    Confined {
        name: "serde_json",
        allowed: &["spec/", "report/"],
        why: "JSON in and out only in `spec` and `report` (the CLI asks them)",
    },
    Confined {
        name: "z3",
        allowed: &["smt/"],
        why: "`smt` is the only module that knows z3",
    },
    Confined {
        name: "clap",
        allowed: &["cli/", "main.rs"],
        why: "the library never depends on the CLI's flag parser",
    },
    Confined {
        name: "indicatif",
        allowed: &["cli/", "main.rs"],
        why: "the library never draws progress bars",
    },
];

/// Whether `line` names crate `name` as a path (`serde_json::`, `use z3`,
/// `z3::`), not inside a longer identifier (`my_z3`, `z3_solver`).
fn names_crate(line: &str, name: &str) -> bool {
    line.match_indices(name).any(|(at, _)| {
        let before = line[..at].chars().next_back();
        let after = line[at + name.len()..].chars().next();
        let ident = |c: char| c.is_alphanumeric() || c == '_';
        !before.is_some_and(ident) && !after.is_some_and(ident) && {
            let rest = &line[at + name.len()..];
            rest.starts_with("::") || line[..at].trim_end().ends_with("use")
        }
    })
}

/// Every `file:line: text` of src/ where a confined crate appears outside
/// its modules.
fn violations() -> Vec<String> {
    let mut found = Vec::new();
    for (relative, text) in sources() {
        for c in &CONFINED {
            if c.allowed.iter().any(|a| relative.starts_with(a)) {
                continue;
            }
            for (i, line) in text.lines().enumerate() {
                if !line.trim_start().starts_with("//") && names_crate(line, c.name) {
                    found.push(format!(
                        "src/{relative}:{}: `{}` outside {:?} ({}): {}",
                        i + 1,
                        c.name,
                        c.allowed,
                        c.why,
                        line.trim()
                    ));
                }
            }
        }
    }
    found
}

#[test]
fn confined_crates_appear_only_in_their_modules() {
    let found = violations();
    assert!(found.is_empty(), "\n{}", found.join("\n"));
}

#[test]
fn the_scan_sees_uses_and_paths_but_not_longer_names() {
    assert!(names_crate("use serde_json::Value;", "serde_json"));
    assert!(names_crate(
        "    let v = serde_json::from_str(t)?;",
        "serde_json"
    ));
    assert!(names_crate("use z3;", "z3"));
    assert!(names_crate("fn f(c: &z3::Context) {}", "z3"));
    assert!(!names_crate("let my_z3 = 1;", "z3"));
    assert!(!names_crate("let z3_time = 1;", "z3"));
    assert!(!names_crate("engine: \"z3\"", "z3"));
    assert!(!names_crate("let clapped = clap_count;", "clap"));
}

// ---------------------------------------------------------------------------
// No module imports in a circle.
//
// The graph: one node per file of src/; an edge A → B where A names B by a
// path (`use super::b::X`, `crate::spec::states::Y`, `super::b::f(..)` in
// code, grouped `use super::{b, c::Z}`), or names an item its parent
// re-exports from B (`use super::Walked` with `pub use btcpp::Walked` in
// mod.rs). Uses between a file and the modules it is inside are not edges:
// a parent declares and re-exports its children, and children use the
// types their parent defines; that is one unit. Inline modules (`mod tests
// { use super::*; }`) resolve `super` from inside themselves.

/// A file's module path: `import/btcpp.rs` → [import, btcpp],
/// `import/mod.rs` → [import], `lib.rs` and `main.rs` → [].
fn module_path(relative: &str) -> Vec<String> {
    let stem = relative.trim_end_matches(".rs");
    let stem = stem.strip_suffix("/mod").unwrap_or(stem);
    if stem == "lib" || stem == "main" {
        return Vec::new();
    }
    stem.split('/').map(str::to_string).collect()
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The code of a line: without its `//` comment.
fn code_of(line: &str) -> &str {
    match line.find("//") {
        Some(at) => &line[..at],
        None => line,
    }
}

/// The paths a `use` tree names, each as its segments:
/// `super::{a, b::{C, D}}` → [super, a], [super, b, C], [super, b, D].
fn use_tree_paths(text: &str) -> Vec<Vec<String>> {
    fn parse(chars: &[char], at: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
        let mut path = prefix.to_vec();
        loop {
            while *at < chars.len() && chars[*at].is_whitespace() {
                *at += 1;
            }
            if *at < chars.len() && chars[*at] == '{' {
                *at += 1;
                loop {
                    parse(chars, at, &path, out);
                    while *at < chars.len() && chars[*at].is_whitespace() {
                        *at += 1;
                    }
                    match chars.get(*at) {
                        Some(',') => *at += 1,
                        Some('}') => {
                            *at += 1;
                            return;
                        }
                        _ => return,
                    }
                    while *at < chars.len() && chars[*at].is_whitespace() {
                        *at += 1;
                    }
                    if chars.get(*at) == Some(&'}') {
                        *at += 1;
                        return;
                    }
                }
            }
            let start = *at;
            while *at < chars.len() && (is_ident(chars[*at]) || chars[*at] == '*') {
                *at += 1;
            }
            if *at == start {
                break;
            }
            path.push(chars[start..*at].iter().collect());
            if chars[*at..].starts_with(&[':', ':']) {
                *at += 2;
            } else {
                break;
            }
        }
        // `X as Y`: the alias is not part of the path.
        while *at < chars.len() && !matches!(chars[*at], ',' | '}' | ';') {
            *at += 1;
        }
        if !path.is_empty() {
            out.push(path);
        }
    }
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    parse(&chars, &mut 0, &[], &mut out);
    out
}

/// The `super::…`/`crate::…`/`self::…` paths named outside `use` lines:
/// `super::plot::write(x)` → [super, plot, write].
fn inline_paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for root in ["super::", "crate::", "self::"] {
        for (at, _) in code.match_indices(root) {
            let before = code[..at].chars().next_back();
            if before.is_some_and(|c| is_ident(c) || c == ':') {
                continue; // `super::super::x` is read from its first `super`
            }
            let rest = &code[at..];
            let end = rest
                .find(|c: char| !(is_ident(c) || c == ':'))
                .unwrap_or(rest.len());
            let path: Vec<String> = rest[..end]
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            out.push(path);
        }
    }
    out
}

/// One file's named paths with their line numbers, and the module each is
/// named from (the file's, or an inline module's inside it).
fn named_paths(relative: &str, text: &str) -> Vec<(usize, Vec<String>, Vec<String>)> {
    let file_module = module_path(relative);
    let mut scope = file_module.clone();
    let mut out = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        // rustfmt puts an inline module's `mod x {` and `}` at column 0
        // when it is at the top of the file.
        let head = line.trim_end();
        if let Some(name) = head
            .strip_prefix("mod ")
            .or_else(|| head.strip_prefix("pub mod "))
            .or_else(|| head.strip_prefix("pub(crate) mod "))
            .and_then(|r| r.strip_suffix(" {"))
        {
            scope = file_module.clone();
            scope.push(name.to_string());
        } else if head == "}" {
            scope = file_module.clone();
        }
        let code = code_of(line).trim_start();
        let code = ["pub(crate) ", "pub(super) ", "pub "]
            .iter()
            .find_map(|p| code.strip_prefix(p))
            .unwrap_or(code);
        if let Some(tree) = code.strip_prefix("use ") {
            // A `use` may span lines (rustfmt breaks long groups).
            let mut statement = tree.to_string();
            let first = i;
            while !statement.contains(';') && i + 1 < lines.len() {
                i += 1;
                statement += " ";
                statement += code_of(lines[i]);
            }
            for path in use_tree_paths(&statement) {
                out.push((first + 1, scope.clone(), path));
            }
        } else {
            for path in inline_paths(code) {
                out.push((i + 1, scope.clone(), path));
            }
        }
        i += 1;
    }
    out
}

/// `path` named from module `scope`, as an absolute module path; None for
/// paths into other crates (`ctbt::`, `std::`) or into child modules.
fn absolute(scope: &[String], path: &[String]) -> Option<Vec<String>> {
    let mut base: Vec<String> = match path.first().map(String::as_str) {
        Some("crate") => Vec::new(),
        Some("self") => scope.to_vec(),
        Some("super") => scope.to_vec(),
        _ => return None,
    };
    let mut rest = &path[1..];
    if path[0] == "super" {
        base.pop()?;
        while rest.first().is_some_and(|s| s == "super") {
            base.pop()?;
            rest = &rest[1..];
        }
    }
    base.extend(rest.iter().filter(|s| *s != "*").cloned());
    Some(base)
}

struct ImportGraph {
    files: Vec<String>,
    /// (from, to) file indices with the line of `from` that names `to`.
    edges: Vec<(usize, usize, usize)>,
}

fn import_graph() -> ImportGraph {
    let files = sources();
    // The binary (main.rs, cli/) and the library are two crates.
    let binary = |r: &str| r == "main.rs" || r.starts_with("cli/");
    let modules: Vec<Vec<String>> = files.iter().map(|(r, _)| module_path(r)).collect();
    let file_of = |in_binary: bool, module: &[String]| {
        (0..files.len()).find(|&k| binary(&files[k].0) == in_binary && modules[k] == module)
    };
    // `pub use child::{A, B}` in a parent: A and B lead to the child's file.
    let mut reexports: Vec<(bool, Vec<String>, usize)> = Vec::new();
    for (k, (relative, text)) in files.iter().enumerate() {
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let Some(tree) = ["pub use ", "pub(crate) use "]
                .iter()
                .find_map(|p| line.strip_prefix(p))
            else {
                continue;
            };
            let mut statement = tree.to_string();
            for more in &lines[i + 1..] {
                if statement.contains(';') {
                    break;
                }
                statement += " ";
                statement += code_of(more);
            }
            for path in use_tree_paths(&statement) {
                let mut child = modules[k].clone();
                child.push(path[0].clone());
                if let Some(c) = file_of(binary(relative), &child) {
                    let mut name = modules[k].clone();
                    name.push(path.last().unwrap().clone());
                    reexports.push((binary(relative), name, c));
                }
            }
        }
    }
    let mut edges = Vec::new();
    for (k, (relative, text)) in files.iter().enumerate() {
        let in_binary = binary(relative);
        for (line, scope, path) in named_paths(relative, text) {
            let Some(target) = absolute(&scope, &path) else {
                continue;
            };
            // The longest prefix that is a file, or an item re-exported
            // from one.
            let to = (1..=target.len()).rev().find_map(|n| {
                file_of(in_binary, &target[..n]).or_else(|| {
                    reexports
                        .iter()
                        .find(|(b, name, _)| *b == in_binary && name[..] == target[..n])
                        .map(|&(_, _, c)| c)
                })
            });
            let Some(to) = to else { continue };
            let nested = |a: &[String], b: &[String]| a.len() <= b.len() && b[..a.len()] == *a;
            if to != k && !nested(&modules[to], &modules[k]) && !nested(&modules[k], &modules[to]) {
                edges.push((k, to, line));
            }
        }
    }
    ImportGraph {
        files: files.into_iter().map(|(r, _)| r).collect(),
        edges,
    }
}

/// Every circle of imports, each as `a.rs:LINE → b.rs:LINE → a.rs`: the
/// shortest circle through each file on one.
fn import_cycles(graph: &ImportGraph) -> Vec<String> {
    let n = graph.files.len();
    let mut seen_cycles: Vec<Vec<usize>> = Vec::new();
    let mut found = Vec::new();
    for start in 0..n {
        // Breadth-first from `start` back to `start`.
        let mut previous: Vec<Option<(usize, usize)>> = vec![None; n];
        let mut queue = std::collections::VecDeque::from([start]);
        let mut reached = false;
        'search: while let Some(a) = queue.pop_front() {
            for &(from, to, line) in &graph.edges {
                if from != a {
                    continue;
                }
                if to == start {
                    previous[start] = Some((a, line));
                    reached = true;
                    break 'search;
                }
                if previous[to].is_none() {
                    previous[to] = Some((a, line));
                    queue.push_back(to);
                }
            }
        }
        if !reached {
            continue;
        }
        let mut circle = Vec::new();
        let mut at = start;
        loop {
            let (from, line) = previous[at].unwrap();
            circle.push((from, line));
            at = from;
            if at == start {
                break;
            }
        }
        circle.reverse();
        let mut members: Vec<usize> = circle.iter().map(|&(f, _)| f).collect();
        members.sort();
        if seen_cycles.contains(&members) {
            continue;
        }
        seen_cycles.push(members);
        let steps: Vec<String> = circle
            .iter()
            .map(|&(f, line)| format!("src/{}:{line}", graph.files[f]))
            .collect();
        found.push(format!(
            "{} → src/{}",
            steps.join(" → "),
            graph.files[start]
        ));
    }
    found
}

#[test]
fn no_module_imports_in_a_circle() {
    let graph = import_graph();
    // The scan sees the graph: the CLI's commands call the eval command.
    let named = |a: &str, b: &str| {
        graph
            .edges
            .iter()
            .any(|&(f, t, _)| graph.files[f] == a && graph.files[t] == b)
    };
    assert!(
        named("cli/commands.rs", "cli/eval.rs"),
        "the scan missed `super::eval::run`"
    );
    assert!(
        named("import/assemble.rs", "import/btcpp.rs"),
        "the scan missed a re-export"
    );
    let cycles = import_cycles(&graph);
    assert!(
        cycles.is_empty(),
        "modules import each other in a circle (each step `file:line` names the next file); \
         move what both need into a module below them:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn use_trees_are_read_whole() {
    assert_eq!(
        use_tree_paths("super::{a, b::{C, D as E}, f::*};"),
        vec![
            vec!["super", "a"],
            vec!["super", "b", "C"],
            vec!["super", "b", "D"],
            vec!["super", "f", "*"],
        ]
    );
    assert_eq!(
        inline_paths("let x = super::plot::write(p, crate::spec::X);"),
        vec![vec!["super", "plot", "write"], vec!["crate", "spec", "X"]]
    );
    let base = vec!["import".to_string(), "scaffold".to_string()];
    let path: Vec<String> = ["super", "assemble", "check"].map(String::from).to_vec();
    assert_eq!(
        absolute(&base, &path),
        Some(vec!["import".into(), "assemble".into(), "check".into()])
    );
}

// ---------------------------------------------------------------------------
// Short functions: none over MAX_FUNCTION_LINES lines (its first line to its
// closing brace) unless a `// Long (…): why` comment right above it (above
// its doc comment and attributes too) says why.

const MAX_FUNCTION_LINES: usize = 80;

/// Parts of src/ still being split (the issue of long functions is open
/// for them), each with why; drop an entry once its functions are short.
const NOT_YET_SHORT: [(&str, &str); 0] = [];

/// `text` with every comment, string and character literal blanked out
/// (line breaks kept), so braces and `fn` are only the code's.
fn code_only(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, c: char| out.push(if c == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        let ident_before = i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_');
        // The end of the literal or comment starting at i, if one does.
        let end = if c == '/' && next == Some('/') {
            Some(
                (i..chars.len())
                    .find(|&k| chars[k] == '\n')
                    .unwrap_or(chars.len()),
            )
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            let mut k = i;
            loop {
                if k + 1 >= chars.len() {
                    break Some(chars.len());
                }
                if chars[k] == '/' && chars[k + 1] == '*' {
                    depth += 1;
                    k += 2;
                } else if chars[k] == '*' && chars[k + 1] == '/' {
                    depth -= 1;
                    k += 2;
                    if depth == 0 {
                        break Some(k);
                    }
                } else {
                    k += 1;
                }
            }
        } else if c == 'r' && !ident_before && matches!(next, Some('"' | '#')) {
            let hashes = chars[i + 1..].iter().take_while(|&&h| h == '#').count();
            if chars.get(i + 1 + hashes) == Some(&'"') {
                let close: String = std::iter::once('"')
                    .chain("#".repeat(hashes).chars())
                    .collect();
                let from = i + 2 + hashes;
                let rest: String = chars[from..].iter().collect();
                Some(rest.find(&close).map_or(chars.len(), |at| {
                    from + rest[..at].chars().count() + close.chars().count()
                }))
            } else {
                None
            }
        } else if c == '"' {
            let mut k = i + 1;
            while k < chars.len() && chars[k] != '"' {
                k += if chars[k] == '\\' { 2 } else { 1 };
            }
            Some((k + 1).min(chars.len()))
        } else if c == '\'' && next == Some('\\') {
            (i + 2..chars.len())
                .find(|&k| chars[k] == '\'')
                .map(|k| k + 1)
        } else if c == '\'' && chars.get(i + 2) == Some(&'\'') {
            Some(i + 3)
        } else {
            None
        };
        match end {
            Some(end) => {
                for &c in &chars[i..end] {
                    blank(&mut out, c);
                }
                i = end;
            }
            None => {
                out.push(c);
                i += 1;
            }
        }
    }
    out
}

/// Whether a code line starts a function (`pub(crate) const fn x`).
fn starts_fn(line: &str) -> Option<String> {
    let mut rest = line.trim_start();
    for prefix in [
        "pub(crate) ",
        "pub(super) ",
        "pub ",
        "const ",
        "async ",
        "unsafe ",
    ] {
        rest = rest.strip_prefix(prefix).unwrap_or(rest);
    }
    let name: String = rest
        .strip_prefix("fn ")?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// `(name, first line, lines)` of every function with a body in `text`.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code = code_only(text);
    let mut starts = Vec::new(); // byte offset of each line
    let mut offset = 0;
    for line in code.split('\n') {
        starts.push(offset);
        offset += line.len() + 1;
    }
    let line_at = |byte: usize| starts.partition_point(|&s| s <= byte);
    let bytes = code.as_bytes();
    let mut found = Vec::new();
    for (number, line) in code.split('\n').enumerate() {
        let Some(name) = starts_fn(line) else {
            continue;
        };
        // The body's `{`: the first outside the signature's brackets (a `;`
        // first is a declaration without a body).
        let mut k = starts[number];
        let mut nesting = 0i32;
        let body = loop {
            match bytes.get(k) {
                None | Some(b';') if nesting == 0 => break None,
                None => break None,
                Some(b'(' | b'[') => nesting += 1,
                Some(b')' | b']') => nesting -= 1,
                Some(b'{') if nesting == 0 => break Some(k),
                _ => {}
            }
            k += 1;
        };
        let Some(body) = body else { continue };
        let mut depth = 0;
        let end = (body..bytes.len()).find(|&k| {
            match bytes[k] {
                b'{' => depth += 1,
                b'}' => depth -= 1,
                _ => {}
            }
            depth == 0
        });
        let end_line = end.map_or(starts.len(), line_at);
        found.push((name, number + 1, end_line - number));
    }
    found
}

/// Whether the lines above line `number` (1-based), past its doc comment
/// and attributes, hold a `// Long (…)` comment.
fn says_why_long(lines: &[&str], number: usize) -> bool {
    lines[..number - 1]
        .iter()
        .rev()
        .map(|l| l.trim_start())
        .take_while(|l| l.starts_with("//") || l.starts_with("#["))
        .any(|l| l.starts_with("// Long ("))
}

#[test]
fn functions_are_short_or_say_why() {
    let mut long = Vec::new();
    let mut seen = 0;
    for (relative, text) in sources() {
        if NOT_YET_SHORT
            .iter()
            .any(|(part, _)| relative.starts_with(part))
        {
            continue;
        }
        let lines: Vec<&str> = text.lines().collect();
        for (name, number, length) in functions(&text) {
            seen += 1;
            if length > MAX_FUNCTION_LINES && !says_why_long(&lines, number) {
                long.push(format!(
                    "src/{relative}:{number}: `{name}` has {length} lines"
                ));
            }
        }
    }
    assert!(seen > 500, "the scan found only {seen} functions");
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines: split them into named pieces, or say why \
         in a `// Long (N lines): …` comment above the function:\n{}",
        long.join("\n")
    );
}

// ---------------------------------------------------------------------------
// Named types: no function returns an anonymous tuple of more than
// MAX_TUPLE_FIELDS fields (also inside `Option`, `Result`, `Vec`, …): a
// struct names what each field is.

const MAX_TUPLE_FIELDS: usize = 2;

/// Parts of src/ whose tuple returns are still to be named, each with why;
/// drop an entry once they are.
const NOT_YET_NAMED: [(&str, &str); 0] = [];

/// The return types in `code` (comments and literals blanked): each type
/// after a `) ->` (a function's, or a `fn(…)`/`Fn(…)` type's; a closure's
/// `| ->` is not a signature), up to the body, `;`, `where` or the end of
/// the enclosing bracket, with its 1-based line.
fn return_types(code: &str) -> Vec<(usize, String)> {
    let bytes = code.as_bytes();
    let mut found = Vec::new();
    for (at, _) in code.match_indices("->") {
        if !code[..at].trim_end().ends_with(')') {
            continue;
        }
        let start = at + 2;
        let mut depth = 0i32;
        let mut k = start;
        while k < bytes.len() {
            match bytes[k] {
                b'-' if bytes.get(k + 1) == Some(&b'>') => k += 1,
                b'(' | b'[' | b'<' => depth += 1,
                b')' | b']' | b'>' => {
                    depth -= 1;
                    if depth < 0 {
                        break;
                    }
                }
                b'{' | b';' | b',' | b'=' if depth == 0 => break,
                b'w' if depth == 0 && code[k..].starts_with("where") => break,
                _ => {}
            }
            k += 1;
        }
        let line = code[..at].matches('\n').count() + 1;
        found.push((
            line,
            code[start..k]
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" "),
        ));
    }
    found
}

/// The number of fields of every tuple type in `ty`; the argument lists of
/// `fn(…)` and `Fn(…)` types are not tuples.
fn tuple_widths(ty: &str) -> Vec<usize> {
    let bytes = ty.as_bytes();
    let mut widths = Vec::new();
    for (open, _) in ty.match_indices('(') {
        let before = ty[..open].trim_end();
        if ["fn", "Fn", "FnMut", "FnOnce"]
            .iter()
            .any(|f| before.ends_with(f))
        {
            continue;
        }
        let (mut depth, mut commas, mut last) = (0, 0, open);
        for (k, &b) in bytes.iter().enumerate().skip(open) {
            match b {
                b'(' | b'[' | b'<' => depth += 1,
                b')' | b']' | b'>' if k > 0 && bytes[k - 1] == b'-' => {}
                b')' | b']' | b'>' => {
                    depth -= 1;
                    if depth == 0 {
                        last = k;
                        break;
                    }
                }
                b',' if depth == 1 => commas += 1,
                _ => {}
            }
        }
        let inner = ty[open + 1..last].trim();
        let fields = if inner.is_empty() {
            0
        } else {
            commas + 1 - usize::from(inner.ends_with(','))
        };
        widths.push(fields);
    }
    widths
}

#[test]
fn functions_return_named_types_not_wide_tuples() {
    let mut wide = Vec::new();
    let mut seen = 0;
    for (relative, text) in sources() {
        if NOT_YET_NAMED
            .iter()
            .any(|(part, _)| relative.starts_with(part))
        {
            continue;
        }
        for (line, ty) in return_types(&code_only(&text)) {
            seen += 1;
            if tuple_widths(&ty).into_iter().any(|w| w > MAX_TUPLE_FIELDS) {
                wide.push(format!("src/{relative}:{line}: -> {ty}"));
            }
        }
    }
    assert!(seen > 500, "the scan found only {seen} return types");
    assert!(
        wide.is_empty(),
        "return types with a tuple of more than {MAX_TUPLE_FIELDS} fields: return a struct \
         whose fields say what each is:\n{}",
        wide.join("\n")
    );
}

#[test]
fn the_tuple_scan_sees_nested_tuples_but_not_argument_lists_or_closures() {
    let widths = |code: &str| -> Vec<Vec<usize>> {
        return_types(code)
            .into_iter()
            .map(|(_, ty)| tuple_widths(&ty))
            .collect()
    };
    assert_eq!(widths("fn a() -> (u8, u8, u8) {}"), vec![vec![3]]);
    assert_eq!(
        widths("pub(crate) fn b(\n    x: u8,\n) -> Option<Vec<(usize, f64, Option<usize>)>> {"),
        vec![vec![3]]
    );
    assert_eq!(
        widths("fn c(f: &dyn Fn(u8, u8, u8) -> u8) -> (u8, u8) {}"),
        vec![vec![], vec![2]]
    );
    assert_eq!(
        widths("fn d() -> Result<(u8, Vec<(u8, u8)>), E>;"),
        vec![vec![2, 2]]
    );
    assert_eq!(
        widths("fn e() -> Box<dyn Fn(u8) -> (u8, u8, u8,)> where T: X {}"),
        vec![vec![3], vec![3]]
    );
    assert_eq!(
        widths("let f = |x: u8| -> (u8, u8, u8) { (x, x, x) };"),
        Vec::<Vec<usize>>::new()
    );
    assert_eq!(widths("fn g() -> () {}"), vec![vec![0]]);
}

/// The files of src/ that may borrow a pool (or a design) mutably, each
/// with why: building the model, before any analysis runs. Everything else
/// reads the design through `&Design` and interns through `&ExprPool`.
const BUILDING: [(&str, &str); 2] = [
    (
        "regions/mod.rs",
        "Regions::compute adds one flag variable per leaf status (add_var), inside Design::new",
    ),
    (
        "expr/compile.rs",
        "its unit tests build pools of their own variables",
    ),
];

/// Whether `line` names `mut` before the type `name` (`&mut Design`,
/// `&'a mut crate::expr::ExprPool`), not a longer identifier (`DesignError`).
fn borrows_mutably(line: &str, name: &str) -> bool {
    line.match_indices("mut ").any(|(at, _)| {
        let mut rest = &line[at + 4..];
        while let Some(path) = ["crate::", "ctbt::", "expr::", "design::"]
            .iter()
            .find(|p| rest.starts_with(**p))
        {
            rest = &rest[path.len()..];
        }
        rest.strip_prefix(name)
            .is_some_and(|after| !after.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
    })
}

#[test]
fn only_building_borrows_the_design_or_its_pool_mutably() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "src/ was not found: {}", src.display());
    let mut found = Vec::new();
    for file in files {
        let relative = file
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if BUILDING.iter().any(|(f, _)| *f == relative) {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = !line.trim_start().starts_with("//");
            let mutable = ["Design", "ExprPool"]
                .iter()
                .any(|t| borrows_mutably(line, t));
            let copies = ["pool.clone()", "design.clone()"]
                .iter()
                .any(|c| line.contains(c));
            if code && (mutable || copies) {
                found.push(format!("src/{relative}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "analysis reads `&Design` and interns through `&ExprPool`, and nothing copies \
         the pool or the design (only {BUILDING:?} build):\n{}",
        found.join("\n")
    );
}

#[test]
fn function_lengths_are_counted_in_code_only() {
    let text = "/// Doc.\npub(crate) fn a(x: [u8; 2]) -> u8 {\n    let s = \"}}{\";\n    let c = '}';\n    // }\n    x[0]\n}\nfn b();\nfn c<'a>(s: &'a str) {\n}\n";
    let found = functions(text);
    assert_eq!(
        found,
        vec![("a".to_string(), 2, 6), ("c".to_string(), 9, 2)],
        "{}",
        code_only(text)
    );
    let lines: Vec<&str> = "// Long (90 lines): one table.\n/// Doc.\n#[inline]\nfn x() {}"
        .lines()
        .collect();
    assert!(says_why_long(&lines, 4));
    assert!(!says_why_long(&lines[1..], 3));
}

#[test]
fn the_mutable_borrow_scan_sees_paths_and_lifetimes_but_not_longer_names() {
    assert!(borrows_mutably("fn f(d: &mut Design) {}", "Design"));
    assert!(borrows_mutably("    design: &'a mut Design,", "Design"));
    assert!(borrows_mutably(
        "fn f(p: &mut crate::expr::ExprPool)",
        "ExprPool"
    ));
    assert!(borrows_mutably("let f = |p: &mut ExprPool| 1;", "ExprPool"));
    assert!(!borrows_mutably(
        "fn f(d: &Design, e: &mut DesignError)",
        "Design"
    ));
    assert!(!borrows_mutably("fn f(d: &Design) {}", "Design"));
}

/// The compile-level half: every analysis takes a shared design (the
/// binding below is not `mut`), and a design can be analysed from two
/// threads at once, with the same verdicts as alone.
#[test]
fn analysis_runs_on_a_shared_design() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/thermostat.json"),
    )
    .unwrap();
    let design = ctbt::Design::new(ctbt::spec::parse_str(&text, "thermostat.json").unwrap());
    let settings = ctbt::Settings {
        timeout: std::time::Duration::from_secs(10),
        jobs: 1,
    };
    let terms_before = design.model.pool.len();
    let verdicts =
        |d: &ctbt::Design| -> Vec<(ctbt::checks::CheckKind, Vec<String>, ctbt::Verdict)> {
            let analysis = ctbt::checks::analyse(d, &settings);
            analysis
                .checks
                .into_iter()
                .map(|c| (c.name, c.subject, c.verdict))
                .collect()
        };
    let alone = verdicts(&design);
    assert!(
        design.model.pool.len() > terms_before,
        "the analysis interned its queries in the shared pool"
    );
    assert!(alone.iter().any(|(_, _, v)| *v == ctbt::Verdict::Proved));
    let shared = &design;
    let together: Vec<_> = std::thread::scope(|s| {
        let a = s.spawn(|| verdicts(shared));
        let b = s.spawn(|| verdicts(shared));
        vec![a.join().unwrap(), b.join().unwrap()]
    });
    assert_eq!(together[0], alone);
    assert_eq!(together[1], alone);
}

/// Where the library may spell a command-line flag: the CLI itself, and
/// `knob.rs`, the one table of flags that messages name.
const FLAGS_ALLOWED: [&str; 3] = ["cli/", "main.rs", "knob.rs"];

/// The text of `text`'s string literals only (code and comments blanked,
/// line breaks kept).
fn literals_only(text: &str) -> String {
    // Comment lines first, so that what code_only blanks beyond them is
    // literals (and trailing comments, which the scan then also reads).
    let uncommented: String = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("//") {
                ""
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let code = code_only(&uncommented);
    uncommented
        .chars()
        .zip(code.chars())
        .map(|(t, c)| if t == c && t != '\n' { ' ' } else { t })
        .collect()
}

/// `--word` flags in `literal` (a long flag: two dashes and a letter, not
/// inside a longer run of dashes).
fn flags_in(literal: &str) -> Vec<String> {
    let chars: Vec<char> = literal.chars().collect();
    let mut found = Vec::new();
    for i in 0..chars.len().saturating_sub(2) {
        let starts = chars[i] == '-' && chars[i + 1] == '-' && chars[i + 2].is_ascii_lowercase();
        if starts && (i == 0 || chars[i - 1] != '-') {
            let word: String = chars[i..]
                .iter()
                .take_while(|c| c.is_ascii_lowercase() || **c == '-')
                .collect();
            found.push(word);
        }
    }
    found
}

#[test]
fn the_library_names_flags_only_through_its_knobs() {
    let mut found = Vec::new();
    for (relative, text) in sources() {
        if FLAGS_ALLOWED.iter().any(|a| relative.starts_with(a)) {
            continue;
        }
        for (i, line) in literals_only(&text).lines().enumerate() {
            for flag in flags_in(line) {
                found.push(format!("src/{relative}:{}: {flag}", i + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "flags spelled in library strings (name a `knob::Knob` instead):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_flag_scan_reads_literals_not_code_or_comments() {
    let text =
        "/// see --doc\nlet a = b--c; // --trailing\nlet m = \"raise --time-limit or ---x\";\n";
    let lits = literals_only(text);
    let flags: Vec<String> = lits.lines().flat_map(flags_in).collect();
    assert_eq!(flags, ["--trailing", "--time-limit"]);
}

/// ARCHITECTURE.md's codemap bullets: the text of each `- `dir/` …` item.
fn codemap_bullets(text: &str) -> Vec<String> {
    let map = text
        .split("## Codemap")
        .nth(1)
        .and_then(|rest| rest.split("\n## ").next())
        .expect("ARCHITECTURE.md has a Codemap section");
    let mut bullets: Vec<String> = Vec::new();
    for line in map.lines() {
        if line.starts_with("- ") {
            bullets.push(line.to_string());
        } else if let Some(last) = bullets.last_mut() {
            last.push(' ');
            last.push_str(line.trim());
        }
    }
    bullets
}

#[test]
fn the_codemap_names_every_file() {
    let arch =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .expect("ARCHITECTURE.md");
    let bullets = codemap_bullets(&arch);
    let mut missing = Vec::new();
    for (relative, _) in sources() {
        let Some((dir, rest)) = relative.split_once('/') else {
            if !arch.contains(&format!("`{relative}`"))
                && !arch.contains(&format!("src/{relative}"))
            {
                missing.push(relative.clone());
            }
            continue;
        };
        let bullet = bullets
            .iter()
            .find(|b| b.starts_with(&format!("- `{dir}/`")));
        let named = bullet.is_some_and(|b| rest == "mod.rs" || b.contains(&format!("`{rest}`")));
        if !named {
            missing.push(relative.clone());
        }
    }
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md's codemap does not name (in its directory's bullet): {missing:?}"
    );
}
