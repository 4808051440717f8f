# argus: the commands a user and CI run. `make demo` runs the main job on the built-in scenario; `make test`
# runs every test, the outside referees included (what .ci/run calls).

CARGO ?= cargo
ARGUS_RELEASE := target/release/argus
ARGUS_DEBUG := target/debug/argus
PYTHON := target/tools-venv/bin/python
OUT := out

.PHONY: demo test cargo-test referee golden bench bench-ingest bench-tracklets bench-export fuzz lint clean-out

## demo: generate the built-in scenes (smoke, plaza, town), ingest them, replay the plaza with the mutual-information
## controller, run tracklets, score and associate on the town, describe and validate the results, and print the
## per-camera and cross-camera metrics.
DEMO := $(OUT)/smoke.mcap $(OUT)/plaza-scene.mcap $(OUT)/plaza-replay.mcap $(OUT)/town-scene.mcap $(OUT)/town-tracklets.mcap
# Association: the town's scored tracklets into trajectories (its network also exported for other solvers).
DEMO += $(OUT)/town-trajectories.mcap
DEMO += $(OUT)/town-scores.mcap
demo: $(DEMO)
	$(ARGUS_RELEASE) info $(DEMO)
	$(ARGUS_RELEASE) validate $(DEMO)
	$(ARGUS_RELEASE) eval tracklets $(OUT)/town-tracklets.mcap --scene $(OUT)/town-scene.mcap -o $(OUT)/town-tracklet-metrics.mcap --report $(OUT)/town-tracklet-report
	$(ARGUS_RELEASE) eval trajectories $(OUT)/town-trajectories.mcap --tracklets $(OUT)/town-tracklets.mcap --scene $(OUT)/town-scene.mcap -o $(OUT)/town-trajectory-metrics.mcap --report $(OUT)/town-trajectory-report
	$(MAKE) --no-print-directory eval-wildtrack

$(OUT)/smoke.mcap: | build-release
	@mkdir -p $(OUT)
	$(ARGUS_RELEASE) synth smoke -o $@

$(OUT)/plaza/truth.json: | build-release
	$(ARGUS_RELEASE) synth plaza --seed 1 --out-dir $(OUT)/plaza

$(OUT)/plaza-scene.mcap: $(OUT)/plaza/truth.json
	$(ARGUS_RELEASE) ingest wildtrack --dir $(OUT)/plaza --config $(OUT)/plaza/wildtrack.toml -o $@

$(OUT)/plaza-replay.mcap: $(OUT)/plaza-scene.mcap | build-release
	$(ARGUS_RELEASE) replay $< -o $@

$(OUT)/town/truth.json: | build-release
	$(ARGUS_RELEASE) synth town --seed 1 --out-dir $(OUT)/town

$(OUT)/town-scene.mcap: $(OUT)/town/truth.json
	$(ARGUS_RELEASE) ingest nocross --dir $(OUT)/town -o $@

$(OUT)/town-tracklets.mcap: $(OUT)/town-scene.mcap | build-release
	$(ARGUS_RELEASE) tracklets $< -o $@

$(OUT)/town-trajectories.mcap: $(OUT)/town-scores.mcap | build-release
	$(ARGUS_RELEASE) associate $< -o $@
	$(ARGUS_RELEASE) flow export $< -o $(OUT)/town-graph.txt
	$(ARGUS_RELEASE) flow solve $(OUT)/town-graph.txt
$(OUT)/town-scores.mcap: $(OUT)/town-tracklets.mcap $(OUT)/town-scene.mcap | build-release
	$(ARGUS_RELEASE) score $< --scene $(OUT)/town-scene.mcap -o $@

.PHONY: build-release
build-release:
	$(CARGO) build --release --locked

## test: unit, integration and golden tests, then the referees on every MCAP file the tests wrote, then the
## workflow against the single run.
test: cargo-test referee workflow-test

cargo-test:
	$(CARGO) test --locked

referee: cargo-test
	bash tools/setup.sh
	$(PYTHON) tools/referee.py --self-test
	$(PYTHON) tools/tsai_referee.py --self-test
	$(PYTHON) tools/tsai_referee.py target/tmp/argus-outputs/tsai-projections.json
	$(PYTHON) tools/filterpy_referee.py --self-test
	$(PYTHON) tools/filterpy_referee.py
	$(PYTHON) tools/motmetrics_referee.py --argus $(ARGUS_DEBUG)
	$(PYTHON) tools/trackeval_referee.py --argus $(ARGUS_DEBUG)
	$(PYTHON) tools/trackeval_referee.py --folder target/tmp/argus-outputs/export-trackeval --argus-json target/tmp/argus-outputs/export-trackeval.json
	$(PYTHON) tools/ortools_referee.py --self-test
	$(PYTHON) tools/ortools_referee.py --argus $(ARGUS_DEBUG)
	$(PYTHON) tools/mi_referee.py --self-test
	$(PYTHON) tools/mi_referee.py
	$(ARGUS_DEBUG) bench replay --exact-only --repeat 1 --export target/tmp/argus-outputs/stonesoup-case.json
	$(PYTHON) tools/stonesoup_referee.py target/tmp/argus-outputs/stonesoup-case.json
	$(PYTHON) tools/referee.py --argus $(ARGUS_DEBUG) target/tmp/argus-outputs fixtures/golden
	$(PYTHON) tools/browser_check.py target/tmp/argus-outputs/report-tracklets target/tmp/argus-outputs/report-replay
	$(PYTHON) tools/mcap_matrix.py --argus $(ARGUS_DEBUG) --stride 7

## mcap-matrix: every option combination of the official Python MCAP writer (make test runs every 7th).
.PHONY: mcap-matrix
mcap-matrix:
	$(CARGO) build --locked
	bash tools/setup.sh
	$(PYTHON) tools/mcap_matrix.py --argus $(ARGUS_DEBUG)

## mi-referee: the controller's information values (target information, eq. (10)) against tools/mi_referee.py.
.PHONY: mi-referee
mi-referee:
	$(CARGO) test --locked --test it replay::information_values_for_the_referee
	bash tools/setup.sh
	$(PYTHON) tools/mi_referee.py --self-test
	$(PYTHON) tools/mi_referee.py

## golden: rewrite fixtures/golden/*.mcap and schemas/*.json from the current code (say why in the commit).
golden:
	UPDATE_GOLDEN=1 $(CARGO) test --locked

## bench: the log benchmark beside the official Python reader, eval beside py-motmetrics, and the flow solver
## beside OR-tools (figures for docs/benchmarks.md).
bench: build-release
	bash tools/setup.sh
	$(PYTHON) tools/bench_log.py --argus $(ARGUS_RELEASE) --records 1000000
	$(PYTHON) tools/bench_eval.py --argus $(ARGUS_RELEASE)
	$(PYTHON) tools/bench_hota.py --argus $(ARGUS_RELEASE)
	$(PYTHON) tools/ortools_referee.py --bench --argus $(ARGUS_RELEASE)

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --locked --all-targets -- -D warnings

clean-out:
	rm -rf $(OUT)

## bench-ingest: town scenes of 20 cameras × 15 and × 30 minutes, CSV to MCAP; time and peak memory of each
## (memory must not grow with the length of the recording), with 1 thread and with 2 (the second compresses);
## both outputs must be byte-identical. Then `argus bench ingest` on the 30-minute town: the stage contract's own
## cost per detection on one core (parse, JSON-encode, zstd), the floor under any ingest; and on a CityFlow layout
## of 20 cameras × 30 minutes (`synth cityflow`), with `ingest cityflow` run beside its floor and the ratio.
bench-ingest: build-release
	@for minutes in 15 30; do \
	  $(ARGUS_RELEASE) -q synth town --cameras 20 --duration-min $$minutes --out-dir target/bench-town-$$minutes && \
	  n=$$(($$(wc -l < target/bench-town-$$minutes/detections.csv) - 1)) && \
	  echo "town 20 cameras x $$minutes min: $$n detections, $$(($$(wc -l < target/bench-town-$$minutes/gps.csv) - 1)) GPS fixes" && \
	  for t in 1 2; do \
	    RAYON_NUM_THREADS=$$t /usr/bin/time -f "%e %U %M" -o target/bench-town-$$minutes-$$t.time \
	      $(ARGUS_RELEASE) -q ingest nocross --dir target/bench-town-$$minutes -o target/bench-town-$$minutes-$$t.mcap || exit 1; \
	    awk -v n=$$n -v t=$$t '{ printf "  ingest nocross, %d thread(s): %.2f s (%.2f s CPU), %.0f detections/s, peak memory %d KB\n", t, $$1, $$2, n / $$1, $$3 }' \
	      target/bench-town-$$minutes-$$t.time; \
	  done; \
	  cmp -s target/bench-town-$$minutes-1.mcap target/bench-town-$$minutes-2.mcap || { echo "outputs differ"; exit 1; }; \
	done
	RAYON_NUM_THREADS=1 $(ARGUS_RELEASE) bench ingest target/bench-town-30
	$(ARGUS_RELEASE) -q synth cityflow --config fixtures/bench-cityflow.toml --cameras 20 --duration-min 30 \
	  --out-dir target/bench-cityflow-30
	RAYON_NUM_THREADS=1 $(ARGUS_RELEASE) bench ingest target/bench-cityflow-30

## bench-tracklets: argus tracklets on a town of 100 cameras × 60 minutes (generated and ingested once, kept in
## target/bench-tracklets), timed whole (read, track, write) with 1 and then 2 rayon threads in one run:
## detections per second of each and the speed-up. Both outputs must be byte-identical.
BENCH_TOWN := target/bench-tracklets/town
bench-tracklets: build-release
	@mkdir -p target/bench-tracklets
	@test -f $(BENCH_TOWN).mcap || { \
	  $(ARGUS_RELEASE) -q synth town --cameras 100 --duration-min 60 --out-dir $(BENCH_TOWN) && \
	  $(ARGUS_RELEASE) -q ingest nocross --dir $(BENCH_TOWN) -o $(BENCH_TOWN).mcap; }
	@n=$$($(ARGUS_RELEASE) info $(BENCH_TOWN).mcap | awk '$$1 == "/scene/detections" {print $$3}'); \
	for t in 1 2; do \
	  start=$$(date +%s.%N); \
	  RAYON_NUM_THREADS=$$t $(ARGUS_RELEASE) -q tracklets $(BENCH_TOWN).mcap -o target/bench-tracklets/tracklets-$$t.mcap || exit 1; \
	  end=$$(date +%s.%N); \
	  eval "s$$t=$$(awk -v a=$$start -v b=$$end 'BEGIN { print b - a }')"; \
	done; \
	cmp -s target/bench-tracklets/tracklets-1.mcap target/bench-tracklets/tracklets-2.mcap || { echo "outputs differ"; exit 1; }; \
	awk -v n=$$n -v a=$$s1 -v b=$$s2 'BEGIN { \
	  printf "tracklets, 100 cameras x 60 min, %d detections:\n", n; \
	  printf "  1 thread:  %.2f s, %.0f detections/s\n", a, n / a; \
	  printf "  2 threads: %.2f s, %.0f detections/s (target 1000000)\n", b, n / b; \
	  printf "  speed-up 1 -> 2 threads: %.2f\n", a / b }'

## bench-export: `argus bench export` on a town of 40 cameras × 30 minutes (generated, ingested and tracked once,
## kept in target/bench-export): export mot's phases on one core, MCAP to text in boxes/s (target 500000), beside
## the generic reader's decode of the same messages.
BENCH_EXPORT := target/bench-export/town
bench-export: build-release
	@mkdir -p target/bench-export
	@test -f $(BENCH_EXPORT)-tracklets.mcap || { \
	  $(ARGUS_RELEASE) -q synth town --cameras 40 --duration-min 30 --out-dir $(BENCH_EXPORT) && \
	  $(ARGUS_RELEASE) -q ingest nocross --dir $(BENCH_EXPORT) -o $(BENCH_EXPORT).mcap && \
	  $(ARGUS_RELEASE) -q tracklets $(BENCH_EXPORT).mcap -o $(BENCH_EXPORT)-tracklets.mcap; }
	$(ARGUS_RELEASE) -q bench export $(BENCH_EXPORT)-tracklets.mcap --scene $(BENCH_EXPORT).mcap \
	  --out-dir target/bench-export/mot --repeat 5

## fuzz: run every fuzz target (the parsers', the MCAP log reader's) for FUZZ_SECONDS each (cargo-fuzz; cargo install gets it if missing).
FUZZ_SECONDS ?= 60
FUZZ_TARGETS := mot cvml wildtrack calibration nocross log
fuzz:
	@command -v cargo-fuzz >/dev/null || $(CARGO) install --locked cargo-fuzz
	@# The log reader's fuzzing starts from a real file (its corpus folder is the fuzzer's own, not tracked).
	@mkdir -p fuzz/corpus/log && cp -n fixtures/golden/smoke.mcap fuzz/corpus/log/
	@for t in $(FUZZ_TARGETS); do \
	  echo "fuzz $$t ($(FUZZ_SECONDS) s)"; \
	  $(CARGO) fuzz run --sanitizer none --release $$t -- -max_total_time=$(FUZZ_SECONDS) || exit 1; \
	done

## bench-flow: the flow solver beside OR-tools' SimpleMinCostFlow alone, in one run: the muSSP sample and random
## networks in tracklet form of about 1e5, 1e6 and 1e7 arcs (ratios and log-log slopes).
.PHONY: bench-flow
bench-flow: build-release
	bash tools/setup.sh
	$(PYTHON) tools/ortools_referee.py --bench --argus $(ARGUS_RELEASE)

## bench-associate: argus associate's stages on the demo's town scores (paper scale: 4 cameras, 24 minutes),
## seconds and milliseconds per frame.
.PHONY: bench-associate
bench-associate: $(OUT)/town-scores.mcap | build-release
	$(ARGUS_RELEASE) bench associate $(OUT)/town-scores.mcap --fps 6
## bench-score: argus score timed whole (read, learn, score, write) with 1 and then 2 rayon threads in one run,
## on the default town (4 cameras x 24 minutes, the demo's files; the paper's scale) and on the town of
## bench-tracklets (100 cameras x 60 minutes, its tracklets made once and kept). Outputs must be byte-identical.
## Then argus associate on the scores (2 threads), and score + associate together (the issue's budgets: under 1 s
## at 4 x 24, under 60 s at 100 x 60), also in milliseconds per frame (the paper's unit).
.PHONY: bench-score
BENCH_SCORE := target/bench-score
bench-score: build-release $(OUT)/town-tracklets.mcap
	@mkdir -p $(BENCH_SCORE) target/bench-tracklets
	@test -f $(BENCH_TOWN).mcap || { \
	  $(ARGUS_RELEASE) -q synth town --cameras 100 --duration-min 60 --out-dir $(BENCH_TOWN) && \
	  $(ARGUS_RELEASE) -q ingest nocross --dir $(BENCH_TOWN) -o $(BENCH_TOWN).mcap; }
	@test -f $(BENCH_SCORE)/tracklets-100x60.mcap || \
	  $(ARGUS_RELEASE) -q tracklets $(BENCH_TOWN).mcap -o $(BENCH_SCORE)/tracklets-100x60.mcap
	@for case in "4x24 $(OUT)/town-tracklets.mcap $(OUT)/town-scene.mcap 1440" \
	             "100x60 $(BENCH_SCORE)/tracklets-100x60.mcap $(BENCH_TOWN).mcap 3600"; do \
	  set -- $$case; \
	  for t in 1 2; do \
	    start=$$(date +%s.%N); \
	    RAYON_NUM_THREADS=$$t $(ARGUS_RELEASE) -q score $$2 --scene $$3 -o $(BENCH_SCORE)/scores-$$1-$$t.mcap || exit 1; \
	    end=$$(date +%s.%N); \
	    eval "s$$t=$$(awk -v a=$$start -v b=$$end 'BEGIN { print b - a }')"; \
	  done; \
	  cmp -s $(BENCH_SCORE)/scores-$$1-1.mcap $(BENCH_SCORE)/scores-$$1-2.mcap || { echo "$$1: outputs differ"; exit 1; }; \
	  start=$$(date +%s.%N); \
	  RAYON_NUM_THREADS=2 $(ARGUS_RELEASE) -q associate $(BENCH_SCORE)/scores-$$1-2.mcap -o $(BENCH_SCORE)/trajectories-$$1.mcap || exit 1; \
	  end=$$(date +%s.%N); \
	  as=$$(awk -v a=$$start -v b=$$end 'BEGIN { print b - a }'); \
	  n=$$($(ARGUS_RELEASE) info $$2 | awk '$$1 == "/tracklets" {print $$3}'); \
	  l=$$($(ARGUS_RELEASE) info $(BENCH_SCORE)/scores-$$1-2.mcap | awk '$$1 == "/score/links" {print $$3}'); \
	  awk -v c=$$1 -v n=$$n -v l=$$l -v a=$$s1 -v b=$$s2 -v d=$$4 -v as=$$as 'BEGIN { \
	    printf "score, town %s (cameras x minutes): %d tracklets, %d candidate links\n", c, n, l; \
	    printf "  1 thread:  %.2f s\n", a; \
	    printf "  2 threads: %.2f s (%.2f ms per frame at 6 fps), speed-up %.2f\n", b, 1000 * b / (d * 6), a / b; \
	    printf "  then associate, 2 threads: %.2f s; score + associate %.2f s (%.2f ms per frame at 6 fps)\n", \
	      as, b + as, 1000 * (b + as) / (d * 6) }'; \
	done

## table4: the max-flow paper's Table 4 beside argus on the town under the paper's conditions (synth town --preset
## nocross-paper), 5 seeds, with the ablations of tools/table4.json; prints and writes out/table4/table4.md.
.PHONY: table4
table4: build-release
	python3 tools/table4.py --argus $(ARGUS_RELEASE) --out-dir $(OUT)/table4

## bench-replay: time per decision of the replay's controller (greedy on three sizes, exact on 3 × 25 × 3), one
## core, and the exact case beside Stone Soup's brute-force and greedy sensor managers (figures for
## docs/benchmarks.md).
.PHONY: bench-replay
bench-replay: build-release
	$(ARGUS_RELEASE) bench replay --export target/bench-replay-case.json
	$(PYTHON) tools/stonesoup_referee.py target/bench-replay-case.json

## experiment-active: the paper's Figure 5 under its section-4 protocol (--protocol paper) in scenes where
## acquisition is at stake (fixtures/active/: a size-dependent detector per scene, a larger plaza with arrivals
## spread over the minute): every strategy, 20 seeds, actors 1, 2, 4, 8, on the plaza, PETS 2009 S2L1 (8 views,
## boxes projected into the others) and WILDTRACK; tables, experiment.json and SVG plots under
## out/experiment-*. bench-active: one replay of PETS S2L1 (views 1, 5, 7) under the protocol, exact search,
## one core (docs/benchmarks.md).
.PHONY: experiment-active bench-active
DATA ?= ../shared/data
ACTIVE_SWEEP ?= --protocol paper --actors 1,2,4,8 --seeds 20
PETS_S2L1 := --annotations $(DATA)/pets2009/annotations/PETS2009-S2L1.xml
experiment-active: build-release
	@mkdir -p $(OUT)
	$(ARGUS_RELEASE) -q synth plaza --seed 3 --config fixtures/active/plaza-acquisition.toml --out-dir $(OUT)/plaza-acquisition
	$(ARGUS_RELEASE) -q ingest wildtrack --dir $(OUT)/plaza-acquisition --config $(OUT)/plaza-acquisition/wildtrack.toml -o $(OUT)/plaza-acquisition.mcap
	$(ARGUS_RELEASE) experiment active $(OUT)/plaza-acquisition.mcap --occluders $(OUT)/plaza-acquisition/truth.json $(ACTIVE_SWEEP) --config fixtures/active/acquisition-plaza.toml --out-dir $(OUT)/experiment-plaza
	$(ARGUS_RELEASE) -q ingest cvml $(PETS_S2L1) $(foreach v,1 2 3 4 5 6 7 8,--calibration $(DATA)/pets2009/calibration/View_00$(v).xml) --project-views -o $(OUT)/pets-s2l1-8.mcap
	$(ARGUS_RELEASE) experiment active $(OUT)/pets-s2l1-8.mcap $(ACTIVE_SWEEP) --config fixtures/active/acquisition-pets.toml --out-dir $(OUT)/experiment-pets
	$(ARGUS_RELEASE) -q ingest wildtrack --dir $(DATA)/wildtrack -o $(OUT)/wildtrack.mcap
	$(ARGUS_RELEASE) experiment active $(OUT)/wildtrack.mcap $(ACTIVE_SWEEP) --config fixtures/active/acquisition-wildtrack.toml --out-dir $(OUT)/experiment-wildtrack

bench-active: SHELL := /bin/bash
bench-active: build-release
	@mkdir -p $(OUT)
	$(ARGUS_RELEASE) -q ingest cvml $(PETS_S2L1) $(foreach v,1 5 7,--calibration $(DATA)/pets2009/calibration/View_00$(v).xml) --project-views -o $(OUT)/pets-s2l1.mcap
	time RAYON_NUM_THREADS=1 $(ARGUS_RELEASE) -q replay $(OUT)/pets-s2l1.mcap --protocol paper --search exact -o $(OUT)/pets-s2l1-paper.mcap
	time RAYON_NUM_THREADS=1 $(ARGUS_RELEASE) -q replay $(OUT)/pets-s2l1.mcap -o $(OUT)/pets-s2l1-default.mcap

## eval-wildtrack: the cross-camera chain on WILDTRACK (7 overlapping views, real identities, no detections):
## ingest, simulated detections from the ground truth (WILDTRACK_DETECTOR), tracklets, score (overlap and rejoin
## candidates; no GPS, areas or colour), associate, and `eval trajectories`: the Table-4-shaped table, the
## per-camera table and the multi-camera IDF1, with a report folder (plots) and metrics.json. Skipped, with a
## message, when $(DATA)/wildtrack is absent.
.PHONY: eval-wildtrack
WILDTRACK_DETECTOR ?= --miss-rate 0.1 --box-noise-px 2 --false-alarms-per-frame 0.2 --seed 1
WILDTRACK_TRACKLETS ?= --initial-velocity-sd-px-per-s 60 --margin-nats 0.5 --process-noise-px2-per-s3 300
WILDTRACK_SCORE ?= --overlap-max-distance-m 1 --rejoin-max-gap-s 2 --rejoin-max-distance-m 2
WT := $(OUT)/wildtrack-cross
eval-wildtrack: build-release
	@if [ ! -d $(DATA)/wildtrack ]; then echo "eval-wildtrack: $(DATA)/wildtrack not found; skipped"; else \
	  mkdir -p $(WT) && \
	  $(ARGUS_RELEASE) -q ingest wildtrack --dir $(DATA)/wildtrack -o $(WT)/scene.mcap && \
	  $(ARGUS_RELEASE) -q synth detections $(WT)/scene.mcap -o $(WT)/scene-detections.mcap $(WILDTRACK_DETECTOR) && \
	  $(ARGUS_RELEASE) -q tracklets $(WT)/scene-detections.mcap -o $(WT)/tracklets.mcap $(WILDTRACK_TRACKLETS) && \
	  $(ARGUS_RELEASE) -q score $(WT)/tracklets.mcap --scene $(WT)/scene-detections.mcap -o $(WT)/scores.mcap $(WILDTRACK_SCORE) && \
	  $(ARGUS_RELEASE) -q associate $(WT)/scores.mcap -o $(WT)/trajectories.mcap && \
	  echo "WILDTRACK, simulated detector: $(WILDTRACK_DETECTOR)" && \
	  $(ARGUS_RELEASE) eval trajectories $(WT)/trajectories.mcap --tracklets $(WT)/tracklets.mcap \
	    --scene $(WT)/scene-detections.mcap -o $(WT)/trajectory-metrics.mcap --report $(WT)/trajectory-report; \
	fi

## city: the Snakemake workflow (workflow/Snakefile, config/config.yaml) on this machine (local executor,
## 2 cores): a generated town split into camera shards through the whole chain, into out/city. The same argus
## commands as the single-machine targets above; docs/scale.md has the plan and the Slurm and Kubernetes
## profiles.
.PHONY: city workflow-test
SNAKEMAKE := target/workflow-venv/bin/snakemake
city: build-release
	bash tools/setup.sh
	$(SNAKEMAKE) --snakefile workflow/Snakefile --workflow-profile workflow/profiles/local

## workflow-test: a town of 16 cameras x 30 minutes in 4 camera shards through the workflow: tracklets, links
## and trajectories against the single run, a SIGKILLed job rerun to the same bytes, a corrupt shard failing
## alone (tools/workflow_test.py).
workflow-test: build-release
	bash tools/setup.sh
	$(PYTHON) tools/workflow_test.py --argus $(ARGUS_RELEASE) --snakemake $(SNAKEMAKE) --out target/workflow-test

## bench-city: the issue's city benchmark (tools/bench_city.py): a town of CITY_CAMERAS x CITY_MINUTES (1,000 x
## 60: 9 GB of CSV, about 25 GB of scratch) through workflow/Snakefile on this machine (local executor, 2 cores),
## every job's wall, CPU and peak memory timed inside the workflow, Snakemake's own cost (the same DAG with jobs
## that do nothing) and its dry run; beside the single-process chain on a town of CITY_BASELINE cameras in the
## same run (before the city and after it), for the ratio of CPU per camera-hour. Figures for docs/scale.md and
## docs/benchmarks.md. Learning runs in the fewest blocks whose jobs stay under 2 GB at 1,000 cameras: 2 (each
## about 1.4 GB; 8 blocks take 0.44 GB each but twice the CPU: docs/scale.md).
.PHONY: bench-city bench-city-jobs
CITY_CAMERAS ?= 1000
CITY_MINUTES ?= 60
CITY_SHARDS ?= 80
CITY_SCORE_SHARDS ?= 8
CITY_LEARN_SHARDS ?= 2
CITY_WINDOWS ?= 4
CITY_BASELINE ?= 100
bench-city: build-release
	bash tools/setup.sh
	$(PYTHON) tools/bench_city.py --argus $(ARGUS_RELEASE) --snakemake $(SNAKEMAKE) --out target/bench-city \
	  --cameras $(CITY_CAMERAS) --minutes $(CITY_MINUTES) --shards $(CITY_SHARDS) --score-shards $(CITY_SCORE_SHARDS) \
	  --learn-shards $(CITY_LEARN_SHARDS) --windows $(CITY_WINDOWS) --overlap-s 800 --sharded-only --baseline-cameras $(CITY_BASELINE)

## bench-shard-floor: the floor sharding sets under the stage contract (tools/bench_shard_floor.py), on the files
## `make bench-city` leaves in target/bench-city/workflow: what any sharded run of those records pays beyond the
## single process (the shards written beside the scene, the merges, the files the blocks and windows read again,
## the links the windows' overlaps hold twice), each part at its least on one core, against the single process
## on the CITY_BASELINE town in the same run. docs/scale.md, "The floor sharding sets".
.PHONY: bench-shard-floor
bench-shard-floor: build-release
	$(PYTHON) tools/bench_shard_floor.py --argus $(ARGUS_RELEASE) --city target/bench-city/workflow \
	  --cameras $(CITY_CAMERAS) --minutes $(CITY_MINUTES) --baseline-town target/bench-city/town-$(CITY_BASELINE) \
	  --baseline-cameras $(CITY_BASELINE)

## bench-city-jobs: the chain on one town of JOBS_CAMERAS x CITY_MINUTES both ways, job by job: single process
## and in JOBS_SHARDS camera shards, each job's wall, CPU, peak memory and bytes in and out, the CPU per stage
## side by side; then the same sharded chain through the workflow.
JOBS_CAMERAS ?= 100
JOBS_SHARDS ?= 8
bench-city-jobs: build-release
	bash tools/setup.sh
	$(PYTHON) tools/bench_city.py --argus $(ARGUS_RELEASE) --snakemake $(SNAKEMAKE) --out target/bench-city-jobs \
	  --cameras $(JOBS_CAMERAS) --minutes $(CITY_MINUTES) --shards $(JOBS_SHARDS)

## table2: the max-flow paper's Table 2 (section 7.1, overlapping cameras, factors time, location and size) on
## `synth rooftop` (seven cameras on one roof over a signalised intersection, seeds TABLE2_SEEDS) and on
## WILDTRACK (the eval-wildtrack chain, image and ground motion): recall, MT / PT / ML, Frag and X-Frag over
## the targets seen by all cameras, with the cross-camera F and same-target precision and recall.
.PHONY: table2
TABLE2_SEEDS ?= 1 2 3
RT := $(OUT)/rooftop
table2: build-release
	@mkdir -p $(RT)
	@rows=""; for s in $(TABLE2_SEEDS); do d=$(RT)/seed-$$s; \
	  $(ARGUS_RELEASE) synth rooftop --seed $$s -o $$d-scene.mcap 2>&1 | grep 'synth rooftop:' && \
	  $(ARGUS_RELEASE) -q tracklets $$d-scene.mcap -o $$d-tracklets.mcap && \
	  $(ARGUS_RELEASE) -q score $$d-tracklets.mcap --scene $$d-scene.mcap -o $$d-scores.mcap --factors time,location,size && \
	  $(ARGUS_RELEASE) -q associate $$d-scores.mcap -o $$d-trajectories.mcap && \
	  $(ARGUS_RELEASE) -q eval trajectories $$d-trajectories.mcap --tracklets $$d-tracklets.mcap --scene $$d-scene.mcap --json > $$d-metrics.json || exit 1; \
	  rows="$$rows rooftop-seed-$$s=$$d-metrics.json"; done; \
	if [ -d $(DATA)/wildtrack ]; then \
	  $(ARGUS_RELEASE) -q ingest wildtrack --dir $(DATA)/wildtrack -o $(RT)/wildtrack.mcap && \
	  $(ARGUS_RELEASE) -q synth detections $(RT)/wildtrack.mcap -o $(RT)/wildtrack-detections.mcap $(WILDTRACK_DETECTOR) || exit 1; \
	  for m in image ground; do \
	    $(ARGUS_RELEASE) -q tracklets $(RT)/wildtrack-detections.mcap -o $(RT)/wildtrack-$$m-tracklets.mcap $(WILDTRACK_TRACKLETS) --motion $$m && \
	    $(ARGUS_RELEASE) -q score $(RT)/wildtrack-$$m-tracklets.mcap --scene $(RT)/wildtrack-detections.mcap -o $(RT)/wildtrack-$$m-scores.mcap $(WILDTRACK_SCORE) --factors time,location,size && \
	    $(ARGUS_RELEASE) -q associate $(RT)/wildtrack-$$m-scores.mcap -o $(RT)/wildtrack-$$m-trajectories.mcap && \
	    $(ARGUS_RELEASE) -q eval trajectories $(RT)/wildtrack-$$m-trajectories.mcap --tracklets $(RT)/wildtrack-$$m-tracklets.mcap --scene $(RT)/wildtrack-detections.mcap --json > $(RT)/wildtrack-$$m-metrics.json || exit 1; \
	    rows="$$rows wildtrack-$$m-motion=$(RT)/wildtrack-$$m-metrics.json"; done; \
	else echo "table2: $(DATA)/wildtrack not found; WILDTRACK rows skipped"; fi; \
	python3 tools/table2.py $$rows | tee $(RT)/table2.md
