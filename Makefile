# velscale — every target sets up its own virtual environment (.venv) on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
OUT    ?= results
STAMP  := $(VENV)/.installed

.PHONY: demo test bench bench-smoke lint clean venv

venv: $(STAMP)

$(STAMP): pyproject.toml setup.py src/velscale/scaling/_cstep.c
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,qp]'
	@# an editable install writes no .pyc (and PYTHONDONTWRITEBYTECODE=1 stops Python writing them):
	@# compile the package as a regular install does, so that each fresh process need not
	$(PY) -m compileall -q src/velscale > /dev/null
	@touch $(STAMP)

## demo: the paper's Table 1 (three scaling methods), its Fig. 3 and the airship experiment (Fig. 6),
## the slow zone (issue 8), with figures and JSON summaries written to $(OUT)/
demo: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/velscale table1 --out $(OUT) --overwrite
	MPLBACKEND=Agg $(VENV)/bin/velscale figure3 -o $(OUT)/fig3.png
	MPLBACKEND=Agg $(VENV)/bin/velscale experiment --compare --out $(OUT)/experiment --overwrite
	MPLBACKEND=Agg $(VENV)/bin/velscale experiment --slow-zone --out $(OUT)/slow_zone --overwrite

## test: the whole test suite (unit, property, reference, integration)
test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q

## bench: benchmarks side by side in one process (quadprog, GPL, is installed here only, never a dependency)
bench: $(STAMP)
	-$(PY) -m pip install --quiet quadprog
	$(PY) benchmarks/bench_scaling.py
	$(PY) benchmarks/bench_simulation.py
	$(PY) benchmarks/bench_control_loop.py
	$(PY) benchmarks/bench_jerk.py
	$(PY) benchmarks/bench_jerk_loop.py
	$(PY) benchmarks/bench_jerk_experiment.py
	$(PY) benchmarks/bench_logs.py
	$(PY) benchmarks/bench_guard.py
	$(PY) benchmarks/profile_simulation.py
	$(PY) benchmarks/bench_sweep.py

## bench-smoke: every benchmark once with --quick (CI runs this; it checks they run, never their timings)
bench-smoke: $(STAMP)
	$(PY) benchmarks/bench_scaling.py --quick
	$(PY) benchmarks/bench_simulation.py --quick
	$(PY) benchmarks/bench_control_loop.py --quick
	$(PY) benchmarks/bench_jerk.py --quick
	$(PY) benchmarks/bench_jerk_loop.py --quick
	$(PY) benchmarks/bench_jerk_experiment.py --quick
	$(PY) benchmarks/bench_logs.py --quick
	$(PY) benchmarks/bench_guard.py --quick
	$(PY) benchmarks/profile_simulation.py --quick
	$(PY) benchmarks/bench_architecture.py --quick
	$(PY) benchmarks/bit_identity.py --quick
	$(PY) benchmarks/bench_sweep.py --quick
	$(PY) benchmarks/bench_fast_runs.py --quick
	$(PY) benchmarks/bench_fast_paths.py --quick
	$(PY) benchmarks/sizes.py

## lint: ruff + mypy
lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks
	$(VENV)/bin/mypy

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
	rm -f src/velscale/scaling/_cstep*.so
