# Two commands matter: `make demo` and `make test`. Both set up what they need
# (venv from pinned wheels, colcon build) and are quick when already set up.
SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c  # no -u: colcon's setup.bash reads unset variables
PYTHON ?= python3.11
VENV := .venv
VENV_STAMP := $(VENV)/.installed
UV_VERSION := 0.13.8
BUILD_STAMP := install/.built
OUT ?= results
# Sources whose change needs a new colcon build (python code is symlinked).
BUILD_INPUTS := $(wildcard src/*/package.xml src/*/setup.py src/*/setup.cfg) colcon.meta \
                $(shell find src/*/config -name '*.yaml' 2>/dev/null)
ENV := source $(VENV)/bin/activate && source install/setup.bash &&

.PHONY: all venv build demo test docs bench montecarlo study faults bridges clean distclean
all: build

venv: $(VENV_STAMP)
$(VENV_STAMP): requirements.txt constraints.txt
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (set PYTHON=...)" >&2; exit 1; }
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	@# uv installs the pinned set in seconds (parallel downloads; pip took 3.5 min here), byte-compiled as pip
	@# does (every process imports rclpy, numpy, scipy: from source each time without); pip if uv cannot be had
	if $(VENV)/bin/python -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION); then \
	    $(VENV)/bin/uv pip install --quiet --compile-bytecode --python $(VENV)/bin/python -r requirements.txt -c constraints.txt; \
	else \
	    $(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt; \
	fi
	touch $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(VENV_STAMP) $(BUILD_INPUTS)
	source $(VENV)/bin/activate && colcon build --symlink-install --event-handlers console_cohesion- summary-
	@# our modules byte-compiled once: with PYTHONDONTWRITEBYTECODE set (as here) every node and test process
	@# compiled them from source (0.13 s of each process's 0.8 s start); an edited module is recompiled as usual
	$(VENV)/bin/python -m compileall -q -j 0 src build >/dev/null
	$(ENV) python -m uav_fuzzy_sim.warmup  # numba kernels into the on-disk cache, once
	touch $@

# The six paper scenarios through the ROS graph (three node processes, lockstep) into
# results/, each also recorded into a bag (results/bags/<scenario>/<scenario>.mcap,
# docs/ros-interface.md "Recording and replay"), the five multi-UAV scenarios through the graph (one sim, a detector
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

# The six paper scenarios through each autopilot bridge, in real time (docs/ardupilot.md,
# docs/mavlink.md): the sim is the autopilot (ArduPilot's ROS 2 topics, or MAVLink), the bridge and
# the traffic node run beside the stack, the intruders come as ADS-B. Exits 1 on a missed
# expectation or a path further than the stated tolerance from the in-process run. About 16 min.
bridges: build
	for b in ardupilot mavlink; do \
	    $(ENV) ROS_DOMAIN_ID=$(DEMO_DOMAIN) python -m uav_fuzzy_sim.bringup --scenario all --clock realtime \
	        --bridge $$b --check --out $(OUT)/bridges/$$b || exit 1; done
	@echo; cat $(OUT)/bridges/ardupilot/summary.md; echo; cat $(OUT)/bridges/mavlink/summary.md

# The import contracts (.importlinter), then two streams at once (docs/testing.md): the real-time
# tests one at a time at normal priority, and beside them at nice 10 (the background load those
# tests are specified against) colcon test over both packages, then the rest of test/ on
# pytest-xdist workers. Each pytest process leases its own ROS domain (uav_fuzzy_nav.testing).
PYTEST_WORKERS ?= 2
test: build
	$(ENV) lint-imports
	$(MAKE) --no-print-directory -j2 --output-sync=target test-batch test-realtime

.PHONY: test-batch test-packages test-workspace test-realtime
test-batch: build
	$(MAKE) --no-print-directory test-packages
	$(MAKE) --no-print-directory test-workspace

test-packages: build
	$(ENV) nice -n 10 colcon test --event-handlers console_direct+ --return-code-on-test-failure \
	    --pytest-args -q -p no:cacheprovider --durations=15 -n $(PYTEST_WORKERS) --dist loadfile
	$(ENV) colcon test-result --all

test-workspace: build
	$(ENV) nice -n 10 python -m pytest -q -p no:cacheprovider --durations=20 -n $(PYTEST_WORKERS) --dist loadfile \
	    -m "not realtime and not after_realtime" test

test-realtime: build
	$(ENV) python -m pytest -q -p no:cacheprovider --durations=20 -m realtime test
	$(ENV) nice -n 10 python -m pytest -q -p no:cacheprovider --durations=5 -m after_realtime test

# docs/ as a site in site/ (mkdocs-material); --strict: a broken link or anchor is an error.
docs: venv
	source $(VENV)/bin/activate && NO_MKDOCS_2_WARNING=1 mkdocs build --strict

# Performance figures with same-run references and ratios -> results/bench.json (docs/performance.md).
bench: build
	$(ENV) python bench/run_bench.py --out $(OUT)/bench.json

# Safety evaluation (docs/evaluation.md): every controller on a seeded encounter set, both profiles, with
# sensor-fault sweeps, and fuzzy and ORCA against equipped intruders (none, fuzzy, orca) on the
# first 500 encounters -> results/montecarlo/{montecarlo.json,report.md,*.png} (docs/evaluation.md "Safety").
MC_ARGS ?= --generate 2000 --seed 7 --profile agile paper --sweep noise drop --sweep-n 300 \
           --intruder-controller none fuzzy orca --equipped-controllers fuzzy orca --equipped-n 500
montecarlo: build
	$(ENV) python -m uav_fuzzy_sim.montecarlo $(MC_ARGS) --out $(OUT)/montecarlo

# Honest tuning (docs/evaluation.md "Beating ORCA"): the manoeuvre cascade tuned on training encounter sets, then every
# controller on unseen test sets (10,000 + 10,000 nuisance + 2,000 differently shaped, both
# profiles) on a local Dask cluster -> results/study/{study.json,study.md,*_manoeuvre.yaml}
# (about 45 min). STUDY_ARGS += --write-profiles src/uav_fuzzy_nav/config/profiles replaces the
# shipped profiles with the ones it chose.
STUDY_ARGS ?=
study: build
	$(ENV) python -m uav_fuzzy_sim.study --out $(OUT)/study $(STUDY_ARGS)

# Real-time fault campaign (docs/fault-campaign.md): every fault injected just before the resolution of a
# head-on encounter -> results/faults/{faults.json,faults.md} (about 7 min).
FAULTS_DOMAIN ?= $(or $(ROS_DOMAIN_ID),43)
faults: build
	$(ENV) ROS_DOMAIN_ID=$(FAULTS_DOMAIN) python -m uav_fuzzy_sim.campaign --out $(OUT)/faults

clean:
	rm -rf build install log site $(OUT)

distclean: clean
	rm -rf $(VENV)
