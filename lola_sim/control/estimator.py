"""State estimation from the simulated sensors: IMU tilt, leg odometry, measured CoM and ZMP, in world."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from lola_sim.control.leg_odometry import LegOdometry, Vec3
from lola_sim.control.measured_zmp import zmp_of_foot_wrenches
from lola_sim.control.sensors import SensorFrame
from lola_sim.world.model import JointTable, as_block
from planners.errors import ConfigError, ModelError, UsageError
from planners.robot import SIDES, RobotDescription, free_flyer_joint
from planners.validate import check_fields

#: The base velocity [m/s] the odometry coasts with on the first update after a reset.
_AT_REST: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class EstimatorConfig:
    """Contact detection and filtering of the leg odometry."""

    contact_on_force: float = 60.0
    """A foot enters contact when its vertical ground reaction force rises above this [N]."""
    contact_off_force: float = 25.0
    """A foot leaves contact when its vertical force falls below this [N] (hysteresis)."""
    zmp_min_force: float = 5.0
    """Feet with less vertical force are left out of the measured ZMP [N]."""
    velocity_cutoff: float = 40.0
    """Cut-off frequency of the first-order low-pass on the differentiated base and CoM positions [Hz]."""
    dt: float = 0.001
    """Tick of the estimator [s]."""

    def __post_init__(self) -> None:
        check_fields(self, {f.name: (0.0, None) for f in dataclasses.fields(self)} | {"dt": (1e-4, 0.01)})
        if not 0.0 < self.contact_off_force < self.contact_on_force:
            raise ConfigError(
                "EstimatorConfig",
                "contact_off_force",
                f"{self.contact_off_force} N with contact_on_force {self.contact_on_force} N",
                "0 < contact_off_force < contact_on_force",
            )
        if self.velocity_cutoff <= 0.0 or self.dt <= 0.0:
            raise ConfigError("EstimatorConfig", "velocity_cutoff, dt", "not positive", "> 0 Hz and > 0 s")


class EstimatedState(NamedTuple):
    """The robot state as the controller sees it; everything in world axes [m, rad, N].

    A NamedTuple (immutable, built every tick at less than half the cost of a frozen dataclass)."""

    t: float
    q: np.ndarray
    """Estimated Pinocchio configuration (base position, quaternion x y z w, 24 joint angles)."""
    base_position: np.ndarray
    """Floating-base (upper body) origin [m]."""
    base_rotation: np.ndarray
    """world_R_base (3, 3)."""
    base_velocity: np.ndarray
    """Filtered linear velocity of the base origin [m/s]."""
    angular_velocity: np.ndarray
    """Angular velocity of the upper body [rad/s]."""
    tilt: np.ndarray
    """(roll, pitch) of the upper body [rad] (Z-Y-X Euler angles)."""
    tilt_rate: np.ndarray
    """(roll, pitch) rates [rad/s]: the angular velocity in the heading frame."""
    com: np.ndarray
    """Whole-body centre of mass [m] (Pinocchio, full model)."""
    com_velocity: np.ndarray
    """Filtered CoM velocity [m/s]."""
    zmp: np.ndarray
    """Measured ZMP (x, y, z) from the two foot wrenches [m]; NaN without ground contact."""
    contact: Mapping[str, bool]
    """Per side: is the foot in contact (vertical force with hysteresis)."""
    foot_position: Mapping[str, np.ndarray]
    """Sole points [m]."""
    foot_rotation: Mapping[str, np.ndarray]
    """world_R_sole (3, 3)."""
    foot_force: Mapping[str, np.ndarray]
    """Ground reaction force on each foot, world-aligned [N]."""
    foot_torque: Mapping[str, np.ndarray]
    """Ground reaction torque about each sole point, world-aligned [N m]."""


class StateEstimator:
    """Base orientation from the IMU, base position by leg odometry from the stance feet, CoM and ZMP.

    The base position and the contact flags come from a :class:`~lola_sim.control.leg_odometry.LegOdometry`;
    its rolling points relative to the base (world axes) are from Pinocchio's forward kinematics at the
    encoder angles and the IMU orientation, with the base at the origin.
    """

    def __init__(
        self,
        robot: RobotDescription,
        joints: JointTable,
        config: EstimatorConfig = EstimatorConfig(),
        model: pin.Model | None = None,
    ):
        """Set up the kinematics of ``robot`` (its own ``pin.Data``).

        Args:
            robot: the robot description (model file, foot geometry).
            joints: the joint-index table.
            config: contact detection and filters.
            model: the Pinocchio model of ``robot.model_path`` when the caller has one already (read only:
                sharing the IK's keeps one model in the caches); ``None``: load it.

        Raises:
            ModelError: the model file is missing, or it has not exactly one free-flyer joint.
            ModelError: the IMU site is not on the floating-base body.
        """
        self.robot, self.config = robot, config
        self._model = robot.pinocchio_model() if model is None else model
        self._data = self._model.createData()
        self._pin_q = as_block(joints.pin_q)  # where the encoder angles go in q
        self._sole = {s: self._model.getFrameId(f"{s}_sole") for s in SIDES}
        self._odometry = LegOdometry(
            robot.heel_length, robot.toe_axis_x, config.contact_on_force, config.contact_off_force, config.dt
        )
        imu = self._model.frames[self._model.getFrameId("imu")]
        if imu.parentJoint != free_flyer_joint(self._model, robot.model_path):
            raise ModelError(
                str(robot.model_path),
                "",
                "",
                problem="the IMU site must sit on the floating-base body (upper_body)",
            )
        imu_R_base = imu.placement.rotation.T.copy()
        self._imu_R_base = None if np.allclose(imu_R_base, np.eye(3), atol=1e-12) else imu_R_base
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * config.velocity_cutoff * config.dt)
        self._q = robot.stand_configuration.copy()
        self._q[:3] = 0.0  # forward kinematics with the base at the origin; the estimate adds the position
        self._state: EstimatedState | None = None
        # (t, base, base velocity, CoM, CoM velocity) of the last estimate, as floats.
        self._previous: tuple[float, Vec3, Vec3, Vec3, Vec3] | None = None

    @property
    def state(self) -> EstimatedState | None:
        """The last estimate (``None`` before :meth:`reset`)."""
        return self._state

    def reset(self, frame: SensorFrame, foot_position: Mapping[str, np.ndarray]) -> EstimatedState:
        """Start the odometry with both feet in contact at known sole positions [m] (the start pose).

        Raises:
            ConfigError: ``foot_position`` lacks a side.
        """
        missing = [s for s in SIDES if s not in foot_position]
        if missing:
            raise ConfigError(
                "StateEstimator.reset", "foot_position", f"lacks {missing}", f"both sides {list(SIDES)}"
            )
        self._odometry.reset(foot_position)
        self._state = self._previous = None
        return self.update(frame)

    def update(self, frame: SensorFrame) -> EstimatedState:
        """Fold in one sensor frame and return the new estimate.

        Raises:
            UsageError: called before :meth:`reset`.
        """
        odometry = self._odometry
        if self._state is None and odometry.needs_reset:
            raise UsageError("StateEstimator.update called before reset")
        model, data, q, cfg = self._model, self._data, self._q, self.config
        if self._imu_R_base is None:  # the IMU frame is the base frame
            rot = frame.imu_rotation
            q[3:7] = pin.Quaternion(rot).coeffs() if frame.imu_quaternion is None else frame.imu_quaternion
        else:
            rot = frame.imu_rotation @ self._imu_R_base
            q[3:7] = pin.Quaternion(rot).coeffs()
        q[self._pin_q] = frame.q
        # One kinematics pass (CoM and frames) with the base at the origin: everything relative to the base.
        cx, cy, cz = pin.centerOfMass(model, data, q, False).tolist()
        heel_x, toe_x = odometry.rolling_x
        points, soles, rotations, force, torque, wrenches, fz = {}, {}, {}, {}, {}, {}, {}
        for s in SIDES:  # scalar math on 3-tuples: cheaper than numpy on (3,) arrays
            sole = pin.updateFramePlacement(model, data, self._sole[s])
            rotations[s] = rotation = sole.rotation
            # position and the sole's x axis as floats from one conversion of the placement
            (ax, _, _, px), (ay, _, _, py), (az, _, _, pz), _ = sole.homogeneous.tolist()
            soles[s] = p = (px, py, pz)
            points[s] = (
                (p[0] + heel_x * ax, p[1] + heel_x * ay, p[2] + heel_x * az),
                (p[0] + toe_x * ax, p[1] + toe_x * ay, p[2] + toe_x * az),
            )
            # rows: force, torque (world axes); .dot is cheaper than @ for small arrays (same numbers)
            wrench = frame.foot_wrench[s].dot(rotation.T)
            force[s], torque[s] = wrench[0], wrench[1]
            wrenches[s] = w = wrench.tolist()  # the same as floats, for the ZMP and the contact logic
            fz[s] = w[0][2]
        prev = self._previous
        bx, by, bz = base = odometry.update(points, soles, fz, _AT_REST if prev is None else prev[2])
        com = (bx + cx, by + cy, bz + cz)
        first, second = SIDES
        (lx, ly, lz), (rx, ry, rz) = soles[first], soles[second]
        feet = {first: (bx + lx, by + ly, bz + lz), second: (bx + rx, by + ry, bz + rz)}
        wx, wy, wz = frame.imu_rotation.dot(frame.imu_gyro).tolist()
        r = rot.tolist()
        yaw = math.atan2(r[1][0], r[0][0])
        c, s_ = math.cos(yaw), math.sin(yaw)
        if prev is None:
            v_base = v_com = (0.0, 0.0, 0.0)
        else:  # first-order low-pass on the differentiated positions
            t_prev, (px, py, pz), (vx, vy, vz), (qx, qy, qz), (ux, uy, uz) = prev
            a = self._alpha
            k = a / max(frame.t - t_prev, cfg.dt)
            keep = 1.0 - a
            v_base = (keep * vx + k * (bx - px), keep * vy + k * (by - py), keep * vz + k * (bz - pz))
            mx, my, mz = com
            v_com = (keep * ux + k * (mx - qx), keep * uy + k * (my - qy), keep * uz + k * (mz - qz))
        self._previous = (frame.t, base, v_base, com, v_com)
        q_out = q.copy()
        q_out[0], q_out[1], q_out[2] = base  # item assignments: cheaper than q_out[:3] = base
        tilt = (math.atan2(r[2][1], r[2][2]), math.asin(max(-1.0, min(1.0, -r[2][0]))))
        # One array holds every vector of the estimate (one allocation per tick); the fields are views of it.
        v = np.array(
            (
                *base,
                *v_base,
                wx,
                wy,
                wz,
                *tilt,
                c * wx + s_ * wy,
                -s_ * wx + c * wy,
                *com,
                *v_com,
                *feet[first],
            )
            + feet[second]
        )
        w_first, w_second = wrenches[first], wrenches[second]
        zmp = zmp_of_foot_wrenches(((feet[first], *w_first), (feet[second], *w_second)), cfg.zmp_min_force)
        self._state = EstimatedState(
            t=frame.t,
            q=q_out,
            base_position=v[0:3],
            base_rotation=rot,
            base_velocity=v[3:6],
            angular_velocity=v[6:9],
            tilt=v[9:11],
            tilt_rate=v[11:13],
            com=v[13:16],
            com_velocity=v[16:19],
            zmp=zmp,
            contact=dict(odometry.contact),
            foot_position={first: v[19:22], second: v[22:25]},
            foot_rotation=rotations,
            foot_force=force,
            foot_torque=torque,
        )
        return self._state
