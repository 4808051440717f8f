//! The metrics of a replay (`argus eval replay`), computed from its records alone: the paper's two —
//! the relative size increase of observed targets and the mean delay of first acquisition — plus the
//! share of target-frames observed, the tracks started and lost (by reason) and the mean entropy of the
//! tracks' estimates.

use crate::log::record::Record;
use crate::replay::params::Strategy;
use crate::replay::record::{ReplayCamera, ReplayFrame, ReplayTarget, ReplayTrack, TrackStatus};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The metrics of one replay (`/metrics/replay`, one record).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayMetrics {
    /// The controller of the replay (from its frames), absent for a replay without frames.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strategy: Option<Strategy>,
    pub frames: u64,
    /// Ground-truth targets in the replayed frames.
    pub targets: u64,
    /// Targets that were inside some camera's maximal field of view (the full frame, not occluded) at
    /// least once.
    pub targets_in_view: u64,
    /// Targets observed (detected) at least once.
    pub targets_acquired: u64,
    /// The paper's relative size increase: per observed target, its largest observed area (in the zoomed
    /// image) over the same box's area at zoom 1, averaged over the observed targets (1 = never zoomed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_size_increase: Option<f64>,
    /// The paper's mean delay of first acquisition: frames from a target's first frame inside some camera's
    /// maximal view to its first detection, averaged over the acquired targets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_acquisition_delay_frames: Option<f64>,
    /// Targets in view at some time but never detected (not in the mean delay).
    pub never_acquired: u64,
    /// Target-frames inside some camera's maximal view, and how many of them were observed.
    pub target_frames_in_view: u64,
    pub target_frames_observed: u64,
    /// target_frames_observed / target_frames_in_view.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observed_share: Option<f64>,
    pub tracks_started: u64,
    pub tracks_lost: u64,
    /// Lost tracks by reason (the track statuses' names), sorted.
    pub tracks_lost_by_reason: BTreeMap<String, u64>,
    /// Mean differential entropy of the tracks' estimates over track-frames, nats.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_entropy_nats: Option<f64>,
    /// Mean zoom over camera-frames.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_zoom: Option<f64>,
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

fn status_name(s: TrackStatus) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The metrics of a replay's records (any order within each slice; each is read by frame).
pub fn replay_metrics(
    frames: &[ReplayFrame],
    cameras: &[ReplayCamera],
    tracks: &[ReplayTrack],
    targets: &[ReplayTarget],
) -> ReplayMetrics {
    // Per target: first frame in view, first frame observed, largest area ratio.
    #[derive(Default)]
    struct Life {
        first_in_view: Option<u64>,
        first_observed: Option<u64>,
        best_ratio: Option<f64>,
    }
    let mut lives: BTreeMap<u64, Life> = BTreeMap::new();
    let (mut in_view, mut observed) = (0u64, 0u64);
    for t in targets {
        let life = lives.entry(t.target_id).or_default();
        let visible = !t.visible_in.is_empty();
        let seen = !t.observed_by.is_empty();
        if visible {
            in_view += 1;
            life.first_in_view = Some(life.first_in_view.map_or(t.frame, |f| f.min(t.frame)));
        }
        if seen {
            observed += u64::from(visible);
            life.first_observed = Some(life.first_observed.map_or(t.frame, |f| f.min(t.frame)));
        }
        if let (Some(a), Some(a1)) = (t.apparent_area_px2, t.area_at_zoom_1_px2) {
            if a1 > 0.0 {
                let r = a / a1;
                life.best_ratio = Some(life.best_ratio.map_or(r, |b: f64| b.max(r)));
            }
        }
    }
    let ratios: Vec<f64> = lives.values().filter_map(|l| l.best_ratio).collect();
    let delays: Vec<f64> = lives
        .values()
        .filter_map(|l| Some(l.first_observed?.saturating_sub(l.first_in_view?) as f64))
        .collect();
    let never = lives
        .values()
        .filter(|l| l.first_in_view.is_some() && l.first_observed.is_none())
        .count() as u64;
    let mut lost_by_reason: BTreeMap<String, u64> = BTreeMap::new();
    for t in tracks {
        if !matches!(t.status, TrackStatus::Started | TrackStatus::Tracked) {
            *lost_by_reason.entry(status_name(t.status)).or_default() += 1;
        }
    }
    let entropies: Vec<f64> = tracks.iter().map(|t| t.entropy_nats).collect();
    let zooms: Vec<f64> = cameras.iter().map(|c| c.setting.zoom).collect();
    ReplayMetrics {
        strategy: frames.first().map(|f| f.strategy),
        frames: frames.len() as u64,
        targets: lives.len() as u64,
        targets_in_view: lives.values().filter(|l| l.first_in_view.is_some()).count() as u64,
        targets_acquired: lives.values().filter(|l| l.first_observed.is_some()).count() as u64,
        relative_size_increase: mean(&ratios),
        mean_acquisition_delay_frames: mean(&delays),
        never_acquired: never,
        target_frames_in_view: in_view,
        target_frames_observed: observed,
        observed_share: (in_view > 0).then(|| observed as f64 / in_view as f64),
        tracks_started: frames.iter().map(|f| f.tracks_started).sum(),
        tracks_lost: frames.iter().map(|f| f.tracks_lost).sum(),
        tracks_lost_by_reason: lost_by_reason,
        mean_entropy_nats: mean(&entropies),
        mean_zoom: mean(&zooms),
    }
}

impl Record for ReplayMetrics {
    const SCHEMA_NAME: &'static str = "argus.ReplayMetrics";
    fn examples() -> Vec<Self> {
        vec![ReplayMetrics {
            strategy: Some(Strategy::Mi),
            frames: 40,
            targets: 4,
            targets_in_view: 4,
            targets_acquired: 3,
            relative_size_increase: Some(17.5),
            mean_acquisition_delay_frames: Some(1.3),
            never_acquired: 1,
            target_frames_in_view: 150,
            target_frames_observed: 120,
            observed_share: Some(0.8),
            tracks_started: 4,
            tracks_lost: 1,
            tracks_lost_by_reason: BTreeMap::from([("lost_unobserved".to_string(), 1)]),
            mean_entropy_nats: Some(-2.5),
            mean_zoom: Some(3.1),
        }]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(frame: u64, id: u64, visible: bool, observed: bool, ratio: Option<f64>) -> ReplayTarget {
        ReplayTarget {
            t_ns: frame * 200_000_000,
            frame,
            target_id: id,
            point_in_world_m: [0.0, 0.0],
            visible_in: if visible { vec!["cam_1".into()] } else { Vec::new() },
            observed_by: if observed { vec!["cam_1".into()] } else { Vec::new() },
            tracked: observed,
            apparent_area_px2: ratio.map(|r| 100.0 * r),
            area_at_zoom_1_px2: ratio.map(|_| 100.0),
        }
    }

    #[test]
    fn delay_size_and_share_from_hand_made_records() {
        let targets = vec![
            // Target 1: in view from frame 0, detected at frame 2, seen at 4× area then 9×.
            target(0, 1, true, false, None),
            target(1, 1, true, false, None),
            target(2, 1, true, true, Some(4.0)),
            target(3, 1, true, true, Some(9.0)),
            // Target 2: out of view, then in view at 2 and detected at once at 1× area.
            target(1, 2, false, false, None),
            target(2, 2, true, true, Some(1.0)),
            // Target 3: in view, never detected.
            target(3, 3, true, false, None),
        ];
        let m = replay_metrics(&[], &[], &[], &targets);
        assert_eq!(m.targets, 3);
        assert_eq!(m.targets_acquired, 2);
        assert_eq!(m.never_acquired, 1);
        assert_eq!(m.mean_acquisition_delay_frames, Some(1.0)); // (2 + 0) / 2
        assert_eq!(m.relative_size_increase, Some(5.0)); // (9 + 1) / 2
        assert_eq!((m.target_frames_in_view, m.target_frames_observed), (6, 3));
        assert_eq!(m.observed_share, Some(0.5));
    }
}
