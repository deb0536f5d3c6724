# The two commands of the README: `make run` and `make test`. Both create .venv when it is
# missing and install the project into it first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= results

.PHONY: run test test-fast bench paper clean
# (clean also drops numba's caches: papf keeps them in ~/.cache/papf-numba/<fingerprint of
# its sources>, papf.core.numba_cache, so an edit never loads a stale kernel; older
# fingerprints' directories pile up there until then)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,cluster]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/papf grid run --out $(OUT)/grid

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

paper: $(STAMP)
	$(BIN)/papf paper --out $(OUT)/paper

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m "not statistical"

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,cluster,peer]'
	$(BIN)/python benchmarks/collision_probability.py
	$(BIN)/python benchmarks/tracker_steps.py
	$(BIN)/python benchmarks/episode_speed.py
	$(BIN)/python benchmarks/tracking_accuracy.py
	$(BIN)/python benchmarks/soft_update.py
	$(BIN)/python benchmarks/stone_soup_peer.py
	$(BIN)/python benchmarks/anees_criterion.py
	$(BIN)/python benchmarks/optimal_estimate_peer.py
	$(BIN)/python benchmarks/planner_steps.py
	$(BIN)/python benchmarks/grid_throughput.py
	$(BIN)/python benchmarks/summary_speed.py
	$(BIN)/python benchmarks/world_generation.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
	find . -path ./$(VENV) -prune -o \( -name '*.nbi' -o -name '*.nbc' \) -print | xargs rm -f
	rm -rf "$${XDG_CACHE_HOME:-$$HOME/.cache}/papf-numba" "$$HOME/.cache/papf-bench"
