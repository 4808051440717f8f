//! Checks every message of a file against the JSON Schema embedded for its channel: [`validate`] the whole
//! file, or a [`Validator`] fed the messages one by one by a caller that counts them (`argus validate`'s
//! progress).

use crate::log::error::LogError;
use crate::log::reader::{LogReader, RawMessage};
use std::collections::BTreeMap;

/// One message that failed, with the first schema errors found in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Invalid {
    pub topic: String,
    /// Index of the message on its topic, in log-time order.
    pub index: u64,
    pub log_time_ns: u64,
    /// (JSON path in the message, what is wrong).
    pub errors: Vec<(String, String)>,
}

/// What [`validate`] found.
#[derive(Clone, Debug, Default)]
pub struct Validation {
    pub checked: u64,
    /// Invalid messages in log-time order, at most `max_reports` of them.
    pub invalid: Vec<Invalid>,
    pub invalid_count: u64,
    /// Channels that could not be checked, with the reason (no JSON Schema, not JSON).
    pub unchecked: BTreeMap<String, String>,
}

/// Validates every message; a channel whose embedded schema does not compile is an error of the file.
pub fn validate(reader: &LogReader, max_reports: usize) -> Result<Validation, LogError> {
    let mut validator = Validator::new(reader, max_reports)?;
    for message in reader.raw_messages(None)? {
        validator.check(&message?);
    }
    Ok(validator.finish())
}

/// The compiled schemas of a file's channels and what the messages checked so far gave.
pub struct Validator {
    validators: BTreeMap<u16, jsonschema::Validator>,
    index_on_topic: BTreeMap<u16, u64>,
    max_reports: usize,
    result: Validation,
}

impl Validator {
    /// Compiles the schema of every JSON channel of `reader`; one that does not compile is an error of the
    /// file. At most `max_reports` invalid messages are kept (all are counted).
    pub fn new(reader: &LogReader, max_reports: usize) -> Result<Self, LogError> {
        let mut result = Validation::default();
        let mut validators = BTreeMap::new();
        for c in reader.channels() {
            if c.message_encoding != "json" {
                result.unchecked.insert(
                    c.topic.clone(),
                    format!("message encoding {:?} is not json", c.message_encoding),
                );
            } else if c.schema_encoding != "jsonschema" {
                result.unchecked.insert(
                    c.topic.clone(),
                    format!("schema encoding {:?} is not jsonschema", c.schema_encoding),
                );
            } else {
                let corrupt = |detail: String| LogError::Corrupt {
                    path: reader.path().to_path_buf(),
                    detail,
                };
                let schema: serde_json::Value = serde_json::from_slice(&c.schema_data).map_err(|e| {
                    corrupt(format!(
                        "schema {} of topic {} is not JSON: {e}",
                        c.schema_name, c.topic
                    ))
                })?;
                let validator = jsonschema::validator_for(&schema).map_err(|e| {
                    corrupt(format!(
                        "schema {} of topic {} is not a valid JSON Schema: {e}",
                        c.schema_name, c.topic
                    ))
                })?;
                validators.insert(c.id, validator);
            }
        }
        Ok(Validator {
            validators,
            index_on_topic: BTreeMap::new(),
            max_reports,
            result,
        })
    }

    /// Checks the next message of the file, in log-time order.
    pub fn check(&mut self, m: &RawMessage) {
        let index = self.index_on_topic.entry(m.channel.id).or_insert(0);
        let this_index = *index;
        *index += 1;
        let Some(validator) = self.validators.get(&m.channel.id) else {
            return;
        };
        let result = &mut self.result;
        result.checked += 1;
        let errors: Vec<(String, String)> = match serde_json::from_slice::<serde_json::Value>(&m.data) {
            Err(e) => vec![("/".into(), format!("not JSON: {e}"))],
            Ok(value) => validator
                .iter_errors(&value)
                .take(3)
                .map(|e| {
                    let path = e.instance_path().to_string();
                    (if path.is_empty() { "/".into() } else { path }, e.to_string())
                })
                .collect(),
        };
        if !errors.is_empty() {
            result.invalid_count += 1;
            if result.invalid.len() < self.max_reports {
                result.invalid.push(Invalid {
                    topic: m.channel.topic.clone(),
                    index: this_index,
                    log_time_ns: m.log_time_ns,
                    errors,
                });
            }
        }
    }

    /// What the messages checked gave.
    pub fn finish(self) -> Validation {
        self.result
    }
}
