"""What a 1 kHz tick hands its recorded quantities to: the recorder's side of the tick, as a protocol, so that
the ticks (layer control) never import the recorder (layer recording); the simulation loop passes one in."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np


class RecordingSink(Protocol):
    """The part of :class:`lola_sim.recording.recorder.Recorder` a tick uses (all times simulated [s])."""

    def due(self, t: float) -> bool:
        """Whether a sample at ``t`` would keep anything (a tick skips gathering its values otherwise)."""
        ...

    def log_tick(self, t: float, **series: np.ndarray | float | Mapping[str, np.ndarray]) -> None:
        """One tick's measured and planned series and body poses (the Python tick)."""
        ...

    def log_ticks(self, t: np.ndarray, **series: np.ndarray) -> None:
        """Many ticks' series at once, a row per time in ``t`` (the compiled tick)."""
        ...

    def log_poses(self, t: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Body poses sampled by the tick at the pose rate (the compiled tick)."""
        ...
