//! Reading the states `ctbt eval` evaluates, in one of three formats told
//! apart by the input's first non-blank byte:
//!
//! - `[`: a JSON array of objects `{state name: number}`, read whole;
//! - `{`: JSON lines, one such object per line, streamed;
//! - anything else: CSV with a header line of state names, streamed.
//!
//! Streamed formats hold one line at a time, so memory does not grow with
//! the number of states. Every state names each state variable exactly
//! once with a finite number; errors name the file, the line (and column
//! or array index) and the fix.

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
    pub fn new(mut input: R, file: &str, names: &[&str]) -> Result<StateReader<R>, String> {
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
                    .map_err(|e| format!("error: cannot read {file}: {e}"))?;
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
    pub fn next_state(&mut self) -> Result<Option<&[f64]>, String> {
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

    fn at(&self, column: usize) -> String {
        format!("error: {}:{}:{column}", self.file, self.line_no)
    }

    /// The state index of each column of the header in `line`.
    fn csv_header(&self) -> Result<Vec<usize>, String> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        let mut columns = Vec::new();
        for (field, column) in fields(text) {
            let name = field.trim().trim_matches('"');
            let Some(k) = self.names.iter().position(|n| n == name) else {
                let help = match crate::expr::suggest(name, &self.names) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("the states are {}", self.names.join(", ")),
                };
                return Err(format!(
                    "{}: column `{name}` of the CSV header is not a state variable\n   = help: {help}",
                    self.at(column)
                ));
            };
            if columns.contains(&k) {
                return Err(format!(
                    "{}: column `{name}` is given twice\n   = help: remove one",
                    self.at(column)
                ));
            }
            columns.push(k);
        }
        if let Some(missing) = (0..self.names.len()).find(|k| !columns.contains(k)) {
            return Err(format!(
                "{}: the CSV header has no column `{}`\n   = help: name every state in the first line: {}",
                self.at(1),
                self.names[missing],
                self.names.join(",")
            ));
        }
        Ok(columns)
    }

    fn csv_row(&mut self) -> Result<(), String> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        let mut count = 0;
        for (field, column) in fields(text) {
            let Some(&k) = self.columns.get(count) else {
                return Err(format!(
                    "{}: more fields than the header's {}\n   = help: give one number per state: {}",
                    self.at(column),
                    self.columns.len(),
                    self.names.join(",")
                ));
            };
            match field.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => self.state[k] = x,
                _ => {
                    return Err(format!(
                        "{}: `{}` (column `{}`) is not a finite number",
                        self.at(column),
                        field.trim(),
                        self.names[k]
                    ))
                }
            }
            count += 1;
        }
        if count < self.columns.len() {
            return Err(format!(
                "{}: {count} fields where the header has {}\n   = help: give one number per state: {}",
                self.at(1),
                self.columns.len(),
                self.names.join(",")
            ));
        }
        Ok(())
    }

    /// One JSON lines record: the checks of a JSON array's element.
    fn json_line(&mut self) -> Result<(), String> {
        let text = self.line.trim_end_matches(['\n', '\r']);
        if let Err(errors) = super::source::scan(text) {
            let e = &errors[0];
            let help = e
                .help
                .as_ref()
                .map_or(String::new(), |h| format!("\n   = help: {h}"));
            // The record is scanned alone: its line 1 is this line.
            let message = e.message.replace(
                "(first at line 1:",
                &format!("(first at line {}:", self.line_no),
            );
            return Err(format!("{}: {message}{help}", self.at(e.pos.column)));
        }
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            format!(
                "{}: not JSON: {e}\n   = help: one object per line, like {{\"{}\": 1.0}}",
                self.at(1),
                self.names.first().map_or("x", |s| s.as_str())
            )
        })?;
        let place = format!("{}:{}:1", self.file, self.line_no);
        let names: Vec<&str> = self.names.iter().map(|s| s.as_str()).collect();
        self.state = state_of(&value, &place, "$", &names)?;
        Ok(())
    }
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

fn read_line(input: &mut impl BufRead, line: &mut String, file: &str) -> Result<usize, String> {
    input
        .read_line(line)
        .map_err(|e| format!("error: cannot read {file}: {e}"))
}

/// Reads a JSON array of objects `{state name: number}` into state vectors
/// (model order). Errors name the file, the array index and the fix.
pub fn parse_states(text: &str, file: &str, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    // Duplicate keys (serde would keep the last) and trailing content.
    if let Err(errors) = super::source::scan(text) {
        return Err(errors
            .iter()
            .map(|e| {
                let help = e
                    .help
                    .as_ref()
                    .map_or(String::new(), |h| format!("\n   = help: {h}"));
                format!(
                    "error: {file}:{}:{}: {}{help}",
                    e.pos.line, e.pos.column, e.message
                )
            })
            .collect::<Vec<_>>()
            .join("\n"));
    }
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        format!(
            "error: {file}: not JSON: {e}\n   = help: give an array like [{{\"{}\": 1.0}}]",
            names.first().unwrap_or(&"x")
        )
    })?;
    let serde_json::Value::Array(items) = value else {
        return Err(format!("error: {file}: expected a JSON array of states"));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| state_of(item, file, &format!("[{i}]"), names))
        .collect()
}

/// The state (model order) an object `{state name: number}` gives; errors
/// start `error: {place}: {path}`.
fn state_of(
    item: &serde_json::Value,
    place: &str,
    path: &str,
    names: &[&str],
) -> Result<Vec<f64>, String> {
    let serde_json::Value::Object(obj) = item else {
        return Err(format!(
            "error: {place}: {path} is not an object of state values"
        ));
    };
    let known: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    for k in obj.keys() {
        if !known.contains(k) {
            let help = crate::expr::suggest(k, &known)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("the states are {}", known.join(", ")));
            return Err(format!(
                "error: {place}: {path}.{k} is not a state variable\n   = help: {help}"
            ));
        }
    }
    names
        .iter()
        .map(|n| match obj.get(*n).and_then(|v| v.as_f64()) {
            Some(x) if x.is_finite() => Ok(x),
            Some(_) | None if obj.contains_key(*n) => {
                Err(format!("error: {place}: {path}.{n} is not a finite number"))
            }
            _ => Err(format!(
                "error: {place}: {path} has no value for `{n}`\n   = help: give every state: {}",
                known.join(", ")
            )),
        })
        .collect()
}
