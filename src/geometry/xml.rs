//! A small reader for the calibration XML files (Tsai, OpenCV FileStorage): the elements with their paths,
//! attributes and text, so that the parsers can look fields up by name and report where a value was.

use crate::parse::ParseError;
use quick_xml::events::Event;
use quick_xml::Reader;

/// One element: its path from the root (`Camera/Intrinsic`), its attributes in document order, and its own
/// text (the text directly inside it, concatenated).
#[derive(Clone, Debug, Default)]
pub(crate) struct Element {
    pub path: String,
    pub attributes: Vec<(String, String)>,
    pub text: String,
}

/// A parsed document: its elements in document order.
pub(crate) struct Document<'a> {
    pub file: &'a str,
    pub elements: Vec<Element>,
}

impl<'a> Document<'a> {
    /// Reads every element of `text`; a malformed document is an error at the line where reading stopped.
    pub fn parse(file: &'a str, text: &str) -> Result<Self, ParseError> {
        let mut reader = Reader::from_str(text);
        let mut elements: Vec<Element> = Vec::new();
        let mut open: Vec<usize> = Vec::new();
        let line_at = |pos: u64| {
            let end = usize::try_from(pos).unwrap_or(usize::MAX).min(text.len());
            1 + text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() as u64
        };
        let malformed = |pos: u64, what: String| ParseError::at_line(file, line_at(pos), "", "", what);
        loop {
            let event = reader
                .read_event()
                .map_err(|e| malformed(reader.buffer_position(), format!("well-formed XML ({e})")))?;
            match event {
                Event::Start(ref e) | Event::Empty(ref e) => {
                    let is_empty = matches!(event, Event::Empty(_));
                    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    let path = match open.last() {
                        Some(&parent) => format!("{}/{name}", elements[parent].path),
                        None => name,
                    };
                    let mut attributes = Vec::new();
                    for attribute in e.attributes() {
                        let attribute = attribute.map_err(|err| {
                            malformed(reader.buffer_position(), format!("well-formed XML attributes ({err})"))
                        })?;
                        let key = String::from_utf8_lossy(attribute.key.as_ref()).into_owned();
                        let value = attribute.unescape_value().map_err(|err| {
                            malformed(
                                reader.buffer_position(),
                                format!("a well-formed attribute value ({err})"),
                            )
                        })?;
                        attributes.push((key, value.into_owned()));
                    }
                    elements.push(Element {
                        path,
                        attributes,
                        text: String::new(),
                    });
                    if !is_empty {
                        open.push(elements.len() - 1);
                    }
                }
                Event::End(_) => {
                    open.pop();
                }
                Event::Text(t) => {
                    if let Some(&current) = open.last() {
                        let decoded = t.decode().map_err(|err| {
                            malformed(reader.buffer_position(), format!("text in a known encoding ({err})"))
                        })?;
                        elements[current].text.push_str(&decoded);
                    }
                }
                Event::CData(t) => {
                    if let Some(&current) = open.last() {
                        elements[current].text.push_str(&String::from_utf8_lossy(&t));
                    }
                }
                Event::Eof => break,
                _ => {}
            }
        }
        Ok(Document { file, elements })
    }

    /// The first element at `path`, or an error naming the missing element.
    pub fn element(&self, path: &str) -> Result<&Element, ParseError> {
        self.elements
            .iter()
            .find(|e| e.path == path)
            .ok_or_else(|| ParseError::at_path(self.file, path, "", "", "this element"))
    }

    /// A finite number from attribute `name` of the element at `path`.
    pub fn attribute_number(&self, path: &str, name: &str) -> Result<f64, ParseError> {
        let element = self.element(path)?;
        let value = element
            .attributes
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
            .ok_or_else(|| ParseError::at_path(self.file, path, name, "", "this attribute"))?;
        finite(value).ok_or_else(|| ParseError::at_path(self.file, path, name, value, "a finite number"))
    }

    /// The whitespace-separated finite numbers in the text of the element at `path`; exactly `count` of them.
    pub fn text_numbers(&self, path: &str, count: usize) -> Result<Vec<f64>, ParseError> {
        let element = self.element(path)?;
        let numbers: Vec<f64> = element
            .text
            .split_whitespace()
            .map(|word| finite(word).ok_or_else(|| ParseError::at_path(self.file, path, "", word, "a finite number")))
            .collect::<Result<_, _>>()?;
        if numbers.len() != count {
            return Err(ParseError::at_path(
                self.file,
                path,
                "",
                element.text.trim(),
                format!("{count} numbers, found {}", numbers.len()),
            ));
        }
        Ok(numbers)
    }
}

/// A finite number, or `None` (NaN and the infinities are rejected like text that is not a number).
pub(crate) fn finite(word: &str) -> Option<f64> {
    word.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elements_have_paths_attributes_and_text() {
        let doc = Document::parse(
            "a.xml",
            r#"<?xml version="1.0"?><a><b x="1.5"/><c> 1 2
            3 </c><c>9</c></a>"#,
        )
        .unwrap();
        assert_eq!(doc.attribute_number("a/b", "x").unwrap(), 1.5);
        assert_eq!(doc.text_numbers("a/c", 3).unwrap(), vec![1.0, 2.0, 3.0]);
        let e = doc.text_numbers("a/c", 2).unwrap_err();
        assert!(e.to_string().contains("expected 2 numbers, found 3"), "{e}");
        let e = doc.attribute_number("a/b", "y").unwrap_err();
        assert_eq!(e.to_string(), r#"a.xml: a/b: y: "": expected this attribute"#);
        assert!(Document::parse("bad.xml", "<a>\n<b></a>").is_err());
    }

    #[test]
    fn non_finite_numbers_are_rejected() {
        let doc = Document::parse("a.xml", r#"<a x="NaN" y="inf"/>"#).unwrap();
        assert!(doc.attribute_number("a", "x").is_err());
        assert!(doc.attribute_number("a", "y").is_err());
    }
}
