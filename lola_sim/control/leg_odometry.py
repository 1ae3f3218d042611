"""Leg odometry: the base position in world from the feet in contact, each anchored where it rolls."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from planners.errors import UsageError
from planners.robot import SIDES

#: A standing foot's anchor moves from heel edge to toe axis (or back) once the other point is this much
#: lower in world z [m]: flat feet keep their anchor.
_ROLL_HYSTERESIS = 0.002

#: A point or vector [m] as three floats (the estimator's scalar math).
Vec3 = tuple[float, float, float]


class LegOdometry:
    """Contact detection and the base position from the stance feet.

    Each foot in contact keeps an anchor, the world position of the point it rolls about: the middle of
    the heel edge or the toe-joint axis (both on the sole plane, at sole-frame x = :attr:`rolling_x`),
    whichever is lower in world axes (with a small hysteresis). That point stays put while the foot lands
    on its heel, stands flat, and lifts its heel about the toe axis; when the foot rolls over from one to
    the other, the new point is anchored where the old anchor puts it. The base position is the
    vertical-force-weighted mean over the contact feet of ``anchor_i - r_i``, with ``r_i`` the anchored
    point relative to the base origin (world axes). A foot that touches down is anchored where the current
    estimate puts it, so switching stance feet does not make the estimate jump. Without a foot in contact
    the base coasts with the velocity it is given.

    Contact: a foot enters contact when its vertical ground reaction force rises above
    ``contact_on_force`` and leaves it when the force falls below ``contact_off_force`` (hysteresis). The
    feet anchored by :meth:`reset` stay in contact until they have once carried ``contact_on_force`` and
    then unload.
    """

    def __init__(
        self,
        heel_length: float,
        toe_axis_x: float,
        contact_on_force: float,
        contact_off_force: float,
        dt: float,
    ):
        """Set up the rolling points and the contact thresholds (validated by ``EstimatorConfig``).

        Args:
            heel_length: distance from the sole point back to the middle of the heel edge [m].
            toe_axis_x: sole-frame x of the toe-joint axis [m].
            contact_on_force: vertical force above which a foot enters contact [N].
            contact_off_force: vertical force below which a foot leaves contact [N].
            dt: tick [s], the coasting step without a foot in contact.
        """
        self.rolling_x = (-heel_length, toe_axis_x)
        """Sole-frame x [m] of the heel edge and the toe axis, the two points a foot rolls about."""
        self.contact = dict.fromkeys(SIDES, False)
        """Per side: is the foot in contact (vertical force with hysteresis)."""
        self._on_force, self._off_force, self._dt = contact_on_force, contact_off_force, dt
        self._point = dict.fromkeys(SIDES, 0)  # index into rolling_x of each foot's anchored point
        self._anchor: dict[str, Vec3] = {}  # world position [m] of each contact foot's anchored point
        self._loaded = dict.fromkeys(SIDES, False)
        self._reset_soles: dict[str, Vec3] | None = None
        self._base: Vec3 | None = None  # the last base position [m], world

    @property
    def needs_reset(self) -> bool:
        """``True`` until :meth:`reset` (and :meth:`update` would raise)."""
        return self._base is None and self._reset_soles is None

    def reset(self, foot_position: Mapping[str, np.ndarray]) -> None:
        """Start with both feet in contact at known world sole positions [m] (the start pose).

        The next :meth:`update` anchors each foot's heel point where its sole position puts it.
        """
        self._anchor = {}
        self._reset_soles = {s: tuple(np.array(foot_position[s], dtype=float).tolist()) for s in SIDES}
        self.contact = dict.fromkeys(SIDES, True)
        self._loaded = dict.fromkeys(SIDES, False)
        self._base = None

    def update(
        self,
        points: Mapping[str, tuple[Vec3, Vec3]],
        soles: Mapping[str, Vec3],
        fz: Mapping[str, float],
        velocity: Vec3,
    ) -> Vec3:
        """Update the contact flags and anchors; return the base origin's position [m], world.

        Args:
            points: per side, the (heel edge, toe axis) points relative to the base origin, world axes [m].
            soles: per side, the sole point relative to the base origin, world axes [m] (read on the first
                update after :meth:`reset` only).
            fz: per side, the vertical ground reaction force [N].
            velocity: the base velocity [m/s], world, to coast with while no foot is in contact.

        Raises:
            UsageError: called before :meth:`reset`.
        """
        anchor, point, contact, loaded = self._anchor, self._point, self.contact, self._loaded
        first, second = SIDES
        # Written out per component (no generator expressions): this runs every tick.
        base_prev = self._base
        if base_prev is None:  # right after reset: anchors from the known sole positions
            reset_soles = self._reset_soles
            if reset_soles is None:
                raise UsageError("LegOdometry.update called before reset")
            self._point = point = dict.fromkeys(SIDES, 0)
            for s in SIDES:
                anchor[s] = _sub(_add(reset_soles[s], points[s][0]), soles[s])
            self._reset_soles = None
            lx, ly, lz = _sub(anchor[first], points[first][point[first]])
            rx, ry, rz = _sub(anchor[second], points[second][point[second]])
            base_prev = (0.5 * (lx + rx), 0.5 * (ly + ry), 0.5 * (lz + rz))
        for s in SIDES:
            f = fz[s]
            if contact[s]:
                # A foot anchored at reset counts as loaded once it has carried contact_on_force.
                loaded[s] = loaded[s] or f > self._on_force
                if loaded[s] and f < self._off_force:
                    contact[s] = loaded[s] = False
                    del anchor[s]
                    continue
                other = 1 - point[s]
                if points[s][other][2] < points[s][point[s]][2] - _ROLL_HYSTERESIS:  # rolled over
                    anchor[s] = _add(_sub(anchor[s], points[s][point[s]]), points[s][other])
                    point[s] = other
            elif f > self._on_force:
                contact[s] = loaded[s] = True
                point[s] = 0 if points[s][0][2] <= points[s][1][2] else 1
                anchor[s] = _add(base_prev, points[s][point[s]])
        if not anchor:  # no foot on the ground: coast with the given velocity
            bx, by, bz = base_prev
            vx, vy, vz = velocity
            dt = self._dt
            base = (bx + vx * dt, by + vy * dt, bz + vz * dt)
        elif len(anchor) == 1:
            ((s, a),) = anchor.items()
            base = _sub(a, points[s][point[s]])
        else:
            wl, wr = max(fz[first], 1.0), max(fz[second], 1.0)
            lx, ly, lz = _sub(anchor[first], points[first][point[first]])
            rx, ry, rz = _sub(anchor[second], points[second][point[second]])
            total = wl + wr
            base = ((wl * lx + wr * rx) / total, (wl * ly + wr * ry) / total, (wl * lz + wr * rz) / total)
        self._base = base
        return base


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])
