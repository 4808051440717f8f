//! MOTChallenge text: arbitrary bytes must give records or a located error, never a panic.
#![no_main]
use argus::ingest::mot::{parse_ground_truth, parse_results, MotParams, OutsideImage};
use argus::log::Provenance;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    // Each input under one of the outside-image policies, picked by its length.
    let outside_image = [OutsideImage::Clip, OutsideImage::Reject, OutsideImage::Keep][data.len() % 3];
    let params = MotParams { image_width_px: 640, image_height_px: 480, outside_image, ..MotParams::default() };
    let mut provenance = Provenance::new("fuzz", &());
    let _ = parse_ground_truth("gt.txt", text, &params, &mut provenance);
    let _ = parse_results("res.txt", text, &params, &mut provenance);
});
