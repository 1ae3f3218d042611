"""The torso-height strategy interface (planning-cycle stage 4) and the registry of strategies by name."""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, Protocol, TypeVar, cast, get_type_hints

import numpy as np

from ..errors import ConfigError, UnknownMethod
from ..pattern import PlannedState, Step, TorsoHeightPlan, Trajectory
from ..polynomial import quintic_hermite
from ..robot import RobotDescription


@dataclass(frozen=True)
class TorsoHeightContext:
    """What every strategy may use to plan z_b(t) over the horizon [t_start, t_end]."""

    robot: RobotDescription
    steps: tuple[Step, ...]
    """The horizon's steps (stage 1), ``steps[0]`` starting at ``initial.t``."""
    foot_position: Mapping[str, Trajectory]
    """Sole points in world [m] (stage 2)."""
    foot_pitch: Mapping[str, Trajectory]
    """The paper's phi [rad] (stage 2)."""
    toe_angle: Mapping[str, Trajectory]
    """The paper's phi_toe [rad] (stage 2)."""
    horizontal_estimate: Trajectory
    """(x_b, y_b)(t) [m] from the three-mass model run with the estimated height z_b,est (paper)."""
    initial: PlannedState
    """r_b state at the start of the horizon; z_b must join it C2-smoothly (position, velocity, accel)."""
    nominal_height: float
    """Torso height above the mean foot height the robot walks at on flat ground [m] (z_b,est)."""
    foot_yaw: Mapping[str, Trajectory] | None = None
    """Foot heading [rad] per side (stage 2); ``None``: the 2-D model takes it from the steps' footholds."""
    torso_yaw: Trajectory | None = None
    """Upper-body heading [rad]; ``None``: the 2-D model uses the mean heading of the two feet."""
    real_time: bool = False
    """Real-time mode (``PlannerConfig.real_time``): a strategy with a wall-clock cap (its config's
    ``max_time``) stops its search there as well as at its evaluation budget, and says so in its
    ``status`` diagnostic. ``False`` (default): only counted budgets (iterations, evaluations) stop a search,
    so the plan does not depend on the machine's speed or load."""

    @property
    def t_start(self) -> float:
        return self.steps[0].t_start

    @property
    def t_end(self) -> float:
        return self.steps[-1].t_end


def mean_foothold_heights(steps: Sequence[Step]) -> np.ndarray:
    """Per step, the mean height of the two footholds the robot stands on at the step's end [m]."""
    return np.array([0.5 * (s.start[s.stance_side].position[2] + s.target.position[2]) for s in steps])


def nominal_height_quintic(steps: Sequence[Step], initial: PlannedState, height: float) -> Trajectory:
    """z_b,est(t) of the paper: C2 quintics from ``initial``'s height to ``height`` [m] above the mean
    foothold height at each step's end, at rest there.

    The generator runs the three-mass model with it to get x_b for the 2-D model; ``constant`` walks it.
    """
    knots = np.array([steps[0].t_start] + [s.t_end for s in steps])
    zero = np.zeros(len(steps))
    return quintic_hermite(
        knots,
        np.r_[initial.position[2], height + mean_foothold_heights(steps)],
        np.r_[initial.velocity[2], zero],
        np.r_[initial.acceleration[2], zero],
    )


class TorsoHeightStrategy(Protocol):
    """Plans z_b(t); one implementation per method name (``constant``, ``off``, ``nishiwaki``, ``on``)."""

    name: str

    def plan(self, context: TorsoHeightContext) -> TorsoHeightPlan:
        """Return z_b over ``[context.t_start, context.t_end]``, C2-joined to ``context.initial``.

        Raises:
            InfeasibleStep: no torso height keeps the step reachable (with the step and the time).
        """
        ...


_REGISTRY: dict[str, Callable[..., TorsoHeightStrategy]] = {}

#: The shipped strategies: name -> module of this package that registers it when imported. A run imports
#: only its own method's module (``off`` and ``nishiwaki`` need SciPy's optimizers, ``on`` NLopt).
BUILT_IN = {"constant": "constant", "on": "on", "off": "off", "nishiwaki": "nishiwaki"}


def register_strategy(name: str, factory: Callable[..., TorsoHeightStrategy]) -> None:
    """Make a strategy available under ``name`` (called at import by each strategy module)."""
    _REGISTRY[name] = factory


def available_strategies() -> tuple[str, ...]:
    """Names of the shipped and the registered torso-height strategies, sorted (imports none of them)."""
    return tuple(sorted({*BUILT_IN, *_REGISTRY}))


def make_strategy(name: str, **options: object) -> TorsoHeightStrategy:
    """Instantiate the strategy registered under ``name`` with its options (a shipped strategy's module is
    imported on first use).

    Raises:
        UnknownMethod: ``name`` is not registered; the message lists the available names.
    """
    if name not in _REGISTRY and name in BUILT_IN:
        importlib.import_module(f"{__package__}.{BUILT_IN[name]}")
    if name not in _REGISTRY:
        raise UnknownMethod(name, available_strategies())
    return _REGISTRY[name](**options)


_Config = TypeVar("_Config")


def config_from_options(config_type: type[_Config], options: Mapping[str, object], method: str) -> _Config:
    """Build a strategy's frozen config dataclass from ``make_strategy`` options (field name -> value).

    Values are checked against the field's type: a bool, int or float field takes a value of that type (an
    int for a float field), or a string that parses as one (the command line's ``--torso-option``); other
    fields (nested configs) take only a value of their own type, never a string.

    Raises:
        ConfigError: an option that is not a field of ``config_type`` (the message lists the fields), or a
            value of the wrong type (the message names the type allowed); and what the config itself
            raises for a value out of range.
    """
    hints = get_type_hints(config_type)
    names = [f.name for f in fields(cast(Any, config_type))]
    values = {}
    for key, value in options.items():
        if key not in names:
            raise ConfigError(f"torso method '{method}'", key, "unknown option", ", ".join(names))
        values[key] = _typed(hints[key], value, f"torso method '{method}'", key)
    return config_type(**values)


_KIND = {bool: "true or false", int: "an integer", float: "a finite number"}


def _typed(field_type: object, value: object, config: str, key: str) -> object:
    """``value`` as ``field_type`` (see :func:`config_from_options`)."""
    if field_type in (bool, int, float):
        if isinstance(value, str):
            text = value.strip()
            if field_type is bool and text.lower() in ("true", "false"):
                return text.lower() == "true"
            try:
                value = int(text) if field_type is int else float(text)
            except ValueError:
                raise ConfigError(config, key, f"got {text!r}", _KIND[field_type]) from None
            if field_type is bool or not math.isfinite(value):
                raise ConfigError(config, key, f"got {text!r}", _KIND[field_type])
            return value
        ok = (
            isinstance(value, bool)
            if field_type is bool
            else not isinstance(value, bool)
            and (isinstance(value, int) or (field_type is float and isinstance(value, float)))
        )
        if not ok:
            raise ConfigError(config, key, f"got {value!r}", _KIND[field_type])
        number = cast(float, value)  # a bool, or an int or float that is no bool (checked above)
        if not math.isfinite(number):
            raise ConfigError(config, key, f"got {value!r}", _KIND[field_type])
        return float(number) if field_type is float else value
    if isinstance(field_type, type) and not isinstance(value, field_type):
        raise ConfigError(config, key, f"got {value!r}", f"a {field_type.__name__} (not settable as text)")
    return value
