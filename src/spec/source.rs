//! Where each JSON value sits in the spec text, so diagnostics (and SARIF
//! results) can point at a line and column.
//!
//! An iterative scanner, not a parser: serde does the parsing. The scanner
//! runs first and refuses nesting deeper than [`MAX_JSON_DEPTH`], which is
//! what makes it safe to give serde_json an unbounded recursion limit. It
//! also refuses what serde would accept silently: a key given twice in one
//! object (serde keeps the last) and content after the top-level value.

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
    Object {
        path: String,
        key: Option<String>,
        /// Keys seen so far in this object, with their positions.
        seen: HashMap<String, Pos>,
    },
    Array {
        path: String,
        next: usize,
    },
}

/// Something the scanner refuses: where, the JSON path, what and the fix.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceError {
    pub pos: Pos,
    /// JSON path of the offending value (empty for the document).
    pub path: String,
    pub message: String,
    pub help: Option<String>,
}

/// Most duplicate-key errors reported for one document.
const MAX_REPORTED: usize = 20;

/// Indexes `text`. Malformed JSON is left for serde to report (it has
/// better messages); only excessive depth is an error here. See [`scan`]
/// for the strict variant that also refuses duplicate keys and trailing
/// content. (Only the tests index leniently; the reader uses [`scan`].)
#[cfg(test)]
pub fn index(text: &str) -> Result<SourceMap, (Pos, String)> {
    scan_with(text, false).map_err(|mut e| {
        let e = e.remove(0);
        (e.pos, e.message)
    })
}

/// Indexes `text` and refuses, besides excessive depth, a key that occurs
/// twice in one object (naming both places) and any content after the
/// top-level value. Returns every such problem (the first
/// `MAX_REPORTED`); a depth error comes alone.
pub fn scan(text: &str) -> Result<SourceMap, Vec<SourceError>> {
    scan_with(text, true)
}

/// `in params`, `in leaves.heat`, `at the top level`.
fn describe_object(path: &str) -> String {
    if path.is_empty() {
        "at the top level".into()
    } else {
        format!("in {path}")
    }
}

fn scan_with(text: &str, strict: bool) -> Result<SourceMap, Vec<SourceError>> {
    let mut scanner = Scanner {
        strict,
        map: SourceMap::default(),
        errors: Vec::new(),
        stack: Vec::new(),
        pending_key: None,
        done: false,
    };
    let (mut line, mut column) = (1usize, 1usize);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        let here = Pos { line, column };
        if c == '\n' {
            line += 1;
            column = 1;
            continue;
        }
        column += 1;
        if scanner.done && strict && !c.is_whitespace() {
            scanner.errors.push(SourceError {
                pos: here,
                path: String::new(),
                message: "unexpected content after the end of the top-level JSON value".into(),
                help: Some(
                    "a file holds one JSON value: remove what follows its closing bracket".into(),
                ),
            });
            break;
        }
        match c {
            '"' => {
                let s = scan_string(&mut chars, &mut column);
                scanner.string(s, here);
            }
            ':' => {
                if let Some(Frame::Object { key, .. }) = scanner.stack.last_mut() {
                    *key = scanner.pending_key.take();
                }
            }
            ',' => {
                if let Some(Frame::Object { key, .. }) = scanner.stack.last_mut() {
                    *key = None;
                }
            }
            '{' | '[' => scanner.open(c == '{', here)?,
            '}' | ']' => scanner.done = scanner.stack.pop().is_some() && scanner.stack.is_empty(),
            c if c.is_whitespace() => {}
            _ => {
                // A number, true, false or null: record it, skip the rest.
                scanner.value(here);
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
    if scanner.errors.is_empty() {
        Ok(scanner.map)
    } else {
        Err(scanner.errors)
    }
}

/// The scanner's state between characters.
struct Scanner {
    /// Refuse duplicate keys and trailing content (see [`scan`]).
    strict: bool,
    map: SourceMap,
    errors: Vec<SourceError>,
    /// The open objects and arrays, innermost last.
    stack: Vec<Frame>,
    /// A key read, waiting for its colon.
    pending_key: Option<String>,
    /// The top-level value has ended: anything but whitespace is trailing.
    done: bool,
}

impl Scanner {
    /// A string at `here`: an object's key, or a value.
    fn string(&mut self, s: String, here: Pos) {
        match self.stack.last_mut() {
            Some(Frame::Object { key, seen, path })
                if key.is_none() && self.pending_key.is_none() =>
            {
                if self.strict {
                    if let Some(first) = seen.get(&s) {
                        let error = duplicate_key(&s, path, here, *first);
                        if self.errors.len() < MAX_REPORTED {
                            self.errors.push(error);
                        }
                    } else {
                        seen.insert(s.clone(), here);
                    }
                }
                self.pending_key = Some(s);
            }
            _ => self.value(here),
        }
    }

    /// A value (not an object or array) starts at `here`.
    fn value(&mut self, here: Pos) {
        record(&mut self.map, &mut self.stack, &mut self.pending_key, here);
        self.done = self.stack.is_empty();
    }

    /// An object (`{`) or array (`[`) opens at `here`; refused past
    /// [`MAX_JSON_DEPTH`].
    fn open(&mut self, object: bool, here: Pos) -> Result<(), Vec<SourceError>> {
        let path = value_path(&mut self.stack, &mut self.pending_key);
        self.map.positions.entry(path.clone()).or_insert(here);
        if self.stack.len() >= MAX_JSON_DEPTH {
            return Err(vec![SourceError {
                pos: here,
                path,
                message: format!("the JSON nests deeper than {MAX_JSON_DEPTH} levels"),
                help: Some("a behavior tree rarely needs more than a few dozen levels".into()),
            }]);
        }
        self.stack.push(if object {
            Frame::Object {
                path,
                key: None,
                seen: HashMap::new(),
            }
        } else {
            Frame::Array { path, next: 0 }
        });
        Ok(())
    }
}

/// Key `key` of the object at `path` given again at `here`.
fn duplicate_key(key: &str, path: &str, here: Pos, first: Pos) -> SourceError {
    SourceError {
        pos: here,
        path: key_path(path, key),
        message: format!(
            "duplicate key \"{key}\" {} (first at line {}:{}); remove one",
            describe_object(path),
            first.line,
            first.column
        ),
        help: Some(
            "JSON readers disagree on which of the two counts (ctbt's would silently take the last)"
                .into(),
        ),
    }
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
        Some(Frame::Object { path, key, .. }) => key_path(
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
    fn duplicate_keys_name_both_places() {
        let text =
            "{\"params\": {\"T\": 20,\n  \"T\": 50}, \"a\": {\"b\": [{\"x\": 1, \"x\": 2}]}}";
        let errs = scan(text).unwrap_err();
        assert_eq!(errs.len(), 2);
        assert_eq!(errs[0].pos, Pos { line: 2, column: 3 });
        assert_eq!(errs[0].path, "params.T");
        assert_eq!(
            errs[0].message,
            "duplicate key \"T\" in params (first at line 1:13); remove one"
        );
        assert!(errs[1].message.contains("in a.b[0]"), "{}", errs[1].message);
        // The same key in sibling objects is fine; the lax index ignores it.
        assert!(scan("{\"a\": {\"x\": 1}, \"b\": {\"x\": 1}}").is_ok());
        assert!(index(text).is_ok());
    }

    #[test]
    fn trailing_content_is_refused() {
        let errs = scan("{\"a\": 1}\n\n  {\"b\": 2}").unwrap_err();
        assert_eq!(errs[0].pos, Pos { line: 3, column: 3 });
        assert!(errs[0].message.contains("after the end"));
        assert!(scan("{\"a\": 1}\n \t\n").is_ok());
        assert!(scan("[1, 2] x").is_err());
        assert!(scan("3 4").is_err());
    }

    #[test]
    fn refuses_deep_nesting_without_recursion() {
        let text = "[".repeat(100_000);
        let (pos, msg) = index(&text).unwrap_err();
        assert_eq!(pos.line, 1);
        assert!(msg.contains("deeper than"));
    }
}
