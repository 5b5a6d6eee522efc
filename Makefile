# Two commands do everything on a fresh clone:
#   make demo   set up .venv and run the main job on the built-in default case
#   make test   set up .venv and run the whole test suite
#   make check  the fast tier (test/unit, not slow) while editing
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.trb_ros-installed
# our sources byte-compiled before a run (incremental: only what changed): where the
# environment sets PYTHONDONTWRITEBYTECODE, every process of ours the tests start compiled
# trb_ros again (a node's import 0.71 s, 0.57 s compiled: docs/benchmarks.md)
BYTECODE := $(PY) -m compileall -q -j 0 trb_ros benchmarks test

.PHONY: demo test check test-under-load bench latency startup sweep-bench fleet-bench line-bench \
        identify-bench record-rate fit-bench imu-loss foxglove-bench seasons-bench publish-bench \
        spectra paper venv clean

venv: $(STAMP)

# the libraries byte-compiled on every core after pip, not by pip one file at a time (where the
# environment sets PYTHONDONTWRITEBYTECODE, nothing else compiles them): docs/benchmarks.md
$(STAMP): requirements.txt requirements-dev.txt setup.py setup.cfg package.xml trb_ros/model/_csweep.c
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -r requirements.txt -r requirements-dev.txt
	$(PY) -m compileall -q -j 0 $$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])') > /dev/null
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BYTECODE)
	$(VENV)/bin/trb-demo

# everything, a test file at a time on each of two workers (each its own ROS domain), one
# maths thread each: two workers of two OpenBLAS threads each fought for the two cores (a
# node sets its own, model.math_threads, 1 by default)
test: $(STAMP)
	$(BYTECODE)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(PY) -m pytest -n 2 --dist loadfile --no-loadscope-reorder --durations=25

# the fast tier while editing (test/unit, not slow): under a minute on 2 cores; two test
# workers on the two cores, one maths thread each
check: $(STAMP)
	$(BYTECODE)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 TRB_FUZZ_EXAMPLES=50 $(PY) -m pytest test/unit -m 'not slow' -q -n 2 --dist loadfile --no-loadscope-reorder --durations=10

# the whole suite with two CPU-bound busy loops beside it (a shared 2-core machine)
test-under-load: $(STAMP)
	bash -c 'for i in 1 2; do $(PY) -c "while True: pass" & done; \
	         trap "kill \$$(jobs -p) 2>/dev/null" EXIT; $(PY) -m pytest'

# the paper's Figs. 3-7: calibrate, write the calibrated case, its figures and docs/paper.md's table
paper: $(STAMP)
	$(VENV)/bin/trb-calibrate --write config/paper_calibrated.yaml
	$(VENV)/bin/trb-paper-figures --out docs/paper
	$(VENV)/bin/trb-paper-figures --table

# benchmarks are scripts of the repository (benchmarks/), not installed entry points
startup: $(STAMP)
	$(PY) -m benchmarks.startup_bench

bench: $(STAMP)
	$(PY) -m benchmarks.bench

latency: $(STAMP)
	$(PY) -m benchmarks.latency

sweep-bench: $(STAMP)
	$(PY) -m benchmarks.sweep_bench

fleet-bench: $(STAMP)
	$(PY) -m benchmarks.fleet_bench

fit-bench: $(STAMP)
	$(PY) -m benchmarks.fit_flood

line-bench: $(STAMP)
	$(PY) -m benchmarks.line_bench

identify-bench: $(STAMP)
	$(PY) -m benchmarks.identify_bench

record-rate: $(STAMP)
	$(PY) -m benchmarks.record_rate

# raw acceleration samples over DDS: what reaches the node at 256, 512 and 1024 Hz
imu-loss: $(STAMP)
	$(PY) -m benchmarks.imu_loss --components 1
	$(PY) -m benchmarks.imu_loss --components 2

# a slow Foxglove viewer: latency with and without clients, memory under a stalled one (11 min)
foxglove-bench: $(STAMP)
	$(PY) -m benchmarks.foxglove_bench

# the temperature-compensated pad fit through a year, and what the data must span to see C1
seasons-bench: $(STAMP)
	$(PY) -m benchmarks.seasons_bench

# trb-publish of a reliable input, with its Fast DDS profile and with the defaults (1 min)
publish-bench: $(STAMP)
	$(PY) -m benchmarks.publish_bench

spectra: $(STAMP)
	$(VENV)/bin/trb-spectra --params config/nanchang_metro.yaml

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
	find trb_ros -name '*.so' -delete
