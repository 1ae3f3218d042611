"""Deterministic by default: a run repeated beside CPU-burning processes equals the first but for timings.

Every method's searches stop at counted budgets (on: SLSQP evaluations, off: candidate heights, nishiwaki:
an LP, constant: none), so the load of the machine must not change any result value but the timings
(``lola_sim.result.TIMING_FIELDS``). The platform walk steps up and down, where ``off``'s search used to run
into its 50 ms wall-clock budget under load.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time

import pytest

from lola_sim.result import TIMING_FIELDS, without_timings
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.scenario import load_scenario

SCENARIO, STEPS = "platform_12_5", 5
BURN_LIMIT = 120.0  # [s] each burner stops by itself after this long, whatever happens to the test


def _burn(stop: multiprocessing.synchronize.Event, limit: float) -> None:
    """Spin the CPU until ``stop`` is set or ``limit`` seconds have passed."""
    end = time.monotonic() + limit
    x = 0
    while not stop.is_set() and time.monotonic() < end:
        for _ in range(100_000):
            x = (x * 1103515245 + 12345) & 0xFFFFFFFF


class _Burners:
    """One more CPU-burning process than the machine has cores, for at most ``limit`` seconds."""

    def __init__(self, limit: float = BURN_LIMIT):
        context = multiprocessing.get_context("spawn")
        self.stop = context.Event()
        n = (os.cpu_count() or 1) + 1
        burner = {"target": _burn, "args": (self.stop, limit), "daemon": True}
        self.processes = [context.Process(**burner) for _ in range(n)]

    def __enter__(self) -> _Burners:
        for p in self.processes:
            p.start()
        time.sleep(0.5)  # let them spin up before the run starts
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        for p in self.processes:
            p.join(timeout=5.0)
            if p.is_alive():
                p.kill()


def _flatten(value: object, prefix: str = "") -> dict[str, object]:
    """Every leaf of a JSON value by its path, for a count and a readable difference."""
    if isinstance(value, dict):
        return {k: v for key, item in value.items() for k, v in _flatten(item, f"{prefix}.{key}").items()}
    if isinstance(value, list):
        return {k: v for i, item in enumerate(value) for k, v in _flatten(item, f"{prefix}[{i}]").items()}
    return {prefix: value}


def _values(config: RunConfig) -> dict[str, object]:
    result = run(config)
    assert result.outcome in ("completed", "fell"), result.message  # a walk, not an error
    assert not result.wall_clock_bounded and result.capped_cycles == 0
    return _flatten(json.loads(json.dumps(without_timings(result.to_dict()))))


@pytest.mark.slow
@pytest.mark.parametrize("method", ["on", "off", "constant", "nishiwaki"])
def test_a_run_beside_busy_processes_equals_the_run_alone_but_for_timings(method):
    config = RunConfig(load_scenario(SCENARIO), method, max_steps=STEPS)
    alone = _values(config)
    with _Burners():
        busy = _values(config)
    differ = sorted(k for k in alone.keys() | busy.keys() if alone.get(k) != busy.get(k))
    assert not differ, f"{len(differ)} of {len(alone)} values differ: {differ[:10]}"
    assert len(alone) > 100  # the comparison saw the whole result (margins, errors, cycles, config)
    assert not any(k.lstrip(".").split(".")[0].split("[")[0] in TIMING_FIELDS for k in alone)


def test_without_timings_drops_exactly_the_timings():
    data = {
        "outcome": "completed",
        "wall_time": 1.0,
        "planning_time": {"median": 0.1},
        "versions": {"python": "3"},
        "extra": {
            "ticks": 5,
            "tick_sections": {"control": 1.0},
            "recording_close_time": 0.2,
            "torso_height_cycles": [{"t": 0.0, "status": "ftol_reached", "optimize_time": 0.01}],
        },
    }
    assert without_timings(data) == {
        "outcome": "completed",
        "extra": {"ticks": 5, "torso_height_cycles": [{"t": 0.0, "status": "ftol_reached"}]},
    }
