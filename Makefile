# Two entry points: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast install clean samples golden figures bench placo-patterns portability

$(STAMP): pyproject.toml gaitfix/compensation/loop/_loop.c
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(BIN)/gaitfix report samples/patterns/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml
	$(BIN)/gaitfix compensate samples/patterns/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml -o out/biped130_walk_4kmh.csv --report out/biped130_walk_4kmh.report.json
	$(BIN)/gaitfix report out/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The inner loop: the suite without the tests marked slow (pyproject's markers: MuJoCo, video, the browser,
# gaitfix in subprocesses, batch workers, signals, other robots, PlaCo, long patterns); `make test` runs them.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

# The whole suite on other numerical paths, one after the other, each in a fresh clone of HEAD (committed
# work only; ~3 min each): OpenBLAS's Nehalem kernels, numpy without its SIMD targets above the baseline,
# the C loop built with fused multiply-adds (tests/portability/run.sh; PORTABILITY_CASES="fma" for one).
PORTABILITY_CASES ?= nehalem nosimd fma
portability:
	tests/portability/run.sh $(PORTABILITY_CASES)

# Speed of `gaitfix compensate` per stage, real-time factor, peak memory (tests/bench/results.json).
# BENCH_RUNS=N runs per case (default 3); BENCH_ARGS="--hour" adds the one-hour pattern.
bench: $(STAMP)
	$(BIN)/python tests/bench/bench.py $(BENCH_ARGS)

# Regenerate the shipped sample patterns (deterministic). The stairs: 5 stairs of 80 mm rise, 250 mm tread
# (the step length, 1.5 km/h with 0.6 s steps), up and down. The 4 km/h walk takes 0.34 s steps, the longest
# biped130's legs reach at that speed: the cadence rule's 0.30 s swings the foot at up to 9 g and needs
# friction 0.72 > mu 0.7, which no replay of it survives, compensated or not (README, replay).
samples: $(STAMP)
	$(BIN)/gaitfix generate walk --robot samples/robots/biped130/biped130.toml --speed 4 --steps 12 --step-time 0.34 -o samples/patterns/biped130_walk_4kmh.csv
	$(BIN)/gaitfix convert samples/patterns/biped130_walk_4kmh.csv samples/patterns/biped130_walk_4kmh.mcap
	$(BIN)/gaitfix generate walk --robot samples/robots/biped130/biped130.toml --speed 2 --steps 10 -o samples/patterns/biped130_walk_2kmh.csv
	$(BIN)/gaitfix generate run --robot samples/robots/biped130/biped130.toml --speed 6 --steps 10 -o samples/patterns/biped130_run_6kmh.csv
	$(BIN)/gaitfix generate run --robot samples/robots/biped130/biped130.toml --speed 6 --steps 10 -o samples/patterns/biped130_run_6kmh.mcap
	$(BIN)/gaitfix generate walk --robot samples/robots/biped130/biped130.toml --speed 1.5 --steps 6 --step-time 0.6 --stairs 0.08 -o samples/patterns/biped130_stairs_up.csv
	$(BIN)/gaitfix generate walk --robot samples/robots/biped130/biped130.toml --speed 1.5 --steps 6 --step-time 0.6 --stairs -0.08 -o samples/patterns/biped130_stairs_down.csv

clean:
	rm -rf $(VENV) build *.egg-info

# Regenerate the golden outputs of tests/golden/ (after a deliberate change; say why in the commit).
golden: $(STAMP)
	$(BIN)/gaitfix compensate samples/patterns/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml -o tests/golden/biped130_walk_4kmh_default/expected.csv

# The README's figures: pendulum and flywheel states of the 6 km/h run with and without the knee
# stage (without it the models run away: exit 3, plots up to that time; with it the run asks the knees
# 1.41 x their effort: exit 1 after the output and plots are written), the 4 km/h walk, and its
# MuJoCo replays, raw and compensated.
figures: $(STAMP)
	-$(BIN)/gaitfix compensate samples/patterns/biped130_run_6kmh.csv --robot samples/robots/biped130/biped130.toml -o out/run_knee.csv --plots docs/figures/run_knee
	-$(BIN)/gaitfix compensate samples/patterns/biped130_run_6kmh.csv --robot samples/robots/biped130/biped130.toml -o out/run_noknee.csv --knee off --plots docs/figures/run_noknee
	$(BIN)/gaitfix compensate samples/patterns/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml -o out/walk.csv --plots docs/figures/walk
	$(BIN)/gaitfix replay samples/patterns/biped130_walk_4kmh.csv --robot samples/robots/biped130/biped130.toml --plots docs/figures/replay_raw
	$(BIN)/gaitfix replay out/walk.csv --robot samples/robots/biped130/biped130.toml --plots docs/figures/replay_compensated

# Walk patterns from another generator, PlaCo (tests/data/placo/README.md), in a venv of its own:
# placo 0.10 pins pin==3.8.0, which must not enter gaitfix's .venv. Deterministic on one machine.
PLACO_VENV := tests/placo/.venv
$(PLACO_VENV)/.installed: tests/placo/requirements.txt
	test -x $(PLACO_VENV)/bin/python || $(PYTHON) -m venv $(PLACO_VENV)
	$(PLACO_VENV)/bin/python -m pip install --quiet -r tests/placo/requirements.txt
	touch $@

placo-patterns: $(PLACO_VENV)/.installed
	$(PLACO_VENV)/bin/python tests/placo/make_placo_patterns.py tests/data/placo
