//! The score stage: learns the similarity models of a cross-camera scene and scores candidate links
//! between tracklets as log-likelihood ratios, for the flow network of `argus associate`.

pub mod record;

pub use record::{LinkKind, LinkScore, LinkTerms, TrackletScore};

use crate::log::record::RecordKind;

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![RecordKind::of::<TrackletScore>(), RecordKind::of::<LinkScore>()]
}
