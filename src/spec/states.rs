//! Reading the states `ctbt eval` evaluates, in one of three formats told
//! apart by the input's first non-blank byte:
//!
//! - `[`: a JSON array of objects `{state name: number}`, read whole;
//! - `{`: JSON lines, one such object per line, streamed;
//! - anything else: CSV with a header line of state names, streamed.
//!
//! Streamed formats hold one line at a time, so memory does not grow with
//! the number of states. Every state names each state variable exactly
//! once with a finite number; a refusal is a [`SpecError`] like a spec's:
//! the file, line and column, the JSON path (`[3].x`, `$.x` in a JSON
//! line) and the fix.

use super::diag::SpecError;
use super::source::{Pos, SourceMap};
use std::io::BufRead;

/// The format of a states input (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatesFormat {
    JsonArray,
    JsonLines,
    Csv,
}

/// States, one at a time, in the model's state order.
pub struct StateReader<R> {
    input: R,
    file: String,
    names: Vec<String>,
    format: StatesFormat,
    line: String,
    /// Number of the line in `line`.
    line_no: usize,
    /// The first data line, read while telling the format, not yet handed out.
    pending: bool,
    /// CSV: the state index of each column.
    columns: Vec<usize>,
    /// JSON array: every state, read at once.
    array: std::vec::IntoIter<Vec<f64>>,
    state: Vec<f64>,
}

impl<R: BufRead> StateReader<R> {
    /// Reads up to the first state (the whole input for a JSON array) and
    /// tells the format. `file` names the input in messages.
    pub fn new(mut input: R, file: &str, names: &[&str]) -> Result<StateReader<R>, SpecError> {
        let mut consumed = String::new();
        let mut line = String::new();
        let mut line_no = 0;
        let first = loop {
            line.clear();
            line_no += 1;
            if read_line(&mut input, &mut line, file)? == 0 {
                break None;
            }
            consumed.push_str(&line);
            if let Some(b) = line.bytes().find(|b| !b.is_ascii_whitespace()) {
                break Some(b);
            }
        };
        let mut reader = StateReader {
            input,
            file: file.to_string(),
            names: names.iter().map(|s| s.to_string()).collect(),
            format: StatesFormat::JsonArray,
            line,
            line_no,
            pending: true,
            columns: Vec::new(),
            array: Vec::new().into_iter(),
            state: vec![0.0; names.len()],
        };
        match first {
            // An empty input is an (invalid) JSON document, as it always was.
            None | Some(b'[') => {
                reader
                    .input
                    .read_to_string(&mut consumed)
                    .map_err(|e| cannot_read(file, e))?;
                reader.array = parse_states(&consumed, file, names)?.into_iter();
            }
            Some(b'{') => reader.format = StatesFormat::JsonLines,
            Some(_) => {
                reader.format = StatesFormat::Csv;
                reader.columns = reader.csv_header()?;
                reader.pending = false;
            }
        }
        Ok(reader)
    }

    pub fn format(&self) -> StatesFormat {
        self.format
    }

    /// The next state, or `None` after the last.
    pub fn next_state(&mut self) -> Result<Option<&[f64]>, SpecError> {
        if self.format == StatesFormat::JsonArray {
            return Ok(self.array.next().map(|s| {
                self.state = s;
                &self.state[..]
            }));
        }
        loop {
            if !self.pending {
                self.line.clear();
                self.line_no += 1;
                if read_line(&mut self.input, &mut self.line, &self.file)? == 0 {
                    return Ok(None);
                }
            }
            self.pending = false;
            let text = self.line.trim_end_matches(['\n', '\r']);
            if text.trim().is_empty() {
                continue;
            }
            match self.format {
                StatesFormat::Csv => self.csv_row()?,
                _ => self.json_line()?,
            }
            return Ok(Some(&self.state));
        }
    }

    /// A problem at `column` of the current line (CSV: no JSON path).
    fn at(&self, column: usize, message: String, help: Option<String>) -> SpecError {
        let pos = Pos {
            line: self.line_no,
            column,
        };
        SpecError::one(&self.file, pos, String::new(), message, help)
    }

    /// The state index of each column of the header in `line`.
    fn csv_header(&self) -> Result<Vec<usize>, SpecError> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        let mut columns = Vec::new();
        for (field, column) in fields(text) {
            let name = field.trim().trim_matches('"');
            let Some(k) = self.names.iter().position(|n| n == name) else {
                let help = match crate::expr::suggest(name, &self.names) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("the states are {}", self.names.join(", ")),
                };
                return Err(self.at(
                    column,
                    format!("column `{name}` of the CSV header is not a state variable"),
                    Some(help),
                ));
            };
            if columns.contains(&k) {
                return Err(self.at(
                    column,
                    format!("column `{name}` is given twice"),
                    Some("remove one".into()),
                ));
            }
            columns.push(k);
        }
        if let Some(missing) = (0..self.names.len()).find(|k| !columns.contains(k)) {
            return Err(self.at(
                1,
                format!("the CSV header has no column `{}`", self.names[missing]),
                Some(format!(
                    "name every state in the first line: {}",
                    self.names.join(",")
                )),
            ));
        }
        Ok(columns)
    }

    fn csv_row(&mut self) -> Result<(), SpecError> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        let mut count = 0;
        for (field, column) in fields(text) {
            let Some(&k) = self.columns.get(count) else {
                return Err(self.at(
                    column,
                    format!("more fields than the header's {}", self.columns.len()),
                    Some(format!(
                        "give one number per state: {}",
                        self.names.join(",")
                    )),
                ));
            };
            match field.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => self.state[k] = x,
                _ => {
                    return Err(self.at(
                        column,
                        format!(
                            "`{}` (column `{}`) is not a finite number",
                            field.trim(),
                            self.names[k]
                        ),
                        None,
                    ))
                }
            }
            count += 1;
        }
        if count < self.columns.len() {
            return Err(self.at(
                1,
                format!("{count} fields where the header has {}", self.columns.len()),
                Some(format!(
                    "give one number per state: {}",
                    self.names.join(",")
                )),
            ));
        }
        Ok(())
    }

    /// One JSON lines record: the checks of a JSON array's element, with
    /// `$` for the line's object.
    fn json_line(&mut self) -> Result<(), SpecError> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        let on_this_line = |pos: Pos| Pos {
            line: self.line_no + pos.line - 1,
            column: pos.column,
        };
        let map = super::source::scan(text).map_err(|errors| {
            let mut e = super::scan_errors(errors, &self.file);
            for d in &mut e.diagnostics {
                d.pos = on_this_line(d.pos);
                // The record is scanned alone: its line 1 is this line.
                d.message = d.message.replace(
                    "(first at line 1:",
                    &format!("(first at line {}:", self.line_no),
                );
                d.path = line_path(&d.path);
            }
            e
        })?;
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            let help = format!(
                "one object per line, like {{\"{}\": 1.0}}",
                self.names.first().map_or("x", |s| s.as_str())
            );
            let column = e.column().max(1);
            self.at(
                column,
                format!("not JSON: {}", serde_message(&e)),
                Some(help),
            )
        })?;
        let place = Place {
            file: &self.file,
            map: &map,
            pos: &on_this_line,
            path: &line_path,
        };
        let names: Vec<&str> = self.names.iter().map(|s| s.as_str()).collect();
        self.state = state_of(&value, &place, "", &names)?;
        Ok(())
    }
}

/// A JSON line's path: its object is `$` (`$`, `$.x`).
fn line_path(path: &str) -> String {
    if path.is_empty() {
        "$".into()
    } else {
        format!("$.{path}")
    }
}

fn cannot_read(file: &str, e: std::io::Error) -> SpecError {
    let pos = Pos { line: 0, column: 0 };
    SpecError::one(
        file,
        pos,
        String::new(),
        format!("cannot read the states: {e}"),
        Some("check the path".into()),
    )
}

/// serde_json's message without its " at line L column C" (the position
/// is the diagnostic's).
fn serde_message(e: &serde_json::Error) -> String {
    let message = e.to_string();
    message
        .split(" at line ")
        .next()
        .unwrap_or(&message)
        .to_string()
}

/// `text`'s comma-separated fields with the (1-based) column each starts at.
fn fields(text: &str) -> impl Iterator<Item = (&str, usize)> {
    let mut column = 1;
    text.split(',').map(move |f| {
        let at = column;
        column += f.len() + 1;
        (f, at)
    })
}

fn read_line(input: &mut impl BufRead, line: &mut String, file: &str) -> Result<usize, SpecError> {
    input.read_line(line).map_err(|e| cannot_read(file, e))
}

/// Reads a JSON array of objects `{state name: number}` into state vectors
/// (model order). Errors name the file, line and column, the path (`[3].x`)
/// and the fix; a duplicate key or trailing content is refused.
pub fn parse_states(text: &str, file: &str, names: &[&str]) -> Result<Vec<Vec<f64>>, SpecError> {
    let map = super::source::scan(text).map_err(|errors| super::scan_errors(errors, file))?;
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        let pos = Pos {
            line: e.line(),
            column: e.column(),
        };
        let help = format!(
            "give an array like [{{\"{}\": 1.0}}]",
            names.first().unwrap_or(&"x")
        );
        SpecError::one(
            file,
            pos,
            String::new(),
            format!("not JSON: {}", serde_message(&e)),
            Some(help),
        )
    })?;
    let serde_json::Value::Array(items) = value else {
        return Err(SpecError::one(
            file,
            map.nearest(""),
            String::new(),
            "expected a JSON array of states".into(),
            Some("give an array of objects {state: value}".into()),
        ));
    };
    let place = Place {
        file,
        map: &map,
        pos: &|pos| pos,
        path: &|path| path.to_string(),
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| state_of(item, &place, &super::source::index_path("", i), names))
        .collect()
}

/// Where the values of one JSON document sit, for diagnostics: its
/// positions, how they map to the input's lines, and how its paths are shown.
struct Place<'a> {
    file: &'a str,
    map: &'a SourceMap,
    pos: &'a dyn Fn(Pos) -> Pos,
    path: &'a dyn Fn(&str) -> String,
}

impl Place<'_> {
    /// A problem of the value at `path` (the document's own path).
    fn refusal(&self, path: &str, message: String, help: Option<String>) -> SpecError {
        let pos = (self.pos)(self.map.nearest(path));
        SpecError::one(self.file, pos, (self.path)(path), message, help)
    }
}

/// The state (model order) an object `{state name: number}` at `path` gives.
fn state_of(
    item: &serde_json::Value,
    place: &Place,
    path: &str,
    names: &[&str],
) -> Result<Vec<f64>, SpecError> {
    let serde_json::Value::Object(obj) = item else {
        return Err(place.refusal(
            path,
            "not an object of state values".into(),
            Some(format!(
                "give an object like {{\"{}\": 1.0}}",
                names.first().unwrap_or(&"x")
            )),
        ));
    };
    let known: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    let key = |k: &str| super::source::key_path(path, k);
    for k in obj.keys() {
        if !known.contains(k) {
            let help = crate::expr::suggest(k, &known)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("the states are {}", known.join(", ")));
            return Err(place.refusal(
                &key(k),
                format!("`{k}` is not a state variable"),
                Some(help),
            ));
        }
    }
    names
        .iter()
        .map(|n| match obj.get(*n).and_then(|v| v.as_f64()) {
            Some(x) if x.is_finite() => Ok(x),
            Some(_) | None if obj.contains_key(*n) => {
                Err(place.refusal(&key(n), format!("`{n}` is not a finite number"), None))
            }
            _ => Err(place.refusal(
                path,
                format!("no value for `{n}`"),
                Some(format!("give every state: {}", known.join(", "))),
            )),
        })
        .collect()
}
