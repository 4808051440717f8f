//! `argus export`: a scene's ground truth and its tracklets out to other tools' formats, one folder written
//! whole (a temporary folder renamed into place) or not at all.

use crate::cli::eval::scene::{read_tracklets, read_truth, records};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::export::{self, MotSequence};
use argus::log::{LogReader, Provenance};
use argus::scene::Camera;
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
    /// The folder to write; an existing one is replaced once the new one is complete.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
}

/// A folder layout: (relative path, contents) of every file.
type Layout = fn(&[MotSequence]) -> Vec<(String, String)>;

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let (command, a, layout): (&str, FolderArgs, Layout) = match args.command {
        Command::Mot(a) => ("export mot", a, export::mot_layout),
        Command::Trackeval(a) => ("export trackeval", a, export::trackeval_layout),
    };
    let mut provenance = Provenance::new(command, &());
    let (tracklets, _) = read_tracklets(&a.tracklets, &mut provenance, command)?;
    let truth = read_truth(&a.scene, &mut provenance, command)?;
    let cameras: Vec<Camera> = records(&LogReader::open(&a.scene)?, &a.scene, "/scene/cameras")?;
    let sequences = export::mot_sequences(&cameras, &truth, &tracklets)
        .map_err(|e| anyhow::anyhow!("{command}: {} with {}: {e}", a.tracklets.display(), a.scene.display()))?;
    write_folder(&a.out_dir, &layout(&sequences))?;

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

/// Writes the files into a temporary folder beside `dir`, then renames it to `dir` (an existing `dir` is moved
/// aside first and removed after), so that `dir` is never half written.
fn write_folder(dir: &Path, files: &[(String, String)]) -> anyhow::Result<()> {
    let name = dir
        .file_name()
        .with_context(|| format!("{}: expected a folder name", dir.display()))?
        .to_string_lossy()
        .into_owned();
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| format!("creating folder {}", parent.display()))?;
    let tmp = parent.join(format!(".{name}.partial"));
    let old = parent.join(format!(".{name}.old"));
    for stale in [&tmp, &old] {
        if stale.exists() {
            std::fs::remove_dir_all(stale).with_context(|| format!("removing {}", stale.display()))?;
        }
    }
    let result = (|| -> anyhow::Result<()> {
        for (file, text) in files {
            let path = tmp.join(file);
            if let Some(p) = path.parent() {
                std::fs::create_dir_all(p).with_context(|| format!("creating folder {}", p.display()))?;
            }
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
        if dir.exists() {
            std::fs::rename(dir, &old).with_context(|| format!("moving {} aside", dir.display()))?;
        }
        std::fs::rename(&tmp, dir).with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
        if old.exists() && !dir.exists() {
            let _ = std::fs::rename(&old, dir);
        }
        return result;
    }
    if old.exists() {
        std::fs::remove_dir_all(&old).with_context(|| format!("removing {}", old.display()))?;
    }
    Ok(())
}
