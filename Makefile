# TrafficFluid: the README's commands. Every target sets itself up first (idempotent); each
# study writes its results under results/ and its page under docs/.
SHELL := /bin/bash
ENV := source scripts/env.sh
PY := python
SEEDS ?= 1 2
JOBS ?= $(shell nproc)

.PHONY: setup run safety radio ablation baseline incidents bottleneck mixed quick test bench help

help:
	@echo "make run      - the main job: the four FDs as the authors ran them, with the safety"
	@echo "                filter, without safety, and the text as written (results/; docs/fd.md,"
	@echo "                docs/fd_authors2019_raw.md, docs/fd_paper.md)"
	@echo "make safety   - what safety costs: each strategy (the text, the authors' code, the"
	@echo "                safety-aware one) with safety none / layer / filter (results/safety/;"
	@echo "                docs/safety_study.md)"
	@echo "make radio    - what an imperfect V2V radio costs: loss, latency, range and the worst"
	@echo "                combination, nominal FD with the filter (results/radio/; docs/radio.md)"
	@echo "make ablation - which differences of the authors' code carry the published FDs"
	@echo "                (results/ablation/; docs/ablation.md, docs/fd_widened_11.7.md)"
	@echo "make baseline - claim 2 against SUMO: lane-based FDs on the same ring (results/baseline/;"
	@echo "                docs/baseline_fd.md)"
	@echo "make incidents - flowing around stopped vehicles and the lane-drop block, with and"
	@echo "                without passing, beside SUMO's lanes (results/incidents/;"
	@echo "                docs/incidents.md)"
	@echo "make bottleneck - open motorways: on-ramp, local widening, lane drop, lane-free and in"
	@echo "                SUMO's lanes, from demand ramps (results/bottleneck/; docs/roads.md)"
	@echo "make mixed    - CAVs among human drivers: the nominal FD with the filter at CAV shares"
	@echo "                0-100 %, two CAV families, 3 seeds (results/mixed/; docs/mixed_fd.md)"
	@echo "make quick    - smoke run of the FD sweep (under a minute; results/quick/)"
	@echo "make test     - the test suite (setup included)"
	@echo "make bench    - benchmarks (batch engine speed, full sweep wall time)"

setup:
	@bash scripts/setup.sh

run: setup
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019 --safety filter \
		--seeds $(SEEDS) --jobs $(JOBS) --out results --doc docs/fd.md
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019 --safety none \
		--seeds $(SEEDS) --jobs $(JOBS) --out results/authors2019_raw \
		--doc docs/fd_authors2019_raw.md
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family paper --safety filter --seeds 1 \
		--jobs $(JOBS) --out results/paper --doc docs/fd_paper.md

safety: setup
	@$(ENV) && $(PY) -m tf_core.studies.safety_table --seeds 1 --jobs $(JOBS) \
		--out results/safety --doc docs/safety_study.md

radio: setup
	@$(ENV) && $(PY) -m tf_core.studies.radio_study --seeds 1 --jobs $(JOBS) \
		--out results/radio --doc docs/radio.md

mixed: setup
	@$(ENV) && $(PY) -m tf_core.baseline --models sumo_idm_human --seeds 1 2 3 \
		--grid 20 30 40 50 60 70 80 100 --no-extend --jobs $(JOBS) \
		--out results/mixed/sumo_idm_human
	@$(ENV) && $(PY) -m tf_core.studies.mixed_study --jobs $(JOBS) --out results/mixed \
		--sumo results/mixed/sumo_idm_human/fd.csv --doc docs/mixed_fd.md

ablation: setup
	@$(ENV) && $(PY) -m tf_core.studies.ablation --seeds 1 --jobs $(JOBS) \
		--out results/ablation --doc docs/ablation.md
	@$(ENV) && $(PY) -m tf_core.studies.experiment --family authors2019+widened_width \
		--scenarios nominal_widened --safety none --seeds $(SEEDS) \
		--jobs $(JOBS) --out results/ablation/widened_11.7 --doc docs/fd_widened_11.7.md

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
	@$(ENV) && $(PY) -m tf_core.baseline --out results/baseline --seeds $(SEEDS) --jobs $(JOBS) \
		--doc docs/baseline_fd.md

incidents: setup
	@$(ENV) && $(PY) -m tf_core.studies.incident_study --jobs $(JOBS) --out results/incidents \
		--doc docs/incidents.md

bottleneck: setup
	@$(ENV) && $(PY) -m tf_core.baseline.bottleneck --seeds 1 2 3 --jobs $(JOBS) \
		--out results/bottleneck --doc docs/roads.md
