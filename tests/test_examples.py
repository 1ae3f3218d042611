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
    (scenario,) = tmp_path.glob("staircase_2x50mm.toml")
    assert "rise = 0.05" in scenario.read_text()
    assert "| on | completed |" in done.stdout
    assert (tmp_path / "staircase_2x50mm-on.rrd").stat().st_size > 0


@pytest.mark.slow
def test_push_recovery_brackets_the_largest_survived_push(tmp_path):
    done = _run("push_recovery.py", "flat_walk", "--trials", "1", "--high", "300", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "300.0 N ( 30.0 N s): fell" in lines[1] and "150.0 N ( 15.0 N s): " in lines[2]
    assert lines[-1].startswith("survived ") and ", fell at " in lines[-1]
