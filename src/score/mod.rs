//! The score stage: learns the similarity models of a cross-camera scene and scores candidate links between
//! tracklets, for the flow network of `argus associate`.
//!
//! 1. *Training set.* Tracklets are matched to GPS probe vehicles by ground position ([`probes`]): a
//!    tracklet whose ground path stays within `probe_match_distance_m` of one probe's fixes, and clearly
//!    closer to it than to any other, is that vehicle's. These labelled tracklets are the training data; the
//!    scene's identities give only the probe vehicles' true classes (for the confusion matrices).
//! 2. *Models* ([`models`]): transit times per (exit area → enter area) pair from the GPS transit events,
//!    for consecutive cameras and for pairs that skip cameras; each camera's class confusion (from the
//!    configuration or the training tracklets); each camera's size bias and noise; each camera's colour
//!    normalisation ([`colour`]); P_entry and P_exit by where tracklets begin and end.
//! 3. *Candidates* ([`candidates`]), never all pairs: per area pair, the tracklets of the next camera that
//!    start within the transit window of one that ends in the exit area (binary search in start order);
//!    tracklets of two cameras seen at the same time close together (cameras whose ground coverage
//!    overlaps); fragments of one camera that start soon after and near where another ended.
//! 4. *Factors* ([`factors`]): each a log-likelihood ratio ln p(· | same) / p(· | different), summed, and
//!    P_link = σ(LLR + logit prior), the prior learned per link kind and, for network links, per number of
//!    hops (a skip is right only when the vehicle was not seen in the skipped camera). `--similarity paper`
//!    gives the paper's product of same-target densities instead, calibrated into P_link on the
//!    training candidates ([`calibration`]); `--factors` picks the factors.
//!
//! Where this goes beyond the paper: factors are likelihood ratios against the different-target
//! alternative (so that costs of different kinds of links compare), made robust (a share of the
//! alternative in each same-target density bounds a term below by ln ε), with a learned prior per link
//! kind; transit times of pairs that skip cameras are learned from the GPS directly; the colour transfer
//! refines the paper's brightness normalisation; size noise scales with a tracklet's detections; P_entry
//! and P_exit are learned from where training tracklets begin and end; same-camera rejoins let the
//! association undo a conservative tracker's cuts.
//!
//! Everything that reaches the output is sorted; the parallel parts (per camera, per tracklet) are collected
//! in index order, so the output does not depend on the number of threads.

mod blocks;
mod calibration;
mod candidates;
mod colour;
mod factors;
mod models;
mod probes;
pub mod record;
pub mod truth;
mod viz;

pub use blocks::{
    learn_block, learn_from_blocks, learn_neighbourhood, overlapping_of, reduce_tracklets, transit_models, BlockPart,
};
pub use probes::{Grounds, PathFacts};
pub use record::{
    ClassModel, ColourModel, ColourNormalisation, EndKind, EndModel, Gaussian, HopPrior, LearnCamera, LearnLabel,
    LearnSpeed, LinkKind, LinkModel, LinkScore, LinkTerms, ModelSource, ModelSummary, PaperFit, ScoreSummary,
    SizeModel, TrackletScore, TransitModel,
};
pub use viz::{link_scene, LinkViz};

use crate::log::record::RecordKind;
use crate::log::{Diagnostic, Diagnostics};
use crate::scene::traffic::{AreaLink, CrossCameraIdentity, GpsFix, ImageArea, TransitEvent};
use crate::scene::Camera;
use crate::tracklets::Tracklet;
use crate::viz::SceneUpdate;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![
        RecordKind::of::<TrackletScore>(),
        RecordKind::of::<LinkScore>(),
        RecordKind::of::<TransitModel>(),
        RecordKind::of::<ClassModel>(),
        RecordKind::of::<SizeModel>(),
        RecordKind::of::<ColourModel>(),
        RecordKind::of::<LinkModel>(),
        RecordKind::of::<EndModel>(),
        RecordKind::of::<ScoreSummary>(),
        RecordKind::of::<ModelSummary>(),
        RecordKind::of::<LearnCamera>(),
        RecordKind::of::<LearnLabel>(),
        RecordKind::of::<LearnSpeed>(),
    ]
}

/// The stage name in a model file's provenance (`score --learn`).
pub const LEARN_STAGE: &str = "score learn";
/// The stage name in an apply shard's provenance (`score --model`): `argus merge` of the model file and the
/// apply shards writes the stage `score`.
pub const APPLY_STAGE: &str = "score apply";

/// The stage name in a learn shard's provenance (`score --learn --shards N --shard K`): `score --learn
/// --from-shards` of the shards writes the stage `score learn`.
pub const LEARN_SHARD_STAGE: &str = "score learn shard";

/// The topics of a learn shard ([`BlockPart`]), in the order it writes them: the block's training
/// tracklets (`argus.Tracklet`, cut), the tracklets their candidates reach, its labels, its cameras, its
/// tracklets' end-speed terms.
pub const LEARN_SHARD_TOPICS: [&str; 5] = [
    "/score/learn/tracklets",
    "/score/learn/reached",
    "/score/learn/labels",
    "/score/learn/cameras",
    "/score/learn/speeds",
];

/// The topics the stage writes, in the order it writes them.
pub const OUTPUT_TOPICS: [&str; 10] = [
    "/score/tracklets",
    "/score/links",
    "/score/models/transits",
    "/score/models/classes",
    "/score/models/sizes",
    "/score/models/colour",
    "/score/models/links",
    "/score/models/ends",
    "/score/summary",
    "/viz/score",
];

/// A model file's own topic, beside the `/score/models/...` topics of [`OUTPUT_TOPICS`] and the scene's
/// cameras, areas and area links (what an apply needs of the scene).
pub const MODEL_SUMMARY_TOPIC: &str = "/score/models/summary";

/// What an apply shard's provenance records as its parameters: its block and the model's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApplyParams {
    /// Block `shard` of `shards` ([`camera_blocks`]).
    pub shard: usize,
    pub shards: usize,
    /// The block's cameras.
    pub cameras: Vec<String>,
    /// The parameters the model was learned with.
    pub score: ScoreParams,
}

/// What a learn shard's provenance records as its parameters: its block and the learning's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnShardParams {
    /// Block `shard` of `shards` ([`camera_blocks`]).
    pub shard: usize,
    pub shards: usize,
    /// The block's cameras.
    pub cameras: Vec<String>,
    /// The parameters of the learning.
    pub score: ScoreParams,
}

/// How link similarities are formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Similarity {
    /// Each factor a log-likelihood ratio (same target against different targets); P_link from their sum
    /// and the learned prior.
    #[default]
    Ratio,
    /// The paper's: the product of each factor's same-target density (the ratio's numerator alone), made
    /// a link probability beside P_entry and P_exit by a logistic fit to the training candidates
    /// ([`calibration`]). Terms are the log densities, not ratios.
    Paper,
    /// The product of each factor's same-target similarity normalised to its peak, each in (0, 1] (a
    /// Gaussian's exponent, the Bhattacharyya coefficient, Σ_k P(o_A|k) P(o_B|k) P(k)), as P_link itself,
    /// uncalibrated (it links little: a right link's product is mostly below P_exit · P_entry).
    PaperProduct,
}

impl Similarity {
    /// Whether the terms are likelihood ratios (else the paper's similarities).
    pub fn is_ratio(self) -> bool {
        self == Similarity::Ratio
    }

    /// The name on the command line and in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Similarity::Ratio => "ratio",
            Similarity::Paper => "paper",
            Similarity::PaperProduct => "paper_product",
        }
    }
}

/// One factor of a link's similarity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Factor {
    /// Transit time between cameras (network links), the gap (rejoins), the time offset (overlaps).
    Time,
    /// Ground distance (overlaps, rejoins). Network links have no location term: their location is the
    /// enter / exit area pair, which the candidate search already requires (an area link with a transit
    /// model).
    Location,
    Size,
    Class,
    Colour,
}

/// Every factor, in the order of the terms.
pub const FACTORS: [Factor; 5] = [
    Factor::Time,
    Factor::Location,
    Factor::Size,
    Factor::Class,
    Factor::Colour,
];

/// A camera's class confusion given in the configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConfusionConfig {
    /// Class labels, the order of rows and columns.
    pub classes: Vec<String>,
    /// Rows the true class, columns the detected class: counts or probabilities (rows are normalised).
    pub rows: Vec<Vec<f64>>,
}

/// Parameters of the score stage (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreParams {
    pub similarity: Similarity,
    /// The factors a link's score is made of (the others are left out of every link): all five by default;
    /// the max-flow paper used time, location, class and colour on NOCrossCamera (7.2.3: "the size
    /// similarity measure is not used since the observed vehicle class implies size information") and
    /// time, location and size on the overlapping NGSIM cameras (7.1).
    pub factors: Vec<Factor>,
    pub colour_normalisation: ColourNormalisation,
    /// Half width of a transit window in standard deviations (k of mean ± k·σ).
    pub window_sigmas: f64,
    /// Added to each side of a transit window and, in quadrature, to the transit's standard deviation,
    /// seconds: the difference between a tracklet's first (last) detection and the GPS area crossing.
    pub window_slack_s: f64,
    /// Largest number of area links a network candidate may span (2: one camera skipped).
    pub max_hops: u32,
    /// Fewest probe transits for an area pair to get a transit model (and candidates).
    pub min_transit_samples: u64,
    /// Transits further than this many scaled median absolute deviations from the median are outliers.
    pub transit_outlier_mads: f64,
    /// Longest gap between two fragments of one camera for a rejoin candidate, seconds.
    pub rejoin_max_gap_s: f64,
    /// Largest distance between a fragment's start and where the earlier one would be, metres.
    pub rejoin_max_distance_m: f64,
    /// Largest mean ground distance of two cameras' simultaneous tracklets for an overlap candidate, metres.
    pub overlap_max_distance_m: f64,
    /// A tracklet is a probe vehicle's when its ground path's mean distance to the probe's fixes is at most
    /// this, metres, ...
    pub probe_match_distance_m: f64,
    /// ... and every other probe's is larger by at least this, metres.
    pub probe_match_margin_m: f64,
    /// Pseudo-count added to each cell of an estimated confusion matrix and to each class of the prior.
    pub confusion_pseudo_count: f64,
    /// Beta prior of the miss rate β: pseudo-counts of missed and of detected frames.
    pub miss_prior_missed: f64,
    pub miss_prior_detected: f64,
    /// A box within this many pixels of the image edge is on the border, px.
    pub border_margin_px: f64,
    /// Share of the same-target density of each continuous factor given to the different-target one, in
    /// (0, 1): a term is never below ln of it, so one measurement gone wrong cannot veto a link alone.
    pub outlier_probability: f64,
    /// Every factor's term is clamped to ± this, nats (no single factor decides a link alone).
    pub max_term_nats: f64,
    /// How long a drawn candidate link stays on /viz/score, seconds.
    pub viz_lifetime_s: f64,
    /// Per camera, a confusion matrix to use instead of the estimated one.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub confusion: BTreeMap<String, ConfusionConfig>,
}

impl Default for ScoreParams {
    fn default() -> Self {
        ScoreParams {
            similarity: Similarity::Ratio,
            factors: FACTORS.to_vec(),
            colour_normalisation: ColourNormalisation::Transfer,
            window_sigmas: 3.0,
            window_slack_s: 2.0,
            max_hops: 2,
            min_transit_samples: 5,
            transit_outlier_mads: 5.0,
            rejoin_max_gap_s: 3.0,
            rejoin_max_distance_m: 15.0,
            overlap_max_distance_m: 3.0,
            probe_match_distance_m: 4.0,
            probe_match_margin_m: 3.0,
            confusion_pseudo_count: 0.5,
            miss_prior_missed: 1.0,
            miss_prior_detected: 1.0,
            border_margin_px: 4.0,
            outlier_probability: 0.05,
            max_term_nats: 10.0,
            viz_lifetime_s: 10.0,
            confusion: BTreeMap::new(),
        }
    }
}

impl ScoreParams {
    /// Whether links are scored with `factor`.
    pub fn uses(&self, factor: Factor) -> bool {
        self.factors.contains(&factor)
    }

    /// Checks what the stage cannot work with; the message names the parameter and its unit.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("window_sigmas", self.window_sigmas),
            ("transit_outlier_mads", self.transit_outlier_mads),
            ("rejoin_max_distance_m (m)", self.rejoin_max_distance_m),
            ("overlap_max_distance_m (m)", self.overlap_max_distance_m),
            ("probe_match_distance_m (m)", self.probe_match_distance_m),
            ("miss_prior_missed", self.miss_prior_missed),
            ("miss_prior_detected", self.miss_prior_detected),
            ("max_term_nats (nats)", self.max_term_nats),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        for (name, v) in [
            ("window_slack_s (s)", self.window_slack_s),
            ("rejoin_max_gap_s (s)", self.rejoin_max_gap_s),
            ("probe_match_margin_m (m)", self.probe_match_margin_m),
            ("confusion_pseudo_count", self.confusion_pseudo_count),
            ("border_margin_px (px)", self.border_margin_px),
            ("viz_lifetime_s (s)", self.viz_lifetime_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a number ≥ 0, got {v}"));
            }
        }
        if !(self.outlier_probability > 0.0 && self.outlier_probability < 1.0) {
            return Err(format!(
                "outlier_probability must lie in (0, 1), got {}",
                self.outlier_probability
            ));
        }
        if self.factors.is_empty() {
            return Err("factors must name at least one of time, location, size, class, colour".into());
        }
        for (i, f) in self.factors.iter().enumerate() {
            if self.factors[..i].contains(f) {
                let name = format!("{f:?}").to_lowercase();
                return Err(format!("factors names {name} twice; expected each factor at most once"));
            }
        }
        if self.max_hops == 0 {
            return Err("max_hops must be at least 1 (area links a network candidate may span)".into());
        }
        for (camera, c) in &self.confusion {
            let n = c.classes.len();
            if n == 0 || c.rows.len() != n || c.rows.iter().any(|r| r.len() != n) {
                return Err(format!(
                    "confusion.{camera}: expected {n} rows of {n} values (one per class of `classes`)"
                ));
            }
            for (i, row) in c.rows.iter().enumerate() {
                if row.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || row.iter().sum::<f64>() <= 0.0 {
                    return Err(format!(
                        "confusion.{camera}.rows[{i}]: expected values ≥ 0 with a positive sum, got {row:?}"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What the stage reads. Scenes without areas, GPS or identities give empty slices.
pub struct ScoreInput<'a> {
    pub cameras: &'a [Camera],
    /// Any order.
    pub tracklets: &'a [Tracklet],
    pub areas: &'a [ImageArea],
    pub area_links: &'a [AreaLink],
    pub transits: &'a [TransitEvent],
    pub gps: &'a [GpsFix],
    /// Read only for the probe vehicles' true classes.
    pub identities: &'a [CrossCameraIdentity],
}

impl<'a> ScoreInput<'a> {
    /// What an apply reads of this input: the geometry and every tracklet.
    pub fn apply_input(&self) -> ApplyInput<'a> {
        ApplyInput {
            cameras: self.cameras,
            tracklets: self.tracklets,
            areas: self.areas,
            area_links: self.area_links,
        }
    }
}

/// Why the stage cannot run on its input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScoreError {
    #[error("invalid parameters: {0}")]
    Params(String),
    #[error("tracklet {index} ({tracklet_id}): camera_id {camera_id:?} is not a camera of the scene; expected one of {known}")]
    UnknownCamera {
        index: usize,
        tracklet_id: String,
        camera_id: String,
        known: String,
    },
    #[error("tracklet {index}: tracklet_id {tracklet_id:?} appears twice; expected unique ids")]
    DuplicateTracklet { index: usize, tracklet_id: String },
    #[error("the scene has {links} area links but no transit events; expected GPS transit events to learn transit times from")]
    NoTransits { links: usize },
    #[error("the learned models: {0}")]
    Model(String),
}

/// The learned models, as written on `/score/models/...`.
#[derive(Clone, Debug, Default)]
pub struct Models {
    pub transits: Vec<TransitModel>,
    pub classes: Vec<ClassModel>,
    pub sizes: Vec<SizeModel>,
    pub colours: Vec<ColourModel>,
    pub links: Vec<LinkModel>,
    pub ends: Vec<EndModel>,
}

/// What `score --learn` makes: the models and what an apply needs besides them (a model file).
#[derive(Clone, Debug, Default)]
pub struct Learned {
    pub models: Models,
    pub summary: ModelSummary,
    /// The training labels: tracklet id → probe vehicle id (not in a model file: an apply does not need them).
    pub training: BTreeMap<String, u64>,
    /// Sorted by code (the model file's provenance has them).
    pub diagnostics: Vec<Diagnostic>,
}

/// What the stage makes.
#[derive(Clone, Debug, Default)]
pub struct ScoreOutput {
    /// Sorted by (start_ns, tracklet_id).
    pub tracklets: Vec<TrackletScore>,
    /// Sorted by (from_tracklet_id, to_tracklet_id).
    pub links: Vec<LinkScore>,
    pub models: Models,
    pub summary: ScoreSummary,
    /// The training labels: tracklet id → probe vehicle id.
    pub training: BTreeMap<String, u64>,
    /// Candidate links between cameras drawn on the ground, in time order.
    pub viz: Vec<(u64, SceneUpdate)>,
    /// Sorted by code.
    pub diagnostics: Vec<Diagnostic>,
}

/// What an apply makes for a block of from-cameras.
#[derive(Clone, Debug, Default)]
pub struct Applied {
    /// The block's own tracklets, sorted by (start_ns, tracklet_id).
    pub tracklets: Vec<TrackletScore>,
    /// The candidates from the block's tracklets, sorted by (from_tracklet_id, to_tracklet_id).
    pub links: Vec<LinkScore>,
    /// The block's counts (tracklets and links its own, the training counts the model's).
    pub summary: ScoreSummary,
    /// Sorted by code.
    pub diagnostics: Vec<Diagnostic>,
}

/// Runs the stage: checks the input, learns the models, finds and scores the candidates. The same as
/// [`learn`] and then [`apply`] to every camera, which is how it runs.
pub fn score(input: &ScoreInput<'_>, params: &ScoreParams) -> Result<ScoreOutput, ScoreError> {
    score_reporting(input, params, &mut |_| {})
}

/// The steps of [`learn`], in order, as progress names them.
pub const LEARN_STEPS: [&str; 4] = [
    "matching GPS probes",
    "learning transit, colour, class, size and end models",
    "finding the training candidates",
    "learning the link models",
];

/// The steps of [`apply`], in order.
pub const APPLY_STEPS: [&str; 3] = ["finding candidates", "scoring links", "scoring tracklets"];

/// The steps of [`score`]: learning's, applying's, and drawing the links.
pub const SCORE_STEPS: usize = LEARN_STEPS.len() + APPLY_STEPS.len() + 1;

/// [`score`], calling `step` with each of its [`SCORE_STEPS`] steps' names as the step begins.
pub fn score_reporting(
    input: &ScoreInput<'_>,
    params: &ScoreParams,
    step: &mut dyn FnMut(&'static str),
) -> Result<ScoreOutput, ScoreError> {
    let learned = learn_reporting(input, params, step)?;
    let every: Vec<&str> = input.cameras.iter().map(|c| c.camera_id.as_str()).collect();
    let applied = apply_reporting(&input.apply_input(), &every, &learned, params, step).map_err(ScoreError::Model)?;
    step("drawing the links");
    let mut diagnostics = Diagnostics::default();
    for d in learned.diagnostics.iter().chain(&applied.diagnostics) {
        diagnostics.add(&d.code, d.count, d.detail.clone());
    }
    let viz = viz::link_scene(&applied.links, &applied.tracklets, params.viz_lifetime_s);
    Ok(ScoreOutput {
        tracklets: applied.tracklets,
        links: applied.links,
        models: learned.models,
        summary: applied.summary,
        training: learned.training,
        viz,
        diagnostics: diagnostics.into_sorted(),
    })
}

/// Checks the tracklets: each of a camera of the scene, no id twice.
fn check_tracklets(cameras: &[Camera], tracklets: &[Tracklet]) -> Result<(), ScoreError> {
    let camera_index: std::collections::BTreeSet<&str> = cameras.iter().map(|c| c.camera_id.as_str()).collect();
    let mut seen = std::collections::HashSet::new();
    for (index, t) in tracklets.iter().enumerate() {
        if !camera_index.contains(t.camera_id.as_str()) {
            let known: Vec<&str> = camera_index.iter().copied().collect();
            return Err(ScoreError::UnknownCamera {
                index,
                tracklet_id: t.tracklet_id.clone(),
                camera_id: t.camera_id.clone(),
                known: known.join(", "),
            });
        }
        if !seen.insert(t.tracklet_id.as_str()) {
            return Err(ScoreError::DuplicateTracklet {
                index,
                tracklet_id: t.tracklet_id.clone(),
            });
        }
    }
    Ok(())
}

/// Tracklets in (start, id) order: the index every later step uses.
fn sorted(tracklets: &[Tracklet]) -> Vec<&Tracklet> {
    let mut sorted: Vec<&Tracklet> = tracklets.iter().collect();
    sorted.sort_by_key(|t| order_key(t));
    sorted
}

/// The order learning and scoring take tracklets in: (start, id).
fn order_key(t: &Tracklet) -> (u64, &str) {
    (t.start_ns, t.tracklet_id.as_str())
}

/// Tracklets in (start, id) order, each beside its path's facts (`facts[i]` of `tracklets[i]`).
fn sorted_with<'a>(tracklets: &'a [Tracklet], facts: &'a [PathFacts]) -> (Vec<&'a Tracklet>, Vec<&'a PathFacts>) {
    let mut order: Vec<usize> = (0..tracklets.len()).collect();
    order.sort_by_key(|&i| order_key(&tracklets[i]));
    order.iter().map(|&i| (&tracklets[i], &facts[i])).unzip()
}

/// `t` as learning holds it when its camera's coverage overlaps no other's: its path cut to the few
/// detections learning reads of it, beside what learning needs of the whole path. A city's tracklets held
/// so take a fraction of their memory; [`learn_cut`] of them gives [`learn`]'s models.
pub fn cut_for_learning(mut t: Tracklet) -> (Tracklet, PathFacts) {
    let mut facts = PathFacts::of(&t);
    candidates::cut_path(&mut t.path);
    t.mean_hsv_histogram.shrink_to_fit();
    facts.whole = false;
    (t, facts)
}

/// The cameras whose coverage overlaps another's ([`ModelSummary::overlapping_cameras`]), from the
/// tracklets and their paths' facts (`facts[i]` of `tracklets[i]`, the paths whole or cut): learning needs
/// these cameras' tracklets whole (their overlap candidates compare the paths).
pub fn overlapping_cameras(tracklets: &[Tracklet], facts: &[PathFacts], params: &ScoreParams) -> Vec<String> {
    let (tracklets, facts) = sorted_with(tracklets, facts);
    candidates::overlapping_cameras(
        candidates::ground_boxes(&tracklets, &facts),
        params.overlap_max_distance_m,
    )
    .into_keys()
    .collect()
}

/// Learns the models from every tracklet (`score --learn`): the training set, transit, class, size, colour
/// and end models, which cameras' coverages overlap, and the link models from the candidates of training
/// tracklets (with `Similarity::Paper`, their calibration on those candidates' terms).
pub fn learn(input: &ScoreInput<'_>, params: &ScoreParams) -> Result<Learned, ScoreError> {
    learn_reporting(input, params, &mut |_| {})
}

/// [`learn`], calling `step` with each of the [`LEARN_STEPS`] as it begins.
pub fn learn_reporting(
    input: &ScoreInput<'_>,
    params: &ScoreParams,
    step: &mut dyn FnMut(&'static str),
) -> Result<Learned, ScoreError> {
    use rayon::prelude::*;
    let facts: Vec<PathFacts> = input.tracklets.par_iter().map(PathFacts::of).collect();
    learn_cut_reporting(input, &facts, params, step)
}

/// [`learn`] of tracklets whose paths may be cut ([`cut_for_learning`]; `facts[i]` are what
/// `input.tracklets[i]`'s whole path gives), except those of the cameras whose coverage overlaps another's
/// ([`overlapping_cameras`]), which must be whole: the same models as [`learn`] of the whole tracklets.
pub fn learn_cut(input: &ScoreInput<'_>, facts: &[PathFacts], params: &ScoreParams) -> Result<Learned, ScoreError> {
    learn_cut_reporting(input, facts, params, &mut |_| {})
}

/// [`learn_cut`], calling `step` with each of the [`LEARN_STEPS`] as it begins.
pub fn learn_cut_reporting(
    input: &ScoreInput<'_>,
    facts: &[PathFacts],
    params: &ScoreParams,
    step: &mut dyn FnMut(&'static str),
) -> Result<Learned, ScoreError> {
    assert_eq!(facts.len(), input.tracklets.len(), "one PathFacts per tracklet");
    params.validate().map_err(ScoreError::Params)?;
    check_tracklets(input.cameras, input.tracklets)?;
    if !input.area_links.is_empty() && input.transits.is_empty() {
        return Err(ScoreError::NoTransits {
            links: input.area_links.len(),
        });
    }
    let mut diagnostics = Diagnostics::default();
    let (tracklets, facts) = sorted_with(input.tracklets, facts);
    let overlapping = candidates::overlapping_cameras(
        candidates::ground_boxes(&tracklets, &facts),
        params.overlap_max_distance_m,
    );
    if let Some((t, _)) = tracklets
        .iter()
        .zip(&facts)
        .find(|(t, f)| !f.whole && overlapping.contains_key(t.camera_id.as_str()))
    {
        return Err(ScoreError::Model(format!(
            "tracklet {} has its path cut, but camera {}'s coverage overlaps {}'s; expected the tracklets of overlapping cameras whole",
            t.tracklet_id,
            t.camera_id,
            overlapping[t.camera_id.as_str()].join(", ")
        )));
    }

    step(LEARN_STEPS[0]);
    let training = probes::match_probes(&tracklets, &facts, input.gps, params, &mut diagnostics);
    let camera_ids: Vec<&str> = input.cameras.iter().map(|c| c.camera_id.as_str()).collect();
    let speeds: Vec<f64> = tracklets
        .iter()
        .filter_map(|t| factors::half_squared_end_speed(t))
        .collect();
    let every = EveryTracklet {
        tracklets: tracklets.len() as u64,
        brightness: colour::brightness_sums(&tracklets, &camera_ids),
        class_labels: models::class_labels(tracklets.iter().copied()),
        velocity_sd_mps: factors::velocity_sd_mps(&speeds),
        overlapping,
    };
    fit(input, &tracklets, &training, every, params, diagnostics, step)
}

/// What learning reads of every tracklet, beside the training set and its candidates. A single pass takes
/// it from every tracklet; a sharded one from its camera blocks' parts ([`blocks`]).
pub(crate) struct EveryTracklet {
    pub tracklets: u64,
    /// Each camera's, in the scene's order.
    pub brightness: Vec<colour::BrightnessSums>,
    /// The labels the tracklets' class votes name.
    pub class_labels: std::collections::BTreeSet<String>,
    /// RMS per axis of the end velocities ([`factors::velocity_sd_mps`]).
    pub velocity_sd_mps: Option<f64>,
    /// Which cameras' coverages overlap ([`ModelSummary::overlapping_cameras`]).
    pub overlapping: BTreeMap<String, Vec<String>>,
}

/// The models from the training set (`training`: index into `tracklets` → probe vehicle) and what learning
/// reads of every tracklet. `tracklets` are in (start, id) order and hold at least the training tracklets,
/// the tracklets their candidates reach and every tracklet of an overlapping camera (whole): the
/// candidates are found among them.
pub(crate) fn fit(
    input: &ScoreInput<'_>,
    tracklets: &[&Tracklet],
    training: &BTreeMap<usize, u64>,
    every: EveryTracklet,
    params: &ScoreParams,
    mut diagnostics: Diagnostics,
    step: &mut dyn FnMut(&'static str),
) -> Result<Learned, ScoreError> {
    let histograms: u64 = every.brightness.iter().map(|b| b.count).sum();
    note_missing_models(every.tracklets, histograms, training.is_empty(), &mut diagnostics);
    step(LEARN_STEPS[1]);
    let geometry = models::Geometry::new(input, params);
    let transits = models::learn_transits(input, &geometry, params, &mut diagnostics);
    let colours = colour::learn(
        &every.brightness,
        tracklets,
        training,
        input.cameras,
        params,
        &mut diagnostics,
    );
    let classes = models::learn_classes(
        &every.class_labels,
        tracklets,
        training,
        input,
        params,
        &mut diagnostics,
    );
    let sizes = models::learn_sizes(tracklets, training, input.cameras);
    let ends = models::learn_ends(tracklets, training, &geometry, params);

    step(LEARN_STEPS[2]);
    let found = candidates::find(
        tracklets,
        |i| training.contains_key(&i),
        &transits,
        &every.overlapping,
        &geometry,
        params,
    );
    step(LEARN_STEPS[3]);
    let context = factors::Context::new(tracklets, &colours, &classes, &sizes, input.cameras, params);
    let mut links = factors::learn_links(
        &found,
        tracklets,
        &transits,
        training,
        &context,
        every.velocity_sd_mps,
        &mut diagnostics,
    );
    if params.similarity == Similarity::Paper {
        factors::fit_paper(&found, tracklets, &context, &mut links, &transits, training, params);
    }
    let training_vehicles: std::collections::BTreeSet<u64> = training.values().copied().collect();
    let summary = ModelSummary {
        similarity: params.similarity.name().into(),
        colour_normalisation: params.colour_normalisation,
        tracklets: every.tracklets,
        training_tracklets: training.len() as u64,
        training_vehicles: training_vehicles.len() as u64,
        transit_models: transits.len() as u64,
        overlapping_cameras: every.overlapping,
    };
    Ok(Learned {
        models: Models {
            transits,
            classes: classes.records(),
            sizes: sizes.records(input.cameras),
            colours: colours.records(),
            links: links.records(),
            ends: ends.records(),
        },
        summary,
        training: training
            .iter()
            .map(|(&i, &v)| (tracklets[i].tracklet_id.clone(), v))
            .collect(),
        diagnostics: diagnostics.into_sorted(),
    })
}

/// What an apply reads besides the learned models: the scene's geometry and the tracklets of the block's
/// neighbourhood ([`neighbourhood`]; more are allowed and change nothing).
pub struct ApplyInput<'a> {
    /// Every camera of the scene, in the scene's order.
    pub cameras: &'a [Camera],
    /// Any order.
    pub tracklets: &'a [Tracklet],
    pub areas: &'a [ImageArea],
    pub area_links: &'a [AreaLink],
}

/// The cameras whose tracklets the candidates from `block`'s tracklets can reach: the block's own
/// (rejoins), the cameras a transit model leads to from one of the block's exit areas (network links, up to
/// `max_hops` links: the models exist for those pairs), and the cameras whose coverage overlaps a block
/// camera's (overlaps). Sorted.
pub fn neighbourhood(block: &[&str], models: &Models, summary: &ModelSummary) -> Vec<String> {
    let mut out: std::collections::BTreeSet<String> = block.iter().map(|c| c.to_string()).collect();
    for m in &models.transits {
        if block.contains(&m.from_camera_id.as_str()) {
            out.insert(m.to_camera_id.clone());
        }
    }
    for c in block {
        out.extend(summary.overlapping_cameras.get(*c).into_iter().flatten().cloned());
    }
    out.into_iter().collect()
}

/// Applies the learned models to the candidates whose from-tracklet is of a camera of `block`
/// (`score --model`). The models are read back from their records, so a model file gives what the learning
/// pass had; the links are the single run's links from those tracklets, byte for byte. Fails, with what is
/// wrong, on records that do not make a model of these cameras.
pub fn apply(
    input: &ApplyInput<'_>,
    block: &[&str],
    learned: &Learned,
    params: &ScoreParams,
) -> Result<Applied, String> {
    apply_reporting(input, block, learned, params, &mut |_| {})
}

/// [`apply`], calling `step` with each of the [`APPLY_STEPS`] as it begins.
pub fn apply_reporting(
    input: &ApplyInput<'_>,
    block: &[&str],
    learned: &Learned,
    params: &ScoreParams,
    step: &mut dyn FnMut(&'static str),
) -> Result<Applied, String> {
    params.validate()?;
    let scene = ScoreInput {
        cameras: input.cameras,
        tracklets: input.tracklets,
        areas: input.areas,
        area_links: input.area_links,
        transits: &[],
        gps: &[],
        identities: &[],
    };
    let m = &learned.models;
    let classes = models::ClassModels::from_records(&m.classes, input.cameras)?;
    let sizes = models::SizeModels::from_records(&m.sizes, input.cameras)?;
    let colours = colour::ColourModels::from_records(&m.colours, input.cameras)?;
    let links = factors::LinkModels::from_records(&m.links)?;
    let ends = models::EndModels::from_records(&m.ends)?;
    for t in &m.transits {
        for camera in [&t.from_camera_id, &t.to_camera_id] {
            if !input.cameras.iter().any(|c| &c.camera_id == camera) {
                return Err(format!(
                    "an argus.TransitModel names camera {camera:?}, which is not a camera of the scene"
                ));
            }
        }
    }
    let mut diagnostics = Diagnostics::default();
    let tracklets = sorted(input.tracklets);
    let block: std::collections::BTreeSet<&str> = block.iter().copied().collect();
    let in_block: Vec<bool> = tracklets.iter().map(|t| block.contains(t.camera_id.as_str())).collect();
    let geometry = models::Geometry::new(&scene, params);
    step(APPLY_STEPS[0]);
    let found = candidates::find(
        &tracklets,
        |i| in_block[i],
        &m.transits,
        &learned.summary.overlapping_cameras,
        &geometry,
        params,
    );
    step(APPLY_STEPS[1]);
    let context = factors::Context::new(&tracklets, &colours, &classes, &sizes, input.cameras, params);
    let scored = factors::score_links(
        &found,
        &tracklets,
        &context,
        &links,
        &m.transits,
        params,
        &mut diagnostics,
    );
    let own: Vec<&Tracklet> = tracklets
        .iter()
        .zip(&in_block)
        .filter(|(_, &b)| b)
        .map(|(t, _)| *t)
        .collect();
    step(APPLY_STEPS[2]);
    let tracklet_scores = models::tracklet_scores(&own, &ends, &geometry, params);
    let mut links_by_kind: BTreeMap<String, u64> = BTreeMap::new();
    for l in &scored {
        *links_by_kind.entry(kind_name(l.kind).to_string()).or_default() += 1;
    }
    let summary = summary_of(&learned.summary, own.len() as u64, links_by_kind, scored.len() as u64);
    Ok(Applied {
        tracklets: tracklet_scores,
        links: scored,
        summary,
        diagnostics: diagnostics.into_sorted(),
    })
}

/// The summary of `tracklets` tracklets and their links, with the model's training counts.
fn summary_of(model: &ModelSummary, tracklets: u64, links_by_kind: BTreeMap<String, u64>, links: u64) -> ScoreSummary {
    ScoreSummary {
        similarity: model.similarity.clone(),
        colour_normalisation: model.colour_normalisation,
        tracklets,
        links_by_kind,
        links,
        links_per_tracklet: if tracklets == 0 {
            0.0
        } else {
            links as f64 / tracklets as f64
        },
        training_tracklets: model.training_tracklets,
        training_vehicles: model.training_vehicles,
        transit_models: model.transit_models,
    }
}

/// The summary of the whole from the apply shards' summaries (the counts added up, the per-tracklet rate
/// of the sums): what the single run writes. Fails, naming the shard, on shards of other models.
pub fn merge_summaries(parts: &[ScoreSummary]) -> Result<ScoreSummary, String> {
    let first = parts.first().ok_or("no summary to merge")?;
    let mut links_by_kind: BTreeMap<String, u64> = BTreeMap::new();
    let (mut tracklets, mut links) = (0u64, 0u64);
    for (k, p) in parts.iter().enumerate() {
        let model = |s: &ScoreSummary| {
            (
                s.similarity.clone(),
                s.colour_normalisation,
                s.training_tracklets,
                s.training_vehicles,
                s.transit_models,
            )
        };
        if model(p) != model(first) {
            return Err(format!(
                "shard {k}'s summary has another model's counts (training tracklets {}, vehicles {}, transit models {}) than shard 0's ({}, {}, {}); expected shards of one model",
                p.training_tracklets, p.training_vehicles, p.transit_models,
                first.training_tracklets, first.training_vehicles, first.transit_models
            ));
        }
        tracklets += p.tracklets;
        links += p.links;
        for (kind, n) in &p.links_by_kind {
            *links_by_kind.entry(kind.clone()).or_default() += n;
        }
    }
    let model = ModelSummary {
        similarity: first.similarity.clone(),
        colour_normalisation: first.colour_normalisation,
        tracklets,
        training_tracklets: first.training_tracklets,
        training_vehicles: first.training_vehicles,
        transit_models: first.transit_models,
        overlapping_cameras: BTreeMap::new(),
    };
    Ok(summary_of(&model, tracklets, links_by_kind, links))
}

/// The blocks of `shards` for an apply: the cameras in the order of their tracklets' ids (`camera/…`, so
/// that a block's links are a contiguous range of the single run's, which are sorted by id), camera i in
/// block i·N/C, blocks of consecutive cameras as even as they come.
pub fn camera_blocks(cameras: &[Camera], shards: usize) -> Vec<Vec<String>> {
    let mut ids: Vec<&str> = cameras.iter().map(|c| c.camera_id.as_str()).collect();
    ids.sort_by_key(|id| format!("{id}/"));
    let mut blocks = vec![Vec::new(); shards];
    for (i, id) in ids.iter().enumerate() {
        blocks[i * shards / ids.len()].push(id.to_string());
    }
    blocks
}

/// Says which models a scene cannot give (a scene without images or GPS, such as WILDTRACK with simulated
/// detections): their factors stay neutral rather than failing or being invented. `histograms`: the
/// tracklets with a colour histogram.
fn note_missing_models(tracklets: u64, histograms: u64, no_training: bool, diagnostics: &mut Diagnostics) {
    if tracklets > 0 && histograms == 0 {
        diagnostics.add(
            "colour_factor_neutral",
            tracklets,
            "no tracklet has a colour histogram (the scene's detections carry none: no images); the colour factor is \
             left out of every link (0)",
        );
    }
    if tracklets > 0 && no_training {
        diagnostics.add(
            "training_set_empty",
            tracklets,
            "no tracklet matched a GPS probe (none in /scene/gps): link priors, entry and exit probabilities, \
             location spreads, class and colour models keep their untrained defaults",
        );
    }
}

/// The snake_case name of a link kind, as in the records.
pub fn kind_name(kind: LinkKind) -> &'static str {
    match kind {
        LinkKind::Network => "network",
        LinkKind::Overlap => "overlap",
        LinkKind::Rejoin => "rejoin",
    }
}

/// ln(p / (1 − p)).
pub(crate) fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}
