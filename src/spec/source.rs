//! Where each JSON value sits in the spec text, so diagnostics (and SARIF
//! results) can point at a line and column.
//!
//! An iterative scanner, not a parser: serde does the parsing. The scanner
//! runs first and refuses nesting deeper than [`MAX_JSON_DEPTH`], which is
//! what makes it safe to give serde_json an unbounded recursion limit.

use std::collections::HashMap;

/// Deepest JSON nesting accepted (a composite tree level costs two: the
/// object and its child array).
pub const MAX_JSON_DEPTH: usize = 512;

/// A position in the text: 1-based line and column (in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Pos {
    pub line: usize,
    pub column: usize,
}

/// JSON path (`leaves.heat.success`, `tree.sequence[1]`) → start of its value.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    positions: HashMap<String, Pos>,
}

impl SourceMap {
    pub fn get(&self, path: &str) -> Option<Pos> {
        self.positions.get(path).copied()
    }

    /// The position of `path`, or of its nearest ancestor that has one.
    pub fn nearest(&self, path: &str) -> Pos {
        let mut p = path;
        loop {
            if let Some(pos) = self.get(p) {
                return pos;
            }
            match p.rfind(['.', '[']) {
                Some(cut) => p = &p[..cut],
                None => return self.get("").unwrap_or(Pos { line: 1, column: 1 }),
            }
        }
    }
}

/// Joins a path and an object key.
pub fn key_path(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key.to_string()
    } else {
        format!("{parent}.{key}")
    }
}

/// Joins a path and an array index.
pub fn index_path(parent: &str, index: usize) -> String {
    format!("{parent}[{index}]")
}

enum Frame {
    Object { path: String, key: Option<String> },
    Array { path: String, next: usize },
}

/// Indexes `text`. Malformed JSON is left for serde to report (it has
/// better messages); only excessive depth is an error here.
pub fn index(text: &str) -> Result<SourceMap, (Pos, String)> {
    let mut map = SourceMap::default();
    let mut stack: Vec<Frame> = Vec::new();
    let (mut line, mut column) = (1usize, 1usize);
    let mut chars = text.chars().peekable();
    let mut pending_key: Option<String> = None;
    while let Some(c) = chars.next() {
        let here = Pos { line, column };
        if c == '\n' {
            line += 1;
            column = 1;
            continue;
        }
        column += 1;
        match c {
            '"' => {
                let s = scan_string(&mut chars, &mut column);
                match stack.last_mut() {
                    Some(Frame::Object { key, .. }) if key.is_none() && pending_key.is_none() => {
                        pending_key = Some(s);
                    }
                    _ => record(&mut map, &mut stack, &mut pending_key, here),
                }
            }
            ':' => {
                if let Some(Frame::Object { key, .. }) = stack.last_mut() {
                    *key = pending_key.take();
                }
            }
            ',' => {
                if let Some(Frame::Object { key, .. }) = stack.last_mut() {
                    *key = None;
                }
            }
            '{' | '[' => {
                let path = value_path(&mut stack, &mut pending_key);
                map.positions.entry(path.clone()).or_insert(here);
                if stack.len() >= MAX_JSON_DEPTH {
                    return Err((
                        here,
                        format!("the JSON nests deeper than {MAX_JSON_DEPTH} levels"),
                    ));
                }
                stack.push(if c == '{' {
                    Frame::Object { path, key: None }
                } else {
                    Frame::Array { path, next: 0 }
                });
            }
            '}' | ']' => {
                stack.pop();
            }
            c if c.is_whitespace() => {}
            _ => {
                // A number, true, false or null: record it, skip the rest.
                record(&mut map, &mut stack, &mut pending_key, here);
                while let Some(&n) = chars.peek() {
                    if n.is_alphanumeric() || matches!(n, '.' | '-' | '+') {
                        chars.next();
                        column += 1;
                    } else {
                        break;
                    }
                }
            }
        }
    }
    Ok(map)
}

fn scan_string(chars: &mut std::iter::Peekable<std::str::Chars>, column: &mut usize) -> String {
    let mut s = String::new();
    while let Some(c) = chars.next() {
        *column += 1;
        match c {
            '"' => break,
            '\\' => {
                if let Some(e) = chars.next() {
                    *column += 1;
                    s.push(e);
                }
            }
            c => s.push(c),
        }
    }
    s
}

/// The path of the value about to start, advancing array indices.
fn value_path(stack: &mut [Frame], pending_key: &mut Option<String>) -> String {
    match stack.last_mut() {
        None => String::new(),
        Some(Frame::Object { path, key }) => key_path(
            path,
            key.as_deref().or(pending_key.as_deref()).unwrap_or(""),
        ),
        Some(Frame::Array { path, next }) => {
            *next += 1;
            index_path(path, *next - 1)
        }
    }
}

fn record(map: &mut SourceMap, stack: &mut [Frame], pending_key: &mut Option<String>, at: Pos) {
    let path = value_path(stack, pending_key);
    map.positions.entry(path).or_insert(at);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_of_nested_values() {
        let text = "{\n  \"a\": 1,\n  \"tree\": {\"sequence\": [\"x\", {\"not\": \"y\"}]},\n  \"s\": \"q\"\n}";
        let m = index(text).unwrap();
        assert_eq!(m.get("a"), Some(Pos { line: 2, column: 8 }));
        assert_eq!(
            m.get("tree.sequence[0]"),
            Some(Pos {
                line: 3,
                column: 25
            })
        );
        assert_eq!(
            m.get("tree.sequence[1].not"),
            Some(Pos {
                line: 3,
                column: 38
            })
        );
        assert_eq!(m.get("s"), Some(Pos { line: 4, column: 8 }));
        assert_eq!(
            m.nearest("tree.sequence[1].not.zzz"),
            Pos {
                line: 3,
                column: 38
            }
        );
    }

    #[test]
    fn refuses_deep_nesting_without_recursion() {
        let text = "[".repeat(100_000);
        let (pos, msg) = index(&text).unwrap_err();
        assert_eq!(pos.line, 1);
        assert!(msg.contains("deeper than"));
    }
}
