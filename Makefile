# boostnet - run `make help` for the targets.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
DVC := $(or $(wildcard $(VENV)/bin/dvc),dvc)
STAMP := $(VENV)/.installed
# Extra Hydra overrides for every stage, e.g. `make all ARGS="scale=ci"`.
ARGS ?=
# Artifact folders. Every stage gets paths.data_dir=$(DATA) paths.reports_dir=$(REPORTS);
# a paths.data_dir=... (paths.reports_dir=...) in ARGS sets DATA (REPORTS) the same way.
_arg = $(lastword $(patsubst $(1)=%,%,$(filter $(1)=%,$(ARGS))))
DATA := $(or $(call _arg,paths.data_dir),data)
REPORTS := $(or $(call _arg,paths.reports_dir),reports)
ifneq ($(filter-out $(DATA),$(call _arg,paths.data_dir)),)
$(error DATA=$(DATA) but ARGS has paths.data_dir=$(call _arg,paths.data_dir): give one of them)
endif
ifneq ($(filter-out $(REPORTS),$(call _arg,paths.reports_dir)),)
$(error REPORTS=$(REPORTS) but ARGS has paths.reports_dir=$(call _arg,paths.reports_dir): give one of them)
endif
OVERRIDES := $(filter-out paths.data_dir=% paths.reports_dir=%,$(ARGS))
RUN_ARGS = paths.data_dir=$(DATA) paths.reports_dir=$(REPORTS) $(OVERRIDES)
# Sweeps (make sweep / collect / pipeline-sweep): Hydra launcher and sweep folders.
LAUNCHER ?= joblib
SWEEP_DIR ?= multirun/mismatch
PIPELINE_SWEEP_DIR ?= multirun/pipeline
SWEEP ?=
BENCH_ARGS ?=

# --- The stages: boostnet/pipeline/graph.py declares them; stages.mk is generated from it --------
# A stage re-runs when one of its inputs is newer than its output: its upstream artifacts, the
# config files it reads (CONF_<stage>), the package sources its body imports (SRC_<stage>), or the
# overrides in ARGS of the config keys it reads (KEYS_<stage>). Not counted: the runner's
# whole-config checks (they can refuse a config, never change an artifact) and the install
# (order-only). `python -m boostnet.pipeline.graph` rewrites the generated stages.mk and dvc.yaml.
# Config files: a group chosen in ARGS (plant=paper_100uF) is one file, else every file of it.
_group = $(if $(call _arg,$(1)),$(wildcard conf/$(1)/$(call _arg,$(1)).yaml),$(wildcard conf/$(1)/*.yaml))
_scenario = $(wildcard $(if $(findstring /,$(1))$(filter %.yaml %.yml,$(1)),$(1),conf/scenario/$(1).yaml))
# $(DATA)/.make/<stage>.args holds the stage's overrides of the last make; rewritten (newer) only
# when they change, so a stage re-runs when its overrides change and not otherwise. make -n / -q
# write nothing: a changed one counts as out of date (phony) instead.
ARGSTAMP = $(DATA)/.make/$(1).args
# The report includes the benchmark results when they exist.
BENCH_OUT := $(wildcard $(REPORTS)/bench.json $(REPORTS)/bench.md)

include stages.mk
# Only files that exist (a module being added or removed must not break make; the test catches gaps).
$(foreach s,$(STAGES),$(eval SRC_$(s) := $(sort $(wildcard $(SRC_$(s))))))
EXTRA_report := $(BENCH_OUT)

KNOWN_KEYS := $(sort $(foreach s,$(STAGES),$(KEYS_$(s)))) hydra paths
# An override's top-level key: +a.b=1 -> a, hydra/launcher=joblib -> hydra. Unknown keys count for every stage.
_root = $(firstword $(subst /, ,$(subst ., ,$(subst =, ,$(subst ~, ,$(subst +, ,$(subst ',,$(subst ",,$(1)))))))))
_mine = $(strip $(foreach o,$(OVERRIDES),$(if $(filter $(call _root,$(o)),$(KEYS_$(1)) \
          $(filter-out $(KNOWN_KEYS),$(call _root,$(o)))),$(o))))
_sq = '$(subst ','\'',$(1))'
_dry := $(findstring n,$(firstword -$(MAKEFLAGS)))$(findstring q,$(firstword -$(MAKEFLAGS)))
# The stages the goals can re-run in $(DATA): those named (all: report export plots; sweep and
# general: train; a file under $(DATA)/<stage>/ or $(REPORTS)/), and every stage they read.
_reads = $(sort $(foreach s,$(1),$(s) $(call _reads,$(READS_$(s)))))
GOAL_STAGES := $(call _reads,$(foreach g,$(MAKECMDGOALS),$(if $(filter all,$(g)),report export plots) \
  $(filter $(STAGES),$(g)) $(if $(filter sweep general,$(g)),train) $(if $(filter $(REPORTS)/%,$(g)),report plots) \
  $(if $(filter $(DATA)/%,$(g)),$(filter $(STAGES),$(firstword $(subst /, ,$(patsubst $(DATA)/%,%,$(g))))))))
# The re-run guard (boostnet/pipeline/make_guard.py). Before any stamp or artifact is written: of the
# stages whose overrides differ from their last make's (or have no record), each with a meta.json
# in $(DATA) is compared with the config it would run with; a key that differs and that the
# overrides do not set (a forgotten ARGS=scale=ci) stops make in one line. FORCE=1 skips the guard.
FORCE ?=
GUARD = $(PY) -m boostnet.pipeline.make_guard
_guard_failed = $(1): make could not check what its stage folders were made with ($(GUARD) failed): \
  run make install, or FORCE=1 to re-run without the check
ifneq ($(GOAL_STAGES),)
_changed := $(foreach s,$(GOAL_STAGES),$(shell f=$(call ARGSTAMP,$(s)) a=$(call _sq,$(call _mine,$(s))); \
              [ -f "$$f" ] && [ "$$(cat "$$f")" = "$$a" ] || echo $(s)))
_guarded := $(strip $(if $(FORCE),,$(foreach s,$(_changed),$(if $(wildcard $(DATA)/$(s)/meta.json),$(s)))))
ifneq ($(_guarded),)
_refused := $(shell $(GUARD) --make $(DATA) $(_guarded) -- $(RUN_ARGS) 2>/dev/null || echo "$(call _guard_failed,$(DATA))")
$(if $(strip $(_refused)),$(error $(_refused)))
endif
# Then the stamps of the changed overrides are rewritten; make -n / -q write nothing: phony instead.
ifneq ($(_dry),)
.PHONY: $(foreach s,$(_changed),$(call ARGSTAMP,$(s)))
else
_written := $(foreach s,$(_changed),$(shell f=$(call ARGSTAMP,$(s)) a=$(call _sq,$(call _mine,$(s))); \
              mkdir -p "$${f%/*}" && printf '%s\n' "$$a" > "$$f"))
endif
endif
# make general / make long re-run every stage of their folders: the guard on each folder first.
_guard_recipe = $(if $(FORCE),,@$(GUARD) $(1) -- $(2) || { [ $$? = 2 ] || echo "error: $(call _guard_failed,$(firstword $(1)))" >&2; exit 2; })

.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
.PHONY: help install all test bench try sweep collect pipeline-sweep params dvc-repro clean

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  %-16s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	# torch first, pinned: the CPU build on this machine's disk (an unpinned torch pulls CUDA).
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	@touch $@

install: $(STAMP) ## Create .venv and install (skipped when nothing changed)

# pytest-xdist: one test file per worker (--dist loadfile keeps module fixtures, e.g. the make/DVC
# pipelines of test_engines.py, on one worker). TEST_WORKERS=0 runs everything in this process.
TEST_WORKERS ?= auto
test: $(STAMP) ## Run the test suite (TEST_WORKERS=auto|N|0; TEST_ARGS="-k plant" for a subset)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile $(TEST_ARGS)

$(DATA)/.make/%.args:
	@mkdir -p $(@D) && touch $@

# One rule per stage from the variables of stages.mk. KEEP_FAILED_<stage>: a failed run keeps its
# output (the evidence, export/meta.json and verification.json) but dates it 1970, so the next make re-runs it.
define stage_rule
$(TARGET_$(1)): $(foreach u,$(READS_$(1)),$(TARGET_$(u))) $(EXTRA_$(1)) $(SRC_$(1)) $(CONF_$(1)) \
                $(call ARGSTAMP,$(1)) | $(STAMP)
	$(PY) -m stages.$(1) $(RUN_ARGS)$(if $(KEEP_FAILED_$(1)), || { [ ! -f $$@ ] || touch -d @0 $$@; exit 1; })
$(if $(KEEP_FAILED_$(1)),.PRECIOUS: $(TARGET_$(1)))
.PHONY: $(1)
endef
$(foreach s,$(STAGES),$(eval $(call stage_rule,$(s))))

all: report export plots ## Every stage, from a fresh clone to the report

bench: | $(STAMP) ## Run the benchmarks -> reports/bench.{json,md}, bench_export.json (BENCH_ARGS=--quick)
	@# The export latencies first: bench.md includes bench_export.json's table when it is written.
	$(PY) bench/bench_export.py --out $(REPORTS)/bench_export.json --data-dir $(DATA)
	$(PY) -m bench.run --out $(REPORTS) $(BENCH_ARGS)

# --- The decision cost on an emulated Cortex-M4 (bench/bench_embedded.py) --------------------------
EMBEDDED_ARGS ?=
EMBEDDED_APT := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
.PHONY: embedded
embedded: | $(STAMP) ## Instructions per decision on an emulated Cortex-M4 -> $(REPORTS)/embedded.json (EMBEDDED_ARGS=--ci)
	@if ! command -v arm-none-eabi-gcc >/dev/null || ! command -v qemu-system-arm >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "== embedded: apt-get install $(EMBEDDED_APT)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(EMBEDDED_APT) >/dev/null 2>&1 || \
	    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(EMBEDDED_APT) >/dev/null; }; \
	  else echo "error: the Cortex-M4 toolchain is missing: apt-get install -y $(EMBEDDED_APT) (as root)"; exit 2; fi; fi
	$(PY) -m bench.bench_embedded --out $(REPORTS)/embedded.json --data-dir $(DATA) $(EMBEDDED_ARGS)

# --- A quick look: controllers on one scenario (boostnet/trycmd.py) ---------------------------------
TRY ?= paper_load_double
try: | $(STAMP) ## Controllers on one scenario in seconds: TRY="vref_step mpc ann_br plant=paper_100uF" -> table, $(REPORTS)/try/<scenario>.png
	$(PY) -m boostnet.try $(TRY) paths.reports_dir=$(REPORTS) $(OVERRIDES) --data-dir $(DATA)

# --- Sweeps (Hydra multirun; each point in its own folder, data/ untouched) -----------------------
SWEEP_OVERRIDES := $(filter-out hydra.run.dir=%,$(OVERRIDES))
sweep: $(SWEEP_DIR)/collect/summary.md ## Example sweep: ANN/MPC/PI vs true L, C at 0.8-1.2 x model -> multirun/mismatch/collect/

$(SWEEP_DIR)/collect/summary.md: $(TARGET_train) $(SRC_evaluate) $(SRC_plots) $(CONF_evaluate) conf/sweep/mismatch.yaml \
                                 conf/paths/sweep.yaml | $(STAMP)
	@if [ -f $(SWEEP_DIR)/multirun.yaml ]; then echo "rm -rf $(SWEEP_DIR)  # the previous sweep"; rm -rf $(SWEEP_DIR); fi
	$(PY) -m stages.evaluate -m +sweep=mismatch hydra/launcher=$(LAUNCHER) hydra.sweep.dir=$(SWEEP_DIR) \
	  paths.seed_from=$(DATA) $(SWEEP_OVERRIDES)
	$(PY) -m stages.collect sweep_dir=$(SWEEP_DIR)

collect: | $(STAMP) ## Gather a sweep folder: SWEEP_DIR=<hydra.sweep.dir> -> <SWEEP_DIR>/collect/
	$(PY) -m stages.collect sweep_dir=$(SWEEP_DIR)

pipeline-sweep: | $(STAMP) ## Every stage per point: SWEEP="plant.c_f=0.08,0.1,0.12" -> multirun/pipeline/
	@test -n "$(SWEEP)" || { echo 'error: give SWEEP="key=v1,v2 ...", e.g. SWEEP="plant.c_f=0.08,0.1,0.12"' >&2; exit 2; }
	set -e; for s in simulate split search train evaluate report; do \
	  $(PY) -m stages.$$s -m paths=sweep hydra/launcher=$(LAUNCHER) hydra.sweep.dir=$(PIPELINE_SWEEP_DIR) \
	    $(SWEEP_OVERRIDES) $(SWEEP); done
	$(PY) -m stages.collect sweep_dir=$(PIPELINE_SWEEP_DIR)

# --- DVC (optional: pip install -e '.[dvc]') -------------------------------------------------------
PARAMS_CHECK = @test "$(DATA)" = data -a "$(REPORTS)" = reports || { echo "error: dvc.yaml's paths are data/ and reports/" >&2; exit 2; }
PARAMS_COMPOSE = $(PY) -m stages.simulate --cfg job --resolve $(filter-out hydra%,$(OVERRIDES)) > params.yaml.tmp
PARAMS_MOVE = @if cmp -s params.yaml.tmp params.yaml; then rm params.yaml.tmp; else mv params.yaml.tmp params.yaml; fi
params: | $(STAMP) ## Compose conf/ + ARGS into params.yaml (what the DVC stages read)
	$(PARAMS_CHECK)
	$(PARAMS_COMPOSE)
	$(PARAMS_MOVE)

# make and DVC write the same data/ and reports/: dvc_guard refuses to let dvc repro replace what
# another config made (make all at full scale, then dvc-repro ARGS=scale=ci). dvc init stages its
# files in git: they are unstaged again, and what dvc-repro changed in git is listed at the end.
# The guard reads the composed params before they replace params.yaml: a refusal changes nothing.
dvc-repro: | $(STAMP) ## Reproduce the pipeline with DVC (dvc.yaml; params.yaml from conf/ + ARGS)
	@command -v $(DVC) >/dev/null || { echo "error: no dvc: $(PY) -m pip install -e '.[dvc]'" >&2; exit 2; }
	$(PARAMS_CHECK)
	$(PARAMS_COMPOSE)
	@$(PY) -m boostnet.pipeline.dvc_guard params.yaml.tmp data || { rm -f params.yaml.tmp; exit 2; }
	$(PARAMS_MOVE)
	@test -d .dvc || { $(DVC) init -q $(if $(wildcard .git),,--no-scm) $(if $(wildcard .git),&& git reset -q -- .dvc .dvcignore); }
	@$(DVC) config hydra.enabled true
	PATH="$(abspath $(VENV))/bin:$$PATH" $(DVC) repro
	@$(if $(wildcard .git),c=$$(git status --porcelain --untracked-files=all -- params.yaml dvc.lock .dvc .dvcignore | \
	  grep -v '^?? .dvc/' | sed 's/^...//' | tr '\n' ' '); test -z "$$c" || echo "dvc-repro changed in git: $$c(git checkout params.yaml restores conf/'s params; .dvc/ is DVC's own, untracked)",true)

# --- The documentation site (docs/, mkdocs.yml; MkDocs is in the dev extra) -----------------------
.PHONY: docs
docs: | $(STAMP) ## Build the documentation site from docs/ into site/ (warnings are errors)
	$(PY) -m mkdocs build --strict --quiet --site-dir site

clean: ## Remove generated artifacts (data/, reports/ outputs, Hydra outputs)
	rm -rf $(DATA)/simulate $(DATA)/split $(DATA)/search $(DATA)/train $(DATA)/evaluate $(DATA)/export $(DATA)/cost \
	  $(DATA)/.make $(DATA)/.staging $(DATA)/.lineage.lock outputs multirun
	find $(REPORTS) -mindepth 1 ! -name README.md -delete

LONG_DATA ?= data/long
LONG_DAGGER ?= 1
LONG_REPORTS ?= reports/long
LONG_ARGS = variant=long paths.data_dir=$(LONG_DATA) paths.reports_dir=$(LONG_REPORTS) $(OVERRIDES)
# The same inputs as the long chain's network (conf/variant/long.yaml: the measured output current io_a),
# so that DAgger's effect is measured apart from the input's.
LONG_GENERAL_ARGS = dataset=general expert=mpc_long features=[vref_v,vc_v,il_a,io_a] paths.data_dir=$(LONG_DATA)/general \
  paths.reports_dir=$(LONG_REPORTS)/general train.hidden=10 train.models=[br] train.restarts=1 \
  search.hidden=[10] search.seeds=2 search.models=[br] \
  dagger.replicates=1 dagger.baseline_network=$(LONG_DATA)/train/br evaluate.controllers=[mpc,ann_br,pi_tuned] \
  dataset.cpl_share=0 dataset.pulsed_share=0 $(LONG_HELDOUT) $(OVERRIDES)
# The long expert's DAgger part keeps the episodes and held-out scenarios it was measured on (docs/long-expert.md,
# "The paper's pipeline on this expert"); the microgrid ones are make general's.
LONG_HELDOUT = dagger.heldout=[heldout_vref85,heldout_vref100,heldout_vref110,heldout_vref115,heldout_vref_steps]
.PHONY: long
long: | $(STAMP) ## The paper's pipeline on the long-horizon voltage MPC (expert=mpc_long) -> data/long, reports/long (LONG_DATA, LONG_REPORTS)
	$(call _guard_recipe,$(LONG_DATA) simulate split search train evaluate,$(LONG_ARGS))
	$(if $(filter 0,$(LONG_DAGGER)),,$(call _guard_recipe,$(LONG_DATA)/general simulate split search train dagger evaluate,$(LONG_GENERAL_ARGS)))
	@set -e; for s in simulate split search train evaluate; do \
	  echo "== long: $$s"; $(PY) -m stages.$$s $(LONG_ARGS); done
	@echo "== long: decision cost (C)"; $(PY) -m bench.expert_cost --data-dir $(LONG_DATA) \
	  --out $(LONG_REPORTS)/decision_cost.json
	@echo "== long: report"; $(PY) -m stages.report $(LONG_ARGS)
	@# DAgger against behaviour cloning on this expert: the existing dagger stage on randomised
	@# episodes labelled by it (dataset=general); fixed 10 neurons, one replicate, to fit the budget.
	@# LONG_DAGGER=0 leaves this part out (CI's time budget; the suite's test_general runs the stage).
	@set -e; if [ "$(LONG_DAGGER)" != 0 ]; then for s in simulate split search train dagger evaluate report; do \
	  echo "== long/general: $$s"; $(PY) -m stages.$$s $(LONG_GENERAL_ARGS); done; fi

GENERAL_ARGS = dataset=general paths.data_dir=data/general paths.reports_dir=reports/general $(OVERRIDES)
.PHONY: general
general: $(TARGET_train) | $(STAMP) ## Generalising network (DAgger vs BC, held-out) -> data/general, reports/general
	$(call _guard_recipe,data/general simulate split search train dagger evaluate,$(GENERAL_ARGS))
	@set -e; for s in simulate split search train dagger evaluate report; do \
	  echo "== general: $$s"; $(PY) -m stages.$$s $(GENERAL_ARGS); done

# --- Mutation check (not part of CI) ----------------------------------------------------------------
# Hand-written mutants of the core, one at a time, in a temporary copy of the repository; the working
# tree is never modified. MUTATE_ARGS="--only ID ..." / "--no-x" / "--list" (tools/mutate.py --help).
MUTATE_ARGS ?=
.PHONY: mutate
mutate: | $(STAMP) ## Mutation check (tens of minutes) -> reports/mutation.{md,json} (MUTATE_ARGS=...)
	$(PY) tools/mutate.py --out $(REPORTS) $(MUTATE_ARGS)

# --- A single-node SLURM cluster on this machine (tools/slurm_cluster.py; root, apt-get install -y slurm-wlm munge)
# Its files live in SLURM_DIR (default .slurm/); the clients find it by SLURM_CONF=$(SLURM_DIR)/slurm.conf.
SLURM_DIR ?= .slurm
SLURM_PY := $(if $(wildcard $(PY)),$(PY),$(PYTHON))
.PHONY: slurm-up slurm-down slurm-status
slurm-up: ## Start munged, slurmctld, slurmd in SLURM_DIR (.slurm/); prints the SLURM_CONF to export
	@SLURM_DIR=$(SLURM_DIR) $(SLURM_PY) tools/slurm_cluster.py up

slurm-down: ## Cancel its jobs, stop the cluster of slurm-up (by its pid files)
	@SLURM_DIR=$(SLURM_DIR) $(SLURM_PY) tools/slurm_cluster.py down

slurm-status: ## Its daemons and node state (exit 0 when up)
	@SLURM_DIR=$(SLURM_DIR) $(SLURM_PY) tools/slurm_cluster.py status
