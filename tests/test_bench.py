"""lola-sim bench: a reduced matrix end to end (table against JSON rows, figures), error rows, bad input."""

from __future__ import annotations

import io
import json
import math
import re
import shutil
from pathlib import Path

import pytest

from lola_sim.cli import commands as cli
from lola_sim.result import RunResult
from lola_sim.studies.bench import BenchConfig, tasks_of
from lola_sim.studies.bench_table import COLUMNS, NA, results_markdown
from lola_sim.studies.sweep import error_result, walk, walk_point
from planners.errors import ConfigError
from planners.robot import LEG_JOINT_NAMES

SCENARIOS = ("flat_walk", "platform_12_5")
METHODS = ("on", "constant")
ARGS = ["bench", "--scenarios", *SCENARIOS, "--methods", *METHODS, "--steps", "2", "--jobs", "2"]


def parse_table(text: str) -> list[dict[str, str]]:
    """The rows of results.md's table as {column: cell} (the header, then the separator, then the rows)."""
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return [
        dict(zip(header, (c.strip() for c in line.strip("|").split("|")), strict=True)) for line in lines[2:]
    ]


def pair(cell: str) -> tuple[float, ...]:
    """The numbers of a "a / b" (or "a / b / c") cell."""
    return tuple(float(x) for x in cell.split(" / "))


@pytest.fixture(scope="module")
def bench_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    status = cli.main([*ARGS, "--out", str(out)])
    return out, status


def test_reduced_bench_writes_a_row_and_a_recording_per_run(bench_out):
    out, status = bench_out
    rows = [RunResult.from_json(out / "runs" / f"{s}__{m}.json") for s in SCENARIOS for m in METHODS]
    assert status == (0 if all(r.completed for r in rows) else 1)
    for r in rows:
        assert (out / "runs" / f"{r.scenario}__{r.method}.rrd").stat().st_size > 0
        assert r.config["max_steps"] == 2 and r.versions["mujoco"]


def test_results_table_holds_the_numbers_of_the_json_rows(bench_out):
    out, _ = bench_out
    table = parse_table((out / "results.md").read_text())
    assert [(r["scenario"], r["method"]) for r in table] == [(s, m) for s in SCENARIOS for m in METHODS]
    assert list(table[0]) == list(COLUMNS)
    for cells in table:
        r = RunResult.from_json(out / "runs" / f"{cells['scenario']}__{cells['method']}.json")
        assert cells["outcome"] == r.outcome
        assert cells["fall time [s]"] == ("-" if r.fall_time is None else f"{r.fall_time:.2f}")
        legs = {k: v for k, v in r.joint_limit_margin.items() if k in LEG_JOINT_NAMES}
        assert len(legs) == 14
        worst = min(legs, key=legs.get)
        margin, joint = re.fullmatch(
            r"(-?[\d.]+) \((\w+)\)", cells["min leg joint-limit margin [deg] (joint)"]
        ).groups()
        assert joint == worst and float(margin) == pytest.approx(
            math.degrees(r.joint_limit_margin[worst]), abs=0.051
        )
        at_limit = float(cells["time at a limit [s] (joint)"].split()[0])
        assert at_limit == pytest.approx(sum(r.time_at_limit.values()), abs=5e-4)
        assert float(cells["joint-velocity cost [rad^2/s]"]) == pytest.approx(
            r.joint_velocity_cost, abs=0.051
        )
        for column, d, keys in (
            ("CoM error rms / max [mm]", r.com_tracking_error, ("rms", "max")),
            ("ZMP error rms / p99 / max [mm]", r.zmp_tracking_error, ("rms", "p99", "max")),
            ("planning median / max [ms]", r.planning_time, ("median", "max")),
        ):
            assert pair(cells[column]) == pytest.approx(tuple(1e3 * d[k] for k in keys), abs=0.051)
        torso = (1e3 * r.torso_optimization_time["median"], 1e3 * r.torso_optimization_time["max"])
        assert pair(cells["torso opt. median / max [ms]"]) == pytest.approx(torso, abs=0.0051)
        assert float(cells["real-time factor"]) == pytest.approx(r.real_time_factor, abs=0.051)


def test_results_md_names_the_date_and_the_exact_command(bench_out):
    out, _ = bench_out
    text = (out / "results.md").read_text()
    assert re.search(r"- date: \d{4}-\d\d-\d\dT\d\d:\d\d:\d\d", text)
    assert f"- command: `lola-sim {' '.join(ARGS)} --out {out}`" in text


def test_reduced_bench_draws_the_figures_its_runs_allow(bench_out):
    out, _ = bench_out
    md = (out / "figures" / "figures.md").read_text()
    made = re.findall(r"^\| \[([\w.]+\.png)\]", md, flags=re.M)
    assert "torso_height_platform_12_5.png" in made and "knee_2d_vs_3d_platform_12_5.png" in made
    for name in made:
        assert (out / "figures" / name).stat().st_size > 10_000
    assert "needs the run platform_12_5 x off" in md  # the ankle figure compares on with off


def test_a_run_that_raises_becomes_an_error_row(tmp_path):
    point = {
        **walk_point("flat_walk", "on"),
        "scenario": "ghost",
        "scenario_path": str(tmp_path / "ghost.toml"),
    }
    point["scenario_toml"] = "[walk]\nsteps = 3\n"  # the worker cannot parse it: a row, not a crash
    row = RunResult.from_dict(walk(point).data)
    assert row.outcome == "error" and "Traceback" in row.message and "ghost.toml" in row.message
    cells = results_markdown([row], command="c", date="d", runs_line="1")
    assert "| ghost | lola | on | error | - | n/a | n/a | n/a | n/a | n/a | n/a | n/a | n/a |" in cells
    assert "- ghost x on: error: " in cells


def test_failed_runs_are_listed_under_the_table():
    fell = error_result(walk_point("flat_walk", "off"), "the torso touched the floor")
    fell.outcome, fell.fall_time = "fell", 2.5
    text = results_markdown([fell], command="c", date="d", runs_line="1 on 1 worker")
    assert "| flat_walk | lola | off | fell | 2.50 |" in text
    assert "- flat_walk x off: fell: the torso touched the floor" in text
    assert "Completed per method: off 0/1." in text
    assert NA in text
    # A fall's first signs (RunLog.fall_signs) follow its message.
    where = {"step": 3, "steps": 9, "height_change": 0.0, "kind": "level", "phase": "double support"}
    off = {"t": 2.1, "error": 0.031, "error_at_fall": 0.5, **where}
    fell.extra["fall"] = {"com_off_plan_threshold": 0.03, "com_off_plan": off, "joints_at_limit": [],
                          "at_fall": {**where, "step": 4}}  # fmt: skip
    text = results_markdown([fell], command="c", date="d", runs_line="1 on 1 worker")
    assert (
        "- flat_walk x off: fell: the torso touched the floor; first signs: CoM 30 mm off its plan from "
        "t = 2.10 s, step 3 of 9 (level, double support); fell in step 4 of 9 (level, double support)"
    ) in text


def test_default_matrix_is_every_shipped_scenario_times_four_methods(tmp_path):
    from lola_sim.world.scenario import list_scenarios

    tasks = tasks_of(BenchConfig(out=tmp_path))
    assert len(tasks) == 4 * len(list_scenarios()) > 0
    assert {t.point["method"] for t in tasks} == {"on", "off", "constant", "nishiwaki"}
    assert all(t.key == f"{t.point['scenario']}__{t.point['method']}" for t in tasks)
    assert all(t.point["record"] and t.point["max_steps"] is None for t in tasks)


def test_a_noisy_bench_run_walks_with_the_moderate_noise_of_its_seed(tmp_path):
    (task,) = tasks_of(
        BenchConfig(scenarios=("flat_walk",), methods=("constant",), out=tmp_path, max_steps=1,
                    sensor_noise="moderate", noise_seed=3)
    )  # fmt: skip
    row = RunResult.from_dict(walk(task.point).data)
    assert row.outcome == "completed", row.message
    noise = row.config["sensor_noise"]
    assert noise["seed"] == 3 and noise["tilt_std"] > 0.0 and noise["force_std"] > 0.0
    with pytest.raises(ConfigError, match="sensor_noise"):
        BenchConfig(sensor_noise="loud")
    noise = "moderate (seed 3)"
    text = results_markdown([row], command="c", date="d", runs_line="1", sensor_noise=noise)
    assert "- sensor noise: moderate (seed 3)" in text


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--sensor-noise", "loud"], "invalid choice: 'loud'"),
        (["--methods", "tallest"], "unknown torso-height method 'tallest'"),
        (["--scenarios", "moon_walk"], "unknown scenario 'moon_walk'"),
        (["--jobs", "0"], "expected a positive integer"),
        (["--steps", "-1"], "expected an integer in [1, 100000]"),
    ],
)
def test_bad_bench_input_exits_2_with_a_message(args, message, tmp_path, capsys):
    assert cli.main(["bench", *args, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_progress_without_a_terminal_prints_one_line_per_run():
    from lola_sim.studies.runner import ProgressBar

    stream = io.StringIO()
    bar = ProgressBar(2, stream)
    bar.update("a x on: completed")
    bar.update("b x on: fell")
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and lines[1].startswith("[" + "#" * 24 + "] 2/2") and lines[1].endswith("fell")


def test_the_first_progress_line_names_a_long_list_of_scenarios_in_brief():
    from lola_sim.studies.bench import _scenarios_in_brief

    assert _scenarios_in_brief(["flat_walk", "d/a.toml"]) == "flat_walk a"
    five = [f"d/s{k}.toml" for k in range(5)]
    assert _scenarios_in_brief(five) == "s0 s1 s2 s3 s4"
    many = [f"d/s{k}.toml" for k in range(183)]
    assert _scenarios_in_brief(many) == "183 scenarios (s0 s1 s2 s3 and 179 more)"


def test_progress_says_what_it_does_from_the_start_to_the_figures(tmp_path, monkeypatch):
    """A line before the scenarios load, one when the workers start, 'running: ...' lines while a run is
    in flight, one per run, one per figure."""
    from lola_sim.studies import bench, runner

    monkeypatch.setattr(runner, "HEARTBEAT", 0.5)
    stream = io.StringIO()
    config = bench.BenchConfig(scenarios=("platform_12_5",), methods=("on",), out=tmp_path, max_steps=2)
    bench.run_bench(config, progress=stream)
    lines = stream.getvalue().splitlines()
    assert lines[0] == f"lola-sim bench: platform_12_5 x on -> {tmp_path}"
    assert (
        lines[1]
        == f"bench: 1 task(s), 0 kept from an earlier run, 1 to run (pool, 1 worker(s)) -> {tmp_path}"
    )
    walking = [line for line in lines if "running: platform_12_5 x on" in line]
    done = next(line for line in lines if line.endswith("platform_12_5 x on: completed"))
    assert walking and lines.index(walking[0]) < lines.index(done)
    figures = [line for line in lines if line.startswith("figures: ")]
    assert figures and figures[0].startswith("figures: 1/") and "torso_height_platform_12_5.png" in figures[0]


@pytest.mark.parametrize(
    ("runs", "cpus", "jobs"),
    [(36, 1, 1), (36, 2, 2), (6, 2, 2), (5, 2, 1), (2, 2, 1), (4, 8, 1), (9, 8, 3), (36, 8, 7), (36, 4, 3)],
)
def test_the_default_job_count_is_two_on_two_cpus_from_six_runs_and_one_per_four_runs_beyond(
    runs, cpus, jobs
):
    from lola_sim.studies.runner import default_jobs

    assert default_jobs(runs, cpus) == jobs


def test_bench_real_time_runs_every_row_wall_clock_bounded_and_says_so(tmp_path):
    out = tmp_path / "bench"
    args = ["bench", "--scenarios", "flat_walk", "--methods", "on", "constant", "--steps", "1", "--jobs", "1"]
    status = cli.main([*args, "--no-figures", "--real-time", "--out", str(out)])
    assert status == 0
    rows = [RunResult.from_json(p) for p in sorted((out / "runs").glob("*.json"))]
    assert len(rows) == 2 and all(r.outcome == "completed" for r in rows)
    assert all(r.wall_clock_bounded and r.config["real_time"] for r in rows)
    capped = sum(r.capped_cycles for r in rows)
    text = (out / "results.md").read_text()
    said = "- real-time mode (`--real-time`) in 2 of 2 run(s): the torso-height search also stopped at its "
    assert f"{said}wall-clock cap, {capped} planning cycle(s) capped" in text
    with pytest.raises(ConfigError, match="real_time"):
        BenchConfig(real_time="yes")


def test_a_bench_without_real_time_is_counted_and_its_table_does_not_mention_the_mode(bench_out):
    out, _ = bench_out
    rows = [RunResult.from_json(p) for p in sorted((out / "runs").glob("*.json"))]
    assert rows and not any(r.wall_clock_bounded for r in rows)
    assert "real-time mode" not in (out / "results.md").read_text()


def comparable(path: Path) -> dict:
    from lola_sim.result import without_timings

    return without_timings(json.loads(path.read_text()))


def test_a_bench_run_again_into_its_folder_walks_nothing_and_keeps_its_rows(bench_out, tmp_path):
    out, _ = bench_out
    again = tmp_path / "again"
    shutil.copytree(out, again)
    stamps = {p.name: p.stat().st_mtime_ns for p in (again / "runs").iterdir()}
    cli.main([*ARGS, "--out", str(again), "--no-figures"])
    assert "4, 4 kept from an earlier run; 0 walked now" in (again / "results.md").read_text()
    assert {p.name: p.stat().st_mtime_ns for p in (again / "runs").iterdir()} == stamps


@pytest.mark.slow
def test_the_shards_of_a_bench_merge_into_one_table_with_the_rows_of_a_whole_bench(bench_out, tmp_path):
    out, _ = bench_out
    args = ["bench", "--scenarios", "flat_walk", "--methods", *METHODS, "--steps", "2", "--no-figures"]
    for k in (1, 2):
        cli.main([*args, "--shard", f"{k}/2", "--out", str(tmp_path / f"part{k}")])
    assert [p.name for p in (tmp_path / "part2" / "runs").glob("*.json")] == ["flat_walk__constant.json"]
    merged = tmp_path / "merged"
    status = cli.main(["merge", str(tmp_path / "part1"), str(tmp_path / "part2"), "--out", str(merged)])
    assert status == 0
    table = parse_table((merged / "results.md").read_text())
    assert [(r["scenario"], r["method"]) for r in table] == [("flat_walk", m) for m in METHODS]
    assert "merged from" in (merged / "results.md").read_text()
    for m in METHODS:  # the same points as the whole bench's: the same rows, timings aside
        name = f"flat_walk__{m}"
        assert comparable(merged / "runs" / f"{name}.json") == comparable(out / "runs" / f"{name}.json")
        assert (merged / "runs" / f"{name}.rrd").stat().st_size > 0
