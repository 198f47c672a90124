# TrafficFluid: the README's commands. Every target sets itself up first (idempotent).
SHELL := /bin/bash
ENV := source scripts/env.sh
PY := python
SEEDS ?= 1 2
JOBS ?= $(shell nproc)

.PHONY: setup run safety radio ablation baseline bottleneck quick test bench help

help:
	@echo "make run      - the main job: the four FDs as the authors ran them, with the safety"
	@echo "                filter (results/), and the comparisons in results/*/"
	@echo "make safety   - what safety costs: each strategy (the text, the authors' code, the"
	@echo "                safety-aware one) with safety none / layer / filter (results/safety/)"
	@echo "make radio    - what an imperfect V2V radio costs: loss, latency, range and the worst"
	@echo "                combination, nominal FD with the filter (results/radio/)"
	@echo "make ablation - which differences of the authors' code carry the published FDs"
	@echo "make baseline - claim 2 against SUMO: lane-based FDs on the same ring (results/baseline/)"
	@echo "make bottleneck - open motorways: on-ramp, local widening, lane drop, lane-free and in"
	@echo "                SUMO's lanes, from demand ramps (results/bottleneck/)"
	@echo "make quick    - smoke run of the FD sweep (under a minute; results/quick/)"
	@echo "make test     - the test suite (setup included)"
	@echo "make bench    - benchmarks (batch engine speed, full sweep wall time)"

setup:
	@bash scripts/setup.sh

run: setup
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019 --safety filter \
		--seeds $(SEEDS) --jobs $(JOBS) --out results
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019 --safety none \
		--seeds $(SEEDS) --jobs $(JOBS) --out results/authors2019_raw
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family paper --safety filter --seeds 1 \
		--jobs $(JOBS) --out results/paper

safety: setup
	@$(ENV) && $(PY) -m tf_core.studies.safety_table --seeds 1 --jobs $(JOBS) \
		--out results/safety

radio: setup
	@$(ENV) && $(PY) -m tf_core.studies.radio_study --seeds 1 --jobs $(JOBS) \
		--out results/radio

ablation: setup
	@$(ENV) && $(PY) -m tf_core.studies.ablation --seeds 1 --jobs $(JOBS) \
		--out results/ablation
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019+widened_width \
		--scenarios nominal_widened --safety none --seeds $(SEEDS) \
		--jobs $(JOBS) --out results/ablation/widened_11.7

quick: setup
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019 --quick \
		--jobs $(JOBS) --out results/quick

test: setup
	@$(ENV) && bash scripts/run_tests.sh

bench: setup
	@$(ENV) && $(PY) benchmarks/bench_radio.py
	@$(ENV) && $(PY) benchmarks/bench_engine.py
	@$(ENV) && $(PY) benchmarks/bench_roads.py

baseline: setup
	@$(ENV) && $(PY) -m tf_core.baseline --out results/baseline --seeds $(SEEDS) --jobs $(JOBS)

bottleneck: setup
	@$(ENV) && $(PY) -m tf_core.baseline.bottleneck --seeds 1 2 3 --jobs $(JOBS) \
		--out results/bottleneck
