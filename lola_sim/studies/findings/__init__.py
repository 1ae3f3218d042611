"""The paper's findings measured on lola-sim: ankle margins, 2-D vs 3-D knee, fast-walk cost, dt_exp, budget.

One module per finding: :mod:`.ankle` (a), :mod:`.knee` (b), :mod:`.fast_walk` (c), :mod:`.optimizer` (d and
the torso-optimization budget); :mod:`.report` prints them (``python -m lola_sim.studies.findings``). Each
function runs what it needs (closed-loop runs via :func:`lola_sim.simulation.runner.run`, or the planner alone
via
:func:`lola_sim.simulation.planner_only.plan_walk` and :func:`planners.evaluation.evaluate_pattern`) and
returns numbers in a frozen dataclass. Windows come from the planned steps (:func:`step_window`): "stepping
up/down" are the steps whose swing foot lands more than :data:`LEVEL` higher/lower.
"""

from __future__ import annotations

from collections.abc import Sequence

from lola_sim.simulation.planner_only import PlannedWalk
from planners.errors import LolaSimError
from planners.pattern import Step

LEVEL = 0.02
"""|Height change| of a step above which it counts as stepping up or down [m]."""


def planned_steps(walk: PlannedWalk) -> list[Step]:
    """The step each planning cycle of ``walk`` executed (the first of its horizon), in order."""
    return [p.steps[0] for p in walk.patterns]


class FindingError(LolaSimError):
    """A finding that cannot be measured on the scenario it was given (no step that way, a run that ended
    before the window): the message says which finding and why."""


def step_window(steps: Sequence[Step], sign: float) -> tuple[float, float, list[Step]]:
    """[start, end] [s] of the steps going up (``sign`` > 0) or down, and those steps.

    Raises:
        FindingError: no step goes that way by more than :data:`LEVEL`.
    """
    chosen = [s for s in steps if sign * s.height_change > LEVEL]
    if not chosen:
        raise FindingError(f"findings: no step goes {'up' if sign > 0 else 'down'} by more than {LEVEL} m")
    return chosen[0].t_start, chosen[-1].t_end, chosen
