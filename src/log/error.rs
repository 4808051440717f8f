//! Errors of the log layer: every one names the file, and where it can, the topic, message and field.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    // The cause is the source, printed after the path by the error chain (`{:#}`), not twice.
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not an MCAP file (the first 8 bytes are not the MCAP magic)")]
    NotMcap { path: PathBuf },
    #[error("{path}: truncated or unfinished MCAP file ({detail})")]
    Truncated { path: PathBuf, detail: String },
    #[error("{path}: corrupt MCAP file: {detail}")]
    Corrupt { path: PathBuf, detail: String },
    #[error("{path}: topic {topic}: schema is {found:?}, expected {expected:?}")]
    WrongSchema {
        path: PathBuf,
        topic: String,
        found: String,
        expected: String,
    },
    #[error("{path}: topic {topic}, message log_time_ns {log_time_ns} sequence {sequence}: at {json_path}: {message}")]
    Decode {
        path: PathBuf,
        topic: String,
        log_time_ns: u64,
        sequence: u32,
        json_path: String,
        message: String,
    },
    #[error("{path}: topic {topic}, message log_time_ns {log_time_ns}: {message}")]
    Encode {
        path: PathBuf,
        topic: String,
        log_time_ns: u64,
        message: String,
    },
    #[error("{path}: writing MCAP: {detail}")]
    Write { path: PathBuf, detail: String },
    /// An output that may not be written where it was asked for (an input, a missing folder, not a file).
    #[error("{path}: {detail}")]
    Output { path: PathBuf, detail: String },
}
