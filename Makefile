# lola-sim: every target sets up what it needs, so a fresh clone needs only `make demo` or `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: setup test test-fast demo lint format bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

## The whole test suite (closed-loop scenario runs included).
test: setup
	$(PY) -m pytest -q

## Unit tests only (no whole-scenario closed-loop runs).
test-fast: setup
	$(PY) -m pytest -q -m "not slow"

## The main job: one scenario walked in closed loop, with its recording and result table.
demo: setup
	$(VENV)/bin/lola-sim demo --out out/demo

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: setup
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

bench: setup
	$(VENV)/bin/lola-sim bench --out out/bench

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
