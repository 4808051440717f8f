//! Scene generators with known ground truth. Seeded and deterministic: the same parameters give the same
//! records, on any machine.

pub mod cityflow;
pub mod detections;
pub mod plaza;
pub mod rooftop;
pub mod smoke;
pub mod town;
