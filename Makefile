# atbmw: every target bootstraps .venv from python3 when it is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
ATBMW  := $(VENV)/bin/atbmw
PAPER  := build/paper

.PHONY: help venv test test-slow paper schema bench fuzz clean

help:
	@echo "make paper     regenerate the paper's tables into $(PAPER)/ and check them"
	@echo "make test      run the test suite (fast; slow checks: make test-slow)"
	@echo "make test-slow run the slow checks too"
	@echo "make schema    write JSON Schemas of the specs into configs/schemas/"
	@echo "make bench     run the benchmarks (each prints its ratio to a baseline)"
	@echo "make clean     remove build/ and .venv/"

# The stamp depends on pyproject.toml, so a dependency change reinstalls.
$(VENV)/.stamp: pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	@touch $@

venv: $(VENV)/.stamp

test: $(VENV)/.stamp
	$(PY) -m pytest

test-slow: $(VENV)/.stamp
	$(PY) -m pytest -m "slow or not slow"

paper: $(VENV)/.stamp
	$(ATBMW) paper --check -o $(PAPER)
	@echo "paper tables: $(PAPER)/ (table_II.md, table_V.md, robustness_table_II.md)"

schema: $(VENV)/.stamp
	$(ATBMW) schema -o configs/schemas

bench: $(VENV)/.stamp
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf build $(VENV)
