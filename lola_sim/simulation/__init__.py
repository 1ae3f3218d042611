"""A run: the simulation loop that drives a tick through a scenario and feeds the recorder and the run log
(``RunConfig``, ``run``), its signal handling, and planning without physics (``planner_only``).

Layer 3 (docs/DESIGN_NOTES.md, "Packages and layers")."""

from typing import TYPE_CHECKING as _TYPE_CHECKING

from planners.lazy import lazy_exports as _lazy_exports

_EXPORTS = {"RunConfig": "runner", "run": "runner"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _lazy_exports(__name__, _EXPORTS, globals())

if _TYPE_CHECKING:
    from lola_sim.simulation.runner import RunConfig as RunConfig, run as run
