# rollpipe: `make demo` runs the pipeline on sample_runs/, `make test` lints and tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out
CONFIG ?= configs/example.yaml

.PHONY: demo test lint format install sample-runs bench clean test-slow hidden batch validate validate-fuzzy validate-loop report-check report-examples

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/rollpipe run $(CONFIG) --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check rollpipe tests bench tools
	$(BIN)/ruff format --check rollpipe tests bench tools
	$(BIN)/lint-imports

format: $(STAMP)
	$(BIN)/ruff format rollpipe tests bench tools
	$(BIN)/ruff check --fix rollpipe tests bench tools

# two workers, one file each at a time (a file's cached chain runs stay in one worker),
# one BLAS thread per worker (two workers x two threads thrash two cores)
TEST_JOBS ?= 2
test: lint
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadfile

# the HTML report in a real browser: installs Debian's chromium (needs root) if absent,
# then the report tests, the browser ones included (they skip where chromium is absent)
report-check: $(STAMP)
	@command -v chromium >/dev/null 2>&1 || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }
	$(BIN)/python -m pytest tests/report -q -rs

# the example reports under docs/example_report (the demo and the 5-run campaign at 50 dpi,
# 64-colour PNGs), regenerated from scratch: deterministic, the same bytes every time
report-examples: $(STAMP)
	$(BIN)/python tools/report_examples.py --jobs 2

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

sample-runs: $(STAMP)
	$(BIN)/rollpipe simulate configs/synth/sample_runs.yaml --out sample_runs
	$(BIN)/rollpipe simulate configs/synth/campaign.yaml --out sample_runs/campaign

# the discrepancy loop on runs with one hidden rig or aerodynamic effect each
hidden: $(STAMP)
	$(BIN)/rollpipe simulate configs/synth/hidden_effects.yaml --out $(OUT)/hidden_runs
	$(BIN)/rollpipe run $(CONFIG) --runs '$(OUT)/hidden_runs/*' --out $(OUT)/hidden

# A batch as one make target per run (`make -j N batch RUNS=DIR OUT=DIR [CONFIG=...]`):
# each run's verdict-row file <OUT>/verdict_rows/<run_id>.json is made from the run's files
# and the config by `rollpipe run-one` (the command an array job of a cluster scheduler
# calls per run), so -j N parallelises and a rerun redoes only the runs whose inputs
# changed; then `rollpipe merge` writes verdicts.parquet/.csv, the groups and report.md.
# Bare data files (no sidecar: metadata from the config's run_log / meta_defaults) are
# targets too; give RUN_LOG=FILE so that editing the run log redoes the runs (make cannot
# read the config), and a run log inside RUNS is not taken for a run.
# On one machine the recipes call run-one / merge through a fork server (SERVE=1, the
# default): `rollpipe serve` (an order-only prerequisite, started once per make, files
# <OUT>/.rollpipe-serve.*) imports rollpipe once and hands each run-one, which
# rollpipe/serve_client.py (stdlib only, ~20 ms) asks for, to one of SERVE_WORKERS
# long-lived workers (make's -j; with none idle, and for the merge, a forked child),
# relaying its output and exit code; without a server the client runs `rollpipe
# run-one` itself. The server exits
# after the merge, when make exits (however), or after SERVE_IDLE seconds idle.
# SERVE=0: one `rollpipe run-one` process per run.
# The merge runs the group stages on make's own -j count of workers (GNU make puts -jN
# in MAKEFLAGS inside recipes; 1 without -j). With WARM_RUNS or more runs (default 40)
# a server without workers (SERVE_WORKERS=0) also warms up on a real run of each test type (rollpipe/serve_warm.py):
# ~3-5 s (contended) while the first clients wait, against ~0.1-0.5 s of CPU saved per
# child (BENCHMARKS.md), so only for a long batch.
WARM_RUNS ?= 40
MAKE_JOBS = $(or $(patsubst -j%,%,$(filter -j%,$(MAKEFLAGS))),1)
ROLLPIPE ?= $(BIN)/rollpipe
RUN_LOG ?=
SERVE ?= 1
SERVE_IDLE ?= 120
# the server's long-lived run-one workers (make's -j; 0: a forked child per run-one)
SERVE_WORKERS ?= $(MAKE_JOBS)
CLIENT_PY ?= $(firstword $(wildcard $(BIN)/python) python3)
CLIENT := $(CLIENT_PY) -I -S $(CURDIR)/rollpipe/serve_client.py --via '$(ROLLPIPE)'
ifeq ($(SERVE),1)
RUN_ONE := $(CLIENT) run-one
MERGE := $(CLIENT) merge
STOP_SERVER := $(CLIENT) stop --out $(OUT)
SERVER := serve-start
else
RUN_ONE := $(ROLLPIPE) run-one
MERGE := $(ROLLPIPE) merge
STOP_SERVER := true
SERVER :=
endif
ifdef RUNS
RUN_FILES := $(filter-out $(RUN_LOG) $(abspath $(RUN_LOG)),$(wildcard $(RUNS)/*.csv $(RUNS)/*.parquet $(RUNS)/*.mat))
RUN_IDS := $(sort $(basename $(notdir $(RUN_FILES))))
ROW_FILES := $(foreach r,$(RUN_IDS),$(OUT)/verdict_rows/$(r).json)
ifneq ($(word $(WARM_RUNS),$(RUN_FILES)),)
WARM_ARGS := --warm-config $(CONFIG) $(foreach f,$(RUN_FILES),--warm-run $(f))
endif
endif

.PHONY: serve-start
batch: $(OUT)/verdicts.parquet

$(OUT)/verdicts.parquet: $(ROW_FILES) $(CONFIG)
	@test -n "$(RUNS)" || { echo "make batch: give RUNS=DIR (and OUT=DIR)" >&2; exit 2; }
	$(MERGE) $(CONFIG) --out $(OUT) --jobs $(MAKE_JOBS); status=$$?; $(STOP_SERVER); exit $$status

# $$PPID: make's process id (the server exits when make does)
serve-start:
	-$(ROLLPIPE) serve --out $(OUT) --watch-pid $$PPID --idle-timeout $(SERVE_IDLE) --workers $(SERVE_WORKERS) $(WARM_ARGS)

$(OUT)/verdict_rows/%.json: $(RUNS)/%.csv $(RUNS)/%.yaml $(CONFIG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

$(OUT)/verdict_rows/%.json: $(RUNS)/%.parquet $(RUNS)/%.yaml $(CONFIG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

$(OUT)/verdict_rows/%.json: $(RUNS)/%.mat $(RUNS)/%.yaml $(CONFIG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

# without a sidecar (make takes the first rule whose prerequisites exist)
$(OUT)/verdict_rows/%.json: $(RUNS)/%.csv $(CONFIG) $(RUN_LOG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

$(OUT)/verdict_rows/%.json: $(RUNS)/%.parquet $(CONFIG) $(RUN_LOG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

$(OUT)/verdict_rows/%.json: $(RUNS)/%.mat $(CONFIG) $(RUN_LOG) | $(SERVER)
	$(RUN_ONE) $(CONFIG) $< --out $(OUT)

# the recovery grid of the turbulence-driven damping (issue 11): docs/VALIDATION.md
validate: $(STAMP)
	$(BIN)/python tools/validate_ml.py --seeds 80 --first-seed 200 --jobs 2

# issue 12's grid: the filter-error correction of the fuzzy model on mixed runs (about
# 128 runs of 20-60 s, two fits each; resumable from its journal)
validate-fuzzy: $(STAMP)
	$(BIN)/python tools/validate_fuzzy_ml.py --seeds 16 --first-seed 196 --jobs 2

# issue 13's suite: the loop's decisions on hidden rig effects (two run types, two
# strengths) and on clean runs, through the whole default chain (resumable)
validate-loop: $(STAMP)
	$(BIN)/python tools/validate_loop.py --seeds 5 --first-seed 0 --jobs 2

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

clean:
	rm -rf $(OUT) .pytest_cache
