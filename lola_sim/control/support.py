"""Where the feet really stand against the plan, and the shift of the IK frame that makes the plan hold.

The IK runs in its own copy of the world. A position-controlled robot with its feet flat on the ground
is that IK configuration moved rigidly so that the IK's contact feet coincide with the real ones. If a
foot lands a few millimetres off its planned foothold, replaying the plan unchanged would (i) drag the
feet against each other in double support, (ii) carry the error into every later foothold, and (iii) put
the CoM where the plan wants it relative to the *planned* feet instead of in the world.

So each foot keeps an offset o_i (x, y) [m], its estimated position minus its planned one, taken when it
touches down and held while it stands (heel-off included: the offset rides on the planned motion); after
lift-off the offset decays to zero during the swing. The IK frame is shifted by delta, the vertical-force
weighted mean of the offsets of the contact feet. IK targets are then: each foot at its planned position
plus o_i - delta, the CoM at its planned position minus delta. In the real world this places the contact
feet where they are, the CoM on its planned world position, and the next foothold on its planned world
position, whatever the error of the last one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from lola_sim.control.estimator import EstimatedState
from planners.robot import SIDES


class SupportOffsets:
    """The offsets o_i and the IK-frame shift delta of the module docstring (horizontal only)."""

    def __init__(self, decay_rate: float, dt: float):
        """Start with zero offsets.

        Args:
            decay_rate: how fast a swinging foot's offset returns to zero [1/s].
            dt: tick [s].
        """
        self._keep = math.exp(-decay_rate * dt)
        self.reset()

    def reset(self) -> None:
        self.offset = {s: [0.0, 0.0] for s in SIDES}
        """o_i (x, y) [m] per side."""
        self.shift = [0.0, 0.0]
        """delta (x, y) [m]."""
        self._contact = dict.fromkeys(SIDES, True)

    def update(
        self, state: EstimatedState, planned: Mapping[str, tuple[float, float]], force: Mapping[str, float]
    ) -> None:
        """One tick: touch-downs fix their offsets, swinging feet decay, delta follows the contact feet.

        Args:
            state: the estimate (contact flags, estimated sole positions).
            planned: planned sole point (x, y) [m] per side at this tick.
            force: vertical force [N] per side (weights of delta).
        """
        contact, keep = state.contact, self._keep
        for s in SIDES:
            o = self.offset[s]
            if contact[s]:
                if not self._contact[s]:  # touch-down
                    p = state.foot_position[s]
                    o[0], o[1] = float(p[0]) - planned[s][0], float(p[1]) - planned[s][1]
            else:
                o[0] *= keep
                o[1] *= keep
            self._contact[s] = contact[s]
        self._update_shift(state, force)

    def _update_shift(self, state: EstimatedState, force: Mapping[str, float]) -> None:
        total = sx = sy = 0.0  # delta: the mean offset of the contact feet weighted by max(F_z, 1 N)
        for s in SIDES:
            if state.contact[s]:
                w, o = max(force[s], 1.0), self.offset[s]
                total += w
                sx += w * o[0]
                sy += w * o[1]
        if total == 0.0:
            return  # no support: keep the last shift
        self.shift = [sx / total, sy / total]
