//! `score --learn` past one machine: a part per block of cameras, then one reduce that fits the models
//! from the parts, giving the single pass's models exactly.
//!
//! What each learner reads decides what a block's part holds:
//! - *per camera, so exact in a block:* the probe matching (a camera's tracklets against the GPS fixes on
//!   its ground), the colour brightness sums (in the (start, id) order of the camera's tracklets), the
//!   ground boxes, the class labels, the tracklet counts;
//! - *across every tracklet:* the spread of the end velocities, a floating sum in (start, id) order: each
//!   block writes each of its tracklets' term, and the reduce adds them in that order;
//! - *from the training set and its candidates:* everything else. A block writes its training tracklets
//!   (cut, [`super::cut_for_learning`]) with their labels and the tracklets their network and rejoin
//!   candidates reach (found among the block's neighbourhood: the cameras a transit model leads to), of
//!   which the models read only what the candidate search does (but with `--similarity paper`, whose
//!   calibration scores every training candidate).
//!
//! The reduce holds the union of the blocks' tracklets (the training set and its candidates' ends) and,
//! whole, every tracklet of the cameras whose coverage overlaps another's (known only once every block's
//! box is: their overlap candidates are found by the reduce). The candidates found among those tracklets
//! are the single pass's (a candidate is decided by its two tracklets alone), in the same order (the
//! tracklets' (start, id) order is kept), so [`super::fit`] adds every sum in the single pass's order.

use super::candidates;
use super::colour::{self, BrightnessSums};
use super::factors;
use super::models;
use super::probes;
use super::record::{LearnCamera, LearnLabel, LearnSpeed, TransitModel};
use super::{check_tracklets, sorted, sorted_with, EveryTracklet, Learned, PathFacts, ScoreError, ScoreInput};
use super::{ScoreParams, LEARN_STEPS};
use crate::log::{Diagnostic, Diagnostics};
use crate::tracklets::Tracklet;
use std::collections::{BTreeMap, BTreeSet};

/// What a block of cameras learns for the reduce ([`learn_block`]).
#[derive(Clone, Debug, Default)]
pub struct BlockPart {
    /// The block's training tracklets, as given (cut or whole), in (start, id) order.
    pub tracklets: Vec<Tracklet>,
    /// The other tracklets the training tracklets' network and rejoin candidates reach, in (start, id)
    /// order: as given with `Similarity::Paper` (its calibration scores every training candidate), else
    /// only what the candidate search reads of them ([`reached`]; the models read only the candidates
    /// whose ends are both training tracklets, and count the others).
    pub reached: Vec<Tracklet>,
    /// The block's training labels, in the tracklets' order.
    pub labels: Vec<LearnLabel>,
    /// Each of the block's cameras, in the block's order.
    pub cameras: Vec<LearnCamera>,
    /// Each of the block's tracklets with an end velocity, in (start, id) order.
    pub speeds: Vec<LearnSpeed>,
    /// The probe matching's, sorted by code.
    pub diagnostics: Vec<Diagnostic>,
}

/// The transit models learned from the scene's GPS transits (the tracklets are not read): what a block
/// needs to know its neighbourhood before it reads any tracklet.
pub fn transit_models(input: &ScoreInput<'_>, params: &ScoreParams) -> Vec<TransitModel> {
    let geometry = models::Geometry::new(input, params);
    models::learn_transits(input, &geometry, params, &mut Diagnostics::default())
}

/// The cameras whose tracklets a block's learning reads: the block's own and those a transit model leads
/// to from them. Sorted.
pub fn learn_neighbourhood(block: &[&str], transits: &[TransitModel]) -> Vec<String> {
    let mut out: BTreeSet<String> = block.iter().map(|c| c.to_string()).collect();
    out.extend(
        transits
            .iter()
            .filter(|m| block.contains(&m.from_camera_id.as_str()))
            .map(|m| m.to_camera_id.clone()),
    );
    out.into_iter().collect()
}

/// A block's part of learning (`score --learn --shards N --shard K`). `input.tracklets` are at least those
/// of [`learn_neighbourhood`] (cut or whole; `facts[i]` are what `input.tracklets[i]`'s whole path
/// gives), `input.gps` at least the fixes on the block cameras' ground ([`super::Grounds`] of the block's
/// tracklets).
pub fn learn_block(
    input: &ScoreInput<'_>,
    facts: &[PathFacts],
    block: &[&str],
    params: &ScoreParams,
) -> Result<BlockPart, ScoreError> {
    assert_eq!(facts.len(), input.tracklets.len(), "one PathFacts per tracklet");
    params.validate().map_err(ScoreError::Params)?;
    check_tracklets(input.cameras, input.tracklets)?;
    if !input.area_links.is_empty() && input.transits.is_empty() {
        return Err(ScoreError::NoTransits {
            links: input.area_links.len(),
        });
    }
    let (tracklets, facts) = sorted_with(input.tracklets, facts);
    let in_block: BTreeSet<&str> = block.iter().copied().collect();
    let own: Vec<usize> = (0..tracklets.len())
        .filter(|&i| in_block.contains(tracklets[i].camera_id.as_str()))
        .collect();
    let own_tracklets: Vec<&Tracklet> = own.iter().map(|&i| tracklets[i]).collect();
    let own_facts: Vec<&PathFacts> = own.iter().map(|&i| facts[i]).collect();
    let mut diagnostics = Diagnostics::default();
    let training: BTreeMap<usize, u64> =
        probes::match_probes(&own_tracklets, &own_facts, input.gps, params, &mut diagnostics)
            .into_iter()
            .map(|(k, v)| (own[k], v))
            .collect();
    let geometry = models::Geometry::new(input, params);
    let transits = models::learn_transits(input, &geometry, params, &mut Diagnostics::default());
    let found = candidates::find(
        &tracklets,
        |i| training.contains_key(&i),
        &transits,
        &BTreeMap::new(),
        &geometry,
        params,
    );
    let reached: BTreeSet<usize> = found
        .iter()
        .map(|c| c.to)
        .filter(|i| !training.contains_key(i))
        .collect();

    let boxes = candidates::ground_boxes(&own_tracklets, &own_facts);
    let sums = colour::brightness_sums(&own_tracklets, block);
    let cameras = block
        .iter()
        .zip(&sums)
        .map(|(&c, s)| {
            let of_camera = own_tracklets.iter().copied().filter(|t| t.camera_id == c);
            LearnCamera {
                camera_id: c.to_string(),
                tracklets: of_camera.clone().count() as u64,
                ground_box_m: boxes.get(c).copied().flatten(),
                class_labels: models::class_labels(of_camera).into_iter().collect(),
                histograms: s.count,
                saturation_sum: s.saturation,
                value_sum: s.value,
                grey_hue_sums: s.grey_hue.to_vec(),
                grey_sum: s.grey,
            }
        })
        .collect();
    let speeds = own_tracklets
        .iter()
        .filter_map(|t| {
            factors::half_squared_end_speed(t).map(|v| LearnSpeed {
                tracklet_id: t.tracklet_id.clone(),
                start_ns: t.start_ns,
                half_squared_speed_m2ps2: v,
            })
        })
        .collect();
    let whole = params.similarity == super::Similarity::Paper;
    Ok(BlockPart {
        tracklets: training.keys().map(|&i| tracklets[i].clone()).collect(),
        reached: reached
            .iter()
            .map(|&i| {
                if whole {
                    tracklets[i].clone()
                } else {
                    self::reached(tracklets[i])
                }
            })
            .collect(),
        labels: training
            .iter()
            .map(|(&i, &v)| LearnLabel {
                tracklet_id: tracklets[i].tracklet_id.clone(),
                vehicle_id: v,
            })
            .collect(),
        cameras,
        speeds,
        diagnostics: diagnostics.into_sorted(),
    })
}

/// What the candidate search reads of a tracklet a candidate reaches (its ids, times, frames, areas, ground
/// end points, counts and first detection: [`models::Geometry::end_kind`] of its start): the reduce's
/// candidates from the training set are the same with it as with the whole tracklet.
fn reached(t: &Tracklet) -> Tracklet {
    Tracklet {
        tracklet_id: t.tracklet_id.clone(),
        camera_id: t.camera_id.clone(),
        start_ns: t.start_ns,
        end_ns: t.end_ns,
        first_frame: t.first_frame,
        last_frame: t.last_frame,
        enter_area_id: t.enter_area_id.clone(),
        exit_area_id: t.exit_area_id.clone(),
        start_point_in_world_m: t.start_point_in_world_m,
        end_point_in_world_m: t.end_point_in_world_m,
        path: t.path.first().cloned().into_iter().collect(),
        class_votes: BTreeMap::new(),
        size_m: None,
        mean_hsv_histogram: Vec::new(),
        detection_count: t.detection_count,
        span_frames: t.span_frames,
        miss_rate: t.miss_rate,
    }
}

/// Which cameras' coverages overlap ([`super::ModelSummary::overlapping_cameras`]), from every block's
/// cameras: the reduce reads these cameras' tracklets whole.
pub fn overlapping_of(cameras: &[LearnCamera], params: &ScoreParams) -> BTreeMap<String, Vec<String>> {
    candidates::overlapping_cameras(
        cameras
            .iter()
            .filter(|c| c.tracklets > 0)
            .map(|c| (c.camera_id.as_str(), c.ground_box_m)),
        params.overlap_max_distance_m,
    )
}

/// The tracklets the reduce learns from: the blocks' training tracklets, the tracklets they reach that are
/// no block's training tracklet (once), and every tracklet of the [`overlapping_of`] cameras, `whole`, in
/// place of theirs. Any order.
pub fn reduce_tracklets(
    training: Vec<Tracklet>,
    mut reached: Vec<Tracklet>,
    overlapping: &BTreeMap<String, Vec<String>>,
    whole: Vec<Tracklet>,
) -> Vec<Tracklet> {
    let ids: BTreeSet<&str> = training.iter().map(|t| t.tracklet_id.as_str()).collect();
    reached.sort_by(|a, b| a.tracklet_id.cmp(&b.tracklet_id));
    reached.dedup_by(|a, b| a.tracklet_id == b.tracklet_id);
    reached.retain(|t| !ids.contains(t.tracklet_id.as_str()));
    drop(ids);
    let mut out = training;
    out.append(&mut reached);
    out.retain(|t| !overlapping.contains_key(&t.camera_id));
    out.extend(whole);
    out
}

/// The reduce: the models from every block's part, as [`super::learn`] of every tracklet learns them.
/// `input.tracklets` are [`reduce_tracklets`]; `cameras`, `speeds`, `labels` and `diagnostics` the
/// blocks' (any order). Fails, saying what is wrong, on parts that do not make one learning of the scene.
pub fn learn_from_blocks(
    input: &ScoreInput<'_>,
    cameras: &[LearnCamera],
    mut speeds: Vec<LearnSpeed>,
    labels: &[LearnLabel],
    diagnostics: &[Diagnostic],
    params: &ScoreParams,
    step: &mut dyn FnMut(&'static str),
) -> Result<Learned, ScoreError> {
    params.validate().map_err(ScoreError::Params)?;
    check_tracklets(input.cameras, input.tracklets)?;
    if !input.area_links.is_empty() && input.transits.is_empty() {
        return Err(ScoreError::NoTransits {
            links: input.area_links.len(),
        });
    }
    let part = |c: &str| cameras.iter().find(|p| p.camera_id == c);
    let mut brightness = Vec::with_capacity(input.cameras.len());
    for camera in input.cameras {
        let c = part(&camera.camera_id).ok_or_else(|| {
            ScoreError::Model(format!(
                "no block has camera {}; expected a part of every camera of the scene",
                camera.camera_id
            ))
        })?;
        let grey_hue: [f64; 8] = c.grey_hue_sums.as_slice().try_into().map_err(|_| {
            ScoreError::Model(format!(
                "camera {}: {} grey hue sums; expected 8",
                c.camera_id,
                c.grey_hue_sums.len()
            ))
        })?;
        brightness.push(BrightnessSums {
            saturation: c.saturation_sum,
            value: c.value_sum,
            count: c.histograms,
            grey_hue,
            grey: c.grey_sum,
        });
    }
    let tracklets = sorted(input.tracklets);
    let index: BTreeMap<&str, usize> = tracklets
        .iter()
        .enumerate()
        .map(|(i, t)| (t.tracklet_id.as_str(), i))
        .collect();
    let mut training = BTreeMap::new();
    for l in labels {
        let &i = index.get(l.tracklet_id.as_str()).ok_or_else(|| {
            ScoreError::Model(format!(
                "training tracklet {} is not among the blocks' tracklets; expected each block's training tracklets beside its labels",
                l.tracklet_id
            ))
        })?;
        training.insert(i, l.vehicle_id);
    }
    speeds.sort_by(|a, b| (a.start_ns, &a.tracklet_id).cmp(&(b.start_ns, &b.tracklet_id)));
    let terms: Vec<f64> = speeds.iter().map(|s| s.half_squared_speed_m2ps2).collect();
    drop(speeds);
    let mut class_labels = BTreeSet::new();
    for c in cameras {
        class_labels.extend(c.class_labels.iter().cloned());
    }
    let every = EveryTracklet {
        tracklets: cameras.iter().map(|c| c.tracklets).sum(),
        brightness,
        class_labels,
        velocity_sd_mps: factors::velocity_sd_mps(&terms),
        overlapping: overlapping_of(cameras, params),
    };
    let mut sums = Diagnostics::default();
    for d in diagnostics {
        sums.add(&d.code, d.count, d.detail.clone());
    }
    step(LEARN_STEPS[0]);
    super::fit(input, &tracklets, &training, every, params, sums, step)
}
