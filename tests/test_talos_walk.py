"""Talos through the whole stack: the planners, the 3-D IK over its 6-DoF legs and both 1 kHz ticks walk it in
closed loop in MuJoCo; without example-robot-data a Talos run exits 2 and says what to install; bad robot
names are bad input."""

from __future__ import annotations

from importlib import metadata

import pytest

from lola_sim.cli import commands as cli
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.scenario import SCENARIO_DIR, load_scenario
from planners.errors import ConfigError
from planners.robots import describe, talos

try:
    metadata.distribution(talos.PACKAGE)
    HAS_TALOS = True
except metadata.PackageNotFoundError:  # pragma: no cover - `make test` installs it (the dev extra)
    HAS_TALOS = False
needs_talos = pytest.mark.skipif(not HAS_TALOS, reason=f"{talos.PACKAGE} is not installed")

FINAL_POSITION_TOLERANCE = 0.05  # [m], as tests/test_walk.py


def _walk(scenario: str, method: str, **kwargs):
    sc = load_scenario(scenario, robot=describe("talos"))
    return run(RunConfig(scenario=sc, torso_height=method, robot="talos", **kwargs))


@needs_talos
@pytest.mark.parametrize("tick", ["compiled", "python"])
def test_talos_walks_the_first_four_steps_of_flat_walk_with_both_ticks(tick):
    result = _walk("flat_walk", "on", max_steps=4, tick=tick)
    assert result.outcome == "completed", result.message
    assert result.config["robot"] == "talos"
    assert result.final_position_error < FINAL_POSITION_TOLERANCE


@needs_talos
@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "method"),
    [
        ("flat_walk", "on"),
        ("turn", "on"),
        ("side_step", "off"),
        ("step_up_7_5", "on"),
        ("step_up_7_5", "off"),
        ("platform_10", "on"),
        ("platform_10", "off"),
        ("podium", "on"),  # as written for Lola: 10 cm stairs up and down
    ],
)
def test_talos_walks_the_scenario_to_the_end(scenario, method):
    result = _walk(scenario, method)
    assert result.outcome == "completed", result.message
    assert result.final_position_error < FINAL_POSITION_TOLERANCE


def test_talos_has_its_own_versions_of_the_step_scenarios_with_a_longer_step_up():
    for name in ("step_up_7_5", "platform_10"):
        assert (SCENARIO_DIR / "talos" / f"{name}.toml").is_file()
    if HAS_TALOS:
        own, lola = load_scenario("platform_10", robot=describe("talos")), load_scenario("platform_10")
        assert own.name == lola.name == "platform_10"
        assert own.path.parent.name == "talos" and own.terrain == lola.terrain
        assert (own.steps[4].length, lola.steps[4].length) == pytest.approx((0.40, 0.35))  # the step up


def test_an_unknown_robot_is_a_config_error_and_bad_cli_input(capsys):
    with pytest.raises(ConfigError, match="robot"):
        RunConfig(scenario=load_scenario("flat_walk"), robot="asimo")
    assert cli.main(["run", "flat_walk", "--robot", "asimo"]) == 2
    assert "invalid choice: 'asimo'" in capsys.readouterr().err


def test_a_talos_run_without_example_robot_data_exits_2_saying_what_to_install(monkeypatch, capsys, tmp_path):
    def missing(name: str):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(talos.metadata, "distribution", missing)
    monkeypatch.setattr(talos, "describe", talos.describe.__wrapped__)  # past the cache of an earlier test
    status = cli.main(["run", "flat_walk", "--robot", "talos", "--json", str(tmp_path / "r.json")])
    assert status == 2
    err = capsys.readouterr().err
    assert "the Talos robot needs example-robot-data: pip install 'lola-sim[talos]'" in err
    assert "Traceback" not in err
    assert not (tmp_path / "r.json").exists()


@needs_talos
def test_a_talos_bench_has_its_own_scenario_versions_and_leaves_out_what_it_cannot_walk():
    from lola_sim.studies.bench import BenchConfig, tasks_of

    config = BenchConfig(methods=("on",), figures=False, record=False, robots=("lola", "talos"))
    tasks = tasks_of(config)
    lola = {t.point["scenario"] for t in tasks if "robot" not in t.point}
    by_name = {t.point["scenario"]: t for t in tasks if t.point.get("robot") == "talos"}
    assert {"flat_walk", "platform_10", "step_up_7_5", "turn", "side_step"} <= set(by_name)
    assert {"fast_walk", "platform_12_5", "stairs_18"} <= lola - set(by_name)  # Lola's footholds or reach
    assert by_name["platform_10"].point["scenario_path"].endswith("scenarios/talos/platform_10.toml")
    assert by_name["platform_10"].key == "platform_10__on__talos"
    assert next(t for t in tasks if t.point["scenario"] == "platform_10").key == "platform_10__on"


@needs_talos
def test_a_talos_point_walks_in_a_study_worker_and_its_row_names_the_robot():
    from lola_sim.studies.sweep import walk, walk_point

    point = walk_point("flat_walk", "on", {"max_steps": 2}, robot="talos")
    assert point["robot"] == "talos" and "robot" not in walk_point("flat_walk", "on", {"max_steps": 2})
    row = walk(point).data
    assert row["outcome"] == "completed", row["message"]
    assert row["config"]["robot"] == "talos"
