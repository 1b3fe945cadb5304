# boostnet - run `make help` for the targets.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Extra Hydra overrides for every stage, e.g. `make all ARGS="scale=ci"`.
ARGS ?=
DATA := data
REPORTS := reports

SRC := $(shell find boostnet stages -name '*.py' 2>/dev/null)
CONF := $(shell find conf -name '*.yaml' 2>/dev/null)

.DEFAULT_GOAL := help
.PHONY: help install all test simulate split search train evaluate report clean

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  %-12s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	# torch first, pinned: the CPU build on this machine's disk (an unpinned torch pulls CUDA).
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	@touch $@

install: $(STAMP) ## Create .venv and install (skipped when nothing changed)

test: $(STAMP) ## Run the test suite
	$(PY) -m pytest -q

# Each stage's target depends on its real inputs: upstream artifacts, configs, package sources.
$(DATA)/simulate/samples.parquet: $(STAMP) $(SRC) $(CONF)
	$(PY) -m stages.simulate $(ARGS)

$(DATA)/split/train.parquet: $(DATA)/simulate/samples.parquet
	$(PY) -m stages.split $(ARGS)

$(DATA)/search/selected.json: $(DATA)/split/train.parquet
	$(PY) -m stages.search $(ARGS)

$(DATA)/train/br/metrics.json: $(DATA)/search/selected.json
	$(PY) -m stages.train $(ARGS)

$(DATA)/evaluate/metrics.parquet: $(DATA)/train/br/metrics.json
	$(PY) -m stages.evaluate $(ARGS)

$(REPORTS)/report.html: $(DATA)/evaluate/metrics.parquet
	$(PY) -m stages.report $(ARGS)

simulate: $(DATA)/simulate/samples.parquet ## Simulate the expert MPC on the training scenario
split: $(DATA)/split/train.parquet ## Split the samples 60/20/20
search: $(DATA)/search/selected.json ## Grid-search the hidden size (both models)
train: $(DATA)/train/br/metrics.json ## Train the BR network and the MLP baseline
evaluate: $(DATA)/evaluate/metrics.parquet ## Run every controller on every scenario
report: $(REPORTS)/report.html ## Write reports/report.{md,html}, figures, metrics.json

all: report ## Every stage, from a fresh clone to the report

clean: ## Remove generated artifacts (data/, reports/ outputs, Hydra outputs)
	rm -rf $(DATA)/simulate $(DATA)/split $(DATA)/search $(DATA)/train $(DATA)/evaluate outputs multirun
	find $(REPORTS) -mindepth 1 ! -name README.md -delete
