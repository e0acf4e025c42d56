# The two commands of the README. Everything runs from .venv, created on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Compiled numba kernels are cached here, so the second run starts fast.
export NUMBA_CACHE_DIR ?= $(CURDIR)/.cache/numba

.PHONY: demo test lint typecheck pytest bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,viz]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/glassbot demo --out out/demo

test: lint typecheck pytest

lint: $(STAMP)
	$(BIN)/ruff check glassbot tests bench
	$(BIN)/ruff format --check glassbot tests bench

typecheck: $(STAMP)
	$(BIN)/mypy

# Two workers (pytest-xdist): the missions wait on simulated seconds, so the other tests run beside
# them; tests/conftest.py keeps the real-time ones in two groups, one mission at a time in each.
pytest: $(STAMP)
	$(BIN)/pytest -q -n 2 --dist loadgroup

bench: $(STAMP)
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .cache .mypy_cache .pytest_cache .ruff_cache
