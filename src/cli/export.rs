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
    };
    let mut provenance = Provenance::new(command, &());
    let (tracklets, _) = read_tracklets(&a.tracklets, &mut provenance, command)?;
    let truth = read_truth(&a.scene, &mut provenance, command)?;
    let cameras: Vec<Camera> = records(&LogReader::open(&a.scene)?, &a.scene, "/scene/cameras")?;
    let sequences = export::mot_sequences(&cameras, &truth, &tracklets)
        .map_err(|e| anyhow::anyhow!("{command}: {} with {}: {e}", a.tracklets.display(), a.scene.display()))?;
    write_folder(&a.out_dir, &layout(&sequences), ours)?;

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
fn is_mot_export(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| entries.flatten().all(|e| e.path().join("seqinfo.ini").is_file()))
}

/// Whether `dir` is what an earlier `export trackeval` wrote.
fn is_trackeval_export(dir: &Path) -> bool {
    ["gt", "trackers", "seqmaps"].iter().all(|d| dir.join(d).is_dir())
}

/// Writes the files into a temporary folder beside `dir`, then renames it to `dir`, so that `dir` is never
/// half written. An existing `dir` is replaced (moved aside, then removed) only when it is empty or `ours`
/// recognises it as an earlier export of the same kind.
fn write_folder(dir: &Path, files: &[(String, String)], ours: fn(&Path) -> bool) -> anyhow::Result<()> {
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = dir
        .file_name()
        .with_context(|| format!("--out-dir {}: expected a folder name", dir.display()))?
        .to_string_lossy()
        .into_owned();
    let existing = match std::fs::symlink_metadata(dir) {
        Ok(m) => {
            let empty = std::fs::read_dir(dir).is_ok_and(|mut e| e.next().is_none());
            anyhow::ensure!(
                m.is_dir() && (empty || ours(dir)),
                "--out-dir {}: exists and is not an earlier export of this kind; refusing to replace it",
                dir.display()
            );
            true
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) => return Err(e).with_context(|| format!("reading {}", dir.display())),
    };
    std::fs::create_dir_all(parent).with_context(|| format!("creating folder {}", parent.display()))?;
    let temp = tempfile::Builder::new()
        .prefix(&format!(".{name}.tmp-"))
        .tempdir_in(parent)
        .with_context(|| format!("creating a temporary folder in {}", parent.display()))?;
    for (file, text) in files {
        let path = temp.path().join(file);
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p).with_context(|| format!("creating folder {}", p.display()))?;
        }
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    // The old folder goes aside onto an empty temporary folder (a rename replaces an empty directory), and is
    // deleted when `old` drops; on failure it is put back and `temp` deletes the new files.
    let old = if existing {
        let old = tempfile::Builder::new()
            .prefix(&format!(".{name}.old-"))
            .tempdir_in(parent)
            .with_context(|| format!("creating a temporary folder in {}", parent.display()))?;
        std::fs::rename(dir, old.path()).with_context(|| format!("moving {} aside", dir.display()))?;
        Some(old)
    } else {
        None
    };
    if let Err(e) = std::fs::rename(temp.path(), dir) {
        if let Some(old) = &old {
            let _ = std::fs::rename(old.path(), dir);
        }
        return Err(e).with_context(|| format!("renaming the new folder to {}", dir.display()));
    }
    let _ = temp.keep();
    Ok(())
}
