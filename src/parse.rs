//! Parse errors that say where (file, line, column, or XML element / JSON path), which field, which value, and
//! what was expected.

use std::fmt;

/// Where in an input something is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Position {
    /// A line (1-based) and optionally a column (1-based) of a text file.
    Line { line: u64, column: Option<u64> },
    /// A path inside a structured file: an XML element (`frame[number=3]/objectlist/object[id=9]/box`) or a
    /// JSON path (`/views/2/xmin`).
    Path(String),
    /// The file as a whole.
    File,
}

/// A rejected input: `file:line[:column]: field: "value": expected ...` (the value is `""` when there is none,
/// e.g. a missing attribute).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    pub file: String,
    pub position: Position,
    /// The field (column name, attribute, key) concerned; empty for the record as a whole.
    pub field: String,
    /// The offending value as found in the input (shortened when long).
    pub value: String,
    /// What was expected instead, in words.
    pub expected: String,
}

impl ParseError {
    pub fn at_line(file: &str, line: u64, field: &str, value: &str, expected: impl Into<String>) -> Self {
        ParseError {
            file: file.into(),
            position: Position::Line { line, column: None },
            field: field.into(),
            value: shorten(value),
            expected: expected.into(),
        }
    }

    pub fn at_path(file: &str, path: impl Into<String>, field: &str, value: &str, expected: impl Into<String>) -> Self {
        ParseError {
            file: file.into(),
            position: Position::Path(path.into()),
            field: field.into(),
            value: shorten(value),
            expected: expected.into(),
        }
    }

    pub fn in_file(file: &str, field: &str, value: &str, expected: impl Into<String>) -> Self {
        ParseError {
            file: file.into(),
            position: Position::File,
            field: field.into(),
            value: shorten(value),
            expected: expected.into(),
        }
    }
}

/// A field's value as a message shows it: printable text as it is; control characters, bytes that were not
/// UTF-8 (U+FFFD once read) and other non-text escaped; cut at 60 characters shown.
pub(crate) fn shorten(value: &str) -> String {
    const MAX: usize = 60;
    let mut out = String::new();
    let mut shown = 0;
    for c in value.chars() {
        let text = c == ' ' || c.is_ascii_graphic() || (!c.is_ascii() && c.is_alphanumeric());
        let piece: String = if text && c != '"' && c != '\\' {
            c.to_string()
        } else {
            c.escape_default().collect()
        };
        shown += piece.chars().count();
        if shown > MAX {
            out.push('…');
            break;
        }
        out.push_str(&piece);
    }
    out
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.position {
            Position::Line { line, column: Some(c) } => write!(f, "{}:{line}:{c}: ", self.file)?,
            Position::Line { line, column: None } => write!(f, "{}:{line}: ", self.file)?,
            Position::Path(p) => write!(f, "{}: {p}: ", self.file)?,
            Position::File => write!(f, "{}: ", self.file)?,
        }
        if !self.field.is_empty() {
            write!(f, "{}: ", self.field)?;
        }
        // The value is escaped already (`shorten`).
        write!(f, "\"{}\": expected {}", self.value, self.expected)
    }
}

impl std::error::Error for ParseError {}

/// Parses a finite number, or says which field of which line held what.
pub fn parse_finite(text: &str, make_error: impl FnOnce(&str) -> ParseError) -> Result<f64, ParseError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(make_error("a finite number")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_read_as_file_line_field_value_expected() {
        let e = ParseError::at_line("gt.txt", 12, "width", "-3", "a size ≥ 0");
        assert_eq!(e.to_string(), r#"gt.txt:12: width: "-3": expected a size ≥ 0"#);
        let e = ParseError::at_path(
            "S2L1.xml",
            "frame[number=4]/objectlist/object[id=2]/box",
            "h",
            "NaN",
            "a finite number",
        );
        assert_eq!(
            e.to_string(),
            r#"S2L1.xml: frame[number=4]/objectlist/object[id=2]/box: h: "NaN": expected a finite number"#
        );
        let long = "x".repeat(100);
        assert!(ParseError::in_file("a", "", &long, "less").value.ends_with('…'));
    }

    /// Regression: a garbage detections.csv echoed binary mojibake into the message.
    #[test]
    fn non_text_in_a_value_is_escaped_and_cut_short() {
        let garbage = String::from_utf8_lossy(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe\"q\" Caf\xc3\xa9");
        let e = ParseError::at_line("d.csv", 2, "camera", &garbage, "a camera id");
        assert_eq!(
            e.to_string(),
            r#"d.csv:2: camera: "\u{fffd}PNG\r\n\u{1a}\n\u{0}\u{0}\u{fffd}\u{fffd}\"q\" Café": expected a camera id"#
        );
        let binary = String::from_utf8_lossy(&[0xffu8; 200]).into_owned();
        let shown = ParseError::at_line("d.csv", 2, "camera", &binary, "x").value;
        assert!(shown.chars().count() <= 61 && shown.ends_with('…'), "{shown}");
    }
}
