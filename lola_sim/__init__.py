"""The simulated world of lola-sim: scenes, the 1 kHz feedback controller, runs, recordings, benchmarks."""

import os as _os

# dm_control and mujoco choose their OpenGL backend when first imported. Without a display, pick the
# headless EGL backend here, once, before any submodule imports them (an explicit MUJOCO_GL always wins).
if "MUJOCO_GL" not in _os.environ and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "egl"

from .result import RunResult as RunResult
from .scenario import (
    Scenario as Scenario,
    list_scenarios as list_scenarios,
    load_scenario as load_scenario,
)
from .simulation import RunConfig as RunConfig, run as run
