"""The simulated world of lola-sim: scenes, the 1 kHz feedback controller, runs, recordings, benchmarks."""

import os as _os

# dm_control and mujoco choose their OpenGL backend when first imported. Without a display, pick the
# headless EGL backend here, once, before any submodule imports them (an explicit MUJOCO_GL always wins).
if "MUJOCO_GL" not in _os.environ and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "egl"

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING

# The public names load on first use (PEP 562), so that ``lola-sim --help`` or ``import lola_sim.cli`` does
# not import MuJoCo, Numba and Rerun; ``from lola_sim import run`` imports the simulator as before.
_EXPORTS = {
    "RunResult": "result",
    "Scenario": "scenario",
    "list_scenarios": "scenario",
    "load_scenario": "scenario",
    "RunConfig": "simulation",
    "run": "simulation",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'lola_sim' has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


if _TYPE_CHECKING:
    from .result import RunResult as RunResult
    from .scenario import (
        Scenario as Scenario,
        list_scenarios as list_scenarios,
        load_scenario as load_scenario,
    )
    from .simulation import RunConfig as RunConfig, run as run
