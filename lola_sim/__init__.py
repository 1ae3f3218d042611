"""The simulated world of lola-sim: scenes, the 1 kHz feedback controller, runs, recordings, benchmarks."""

import os as _os

# dm_control and mujoco choose their OpenGL backend when first imported. Without a display, pick the
# headless EGL backend here, once, before any submodule imports them (an explicit MUJOCO_GL always wins).
if "MUJOCO_GL" not in _os.environ and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "egl"

from typing import TYPE_CHECKING as _TYPE_CHECKING

from planners.lazy import lazy_exports as _lazy_exports

# The public names load on first use (PEP 562), so that ``lola-sim --help`` or ``import
# lola_sim.cli.commands`` does not import MuJoCo, Numba and Rerun; ``from lola_sim import run`` imports the
# simulator as before.
_EXPORTS = {
    "RunResult": "result",
    "Scenario": "world.scenario",
    "list_scenarios": "world.scenario",
    "load_scenario": "world.scenario",
    "RunConfig": "simulation.runner",
    "run": "simulation.runner",
}
__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = _lazy_exports(__name__, _EXPORTS, globals())


if _TYPE_CHECKING:
    from lola_sim.result import RunResult as RunResult
    from lola_sim.simulation.runner import RunConfig as RunConfig, run as run
    from lola_sim.world.scenario import (
        Scenario as Scenario,
        list_scenarios as list_scenarios,
        load_scenario as load_scenario,
    )
