//! `argus merge`: shards of one stage (what it wrote for parts of a scene, e.g. the tracklets of each
//! camera shard of `argus split`) into the one file the stage would have written for the whole.

use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::log::provenance::SPLIT_STAGE;
use argus::log::{json_bytes, ChannelInfo, Diagnostics, LogReader, LogWriter, Provenance, RawMessage, RecordKind};
use argus::score::{self, ApplyParams, LinkViz, ScoreParams, ScoreSummary, TrackletScore};
use argus::viz::SceneUpdate;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Every shard must come from the same stage with the same parameters and stand for the same whole (the \
`sources` of their provenance: what `argus split` was given). Channels come in the order the shards first \
have them; a channel's messages in log-time order, equal times in the order the shards are given (give them \
in shard order: a split's shards are numbered in the scene's camera order). Foxglove scene updates of \
several shards at one time become one update with their entities sorted by id, as a single run draws them. \
So the tracklets of a camera split, merged, carry the same messages, byte for byte, as the tracklets of the \
whole scene. The provenance is the stage's, with the shards as its inputs (each by name and SHA-256), their \
sources, and their diagnostics added up.

Score past one machine: `argus merge MODEL shard-0.mcap ... shard-(N-1).mcap`, the model file of `score --learn` first and then the apply shards of `score --model MODEL` in block order, every block once, gives the file the single `score` run writes: the shards' /score/tracklets and /score/links (in block order, the single run's order), the models once, from the model file, /score/summary with the shards' counts added up, and /viz/score drawn from the merged links.")]
pub struct Args {
    /// Shard files, in shard order.
    #[arg(required = true, num_args = 1..)]
    shards: Vec<PathBuf>,
    /// Output file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
}

/// The record kind this argus writes for a channel of `path`, or why the channel cannot be copied: a schema
/// argus does not know, or one that another version of argus wrote.
pub(crate) fn kind_of<'a>(
    path: &Path,
    channel: &ChannelInfo,
    kinds: &'a [RecordKind],
) -> anyhow::Result<&'a RecordKind> {
    let kind = kinds
        .iter()
        .find(|k| k.schema_name == channel.schema_name)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: topic {} carries schema {:?}; expected one of argus's record types",
                path.display(),
                channel.topic,
                channel.schema_name
            )
        })?;
    if (kind.schema_text)().as_bytes() != &channel.schema_data[..] {
        anyhow::bail!(
            "{}: topic {}: the embedded {} schema is not this argus's; expected a file of argus {}",
            path.display(),
            channel.topic,
            channel.schema_name,
            env!("CARGO_PKG_VERSION")
        );
    }
    Ok(kind)
}

/// The channels of `reader` in the order they were added (channel id).
pub(crate) fn channels_in_order(reader: &LogReader) -> Vec<Arc<ChannelInfo>> {
    let mut channels = reader.channels();
    channels.sort_by_key(|c| c.id);
    channels
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let readers: Vec<LogReader> = args
        .shards
        .iter()
        .map(|p| LogReader::open(p))
        .collect::<Result<_, _>>()?;
    let mut provenances = Vec::with_capacity(readers.len());
    for r in &readers {
        let p = r.provenance()?.ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no argus.provenance record; merge reads shards that an argus stage wrote",
                r.path().display()
            )
        })?;
        provenances.push(p);
    }
    if let Some((r, _)) = readers
        .iter()
        .zip(&provenances)
        .find(|(_, p)| p.stage == score::LEARN_SHARD_STAGE)
    {
        anyhow::bail!(
            "{}: a learn shard (stage `{}`); expected `argus score --learn --from-shards` to fit the models from learn shards (merge puts shards of outputs together)",
            r.path().display(),
            score::LEARN_SHARD_STAGE
        );
    }
    if provenances
        .iter()
        .any(|p| p.stage == score::LEARN_STAGE || p.stage == score::APPLY_STAGE)
    {
        return merge_score(&args, &readers, &provenances, ui);
    }
    let first = &provenances[0];
    if provenances.iter().all(|p| p.stage == first.stage) {
        refuse_split(&readers[0], first)?;
    }
    for (r, p) in readers.iter().zip(&provenances).skip(1) {
        let differs = |what: &str, a: &dyn std::fmt::Display, b: &dyn std::fmt::Display| {
            anyhow::anyhow!(
                "{}: {what} {b}, but {} has {a}; expected shards of one run of one stage",
                r.path().display(),
                readers[0].path().display(),
            )
        };
        if p.stage != first.stage {
            return Err(differs("stage", &first.stage, &p.stage));
        }
        if p.params != first.params {
            return Err(differs("parameters", &first.params, &p.params));
        }
        if p.sources != first.sources {
            let names = |p: &Provenance| p.sources.iter().map(|i| i.name.clone()).collect::<Vec<_>>().join(", ");
            return Err(differs(
                "sources",
                &format!("[{}]", names(first)),
                &format!("[{}]", names(p)),
            ));
        }
    }
    let provenance = merged_provenance(
        Provenance::new(&first.stage, &first.params),
        &args,
        &readers,
        &provenances,
    )?;

    // The channels, in the order the shards first have them, each with its kind.
    let kinds = argus::record_kinds();
    let mut topics: Vec<(String, &RecordKind)> = Vec::new();
    for r in &readers {
        for c in channels_in_order(r) {
            let kind = kind_of(r.path(), &c, &kinds)?;
            match topics.iter().find(|(t, _)| *t == c.topic) {
                Some((_, k)) if k.schema_name != kind.schema_name => anyhow::bail!(
                    "{}: topic {} carries {}, but an earlier shard's carries {}; expected one type per topic",
                    r.path().display(),
                    c.topic,
                    kind.schema_name,
                    k.schema_name
                ),
                Some(_) => {}
                None => topics.push((c.topic.clone(), kind)),
            }
        }
    }

    let mut w = LogWriter::create(&args.out)?;
    let mut written = 0u64;
    for (topic, kind) in &topics {
        let mut channel = w.channel_of(topic, kind)?;
        let scene_update = kind.schema_name == <SceneUpdate as argus::log::Record>::SCHEMA_NAME;
        let readers: Vec<&LogReader> = readers.iter().collect();
        in_time_order(&readers, topic, |t, at_t| {
            if scene_update && at_t.len() > 1 && at_t.iter().all(|m| m.len() == 1) {
                let updates: Vec<&[u8]> = at_t.iter().map(|m| &m[0].data[..]).collect();
                let data = combine_scene_updates(topic, t, &updates)?;
                w.write_json(&mut channel, t, &data)?;
                written += 1;
            } else {
                for m in at_t.iter().flatten() {
                    w.write_json(&mut channel, t, &m.data)?;
                    written += 1;
                }
            }
            Ok(())
        })?;
    }
    let path = w.finish(&provenance).context("merge")?;
    ui.note(&format!(
        "wrote {}: {} messages on {} topics from {} shards of `{}`",
        path.display(),
        written,
        topics.len(),
        readers.len(),
        provenance.stage
    ));
    Ok(Outcome::Success)
}

/// The model file and the apply shards of `score` into the single run's file (see the command's help).
fn merge_score(args: &Args, readers: &[LogReader], provenances: &[Provenance], ui: &Ui) -> anyhow::Result<Outcome> {
    let (model, shards) = (&readers[0], &readers[1..]);
    let model_name = model.path().display();
    if provenances[0].stage != score::LEARN_STAGE {
        anyhow::bail!(
            "{model_name}: written by `{}`; expected the model file of `score --learn` first, then the apply shards of `score --model`",
            provenances[0].stage
        );
    }
    if shards.is_empty() {
        anyhow::bail!("{model_name}: a model file alone; expected the apply shards of `score --model` after it");
    }
    let params: ScoreParams = serde_json::from_value(provenances[0].params.clone()).map_err(|e| {
        anyhow::anyhow!("{model_name}: the parameters in its provenance: {e}; expected a model file of this argus")
    })?;
    let model_sha = model.sha256_hex()?;
    for (k, (r, p)) in shards.iter().zip(&provenances[1..]).enumerate() {
        let path = r.path().display();
        if p.stage != score::APPLY_STAGE {
            anyhow::bail!(
                "{path}: written by `{}`; expected an apply shard of `score --model` (after the model file)",
                p.stage
            );
        }
        let apply: ApplyParams = serde_json::from_value(p.params.clone())
            .map_err(|e| anyhow::anyhow!("{path}: the parameters in its provenance: {e}; expected an apply shard's"))?;
        if !p.inputs.iter().any(|i| i.sha256 == model_sha) {
            let inputs: Vec<&str> = p.inputs.iter().map(|i| i.name.as_str()).collect();
            anyhow::bail!(
                "{path}: applies another model (its inputs [{}], none with {model_name}'s content); expected a shard of `score --model` with this model file",
                inputs.join(", ")
            );
        }
        if apply.score != params {
            anyhow::bail!("{path}: parameters other than {model_name}'s; expected a shard of one model");
        }
        if (apply.shard, apply.shards) != (k, shards.len()) {
            anyhow::bail!(
                "{path}: block {} of {}; expected block {k} of {} (the apply shards in block order, every block once)",
                apply.shard,
                apply.shards,
                shards.len()
            );
        }
        if p.sources != provenances[1].sources {
            anyhow::bail!(
                "{path}: tracklets of another whole than {}'s; expected shards of one run",
                shards[0].path().display()
            );
        }
    }
    let provenance = merged_provenance(Provenance::new("score", &params), args, readers, provenances)?;

    let kinds = argus::record_kinds();
    let shards: Vec<&LogReader> = shards.iter().collect();
    let mut w = LogWriter::create(&args.out)?;
    let mut tracklets: Vec<TrackletScore> = Vec::new();
    let mut viz = LinkViz::default();
    let mut summaries: Vec<ScoreSummary> = Vec::new();
    let mut written = 0u64;
    for topic in score::OUTPUT_TOPICS {
        let from: &[&LogReader] = if topic.starts_with("/score/models/") {
            std::slice::from_ref(&model)
        } else {
            &shards
        };
        match topic {
            "/score/summary" => {
                for r in &shards {
                    let mine = crate::cli::input::records::<ScoreSummary>(r, topic)?;
                    let [one] = <[ScoreSummary; 1]>::try_from(mine).map_err(|m| {
                        anyhow::anyhow!(
                            "{}: topic {topic} has {} records; expected one argus.ScoreSummary",
                            r.path().display(),
                            m.len()
                        )
                    })?;
                    summaries.push(one);
                }
                let summary = score::merge_summaries(&summaries).map_err(|e| anyhow::anyhow!("merge: {e}"))?;
                crate::cli::ingest::write_all(&mut w, topic, std::iter::once((0, &summary)))?;
                written += 1;
            }
            "/viz/score" => {
                let drawn = std::mem::take(&mut viz).draw(&tracklets, params.viz_lifetime_s);
                written += drawn.len() as u64;
                crate::cli::ingest::write_all(&mut w, topic, drawn.iter().map(|(t, u)| (*t, u)))?;
            }
            _ => {
                let mut channel = None;
                for r in from {
                    if let Some(c) = r.channels().iter().find(|c| c.topic == topic) {
                        kind_of(r.path(), c, &kinds)?;
                    }
                }
                let mut last_link: Option<(String, String)> = None;
                let mut each = |t: u64, m: RawMessage| -> anyhow::Result<()> {
                    {
                        // The single run's order, which the blocks give when tracklet ids are `camera/…`:
                        // checked, so that a merge that passes is that order.
                        let unordered = |what: &str| {
                            anyhow::anyhow!(
                                "merge: topic {topic}: {what} comes after a later one of an earlier shard; expected apply shards whose blocks are ranges of tracklet ids (ids `camera/…`)"
                            )
                        };
                        match topic {
                            "/score/tracklets" => {
                                let s: TrackletScore = decoded(&m.data, topic, t)?;
                                if tracklets
                                    .last()
                                    .is_some_and(|p| (p.start_ns, &p.tracklet_id) >= (s.start_ns, &s.tracklet_id))
                                {
                                    return Err(unordered(&format!("tracklet {}", s.tracklet_id)));
                                }
                                tracklets.push(s);
                            }
                            "/score/links" => {
                                let l: LinkEnds = decoded(&m.data, topic, t)?;
                                let key = (l.from_tracklet_id, l.to_tracklet_id);
                                if last_link.as_ref().is_some_and(|p| *p >= key) {
                                    return Err(unordered(&format!("link {} → {}", key.0, key.1)));
                                }
                                viz.add(&key.0, &key.1, l.from_camera_id != l.to_camera_id, l.p_link);
                                last_link = Some(key);
                            }
                            _ => {}
                        }
                        let channel = match &mut channel {
                            Some(c) => c,
                            slot => {
                                let kind = kinds
                                    .iter()
                                    .find(|k| k.schema_name == m.channel.schema_name)
                                    .expect("kind_of checked every channel");
                                slot.insert(w.channel_of(topic, kind)?)
                            }
                        };
                        w.write_json(channel, t, &m.data)?;
                        written += 1;
                    }
                    Ok(())
                };
                if topic == "/score/tracklets" {
                    // At each tracklet's start: interleaved by time, equal times in block order.
                    in_time_order(from, topic, |t, at_t| {
                        at_t.into_iter().flatten().try_for_each(|m| each(t, m))
                    })?;
                } else {
                    // At time 0 (links, models): one shard after another, streamed.
                    for r in from {
                        for m in r.raw_messages(Some(&[topic]))? {
                            let m = m?;
                            if m.log_time_ns != 0 {
                                anyhow::bail!(
                                    "{}: topic {topic}: a message at {} ns; expected every one at time 0, as score writes them",
                                    r.path().display(),
                                    m.log_time_ns
                                );
                            }
                            each(0, m)?;
                        }
                    }
                }
            }
        }
    }
    let path = w.finish(&provenance).context("merge")?;
    let s = score::merge_summaries(&summaries).map_err(|e| anyhow::anyhow!("merge: {e}"))?;
    ui.note(&format!(
        "wrote {}: {} messages from the model file and {} apply shards of `score`: {} tracklets, {} candidate links",
        path.display(),
        written,
        shards.len(),
        s.tracklets,
        s.links
    ));
    Ok(Outcome::Success)
}

/// What the drawing of `/viz/score` needs of a link.
#[derive(serde::Deserialize)]
struct LinkEnds {
    from_tracklet_id: String,
    to_tracklet_id: String,
    from_camera_id: String,
    to_camera_id: String,
    p_link: f64,
}

fn decoded<T: serde::de::DeserializeOwned>(data: &[u8], topic: &str, t: u64) -> anyhow::Result<T> {
    argus::log::reader::decode::<T>(data)
        .map_err(|(path, e)| anyhow::anyhow!("topic {topic}, message at {t} ns: field {path}: {e}"))
}

/// `provenance` with each shard an input, with its digest and its sources, and the shards' diagnostics added
/// up.
fn merged_provenance(
    mut provenance: Provenance,
    args: &Args,
    readers: &[LogReader],
    provenances: &[Provenance],
) -> anyhow::Result<Provenance> {
    let mut diagnostics = Diagnostics::default();
    for ((path, r), p) in args.shards.iter().zip(readers).zip(provenances) {
        provenance.add_input_digest(path, r.sha256_hex()?);
        provenance.carry_sources(p);
        for d in &p.diagnostics {
            diagnostics.add(&d.code, d.count, d.detail.clone());
        }
    }
    provenance.diagnostics = diagnostics.into_sorted();
    Ok(provenance)
}

/// Calls `f` with each time any reader has a message of `topic` at, in time order, and the readers' messages
/// at that time (each reader's in file order; readers without one left out), in reader order.
fn in_time_order(
    readers: &[&LogReader],
    topic: &str,
    mut f: impl FnMut(u64, Vec<Vec<RawMessage>>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut streams = readers
        .iter()
        .map(|r| r.raw_messages(Some(&[topic])).map(|m| m.peekable()))
        .collect::<Result<Vec<_>, _>>()?;
    loop {
        // The earliest time any shard has next; each shard's messages at that time, in shard order.
        let mut next: Option<u64> = None;
        for s in &mut streams {
            if let Some(m) = s.peek() {
                let m = m.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
                next = Some(next.map_or(m.log_time_ns, |t: u64| t.min(m.log_time_ns)));
            }
        }
        let Some(t) = next else { return Ok(()) };
        let mut at_t: Vec<Vec<RawMessage>> = Vec::new();
        for s in &mut streams {
            let mut mine = Vec::new();
            while s.peek().is_some_and(|m| m.as_ref().is_ok_and(|m| m.log_time_ns == t)) {
                mine.push(s.next().expect("peeked")?);
            }
            if !mine.is_empty() {
                at_t.push(mine);
            }
        }
        f(t, at_t)?;
    }
}

/// Shards of `argus split` are a stage's inputs, not its outputs: merge has no stage to stand for.
fn refuse_split(reader: &LogReader, provenance: &Provenance) -> anyhow::Result<()> {
    if provenance.stage == SPLIT_STAGE {
        anyhow::bail!(
            "{}: a shard of `argus split` (of {}); merge reads what a stage wrote for each shard",
            reader.path().display(),
            provenance.inputs.first().map_or("a scene", |i| i.name.as_str())
        );
    }
    Ok(())
}

/// One scene update of several shards' updates at one time: their entities sorted by id (as a stage
/// drawing the whole sorts them; equal ids in shard order), their deletions in shard order. Entities and
/// deletions are spliced as the shards wrote them, so the update is the bytes the stage writes for the whole.
fn combine_scene_updates(topic: &str, t: u64, updates: &[&[u8]]) -> anyhow::Result<Vec<u8>> {
    let bad = |e: json_bytes::NotJson, field: &str| {
        anyhow::anyhow!("topic {topic}, message at {t} ns: field {field}: {e}; expected a foxglove.SceneUpdate")
    };
    let mut deletions: Vec<&[u8]> = Vec::new();
    let mut entities: Vec<(std::borrow::Cow<'_, str>, &[u8])> = Vec::new();
    for &update in updates {
        let list = |field: &str| -> anyhow::Result<Vec<&[u8]>> {
            match json_bytes::field(update, field).map_err(|e| bad(e, field))? {
                Some(array) => json_bytes::elements(array).map_err(|e| bad(e, field)),
                None => Ok(Vec::new()),
            }
        };
        deletions.extend(list("deletions")?);
        for e in list("entities")? {
            let id = json_bytes::field(e, "id")
                .and_then(|id| id.map_or(Ok(None), json_bytes::string))
                .map_err(|err| bad(err, "entities.id"))?
                .ok_or_else(|| anyhow::anyhow!("topic {topic}, message at {t} ns: an entity without an id"))?;
            entities.push((id, e));
        }
    }
    entities.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Vec::with_capacity(updates.iter().map(|u| u.len()).sum::<usize>() + 32);
    out.extend_from_slice(b"{\"deletions\":[");
    for (i, d) in deletions.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(d);
    }
    out.extend_from_slice(b"],\"entities\":[");
    for (i, (_, e)) in entities.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(e);
    }
    out.extend_from_slice(b"]}");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use argus::viz::{SceneEntity, SceneEntityDeletion, Time};

    fn update(ids: &[&str], deleted: &[&str]) -> SceneUpdate {
        let mut u = SceneUpdate::default();
        for id in ids {
            u.entities.push(SceneEntity::new(Time::ZERO, "world", *id));
        }
        for id in deleted {
            u.deletions.push(SceneEntityDeletion::matching_id(Time::ZERO, *id));
        }
        u
    }

    /// The spliced update is the bytes serde writes for the combined update (what a single run draws).
    #[test]
    fn spliced_scene_updates_are_the_bytes_of_the_whole_update() {
        let shards = [
            update(&["b", "d\"q"], &["x"]),
            update(&["a", "c"], &[]),
            update(&["b"], &["y"]),
        ];
        let raw: Vec<Vec<u8>> = shards.iter().map(|u| serde_json::to_vec(u).unwrap()).collect();
        let raw: Vec<&[u8]> = raw.iter().map(|u| &u[..]).collect();
        let mut whole = SceneUpdate::default();
        for u in &shards {
            whole.deletions.extend(u.deletions.clone());
            whole.entities.extend(u.entities.clone());
        }
        whole.entities.sort_by(|a, b| a.id.cmp(&b.id));
        let spliced = combine_scene_updates("/viz/t", 5, &raw).unwrap();
        assert_eq!(
            String::from_utf8(spliced).unwrap(),
            serde_json::to_string(&whole).unwrap()
        );
    }
}
