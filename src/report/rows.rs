//! Writing evaluated states as they are evaluated: JSON lines (one object
//! per state, the object `ctbt eval --format json` always printed, with
//! only the chosen columns) or CSV (a header, then one row per state).
//!
//! Names are encoded once, when the writer is built; a row is then a few
//! buffer writes, so writing keeps pace with evaluation.

use crate::design::Design;
use crate::eval::{FieldEvaluator, Point, PointEvaluator};
use crate::spec::states::StateReader;
use std::io::{self, BufRead, Write};

/// A part of an evaluated state, in output order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Column {
    /// The state evaluated (CSV: one column per state variable).
    State,
    /// Every node's status (CSV: `status.NODE`).
    Status,
    /// The leaf direct execution selects.
    Active,
    /// The leaves whose Ω formula holds (CSV: names joined by `;`).
    Operating,
    /// The active leaf's inputs (CSV: `control.INPUT`).
    Control,
    /// ẋ = f(x, u) (CSV: `flow.STATE`).
    Flow,
}

impl Column {
    pub const ALL: [Column; 6] = [
        Column::State,
        Column::Status,
        Column::Active,
        Column::Operating,
        Column::Control,
        Column::Flow,
    ];

    /// The name in JSON (the object key) and in `--only`.
    pub fn name(self) -> &'static str {
        match self {
            Column::State => "state",
            Column::Status => "status",
            Column::Active => "active",
            Column::Operating => "operating",
            Column::Control => "control",
            Column::Flow => "flow",
        }
    }
}

/// How rows are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowFormat {
    JsonLines,
    Csv,
}

/// Writes one row per evaluated state.
pub struct RowWriter {
    format: RowFormat,
    columns: Vec<Column>,
    /// Each column's JSON key with its colon, `"state":`.
    keys: Vec<String>,
    /// Names encoded for the format: CSV fields, or in JSON keys with their
    /// colon (`"x":`) and leaves as string values (`"heat"`).
    states: Vec<String>,
    nodes: Vec<String>,
    leaves: Vec<String>,
    inputs: Vec<String>,
    /// The CSV header line.
    header: String,
    /// Leaf names as they are, for CSV's `operating` field.
    leaf_names: Vec<String>,
}

impl RowWriter {
    /// A writer of `columns` (in [`Column`] order whatever order they are
    /// given in; duplicates are ignored).
    pub fn new(design: &Design, format: RowFormat, columns: &[Column]) -> RowWriter {
        let mut columns = columns.to_vec();
        columns.sort();
        columns.dedup();
        let encode = |names: Vec<&str>, key: bool| -> Vec<String> {
            names
                .into_iter()
                .map(|n| match format {
                    RowFormat::JsonLines if key => json_string(n) + ":",
                    RowFormat::JsonLines => json_string(n),
                    RowFormat::Csv => csv_field(n),
                })
                .collect()
        };
        let tree = &design.tree;
        let nodes: Vec<&str> = (0..tree.len())
            .map(|i| tree.node(i).name.as_str())
            .collect();
        let leaves: Vec<&str> = design
            .model
            .leaves
            .iter()
            .map(|l| l.name.as_str())
            .collect();
        let (states, inputs) = (design.model.state_names(), design.model.input_names());
        RowWriter {
            format,
            header: csv_header(&columns, &states, &nodes, &inputs),
            keys: columns
                .iter()
                .map(|c| json_string(c.name()) + ":")
                .collect(),
            columns,
            states: encode(states, true),
            nodes: encode(nodes, true),
            leaves: encode(leaves.clone(), false),
            inputs: encode(inputs, true),
            leaf_names: leaves.iter().map(|l| l.to_string()).collect(),
        }
    }

    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Whether a row needs the Ω formulas evaluated (else
    /// [`PointEvaluator::evaluate_statuses`] suffices).
    pub fn needs_operating(&self) -> bool {
        self.columns.contains(&Column::Operating)
    }

    /// Whether a row needs the active leaf's control and flow.
    pub fn needs_fields(&self) -> bool {
        self.columns.contains(&Column::Control) || self.columns.contains(&Column::Flow)
    }

    /// The CSV header line (nothing for JSON lines).
    pub fn header(&self, w: &mut impl Write) -> io::Result<()> {
        match self.format {
            RowFormat::JsonLines => Ok(()),
            RowFormat::Csv => w.write_all(self.header.as_bytes()),
        }
    }

    /// One row: `state` evaluated into `point`; `control` and `flow` are
    /// the active leaf's (read only when [`RowWriter::needs_fields`]).
    pub fn row(
        &self,
        w: &mut impl Write,
        state: &[f64],
        point: &Point,
        control: &[f64],
        flow: &[f64],
    ) -> io::Result<()> {
        let json = self.format == RowFormat::JsonLines;
        if json {
            w.write_all(b"{")?;
        }
        for (i, &c) in self.columns.iter().enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            if json {
                w.write_all(self.keys[i].as_bytes())?;
            }
            match c {
                Column::State => self.numbers(w, &self.states, state)?,
                Column::Status => {
                    let statuses = point.node_status.iter().map(|s| s.name());
                    self.pairs(w, &self.nodes, statuses)?
                }
                Column::Active => w.write_all(self.leaves[point.active].as_bytes())?,
                Column::Operating => self.operating(w, &point.operating)?,
                Column::Control => self.numbers(w, &self.inputs, control)?,
                Column::Flow => self.numbers(w, &self.states, flow)?,
            }
        }
        w.write_all(if json { b"}\n" } else { b"\n" })
    }

    /// `{"name":value,...}` in JSON, `value,...` in CSV.
    fn numbers(&self, w: &mut impl Write, names: &[String], values: &[f64]) -> io::Result<()> {
        let json = self.format == RowFormat::JsonLines;
        if json {
            w.write_all(b"{")?;
        }
        for (i, (name, &x)) in names.iter().zip(values).enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            if json {
                w.write_all(name.as_bytes())?;
                // serde_json's own number format (`null` for non-finite),
                // so a row is byte for byte the report's object.
                serde_json::to_writer(&mut *w, &x)?;
            } else {
                write!(w, "{x}")?;
            }
        }
        if json {
            w.write_all(b"}")?;
        }
        Ok(())
    }

    /// Statuses: `{"node":"status",...}` in JSON, `status,...` in CSV.
    fn pairs<'a>(
        &self,
        w: &mut impl Write,
        names: &[String],
        values: impl Iterator<Item = &'a str>,
    ) -> io::Result<()> {
        let json = self.format == RowFormat::JsonLines;
        if json {
            w.write_all(b"{")?;
        }
        for (i, (name, v)) in names.iter().zip(values).enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            if json {
                w.write_all(name.as_bytes())?;
                w.write_all(b"\"")?;
                w.write_all(v.as_bytes())?;
                w.write_all(b"\"")?;
            } else {
                w.write_all(v.as_bytes())?;
            }
        }
        if json {
            w.write_all(b"}")?;
        }
        Ok(())
    }

    /// `["leaf",...]` in JSON, `leaf;leaf` in CSV (one field).
    fn operating(&self, w: &mut impl Write, leaves: &[usize]) -> io::Result<()> {
        match self.format {
            RowFormat::JsonLines => {
                w.write_all(b"[")?;
                for (i, &k) in leaves.iter().enumerate() {
                    if i > 0 {
                        w.write_all(b",")?;
                    }
                    w.write_all(self.leaves[k].as_bytes())?;
                }
                w.write_all(b"]")
            }
            RowFormat::Csv => {
                let names: Vec<&str> = leaves
                    .iter()
                    .map(|&k| self.leaf_names[k].as_str())
                    .collect();
                w.write_all(csv_field(&names.join(";")).as_bytes())
            }
        }
    }
}

/// Why [`stream`] stopped early.
#[derive(Debug)]
pub enum StreamError {
    /// Bad input: the diagnostic names the file, line, column and path.
    Input(crate::spec::SpecError),
    /// Writing failed (a closed pipe among others).
    Output(io::Error),
}

/// The first written value that is not a finite number (a control input
/// or a rate: `-exp(100 x)` overflows, `log` of a negative is NaN).
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite {
    /// The state's index in the input (0-based).
    pub state: u64,
    /// `u` or `d x/dt`.
    pub name: String,
    pub value: f64,
}

/// What a stream of evaluations wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Streamed {
    pub states: u64,
    /// States with a non-finite control input or rate in the output.
    pub non_finite: u64,
    pub first_non_finite: Option<NonFinite>,
}

impl Streamed {
    /// Counts the state if any written control or rate is not finite.
    pub fn note(&mut self, design: &Design, control: &[f64], flow: &[f64]) {
        let inputs = design.model.input_names();
        let states = design.model.state_names();
        let named = control
            .iter()
            .zip(inputs.iter().map(|n| n.to_string()))
            .chain(flow.iter().zip(states.iter().map(|n| format!("d{n}/dt"))));
        let mut bad = named.filter(|(v, _)| !v.is_finite());
        if let Some((&value, name)) = bad.next() {
            self.non_finite += 1;
            self.first_non_finite.get_or_insert(NonFinite {
                state: self.states,
                name,
                value,
            });
        }
        self.states += 1;
    }
}

/// Evaluates every state of `states` and writes a row each to `out`
/// (after the header); says how many states and which non-finite values
/// were written. Memory does not grow with the number of states (beyond a
/// JSON array input's own).
pub fn stream<R: BufRead>(
    design: &Design,
    states: &mut StateReader<R>,
    rows: &RowWriter,
    out: &mut impl Write,
) -> Result<Streamed, StreamError> {
    let mut evaluator = PointEvaluator::new(design);
    let mut fields = rows.needs_fields().then(|| FieldEvaluator::new(design));
    let mut point = Point::new(design);
    let (mut control, mut flow) = (
        vec![0.0; design.model.inputs.len()],
        vec![0.0; design.model.states.len()],
    );
    rows.header(out).map_err(StreamError::Output)?;
    let mut streamed = Streamed::default();
    let writes_fields = rows
        .columns()
        .iter()
        .any(|c| matches!(c, Column::Control | Column::Flow));
    while let Some(state) = states.next_state().map_err(StreamError::Input)? {
        if rows.needs_operating() {
            evaluator.evaluate(state, &mut point);
        } else {
            evaluator.evaluate_statuses(state, &mut point);
        }
        if let Some(f) = fields.as_mut() {
            f.evaluate_into(point.active, state, &mut control, &mut flow);
        }
        rows.row(out, state, &point, &control, &flow)
            .map_err(StreamError::Output)?;
        if writes_fields {
            streamed.note(design, &control, &flow);
        } else {
            streamed.states += 1;
        }
    }
    Ok(streamed)
}

fn json_string(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// A CSV field (RFC 4180): quoted when it holds a comma, quote or line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The CSV header of `columns`, with its line break.
fn csv_header(columns: &[Column], states: &[&str], nodes: &[&str], inputs: &[&str]) -> String {
    let mut names: Vec<String> = Vec::new();
    let prefixed = |p: &str, names: &[&str]| -> Vec<String> {
        names
            .iter()
            .map(|n| csv_field(&format!("{p}.{n}")))
            .collect()
    };
    for &c in columns {
        match c {
            Column::State => names.extend(states.iter().map(|n| csv_field(n))),
            Column::Status => names.extend(prefixed("status", nodes)),
            Column::Active | Column::Operating => names.push(c.name().to_string()),
            Column::Control => names.extend(prefixed("control", inputs)),
            Column::Flow => names.extend(prefixed("flow", states)),
        }
    }
    names.join(",") + "\n"
}
