"""Torso-height strategy "constant": a fixed height above the mean foothold height (the usual LIPM practice).

z_b = nominal height (+ ``height_offset``) above the mean height of the two footholds the robot stands on
at each step's end. Over every step z_b runs as a rest-to-rest quintic to that step's value (a constant on
level ground); the first step's quintic starts from ``context.initial`` (z, z_dot, z_ddot), so the plan
joins the previous one C2. After the horizon z_b stays at the last value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..errors import ConfigError
from ..pattern import TorsoHeightPlan
from ..validate import check_fields
from .base import (
    TorsoHeightContext,
    config_from_options,
    mean_foothold_heights,
    nominal_height_quintic,
    register_strategy,
)


@dataclass(frozen=True)
class ConstantConfig:
    """Settings of the "constant" method."""

    height_offset: float = 0.0
    """Added to ``context.nominal_height`` [m] (e.g. to walk lower than the generator's nominal height)."""

    def __post_init__(self) -> None:
        check_fields(self, {"height_offset": (-0.5, 0.5)}, "torso method 'constant' (ConstantConfig)")


class ConstantHeight:
    """z_b at a fixed height above the mean foothold height, blended per step with quintics."""

    name = "constant"

    def __init__(self, config: ConstantConfig | None = None, **options: object):
        """Take a config, or its fields as options (what ``make_strategy("constant", ...)`` passes).

        Raises:
            ConfigError: an unknown option, or both a config and options.
        """
        if config is not None and options:
            raise ConfigError(
                "torso method 'constant'", ", ".join(options), "give a config or options, not both"
            )
        self.config = (
            config if config is not None else config_from_options(ConstantConfig, options, "constant")
        )

    def plan(self, context: TorsoHeightContext) -> TorsoHeightPlan:
        """z_b over the horizon, C2-joined to ``context.initial`` at ``context.t_start``."""
        started = time.perf_counter()
        feet_height = mean_foothold_heights(context.steps)
        height = context.nominal_height + self.config.height_offset
        z_b = nominal_height_quintic(context.steps, context.initial, height)
        targets = height + feet_height
        return TorsoHeightPlan(
            method=self.name,
            z_b=z_b,
            solve_time=time.perf_counter() - started,
            diagnostics={"step_end_heights": targets.tolist(), "mean_foothold_heights": feet_height.tolist()},
        )


register_strategy("constant", ConstantHeight)
