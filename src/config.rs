//! Stage parameters: defaults, then an optional TOML config file, then command-line flags, in that order.
//!
//! Every parameter struct is plain serde with `deny_unknown_fields`; the layers are merged as JSON values and
//! the result is decoded once, so a wrong key or value is reported with its path and the file it came from.
//! NaN and infinity are refused where they enter (a flag, a TOML key): JSON has no such numbers, and the null
//! they would become means "not given", which would let the default through.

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
    #[error("{source_name}: {key}: {value} is not a finite number; expected a finite value")]
    NotFinite {
        source_name: String,
        key: String,
        value: String,
    },
}

/// A flag's value as JSON for [`resolve`] (see [`flags!`](crate::flags)); NaN or infinity anywhere in it is
/// an error naming the flag (`key` with dashes).
pub fn flag_value<T: Serialize + std::fmt::Debug>(key: &str, value: &T) -> Result<Value, ConfigError> {
    if let Err(path) = crate::log::finite::check(value) {
        let flag = format!("--{}", key.replace('_', "-"));
        return Err(ConfigError::NotFinite {
            source_name: "command line".into(),
            key: if path.is_empty() {
                flag
            } else {
                format!("{flag} (at {path})")
            },
            value: format!("{value:?}"),
        });
    }
    Ok(serde_json::to_value(value).expect("flag values serialise"))
}

/// The first NaN or infinity in a TOML layer, as an error naming its dotted key.
fn check_finite_toml(file: &str, table: &toml::Table, prefix: &str) -> Result<(), ConfigError> {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        check_finite_toml_value(file, v, &key)?;
    }
    Ok(())
}

fn check_finite_toml_value(file: &str, value: &toml::Value, key: &str) -> Result<(), ConfigError> {
    match value {
        toml::Value::Float(f) if !f.is_finite() => Err(ConfigError::NotFinite {
            source_name: file.to_string(),
            key: format!("parameter {key}"),
            value: f.to_string(),
        }),
        toml::Value::Table(t) => check_finite_toml(file, t, key),
        toml::Value::Array(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, item)| check_finite_toml_value(file, item, &format!("{key}[{i}]"))),
        _ => Ok(()),
    }
}

/// Resolves parameters of type `P`. `file` is the config file's name (for errors) and text; `flags` is a JSON
/// object of the flags that were given (absent flags are left out, so they do not override).
pub fn resolve<P>(file: Option<(&str, &str)>, flags: Value) -> Result<P, ConfigError>
where
    P: Serialize + DeserializeOwned + Default,
{
    resolve_over(&P::default(), file.as_slice(), flags)
}

/// As [`resolve`] with `base` in place of the defaults (a preset) and several TOML layers, each over the
/// ones before it (a named protocol, then the user's file).
pub fn resolve_over<P>(base: &P, files: &[(&str, &str)], flags: Value) -> Result<P, ConfigError>
where
    P: Serialize + DeserializeOwned,
{
    let mut merged = serde_json::to_value(base).expect("defaults serialise");
    for &(name, text) in files {
        let table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: name.to_string(),
            message: e.to_string(),
        })?;
        check_finite_toml(name, &table, "")?;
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

/// A JSON object of the flags that were given: `flags!{"seed" => args.seed, ...}?` with `Option` values;
/// an error names a flag given NaN or infinity.
#[macro_export]
macro_rules! flags {
    ($($key:literal => $value:expr),* $(,)?) => {{
        let mut map = serde_json::Map::new();
        let mut result = Ok(());
        $(if let (Ok(()), Some(v)) = (&result, &$value) {
            match $crate::config::flag_value($key, v) {
                Ok(value) => {
                    map.insert($key.to_string(), value);
                }
                Err(e) => result = Err(e),
            }
        })*
        result.map(|()| serde_json::Value::Object(map))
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
        let p: Params = resolve(Some(("a.toml", file)), crate::flags! {"seed" => seed}.unwrap()).unwrap();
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
        let p: Params = resolve(None, crate::flags! {"seed" => none}.unwrap()).unwrap();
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

    /// Guards against NaN becoming null, which the merge took for "not given" and replaced by the default.
    #[test]
    fn nan_and_infinity_are_errors_naming_the_flag_or_key() {
        let e = resolve::<Params>(Some(("a.toml", "duration_s = nan\n")), Value::Null).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.toml: parameter duration_s: NaN is not a finite number; expected a finite value"
        );
        let e = resolve::<Params>(Some(("a.toml", "[noise]\nsigma_px = -inf\n")), Value::Null).unwrap_err();
        assert!(e.to_string().contains("parameter noise.sigma_px: -inf"), "{e}");
        let sigma: Option<f64> = Some(f64::INFINITY);
        let e = crate::flags! {"sigma_px" => sigma}.unwrap_err();
        assert_eq!(
            e.to_string(),
            "command line: --sigma-px: inf is not a finite number; expected a finite value"
        );
    }
}
