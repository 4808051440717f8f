//! `argus associate`: scored tracklets and links (`scores.mcap`) into global trajectories
//! (`trajectories.mcap`) by the exact min-cost flow.

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_kind, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::associate::window::{Window, WindowSpec};
use argus::associate::{self, AssociateError, AssociateParams, AssociateWindow, LinkArc, TrackletIndex};
use argus::config;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::score::{LinkScore, TrackletScore};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
The network: source → each tracklet (entry_cost), the tracklet's own arc (detection_cost), tracklet → sink \
(exit_cost), one arc per candidate link (cost); capacity 1 each. The optimum is the cheapest set of \
source-to-sink paths, however many (the number of trajectories is part of the optimum); tracklets on no path \
are left out as false alarms. Each used link's margin is how much the optimum's cost rises, in nats, when \
that link is forbidden.

Reads /score/tracklets (argus.TrackletScore) and /score/links (argus.LinkScore). Writes /trajectories \
(argus.Trajectory, at each trajectory's start, sorted by id), /associate/stats (argus.AssociationStats, at \
time 0) and /viz/trajectories (foxglove.SceneUpdate: each trajectory as a line through its tracklets' ground \
points, with its id, at its end). The solve time goes to stderr, never into the file.

A network too large for one job: `--windows N --window K --overlap-s S` solves window K of N only. The \
scores' time span (first tracklet start to last tracklet end) is cut into N equal cores; window K is core K \
widened by S seconds each side, its network the tracklets whose time span meets the window and the links \
between them. Its output is that network's associate output (stage `associate window`) plus \
/associate/window (argus.AssociateWindow, at time 0: the core, the window, the counts) and \
/associate/window/tracklets (argus.TrackletScore: the tracklets that end in the core, which the window \
decides); `argus stitch` puts the N windows together.")]
pub struct Args {
    /// Scores file (what `argus score` writes).
    scores: PathBuf,
    /// Output trajectories file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// TOML file of parameters (the flags' names with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// How long a finished trajectory stays drawn on /viz/trajectories, seconds [default: 30].
    #[arg(long, value_name = "S")]
    viz_lifetime_s: Option<f64>,
    /// Cut the scores' time span into N windows and solve one of them (see below; with --window and
    /// --overlap-s).
    #[arg(long, value_name = "N", requires_all = ["window", "overlap_s"])]
    windows: Option<u64>,
    /// Which window to solve, 0 to N − 1.
    #[arg(long, value_name = "K", requires = "windows")]
    window: Option<u64>,
    /// How far each window reaches past its core on each side, seconds (more than the longest link's gap
    /// for links that the stitch can keep).
    #[arg(long, value_name = "S", requires = "windows")]
    overlap_s: Option<f64>,
}

/// The stage name of one window's output.
pub(crate) const WINDOW_STAGE: &str = "associate window";

/// What a window's provenance records as its parameters: the stage's, and which window of which cut.
#[derive(serde::Serialize)]
struct WindowParams<'a> {
    #[serde(flatten)]
    associate: &'a AssociateParams,
    windows: u64,
    window: u64,
    overlap_s: f64,
}

/// The scores of a file: its tracklets and candidate links, as read.
pub(crate) struct Scores {
    pub tracklets: Vec<TrackletScore>,
    pub links: Vec<LinkScore>,
}

/// Reads /score/tracklets and /score/links of a scores file whole, for `command`.
pub(crate) fn read_scores(path: &Path, command: &str) -> anyhow::Result<Scores> {
    let reader = LogReader::open(path)?;
    expect_kind(&reader, command, Kind::Scores)?;
    let scores = Scores {
        tracklets: records(&reader, "/score/tracklets")?,
        links: records(&reader, "/score/links")?,
    };
    if scores.tracklets.is_empty() && !scores.links.is_empty() {
        return Err(no_tracklets(path, scores.links.len() as u64));
    }
    Ok(scores)
}

/// The error of a scores file with links but no tracklets.
fn no_tracklets(path: &Path, links: u64) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: topic /score/tracklets has no argus.TrackletScore records but /score/links has {links}; expected the \
         tracklets the links join",
        path.display()
    )
}

/// The network associate solves: its tracklets and its links' arcs (all of the file's, or a window's).
struct Network {
    tracklets: Vec<TrackletScore>,
    arcs: Vec<LinkArc>,
}

/// Reads the whole network of a scores file, one link at a time (associate holds each as its arc), with the
/// file's SHA-256.
fn read_network(path: &Path) -> anyhow::Result<(Network, String)> {
    let reader = LogReader::open(path)?;
    expect_kind(&reader, "associate", Kind::Scores)?;
    let (sha256, read) = rayon::join(
        || reader.sha256_hex(),
        || -> anyhow::Result<Network> {
            let tracklets: Vec<TrackletScore> = records(&reader, "/score/tracklets")?;
            let mut links = reader.read::<LinkScore>("/score/links")?;
            if tracklets.is_empty() {
                let count = links.try_fold(0u64, |n, m| m.map(|_| n + 1))?;
                if count > 0 {
                    return Err(no_tracklets(path, count));
                }
                return Ok(Network {
                    tracklets,
                    arcs: Vec::new(),
                });
            }
            let context = || format!("associate: {}", path.display());
            let index = TrackletIndex::new(&tracklets).with_context(context)?;
            let mut arcs = Vec::new();
            for (k, m) in links.enumerate() {
                arcs.push(index.arc(k, &m?.record).with_context(context)?);
            }
            Ok(Network { tracklets, arcs })
        },
    );
    Ok((read?, sha256?))
}

/// What a window of the scores adds to its network: its record, the tracklets it owns, and each of its
/// links' index in the file.
struct WindowScores {
    record: AssociateWindow,
    owned: Vec<TrackletScore>,
    link_index: Vec<usize>,
}

/// Reads window `spec` of a scores file: every tracklet (checked as the whole network's), then the links one
/// at a time, keeping the window's as arcs (a link out of a tracklet outside the window is passed over
/// undecoded: [`Window::decodes`]); with the file's SHA-256.
fn read_window(path: &Path, spec: &WindowSpec) -> anyhow::Result<(Network, String, WindowScores)> {
    let reader = LogReader::open(path)?;
    expect_kind(&reader, "associate", Kind::Scores)?;
    let (sha256, read) = rayon::join(
        || reader.sha256_hex(),
        || -> anyhow::Result<(Network, WindowScores)> {
            let all: Vec<TrackletScore> = records(&reader, "/score/tracklets")?;
            let context = || format!("associate: {}", path.display());
            TrackletIndex::new(&all).with_context(context)?;
            let mut window = Window::new(&all, spec);
            let tracklets: Vec<TrackletScore> = all.iter().filter(|t| window.holds(t)).cloned().collect();
            let index = TrackletIndex::new(&tracklets).expect("a part of checked tracklets is checked");
            let (mut arcs, mut link_index) = (Vec::new(), Vec::new());
            let mut links = reader.read::<LinkScore>("/score/links")?;
            let mut k = 0;
            while let Some(m) = links.next_if(|data| window.decodes(data)) {
                if let Some(m) = m? {
                    if window.take(k, &m.record).with_context(context)? {
                        arcs.push(
                            index
                                .arc(k, &m.record)
                                .expect("the window holds both ends of its links"),
                        );
                        link_index.push(k);
                    }
                }
                k += 1;
            }
            let record = window.record().clone();
            let owned = all.iter().filter(|t| window.owns(t)).cloned().collect();
            Ok((
                Network { tracklets, arcs },
                WindowScores {
                    record,
                    owned,
                    link_index,
                },
            ))
        },
    );
    let (network, window) = read?;
    Ok((network, sha256?, window))
}

/// What associate writes of its output, and stitch of the windows': `/trajectories`, `/associate/stats`,
/// `/viz/trajectories`.
pub(crate) fn write_trajectories(w: &mut LogWriter, out: &associate::AssociateOutput) -> anyhow::Result<()> {
    write_all(w, "/trajectories", out.trajectories.iter().map(|t| (t.start_ns, t)))?;
    write_all(w, "/associate/stats", [(0, &out.stats)])?;
    write_all(w, "/viz/trajectories", out.viz.iter().map(|(t, u)| (*t, u)))
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! { "viz_lifetime_s" => args.viz_lifetime_s }?;
    let params: AssociateParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("associate: {e}"))?;
    let spec = match (args.windows, args.window, args.overlap_s) {
        (Some(windows), Some(window), Some(overlap_s)) => {
            let spec = WindowSpec {
                windows,
                window,
                overlap_s,
            };
            spec.validate().map_err(|e| anyhow::anyhow!("associate: {e}"))?;
            Some(spec)
        }
        _ => None,
    };
    let mut provenance = match &spec {
        Some(s) => Provenance::new(
            WINDOW_STAGE,
            &WindowParams {
                associate: &params,
                windows: s.windows,
                window: s.window,
                overlap_s: s.overlap_s,
            },
        ),
        None => Provenance::new("associate", &params),
    };
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let (network, window) = match &spec {
        None => {
            let (network, sha256) = read_network(&args.scores)?;
            provenance.add_input_digest(&args.scores, sha256);
            (network, None)
        }
        Some(spec) => {
            let (network, sha256, window) = read_window(&args.scores, spec)?;
            provenance.add_input_digest(&args.scores, sha256);
            (network, Some(window))
        }
    };

    let start = Instant::now();
    let plan = associate::plan(&network.tracklets, network.arcs)
        .map_err(|e| match (&window, e) {
            // A window's links are a part of the file's: name a cycle's link by its index in the file.
            (Some(w), AssociateError::Cycle { index, from, to }) => AssociateError::Cycle {
                index: w.link_index[index],
                from,
                to,
            },
            (_, e) => e,
        })
        .with_context(|| format!("associate: {}", args.scores.display()))?;
    let bar = ui.progress(Some(plan.components() as u64), "associate", "components");
    let solved: Vec<_> = (0..plan.components())
        .into_par_iter()
        .map(|c| {
            let component = plan.solve(c);
            bar.inc(1);
            component
        })
        .collect();
    ui.done(bar);
    let out = plan.finish(solved, &params);
    let associate_s = start.elapsed().as_secs_f64();

    let mut w = LogWriter::create(&args.out)?;
    write_trajectories(&mut w, &out)?;
    if let Some(window) = &window {
        write_all(&mut w, "/associate/window", [(0, &window.record)])?;
        write_all(
            &mut w,
            "/associate/window/tracklets",
            window.owned.iter().map(|t| (t.start_ns, t)),
        )?;
    }
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    if let Some(WindowScores { record: r, .. }) = &window {
        ui.note(&format!(
            "window {} of {}: core [{}, {}) ns, window [{}, {}) ns: {} tracklets ({} owned) and {} links; {} links \
             out of owned tracklets, {} of them cut off past the window",
            r.window,
            r.windows,
            r.core_start_ns,
            r.core_end_ns,
            r.start_ns,
            r.end_ns,
            r.tracklets,
            r.owned_tracklets,
            r.links,
            r.owned_links + r.cut_links,
            r.cut_links
        ));
    }
    let s = &out.stats;
    ui.note(&format!(
        "wrote {}: {} trajectories of {} of {} tracklets, {} of {} candidate links used, cost {:.3}; network \
         built and solved with margins in {:.3} s ({} Dijkstra runs)",
        path.display(),
        s.trajectories,
        s.tracklets_used,
        s.tracklets,
        s.links_used,
        s.candidate_links,
        s.total_cost,
        associate_s,
        s.solver_dijkstra_runs,
    ));
    Ok(Outcome::Success)
}
