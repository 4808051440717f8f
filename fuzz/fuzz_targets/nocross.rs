//! NOCrossCamera-style files: arbitrary bytes as cameras.json, areas.json, identities.csv and detections.csv
//! must give records or a located error, never a panic.
#![no_main]
use argus::ingest::nocross::{parse_areas, parse_cameras, parse_identities, DetectionOptions, DetectionReader};
use argus::ingest::outside::OutsideImage;
use libfuzzer_sys::fuzz_target;

const CAMERAS: &str = include_str!("../../fixtures/town/cameras.json");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = parse_cameras("cameras.json", text);
    let Ok(cameras) = parse_cameras("cameras.json", CAMERAS) else { return };
    let _ = parse_areas("areas.json", text, &cameras);
    let _ = parse_identities("identities.csv", data, &cameras.cameras);
    // Each input under one of the outside-image policies, picked by its length.
    let outside_image = [OutsideImage::Clip, OutsideImage::Reject, OutsideImage::Keep][data.len() % 3];
    let reader = DetectionReader::new("detections.csv", data, &cameras.cameras, DetectionOptions { outside_image });
    for row in reader.take(10_000) {
        let _ = row;
    }
});
