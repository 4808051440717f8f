//! The score stage's records: one `argus.TrackletScore` per tracklet (the costs of its entry, own and exit
//! arcs in the flow network) and one `argus.LinkScore` per candidate link (each factor's log-likelihood
//! ratio, the total and the arc cost).

use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A tracklet as the flow network sees it: how likely a trajectory begins or ends with it, and how likely
/// its detections are false (the smoothed miss rate), each with its arc cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackletScore {
    pub tracklet_id: String,
    pub camera_id: String,
    /// Time of the tracklet's first and last detection, nanoseconds.
    pub start_ns: u64,
    pub end_ns: u64,
    /// Ground positions at start and end (copied from the tracklet), metres, for viz and eval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_point_in_world_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_point_in_world_m: Option<[f64; 2]>,
    /// P_entry, P_exit in (0, 1]: the probability that a trajectory begins (ends) with this tracklet.
    pub p_entry: f64,
    pub p_exit: f64,
    /// The smoothed miss rate β in (0, 1) (never 0).
    pub miss_rate: f64,
    /// The network's arc costs: −ln P_entry, ln(β/(1−β)), −ln P_exit.
    pub entry_cost: f64,
    pub detection_cost: f64,
    pub exit_cost: f64,
}

/// A candidate link: the end of `from` followed by the start of `to` (which starts after `from` starts).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkScore {
    pub from_tracklet_id: String,
    pub to_tracklet_id: String,
    pub from_camera_id: String,
    pub to_camera_id: String,
    /// What made the pair a candidate (an addition to interfaces.md; absent in a file means `network`).
    #[serde(default)]
    pub kind: LinkKind,
    /// to.start − from.end, seconds (negative while both are seen, for overlapping cameras).
    pub gap_s: f64,
    /// Each factor's log-likelihood ratio ln(p(· | same) / p(· | different)), nats; absent where the factor
    /// does not apply or the data lacks it.
    pub terms: LinkTerms,
    /// Sum of the terms, nats.
    pub log_likelihood_ratio: f64,
    /// P_link in (0, 1] and the arc cost −ln P_link.
    pub p_link: f64,
    pub cost: f64,
}

/// What made a pair of tracklets a candidate link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LinkKind {
    /// From an exit area to an enter area of another camera (directly or skipping cameras), within the
    /// learned transit window.
    #[default]
    Network,
    /// Tracklets of two cameras seen at the same time close together on the ground (overlapping views).
    Overlap,
    /// Two fragments of one camera: the later starts soon after the earlier ends, near where it would be.
    Rejoin,
}

/// The factors of a link's log-likelihood ratio, nats each.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkTerms {
    /// The gap under the learned transit time of the area pair against the uniform gap in its window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// Ground distance of the end and start points (overlapping cameras, same-camera rejoins).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub location: Option<f64>,
    /// The 3-D sizes' difference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<f64>,
    /// The class votes through each camera's confusion matrix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<f64>,
    /// The Bhattacharyya coefficient of the normalised HSV histograms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<f64>,
}

impl LinkTerms {
    /// The sum of the terms present, nats.
    pub fn sum(&self) -> f64 {
        [self.time, self.location, self.size, self.class, self.colour]
            .into_iter()
            .flatten()
            .sum()
    }
}

impl Record for TrackletScore {
    const SCHEMA_NAME: &'static str = "argus.TrackletScore";
    fn examples() -> Vec<Self> {
        let (p_entry, p_exit, miss_rate) = (0.8f64, 0.05f64, 0.02f64);
        vec![
            TrackletScore {
                tracklet_id: "cam_1/1500000000/0".into(),
                camera_id: "cam_1".into(),
                start_ns: 1_500_000_000,
                end_ns: 9_833_333_333,
                start_point_in_world_m: Some([12.0, -3.5]),
                end_point_in_world_m: Some([95.6, -3.4]),
                p_entry,
                p_exit,
                miss_rate,
                entry_cost: -p_entry.ln(),
                detection_cost: (miss_rate / (1.0 - miss_rate)).ln(),
                exit_cost: -p_exit.ln(),
            },
            TrackletScore {
                tracklet_id: "TUD-Campus/40000000/1".into(),
                camera_id: "TUD-Campus".into(),
                start_ns: 40_000_000,
                end_ns: 40_000_000,
                start_point_in_world_m: None,
                end_point_in_world_m: None,
                p_entry: 1.0,
                p_exit: 1.0,
                miss_rate: 0.5,
                entry_cost: 0.0,
                detection_cost: 0.0,
                exit_cost: 0.0,
            },
        ]
    }
}

impl Record for LinkScore {
    const SCHEMA_NAME: &'static str = "argus.LinkScore";
    fn examples() -> Vec<Self> {
        let terms = LinkTerms {
            time: Some(2.31),
            location: None,
            size: Some(0.84),
            class: Some(0.12),
            colour: Some(1.95),
        };
        let llr = terms.sum();
        let p_link = 0.97;
        vec![
            LinkScore {
                from_tracklet_id: "cam_1/1500000000/0".into(),
                to_tracklet_id: "cam_2/452000000000/0".into(),
                from_camera_id: "cam_1".into(),
                to_camera_id: "cam_2".into(),
                kind: LinkKind::Network,
                gap_s: 442.17,
                terms,
                log_likelihood_ratio: llr,
                p_link,
                cost: -f64::ln(p_link),
            },
            LinkScore {
                from_tracklet_id: "C1/1000000000/0".into(),
                to_tracklet_id: "C2/1200000000/0".into(),
                from_camera_id: "C1".into(),
                to_camera_id: "C2".into(),
                kind: LinkKind::Overlap,
                gap_s: -3.5,
                terms: LinkTerms {
                    location: Some(3.2),
                    ..LinkTerms::default()
                },
                log_likelihood_ratio: 3.2,
                p_link: 0.4,
                cost: -f64::ln(0.4),
            },
            LinkScore {
                from_tracklet_id: "cam_2/452000000000/0".into(),
                to_tracklet_id: "cam_2/453500000000/0".into(),
                from_camera_id: "cam_2".into(),
                to_camera_id: "cam_2".into(),
                kind: LinkKind::Rejoin,
                gap_s: 0.5,
                terms: LinkTerms {
                    location: Some(4.1),
                    size: Some(0.3),
                    class: Some(0.02),
                    colour: Some(1.2),
                    ..LinkTerms::default()
                },
                log_likelihood_ratio: 5.62,
                p_link: 0.99,
                cost: -f64::ln(0.99),
            },
        ]
    }
}
