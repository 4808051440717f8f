//! `argus stitch`: the windows of `argus associate --windows N --window K` into one trajectories file.

use crate::cli::associate::{write_trajectories, WINDOW_STAGE};
use crate::cli::ingest::report_diagnostics;
use crate::cli::input::records;
use crate::cli::{Outcome, Ui};
use argus::associate::stitch::{self, WindowOutput};
use argus::associate::{AssociateParams, AssociateWindow, AssociationStats};
use argus::log::{LogReader, LogWriter, Provenance};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Each window owns the tracklets that end in its core and decides, for each, whether it is on a trajectory and \
the link that continues it (the link out of a tracklet is decided by the window whose core holds the \
tracklet's end); the trajectories are rebuilt from the kept links, each link with its deciding window's \
margin. Where two windows continue two tracklets into one, the link the to-tracklet's own window chose is kept, \
else the cheaper; the other's tracklet ends its trajectory. So every tracklet is on at most one trajectory.

Exact (the single run's trajectories) when every window decides its own tracklets as the whole network's \
optimum does: no link of the optimum longer than the overlap, and no decision in a core changed by the \
tracklets the window leaves out. The links cut off past their window and the dropped links are counted in \
the provenance's diagnostics (`link_past_window`, `link_into_claimed_tracklet`); docs/scale.md measures the \
gap.

Writes what `argus associate` writes (/trajectories, /associate/stats, /viz/trajectories); the stats count \
the windows' components and solver work added up. The provenance is stage `stitch` with the windows' \
parameters (less `window`), the windows as inputs (each by name and SHA-256), and the scores they were cut \
from as its sources. Refuses windows of different parameters or scores, and windows missing, repeated or \
out of order.")]
pub struct Args {
    /// Window files (what `argus associate --windows N --window K` wrote), K = 0, 1, ..., N − 1 in order.
    #[arg(required = true, num_args = 1..)]
    windows: Vec<PathBuf>,
    /// Output trajectories file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let mut windows: Vec<WindowOutput> = Vec::with_capacity(args.windows.len());
    let mut first: Option<(PathBuf, Provenance)> = None;
    let mut provenance = Provenance::new("stitch", &serde_json::Value::Null);
    for path in &args.windows {
        let reader = LogReader::open(path)?;
        let name = path.display();
        let p = reader.provenance()?.ok_or_else(|| {
            anyhow::anyhow!("{name}: no argus.provenance record; expected a window of `argus associate --windows`")
        })?;
        if p.stage != WINDOW_STAGE {
            anyhow::bail!(
                "{name}: written by `{}`; expected a window of `argus associate --windows`",
                p.stage
            );
        }
        match &first {
            None => {
                let mut params = p.params.clone();
                params.as_object_mut().map(|o| o.remove("window"));
                provenance = Provenance::new("stitch", &params);
                for i in &p.inputs {
                    provenance.sources.push(i.clone());
                }
                provenance
                    .sources
                    .sort_by(|a, b| (&a.name, &a.sha256).cmp(&(&b.name, &b.sha256)));
                first = Some((path.clone(), p));
            }
            Some((first_path, q)) => same_cut(path, &p, first_path, q)?,
        }
        provenance.add_input_digest(path, reader.sha256_hex()?);
        let window: Vec<AssociateWindow> = records(&reader, "/associate/window")?;
        let stats: Vec<AssociationStats> = records(&reader, "/associate/stats")?;
        for (topic, n) in [("/associate/window", window.len()), ("/associate/stats", stats.len())] {
            if n != 1 {
                anyhow::bail!(
                    "{name}: topic {topic} has {n} records; expected one, as a window of `argus associate --windows` has"
                );
            }
        }
        windows.push(WindowOutput {
            window: window.into_iter().next().expect("one record"),
            owned: records(&reader, "/associate/window/tracklets")?,
            trajectories: records(&reader, "/trajectories")?,
            stats: stats.into_iter().next().expect("one record"),
        });
    }
    let (_, p) = first.expect("clap asks for a window");
    let mut associate = p.params.clone();
    if let Some(o) = associate.as_object_mut() {
        for key in ["windows", "window", "overlap_s"] {
            o.remove(key);
        }
    }
    let params: AssociateParams = serde_json::from_value(associate).map_err(|e| {
        anyhow::anyhow!(
            "{}: the parameters in its provenance: {e}; expected a window of this argus",
            args.windows[0].display()
        )
    })?;

    let stitched = stitch::stitch(&windows, &params).map_err(|e| match e.window() {
        Some(k) => anyhow::anyhow!("stitch: {}: {e}", args.windows[k].display()),
        None => anyhow::anyhow!("stitch: {e}"),
    })?;
    if stitched.cut_links > 0 {
        provenance.add_diagnostic(
            "link_past_window",
            stitched.cut_links,
            "links out of a window's own tracklets into tracklets past the window, which no window could choose \
             (links longer than the overlap)",
        );
    }
    if let Some((from, to)) = &stitched.first_conflict {
        provenance.add_diagnostic(
            "link_into_claimed_tracklet",
            stitched.conflicts,
            format!(
                "links dropped because another window's kept link enters the same tracklet; first: {from:?} → {to:?}"
            ),
        );
    }
    let out = &stitched.output;
    let mut w = LogWriter::create(&args.out)?;
    write_trajectories(&mut w, out)?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let s = &out.stats;
    ui.note(&format!(
        "wrote {}: {} trajectories of {} of {} tracklets from {} windows, {} links kept, cost {:.3}",
        path.display(),
        s.trajectories,
        s.tracklets_used,
        s.tracklets,
        windows.len(),
        s.links_used,
        s.total_cost,
    ));
    Ok(Outcome::Success)
}

/// Refuses `path`'s window unless it is of the same cut of the same scores as `first`'s: one line naming
/// what differs.
fn same_cut(
    path: &std::path::Path,
    p: &Provenance,
    first_path: &std::path::Path,
    first: &Provenance,
) -> anyhow::Result<()> {
    let (name, first_name) = (path.display(), first_path.display());
    let empty = serde_json::Map::new();
    let (a, b) = (
        p.params.as_object().unwrap_or(&empty),
        first.params.as_object().unwrap_or(&empty),
    );
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).filter(|k| *k != "window").collect();
    for key in keys {
        let show = |v: Option<&serde_json::Value>| v.map_or("nothing".to_string(), |v| v.to_string());
        if a.get(key) != b.get(key) {
            anyhow::bail!(
                "stitch: {name}: {key} = {}, but {first_name} has {key} = {}; expected windows of one cut",
                show(a.get(key)),
                show(b.get(key))
            );
        }
    }
    if p.inputs != first.inputs {
        let list = |p: &Provenance| {
            p.inputs
                .iter()
                .map(|i| format!("{} ({})", i.name, &i.sha256[..i.sha256.len().min(12)]))
                .collect::<Vec<_>>()
                .join(", ")
        };
        anyhow::bail!(
            "stitch: {name}: cut from [{}], but {first_name} from [{}]; expected windows of one scores file",
            list(p),
            list(first)
        );
    }
    Ok(())
}
