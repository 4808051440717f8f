//! `argus.Metrics`: one record per metric group (CLEAR-MOT, identity, coverage) of one scope (a sequence,
//! a camera, or `OVERALL`), as `argus eval` writes them to `metrics.mcap`. Ratios that are undefined
//! (0/0, or MOTA without ground truth) are absent rather than NaN, since no message carries NaN.

use crate::eval::{motp_overlap_percent, Counts};
use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How objects and hypotheses were paired.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Matching {
    /// Image boxes: distance 1 − IoU, paired when at most `max_distance` (MOTChallenge: 0.5).
    Iou { max_distance: f64 },
    /// Points on the ground plane: Euclidean distance, paired when at most `max_distance_m` metres.
    Ground { max_distance_m: f64 },
    /// HOTA's: image boxes with IoU as the similarity, pairs counted at every α = 0.05, 0.10, …, 0.95 and
    /// the figures averaged over the α.
    HotaIou,
}

/// The metrics of one group for one scope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetricsRecord {
    /// The sequence or camera the metrics are of, or `OVERALL` for all of them together.
    pub scope: String,
    pub matching: Matching,
    pub metrics: MetricGroup,
}

/// One group of metrics; names follow py-motmetrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "group", rename_all = "snake_case", deny_unknown_fields)]
pub enum MetricGroup {
    /// CLEAR-MOT accuracy and precision, and the event counts behind them.
    ClearMot {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mota: Option<f64>,
        /// Mean distance of matched pairs (py-motmetrics' `motp`; for IoU: 1 − mean IoU).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motp: Option<f64>,
        /// MOTChallenge's MOTP, percent: 100·(1 − `motp`); present for IoU matching only.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motp_overlap_percent: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        recall: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        precision: Option<f64>,
        num_frames: u64,
        num_objects: u64,
        num_predictions: u64,
        num_matches: u64,
        num_false_positives: u64,
        num_misses: u64,
        num_switches: u64,
        num_transfer: u64,
        num_ascend: u64,
        num_migrate: u64,
        num_fragmentations: u64,
    },
    /// Identity measures after the global matching of trajectories.
    Identity {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        idf1: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        idp: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        idr: Option<f64>,
        idtp: u64,
        idfp: u64,
        idfn: u64,
    },
    /// Cross-camera links of global trajectories (`argus eval trajectories`), for a camera pair
    /// (`cam_1-cam_2`, both directions) or `OVERALL`.
    CrossCamera {
        /// Consecutive visits of the same target in two different cameras.
        true_links: u64,
        /// True links joined by at least one correct hypothesised link.
        recovered_links: u64,
        /// Consecutive tracklets of a trajectory in different cameras.
        hypothesis_links: u64,
        /// Hypothesised links joining consecutive visits of one target.
        correct_links: u64,
        /// Hypothesised links whose two tracklets have the same identity, in any visits.
        #[serde(default)]
        same_target_links: u64,
        /// recovered_links / true_links.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        recall: Option<f64>,
        /// correct_links / hypothesis_links.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        precision: Option<f64>,
        /// 2·precision·recall / (precision + recall).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        f_measure: Option<f64>,
        /// same_target_links / hypothesis_links.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        same_target_precision: Option<f64>,
        /// true_links − recovered_links (crossing fragments).
        x_frag: u64,
        /// hypothesis_links − correct_links (crossing identity switches).
        x_ids: u64,
    },
    /// HOTA and its sub-metrics as TrackEval computes them, each the mean over the localisation
    /// thresholds α (fractions in [0, 1]).
    Hota {
        hota: f64,
        det_a: f64,
        ass_a: f64,
        loc_a: f64,
        det_re: f64,
        det_pr: f64,
        ass_re: f64,
        ass_pr: f64,
    },
    /// How much of each ground-truth trajectory was tracked.
    Coverage {
        num_unique_objects: u64,
        /// Tracked in at least 80 % of their frames.
        mostly_tracked: u64,
        /// Tracked in 20 % to 80 % of their frames.
        partially_tracked: u64,
        /// Tracked in less than 20 % of their frames.
        mostly_lost: u64,
    },
}

impl Record for MetricsRecord {
    const SCHEMA_NAME: &'static str = "argus.Metrics";
    fn examples() -> Vec<Self> {
        let counts = Counts {
            num_frames: 71,
            num_objects: 359,
            num_predictions: 222,
            num_unique_objects: 8,
            num_matches: 202,
            num_switches: 7,
            num_false_positives: 13,
            num_misses: 150,
            mostly_tracked: 1,
            partially_tracked: 6,
            mostly_lost: 1,
            num_fragmentations: 7,
            idtp: 162,
            idfp: 60,
            idfn: 197,
            sum_matched_distance: 57.935,
            ..Counts::default()
        };
        let iou = Matching::Iou { max_distance: 0.5 };
        let mut out = MetricsRecord::groups("TUD-Campus", &iou, &counts);
        out.push(MetricsRecord {
            scope: "TUD-Campus".into(),
            matching: Matching::HotaIou,
            metrics: MetricGroup::Hota {
                hota: 0.393,
                det_a: 0.430,
                ass_a: 0.362,
                loc_a: 0.750,
                det_re: 0.536,
                det_pr: 0.687,
                ass_re: 0.403,
                ass_pr: 0.731,
            },
        });
        out.push(MetricsRecord::cross_camera(
            "cam_1-cam_2",
            &iou,
            &LinkCounts {
                true_links: 40,
                recovered_links: 36,
                hypothesis_links: 38,
                correct_links: 36,
                same_target_links: 37,
            },
        ));
        out.extend(MetricsRecord::groups(
            "OVERALL",
            &Matching::Ground { max_distance_m: 1.0 },
            &Counts::default(),
        ));
        out
    }
}

impl MetricsRecord {
    /// The cross-camera link group of one camera pair or of all.
    pub fn cross_camera(scope: &str, matching: &Matching, c: &LinkCounts) -> MetricsRecord {
        let finite = |x: f64| x.is_finite().then_some(x);
        MetricsRecord {
            scope: scope.to_string(),
            matching: matching.clone(),
            metrics: MetricGroup::CrossCamera {
                true_links: c.true_links,
                recovered_links: c.recovered_links,
                hypothesis_links: c.hypothesis_links,
                correct_links: c.correct_links,
                same_target_links: c.same_target_links,
                recall: finite(c.recall()),
                precision: finite(c.precision()),
                f_measure: finite(c.f_measure()),
                same_target_precision: finite(c.same_target_precision()),
                x_frag: c.x_frag(),
                x_ids: c.x_ids(),
            },
        }
    }

    /// The HOTA group of one scope.
    pub fn hota(scope: &str, counts: &crate::eval::HotaCounts) -> MetricsRecord {
        let m = counts.metrics();
        MetricsRecord {
            scope: scope.to_string(),
            matching: Matching::HotaIou,
            metrics: MetricGroup::Hota {
                hota: m.hota,
                det_a: m.det_a,
                ass_a: m.ass_a,
                loc_a: m.loc_a,
                det_re: m.det_re,
                det_pr: m.det_pr,
                ass_re: m.ass_re,
                ass_pr: m.ass_pr,
            },
        }
    }

    /// The three groups of one scope.
    pub fn groups(scope: &str, matching: &Matching, counts: &Counts) -> Vec<MetricsRecord> {
        let m = counts.metrics();
        let finite = |x: f64| x.is_finite().then_some(x);
        let overlap = match matching {
            Matching::Iou { .. } => finite(motp_overlap_percent(&m)),
            Matching::Ground { .. } | Matching::HotaIou => None,
        };
        let groups = [
            MetricGroup::ClearMot {
                mota: finite(m.mota),
                motp: finite(m.motp),
                motp_overlap_percent: overlap,
                recall: finite(m.recall),
                precision: finite(m.precision),
                num_frames: counts.num_frames,
                num_objects: counts.num_objects,
                num_predictions: counts.num_predictions,
                num_matches: counts.num_matches,
                num_false_positives: counts.num_false_positives,
                num_misses: counts.num_misses,
                num_switches: counts.num_switches,
                num_transfer: counts.num_transfer,
                num_ascend: counts.num_ascend,
                num_migrate: counts.num_migrate,
                num_fragmentations: counts.num_fragmentations,
            },
            MetricGroup::Identity {
                idf1: finite(m.idf1),
                idp: finite(m.idp),
                idr: finite(m.idr),
                idtp: counts.idtp,
                idfp: counts.idfp,
                idfn: counts.idfn,
            },
            MetricGroup::Coverage {
                num_unique_objects: counts.num_unique_objects,
                mostly_tracked: counts.mostly_tracked,
                partially_tracked: counts.partially_tracked,
                mostly_lost: counts.mostly_lost,
            },
        ];
        groups
            .into_iter()
            .map(|metrics| MetricsRecord {
                scope: scope.to_string(),
                matching: matching.clone(),
                metrics,
            })
            .collect()
    }
}

/// The ground-truth identity of one tracklet: the target its detections were matched to most often (IoU
/// matching against its camera's truth), and how much of the tracklet that is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackletTruth {
    pub tracklet_id: String,
    pub camera_id: String,
    /// The global target id; absent when no detection of the tracklet matched any target (a false alarm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_id: Option<u64>,
    /// Detections of the tracklet matched to `target_id`.
    pub matched_detections: u64,
    /// Detections of the tracklet.
    pub detections: u64,
    /// matched_detections / detections, in [0, 1].
    pub share: f64,
}

impl Record for TrackletTruth {
    const SCHEMA_NAME: &'static str = "argus.TrackletTruth";
    fn examples() -> Vec<Self> {
        vec![
            TrackletTruth {
                tracklet_id: "cam_1/1500000000/0".into(),
                camera_id: "cam_1".into(),
                target_id: Some(17),
                matched_detections: 38,
                detections: 40,
                share: 0.95,
            },
            TrackletTruth {
                tracklet_id: "cam_2/9000000000/1".into(),
                camera_id: "cam_2".into(),
                target_id: None,
                matched_detections: 0,
                detections: 3,
                share: 0.0,
            },
        ]
    }
}

/// Link counts of a camera pair (or of all pairs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkCounts {
    pub true_links: u64,
    /// True links recovered by at least one correct hypothesised link.
    pub recovered_links: u64,
    pub hypothesis_links: u64,
    pub correct_links: u64,
    /// Hypothesised links whose two tracklets have the same identity (the correct ones among them).
    pub same_target_links: u64,
}

impl LinkCounts {
    /// Recovered over true links (NaN without true links).
    pub fn recall(&self) -> f64 {
        self.recovered_links as f64 / self.true_links as f64
    }
    /// Correct over hypothesised links (NaN without hypothesised links).
    pub fn precision(&self) -> f64 {
        self.correct_links as f64 / self.hypothesis_links as f64
    }
    /// Same-target over hypothesised links (NaN without hypothesised links).
    pub fn same_target_precision(&self) -> f64 {
        self.same_target_links as f64 / self.hypothesis_links as f64
    }
    /// Harmonic mean of precision and recall (NaN when either is undefined, 0 when both are 0).
    pub fn f_measure(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if p + r == 0.0 {
            0.0
        } else {
            2.0 * p * r / (p + r)
        }
    }
    /// True links not recovered (crossing fragments).
    pub fn x_frag(&self) -> u64 {
        self.true_links - self.recovered_links
    }
    /// Hypothesised links that are wrong (crossing identity switches).
    pub fn x_ids(&self) -> u64 {
        self.hypothesis_links - self.correct_links
    }
    pub(crate) fn add(&mut self, o: &LinkCounts) {
        self.true_links += o.true_links;
        self.recovered_links += o.recovered_links;
        self.hypothesis_links += o.hypothesis_links;
        self.correct_links += o.correct_links;
        self.same_target_links += o.same_target_links;
    }
}
