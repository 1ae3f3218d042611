# lola-sim: every target sets up what it needs, so a fresh clone needs only `make demo` or `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# MUJOCO_GL is left to lola_sim (lola_sim/gl_backend.py): EGL where a command renders, none for a walk.

.PHONY: setup test test-fast demo lint format bench docs clean

setup: $(STAMP)
	@# Byte-compile the project's own modules: an editable install leaves them uncompiled, and where
	@# PYTHONDONTWRITEBYTECODE is set (as on these machines) every command would recompile all 80 of them
	@# (about 0.25 s of each start-up). Only changed files are rewritten; a stale file is never used.
	@$(PY) -m compileall -q lola_sim planners >/dev/null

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
	$(VENV)/bin/mypy

format: setup
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

bench: setup
	$(VENV)/bin/lola-sim bench --out out/bench || [ $$? -eq 1 ]  # 1: some runs fell (constant does)

## Regenerate the README's results: the full bench, perf, the picture, then copy them into README.md.
docs: setup
	$(VENV)/bin/lola-sim bench --rerun --jobs 1 --robots lola talos --out docs/bench || [ $$? -eq 1 ]  # 1: some runs fell; 2: bad input
	$(VENV)/bin/lola-sim perf --out docs/bench --bench docs/bench
	$(VENV)/bin/lola-sim render platform_12_5 --out docs/bench/platform_12_5.png
	$(VENV)/bin/lola-sim render stairs_18 --steps 10 --out docs/bench/stairs_18.png
	$(VENV)/bin/lola-sim render platform_10 --robot talos --out docs/bench/talos_platform_10.png
	$(VENV)/bin/lola-sim findings --out docs/bench/findings.md
	$(VENV)/bin/lola-sim speed-map --rerun --out docs/bench/speed_map
	$(VENV)/bin/lola-sim push-map --rerun --out docs/bench/push_map
	$(PY) -m lola_sim.studies.docs_sync

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache .mypy_cache
