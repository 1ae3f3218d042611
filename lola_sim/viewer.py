"""``lola-sim view``: a scenario walked in closed loop inside MuJoCo's interactive viewer (needs a display).

The loop (:func:`walk_live`) is :func:`lola_sim.simulation.run` itself, through its ``on_tick`` hook: the
viewer's callback syncs the window and paces the run to real time.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from planners.errors import LolaSimError

from .scenario import Scenario

#: What ``lola-sim view`` prints (exit status 2) when there is no display.
NO_DISPLAY_MESSAGE = (
    "lola-sim view needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set. Headless, use "
    "`lola-sim render SCENARIO --out walk.gif` for pictures of the walk, or "
    "`lola-sim run SCENARIO --record run.rrd` and open the Rerun recording (`rerun run.rrd`) where there is "
    "a display."
)
SYNC_PERIOD = 1.0 / 60.0
"""Simulated time between two viewer syncs [s] (60 Hz)."""


class NoDisplay(LolaSimError):
    """The interactive viewer was asked for where there is no display."""

    def __init__(self) -> None:
        super().__init__(NO_DISPLAY_MESSAGE)


def has_display() -> bool:
    """Whether an X11 or Wayland display is configured for this process."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def walk_live(
    scenario: Scenario,
    on_tick: Callable[[object, object], bool],
    method: str = "on",
    max_steps: int | None = None,
) -> tuple[str, str]:
    """Plan and walk ``scenario`` in closed loop, calling ``on_tick(mj_model, mj_data)`` after every tick.

    This is :func:`lola_sim.simulation.run` with its ``on_tick`` hook and no recording.

    Args:
        scenario: the walk.
        on_tick: called after each 1 ms tick; return ``False`` to stop (outcome ``interrupted``).
        method: torso-height method.
        max_steps: walk only the first N commanded steps; ``None``: all.

    Returns:
        (outcome, message): ``completed``, ``fell``, ``plan_failed`` or ``interrupted``, and why.

    Raises:
        UnknownMethod: no such torso-height method.
        LolaSimError: the scene or the closed loop cannot be built (a planning error is the outcome).
    """
    from .simulation import RunConfig, run

    result = run(RunConfig(scenario=scenario, torso_height=method, max_steps=max_steps, on_tick=on_tick))
    return result.outcome, result.message


def view(scenario: Scenario, method: str = "on", max_steps: int | None = None, speed: float = 1.0) -> str:
    """Open the interactive viewer and walk ``scenario`` in it at ``speed`` x real time; returns the outcome.

    The window stays open after the walk until it is closed.

    Raises:
        NoDisplay: no DISPLAY / WAYLAND_DISPLAY (checked before any GL library is touched).
        UnknownMethod, LolaSimError: as :func:`walk_live`.
    """
    if not has_display():
        raise NoDisplay()
    import mujoco.viewer

    state: dict[str, object] = {"handle": None, "wall0": None, "next_sync": 0.0}

    def on_tick(model, data) -> bool:
        if state["handle"] is None:
            state["handle"] = mujoco.viewer.launch_passive(model, data)
            state["wall0"] = time.perf_counter() - data.time / speed
        handle = state["handle"]
        if not handle.is_running():
            return False
        if data.time >= state["next_sync"]:
            state["next_sync"] = data.time + SYNC_PERIOD
            handle.sync()
            lag = data.time / speed - (time.perf_counter() - state["wall0"])
            if lag > 0.0:
                time.sleep(lag)
        return True

    outcome, message = walk_live(scenario, on_tick, method, max_steps)
    print(f"{scenario.name} x {method}: {outcome}: {message} (close the window to quit)")
    handle = state["handle"]
    if handle is not None:
        while handle.is_running():
            handle.sync()
            time.sleep(0.05)
        handle.close()
    return outcome
