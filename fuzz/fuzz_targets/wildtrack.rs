//! WILDTRACK annotation JSON: arbitrary bytes must give records or a located error, never a panic.
#![no_main]
use argus::ingest::outside::OutsideImage;
use argus::ingest::wildtrack::{parse_annotations, WildtrackParams};
use argus::log::Provenance;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let files = [("00000005.json".to_string(), text.to_string())];
    // Each input under one of the outside-image policies and frame steps 1 or 5, picked by its length.
    let params = WildtrackParams {
        outside_image: [OutsideImage::Clip, OutsideImage::Reject, OutsideImage::Keep][data.len() % 3],
        frame_step: [1, 5][data.len() / 3 % 2],
        ..WildtrackParams::default()
    };
    let _ = parse_annotations(&files, &params, &mut Provenance::new("fuzz", &()));
});
