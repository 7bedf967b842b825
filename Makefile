# Two commands matter: `make demo` and `make test`. Both set up what they need
# (venv from pinned wheels, colcon build) and are quick when already set up.
SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c  # no -u: colcon's setup.bash reads unset variables
PYTHON ?= python3.11
VENV := .venv
VENV_STAMP := $(VENV)/.installed
BUILD_STAMP := install/.built
OUT ?= results
# Sources whose change needs a new colcon build (python code is symlinked).
BUILD_INPUTS := $(wildcard src/*/package.xml src/*/setup.py src/*/setup.cfg) colcon.meta \
                $(shell find src/*/config -name '*.yaml' 2>/dev/null)
ENV := source $(VENV)/bin/activate && source install/setup.bash &&

.PHONY: all venv build demo test bench montecarlo study faults clean distclean
all: build

venv: $(VENV_STAMP)
$(VENV_STAMP): requirements.txt constraints.txt
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (set PYTHON=...)" >&2; exit 1; }
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
	touch $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(VENV_STAMP) $(BUILD_INPUTS)
	source $(VENV)/bin/activate && colcon build --symlink-install --event-handlers console_cohesion- summary-
	$(ENV) python -m uav_fuzzy_sim.compiled  # numba kernels into the on-disk cache, once
	touch $@

# The six paper scenarios through the ROS graph (three node processes, lockstep) into
# results/, each also recorded into a bag (results/bags/<scenario>/<scenario>.mcap, README
# "Recording and replay"), the five multi-UAV scenarios through the graph (one sim, a detector
# and a controller per UAV) into results/multi/, then the six in-process under the `paper`
# profile (Table 3 as written, 5 deg/s).
DEMO_DOMAIN ?= $(or $(ROS_DOMAIN_ID),42)
demo: build
	$(ENV) ROS_DOMAIN_ID=$(DEMO_DOMAIN) python -m uav_fuzzy_sim.bringup --scenario all --clock lockstep --out $(OUT) \
	    --record $(OUT)/bags
	$(ENV) ROS_DOMAIN_ID=$(DEMO_DOMAIN) python -m uav_fuzzy_sim.bringup --scenario multi --clock lockstep \
	    --out $(OUT)/multi
	$(ENV) python -m uav_fuzzy_sim.run --scenario all --profile paper --out $(OUT)/paper_profile --no-plot
	@echo; cat $(OUT)/summary.md; echo; cat $(OUT)/multi/summary.md; echo; cat $(OUT)/paper_profile/summary.md

# colcon test over both packages, then the top-level test/ (scenario claims).
test: build
	$(ENV) colcon test --event-handlers console_direct+ --return-code-on-test-failure \
	    --pytest-args -q -p no:cacheprovider
	$(ENV) colcon test-result --all
	$(ENV) python -m pytest -q -p no:cacheprovider test

# Performance figures with same-run references and ratios -> results/bench.json (issue 4).
bench: build
	$(ENV) python bench/run_bench.py --out $(OUT)/bench.json

# Safety evaluation (issue 5): every controller on a seeded encounter set, both profiles, with
# sensor-fault sweeps, and fuzzy and ORCA against equipped intruders (none, fuzzy, orca) on the
# first 500 encounters -> results/montecarlo/{montecarlo.json,report.md,*.png} (README "Safety").
MC_ARGS ?= --generate 2000 --seed 7 --profile agile paper --sweep noise drop --sweep-n 300 \
           --intruder-controller none fuzzy orca --equipped-controllers fuzzy orca --equipped-n 500
montecarlo: build
	$(ENV) python -m uav_fuzzy_sim.montecarlo $(MC_ARGS) --out $(OUT)/montecarlo

# Honest tuning (issue 13): the manoeuvre cascade tuned on training encounter sets, then every
# controller on unseen test sets (10,000 + 10,000 nuisance + 2,000 differently shaped, both
# profiles) on a local Dask cluster -> results/study/{study.json,study.md,*_manoeuvre.yaml}
# (about 45 min). STUDY_ARGS += --write-profiles src/uav_fuzzy_nav/config/profiles replaces the
# shipped profiles with the ones it chose.
STUDY_ARGS ?=
study: build
	$(ENV) python -m uav_fuzzy_sim.study --out $(OUT)/study $(STUDY_ARGS)

# Real-time fault campaign (issue 9): every fault injected just before the resolution of a
# head-on encounter -> results/faults/{faults.json,faults.md} (about 7 min).
FAULTS_DOMAIN ?= $(or $(ROS_DOMAIN_ID),43)
faults: build
	$(ENV) ROS_DOMAIN_ID=$(FAULTS_DOMAIN) python -m uav_fuzzy_sim.campaign --out $(OUT)/faults

clean:
	rm -rf build install log $(OUT)

distclean: clean
	rm -rf $(VENV)
