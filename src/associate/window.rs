//! One time window of the scores, for a network too large for one job: the scores' time span (first
//! tracklet start to last tracklet end) is cut into N equal cores, window K is core K widened by an overlap
//! on each side, and its network is the tracklets whose time span meets the window and the links between
//! them. The window is solved as the whole would be ([`super::associate`]); it owns the tracklets that end
//! in its core, and [`super::stitch`] takes from it their decisions (on a trajectory or not, and the link
//! out of each). The links are seen one at a time ([`Window::take`]), so that a window job holds only its
//! window's links.

use super::record::AssociateWindow;
use super::AssociateError;
use crate::hash::FastMap;
use crate::log::json_bytes;
use crate::score::{LinkScore, TrackletScore};

/// Which window of how many, and how far it reaches past its core.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowSpec {
    pub windows: u64,
    pub window: u64,
    pub overlap_s: f64,
}

impl WindowSpec {
    pub fn validate(&self) -> Result<(), String> {
        if self.windows == 0 {
            return Err("--windows 0: expected at least 1 window".into());
        }
        if self.window >= self.windows {
            return Err(format!(
                "--window {} names no window of --windows {}: expected 0 to {}",
                self.window,
                self.windows,
                self.windows - 1
            ));
        }
        if !(self.overlap_s.is_finite() && self.overlap_s >= 0.0) {
            return Err(format!(
                "--overlap-s {}: expected a finite number of seconds ≥ 0",
                self.overlap_s
            ));
        }
        Ok(())
    }
}

/// Where a tracklet stands to the window: in it or not, and owned (its end in the core) or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Place {
    inside: bool,
    owned: bool,
}

/// Window K of the scores: its bounds, which tracklets it holds and owns, and the links it has counted.
pub struct Window<'a> {
    record: AssociateWindow,
    place: FastMap<&'a str, Place>,
}

impl<'a> Window<'a> {
    /// The window `spec` of the scores' `tracklets` (all of them: the cores tile their time span).
    pub fn new(tracklets: &'a [TrackletScore], spec: &WindowSpec) -> Self {
        let first = tracklets.iter().map(|t| t.start_ns).min().unwrap_or(0);
        let last = tracklets.iter().map(|t| t.end_ns.max(t.start_ns)).max().unwrap_or(0);
        // Boundary k of N at first + ⌊k·(span)/N⌋, span = last + 1 − first: every end in [first, last] lies
        // in exactly one core, and the cores of one span are the same in every window.
        let span = u128::from(last - first) + 1;
        let bound = |k: u64| first + (u128::from(k) * span / u128::from(spec.windows)) as u64;
        let (core_start_ns, core_end_ns) = (bound(spec.window), bound(spec.window + 1));
        let overlap_ns = (spec.overlap_s * 1e9).round() as u64;
        let (start_ns, end_ns) = (
            core_start_ns.saturating_sub(overlap_ns),
            core_end_ns.saturating_add(overlap_ns),
        );
        let mut record = AssociateWindow {
            windows: spec.windows,
            window: spec.window,
            overlap_s: spec.overlap_s,
            core_start_ns,
            core_end_ns,
            start_ns,
            end_ns,
            tracklets: 0,
            links: 0,
            owned_tracklets: 0,
            owned_links: 0,
            cut_links: 0,
        };
        let place: FastMap<&str, Place> = tracklets
            .iter()
            .map(|t| {
                let p = Place {
                    inside: t.start_ns < end_ns && t.end_ns >= start_ns,
                    owned: (core_start_ns..core_end_ns).contains(&t.end_ns),
                };
                record.tracklets += u64::from(p.inside);
                record.owned_tracklets += u64::from(p.owned);
                (t.tracklet_id.as_str(), p)
            })
            .collect();
        Window { record, place }
    }

    /// Whether the tracklet is in the window.
    pub fn holds(&self, t: &TrackletScore) -> bool {
        self.place.get(t.tracklet_id.as_str()).is_some_and(|p| p.inside)
    }

    /// Whether the window owns the tracklet (it ends in the core).
    pub fn owns(&self, t: &TrackletScore) -> bool {
        self.place.get(t.tracklet_id.as_str()).is_some_and(|p| p.owned)
    }

    /// Whether the window must decode a link, given its JSON bytes: unless its `from_tracklet_id` names a
    /// tracklet outside the window. Such a link is neither in the window nor out of a tracklet it owns, so
    /// [`take`](Self::take) would pass it over; the window that owns its from-tracklet decodes and checks it
    /// (every link whose from-tracklet is known is decoded by at least that window, and a link that names
    /// no known tracklet, or whose bytes do not say, by every window, which refuses it as the whole does).
    pub fn decodes(&self, link: &[u8]) -> bool {
        let from = json_bytes::field(link, "from_tracklet_id").ok().flatten();
        let from = from.and_then(|v| json_bytes::string(v).ok().flatten());
        from.and_then(|id| self.place.get(id.as_ref()).copied())
            .is_none_or(|p| p.inside)
    }

    /// Whether link `index` of the scores is in the window (both its ends are), counting it; a link out of
    /// an owned tracklet to one outside the window is counted as cut. Refuses, as [`super::network`] does,
    /// a link whose end is not a tracklet or whose cost is not finite (the window sees every link once).
    pub fn take(&mut self, index: usize, l: &LinkScore) -> Result<bool, AssociateError> {
        let (from, to) = super::link_ends(index, l, |id| self.place.get(id).copied())?;
        let inside = from.inside && to.inside;
        self.record.links += u64::from(inside);
        if from.owned {
            self.record.owned_links += u64::from(inside);
            self.record.cut_links += u64::from(!inside);
        }
        Ok(inside)
    }

    /// The window's record, with the links counted so far.
    pub fn record(&self) -> &AssociateWindow {
        &self.record
    }
}
