//! Fields of a JSON message found in its bytes, without decoding it: what `argus split` routes a message by
//! (its `camera_id`) and `argus merge` splices scene updates with, so that neither pays a full decode and
//! re-encode per message. The bytes found are the message's own, so what is copied stays byte for byte what
//! the stage wrote.
//!
//! The scan follows JSON's grammar far enough to skip values (strings with their escapes, nested objects and
//! arrays, scalars); it does not check numbers or literals, which the file's writer did. Anything it cannot
//! follow is an error with the byte offset, never a guess.

/// The message is not the JSON this scan expects; `at` is the byte offset where it stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotJson {
    pub at: usize,
    pub expected: &'static str,
}

impl std::fmt::Display for NotJson {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "not JSON at byte {}: expected {}", self.at, self.expected)
    }
}

struct Scan<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Scan<'a> {
    fn fail<T>(&self, expected: &'static str) -> Result<T, NotJson> {
        Err(NotJson { at: self.at, expected })
    }

    fn space(&mut self) {
        while self
            .bytes
            .get(self.at)
            .is_some_and(|b| matches!(b, b' ' | b'\t' | b'\n' | b'\r'))
        {
            self.at += 1;
        }
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    fn eat(&mut self, b: u8, expected: &'static str) -> Result<(), NotJson> {
        self.space();
        if self.peek() != Some(b) {
            return self.fail(expected);
        }
        self.at += 1;
        Ok(())
    }

    /// A string (at its opening quote): its bytes with the quotes.
    fn string(&mut self) -> Result<&'a [u8], NotJson> {
        let start = self.at;
        self.at += 1;
        loop {
            match self.peek() {
                Some(b'"') => {
                    self.at += 1;
                    return Ok(&self.bytes[start..self.at]);
                }
                Some(b'\\') => self.at += 2,
                Some(_) => self.at += 1,
                None => return self.fail("the end of a string"),
            }
        }
    }

    /// Any value: its bytes.
    fn value(&mut self) -> Result<&'a [u8], NotJson> {
        self.space();
        let start = self.at;
        match self.peek() {
            Some(b'"') => {
                self.string()?;
            }
            Some(b'{' | b'[') => {
                let mut depth = 0usize;
                loop {
                    match self.peek() {
                        Some(b'"') => {
                            self.string()?;
                            continue;
                        }
                        Some(b'{' | b'[') => depth += 1,
                        Some(b'}' | b']') => {
                            depth -= 1;
                            if depth == 0 {
                                self.at += 1;
                                break;
                            }
                        }
                        Some(_) => {}
                        None => return self.fail("the end of an object or array"),
                    }
                    self.at += 1;
                }
            }
            Some(_) => {
                while self
                    .peek()
                    .is_some_and(|b| !matches!(b, b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r'))
                {
                    self.at += 1;
                }
                if self.at == start {
                    return self.fail("a value");
                }
            }
            None => return self.fail("a value"),
        }
        Ok(&self.bytes[start..self.at])
    }
}

/// The top-level fields of the JSON object `object` in order: each key's bytes (with quotes, as written) and
/// its value's bytes.
fn fields<'a>(object: &'a [u8], mut each: impl FnMut(&'a [u8], &'a [u8]) -> bool) -> Result<(), NotJson> {
    let mut s = Scan { bytes: object, at: 0 };
    s.eat(b'{', "an object")?;
    s.space();
    if s.peek() == Some(b'}') {
        return Ok(());
    }
    loop {
        s.space();
        if s.peek() != Some(b'"') {
            return s.fail("a key");
        }
        let key = s.string()?;
        s.eat(b':', "':'")?;
        let value = s.value()?;
        if !each(key, value) {
            return Ok(());
        }
        s.space();
        match s.peek() {
            Some(b',') => s.at += 1,
            Some(b'}') => return Ok(()),
            _ => return s.fail("',' or '}'"),
        }
    }
}

/// The bytes of the value of top-level key `key` in the JSON object `object` (the first, if written twice),
/// or `None` when the object has no such key. A key written with escapes is decoded before it is compared.
pub fn field<'a>(object: &'a [u8], key: &str) -> Result<Option<&'a [u8]>, NotJson> {
    let mut found = None;
    fields(object, |k, v| {
        let k = &k[1..k.len() - 1];
        let same = if k.contains(&b'\\') {
            serde_json::from_slice::<String>(&[b"\"", k, b"\""].concat()).is_ok_and(|k| k == key)
        } else {
            k == key.as_bytes()
        };
        if same {
            found = Some(v);
        }
        !same
    })?;
    Ok(found)
}

/// The string a value's bytes hold (`None` for `null`); escapes are decoded, so it borrows only when there
/// are none.
pub fn string(value: &[u8]) -> Result<Option<std::borrow::Cow<'_, str>>, NotJson> {
    let not_string = NotJson {
        at: 0,
        expected: "a string or null",
    };
    match value {
        b"null" => Ok(None),
        [b'"', inner @ .., b'"'] if !inner.contains(&b'\\') => std::str::from_utf8(inner)
            .map(|s| Some(s.into()))
            .map_err(|_| not_string),
        [b'"', ..] => serde_json::from_slice::<String>(value)
            .map(|s| Some(s.into()))
            .map_err(|_| not_string),
        _ => Err(not_string),
    }
}

/// The elements of the JSON array whose bytes are `array`, each as its bytes.
pub fn elements(array: &[u8]) -> Result<Vec<&[u8]>, NotJson> {
    let mut s = Scan { bytes: array, at: 0 };
    s.eat(b'[', "an array")?;
    let mut out = Vec::new();
    s.space();
    if s.peek() == Some(b']') {
        return Ok(out);
    }
    loop {
        out.push(s.value()?);
        s.space();
        match s.peek() {
            Some(b',') => s.at += 1,
            Some(b']') => return Ok(out),
            _ => return s.fail("',' or ']'"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_is_found_past_nested_values_and_strings_that_look_like_keys() {
        let m =
            br#"{"a":{"camera_id":"inner","b":[1,{"c":"]}"}]},"s":"x\"camera_id\":\"no","camera_id":"cam_2","z":null}"#;
        assert_eq!(field(m, "camera_id").unwrap(), Some(&b"\"cam_2\""[..]));
        assert_eq!(field(m, "z").unwrap(), Some(&b"null"[..]));
        assert_eq!(field(m, "missing").unwrap(), None);
        assert_eq!(field(b" { } ", "a").unwrap(), None);
        // Whitespace anywhere JSON allows it, numbers, literals.
        let spaced = b"{ \"n\" : -1.5e3 , \"t\" : true , \"camera_id\" : \"c\" }";
        assert_eq!(field(spaced, "n").unwrap(), Some(&b"-1.5e3"[..]));
        assert_eq!(field(spaced, "camera_id").unwrap(), Some(&b"\"c\""[..]));
    }

    #[test]
    fn escaped_keys_and_strings_decode_as_serde_reads_them() {
        let m = br#"{"camera\u005fid":"cam\u00e9\"1"}"#;
        let v = field(m, "camera_id").unwrap().unwrap();
        assert_eq!(string(v).unwrap().as_deref(), Some("cam\u{e9}\"1"));
        assert_eq!(string(b"null").unwrap(), None);
        assert!(string(b"12").is_err());
    }

    #[test]
    fn elements_are_the_bytes_of_each_value() {
        let a = br#"[ {"id":"a,]"} ,[1,2],"s",3 ]"#;
        let e = elements(a).unwrap();
        assert_eq!(e, [&br#"{"id":"a,]"}"#[..], b"[1,2]", b"\"s\"", b"3"]);
        assert!(elements(b"[]").unwrap().is_empty());
    }

    #[test]
    fn what_is_not_json_fails_with_its_offset_never_a_guess() {
        for bad in [
            &b""[..],
            b"[1]",
            b"{\"a\"",
            b"{\"a\":\"open",
            b"{\"a\":{\"b\":1}",
            b"{\"a\":1 \"b\":2}",
            b"{a:1}",
        ] {
            assert!(field(bad, "b").is_err(), "{:?}", String::from_utf8_lossy(bad));
        }
        assert_eq!(
            field(b"{\"a\":1 x", "b").unwrap_err(),
            NotJson {
                at: 7,
                expected: "',' or '}'"
            }
        );
        assert!(elements(b"[1,").is_err());
    }
}
