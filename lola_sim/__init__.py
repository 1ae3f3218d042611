"""The simulated world of lola-sim: scenes, the 1 kHz feedback controller, runs, recordings, benchmarks."""

from typing import TYPE_CHECKING as _TYPE_CHECKING

from lola_sim import gl_backend as _gl_backend
from planners.lazy import lazy_exports as _lazy_exports  # the standard library only: mujoco not yet

# dm_control and mujoco choose their OpenGL backend when first imported. Without a display, pick the
# headless EGL backend here, once, before any submodule imports them (an explicit MUJOCO_GL always wins).
_gl_backend.default_headless()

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
