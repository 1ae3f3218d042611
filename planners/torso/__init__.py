"""Torso height z_b(t): the strategies of planning-cycle stage 4 behind one interface."""

from .base import (
    TorsoHeightContext as TorsoHeightContext,
    TorsoHeightStrategy as TorsoHeightStrategy,
    available_strategies as available_strategies,
    make_strategy as make_strategy,
    register_strategy as register_strategy,
)
