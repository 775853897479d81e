# The two set-up commands (see README): `make demo` and `make test`.
# Each creates .venv when missing (CPU torch first, then the package), and is idempotent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
EXTRAS := gym,train,dev

.PHONY: demo test lint pytest benchmark clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.torch-installed: | $(BIN)/python
	$(BIN)/pip install --quiet torch==2.13.0
	touch $@

$(VENV)/.package-installed: pyproject.toml $(VENV)/.torch-installed
	$(BIN)/pip install --quiet -e ".[$(EXTRAS)]"
	touch $@

demo: $(VENV)/.package-installed
	$(BIN)/python -m loco_suite.demo

lint: $(VENV)/.package-installed
	$(BIN)/ruff check loco_suite agents benchmarks tests

pytest: $(VENV)/.package-installed
	$(BIN)/python -m pytest

test: lint pytest

benchmark: $(VENV)/.package-installed
	$(BIN)/python -m benchmarks.throughput

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
