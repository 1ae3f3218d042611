"""``lola-sim view``: a scenario walked in closed loop inside MuJoCo's interactive viewer (needs a display).

The loop (:func:`walk_live`) is the one :func:`lola_sim.simulation.run` runs, built from the same public
pieces (scene, ``stand_at``, ``PatternGenerator``, ``ClosedLoop``), with a per-tick callback instead of
the metrics and the recording; the viewer's callback syncs the window and paces the run to real time.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

from planners.errors import LolaSimError, UnknownMethod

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
    from planners.torso import available_strategies

    if method not in available_strategies():
        raise UnknownMethod(method, available_strategies())
    from planners.generator import PatternGenerator, PlannerConfig
    from planners.robot import describe_robot

    from .closed_loop import ClosedLoop, stand_at
    from .reference import sample_pattern
    from .scene import build_scene

    robot = describe_robot()
    scene = build_scene(scenario.terrain)
    loop = ClosedLoop(scene, robot)
    ground = float(scenario.terrain.height_at(scenario.start[0], scenario.start[1]))
    qpos, feet = stand_at(scene.model, robot, scenario.start, ground)
    commands = scenario.steps if max_steps is None else scenario.steps[:max_steps]
    try:
        generator = PatternGenerator(
            robot,
            scenario.terrain,
            commands,
            feet,
            scenario.first_swing,
            PlannerConfig(torso_height=method),
            settle_time=scenario.settle_time,
        )
        pattern = generator.first_pattern()
    except LolaSimError as exc:  # as in simulation.run: any planner error is the outcome
        return "plan_failed", f"first planning cycle: {exc}"
    loop.reset(qpos, feet, sample_pattern(pattern, 0.0))
    dt = loop.controller.config.dt
    for _ in range(math.floor(generator.t_final / dt + 1e-9)):
        t = loop.time
        if t >= pattern.t_replan - 0.5 * dt:
            try:
                pattern = generator.next_pattern(pattern)
            except LolaSimError as exc:
                return "plan_failed", f"planning cycle at t={t:.3f} s: {exc}"
            loop.controller.set_reference(sample_pattern(pattern, t))
        loop.step()
        if not on_tick(loop.model, loop.data):
            return "interrupted", f"stopped at t={loop.time:.3f} s"
        why = loop.fallen()
        if why is not None:
            return "fell", why
    return "completed", f"walked to t={loop.time:.3f} s without falling"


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
