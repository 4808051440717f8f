//! `argus export`: a scene's ground truth and its tracklets out to other tools' formats, one folder written
//! whole (a temporary folder renamed into place) or not at all.

use crate::cli::eval::scene::{read_tracklets, read_truth, records};
use crate::cli::input::{expect_kind, Kind};
use crate::cli::{Outcome, Ui};
use argus::associate::Trajectory;
use argus::export::{self, MotSequence};
use argus::log::{LogReader, OutputFolder, Provenance};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// MOTChallenge text per camera: `<camera>/seqinfo.ini`, `<camera>/gt/gt.txt`, `<camera>/res.txt` (1-based
    /// frames and pixels, one integer id per tracklet) and `<camera>/ids.csv` (the id map).
    Mot(FolderArgs),
    /// TrackEval's MotChallenge2DBox folders (gt, trackers, seqmaps; benchmark MOT15, split train, tracker
    /// `argus`): `python scripts/run_mot_challenge.py --BENCHMARK MOT15 --GT_FOLDER DIR/gt --TRACKERS_FOLDER
    /// DIR/trackers --SEQMAP_FOLDER DIR/seqmaps` scores what `argus eval tracklets` scores.
    Trackeval(FolderArgs),
    /// The AI City Challenge's multi-camera format of trajectories: `res.txt` (the trajectories) and `gt.txt`
    /// (the ground truth), lines `camera obj frame left top width height x_world y_world`, with the id maps
    /// `cameras.csv`, `ids.csv` and `gt_ids.csv`.
    Aicity(AicityArgs),
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Cameras are the numbers in their ids (c041 -> 41) when those tell every camera apart, else 1, 2, ... in id order; \
objects are 1, 2, ... across cameras; frames are 1-based (round(t * frame rate) + 1), pixels 0-based as argus \
holds them; x_world y_world are metres in argus's world frame, -1 -1 where a box has no ground point. The boxes \
are those `argus eval trajectories` scores, so its multi-camera IDF1 is the one the files give.")]
struct AicityArgs {
    /// The trajectories (`argus associate` output).
    #[arg(value_name = "TRAJECTORIES")]
    trajectories: PathBuf,
    /// The tracklets the trajectories were made of.
    #[arg(long, value_name = "FILE")]
    tracklets: PathBuf,
    /// The scene of the tracklets: cameras (frame rate) and ground truth.
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// The folder to write; an existing one (empty, or an earlier `export aicity`) is replaced once the new
    /// one is complete.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Frames are numbered from each camera's data times, round(t * frame rate) + 1; left and top are written plus one \
pixel, as MOTChallenge counts pixels from 1, in decimals that `ingest mot` and `eval mot` read back to the same \
values (boxes where no decimal can are counted on stderr). `argus eval mot` on the files gives the figures of \
`argus eval tracklets` on the MCAP files.")]
struct FolderArgs {
    /// The tracklets (`argus tracklets` output).
    #[arg(value_name = "TRACKLETS")]
    tracklets: PathBuf,
    /// The scene the tracklets were made from: cameras (frame rate, image size) and ground truth.
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// The folder to write; an existing one (empty, or an earlier export of the same kind) is replaced once
    /// the new one is complete.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
}

/// A folder layout: (relative path, contents) of every file.
type Layout = fn(&[MotSequence]) -> Vec<(String, String)>;
/// Recognises an earlier export of one kind (which may be replaced).
type Recognise = fn(&Path) -> bool;

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let (command, a, layout, ours): (&str, FolderArgs, Layout, Recognise) = match args.command {
        Command::Mot(a) => ("export mot", a, export::mot_layout, is_mot_export),
        Command::Trackeval(a) => ("export trackeval", a, export::trackeval_layout, is_trackeval_export),
        Command::Aicity(a) => return run_aicity(a, ui),
    };
    let mut provenance = Provenance::new(command, &());
    let (tracklets, _) = read_tracklets(&a.tracklets, &mut provenance, command, ui)?;
    let (truth, cameras) = read_truth(&a.scene, &mut provenance, command, ui)?;
    let sequences = export::mot_sequences(&cameras, &truth, &tracklets)
        .map_err(|e| anyhow::anyhow!("{command}: {} with {}: {e}", a.tracklets.display(), a.scene.display()))?;
    let folder = OutputFolder::replacing(&a.out_dir, &[a.tracklets.clone(), a.scene.clone()], ours)?;
    for (file, text) in layout(&sequences) {
        folder.write(&file, text.as_bytes())?;
    }
    folder.finish()?;

    let sum = |f: fn(&MotSequence) -> u64| sequences.iter().map(f).sum::<u64>();
    let inexact = sum(|s| s.inexact_boxes);
    if inexact > 0 && !ui.quiet {
        eprintln!(
            "{command}: mot_pixel_not_exact: {inexact} boxes have a left or top with no 1-based decimal that reads \
             back to the same value (written to the nearest, one unit in the last place off)"
        );
    }
    ui.note(&format!(
        "wrote {}: {} cameras, {} ground-truth and {} tracklet boxes",
        a.out_dir.display(),
        sequences.len(),
        sum(|s| s.truth_boxes),
        sum(|s| s.result_boxes)
    ));
    Ok(Outcome::Success)
}

/// Whether `dir` is what an earlier `export mot` wrote: every entry a camera's folder with its seqinfo.ini.
pub(crate) fn is_mot_export(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| entries.flatten().all(|e| e.path().join("seqinfo.ini").is_file()))
}

/// Whether `dir` is what an earlier `export trackeval` wrote.
fn is_trackeval_export(dir: &Path) -> bool {
    ["gt", "trackers", "seqmaps"].iter().all(|d| dir.join(d).is_dir())
}

fn run_aicity(a: AicityArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    const COMMAND: &str = "export aicity";
    let mut provenance = Provenance::new(COMMAND, &());
    let reader = LogReader::open(&a.trajectories)?;
    expect_kind(&reader, COMMAND, Kind::Trajectories)?;
    provenance.add_input_digest(&a.trajectories, reader.sha256_hex()?);
    let trajectories: Vec<Trajectory> = records(&reader, &a.trajectories, "/trajectories")?;
    let (tracklets, _) = read_tracklets(&a.tracklets, &mut provenance, COMMAND, ui)?;
    let (truth, cameras) = read_truth(&a.scene, &mut provenance, COMMAND, ui)?;
    let files = export::aicity(&cameras, &truth, &tracklets, &trajectories).map_err(|e| {
        anyhow::anyhow!(
            "{COMMAND}: {} with {} and {}: {e}",
            a.trajectories.display(),
            a.tracklets.display(),
            a.scene.display()
        )
    })?;
    let inputs = [a.trajectories.clone(), a.tracklets.clone(), a.scene.clone()];
    let folder = OutputFolder::replacing(&a.out_dir, &inputs, is_aicity_export)?;
    for (name, text) in [
        ("res.txt", &files.res),
        ("gt.txt", &files.gt),
        ("cameras.csv", &files.cameras),
        ("ids.csv", &files.res_ids),
        ("gt_ids.csv", &files.gt_ids),
    ] {
        folder.write(name, text.as_bytes())?;
    }
    folder.finish()?;
    ui.note(&format!(
        "wrote {}: {} trajectories, {} trajectory and {} ground-truth boxes",
        a.out_dir.display(),
        trajectories.len(),
        files.result_boxes,
        files.truth_boxes
    ));
    Ok(Outcome::Success)
}

/// Whether `dir` is what an earlier `export aicity` wrote.
fn is_aicity_export(dir: &Path) -> bool {
    ["res.txt", "cameras.csv"].iter().all(|f| dir.join(f).is_file())
}
