//! Diagnostics for bad specs: file, line, JSON path, column inside an
//! expression, and a suggested fix.

use super::source::Pos;
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub file: String,
    /// Where the offending JSON value starts.
    pub pos: Pos,
    /// JSON path of the value (`leaves.heat.success`); empty for the document.
    pub path: String,
    pub message: String,
    pub help: Option<String>,
    /// For errors inside an expression: its text, the 1-based column and width.
    pub snippet: Option<Snippet>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Snippet {
    pub text: String,
    pub column: usize,
    pub width: usize,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "error: {}", self.message)?;
        let at = if self.path.is_empty() {
            String::new()
        } else {
            format!(" at {}", self.path)
        };
        match &self.snippet {
            Some(s) => {
                writeln!(
                    f,
                    "  --> {}:{}:{}{at}, column {} of the expression",
                    self.file, self.pos.line, self.pos.column, s.column
                )?;
                writeln!(f, "   |")?;
                writeln!(f, "   | {}", s.text)?;
                let pad: String = s
                    .text
                    .chars()
                    .take(s.column - 1)
                    .map(|c| if c == '\t' { '\t' } else { ' ' })
                    .collect();
                writeln!(f, "   | {pad}{}", "^".repeat(s.width))?;
            }
            // Line 0: the whole file (it could not be read); no position.
            None if self.pos.line == 0 => writeln!(f, "  --> {}{at}", self.file)?,
            None => writeln!(
                f,
                "  --> {}:{}:{}{at}",
                self.file, self.pos.line, self.pos.column
            )?,
        }
        if let Some(h) = &self.help {
            writeln!(f, "   = help: {h}")?;
        }
        Ok(())
    }
}

/// Every problem found in one input file: a spec, or the states of
/// `ctbt eval` ([`super::StateReader`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct SpecError {
    pub diagnostics: Vec<Diagnostic>,
}

impl SpecError {
    /// One problem, outside any expression.
    pub fn one(file: &str, pos: Pos, path: String, message: String, help: Option<String>) -> Self {
        SpecError {
            diagnostics: vec![Diagnostic {
                file: file.to_string(),
                pos,
                path,
                message,
                help,
                snippet: None,
            }],
        }
    }
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.diagnostics {
            write!(f, "{d}")?;
        }
        Ok(())
    }
}
