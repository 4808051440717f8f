//! Ingest: raw annotation formats parsed and validated into scene records. Parsers take file contents (and
//! the file's name, for errors), never paths; the `argus ingest` commands read the files.

pub mod cityflow;
pub mod cvml;
pub mod mot;
pub mod nocross;
pub mod outside;
pub mod wildtrack;

/// The parse error lives in `crate::parse`, where the calibration parsers of `geometry` use it too.
pub use crate::parse as error;
pub use crate::parse::{ParseError, Position};

use crate::scene::{Camera, Detection, GroundTruth, ImageTruth};
use crate::viz::SceneUpdate;

/// What an ingest produces, sorted by time within each list.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub cameras: Vec<Camera>,
    pub image_truth: Vec<ImageTruth>,
    pub ground_truth: Vec<GroundTruth>,
    pub detections: Vec<Detection>,
    /// `/viz/scene`: cameras, fields of view and ground truth on the ground plane.
    pub viz: Vec<(u64, SceneUpdate)>,
}
