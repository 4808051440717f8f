//! Distances between a ground-truth object and a hypothesis, with the threshold past which the two may
//! not be paired. Both follow py-motmetrics' `iou_matrix` and `norm2squared_matrix` operation for
//! operation, so that a pair on the threshold falls on the same side.

use crate::scene::BoxPx;

/// `1 − IoU` of two boxes, in [0, 1]; 1 when they do not overlap. The box extents are computed as
/// `(left + width) − left`, as py-motmetrics does, not taken from the width.
pub fn iou_distance(a: &BoxPx, b: &BoxPx) -> f64 {
    1.0 - iou(a, b)
}

/// The intersection over union of two boxes, in [0, 1]; 0 when they do not overlap (the similarity of
/// HOTA, TrackEval's `_calculate_box_ious` operation for operation).
pub fn iou(a: &BoxPx, b: &BoxPx) -> f64 {
    let (ax0, ay0, ax1, ay1) = (a.left_px, a.top_px, a.left_px + a.width_px, a.top_px + a.height_px);
    let (bx0, by0, bx1, by1) = (b.left_px, b.top_px, b.left_px + b.width_px, b.top_px + b.height_px);
    let iw = (ax1.min(bx1) - ax0.max(bx0)).max(0.0);
    let ih = (ay1.min(by1) - ay0.max(by0)).max(0.0);
    let intersection = iw * ih;
    let area_a = (ax1 - ax0).max(0.0) * (ay1 - ay0).max(0.0);
    let area_b = (bx1 - bx0).max(0.0) * (by1 - by0).max(0.0);
    if intersection == 0.0 {
        0.0
    } else {
        intersection / (area_a + area_b - intersection)
    }
}

/// The IoU distance when it is at most `max_distance` (MOTChallenge: 0.5, i.e. IoU ≥ 0.5), else `None`.
pub fn iou_within(a: &BoxPx, b: &BoxPx, max_distance: f64) -> Option<f64> {
    let d = iou_distance(a, b);
    (d <= max_distance).then_some(d)
}

/// The Euclidean distance in metres between two points on the ground plane when it is at most
/// `max_distance_m`, else `None` (py-motmetrics' `'euc'` distance: the squared distance is compared with
/// the squared threshold, then the root is taken).
pub fn ground_within(a: &[f64; 2], b: &[f64; 2], max_distance_m: f64) -> Option<f64> {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    let d2 = dx * dx + dy * dy;
    (d2 <= max_distance_m * max_distance_m).then(|| d2.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(left_px: f64, top_px: f64, width_px: f64, height_px: f64) -> BoxPx {
        BoxPx {
            left_px,
            top_px,
            width_px,
            height_px,
        }
    }

    #[test]
    fn iou_distance_of_simple_cases() {
        assert_eq!(iou_distance(&b(0.0, 0.0, 10.0, 10.0), &b(0.0, 0.0, 10.0, 10.0)), 0.0);
        assert_eq!(iou_distance(&b(0.0, 0.0, 10.0, 10.0), &b(20.0, 0.0, 10.0, 10.0)), 1.0);
        assert_eq!(iou_distance(&b(0.0, 0.0, 10.0, 10.0), &b(10.0, 0.0, 10.0, 10.0)), 1.0);
        // Half overlap: intersection 50, union 150.
        let d = iou_distance(&b(0.0, 0.0, 10.0, 10.0), &b(5.0, 0.0, 10.0, 10.0));
        assert!((d - 2.0 / 3.0).abs() < 1e-15);
        // py-motmetrics: iou_matrix([[0,0,1,2]], [[0,0,1,1]], max_iou=0.5) == [[0.5]] (kept).
        assert_eq!(
            iou_within(&b(0.0, 0.0, 1.0, 2.0), &b(0.0, 0.0, 1.0, 1.0), 0.5),
            Some(0.5)
        );
        assert_eq!(iou_within(&b(0.0, 0.0, 1.0, 3.0), &b(0.0, 0.0, 1.0, 1.0), 0.5), None);
    }

    #[test]
    fn ground_distance_keeps_the_threshold_itself() {
        assert_eq!(ground_within(&[0.0, 0.0], &[3.0, 4.0], 5.0), Some(5.0));
        assert_eq!(ground_within(&[0.0, 0.0], &[3.0, 4.0], 4.99), None);
    }
}
