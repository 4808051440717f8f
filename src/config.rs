//! Stage parameters: defaults, then an optional TOML config file, then command-line flags, in that order.
//!
//! Every parameter struct is plain serde with `deny_unknown_fields`; the layers are merged as JSON values and
//! the result is decoded once, so a wrong key or value is reported with its path and the file it came from.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: not valid TOML: {message}")]
    Syntax { file: String, message: String },
    #[error("{source_name}: parameter {key}: {message}")]
    Invalid {
        source_name: String,
        key: String,
        message: String,
    },
}

/// Resolves parameters of type `P`. `file` is the config file's name (for errors) and text; `flags` is a JSON
/// object of the flags that were given (absent flags are left out, so they do not override).
pub fn resolve<P>(file: Option<(&str, &str)>, flags: Value) -> Result<P, ConfigError>
where
    P: Serialize + DeserializeOwned + Default,
{
    resolve_over(&P::default(), file, flags)
}

/// As [`resolve`], with `base` in place of the defaults (a preset).
pub fn resolve_over<P>(base: &P, file: Option<(&str, &str)>, flags: Value) -> Result<P, ConfigError>
where
    P: Serialize + DeserializeOwned,
{
    let mut merged = serde_json::to_value(base).expect("defaults serialise");
    if let Some((name, text)) = file {
        let table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: name.to_string(),
            message: e.to_string(),
        })?;
        let layer = serde_json::to_value(table).expect("TOML values are JSON values");
        // Decode the file's layer on its own first, so that its mistakes are blamed on the file.
        merge(&mut merged, layer);
        decode::<P>(&merged, name)?;
    }
    merge(&mut merged, flags);
    decode(&merged, "command line")
}

fn decode<P: DeserializeOwned>(value: &Value, source_name: &str) -> Result<P, ConfigError> {
    serde_path_to_error::deserialize(value.clone()).map_err(|e| ConfigError::Invalid {
        source_name: source_name.to_string(),
        key: e.path().to_string(),
        message: e.into_inner().to_string(),
    })
}

/// Overlays `layer` on `base`: objects merge key by key, null (nothing given) leaves `base`, anything else
/// replaces.
fn merge(base: &mut Value, layer: Value) {
    match (base, layer) {
        (_, Value::Null) => {}
        (Value::Object(b), Value::Object(l)) => {
            for (k, v) in l {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// A JSON object of the flags that were given: `flags!{"seed" => args.seed, ...}` with `Option` values.
#[macro_export]
macro_rules! flags {
    ($($key:literal => $value:expr),* $(,)?) => {{
        let mut map = serde_json::Map::new();
        $(if let Some(v) = &$value {
            map.insert($key.to_string(), serde_json::to_value(v).expect("flag values serialise"));
        })*
        serde_json::Value::Object(map)
    }};
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct Params {
        seed: u64,
        duration_s: f64,
        noise: Noise,
    }
    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct Noise {
        sigma_px: f64,
        rate_hz: f64,
    }
    impl Default for Params {
        fn default() -> Self {
            Params {
                seed: 1,
                duration_s: 10.0,
                noise: Noise::default(),
            }
        }
    }
    impl Default for Noise {
        fn default() -> Self {
            Noise {
                sigma_px: 1.0,
                rate_hz: 5.0,
            }
        }
    }

    #[test]
    fn layers_apply_in_order() {
        let file = "duration_s = 20.0\n[noise]\nsigma_px = 2.5\n";
        let seed: Option<u64> = Some(9);
        let p: Params = resolve(Some(("a.toml", file)), crate::flags! {"seed" => seed}).unwrap();
        assert_eq!(
            p,
            Params {
                seed: 9,
                duration_s: 20.0,
                noise: Noise {
                    sigma_px: 2.5,
                    rate_hz: 5.0
                }
            }
        );
        let none: Option<u64> = None;
        let p: Params = resolve(None, crate::flags! {"seed" => none}).unwrap();
        assert_eq!(p, Params::default());
    }

    #[test]
    fn errors_name_the_file_and_key() {
        let e = resolve::<Params>(Some(("a.toml", "[noise]\nsigma = 2.5\n")), Value::Null).unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("a.toml: parameter noise"), "{text}");
        assert!(text.contains("unknown field `sigma`"), "{text}");
        let e = resolve::<Params>(Some(("a.toml", "duration_s = \"long\"\n")), Value::Null).unwrap_err();
        assert!(e.to_string().contains("duration_s"), "{e}");
        let e = resolve::<Params>(Some(("a.toml", "duration_s = \n")), Value::Null).unwrap_err();
        assert!(matches!(e, ConfigError::Syntax { .. }), "{e}");
    }
}
