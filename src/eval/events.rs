//! Frame-by-frame matching of ground truth to hypotheses and the event counts it yields, as
//! py-motmetrics 1.4.0's `MOTAccumulator.update` produces them (CLEAR-MOT, Bernardin & Stiefelhagen 2008):
//!
//! 1. an object keeps the hypothesis it was last matched to when that hypothesis is present, still free
//!    and within the distance threshold (a MATCH);
//! 2. the remaining objects and hypotheses are matched by a minimum-cost assignment: as many pairs as
//!    the threshold allows, then the smallest total distance; a pair whose object was last matched to
//!    another hypothesis is a SWITCH, otherwise a MATCH;
//! 3. unmatched objects are MISSes, unmatched hypotheses false positives (FP).
//!
//! Alongside, it counts per object its frames and tracked frames (for mostly tracked / lost and
//! fragmentations) and per (object, hypothesis) the frames within the threshold (for the identity
//! measures).

use crate::eval::assignment::assignment_with_forbidden_pairs;
// Maps and sets keyed by ids (from files, not from an adversary), only looked up.
use crate::hash::{FastMap as HashMap, FastSet as HashSet};

/// Per ground-truth object: how often it was seen and tracked, and its fragmentations so far.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ObjectTrack {
    /// Frames the object is in.
    pub frames: u64,
    /// Frames it was matched (MATCH or SWITCH).
    pub tracked: u64,
    /// Tracked → missed transitions followed by a tracked frame (py-motmetrics' `num_fragmentations`).
    pub fragmentations: u64,
    /// It is in a run of misses that began after it was first tracked.
    in_gap: bool,
}

/// The state py-motmetrics' accumulator keeps between frames, and the counts so far.
#[derive(Debug, Default)]
pub(crate) struct Accumulator {
    /// Object → the hypothesis it was last matched to (`m`); never cleared, as in py-motmetrics.
    last_hypothesis_of: HashMap<u64, u64>,
    /// Hypothesis → the object it was last matched to by the assignment step (`res_m`).
    last_object_of: HashMap<u64, u64>,
    /// Objects matched at least once (`last_match`).
    matched_objects: HashSet<u64>,
    /// Hypotheses matched at least once (`hypHistory`).
    matched_hypotheses: HashSet<u64>,
    pub objects: HashMap<u64, ObjectTrack>,
    /// Frames each hypothesis is in.
    pub hypothesis_frames: HashMap<u64, u64>,
    /// Frames each (object, hypothesis) pair is within the threshold.
    pub pair_frames: HashMap<(u64, u64), u64>,
    pub num_frames: u64,
    pub num_matches: u64,
    pub num_switches: u64,
    pub num_transfer: u64,
    pub num_ascend: u64,
    pub num_migrate: u64,
    pub num_false_positives: u64,
    pub num_misses: u64,
    /// Sum of the distances of MATCH and SWITCH events.
    pub sum_matched_distance: f64,
    /// When set, every MATCH and SWITCH as (frame index from 0, object, hypothesis), in event order.
    pub matches: Option<Vec<(usize, u64, u64)>>,
    // Per-frame scratch space, kept to avoid allocations.
    object_done: Vec<bool>,
    hypothesis_done: Vec<bool>,
    open: Vec<Option<f64>>,
}

impl Accumulator {
    /// One frame: ids of the objects and hypotheses present (each id once per side) and the row-major
    /// `objects × hypotheses` distances, `None` where a pair may not be matched.
    pub fn update(&mut self, oids: &[u64], hids: &[u64], dist: &[Option<f64>]) {
        let (no, nh) = (oids.len(), hids.len());
        debug_assert_eq!(dist.len(), no * nh);
        self.num_frames += 1;
        for &o in oids {
            self.objects.entry(o).or_default().frames += 1;
        }
        for &h in hids {
            *self.hypothesis_frames.entry(h).or_default() += 1;
        }
        for (i, &o) in oids.iter().enumerate() {
            for (j, &h) in hids.iter().enumerate() {
                if dist[i * nh + j].is_some() {
                    *self.pair_frames.entry((o, h)).or_default() += 1;
                }
            }
        }

        self.object_done.clear();
        self.object_done.resize(no, false);
        self.hypothesis_done.clear();
        self.hypothesis_done.resize(nh, false);

        if no > 0 && nh > 0 {
            // 1. Keep previous correspondences that are still valid, in the objects' order.
            for (i, &o) in oids.iter().enumerate() {
                let Some(&h_prev) = self.last_hypothesis_of.get(&o) else {
                    continue;
                };
                let Some(j) = (0..nh).find(|&j| !self.hypothesis_done[j] && hids[j] == h_prev) else {
                    continue;
                };
                if let Some(d) = dist[i * nh + j] {
                    self.object_done[i] = true;
                    self.hypothesis_done[j] = true;
                    self.num_matches += 1;
                    self.sum_matched_distance += d;
                    self.matched_objects.insert(o);
                    self.matched_hypotheses.insert(h_prev);
                    self.track(o, true);
                    if let Some(m) = &mut self.matches {
                        m.push((self.num_frames as usize - 1, o, h_prev));
                    }
                }
            }

            // 2. Assign the rest; rows and columns already matched take no part.
            self.open.clear();
            self.open.extend(dist.iter().enumerate().map(|(k, d)| {
                let (i, j) = (k / nh, k % nh);
                if self.object_done[i] || self.hypothesis_done[j] {
                    None
                } else {
                    *d
                }
            }));
            for (i, j) in assignment_with_forbidden_pairs(&self.open, no, nh) {
                let (o, h) = (oids[i], hids[j]);
                let d = self.open[i * nh + j].expect("the assignment returns allowed pairs only");
                let is_switch = self.last_hypothesis_of.get(&o).is_some_and(|&prev| prev != h);
                if is_switch && !self.matched_hypotheses.contains(&h) {
                    self.num_ascend += 1;
                }
                let is_transfer = self.last_object_of.get(&h).is_some_and(|&prev| prev != o);
                if is_transfer {
                    if !self.matched_objects.contains(&o) {
                        self.num_migrate += 1;
                    }
                    self.num_transfer += 1;
                }
                self.matched_hypotheses.insert(h);
                self.matched_objects.insert(o);
                if is_switch {
                    self.num_switches += 1;
                } else {
                    self.num_matches += 1;
                }
                self.sum_matched_distance += d;
                self.object_done[i] = true;
                self.hypothesis_done[j] = true;
                self.last_hypothesis_of.insert(o, h);
                self.last_object_of.insert(h, o);
                self.track(o, true);
                if let Some(m) = &mut self.matches {
                    m.push((self.num_frames as usize - 1, o, h));
                }
            }
        }

        // 3. Misses and false positives.
        for (i, &o) in oids.iter().enumerate() {
            if !self.object_done[i] {
                self.num_misses += 1;
                self.track(o, false);
            }
        }
        self.num_false_positives += self.hypothesis_done.iter().filter(|&&done| !done).count() as u64;
    }

    /// Records whether an object present in this frame was tracked, and counts a fragmentation when a
    /// run of misses after its first tracked frame ends in a tracked frame.
    fn track(&mut self, o: u64, tracked: bool) {
        let t = self
            .objects
            .get_mut(&o)
            .expect("objects of the frame are counted first");
        if tracked {
            if t.in_gap {
                t.fragmentations += 1;
                t.in_gap = false;
            }
            t.tracked += 1;
        } else if t.tracked > 0 {
            t.in_gap = true;
        }
    }
}
