//! Ground truth for measuring the score stage (never read by it): which target each tracklet is, the true
//! consecutive links, candidate recall and the AUC of a score.

use super::record::LinkScore;
use crate::scene::traffic::CrossCameraIdentity;
use crate::scene::Detection;
use crate::tracklets::Tracklet;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Each tracklet's global target: its detections are found among the scene's by camera, frame and box, and
/// their single-camera track ids mapped through the identities; the label is the target most of its
/// detections have, when more than half do. Tracklets of false alarms (no identity) have none.
pub fn label_tracklets(
    tracklets: &[Tracklet],
    detections: &[Detection],
    identities: &[CrossCameraIdentity],
) -> BTreeMap<String, u64> {
    let global: HashMap<(&str, u64), u64> = identities
        .iter()
        .map(|i| ((i.camera_id.as_str(), i.track_id), i.global_id))
        .collect();
    let key = |camera: &str, frame: u64, b: &crate::scene::BoxPx| -> (String, u64, [u64; 4]) {
        (
            camera.to_string(),
            frame,
            [b.left_px, b.top_px, b.width_px, b.height_px].map(f64::to_bits),
        )
    };
    // Looked up only, never iterated.
    let mut target: HashMap<(String, u64, [u64; 4]), u64> = HashMap::new();
    for d in detections {
        if let Some(g) = d.track_id.and_then(|t| global.get(&(d.camera_id.as_str(), t))) {
            target.insert(key(&d.camera_id, d.frame, &d.box_in_image), *g);
        }
    }
    let mut out = BTreeMap::new();
    for t in tracklets {
        let mut votes: BTreeMap<u64, usize> = BTreeMap::new();
        for p in &t.path {
            if let Some(g) = target.get(&key(&t.camera_id, p.frame, &p.box_in_image)) {
                *votes.entry(*g).or_default() += 1;
            }
        }
        if let Some((g, n)) = votes.iter().max_by_key(|(g, n)| (**n, std::cmp::Reverse(**g))) {
            if 2 * n > t.path.len() {
                out.insert(t.tracklet_id.clone(), *g);
            }
        }
    }
    out
}

/// The true consecutive links: per target, its tracklets in (start, id) order, each to the next.
pub fn true_links(tracklets: &[Tracklet], labels: &BTreeMap<String, u64>) -> BTreeSet<(String, String)> {
    let mut per_target: BTreeMap<u64, Vec<(u64, &str)>> = BTreeMap::new();
    for t in tracklets {
        if let Some(g) = labels.get(&t.tracklet_id) {
            per_target
                .entry(*g)
                .or_default()
                .push((t.start_ns, t.tracklet_id.as_str()));
        }
    }
    let mut out = BTreeSet::new();
    for list in per_target.values_mut() {
        list.sort();
        for w in list.windows(2) {
            out.insert((w[0].1.to_string(), w[1].1.to_string()));
        }
    }
    out
}

/// How many of the true links are candidates, and how many true links there are.
pub fn candidate_recall(links: &[LinkScore], truth: &BTreeSet<(String, String)>) -> (usize, usize) {
    let found = links
        .iter()
        .filter(|l| truth.contains(&(l.from_tracklet_id.clone(), l.to_tracklet_id.clone())))
        .count();
    (found, truth.len())
}

/// The area under the ROC curve of a score separating `positives` from `negatives` (Mann–Whitney, ties
/// counted half); 0.5 when either is empty.
pub fn auc(positives: &[f64], negatives: &[f64]) -> f64 {
    if positives.is_empty() || negatives.is_empty() {
        return 0.5;
    }
    let mut all: Vec<(f64, bool)> = positives
        .iter()
        .map(|&x| (x, true))
        .chain(negatives.iter().map(|&x| (x, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Sum of the positives' mid-ranks.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j < all.len() && all[j].0 == all[i].0 {
            j += 1;
        }
        let mid = (i + j + 1) as f64 / 2.0;
        rank_sum += mid * all[i..j].iter().filter(|x| x.1).count() as f64;
        i = j;
    }
    let (p, n) = (positives.len() as f64, negatives.len() as f64);
    (rank_sum - p * (p + 1.0) / 2.0) / (p * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_of_perfect_random_and_reversed_scores() {
        assert_eq!(auc(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(auc(&[1.0, 2.0], &[3.0, 4.0]), 0.0);
        assert_eq!(auc(&[1.0, 1.0], &[1.0, 1.0]), 0.5);
        assert!((auc(&[2.0, 4.0], &[1.0, 3.0]) - 0.75).abs() < 1e-12);
    }
}
