//! The fast decoders of `argus.Detection` messages: into the tracker's [`CompactDetection`], and into the
//! [`LabelledDetection`] that ground truth reads (`eval`, `export`; its histogram checked, not parsed). Each
//! is a borrowed parse of argus's own layout, serde's borrowed form where that does not apply (the tracker's),
//! and decoding a whole [`Detection`] last, so that it takes and refuses exactly what decoding a `Detection`
//! does. `argus tracklets` hands the first every message of `/scene/detections` chunk-parallel.

use crate::scene::{BoxPx, Detection, LabelledDetection};
use crate::tracklets::{self, CompactDetection, HISTOGRAM_BINS};
use std::collections::HashMap;

/// Decodes one `argus.Detection` message. It refuses what decoding a [`Detection`] refuses (same fields,
/// types, required fields, no unknown ones), and where its borrowed form cannot take a message (a string
/// with escapes) or refuses it, the message is decoded as a `Detection`: the same record, or the same error.
pub fn decode_compact(data: &[u8], cameras: &HashMap<&str, usize>) -> Result<CompactDetection, (String, String)> {
    if let Some(d) = fast::detection(data, cameras) {
        return Ok(d);
    }
    match serde_json::from_slice::<DetectionFields<'_>>(data) {
        Ok(f) => Ok(CompactDetection {
            t_ns: f.t_ns,
            frame: f.frame,
            camera: tracklets::camera_ref(f.camera_id, cameras),
            box_in_image: f.box_in_image,
            class: f.class.map(|c| c.as_bytes().into()),
            size_m: f.size_m,
            hsv_histogram: f.hsv_histogram.0,
            point_in_world_m: f.point_in_world_m,
        }),
        Err(_) => crate::log::reader::decode::<Detection>(data).map(|d| CompactDetection::of(&d, cameras)),
    }
}

/// Decodes one `argus.Detection` message into what ground truth needs of it. It refuses what decoding a
/// [`Detection`] refuses: the fast form takes only messages that decoding one takes (its histogram's numbers
/// checked against JSON's grammar, without an exponent and short enough to be finite), and any other message
/// is decoded as a `Detection`.
pub fn decode_labelled(data: &[u8]) -> Result<LabelledDetection, (String, String)> {
    if let Some(d) = fast::labelled(data) {
        return Ok(d);
    }
    crate::log::reader::decode::<Detection>(data).map(|d| LabelledDetection::of(&d))
}

/// The common case of [`decode_compact`]: a message exactly as argus writes an `argus.Detection` (serde's
/// field order, no spaces, absent optional fields left out, strings without escapes). Anything else gives
/// `None` and goes to serde. Numbers follow JSON's grammar and are rounded correctly (an exact division
/// where the decimal has at most 15 digits and 22 decimals, as serde_json's fast path, else the standard
/// library's parser), so they have the bits serde_json gives them.
mod fast {
    use crate::scene::{BoxPx, LabelledDetection};
    use crate::tracklets::{self, CompactDetection, HISTOGRAM_BINS};
    use std::collections::HashMap;

    struct Cursor<'a> {
        bytes: &'a [u8],
    }

    impl<'a> Cursor<'a> {
        fn eat(&mut self, expected: &[u8]) -> Option<()> {
            self.bytes = self.bytes.strip_prefix(expected)?;
            Some(())
        }

        /// Eats `expected` if it comes next.
        fn eat_if(&mut self, expected: &[u8]) -> bool {
            self.eat(expected).is_some()
        }

        fn digits(&mut self) -> &'a [u8] {
            let n = self.bytes.iter().take_while(|b| b.is_ascii_digit()).count();
            let (d, rest) = self.bytes.split_at(n);
            self.bytes = rest;
            d
        }

        /// An unsigned integer without fraction or exponent (what serde_json takes for a u64).
        fn u64(&mut self) -> Option<u64> {
            let d = self.digits();
            if d.is_empty() || (d.len() > 1 && d[0] == b'0') || matches!(self.bytes.first(), Some(b'.' | b'e' | b'E')) {
                return None;
            }
            d.iter()
                .try_fold(0u64, |v, &c| v.checked_mul(10)?.checked_add(u64::from(c - b'0')))
        }

        /// A JSON number as an f64, correctly rounded; `None` when out of range.
        fn f64(&mut self) -> Option<f64> {
            let start = self.bytes;
            let negative = self.eat_if(b"-");
            let int = self.digits();
            if int.is_empty() || (int.len() > 1 && int[0] == b'0') {
                return None;
            }
            let frac = if self.eat_if(b".") {
                let f = self.digits();
                if f.is_empty() {
                    return None;
                }
                f
            } else {
                &[]
            };
            let exponent = matches!(self.bytes.first(), Some(b'e' | b'E'));
            if exponent {
                self.bytes = &self.bytes[1..];
                if !self.eat_if(b"+") {
                    self.eat_if(b"-");
                }
                if self.digits().is_empty() {
                    return None;
                }
            }
            let text = &start[..start.len() - self.bytes.len()];
            let v = match (!exponent)
                .then(|| crate::parse::short_decimal(negative, int, frac))
                .flatten()
            {
                Some(v) => v,
                None => std::str::from_utf8(text).ok()?.parse::<f64>().ok()?,
            };
            v.is_finite().then_some(v)
        }

        /// A string without escapes or control characters, then its closing quote.
        fn str(&mut self) -> Option<&'a str> {
            let n = self.bytes.iter().position(|&b| b == b'"' || b == b'\\' || b < 0x20)?;
            if self.bytes[n] != b'"' {
                return None;
            }
            let s = std::str::from_utf8(&self.bytes[..n]).ok()?;
            self.bytes = &self.bytes[n + 1..];
            Some(s)
        }

        /// `N` numbers and the closing bracket (the opening one eaten).
        fn array<const N: usize>(&mut self) -> Option<[f64; N]> {
            let mut out = [0.0; N];
            for (k, v) in out.iter_mut().enumerate() {
                if k > 0 {
                    self.eat(b",")?;
                }
                *v = self.f64()?;
            }
            self.eat(b"]")?;
            Some(out)
        }

        /// Numbers to the closing bracket (the opening one eaten), kept when there are exactly N.
        fn histogram<const N: usize>(&mut self) -> Option<Option<[f64; N]>> {
            let mut out = [0.0; N];
            let mut n = 0;
            if !self.eat_if(b"]") {
                loop {
                    let v = self.f64()?;
                    if let Some(slot) = out.get_mut(n) {
                        *slot = v;
                    }
                    n += 1;
                    if self.eat_if(b"]") {
                        break;
                    }
                    self.eat(b",")?;
                }
            }
            Some((n == N).then_some(out))
        }

        /// Numbers to the closing bracket (the opening one eaten), checked against JSON's grammar and not
        /// converted: `None` for anything else, and for a number with an exponent or more than 300 digits
        /// before its point (one that might not be finite), which the caller decodes the slow way.
        fn plain_numbers(&mut self) -> Option<()> {
            if self.eat_if(b"]") {
                return Some(());
            }
            loop {
                self.eat_if(b"-");
                let int = self.digits();
                if int.is_empty() || (int.len() > 1 && int[0] == b'0') || int.len() > 300 {
                    return None;
                }
                if self.eat_if(b".") && self.digits().is_empty() {
                    return None;
                }
                if self.eat_if(b"]") {
                    return Some(());
                }
                self.eat(b",")?;
            }
        }
    }

    /// How a histogram is read.
    #[derive(Clone, Copy, PartialEq)]
    enum Bins {
        /// Its numbers, when there are exactly [`HISTOGRAM_BINS`].
        Parse,
        /// Its numbers checked, not converted.
        Check,
    }

    /// The fields of a message in argus's own layout, strings borrowed.
    struct Fields<'a> {
        t_ns: u64,
        frame: u64,
        camera_id: &'a str,
        track_id: Option<u64>,
        box_in_image: BoxPx,
        class: Option<&'a str>,
        size_m: Option<[f64; 3]>,
        hsv_histogram: Option<[f64; HISTOGRAM_BINS]>,
        point_in_world_m: Option<[f64; 2]>,
    }

    fn fields(data: &[u8], bins: Bins) -> Option<Fields<'_>> {
        let mut c = Cursor { bytes: data };
        c.eat(b"{\"t_ns\":")?;
        let t_ns = c.u64()?;
        c.eat(b",\"frame\":")?;
        let frame = c.u64()?;
        c.eat(b",\"camera_id\":\"")?;
        let camera_id = c.str()?;
        let track_id = if c.eat_if(b",\"track_id\":") {
            Some(c.u64()?)
        } else {
            None
        };
        c.eat(b",\"box_in_image\":{\"left_px\":")?;
        let left_px = c.f64()?;
        c.eat(b",\"top_px\":")?;
        let top_px = c.f64()?;
        c.eat(b",\"width_px\":")?;
        let width_px = c.f64()?;
        c.eat(b",\"height_px\":")?;
        let height_px = c.f64()?;
        c.eat(b"},\"score\":")?;
        c.f64()?;
        let class = if c.eat_if(b",\"class\":\"") {
            Some(c.str()?)
        } else {
            None
        };
        let size_m = if c.eat_if(b",\"size_m\":[") {
            Some(c.array::<3>()?)
        } else {
            None
        };
        let hsv_histogram = match (c.eat_if(b",\"hsv_histogram\":["), bins) {
            (false, _) => None,
            (true, Bins::Parse) => c.histogram::<HISTOGRAM_BINS>()?,
            (true, Bins::Check) => {
                c.plain_numbers()?;
                None
            }
        };
        let point_in_world_m = if c.eat_if(b",\"point_in_world_m\":[") {
            Some(c.array::<2>()?)
        } else {
            None
        };
        c.eat(b"}")?;
        if !c.bytes.is_empty() {
            return None;
        }
        Some(Fields {
            t_ns,
            frame,
            camera_id,
            track_id,
            box_in_image: BoxPx {
                left_px,
                top_px,
                width_px,
                height_px,
            },
            class,
            size_m,
            hsv_histogram,
            point_in_world_m,
        })
    }

    pub fn detection(data: &[u8], cameras: &HashMap<&str, usize>) -> Option<CompactDetection> {
        let f = fields(data, Bins::Parse)?;
        Some(CompactDetection {
            t_ns: f.t_ns,
            frame: f.frame,
            camera: tracklets::camera_ref(f.camera_id, cameras),
            box_in_image: f.box_in_image,
            class: f.class.map(|c| c.as_bytes().into()),
            size_m: f.size_m,
            hsv_histogram: f.hsv_histogram,
            point_in_world_m: f.point_in_world_m,
        })
    }

    pub fn labelled(data: &[u8]) -> Option<LabelledDetection> {
        let f = fields(data, Bins::Check)?;
        Some(LabelledDetection {
            t_ns: f.t_ns,
            camera_id: f.camera_id.to_string(),
            track_id: f.track_id,
            box_in_image: f.box_in_image,
            point_in_world_m: f.point_in_world_m,
        })
    }
}

/// The fields of an `argus.Detection` message (see [`Detection`]), its strings borrowed from the bytes.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectionFields<'a> {
    t_ns: u64,
    frame: u64,
    camera_id: &'a str,
    /// Checked, not used (the tracker never reads source track ids).
    #[serde(default, rename = "track_id")]
    _track_id: Option<u64>,
    box_in_image: BoxPx,
    /// Checked, not used.
    #[serde(rename = "score")]
    _score: f64,
    #[serde(default)]
    class: Option<&'a str>,
    #[serde(default)]
    size_m: Option<[f64; 3]>,
    #[serde(default)]
    hsv_histogram: Histogram,
    #[serde(default)]
    point_in_world_m: Option<[f64; 2]>,
}

/// A JSON array of numbers, kept when it has the tracker's [`HISTOGRAM_BINS`] bins (as `Detection`'s
/// `Vec<f64>` accepts any length; the tracker ignores other lengths).
#[derive(Default)]
struct Histogram(Option<[f64; HISTOGRAM_BINS]>);

impl<'de> serde::Deserialize<'de> for Histogram {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Bins;
        impl<'de> serde::de::Visitor<'de> for Bins {
            type Value = Histogram;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Histogram, A::Error> {
                let mut bins = [0.0; HISTOGRAM_BINS];
                let mut n = 0;
                while let Some(v) = seq.next_element::<f64>()? {
                    if let Some(b) = bins.get_mut(n) {
                        *b = v;
                    }
                    n += 1;
                }
                Ok(Histogram((n == HISTOGRAM_BINS).then_some(bins)))
            }
        }
        deserializer.deserialize_seq(Bins)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::Record;
    use crate::scene::Camera;

    /// Guards the borrowed decoder: it takes and refuses exactly what decoding a `Detection` does.
    #[test]
    fn compact_decoding_agrees_with_decoding_a_detection() {
        let cameras = vec![Camera {
            camera_id: "cam_3".into(),
            image_width_px: 1920,
            image_height_px: 1080,
            frame_rate_hz: 6.0,
            model: None,
        }];
        let index = tracklets::camera_index(&cameras);
        let mut messages: Vec<String> = Detection::examples()
            .iter()
            .map(|d| serde_json::to_string(d).unwrap())
            .collect();
        let full = messages[1].clone();
        for (from, to) in [
            ("\"cam_3\"", "\"cam\\u005f3\""),
            ("\"sedan\"", "\"se\\\"dan\""),
            ("\"sedan\"", "null"),
            ("[0.125,", "[0.125,0.5,"),
            ("[0.125,", "[\"x\","),
            ("\"score\":0.87", "\"score\":\"high\""),
            ("\"score\":0.87,", ""),
            ("\"score\":0.87", "\"score\":0.87,\"extra\":1"),
            ("\"score\":0.87", "\"score\":0.87,\"score\":0.5"),
            ("\"frame\":9", "\"frame\":9,\"track_id\":-1"),
            ("\"frame\":9", "\"frame\":-9"),
            ("\"left_px\"", "\"lefty_px\""),
            ("\"size_m\":[4.6,1.8,1.5]", "\"size_m\":[4.6,1.8]"),
            ("\"size_m\":[4.6,1.8,1.5]", "\"size_m\":null"),
            ("\"hsv_histogram\":[", "\"hsv_histogram\":null,\"h\":["),
            ("{", "{\"t_ns\":1e400,"),
        ] {
            assert!(full.contains(from), "{from} not in {full}");
            messages.push(full.replacen(from, to, 1));
        }
        // Numbers in every form JSON allows, near the fast path's limits and past them.
        for number in [
            "1e2",
            "-0.0",
            "-0",
            "0",
            "1E+2",
            "2.5e-3",
            "0.30000000000000004",
            "123456789012345",
            "1234567890123456",
            "12345678901234567890123",
            "1.7976931348623157e308",
            "5e-324",
            "1e-400",
            "0.1e1",
            "00.5",
            "1.",
            ".5",
            "-",
            "+1",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "9007199254740993",
        ] {
            assert!(full.contains("\"left_px\":499.2") && full.contains("\"t_ns\":1500000000"));
            messages.push(full.replacen("\"left_px\":499.2", &format!("\"left_px\":{number}"), 1));
            messages.push(full.replacen("\"t_ns\":1500000000", &format!("\"t_ns\":{number}"), 1));
            // The histogram, which the labelled decoder checks without converting.
            messages.push(full.replacen("[0.125,", &format!("[{number},"), 1));
        }
        messages.push(full.replacen("[0.125,", &format!("[1{},", "0".repeat(400)), 1));
        messages.push(full.replacen("[0.125,", "[],\"x\":[", 1));
        messages.push(full.replacen("{", "{ ", 1));
        messages.push(format!("{full} "));
        messages.push(full.replace("cam_3", "cam_9"));
        messages.push(full[..full.len() - 1].to_string());
        messages.push(format!("{full} x"));
        let mut refused = 0;
        for m in &messages {
            let compact = decode_compact(m.as_bytes(), &index);
            let reference =
                crate::log::reader::decode::<Detection>(m.as_bytes()).map(|d| CompactDetection::of(&d, &index));
            assert_eq!(compact, reference, "{m}");
            let labelled = decode_labelled(m.as_bytes());
            let reference = crate::log::reader::decode::<Detection>(m.as_bytes()).map(|d| LabelledDetection::of(&d));
            assert_eq!(labelled, reference, "{m}");
            refused += usize::from(reference.is_err());
        }
        assert!(
            fast::labelled(full.as_bytes()).is_some(),
            "argus's own layout takes the fast path"
        );
        assert!(refused >= 10, "{refused} of {} refused", messages.len());
    }
}
