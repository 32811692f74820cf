//! Reading BehaviorTree.CPP XML as tolerantly as tinyxml2, the parser
//! BehaviorTree.CPP uses: the text is first rewritten (byte offsets kept
//! traceable) into well-formed XML that roxmltree accepts, and every
//! position roxmltree reports is mapped back to the file the user wrote.
//!
//! tinyxml2 accepts, and roxmltree refuses:
//! - `--` inside a comment and a comment ending in `--->` (tinyxml2 ends a
//!   comment at the first `-->`): the comment's body has its `-` blanked;
//! - a raw `<` inside a quoted attribute value (tinyxml2 reads a value up to
//!   its closing quote; v4 scripts such as `_skipIf="x < 3"` need this):
//!   written `&lt;`;
//! - an `&` that starts no known entity reference (tinyxml2 keeps it as
//!   text): written `&amp;`.
//!
//! What tinyxml2 refuses too (mismatched or unclosed tags, unquoted
//! attribute values, a duplicate attribute) stays an error.

use super::{ErrorKind, ImportError, Warning};
use crate::spec::MAX_TREE_DEPTH;

/// Line starts of a text, for 1-based (line, column in characters) of a
/// byte offset in O(log n), as roxmltree's `text_pos_at` reports them.
pub(super) struct LineIndex<'i> {
    text: &'i str,
    starts: Vec<usize>,
}

impl<'i> LineIndex<'i> {
    pub(super) fn new(text: &'i str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { text, starts }
    }

    pub(super) fn pos(&self, byte: usize) -> (u32, u32) {
        let line = self.starts.partition_point(|&s| s <= byte).max(1) - 1;
        let start = self.starts[line];
        let column = self
            .text
            .get(start..byte.min(self.text.len()))
            .map_or(0, |s| s.chars().count());
        (line as u32 + 1, column as u32 + 1)
    }

    /// The byte offset of a 1-based (line, column in characters).
    fn offset(&self, line: u32, column: u32) -> usize {
        let l = (line.max(1) as usize - 1).min(self.starts.len() - 1);
        let start = self.starts[l];
        let rest = &self.text[start..];
        rest.char_indices()
            .nth(column.max(1) as usize - 1)
            .map_or(self.text.len(), |(i, _)| start + i)
    }
}

/// The rewritten text and the way back to the original's positions.
pub(super) struct Tolerant<'i> {
    pub text: String,
    /// (offset in `text` just after an edit, bytes added so far).
    shifts: Vec<(usize, usize)>,
    original: LineIndex<'i>,
    /// What was tolerated, one warning per kind (with the first line).
    pub warnings: Vec<Warning>,
}

impl<'i> Tolerant<'i> {
    /// Original (line, column) of a byte offset of the rewritten text.
    pub(super) fn pos(&self, byte: usize) -> (u32, u32) {
        let k = self.shifts.partition_point(|&(at, _)| at <= byte);
        let added = if k == 0 { 0 } else { self.shifts[k - 1].1 };
        self.original.pos(byte.saturating_sub(added))
    }

    /// Original (line, column) of a roxmltree error position.
    pub(super) fn pos_of_row_col(&self, row: u32, col: u32) -> (u32, u32) {
        let here = LineIndex::new(&self.text);
        self.pos(here.offset(row, col))
    }
}

/// What the rewriting counted, for the warnings.
#[derive(Default)]
struct Tolerated {
    dashes: Option<(usize, usize)>,
    less_than: Option<(usize, usize)>,
    ampersand: Option<(usize, usize)>,
}

fn count(slot: &mut Option<(usize, usize)>, at: usize) {
    match slot {
        Some((_, n)) => *n += 1,
        None => *slot = Some((at, 1)),
    }
}

/// Whether `rest` (just after an `&`) is a reference roxmltree knows.
fn is_reference(rest: &[u8]) -> bool {
    let Some(end) = rest.iter().take(12).position(|&c| c == b';') else {
        return false;
    };
    let body = &rest[..end];
    match body {
        b"lt" | b"gt" | b"amp" | b"apos" | b"quot" => true,
        [b'#', b'x', hex @ ..] => !hex.is_empty() && hex.iter().all(u8::is_ascii_hexdigit),
        [b'#', dec @ ..] => !dec.is_empty() && dec.iter().all(u8::is_ascii_digit),
        _ => false,
    }
}

/// Rewrites `xml` into XML roxmltree accepts wherever tinyxml2 would
/// accept the original (see the module documentation).
pub(super) fn tolerate<'i>(xml: &'i str, file: &str) -> Tolerant<'i> {
    let b = xml.as_bytes();
    let mut out: Vec<u8> = Vec::with_capacity(b.len() + 16);
    let mut shifts = Vec::new();
    let mut seen = Tolerated::default();
    let mut i = 0;
    // Appends a replacement of one original byte, recording the shift.
    let replace = |out: &mut Vec<u8>, shifts: &mut Vec<(usize, usize)>, with: &[u8]| {
        out.extend_from_slice(with);
        let added = shifts.last().map_or(0, |&(_, a)| a) + with.len() - 1;
        shifts.push((out.len(), added));
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            let body_end = find(b, i + 4, b"-->");
            let body = &b[i + 4..body_end];
            out.extend_from_slice(b"<!--");
            if body.windows(2).any(|w| w == b"--") || body.last() == Some(&b'-') {
                count(&mut seen.dashes, i);
                out.extend(body.iter().map(|&c| if c == b'-' { b' ' } else { c }));
            } else {
                out.extend_from_slice(body);
            }
            i = body_end;
        } else if rest.starts_with(b"<![CDATA[") {
            let end = (find(b, i + 9, b"]]>") + 3).min(b.len());
            out.extend_from_slice(&b[i..end]);
            i = end;
        } else if rest.starts_with(b"<?") || rest.starts_with(b"<!") || rest.starts_with(b"</") {
            let end = (find(b, i + 2, b">") + 1).min(b.len());
            out.extend_from_slice(&b[i..end]);
            i = end;
        } else if rest.starts_with(b"<") {
            i = start_tag(b, i, &mut out, &mut shifts, &mut seen, &replace);
        } else if b[i] == b'&' && !is_reference(&b[i + 1..]) {
            count(&mut seen.ampersand, i);
            replace(&mut out, &mut shifts, b"&amp;");
            i += 1;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    // Only ASCII bytes were replaced by ASCII, so the text stays UTF-8.
    let text = String::from_utf8(out).unwrap_or_else(|_| xml.to_string());
    let original = LineIndex::new(xml);
    let warnings = tolerated_warnings(&seen, &original, file);
    Tolerant {
        text,
        shifts,
        original,
        warnings,
    }
}

/// `xml` rewritten into well-formed XML wherever tinyxml2 accepts it (see
/// the module documentation), for tools that read the same files.
pub fn tolerant_text(xml: &str) -> String {
    tolerate(xml, "").text
}

/// The offset of the first `pat` at or after `from` (the end if none).
fn find(b: &[u8], from: usize, pat: &[u8]) -> usize {
    b.get(from..)
        .and_then(|r| r.windows(pat.len()).position(|w| w == pat))
        .map_or(b.len(), |k| from + k)
}

type Replace = dyn Fn(&mut Vec<u8>, &mut Vec<(usize, usize)>, &[u8]);

/// Copies the start tag at `i`, escaping `<` and stray `&` inside quoted
/// attribute values; returns the offset after it.
fn start_tag(
    b: &[u8],
    mut i: usize,
    out: &mut Vec<u8>,
    shifts: &mut Vec<(usize, usize)>,
    seen: &mut Tolerated,
    replace: &Replace,
) -> usize {
    out.push(b[i]);
    i += 1;
    let mut quote: Option<u8> = None;
    while i < b.len() {
        let c = b[i];
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) if c == b'<' => {
                count(&mut seen.less_than, i);
                replace(out, shifts, b"&lt;");
                i += 1;
                continue;
            }
            Some(_) if c == b'&' && !is_reference(&b[i + 1..]) => {
                count(&mut seen.ampersand, i);
                replace(out, shifts, b"&amp;");
                i += 1;
                continue;
            }
            Some(_) => {}
            None if c == b'"' || c == b'\'' => quote = Some(c),
            None if c == b'>' => {
                out.push(c);
                return i + 1;
            }
            // A `<` outside quotes: the tag was not closed; let roxmltree
            // report it where it is.
            None if c == b'<' => return i,
            None => {}
        }
        out.push(c);
        i += 1;
    }
    i
}

fn tolerated_warnings(seen: &Tolerated, lines: &LineIndex, file: &str) -> Vec<Warning> {
    let mut w = Vec::new();
    let mut note = |slot: &Option<(usize, usize)>, what: &str| {
        if let Some((at, n)) = *slot {
            let (line, _) = lines.pos(at);
            let more = if n > 1 {
                format!(" ({n} places; the first here)")
            } else {
                String::new()
            };
            w.push(Warning {
                file: file.into(),
                line,
                message: format!(
                    "{what}{more}: not well-formed XML, but tinyxml2 (BehaviorTree.CPP's parser) accepts it, so ctbt reads it as BehaviorTree.CPP does"
                ),
            });
        }
    };
    note(&seen.dashes, "a comment contains `--`");
    note(&seen.less_than, "an attribute value contains a raw `<`");
    note(&seen.ampersand, "an `&` starts no entity reference");
    w
}

/// Deepest element nesting read: roxmltree's tokenizer recurses once per
/// level, so deeper XML is refused before it is parsed. A tree of
/// [`MAX_TREE_DEPTH`] levels needs a few more (root, BehaviorTree).
pub const MAX_XML_DEPTH: usize = 2 * MAX_TREE_DEPTH + 56;

/// Refuses XML that nests elements deeper than [`MAX_XML_DEPTH`]: an
/// iterative scan of tags (comments, CDATA, processing instructions,
/// DOCTYPE and quoted attribute values skipped). Malformed XML is left to
/// roxmltree's messages.
pub(super) fn check_depth(src: &Tolerant, file: &str) -> Result<(), ImportError> {
    let xml = src.text.as_str();
    let b = xml.as_bytes();
    let find = |from: usize, pat: &str| {
        xml.get(from..)
            .and_then(|rest| rest.find(pat))
            .map_or(b.len(), |k| from + k + pat.len())
    };
    let (mut i, mut depth) = (0usize, 0usize);
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, "-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, "]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, "?>");
        } else if rest.starts_with(b"<!") {
            i = skip_doctype(b, i + 2);
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, ">");
        } else {
            let start = i;
            i = skip_quoted_to_gt(b, i + 1);
            let self_closing = i > start && b.get(i - 1) == Some(&b'/');
            i += 1;
            if !self_closing {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    let (line, column) = src.pos(start);
                    return Err(ImportError {
                        kind: ErrorKind::Limit,
                        file: file.into(),
                        line,
                        column,
                        message: format!("the XML nests elements deeper than {MAX_XML_DEPTH} levels"),
                        help: Some(format!(
                            "ctbt reads trees of at most {MAX_TREE_DEPTH} levels (docs/limits.md); flatten nested nodes of the same kind"
                        )),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The offset of the `>` that ends a tag (quoted values skipped).
fn skip_quoted_to_gt(b: &[u8], mut i: usize) -> usize {
    let mut quote = None;
    while i < b.len() {
        match (quote, b[i]) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, c @ (b'"' | b'\'')) => quote = Some(c),
            (None, b'>') => break,
            _ => {}
        }
        i += 1;
    }
    i
}

/// The offset after a DOCTYPE, possibly with an internal subset.
fn skip_doctype(b: &[u8], mut i: usize) -> usize {
    let mut brackets = 0usize;
    let mut quote = None;
    while i < b.len() {
        match (quote, b[i]) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, c @ (b'"' | b'\'')) => quote = Some(c),
            (None, b'[') => brackets += 1,
            (None, b']') => brackets = brackets.saturating_sub(1),
            (None, b'>') if brackets == 0 => break,
            _ => {}
        }
        i += 1;
    }
    i + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_in_comments_are_blanked_and_positions_kept() {
        let xml = "<root>\n<!-------->\n<!-- a -- b --->\n<x a=\"1\"/></root>";
        let t = tolerate(xml, "f.xml");
        assert_eq!(t.text.len(), xml.len());
        roxmltree::Document::parse(&t.text).unwrap();
        assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
        assert_eq!(t.warnings[0].line, 2);
    }

    #[test]
    fn raw_less_than_and_ampersand_in_values_are_escaped() {
        let xml = "<root>\n<x _skipIf=\"a < 3 && b\" v='&nbsp;'/>\n<y/></root>";
        let t = tolerate(xml, "f.xml");
        let doc = roxmltree::Document::parse(&t.text).unwrap();
        let x = doc.descendants().find(|n| n.has_tag_name("x")).unwrap();
        assert_eq!(x.attribute("_skipIf"), Some("a < 3 && b"));
        assert_eq!(x.attribute("v"), Some("&nbsp;"));
        // <y> is at line 3, column 1 of the original.
        let y = doc.descendants().find(|n| n.has_tag_name("y")).unwrap();
        assert_eq!(t.pos(y.range().start), (3, 1));
        // And a position after the edits on the same line maps back.
        let x_end = x.range().end;
        assert_eq!(t.pos(x_end), (2, 37));
    }

    #[test]
    fn mismatched_tags_stay_errors() {
        let t = tolerate("<root><a></b></root>", "f.xml");
        assert!(roxmltree::Document::parse(&t.text).is_err());
    }
}
