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

/// The transit time of one (exit area → enter area) pair, learned from the GPS transit events: from leaving
/// the geographic area of `from`'s exit area to entering that of `to`'s enter area.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitModel {
    pub from_camera_id: String,
    pub from_area_id: String,
    pub to_camera_id: String,
    pub to_area_id: String,
    /// Area links between them: 1 for consecutive cameras, 2 when one camera is skipped, ...
    pub hops: u32,
    /// Mean and standard deviation of the transit time, seconds, over `count` probe transits.
    pub mean_s: f64,
    pub sd_s: f64,
    pub count: u64,
    /// Transits left out as outliers (further than `transit_outlier_mads` scaled MADs from the median).
    pub outliers: u64,
    /// The candidate window on to.start − from.end, seconds: mean ± k·sd, widened by the slack.
    pub window_s: [f64; 2],
}

/// Where a model's numbers come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModelSource {
    /// Given in the configuration.
    Config,
    /// Estimated from the training tracklets (those matched to GPS probe vehicles).
    Training,
}

/// One camera's class confusion: P(detected class | true class), and the prior of the true classes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClassModel {
    pub camera_id: String,
    pub source: ModelSource,
    /// Class labels, sorted; the order of the matrix's rows and columns and of the prior.
    pub classes: Vec<String>,
    /// Rows the true class, columns the detected class; each row sums to 1.
    pub confusion: Vec<Vec<f64>>,
    /// P(true class), summing to 1 (the same for every camera).
    pub prior: Vec<f64>,
    /// Training tracklets that went into the matrix (0 from the configuration).
    pub training_tracklets: u64,
}

/// One camera's size model: its measured log-sizes are the target's plus a bias plus noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SizeModel {
    pub camera_id: String,
    /// Mean of ln(measured size) − ln(the vehicle's size over all its cameras), per axis (length, width,
    /// height): the camera's calibration bias.
    pub bias_log: [f64; 3],
    /// Standard deviation of one detection's log-size per axis (a tracklet's median of n detections has
    /// variance (π/2)·sd²/n).
    pub sd_log: [f64; 3],
    /// Standard deviation of ln(size) across targets, per axis: how different two random targets are.
    pub population_sd_log: [f64; 3],
    /// Training vehicles seen by this camera and at least one other.
    pub vehicles: u64,
}

/// How a camera's histograms are normalised before they are compared.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ColourNormalisation {
    /// The histograms as detected.
    None,
    /// The paper's: value and saturation scaled to the network's mean, hue rotated so that the camera's
    /// grey (low-saturation) pixels, mostly asphalt, have the network's hue.
    Brightness,
    /// Brightness, then a per-camera linear transfer of each 8-bin group (non-negative, each column
    /// summing to one) fitted so that the camera's histograms of probe vehicles match those vehicles' mean
    /// over all cameras.
    #[default]
    Transfer,
}

/// One camera's colour normalisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ColourModel {
    pub camera_id: String,
    /// The method used for this camera (`transfer` falls back to `brightness` for a camera with too few
    /// probe vehicles).
    pub method: ColourNormalisation,
    /// The brightness method's value gain, saturation scale and hue rotation, degrees.
    pub value_gain: f64,
    pub saturation_scale: f64,
    pub hue_shift_deg: f64,
    /// The transfer method's matrices, hue, saturation and value in turn, each 8 × 8 row-major (output bin
    /// by input bin); empty for the other methods.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transfer: Vec<f64>,
    /// Probe vehicles seen by this camera and at least one other.
    pub vehicles: u64,
}

/// A Gaussian fitted to a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Gaussian {
    pub mean: f64,
    pub sd: f64,
    pub count: u64,
}

/// What the training links of one kind taught: the prior that a candidate is right and the same/different
/// distributions of the link-level factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkModel {
    pub kind: LinkKind,
    /// P(same target | candidate of this kind): right candidates over candidates from training tracklets
    /// (Beta(1, 1)-smoothed).
    pub prior: f64,
    /// Candidates from a training tracklet, and how many of them join the same vehicle.
    pub training_links: u64,
    pub right_links: u64,
    /// z = −ln(1 − BC) of the normalised histograms: its distribution over right links and over wrong ones
    /// (both ends training tracklets of different vehicles); absent without enough of either.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_same: Option<Gaussian>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_different: Option<Gaussian>,
    /// Location: the standard deviation of the right links' ground distance, metres, at gap 0, and its
    /// growth with the gap, metres per second (σ² = sd² + (growth · gap)²); rejoins and overlaps only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub location_sd_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub location_sd_growth_mps: Option<f64>,
    /// Rejoins from a tracklet too short for a velocity: the spread of velocities, m/s per axis (RMS over
    /// the tracklets that have one), added as σ² += (sd · gap)².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_velocity_sd_mps: Option<f64>,
    /// Rejoins: the mean gap of right links, seconds; the time factor takes the gap as exponential with
    /// this mean (truncated to the candidate window) against uniform over the window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap_mean_s: Option<f64>,
    /// Overlaps: the mean time offset between the two cameras' views of the same target, seconds (positive
    /// when `to` sees the target later).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_offset_s: Option<f64>,
    /// Network links: the prior per number of area links spanned (`hops`), in hops order. A candidate that
    /// skips a camera is right only when the vehicle was not seen in another camera in between (its next
    /// sighting), so the prior of skips is learned apart from that of direct links; P_link uses the prior
    /// of the candidate's hops, the kind's `prior` when none is listed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hop_priors: Vec<HopPrior>,
    /// `--similarity paper` only: the calibration of the paper's product for this kind (`hops` absent) and,
    /// for network links, per number of hops.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paper_fits: Vec<PaperFit>,
}

/// `--similarity paper`: P_link = σ(intercept + slope · Σ ln s) over the factors' similarities s, the
/// maximum-likelihood logistic fit to the training candidates of a kind (and number of hops).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PaperFit {
    pub kind: LinkKind,
    /// Network links of this many area links; absent: every candidate of the kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hops: Option<u32>,
    pub intercept: f64,
    pub slope: f64,
    pub training_links: u64,
    pub right_links: u64,
}

/// The prior of network candidates spanning `hops` area links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HopPrior {
    pub hops: u32,
    /// The prior used: right over training candidates of these hops (Beta(1, 1)-smoothed), or the kind's
    /// prior when `from_kind`.
    pub prior: f64,
    pub training_links: u64,
    pub right_links: u64,
    /// Too few training candidates of these hops: the kind's prior stands in.
    pub from_kind: bool,
}

/// Where a tracklet begins or ends in its camera's image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EndKind {
    /// In an enter (exit) area that an area link joins to another camera.
    LinkedArea,
    /// In an enter (exit) area no area link joins: where targets come into (leave) the network.
    OpenArea,
    /// On the image border, outside the areas.
    Border,
    /// Inside the image: a fragment's cut, a false alarm, an occlusion.
    Inside,
}

/// P_entry or P_exit of the tracklets that begin (end) in one kind of place, learned from the training
/// tracklets: the share that are the first (last) of their vehicle's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EndModel {
    /// `entry` or `exit`.
    pub end: String,
    pub kind: EndKind,
    /// Beta(1, 1)-smoothed share, in (0, 1].
    pub probability: f64,
    pub firsts_or_lasts: u64,
    pub count: u64,
}

/// What the score stage did, one record.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScoreSummary {
    /// `ratio` (log-likelihood ratios) or `paper` (the paper's product of same-target densities).
    pub similarity: String,
    pub colour_normalisation: ColourNormalisation,
    pub tracklets: u64,
    /// Candidate links by kind (`network`, `overlap`, `rejoin`) and in all.
    pub links_by_kind: std::collections::BTreeMap<String, u64>,
    pub links: u64,
    /// Candidate links per tracklet.
    pub links_per_tracklet: f64,
    /// Tracklets matched to a GPS probe vehicle (the training set), and the vehicles they belong to.
    pub training_tracklets: u64,
    pub training_vehicles: u64,
    /// Area pairs with a learned transit time.
    pub transit_models: u64,
}

/// What `score --learn` learned beyond the models, one record on `/score/models/summary` of a model file:
/// what an apply (`score --model`) needs to find a block's neighbourhood and to count as the single run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelSummary {
    /// `ratio`, `paper` or `paper_product`, as in the summary.
    pub similarity: String,
    pub colour_normalisation: ColourNormalisation,
    /// Tracklets learned from (all of them).
    pub tracklets: u64,
    /// Tracklets matched to a GPS probe vehicle (the training set), and the vehicles they belong to.
    pub training_tracklets: u64,
    pub training_vehicles: u64,
    /// Area pairs with a learned transit time.
    pub transit_models: u64,
    /// Camera id → the other cameras whose ground coverage (their tracklets' ground points, widened by
    /// `overlap_max_distance_m`) overlaps its own, both sorted: where overlap candidates are searched.
    pub overlapping_cameras: std::collections::BTreeMap<String, Vec<String>>,
}

impl Record for ModelSummary {
    const SCHEMA_NAME: &'static str = "argus.ModelSummary";
    fn examples() -> Vec<Self> {
        vec![ModelSummary {
            similarity: "ratio".into(),
            colour_normalisation: ColourNormalisation::Transfer,
            tracklets: 2411,
            training_tracklets: 702,
            training_vehicles: 210,
            transit_models: 5,
            overlapping_cameras: [
                ("cam_1".to_string(), vec!["cam_2".to_string()]),
                ("cam_2".to_string(), vec!["cam_1".to_string()]),
            ]
            .into(),
        }]
    }
}

impl Record for TransitModel {
    const SCHEMA_NAME: &'static str = "argus.TransitModel";
    fn examples() -> Vec<Self> {
        vec![TransitModel {
            from_camera_id: "cam_1".into(),
            from_area_id: "exit".into(),
            to_camera_id: "cam_2".into(),
            to_area_id: "enter".into(),
            hops: 1,
            mean_s: 445.2,
            sd_s: 29.1,
            count: 48,
            outliers: 1,
            window_s: [355.9, 534.5],
        }]
    }
}

impl Record for ClassModel {
    const SCHEMA_NAME: &'static str = "argus.ClassModel";
    fn examples() -> Vec<Self> {
        vec![ClassModel {
            camera_id: "cam_1".into(),
            source: ModelSource::Training,
            classes: vec!["sedan".into(), "suv".into()],
            confusion: vec![vec![0.95, 0.05], vec![0.1, 0.9]],
            prior: vec![0.75, 0.25],
            training_tracklets: 120,
        }]
    }
}

impl Record for SizeModel {
    const SCHEMA_NAME: &'static str = "argus.SizeModel";
    fn examples() -> Vec<Self> {
        vec![SizeModel {
            camera_id: "cam_3".into(),
            bias_log: [0.12, 0.11, 0.13],
            sd_log: [0.05, 0.05, 0.06],
            population_sd_log: [0.2, 0.09, 0.12],
            vehicles: 41,
        }]
    }
}

impl Record for ColourModel {
    const SCHEMA_NAME: &'static str = "argus.ColourModel";
    fn examples() -> Vec<Self> {
        let identity: Vec<f64> = (0..3 * 64).map(|i| f64::from(u8::from(i % 64 % 9 == 0))).collect();
        vec![
            ColourModel {
                camera_id: "cam_1".into(),
                method: ColourNormalisation::Transfer,
                value_gain: 1.12,
                saturation_scale: 0.97,
                hue_shift_deg: -4.0,
                transfer: identity,
                vehicles: 52,
            },
            ColourModel {
                camera_id: "cam_2".into(),
                method: ColourNormalisation::Brightness,
                value_gain: 0.9,
                saturation_scale: 1.05,
                hue_shift_deg: 6.0,
                transfer: Vec::new(),
                vehicles: 3,
            },
        ]
    }
}

impl Record for LinkModel {
    const SCHEMA_NAME: &'static str = "argus.LinkModel";
    fn examples() -> Vec<Self> {
        let g = |mean, sd, count| Some(Gaussian { mean, sd, count });
        vec![
            LinkModel {
                kind: LinkKind::Network,
                prior: 0.31,
                hop_priors: vec![
                    HopPrior {
                        hops: 1,
                        prior: 0.38,
                        training_links: 320,
                        right_links: 121,
                        from_kind: false,
                    },
                    HopPrior {
                        hops: 2,
                        prior: 0.02,
                        training_links: 80,
                        right_links: 1,
                        from_kind: false,
                    },
                ],
                training_links: 400,
                right_links: 124,
                colour_same: g(4.1, 0.6, 124),
                colour_different: g(2.0, 0.8, 90),
                location_sd_m: None,
                location_sd_growth_mps: None,
                unknown_velocity_sd_mps: None,
                gap_mean_s: None,
                time_offset_s: None,
                paper_fits: vec![PaperFit {
                    kind: LinkKind::Network,
                    hops: Some(1),
                    intercept: 1.9,
                    slope: 0.8,
                    training_links: 320,
                    right_links: 121,
                }],
            },
            LinkModel {
                kind: LinkKind::Overlap,
                prior: 0.5,
                training_links: 0,
                right_links: 0,
                colour_same: None,
                colour_different: None,
                location_sd_m: Some(0.4),
                location_sd_growth_mps: Some(0.0),
                unknown_velocity_sd_mps: None,
                gap_mean_s: None,
                time_offset_s: Some(0.02),
                hop_priors: Vec::new(),
                paper_fits: Vec::new(),
            },
            LinkModel {
                kind: LinkKind::Rejoin,
                prior: 0.7,
                training_links: 520,
                right_links: 400,
                colour_same: g(6.3, 1.1, 400),
                colour_different: g(2.9, 1.0, 2000),
                location_sd_m: Some(1.2),
                location_sd_growth_mps: Some(1.5),
                unknown_velocity_sd_mps: Some(7.5),
                gap_mean_s: Some(0.4),
                time_offset_s: None,
                hop_priors: Vec::new(),
                paper_fits: Vec::new(),
            },
        ]
    }
}

impl Record for EndModel {
    const SCHEMA_NAME: &'static str = "argus.EndModel";
    fn examples() -> Vec<Self> {
        vec![EndModel {
            end: "entry".into(),
            kind: EndKind::LinkedArea,
            probability: 0.24,
            firsts_or_lasts: 23,
            count: 97,
        }]
    }
}

impl Record for ScoreSummary {
    const SCHEMA_NAME: &'static str = "argus.ScoreSummary";
    fn examples() -> Vec<Self> {
        vec![ScoreSummary {
            similarity: "ratio".into(),
            colour_normalisation: ColourNormalisation::Transfer,
            tracklets: 2411,
            links_by_kind: [("network".to_string(), 3120), ("rejoin".to_string(), 410)].into(),
            links: 3530,
            links_per_tracklet: 1.46,
            training_tracklets: 702,
            training_vehicles: 210,
            transit_models: 5,
        }]
    }
}

/// One camera's part of what learning reads of every tracklet, as a block of `score --learn --shards N
/// --shard K` writes it for the reduce (`score --learn --from-shards`): its tracklet count, ground box,
/// class labels and colour brightness sums.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LearnCamera {
    pub camera_id: String,
    /// The camera's tracklets.
    pub tracklets: u64,
    /// `[min x, min y, max x, max y]` of its tracklets' ground points, metres; absent without any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_box_m: Option<[f64; 4]>,
    /// The class labels its tracklets' votes name, sorted.
    pub class_labels: Vec<String>,
    /// Its tracklets with a colour histogram, and their sums in (start, id) order: the mean saturation,
    /// the mean value, the 8 hue bins weighted by the grey (lowest two saturation bins) mass, and that mass.
    pub histograms: u64,
    pub saturation_sum: f64,
    pub value_sum: f64,
    pub grey_hue_sums: Vec<f64>,
    pub grey_sum: f64,
}

impl Record for LearnCamera {
    const SCHEMA_NAME: &'static str = "argus.LearnCamera";
    fn examples() -> Vec<Self> {
        vec![
            LearnCamera {
                camera_id: "cam_1".into(),
                tracklets: 412,
                ground_box_m: Some([-12.5, 40.0, 31.25, 88.0]),
                class_labels: vec!["bus".into(), "car".into()],
                histograms: 409,
                saturation_sum: 120.5,
                value_sum: 230.25,
                grey_hue_sums: vec![1.5, 0.25, 0.0, 0.5, 2.0, 0.125, 0.0, 0.75],
                grey_sum: 5.125,
            },
            LearnCamera {
                camera_id: "cam_2".into(),
                tracklets: 0,
                ground_box_m: None,
                class_labels: Vec::new(),
                histograms: 0,
                saturation_sum: 0.0,
                value_sum: 0.0,
                grey_hue_sums: vec![0.0; 8],
                grey_sum: 0.0,
            },
        ]
    }
}

/// A training tracklet of a learn block: the probe vehicle it was matched to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LearnLabel {
    pub tracklet_id: String,
    pub vehicle_id: u64,
}

impl Record for LearnLabel {
    const SCHEMA_NAME: &'static str = "argus.LearnLabel";
    fn examples() -> Vec<Self> {
        vec![LearnLabel {
            tracklet_id: "cam_1/1000000000/0".into(),
            vehicle_id: 17,
        }]
    }
}

/// A tracklet's term of the spread of end velocities: half its squared end speed (learn blocks write one
/// per tracklet with an end velocity; the reduce adds them in (start, id) order, as the single pass does).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LearnSpeed {
    pub tracklet_id: String,
    /// The tracklet's first detection, nanoseconds.
    pub start_ns: u64,
    /// (v_x² + v_y²) / 2 of its end velocity, m²/s².
    pub half_squared_speed_m2ps2: f64,
}

impl Record for LearnSpeed {
    const SCHEMA_NAME: &'static str = "argus.LearnSpeed";
    fn examples() -> Vec<Self> {
        vec![LearnSpeed {
            tracklet_id: "cam_1/1000000000/0".into(),
            start_ns: 1_000_000_000,
            half_squared_speed_m2ps2: 48.5,
        }]
    }
}
