"""The speed map: generated scenarios (ramp, steady L at T, slow-down), writers, bad arguments, one run."""

from __future__ import annotations

import dataclasses
import itertools

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from lola_sim import load_scenario
from lola_sim.result import RunResult
from lola_sim.studies.bench import BenchConfig, tasks_of
from lola_sim.studies.speed_map import (
    COLORS,
    DEFAULT_LENGTHS,
    DEFAULT_STEP_TIMES,
    SpeedCell,
    SpeedMap,
    main,
    speed_map_figure,
    speed_map_markdown,
    write_scenarios,
)
from lola_sim.studies.sweep import error_result
from planners.errors import ConfigError

GRID = [SpeedCell(L, T, 3) for L in (0.3, 0.42, 0.5, 0.55) for T in (0.5, 0.6, 0.8, 1.0)]


def table(text: str) -> list[list[str]]:
    """The header and the rows of the first Markdown table of ``text`` (the separator dropped)."""
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in rows[:1] + rows[2:]]


def row(cell, method: str, outcome: str, fall_time: float | None = None) -> RunResult:
    """A hand-made result row (a unit-test double; the real runs are in the slow test)."""
    point = {"scenario": cell.name, "scenario_path": f"{cell.name}.toml", "method": method, "n_steps": 2,
             "max_steps": None}  # fmt: skip
    return dataclasses.replace(error_result(point, "test row"), outcome=outcome, fall_time=fall_time)


@pytest.mark.parametrize("cell", GRID, ids=lambda c: c.name)
def test_generated_scenario_has_the_ramp_the_steady_steps_and_the_slow_down(cell, tmp_path):
    [written] = write_scenarios([cell], tmp_path)
    assert written.rejected is None and written.path == tmp_path / f"{cell.name}.toml"
    steps = [(s.length, s.duration) for s in load_scenario(written.path).steps]
    L, T, n = cell.length, cell.step_time, cell.steady_steps
    ramp, steady, slow = steps[: -n - 2], steps[-n - 2 : -2], steps[-2:]
    assert ramp[0] == pytest.approx((0.15, 0.8))
    lengths, times = np.array(ramp).T
    assert len(ramp) == sum(0.15 + 0.1 * k < L for k in range(10))  # every 0.15 + 0.1 k shorter than L
    assert np.diff(lengths) == pytest.approx(0.1) and lengths[-1] < L
    assert np.all(np.diff(np.abs(times - T)) <= 1e-9)  # the step time moves toward T, never away
    assert np.all((min(0.8, T) - 1e-9 <= times) & (times <= max(0.8, T) + 1e-9))
    assert np.array(steady) == pytest.approx(np.array([(L, T)] * n))
    assert np.array(slow) == pytest.approx(np.array([(min(0.35, L), T), (min(0.2, L), 0.75)]))


def test_the_05_m_07_s_cell_with_eight_steady_steps_is_the_shipped_fast_walk(tmp_path):
    [written] = write_scenarios([SpeedCell(0.5, 0.7, 8)], tmp_path)
    steps = [(s.length, s.duration) for s in load_scenario(written.path).steps]
    assert np.array(steps) == pytest.approx(
        np.array([(s.length, s.duration) for s in load_scenario("fast_walk").steps])
    )


def test_step_lengths_never_exceed_the_steady_length():
    checked = 0
    for cell in [*GRID, *(SpeedCell(L, T, 2) for L in (0.1, 0.15, 0.2, 0.25) for T in (0.6, 0.8))]:
        for phase, length, step_time in cell.commands():
            assert 0.0 < length <= cell.length and step_time > 0.0, (cell.name, phase)
            checked += 1
    assert checked > 7 * len(GRID)


def test_names_are_unique_per_cell_and_repeats_are_refused(tmp_path):
    cells = [SpeedCell(L, T) for L, T in itertools.product((*DEFAULT_LENGTHS, 0.505), DEFAULT_STEP_TIMES)]
    names = [c.name for c in cells]
    assert len(set(names)) == len(cells) and "speed_L0.50_T0.70" in names and "speed_L0.505_T0.70" in names
    with pytest.raises(ConfigError, match="repeated cells"):
        write_scenarios([SpeedCell(0.5, 0.7), SpeedCell(0.5, 0.7)], tmp_path)


def test_a_cell_beyond_the_legs_reach_is_rejected_not_an_error(tmp_path):
    [written] = write_scenarios([SpeedCell(0.6, 0.7)], tmp_path)
    assert written.path.is_file() and "step longer than the legs reach" in written.rejected


@pytest.fixture(scope="module")
def hand_made_map(tmp_path_factory):
    cells = [SpeedCell(0.4, 0.8, 2), SpeedCell(0.5, 0.7, 2), SpeedCell(0.6, 0.7, 2)]
    scenarios = tuple(write_scenarios(cells, tmp_path_factory.mktemp("scenarios")))
    slow, fast, _ = scenarios
    steady_end = next(t for phase, t in fast.phases if phase == "steady")  # end of the first steady step
    rows = {
        (slow.cell.name, "on"): row(slow.cell, "on", "completed"),
        (fast.cell.name, "on"): row(fast.cell, "on", "completed"),
        (slow.cell.name, "constant"): row(slow.cell, "constant", "error"),
        (fast.cell.name, "constant"): row(fast.cell, "constant", "fell", steady_end - 0.01),
    }
    return SpeedMap(scenarios, ("on", "constant"), rows), steady_end


def test_markdown_has_a_row_per_cell_a_column_per_method_and_the_fastest_speeds(hand_made_map):
    speed_map, steady_end = hand_made_map
    text = speed_map_markdown(
        speed_map, command="python -m lola_sim.studies.speed_map", date="2026-01-01", wall_time=3
    )
    assert "- command: `python -m lola_sim.studies.speed_map`" in text and "- date: 2026-01-01" in text
    assert table(text) == [
        ["L [m]", "T [s]", "speed L/T [m/s]", "on", "constant"],
        ["0.40", "0.80", "0.50", "walked", "error"],
        ["0.50", "0.70", "0.71", "walked", f"fell at {steady_end - 0.01:.1f} s (steady)"],
        ["0.60", "0.70", "0.86", "rejected", "rejected"],
    ]
    assert "- on: walked 2/3, fastest 0.71 m/s (speed_L0.50_T0.70)" in text
    assert "- constant: walked 0/3, fastest -" in text
    assert "- speed_L0.60_T0.70: walk.steps[" in text and "legs reach" in text


def test_fall_phase_follows_the_planned_step_times(hand_made_map):
    speed_map, _ = hand_made_map
    fast = speed_map.scenarios[1]
    assert [fast.phase_at(t) for t in (0.0, fast.phases[0][1] - 1e-3)] == ["ramp", "ramp"]
    assert fast.phase_at(fast.phases[-2][1] - 1e-3) == "slow-down" and fast.phase_at(1e3) == "stop"
    assert [p for p, _ in fast.phases] == [p for p, _, _ in fast.cell.commands()] + ["stop"]


def test_figure_colours_each_cell_by_its_outcome(hand_made_map, tmp_path):
    speed_map, _ = hand_made_map
    path = speed_map_figure(speed_map, tmp_path / "map.png")
    pixels = mpimg.imread(path)[..., :3].reshape(-1, 3)
    for kind in ("walked", "fell", "rejected", "other"):  # every kind is a cell here (and in the legend)
        share = np.mean(np.all(np.abs(pixels - to_rgb(COLORS[kind])) < 0.02, axis=1))
        assert share > (0.02 if kind != "fell" else 0.01), kind


@pytest.mark.parametrize(
    ("args", "named", "allowed"),
    [
        (["--lengths", "0.5", "-0.1"], "--lengths", "a number in (0, 0.6] m"),
        (["--lengths", "0"], "--lengths", "a number in (0, 0.6] m"),
        (["--lengths", "fast"], "--lengths", "a number in (0, 0.6] m"),
        (["--step-times", "0"], "--step-times", "a number in [0.4, 1.5] s"),
        (["--methods", "on", "upright"], "--methods", "one of constant, nishiwaki, off, on"),
        (["--steady-steps", "0"], "--steady-steps", "an integer in 1 .. 100"),
        (["--jobs", "0"], "--jobs", "a positive integer"),
    ],
)
def test_bad_arguments_exit_2_naming_the_option_and_what_is_allowed(args, named, allowed, tmp_path, capsys):
    assert main([*args, "--out", str(tmp_path / "map")]) == 2
    err = capsys.readouterr().err
    assert f"argument {named}" in err and f"expected {allowed}" in err
    assert not (tmp_path / "map").exists()


@pytest.mark.slow
def test_one_real_cell_walks_and_the_map_says_so(tmp_path):
    out = tmp_path / "map"
    args = ["--lengths", "0.3", "--step-times", "0.8", "--methods", "constant", "--steady-steps", "1"]
    assert main([*args, "--jobs", "1", "--out", str(out)]) == 0
    name = "speed_L0.30_T0.80"
    result = RunResult.from_json(out / "runs" / f"{name}__constant.json")
    assert result.outcome == "completed" and result.extra["bench"]["recording"] is None
    assert not list((out / "runs").glob("*.rrd"))  # JSON rows only
    [written] = write_scenarios([SpeedCell(0.3, 0.8, 1)], tmp_path / "again")
    assert result.sim_time == pytest.approx(written.phases[-1][1], abs=2e-3)  # the same timeline as the run
    assert (out / "scenarios" / f"{name}.toml").read_text() == written.path.read_text()
    text = (out / "speed_map.md").read_text()
    assert (
        table(text)[1] == ["0.30", "0.80", "0.37", "walked"]
        and "python -m lola_sim.studies.speed_map" in text
    )
    assert (out / "speed_map.png").stat().st_size > 10_000 and (out / "results.md").is_file()


def test_the_map_runs_a_json_only_bench_and_a_json_only_bench_has_no_figures(tmp_path):
    config = BenchConfig(("flat_walk",), ("on", "off"), tmp_path, figures=False, record=False)
    assert [t.point["record"] for t in tasks_of(config)] == [False, False]
    with pytest.raises(ConfigError, match="'record'"):
        BenchConfig(("flat_walk",), out=tmp_path, record=False)


def test_two_halves_of_a_map_merge_into_one_table_and_figure(tmp_path):
    """Shard folders as the runner leaves them (hand-made rows; real runs: tests/test_bench.py), merged."""
    from lola_sim.studies import speed_map
    from lola_sim.studies.merge import merge_studies
    from lola_sim.studies.runner import Row, Shard, Task, store_row, write_manifest

    cells = [SpeedCell(0.4, 0.8, 2), SpeedCell(0.5, 0.7, 2)]
    written = write_scenarios(cells, tmp_path / "scenarios")
    tasks = [Task(f"{s.cell.name}__on", {"cell": s.cell.name}) for s in written]
    settings = {"cells": [[c.length, c.step_time, c.steady_steps] for c in cells], "methods": ["on"]}
    for k, (task, outcome) in enumerate(zip(tasks, ("completed", "fell"), strict=True), start=1):
        part = tmp_path / f"part{k}"
        write_manifest(part, speed_map.KIND, settings, tasks, Shard(k, 2))
        result = row(written[k - 1].cell, "on", outcome, 3.0 if outcome == "fell" else None)
        store_row(speed_map.KIND, part, task, Row(result.to_dict()))
    merged, paths = merge_studies(
        [tmp_path / "part1", tmp_path / "part2"], tmp_path / "map", "lola-sim merge"
    )
    assert merged.missing == () and [p.name for p in paths] == ["speed_map.md", "speed_map.png"]
    text = (tmp_path / "map" / "speed_map.md").read_text()
    assert table(text)[1:] == [
        ["0.40", "0.80", "0.50", "walked"],
        ["0.50", "0.70", "0.71", "fell at 3.0 s (ramp)"],
    ]
    assert "merged from several folders" in text and (tmp_path / "map" / "results.md").is_file()
    assert (tmp_path / "map" / "scenarios" / "speed_L0.50_T0.70.toml").read_text() == cells[1].toml()
