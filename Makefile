# PGS: `make demo` runs the main job, `make test` the tests. Each first creates the virtualenv
# (.venv) and installs whatever is missing.

VENV    ?= .venv
PYTHON  ?= python3
PY      := $(VENV)/bin/python
PGS     := $(VENV)/bin/pgs
STAMP   := $(VENV)/.pgs-installed
OUT     ?= out/demo
export MUJOCO_GL ?= egl

BENCH_OUT  ?= benchmarks/results/clearing
BENCH_ARGS ?= --workers 2 --profile

.PHONY: install demo test bench bench-reach clean

install: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@touch $(STAMP)

# The main job: a clearing mission, 14 random objects (seed 1), MuJoCo backend, analytic scorer.
demo: $(STAMP)
	$(PGS) clear --objects 14 --seed 1 --backend mujoco --scorer analytic --out $(OUT)

test: $(STAMP)
	$(PY) -m pytest

# The clearing benchmark (pgs bench): all methods x 14/17/20 objects x 3 repeats, MuJoCo backend.
# It resumes a sweep already in $(BENCH_OUT) (only missing runs run); for a fresh one:
# make bench BENCH_OUT=out/bench
bench: $(STAMP)
	$(PGS) bench $(BENCH_ARGS) --out $(BENCH_OUT)

bench-reach: $(STAMP)
	$(PY) benchmarks/reach_analysis.py

clean:
	rm -rf $(VENV) out .pytest_cache
