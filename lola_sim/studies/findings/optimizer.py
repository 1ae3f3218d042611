"""Finding (d) and the torso budget: what dt_exp changes in z_b, and what the torso stage costs per cycle."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.world.scenario import load_scenario
from planners.errors import PlanningError

#: Torso-height search statuses of a search its budget stopped (evaluations, candidates; in the real-time
#: mode the wall-clock cap) rather than its tolerances.
_BUDGET_STATUSES = ("maxeval_reached", "max_candidates", "maxtime_reached", "max_time")


@dataclass(frozen=True)
class DtExpDifference:
    """Finding (d): z_b of "on" planned with dt_exp = 12 ms against 1.5 ms (planner only)."""

    max_abs_difference: float
    """max |z_b(12 ms) - z_b(1.5 ms)| over the executed parts of all cycles [m]."""
    t: float
    rms_difference: float
    torso_time: dict
    """{dt [s]: (median, max) torso optimization time per cycle [s]}."""


def dt_exp_difference(
    scenario: str = "podium", dts: tuple[float, float] = (0.012, 0.0015)
) -> DtExpDifference:
    """Finding (d): how much the 2-D model's integration step changes the planned torso height.

    Raises:
        PlanningError: a walk could not be planned to its end.
    """
    sc = load_scenario(scenario)
    walks = [plan_walk(sc, "on", {"dt": dt}) for dt in dts]
    for dt, w in zip(dts, walks, strict=True):
        if w.failure is not None:
            raise PlanningError(f"findings, {scenario}, dt_exp {dt} s: {w.failure}")
    (ta, za), (tb, zb) = (w.executed(lambda p, t: np.asarray(p.torso_point(t))[..., 2]) for w in walks)
    if ta.shape != tb.shape or np.abs(ta - tb).max() > 1e-9:
        raise PlanningError(f"findings, {scenario}: the two dt_exp walks ended at different times")
    diff = za - zb
    k = int(np.argmax(np.abs(diff)))
    times = {
        dt: (float(np.median(w.torso_time)), float(np.max(w.torso_time)))
        for dt, w in zip(dts, walks, strict=True)
    }
    return DtExpDifference(float(abs(diff[k])), float(ta[k]), float(np.sqrt(np.mean(diff**2))), times)


def torso_budget(scenarios: Sequence[str], method: str = "on") -> dict[str, dict[str, float]]:
    """The torso-height stage per planning cycle (planner only, n_steps = 2), every cycle.

    Returns:
        {scenario: {"median", "max": the whole strategy [s]; "optimizer_median", "optimizer_max": SLSQP
        alone [s] ("on" only, else NaN); "cycles"; "capped": cycles stopped by the time cap}}.
    """
    out = {}
    for name in scenarios:
        walk = plan_walk(load_scenario(name), method)
        stage = np.array(walk.torso_time)
        d = [p.torso_height.report for p in walk.patterns]
        opt = np.array([np.nan if x.optimize_time is None else x.optimize_time for x in d], dtype=float)
        out[name] = {
            "median": float(np.median(stage)),
            "max": float(stage.max()),
            "optimizer_median": float(np.median(opt)),
            "optimizer_max": float(np.max(opt)),
            "cycles": float(stage.size),
            "capped": float(sum(x.status in _BUDGET_STATUSES for x in d)),
        }
    return out
