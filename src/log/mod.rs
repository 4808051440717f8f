//! The log layer: MCAP files of typed JSON records with embedded JSON Schemas, and their provenance.
//!
//! Stages never touch files; commands use this module to read their inputs and write their outputs.

mod chunk;
pub mod diff;
pub mod error;
pub(crate) mod finite;
pub mod json_bytes;
mod layout;
mod merge;
pub mod output;
pub mod provenance;
pub mod reader;
pub mod record;
mod source;
pub mod topics;
pub mod validate;
pub mod writer;

pub use error::LogError;
pub use output::{OutputFile, OutputFolder};
pub use provenance::{Diagnostic, Diagnostics, Provenance};
pub use reader::{AttachmentInfo, ChannelInfo, ChannelStats, LogReader, RawMessage, Stamped};
pub use record::{Record, RecordKind};
pub use writer::{Channel, Encoded, LogWriter};
