"""The paper's 2-D sagittal leg model (Appendix eqs. 1A-1D, eqs. 2-3): joint angles and torso-height bounds.

Each leg is the triangle hip - knee - ankle with sides l1, l2 and h, in the vertical plane through the hip
along the foot's heading (hip yaw turns the leg into that plane; the rolls are zero in 2-D). Inputs are
r_b = (x_b, y_b, z_b), the sole points r_fi, the foot pitch phi and the toe angle phi_toe. The torso is
upright, so the hip is r_b + Rz(torso yaw) hip_offset and only its height depends on z_b; the rest is
sampled once per cycle (planners/torso/inputs2d.py).

Sign mapping to the MJCF (all pitch joints rotate about +y): with psi = atan2(h_x, h_z) the signed angle
of the hip->ankle line ahead of the downward vertical (h_x > 0: ankle ahead of the hip),

* q0 (``hip_pitch``)   = -gamma_2 - psi            (eq. 1D, the same for both signs of h_x),
* q1 (``knee``)        = pi - alpha                (eq. 1D),
* q2 (``ankle_pitch``) = phi - q0 - q1 = phi + psi - gamma_1;  the paper's q2 (180 deg - gamma_1 + psi,
  a geometric angle for a flat foot) is ours plus pi minus phi.

So hip flexion is negative, knee flexion positive and ankle dorsiflexion negative, as in the MJCF.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InfeasibleStep
from ..pattern import Step, Trajectory
from ..robot import SIDES, JointLimits, RobotDescription
from .base import TorsoHeightContext
from .inputs2d import SagittalInputs, headings, sample_inputs

#: The 2-D model's joints per leg, in the order of the first axis of its joint-angle arrays.
SAGITTAL_JOINTS = ("hip_pitch", "knee", "ankle_pitch")

_EPS = 1e-9


class Model2D:
    """The sagittal 2-D kinematic model of both legs (paper: "Simplified kinematic model", Appendix)."""

    def __init__(self, robot: RobotDescription):
        self.robot = robot
        self.l1 = robot.thigh_length
        self.l2 = robot.shank_length
        self.leg_max = robot.leg_length_max
        self.ankle_height = robot.ankle_height
        self.joint_names = tuple(robot.leg_joint(s, j) for j in SAGITTAL_JOINTS for s in SIDES)
        offsets = np.array([robot.hip_offset[s] for s in SIDES])  # (2, 3) in the upper-body frame
        self._hip_xy = offsets[:, :2]
        self.hip_drop = -float(offsets[0, 2])
        """Hip pitch axis below the torso point r_b with the torso upright [m] (the same for both legs)."""
        self.hardware_lower, self.hardware_upper = self._limit_arrays(robot.hardware_limits)
        self.software_lower, self.software_upper = self._limit_arrays(robot.software_limits)

    def _limit_arrays(self, limits: JointLimits) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits [rad] of the 2-D joints as (3, 2, 1) arrays (joint, leg, -)."""
        idx = np.array([[self.robot.role_index(s, j) for s in SIDES] for j in SAGITTAL_JOINTS])
        return limits.lower[idx][..., None], limits.upper[idx][..., None]

    # -- inputs ----------------------------------------------------------------------------------------
    def sample(
        self,
        t: np.ndarray,
        torso_xy: Trajectory,
        foot_position: Mapping[str, Trajectory],
        foot_pitch: Mapping[str, Trajectory],
        toe_angle: Mapping[str, Trajectory],
        torso_yaw: np.ndarray,
        foot_yaw: Mapping[str, np.ndarray],
    ) -> SagittalInputs:
        """Sample the model's inputs at ``t`` [s] with this robot's hip offsets and ankle height (the
        arguments as in :func:`~planners.torso.inputs2d.sample_inputs`)."""
        return sample_inputs(
            self._hip_xy,
            self.ankle_height,
            t,
            torso_xy,
            foot_position,
            foot_pitch,
            toe_angle,
            torso_yaw,
            foot_yaw,
        )

    def sample_context(self, context: TorsoHeightContext, t: np.ndarray) -> SagittalInputs:
        """Sample the inputs from a :class:`~planners.torso.base.TorsoHeightContext` at ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        foot_yaw, torso_yaw = headings(context, t)
        return self.sample(
            t,
            context.horizontal_estimate,
            context.foot_position,
            context.foot_pitch,
            context.toe_angle,
            torso_yaw,
            foot_yaw,
        )

    def check_reach(self, inputs: SagittalInputs, steps: tuple[Step, ...]) -> None:
        """Raise if a foot lies farther ahead of or behind its hip than the stretched leg reaches.

        Raises:
            InfeasibleStep: with the step and the first time [s] where |h_x| >= l1 + l2.
        """
        bad = np.abs(inputs.h_x) >= self.leg_max
        if not bad.any():
            return
        first = int(np.flatnonzero(bad.any(axis=0))[0])
        leg = int(np.argmax(bad[:, first]))
        t = float(inputs.t[first])
        step = next((s for s in steps if s.t_start <= t <= s.t_end), steps[-1])
        raise InfeasibleStep(
            step.index,
            t,
            f"{SIDES[leg]} foot out of the stretched leg's horizontal reach",
            h_x=float(inputs.h_x[leg, first]),
            leg_length_max=self.leg_max,
        )

    # -- joint angles ----------------------------------------------------------------------------------
    def joint_angles(self, inputs: SagittalInputs, z_b: np.ndarray) -> np.ndarray:
        """Joint angles q0, q1, q2 [rad] of both legs for the torso height ``z_b`` [m] (shape (n,)).

        Returns an array (3, 2, n): joint (:data:`SAGITTAL_JOINTS`), leg (``SIDES``), sample. Where a leg
        cannot reach (h > l1 + l2) it is stretched toward the ankle (q1 = 0), never NaN.
        """
        return self._solve(inputs, z_b, with_slopes=False)[0]

    def joint_angles_and_slopes(
        self, inputs: SagittalInputs, z_b: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (3, 2, n) [rad] and their derivatives d q / d z_b (3, 2, n) [rad/m]."""
        return self._solve(inputs, z_b, with_slopes=True)

    def _solve(self, inputs: SagittalInputs, z_b: np.ndarray, with_slopes: bool):
        solver = JointSolver(self, inputs)
        return solver.angles_and_slopes(z_b) if with_slopes else (solver.angles(z_b), None)

    def solver(self, inputs: SagittalInputs) -> JointSolver:
        """The 2-D IK bound to one cycle's ``inputs``, for many torso heights (the cost of eq. 7)."""
        return JointSolver(self, inputs)

    def as_dict(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """A (3, 2, n) joint-angle array as ``{"left_knee": (n,), ...}`` (the robot's joint names)."""
        leg = self.robot.leg_joint
        return {leg(s, j): q[a, b] for a, j in enumerate(SAGITTAL_JOINTS) for b, s in enumerate(SIDES)}

    @staticmethod
    def joint_velocities(q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Joint velocities [rad/s] by finite differences over the samples (central; one-sided at ends)."""
        return np.gradient(q, t, axis=-1)

    # -- bounds on z_b -----------------------------------------------------------------------------------
    def z_bounds(self, inputs: SagittalInputs, software: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest torso height z_b [m] the legs allow at each sample (eqs. 2-3), shape (n,).

        Both use the hardware limits (the mechanical range; the optimization penalizes leaving the software
        range); with ``software``, z_min uses the software limits (the range eq. (7)'s H_jl leaves free).
        z_max: the stretched leg (q1 = 0, eq. 2), the lower of the two legs (eq. 3). z_min: the ankle
        dorsiflexion limit and the knee flexion limit, the higher of the two legs. Stepping down,
        z_min may exceed z_max (no valid height in the 2-D model); both stay finite. A leg whose ankle is
        beyond dorsiflexion even when stretched gets z_min = its own z_max.
        """
        hip_max, hip_min = self.hip_height_bounds(inputs, software)
        return hip_min.max(axis=0) + self.hip_drop, hip_max.min(axis=0) + self.hip_drop

    def z_bounds_and_software_z_min(
        self, inputs: SagittalInputs
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z_bounds(inputs)`` and ``z_bounds(inputs, software=True)[0]`` [m], each (n,), from one pass over
        both limit sets (the same numbers: every step is elementwise)."""
        knee_upper = np.stack([self.hardware_upper[1], self.software_upper[1]])  # (2 limit sets, 2 legs, 1)
        ankle_lower = np.stack([self.hardware_lower[2], self.software_lower[2]])
        hip_max, hip_min = self._hip_bounds(inputs, knee_upper, ankle_lower)
        z_min = hip_min.max(axis=1) + self.hip_drop
        return z_min[0], hip_max.min(axis=0) + self.hip_drop, z_min[1]

    def z_at_knee(self, inputs: SagittalInputs, knee: float | np.ndarray) -> np.ndarray:
        """Highest torso height z_b [m] at which both legs keep at least ``knee`` [rad] of knee flexion, (n,).

        Eqs. (2)-(3) with the hip-ankle distance of a leg bent by ``knee`` in place of L_max (``knee = 0``
        gives z_max).
        """
        l1, l2, h_x = self.l1, self.l2, inputs.h_x
        reach2 = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(knee)
        hip = inputs.z_ankle + np.sqrt(np.maximum(reach2 - h_x * h_x, 0.0))
        return hip.min(axis=0) + self.hip_drop

    def hip_height_bounds(
        self, inputs: SagittalInputs, software: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per leg (2, n): highest hip height (eq. 2) and lowest one (ankle and knee limits, hardware or
        ``software``) [m]."""
        lower, upper = (
            (self.software_lower, self.software_upper)
            if software
            else (self.hardware_lower, self.hardware_upper)
        )
        return self._hip_bounds(inputs, upper[1], lower[2])

    def _hip_bounds(
        self, inputs: SagittalInputs, knee_upper: np.ndarray, ankle_lower: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`hip_height_bounds` for the knee flexion limits ``knee_upper`` and the ankle dorsiflexion
        limits ``ankle_lower`` [rad], shape (2, 1) (leg) or (m, 2, 1) (m limit sets): the highest hip
        height (2, n) and the lowest one (2, n) or (m, 2, n) [m]."""
        l1, l2, h_x, z_a = self.l1, self.l2, inputs.h_x, inputs.z_ankle
        hip_max = z_a + np.sqrt(np.maximum(self.leg_max**2 - h_x * h_x, 0.0))  # eq. (2) at the hip
        # Knee flexion limit: h >= h_knee, the hip-ankle distance at q1 = upper limit.
        h_knee2 = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(knee_upper)
        knee_min = z_a + np.sqrt(np.maximum(h_knee2 - h_x * h_x, 0.0))
        # Ankle dorsiflexion limit: shank pitch beta = q0 + q1 = phi - q2 <= beta_lim. Put the knee on the
        # limit line above the ankle, the hip at x = 0 at distance l1 above the knee (closed form).
        beta_lim = inputs.foot_pitch - ankle_lower
        k_x = h_x + l2 * np.sin(beta_lim)  # knee ahead of the hip [m]
        reach = l1 * l1 - k_x * k_x
        ankle_min = z_a + l2 * np.cos(beta_lim) + np.sqrt(np.maximum(reach, 0.0))
        # The stretched leg tells which side is feasible: beta decreases as the hip rises.
        psi_top = np.arctan2(h_x, hip_max - z_a)
        beta_top = -psi_top
        top_ok = beta_top <= beta_lim
        # The closed form is the ankle limit only where the 2-D IK reaches that configuration there.
        q = self._ankle_at(inputs, ankle_min)
        on_branch = (reach >= 0.0) & (np.abs(q - ankle_lower) < 1e-6) & (ankle_min <= hip_max)
        ankle_min = np.where(top_ok, np.where(on_branch, ankle_min, -np.inf), hip_max)
        return hip_max, np.maximum(ankle_min, knee_min)

    def _ankle_at(self, inputs: SagittalInputs, hip_z: np.ndarray) -> np.ndarray:
        """Ankle pitch q2 [rad] of each leg (2, n) with the hip at the per-leg heights ``hip_z``."""
        l1, l2 = self.l1, self.l2
        h_z = hip_z - inputs.z_ankle
        h2 = inputs.h_x**2 + h_z**2
        gamma1 = np.arccos(np.clip((h2 + l2 * l2 - l1 * l1) / (2.0 * l2 * np.sqrt(h2)), -1.0, 1.0))  # (1B)
        return inputs.foot_pitch + np.arctan2(inputs.h_x, h_z) - gamma1


class JointSolver:
    """The 2-D IK (Appendix eqs. 1A-1D) of one cycle's inputs, evaluated for many torso heights z_b.

    What does not depend on z_b is made once: h_x^2 and the triangle's constants as arrays of the
    samples' shape (a NumPy operation with an array operand costs about 0.5 us less than one with a Python
    float, and gives the same bits). The slopes fold the formulas' signs into fewer operations with
    identities that hold exactly in floating point (-(a / b) = (-a) / b, -(a - b) = b - a) and skip the
    masks of a leg at or beyond its stretched or folded limit when no sample has one (|cos| < 1 everywhere,
    tested exactly as 1 - cos^2 > 0). Each result is the textbook formula's to the bit
    (tests/test_torso_same_numbers.py), but for the sign of a clipped leg's zero knee slope (-0.0 for 0.0).
    """

    def __init__(self, model: Model2D, inputs: SagittalInputs):
        l1, l2 = model.l1, model.l2
        self.h_x = inputs.h_x
        self.z_ankle = inputs.z_ankle
        self.foot_pitch = inputs.foot_pitch
        self._h_x2 = inputs.h_x * inputs.h_x
        values = (
            l1 * l1 + l2 * l2,  # eq. (1A): cos alpha = (l1^2 + l2^2 - h^2) / (2 l1 l2)
            2.0 * l1 * l2,
            l1 * l1,  # eq. (1C): cos gamma_2 = (l1^2 + h^2 - l2^2) / (2 l1 h)
            l2 * l2,
            2.0 * l1,
            np.pi,
            1.0 / (2.0 * l1),
            l1 * l1 - l2 * l2,
            -1.0,  # the clip of both cosines
            -1.0,
            1.0,
            1.0,
            _EPS,
            _EPS,
            l1 * l2,  # the slopes' denominators: l1 l2 sin alpha, sin gamma_2
            1.0,
        )
        constants = np.empty((len(values), *inputs.h_x.shape))  # one (2, n) array per value
        constants[:] = np.array(values)[:, None, None]
        (
            self._alpha_sum,
            self._alpha_den,
            self._l1_sq,
            self._l2_sq,
            self._two_l1,
            self._pi,
            self._inv_two_l1,
            self._l1_sq_minus_l2_sq,
        ) = constants[:8]
        self._minus_one, self._one, self._eps, self._slope_scale = constants[8:].reshape(
            4, 2, *inputs.h_x.shape
        )
        self._hip_drop = np.full(inputs.t.shape, model.hip_drop)

    def _triangle(self, z_b: np.ndarray):
        """h_z, h^2, h in ``h_pair[0]`` (2, 2, n), the clipped cosines (cos alpha, cos gamma_2) and q
        (3, 2, n) at ``z_b`` (n,)."""
        h_z = np.subtract(z_b, self._hip_drop) - self.z_ankle
        h2 = self._h_x2 + h_z * h_z
        h_pair = np.empty((2, *h2.shape))
        h = np.sqrt(h2, out=h_pair[0])
        cosines = np.empty((2, *h.shape))
        np.divide(np.subtract(self._alpha_sum, h2), self._alpha_den, out=cosines[0])  # eq. (1A)
        np.divide(np.add(self._l1_sq, h2) - self._l2_sq, self._two_l1 * h, out=cosines[1])  # eq. (1C)
        np.maximum(cosines, self._minus_one, out=cosines)
        np.minimum(cosines, self._one, out=cosines)
        alpha, gamma2 = np.arccos(cosines)
        q = np.empty((3, *h.shape))
        np.arctan2(self.h_x, h_z, out=q[0])  # psi
        np.add(gamma2, q[0], out=q[0])
        np.negative(q[0], out=q[0])  # eq. (1D): -gamma_2 - psi, both signs of h_x
        np.subtract(self._pi, alpha, out=q[1])
        np.subtract(self.foot_pitch - q[0], q[1], out=q[2])
        return h_z, h2, h_pair, cosines, q

    def angles(self, z_b: np.ndarray) -> np.ndarray:
        """Joint angles (3, 2, n) [rad] for the torso heights ``z_b`` [m] (:meth:`Model2D.joint_angles`)."""
        return self._triangle(z_b)[4]

    def angles_and_slopes(self, z_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (3, 2, n) [rad] and d q / d z_b (3, 2, n) [rad/m] (zero slope of alpha or gamma_2
        where its cosine is clipped)."""
        h_z, h2, slopes, cosines, q = self._triangle(z_b)
        h = slopes[0]
        sin = np.subtract(self._one, cosines * cosines)  # 1 - cos^2 > 0 exactly where |cos| < 1
        inside = None if np.minimum.reduce(sin, axis=None) > 0.0 else sin > 0.0  # NaN: masks as well
        np.sqrt(np.maximum(sin, self._eps, out=sin), out=sin)  # sin alpha, sin gamma_2
        dh_dz = h_z / h
        # slopes[0]: h / (l1 l2 sin alpha), so that d q1 / d z = -slopes[0] dh/dz (eq. 1A);
        # slopes[1]: -d gamma_2 / d h = (1 / (2 l1) - (l1^2 - l2^2) / (2 l1 h^2)) / sin gamma_2 (eq. 1C).
        np.subtract(self._inv_two_l1, self._l1_sq_minus_l2_sq / (self._two_l1 * h2), out=slopes[1])
        np.divide(slopes, np.multiply(self._slope_scale, sin, out=sin), out=slopes)
        if inside is not None:
            slopes = np.where(inside, slopes, 0.0)
        np.multiply(slopes, dh_dz, out=slopes)
        dq = np.empty_like(q)
        np.add(slopes[1], self.h_x / h2, out=dq[0])
        np.negative(slopes[0], out=dq[1])
        np.subtract(slopes[0], dq[0], out=dq[2])  # -dq0 - dq1
        return q, dq


class Model2DCache:
    """One :class:`Model2D` per robot, built on first use (strategies plan many cycles with one robot).

    Keyed by identity (a RobotDescription holds arrays, so it is not hashable); the stored robot guards
    against an id() reused after garbage collection.
    """

    def __init__(self) -> None:
        self._models: dict[int, tuple[RobotDescription, Model2D]] = {}

    def __call__(self, robot: RobotDescription) -> Model2D:
        cached = self._models.get(id(robot))
        if cached is None or cached[0] is not robot:
            cached = self._models[id(robot)] = (robot, Model2D(robot))
        return cached[1]
