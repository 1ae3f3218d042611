"""The result of one run (DESIGN.md "Scenarios, runs and benchmarks"): JSON file and terminal summary.

Timings: the fields in :data:`TIMING_FIELDS` (and, inside ``extra``, those in :data:`TIMING_EXTRA` and the
``optimize_time`` of each torso-height cycle) are wall-clock measurements and differ from run to run. Every
other value is decided by counted budgets only (iterations, evaluations: no wall-clock cap outside the
real-time mode, ``RunConfig.real_time``), so it is bit-identical across repeats and across machine load
(tests/test_determinism.py); :func:`without_timings` removes the timings for such a comparison. In the
real-time mode the torso-height search also stops at a wall-clock cap: the result says so
(``wall_clock_bounded``, ``capped_cycles``) and its values may then depend on the machine's load.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from lola_sim.versions import package_versions
from planners.errors import ConfigError, ReadError
from planners.robots import DEFAULT_ROBOT, leg_joint_names

#: Written into every result file; bump when a field changes meaning.
SCHEMA = "lola-sim/result/1"


class Outcome(StrEnum):
    """How a run ended. The values are the result file's strings, and a member equals its string
    (``Outcome.FELL == "fell"``). Only ``completed`` exits the command line with status 0."""

    COMPLETED = "completed"
    """Walked to the end of the pattern (or ``max_sim_time``) without falling."""
    FELL = "fell"
    """The fall detector fired (``RunResult.fall_time``, the message says which geom or height)."""
    PLAN_FAILED = "plan_failed"
    """A planning cycle raised a ``LolaSimError`` (an infeasible step, the IK out of reach)."""
    INTERRUPTED = "interrupted"
    """SIGINT or SIGTERM, or ``on_tick`` returned ``False``."""
    ERROR = "error"
    """The simulation failed (a MuJoCo error, an unstable simulation) or the run itself raised (a bug, not
    a fall); ``lola-sim bench`` keeps such a run as a row whose message holds the traceback."""


#: The outcomes' strings, in :class:`Outcome` order.
OUTCOMES = tuple(o.value for o in Outcome)

#: Result fields that are wall-clock timings (they differ between repeats of the same run).
TIMING_FIELDS = (
    "wall_time",
    "real_time_factor",
    "planning_time",
    "torso_optimization_time",
    "controller_tick_time",
)

#: Keys of ``RunResult.extra`` that are timings or facts of the process (not of the run's physics).
TIMING_EXTRA = ("tick_sections", "planning_cpu_time", "recording_close_time", "bench")

#: Keys of ``RunResult.extra`` that say how the process ran the run, not what the run did: left out by
#: :func:`without_timings` (the ahead-of-time and the JIT builds of the compiled tick give the same run).
PROCESS_EXTRA = ("tick_build",)

#: Keys of a torso-height cycle's diagnostics (``extra["torso_height_cycles"]``) that are timings.
TIMING_CYCLE_KEYS = ("optimize_time",)

#: Float fields that JSON stores as null when not finite, and that read back as NaN.
_FLOAT_FIELDS = ("sim_time", "wall_time", "real_time_factor", "joint_velocity_cost", "final_position_error")


_NUMBER = (int, float)
#: A result field's annotation (``from __future__ import annotations``: text) -> the JSON types it reads
#: back from, and how a message says so (a bool is no number; the float fields may be null: NaN).
_ANNOTATION_TYPES = {
    "str": ((str,), "a string"),
    "Outcome": ((str,), "a string"),
    "float": ((*_NUMBER, type(None)), "a number or null"),
    "float | None": ((*_NUMBER, type(None)), "a number or null"),
    "int": ((int,), "an integer"),
    "bool": ((bool,), "true or false"),
    "dict": ((dict,), "a JSON object"),
    "list": ((list,), "a JSON array"),
}


def without_timings(result: dict[str, Any]) -> dict[str, Any]:
    """A result's plain data (:meth:`RunResult.to_dict`) without its timings, package versions and how the
    tick was built (:data:`PROCESS_EXTRA`): what must be equal between two runs of one configuration
    outside the real-time mode."""
    out = {k: v for k, v in result.items() if k not in (*TIMING_FIELDS, "versions")}
    extra = {k: v for k, v in out.get("extra", {}).items() if k not in (*TIMING_EXTRA, *PROCESS_EXTRA)}
    if "torso_height_cycles" in extra:
        extra["torso_height_cycles"] = [
            {k: v for k, v in c.items() if k not in TIMING_CYCLE_KEYS} for c in extra["torso_height_cycles"]
        ]
    out["extra"] = extra
    return out


def to_jsonable(value: Any) -> Any:
    """``value`` as plain JSON data: numpy to Python, tuples to lists, NaN and +-inf to ``None``."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable({f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    if value is None or isinstance(value, bool | int | str):
        return value
    return repr(value)


@dataclass
class RunResult:
    """Everything one run measured; the JSON file holds exactly these fields plus ``schema``."""

    scenario: str
    method: str
    """Torso-height strategy name."""
    outcome: Outcome
    """How the run ended (a string of :data:`OUTCOMES` is taken and made an :class:`Outcome`)."""
    message: str
    """Why the run ended (the fall, the planning error, or "walked to the end")."""
    fall_time: float | None
    """Simulated time of the fall [s], ``None`` when the robot did not fall."""
    sim_time: float
    """Simulated time at the end of the run [s]."""
    wall_time: float
    """Timing: wall-clock time of the run [s]."""
    real_time_factor: float
    """Timing: sim_time / wall_time [-]."""
    planning_time: dict
    """Timing: planning cycles, wall clock: ``{"median": s, "max": s, "cycles": [s, ...]}``. With the compiled
    tick a cycle is planned in a thread while the loop walks the previous one (docs/DESIGN_NOTES.md "Planning
    alongside the walk"): on a machine with fewer free cores than two it shares a core with the loop, and its
    wall time grows; ``lola-sim perf`` times the planner alone."""
    torso_optimization_time: dict
    """Timing: the torso-height strategy alone, wall clock, same shape as :attr:`planning_time`."""
    controller_tick_time: dict
    """Timing: the 1 kHz controller, wall clock: ``{"median": s, "max": s}``."""
    joint_limit_margin: dict
    """Per joint: smallest distance to the hardware limit over the run [rad] (negative: beyond it)."""
    time_at_limit: dict
    """Per joint: time within 1 deg of a hardware limit [s]."""
    joint_velocity_cost: float
    """Integral of qdot^T qdot over the run, full model, all joints [rad^2/s]."""
    com_tracking_error: dict
    """Measured against planned CoM: ``{"rms": m, "max": m}``."""
    zmp_tracking_error: dict
    """Measured against planned ZMP: ``{"rms": m, "max": m}``."""
    final_position: list
    """Feet midpoint (x, y) at the end [m]."""
    planned_final_position: list
    """Planned feet midpoint (x, y) at the end of the walk [m]."""
    final_position_error: float
    """|final_position - planned_final_position| [m]."""
    config: dict
    """The resolved configuration of the run (scenario file, method, options, horizon, paths)."""
    wall_clock_bounded: bool = False
    """The run was in real-time mode (``RunConfig.real_time``): the torso-height search also stopped at a
    wall-clock cap, so the values may depend on the machine's load. ``False``: counted budgets only."""
    capped_cycles: int = 0
    """Planning cycles whose torso-height search the wall-clock cap stopped (0 outside the real-time mode)."""
    extra: dict = field(default_factory=dict)
    """Anything else worth keeping (torso-height diagnostics per cycle, ...). Timings in it:
    :data:`TIMING_EXTRA` and each cycle's :data:`TIMING_CYCLE_KEYS`."""
    versions: dict = field(default_factory=package_versions)
    """Python and package versions of the run."""

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ConfigError("RunResult", "outcome", f"got {self.outcome!r}", ", ".join(OUTCOMES))
        self.outcome = Outcome(self.outcome)

    @property
    def completed(self) -> bool:
        return self.outcome == Outcome.COMPLETED

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data (NaN and inf as ``None``), with the :data:`SCHEMA` tag first."""
        return {"schema": SCHEMA, **to_jsonable(self)}

    def to_json(self, path: str | Path) -> None:
        """Write the result as JSON: into a temporary file of this writer's own, then renamed (atomic), so
        a reader never sees half a file and concurrent writers to one path leave one whole file.

        Raises:
            WriteError: the file cannot be written (full disk, no permission); no partial file is left.
        """
        from lola_sim.output_paths import replacing

        text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
        with replacing(path, result=self) as tmp:
            tmp.write_text(text, encoding="utf-8")

    @classmethod
    def from_json(cls, path: str | Path) -> RunResult:
        """Read a file written by :meth:`to_json`; ``null`` floats come back as NaN (``fall_time``: None).

        Raises:
            ReadError: the file is not a result file (not JSON, other schema, fields missing or unknown).
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:  # JSONDecodeError, UnicodeDecodeError, a 5000-digit integer
            raise ReadError(str(path), f"not a readable result file: {exc}") from None
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "result") -> RunResult:
        """The result of :meth:`to_dict`'s data (as JSON gives it back); ``source`` names it in errors.

        Raises:
            ReadError: not a result of this schema (fields missing or unknown, or of another JSON type than
                the schema's: a text where a number goes, a number where a table goes).
        """
        path = source
        if not isinstance(data, dict) or data.get("schema") != SCHEMA:
            raise ReadError(str(path), f"not a result file of schema '{SCHEMA}'")
        data = {k: v for k, v in data.items() if k != "schema"}
        names = {f.name for f in dataclasses.fields(cls)}
        required = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING}  # fmt: skip
        missing, unknown = sorted(required - set(data)), sorted(set(data) - names)
        if missing or unknown:
            raise ReadError(
                str(path), f"result fields missing: {missing or 'none'}; unknown: {unknown or 'none'}"
            )
        for name, value in data.items():
            allowed, what = _FIELD_TYPES[name]
            if (isinstance(value, bool) and bool not in allowed) or not isinstance(value, allowed):
                shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
                raise ReadError(str(path), f"result field '{name}': got {shown} (allowed: {what})")
        for name in _FLOAT_FIELDS:
            data[name] = math.nan if data[name] is None else float(data[name])
        try:
            return cls(**data)
        except ConfigError as exc:  # the outcome is not one of OUTCOMES
            raise ReadError(str(path), f"result {exc}") from None

    def summary(self) -> str:
        """A short Markdown table of the headline numbers, for the terminal."""

        def ms(d: dict) -> str:
            median, top = (d.get(k) if isinstance(d, dict) else None for k in ("median", "max"))
            if median is None or top is None or not (math.isfinite(median) and math.isfinite(top)):
                return "n/a"
            return f"{1e3 * median:.2f} ms / {1e3 * top:.2f} ms"

        def num(v: float | None, unit: str = "", fmt: str = ".3f") -> str:
            return "n/a" if v is None or not math.isfinite(v) else f"{v:{fmt}}{' ' + unit if unit else ''}"

        margins = {k: v for k, v in self.joint_limit_margin.items() if v is not None}
        worst = min(margins, key=lambda k: margins[k]) if margins else None
        leg_joints = leg_joint_names(str(self.config.get("robot", DEFAULT_ROBOT)))
        legs = {k: v for k, v in margins.items() if k in leg_joints}
        worst_leg = min(legs, key=lambda k: legs[k]) if legs else None
        at_limit = sum(v for v in self.time_at_limit.values() if v is not None)
        rows = [
            ("scenario", self.scenario),
            ("torso-height method", self.method),
            ("outcome", self.outcome + (f" at t = {self.fall_time:.3f} s" if self.fall_time is not None
                                        else "")),
            ("message", self.message.replace("|", "/")),
            ("simulated time", num(self.sim_time, "s")),
            ("wall-clock time", num(self.wall_time, "s")),
            ("real-time factor", num(self.real_time_factor, "x", ".1f")),
            ("torso-height budget", f"wall clock (real-time mode), {self.capped_cycles} cycle(s) capped"
             if self.wall_clock_bounded else "counted (deterministic)"),
            ("planning cycle median / max", ms(self.planning_time)),
            *([("planning cycle, CPU of its thread, median / max", ms(self.extra["planning_cpu_time"]))]
              if "planning_cpu_time" in self.extra else []),
            ("torso optimization median / max", ms(self.torso_optimization_time)),
            ("controller tick median / max", ms(self.controller_tick_time)),
            ("smallest joint-limit margin, legs",
             f"{math.degrees(margins[worst_leg]):.1f} deg ({worst_leg})" if worst_leg else "n/a"),
            ("smallest joint-limit margin, all joints",
             f"{math.degrees(margins[worst]):.1f} deg ({worst})" if worst else "n/a"),
            ("time within 1 deg of a limit (all joints)", num(at_limit, "s")),
            ("joint-velocity cost", num(self.joint_velocity_cost, "rad^2/s")),
            ("CoM tracking error rms / max", _rms_max(self.com_tracking_error)),
            ("ZMP tracking error rms / p99 / max", _rms_p99_max(self.zmp_tracking_error)),
            ("final position error", num(self.final_position_error, "m")),
            *([("first signs of the fall", fall_text(self.extra["fall"]))] if "fall" in self.extra else []),
        ]  # fmt: skip
        lines = ["| quantity | value |", "| --- | --- |"]
        lines += [f"| {name} | {value} |" for name, value in rows]
        return "\n".join(lines)


#: Each :class:`RunResult` field -> (JSON types it reads back from, their description): what
#: :meth:`RunResult.from_dict` checks.
_FIELD_TYPES = {f.name: _ANNOTATION_TYPES[str(f.type)] for f in dataclasses.fields(RunResult)}


def fall_text(fall: Mapping[str, Any]) -> str:
    """``extra["fall"]`` (``RunLog.fall_signs``) in one line: when and where the CoM left its plan, the leg
    joints at a limit, the step of the fall; ``n/a`` for one that does not read as such (a row edited or
    written by other code: read back, never a traceback)."""
    try:
        return _fall_text(fall)
    except (AttributeError, KeyError, TypeError, ValueError):
        return "n/a"


def _fall_text(fall: Mapping[str, Any]) -> str:
    def where(sign: Mapping[str, Any]) -> str:
        return f"step {sign['step']} of {sign['steps']} ({sign['kind']}, {sign['phase']})"

    parts = []
    off = fall.get("com_off_plan")
    if off:
        mm = 1e3 * float(fall.get("com_off_plan_threshold", 0.0))
        parts.append(f"CoM {mm:.0f} mm off its plan from t = {off['t']:.2f} s, {where(off)}")
    else:
        parts.append("the CoM on its plan until the fall")
    limits = fall.get("joints_at_limit") or []
    if limits:
        parts.append("at a limit: " + ", ".join(f"{j['joint']} {j['t']:.2f} s" for j in limits[:3]))
    at = fall.get("at_fall")
    if at:
        parts.append(f"fell in {where(at)}")
    return "; ".join(parts).replace("|", "/")


def _rms_p99_max(d: dict) -> str:
    """rms / p99 / max [mm] (rms / max for a result written before the 99th percentile was kept)."""
    return _errors_mm(d, ("rms", "p99", "max") if "p99" in d else ("rms", "max"))


def _errors_mm(d: dict, keys: tuple[str, ...]) -> str:
    """``d``'s errors [m] at ``keys`` in mm, joined by " / "; n/a unless all are finite numbers."""
    numbers = [v for v in (d.get(k) for k in keys) if v is not None and math.isfinite(v)]
    if len(numbers) < len(keys):
        return "n/a"
    return " / ".join(f"{1e3 * v:.1f}" for v in numbers) + " mm"


def _rms_max(d: dict) -> str:
    return _errors_mm(d, ("rms", "max"))
