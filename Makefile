# TrafficFluid: the README's commands. Every target sets itself up first (idempotent).
SHELL := /bin/bash
ENV := source scripts/env.sh
PY := python
SEEDS ?= 1 2
JOBS ?= $(shell nproc)

.PHONY: setup run quick test bench help

help:
	@echo "make run    - the main job: the paper's four FDs + the two comparison runs (results/)"
	@echo "make quick  - smoke run of the FD sweep (under a minute; results/quick/)"
	@echo "make test   - the test suite (setup included)"
	@echo "make bench  - benchmarks (batch engine speed, full sweep wall time)"
	@echo "make baseline - claim 2 against SUMO: lane-based FDs on the same ring (results/baseline/)"

setup:
	@bash scripts/setup.sh

run: setup
	@$(ENV) && $(PY) -m tf_core.experiment --family paper --seeds $(SEEDS) --jobs $(JOBS) \
		--out results
	@$(ENV) && $(PY) -m tf_core.experiment --family common_cx --seeds 1 --jobs $(JOBS) \
		--out results/common_cx
	@$(ENV) && $(PY) -m tf_core.experiment --family paper --raw-strategy --seeds 1 \
		--jobs $(JOBS) --out results/raw_strategy

quick: setup
	@$(ENV) && $(PY) -m tf_core.experiment --quick --jobs $(JOBS) --out results/quick

test: setup
	@$(ENV) && bash scripts/run_tests.sh

bench: setup
	@$(ENV) && $(PY) benchmarks/bench_engine.py

.PHONY: baseline
baseline: setup
	@$(ENV) && $(PY) -m tf_core.baseline --out results/baseline --seeds $(SEEDS) --jobs $(JOBS)
