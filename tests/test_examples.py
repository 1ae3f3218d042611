"""The example scripts in examples/ run from the command line and report what they promise (slow)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _run(script: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    command = [sys.executable, str(EXAMPLES / script), *args]
    return subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=600, check=False)


@pytest.mark.slow
def test_custom_staircase_writes_its_scenario_and_walks_it(tmp_path):
    done = _run("custom_staircase.py", "--risers", "2", "--rise", "0.05", "--methods", "on",
                "--out", str(tmp_path), cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    (scenario,) = tmp_path.glob("staircase_2x50mm_tread400_top800.toml")
    assert "rise = 0.05" in scenario.read_text()
    assert "| on | completed |" in done.stdout
    assert (tmp_path / "staircase_2x50mm_tread400_top800-on.rrd").stat().st_size > 0


@pytest.mark.slow
def test_push_recovery_brackets_the_largest_survived_push(tmp_path):
    done = _run("push_recovery.py", "flat_walk", "--trials", "1", "--high", "300", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "    0.0 N ( 0.00 N s): completed" in lines[1] and "300.0 N (30.00 N s): fell" in lines[2]
    assert "150.0 N (15.00 N s): " in lines[3]
    assert lines[-1].startswith("survived ") and ", fell at " in lines[-1]


@pytest.mark.slow
def test_push_recovery_says_there_is_no_bracket_when_the_walk_falls_unpushed(tmp_path):
    done = _run("push_recovery.py", "stairs", "--method", "constant", "--high", "100", cwd=tmp_path)
    assert done.returncode == 1
    assert done.stdout.splitlines()[-1] == "falls even at --low 0.0 N: no bracket"


@pytest.fixture(scope="module")
def staircase():
    sys.path.insert(0, str(EXAMPLES))
    try:
        import custom_staircase
    finally:
        sys.path.remove(str(EXAMPLES))
    return custom_staircase


STAIRCASES = [(1, 0.305, 0.305), (2, 0.32, 0.9), (3, 0.45, 0.45), (4, 0.5, 1.3), (5, 0.4, 0.41)]


@pytest.mark.parametrize(("risers", "tread", "landing"), STAIRCASES)
def test_generated_staircases_load_with_every_foothold_on_one_level(
    staircase, tmp_path, robot, risers, tread, landing
):
    from lola_sim.world.scenario import load_scenario, planned_steps

    assert staircase.shortest_tread() == pytest.approx(0.305, abs=0.005)
    path = tmp_path / "s.toml"
    path.write_text(staircase.staircase_toml(risers, 0.06, tread, landing))
    scenario = load_scenario(path)  # raises ScenarioError for a sole on an edge
    heights = sorted({round(float(s.target.position[2]), 4) for s in planned_steps(scenario, robot)})
    assert heights == [round(0.06 * k, 4) for k in range(risers + 1)]


def test_a_tread_too_short_for_a_sole_is_bad_input(tmp_path):
    done = _run("custom_staircase.py", "--tread", "0.25", "--out", str(tmp_path), cwd=tmp_path)
    assert done.returncode == 2
    assert "--tread 0.25 m is shorter than a sole with its edge margins" in done.stderr
