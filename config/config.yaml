# The city the workflow runs on and how it is cut (workflow/Snakefile). `make city` runs it; keys can be
# overridden on the command line: snakemake --config shards=8 town_cameras=100.

# The argus binary every rule calls (the same commands as the Makefile's single-machine path).
argus: target/release/argus
# Where every file goes.
out: out/city
# The generated town: `argus synth town` with these settings (seeded: the same town every run).
town_cameras: 16
town_duration_min: 30
town_seed: 1
# Camera shards (`argus ingest nocross --shards`, the files `argus split --by camera --shards` writes):
# tracklets run once per shard.
shards: 4
# Blocks of from-cameras (`argus score --model --shards`): score's apply runs once per block, after one
# `score --learn`.
score_shards: 4
# Blocks of cameras score --learn runs in (`argus score --learn --shards`), before one
# `score --learn --from-shards` fits the models from their parts. Each block reads the whole scene for its
# GPS fixes, so the fewest blocks whose jobs fit mem_mb cost the least CPU (2 at 1,000 cameras x 1 h, each
# about 1.4 GB: docs/scale.md).
learn_shards: 4
# Time windows of associate (`argus associate --windows`, then `argus stitch`); 0: associate is one job.
associate_windows: 0
# How far each window reaches past its core, seconds: past the longest candidate link's gap for no link cut
# (docs/scale.md has the gap to the single run's optimum).
associate_overlap_s: 800
# Peak memory each job may take, MB (what a cluster executor reserves).
mem_mb: 2000
