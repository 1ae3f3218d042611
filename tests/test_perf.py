"""lola-sim perf: a tiny configuration writes perf.json and a perf.md that shows its numbers and budgets."""

from __future__ import annotations

import json

import pytest

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.studies.perf import BUDGETS, PerfConfig, long_walk, median_index, run_perf
from planners.errors import ConfigError, UnknownMethod


@pytest.fixture(scope="module")
def perf_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("perf")
    config = PerfConfig(out=out, scenario="flat_walk", methods=("constant",), horizons=(1, 2), repeats=1,
                        long_run_time=1.5, long_run_method="constant", long_run_repeats=2,
                        process_repeats=1)  # fmt: skip
    result = run_perf(config, progress=None, command="lola-sim perf --test")
    return out, result


def test_perf_json_holds_planner_rows_and_the_long_run(perf_out):
    out, _ = perf_out
    data = json.loads((out / "perf.json").read_text())
    assert data["budgets"] == BUDGETS
    rows = data["planner"]["rows"]
    assert [(r["method"], r["n_steps"]) for r in rows] == [("constant", 1), ("constant", 2)]
    for r in rows:
        assert 0.0 < r["torso_optimization"]["median"] <= r["torso_optimization"]["max"]
        assert r["planning_cycle"]["n"] >= 3
    run = data["long_run"]
    assert run["sim_time"] == pytest.approx(1.5, abs=1e-3)
    assert run["rss_peak"] >= run["rss_after_imports"] > 0
    assert run["recording_bytes"] == (out / "long_run.rrd").stat().st_size > 0  # the median run's
    assert sorted(p.name for p in out.glob("long_run*.rrd")) == ["long_run.rrd"]
    assert run["recording_bytes_per_sim_minute"] == pytest.approx(
        run["recording_bytes"] / 1.5 * 60.0, rel=1e-3
    )
    # the compiled tick's sections, and the same walk once with the Python tick for reference
    assert set(run["tick_sections"]) == {"control", "physics", "sensing_estimation", "fall_check"}
    reference = run["python_tick"]
    assert reference["outcome"] == "completed" and reference["real_time_factor"] > 0.0
    assert "ik" in reference["tick_sections"]


def test_perf_md_prints_the_numbers_next_to_the_budgets(perf_out):
    out, result = perf_out
    md = (out / "perf.md").read_text()
    run = result.data["long_run"]
    assert "`lola-sim perf --test`" in md
    assert "median < 10 ms, max < 40 ms" in md and "median < 50 ms" in md and ">= 10 x" in md
    assert "with `on` (issue 14) median < 5 ms" in md
    assert f"{run['python_tick']['real_time_factor']:.2f} x" in md and "Python tick: sections" in md
    factors = run["real_time_factor_runs"]
    assert len(factors) == 2 and run["real_time_factor"] in factors
    every = ", ".join(f"{f:.2f} x" for f in factors)
    assert f"| real-time factor (median run; every run: {every}) | {run['real_time_factor']:.2f} x |" in md
    row = result.data["planner"]["rows"][1]
    cycle = row["planning_cycle"]
    assert f"| constant | 2 | {1e3 * cycle['median']:.1f} / {1e3 * cycle['max']:.1f} |" in md
    assert f"{run['rss_peak'] / 2**20:.0f} MiB" in md


def test_perf_times_whole_processes_from_outside(perf_out):
    out, _ = perf_out
    rows = {r["name"]: r for r in json.loads((out / "perf.json").read_text())["processes"]["rows"]}
    walk_name = "run flat_walk --method constant"
    assert list(rows) == ["--help", "argument error (run --steps 0)", "scenarios", walk_name,
                          f"{walk_name} --record"]  # fmt: skip
    assert [rows[n]["exit"] for n in rows] == [[0], [2], [0], [0], [0]]
    for row in rows.values():
        assert 0.0 < row["cpu"]["median"] and 0.0 < row["wall"]["min"] <= row["wall"]["median"]
        assert row["peak_rss"]["median"] > 10 * 2**20
    walk, recorded = rows[walk_name], rows[f"{walk_name} --record"]
    assert walk["outcome"] == "completed" and walk["sim_time"] > 5.0
    assert walk["real_time_factor"] == pytest.approx(walk["sim_time"] / walk["wall"]["median"])
    assert walk["real_time_factor"] < walk["loop_real_time_factor"]  # start-up and files count end to end
    assert rows["--help"]["peak_rss"]["median"] < walk["peak_rss"]["median"] <= recorded["peak_rss"]["max"]
    md = (out / "perf.md").read_text()
    assert "## Whole processes, timed from outside (1 run(s) each" in md
    w = walk["wall"]
    assert f"| `lola-sim {walk_name} --json {{tmp}}/result.json` | {w['median']:.2f} " in md
    assert "< 0.5 s: " in md and "< 1.5 s, < 300 MiB: " in md
    scenarios = next(line for line in md.splitlines() if line.startswith("| `lola-sim scenarios`"))
    assert scenarios.endswith(("< 0.5 s: within |", "< 0.5 s: **over** |"))  # issue 14's start-up budget


def test_long_walk_lasts_at_least_the_asked_time():
    scenario = long_walk(20.0)
    walk = plan_walk(scenario, "constant", max_steps=None)
    assert walk.failure is None and walk.t_final >= 20.0
    assert scenario.name == "flat_walk_20s" and len(scenario.steps) > 20


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [({"long_run_time": 0.0}, ConfigError), ({"horizons": (0,)}, ConfigError), ({"repeats": 0}, ConfigError),
     ({"long_run_repeats": 0}, ConfigError), ({"process_repeats": -1}, ConfigError),
     ({"methods": ("tallest",)}, UnknownMethod)],
)  # fmt: skip
def test_bad_perf_configuration_is_rejected(kwargs, error):
    with pytest.raises(error):
        PerfConfig(**kwargs)


def test_the_long_run_kept_is_the_median_one_the_lower_of_an_even_count():
    assert median_index([5.0, 3.0, 4.0]) == 2
    assert median_index([5.0, 3.0]) == 1
    assert median_index([4.0, None, 6.0]) == 0  # a missing factor counts as the smallest
    assert median_index([float("nan"), 6.0, 5.0]) == 2
