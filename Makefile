# boostnet - run `make help` for the targets.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Extra Hydra overrides for every stage, e.g. `make all ARGS="scale=ci"`.
ARGS ?=
DATA := data

SRC := $(shell find boostnet stages -name '*.py' 2>/dev/null)
CONF := $(shell find conf -name '*.yaml' 2>/dev/null)

.DEFAULT_GOAL := help
.PHONY: help install all test simulate clean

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

$(DATA)/simulate/samples.parquet: $(STAMP) $(SRC) $(CONF)
	$(PY) -m stages.simulate $(ARGS)

simulate: $(DATA)/simulate/samples.parquet ## Simulate the expert MPC on the training scenario

all: simulate ## Every stage, from a fresh clone to the report

clean: ## Remove generated artifacts (data/, reports/ outputs, Hydra outputs)
	rm -rf $(DATA)/simulate outputs multirun
