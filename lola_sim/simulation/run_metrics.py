"""Per-tick quantities of a closed-loop run and the result numbers computed from them at the end."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from planners.errors import ConfigError
from planners.evaluation import AT_LIMIT_BAND, joint_limit_margins, joint_velocity_cost, time_at_limit
from planners.robot import RobotDescription

if TYPE_CHECKING:
    from collections.abc import Sequence

    from lola_sim.control.tick import TickLog
    from planners.pattern import Step

#: CoM error [m] (measured minus planned, 3-D) from which a run that fell counts as off its plan
#: (:meth:`RunLog.fall_signs`): about the lateral room of the CoP on the sole (docs/DESIGN_NOTES.md, "Going
#: down: where the CoM leaves the plan").
COM_OFF_PLAN = 0.03

#: How long before the CoM left its plan a joint at a limit still counts as a first sign [s].
FALL_SIGN_LEAD = 0.5


def _stats(values: list[float] | np.ndarray) -> dict[str, float]:
    """{"median", "p99", "max"} [s] of a list of timings (zeros when empty); the 99th percentile tells a
    slow tick from the odd one the operating system or the garbage collector stretched."""
    if len(values) == 0:
        return {"median": 0.0, "p99": 0.0, "max": 0.0}
    ordered = np.sort(np.asarray(values, dtype=float))
    n = len(ordered)
    # np.median's and np.percentile's values (a test holds them to NumPy's), without the masked-array module
    # that both import on their first call (18 ms at a run's end).
    median = ordered[n // 2] if n % 2 else 0.5 * (ordered[n // 2 - 1] + ordered[n // 2])
    return {"median": float(median), "p99": _percentile(ordered, 99.0 / 100.0), "max": float(ordered[-1])}


def _percentile(ordered: np.ndarray, q: float) -> float:
    """np.percentile(values, 100 q) of the sorted ``ordered``: NumPy's default ("linear"), the virtual index
    (n - 1) q, its neighbours clamped to the ends, interpolated from the nearer one."""
    n = len(ordered)
    virtual = (n - 1) * q
    if virtual >= n - 1:
        return float(ordered[-1])
    below = int(np.floor(virtual))
    gamma = virtual - below
    a, b = ordered[below], ordered[below + 1]
    difference = b - a
    return float(b - difference * (1.0 - gamma) if gamma >= 0.5 else a + difference * gamma)


def timing_stats(values: list[float], with_cycles: bool = False) -> dict[str, object]:
    """Median and max of wall-clock times [s]; with ``with_cycles`` also the list itself."""
    out: dict[str, object] = dict(_stats(values))
    if with_cycles:
        out["cycles"] = [float(v) for v in values]
    return out


class RunLog:
    """What the result needs of a run's ticks, one row per tick, taken from the tick's own log at the end
    (:meth:`take`); the result numbers are computed once, in :meth:`result_fields`."""

    def __init__(self, robot: RobotDescription, dt: float, sections: tuple[str, ...]):
        self.robot, self.dt, self.section_names = robot, dt, sections
        n_joints = 0 if robot is None else len(robot.joint_names)
        empty = np.zeros((0, 3))
        self.q, self.q_dot = np.zeros((0, n_joints)), np.zeros((0, n_joints))
        """Joint angles [rad] and rates [rad/s] per tick, (n_ticks, n_joints)."""
        self.com, self.com_planned = empty, empty
        """Measured (ground truth) and planned CoM [m] per tick, (n_ticks, 3)."""
        self.zmp, self.zmp_planned = empty, empty
        """Measured and planned ZMP [m] per tick, (n_ticks, 3) (NaN where no foot is loaded)."""
        self.tick_time, self.ik_residual = np.zeros(0), np.zeros(0)
        """Wall-clock time of each tick [s]; the whole-body IK's residual [m, rad] per tick."""
        self._section_times = np.zeros((0, len(sections)))  # [s], (n_ticks, len(sections))

    def __len__(self) -> int:
        return len(self.q)

    def take(self, log: TickLog) -> None:
        """The rows of a tick's log (copied), replacing what was kept: the run's ticks, at its end."""
        n = log.rows
        self.set_rows(
            q=log.q[:n].copy(),
            q_dot=log.q_dot[:n].copy(),
            com=log.com[:n].copy(),
            com_planned=log.com_planned[:n].copy(),
            zmp=log.zmp[:n].copy(),
            zmp_planned=log.zmp_planned[:n].copy(),
            tick_time=log.tick_time[:n].copy(),
            ik_residual=log.ik_residual[:n].copy(),
        )
        self.set_sections(log.sections[:n])

    def set_rows(
        self,
        *,
        q: np.ndarray,
        q_dot: np.ndarray,
        com: np.ndarray,
        com_planned: np.ndarray,
        zmp: np.ndarray,
        zmp_planned: np.ndarray,
        tick_time: np.ndarray,
        ik_residual: np.ndarray,
    ) -> None:
        """All ticks at once, as arrays with one row per tick (the compiled loop's preallocated log); the
        quantities and units of :meth:`append`. Replaces what was logged before.

        Raises:
            ConfigError: the arrays do not have the same number of rows.
        """
        rows = (q, q_dot, com, com_planned, zmp, zmp_planned, tick_time, ik_residual)
        if len({len(r) for r in rows}) != 1:
            counts = [len(r) for r in rows]
            raise ConfigError("RunLog.set_rows", "rows", f"row counts differ: {counts}", "one count")
        self.q, self.q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
        self.com, self.com_planned = np.asarray(com, dtype=float), np.asarray(com_planned, dtype=float)
        self.zmp, self.zmp_planned = np.asarray(zmp, dtype=float), np.asarray(zmp_planned, dtype=float)
        self.tick_time = np.asarray(tick_time, dtype=float)
        self.ik_residual = np.asarray(ik_residual, dtype=float)

    def set_sections(self, times: np.ndarray) -> None:
        """All ticks' section times [s] at once, (n_ticks, len(section_names)); replaces what was logged.

        Raises:
            ConfigError: not one column per section.
        """
        times = np.array(times, dtype=float)  # a copy: the tick log is reused by the next run
        if times.ndim != 2 or times.shape[1] != len(self.section_names):
            sections = self.section_names
            raise ConfigError(
                "RunLog.set_sections", "times", f"shape {times.shape}", f"a column per {sections}"
            )
        self._section_times = times

    @property
    def sections(self) -> dict[str, list[float]]:
        """The logged times [s] of each tick section, per name in :attr:`section_names`."""
        return {name: self._section_times[:, i].tolist() for i, name in enumerate(self.section_names)}

    def section_stats(self) -> dict[str, dict[str, float]]:
        """Median, 99th percentile and max [s] of each tick section that was logged."""
        times = self._section_times
        return {name: _stats(times[:, i]) for i, name in enumerate(self.section_names) if len(times)}

    def result_fields(self) -> dict[str, Any]:
        """Joint-limit margins and time at limit, joint-velocity cost, CoM/ZMP errors, tick timing.

        The joint measures are those of :mod:`planners.evaluation` on the tick times ``arange(n) * dt``
        (trapezoid weights), so closed-loop and planned numbers come from one implementation.
        """
        names = self.robot.joint_names
        if len(self.q) == 0:
            return {
                "joint_limit_margin": {},
                "time_at_limit": {},
                "joint_velocity_cost": 0.0,
                "com_tracking_error": {"rms": 0.0, "max": 0.0},
                "zmp_tracking_error": {"rms": 0.0, "p99": 0.0, "max": 0.0},
                "controller_tick_time": _stats([]),
            }
        q, q_dot = self.q, self.q_dot
        t = np.arange(len(q)) * self.dt
        limits = self.robot.hardware_limits
        margin = joint_limit_margins(q, limits)
        at_limit = time_at_limit(t, q, limits, AT_LIMIT_BAND)
        com_err = np.linalg.norm(self.com - self.com_planned, axis=1)
        zmp_err = np.linalg.norm(self.zmp[:, :2] - self.zmp_planned[:, :2], axis=1)
        zmp_err = zmp_err[np.isfinite(zmp_err)]
        return {
            "joint_limit_margin": {n: float(v) for n, v in zip(names, margin, strict=True)},
            "time_at_limit": {n: float(v) for n, v in zip(names, at_limit, strict=True)},
            "joint_velocity_cost": joint_velocity_cost(t, q_dot),
            "com_tracking_error": _error_stats(com_err),
            # with its 99th percentile: the largest errors come from the few ticks at landing and lift-off
            # where a foot carries a few newtons and its CoP jumps (stairs_18 on: 1157 mm at 47 N)
            "zmp_tracking_error": _error_stats(zmp_err, with_p99=True),
            "controller_tick_time": _stats(self.tick_time),
        }

    def fall_signs(self, steps: Sequence[Step], fall_time: float) -> dict[str, Any]:
        """What went wrong first in a run that fell at ``fall_time`` [s], from its ticks and planned steps
        (the result's ``extra["fall"]``):

        - ``com_off_plan``: from when the CoM stayed more than :data:`COM_OFF_PLAN` from its plan up to the
          fall (``t`` [s], the error then and at the fall [m], and :func:`step_phase` there); ``None`` when
          it never left it (the fall came at once: a trip, a slip);
        - ``joints_at_limit``: the leg joints within ``AT_LIMIT_BAND`` of a hardware limit from
          :data:`FALL_SIGN_LEAD` before that (or 1 s before the fall) on, each with the first time and
          :func:`step_phase`, in time order;
        - ``at_fall``: :func:`step_phase` at the fall.
        """
        n = len(self.q)
        t = np.arange(n) * self.dt
        out: dict[str, Any] = {
            "com_off_plan_threshold": COM_OFF_PLAN,
            "com_off_plan": None,
            "joints_at_limit": [],
            "at_fall": step_phase(steps, fall_time),
        }
        if n == 0:
            return out
        err = np.linalg.norm(self.com - self.com_planned, axis=1)
        inside = np.flatnonzero(~(err > COM_OFF_PLAN))  # NaN counts as inside
        first = 0 if inside.size == 0 else int(inside[-1]) + 1
        if first < n:
            out["com_off_plan"] = {
                "t": float(t[first]),
                "error": float(err[first]),
                "error_at_fall": float(err[-1]),
                **step_phase(steps, float(t[first])),
            }
            since = max(0.0, float(t[first]) - FALL_SIGN_LEAD)
        else:
            since = max(0.0, fall_time - 1.0)
        limits, names = self.robot.hardware_limits, self.robot.joint_names
        legs = {joint for side in self.robot.leg_joints.values() for joint in side.values()}
        window = t >= since
        signs = []
        for i, name in enumerate(names):
            if name not in legs:
                continue
            q = self.q[window, i]
            near = np.flatnonzero(np.minimum(q - limits.lower[i], limits.upper[i] - q) < AT_LIMIT_BAND)
            if near.size:
                when = float(t[window][near[0]])
                signs.append({"joint": name, "t": when, **step_phase(steps, when)})
        out["joints_at_limit"] = sorted(signs, key=lambda sign: (sign["t"], sign["joint"]))
        return out


def step_phase(steps: Sequence[Step], t: float) -> dict[str, Any]:
    """Where the walk was at ``t`` [s]: the step holding it (index, how many, its height change [m] and
    kind), and the phase: ``double support``, or ``single support on <side>`` while the other foot swings.
    Before the first step: the first; after the last: the last."""
    k = next((i for i, s in enumerate(steps) if t < s.t_end), len(steps) - 1)
    step = steps[k]
    rise = step.height_change
    kind = "level" if abs(rise) < 0.01 else f"{abs(rise):.3f} m {'up' if rise > 0.0 else 'down'}"
    alone = step.t_liftoff <= t < step.t_touchdown
    phase = f"single support on {step.stance_side}" if alone else "double support"
    return {"step": step.index, "steps": len(steps), "height_change": rise, "kind": kind, "phase": phase}


def _error_stats(err: np.ndarray, with_p99: bool = False) -> dict[str, float]:
    """{"rms", "max"} [m] of the per-tick errors ``err``, with ``with_p99`` also their 99th percentile."""
    if err.size == 0:
        return {"rms": float("nan"), **({"p99": float("nan")} if with_p99 else {}), "max": float("nan")}
    p99 = {"p99": _percentile(np.sort(err), 0.99)} if with_p99 else {}
    return {"rms": float(np.sqrt(np.mean(err**2))), **p99, "max": float(np.max(err))}
