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

/// Powers of ten that are exact in an f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// The f64 of a decimal of at most 15 digits, `int` before the point and `frac` after it (ASCII digits, at
/// most 22 after the point): one correctly rounded division, as below 10^15 < 2^53 the digits and 10^k are
/// exact; so the standard library's parser gives the same bits. `None` for longer decimals.
pub fn short_decimal(negative: bool, int: &[u8], frac: &[u8]) -> Option<f64> {
    if int.len() + frac.len() > 15 || frac.len() >= POW10.len() {
        return None;
    }
    let significand = int.iter().chain(frac).fold(0u64, |v, &c| v * 10 + u64::from(c - b'0'));
    let v = significand as f64 / POW10[frac.len()];
    Some(if negative { -v } else { v })
}

/// A number of the form `[+-]digits[.digits]` as [`short_decimal`] computes it, the same bits as
/// `text.parse::<f64>()`; `None` for any other text (an exponent, more digits), which the caller parses
/// the standard library's way.
pub fn decimal(text: &str) -> Option<f64> {
    decimal_prefix(text.as_bytes()).and_then(|(v, n)| (n == text.len()).then_some(v))
}

/// [`decimal`] of the longest `[+-]digits[.digits]` that `bytes` starts with, and how many bytes it takes,
/// in one pass (for readers that scan a row once); `None` when no digit starts it or it has more than 15
/// digits. What follows the number is the caller's to check.
#[inline]
pub fn decimal_prefix(bytes: &[u8]) -> Option<(f64, usize)> {
    let (negative, sign) = match bytes.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    // Wrapping: a significand of more than 15 digits is refused below, whatever it came to.
    let mut significand = 0u64;
    let mut digits = |from: usize| {
        let mut at = from;
        while let Some(&c) = bytes.get(at).filter(|c| c.is_ascii_digit()) {
            significand = significand.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
            at += 1;
        }
        at
    };
    let int_end = digits(sign);
    if int_end == sign {
        return None;
    }
    // A point counts only with a digit after it ("1." is not this form).
    let end = match bytes.get(int_end..int_end + 2) {
        Some([b'.', d]) if d.is_ascii_digit() => digits(int_end + 1),
        _ => int_end,
    };
    let frac = if end == int_end { 0 } else { end - int_end - 1 };
    if int_end - sign + frac > 15 {
        return None;
    }
    // Below 10^15 the significand is exact as an i64 and as an f64; a whole number needs no division (by 1).
    let v = significand as i64 as f64;
    let v = if frac == 0 { v } else { v / POW10[frac] };
    Some((if negative { -v } else { v }, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `decimal` gives the standard library's bits wherever it gives any, and gives some for plain decimals.
    #[test]
    fn decimals_parse_as_the_standard_library_parses_them() {
        let mut texts: Vec<String> = [
            "0",
            "-0",
            "+0",
            "1",
            "00.5",
            "1.",
            ".5",
            "-",
            "+",
            "",
            "1.5.2",
            "1e3",
            "0x1",
            "nan",
            "inf",
            "1_0",
            "123456789012345",
            "1234567890123456",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "999999999999999",
            "-12.75",
            " 1",
            "1 ",
            "٣",
        ]
        .iter()
        .map(|t| t.to_string())
        .collect();
        let mut state = 0x2545_F491_4F6C_DD1D_u64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let (int, frac) = (state % 100_000, (state >> 20) % 10_u64.pow((state >> 50) as u32 % 12));
            texts.push(format!("{int}.{frac:0width$}", width = (state >> 56) as usize % 10));
        }
        let mut fast = 0;
        for t in &texts {
            let std = t.parse::<f64>().ok();
            match decimal(t) {
                Some(v) => {
                    fast += 1;
                    assert_eq!(Some(v.to_bits()), std.map(f64::to_bits), "{t:?}");
                    let (prefix, n) = decimal_prefix(format!("{t},9").as_bytes()).expect("a number starts it");
                    assert_eq!((prefix.to_bits(), n), (v.to_bits(), t.len()), "{t:?}");
                }
                None => assert!(
                    std.is_none()
                        || t.contains(['e', 'n', 'i', '_'])
                        || t.len() > 15
                        || t.starts_with('.')
                        || t.ends_with('.'),
                    "{t:?} is a plain decimal"
                ),
            }
        }
        assert!(fast > 90_000, "{fast}");
    }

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
