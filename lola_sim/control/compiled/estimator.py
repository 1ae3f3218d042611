"""The compiled state estimator (Numba): ideal sensors from sensordata, IMU tilt, leg odometry, CoM, ZMP."""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np
import pinocchio as pin

from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.compiled.sensor_noise import add_noise, noise_scale
from lola_sim.control.compiled.tree import (
    KinematicTree,
    build_tree,
    center_of_mass,
    forward_kinematics,
    frame_pose,
)
from lola_sim.control.estimator import EstimatorConfig
from lola_sim.control.leg_odometry import _ROLL_HYSTERESIS
from lola_sim.control.sensors import IMU_GYRO, IMU_ORIENTATION, SensorNoise, _sensor_adr
from lola_sim.world.model import JointTable
from planners.errors import ModelError, UsageError
from planners.robot import SIDES, RobotDescription, free_flyer_joint

#: Indices into ``EstimatorArrays.settings``, ``.flags`` and the rows of ``.previous`` (see the fields in
#: lola_sim.control.compiled.estimator).
HEEL_X, TOE_X, ON_FORCE, OFF_FORCE, ZMP_MIN_FORCE, ALPHA, DT = range(7)
HAS_PREVIOUS, RESET_PENDING = range(2)
BASE, V_BASE, COM, V_COM = range(4)


@kernel
def reset(foot_position, reset_soles, contact, loaded, previous, flags) -> None:
    """Start the odometry with both feet in contact at known world sole positions ``foot_position`` (2, 3)
    [m] (``LegOdometry.reset``): the next :func:`estimate` anchors each heel point there, at rest."""
    reset_soles[:, :] = foot_position
    contact[:] = True
    loaded[:] = False
    previous[:, :] = 0.0
    flags[HAS_PREVIOUS] = False
    flags[RESET_PENDING] = True


@kernel
def _read_sensors(d, encoder_adr, imu_adr, wrench_adr, pin_q, frame_q, frame_q_dot, q, R, force, torque):
    """Encoders into ``frame_q``, ``frame_q_dot`` and ``q``; the IMU quaternion into ``q[3:7]`` (x, y, z, w)
    and as world_R_imu into ``R`` (``mju_quat2Mat``); the ground reaction force and torque (minus the
    readings, sole frame) into ``force``, ``torque`` (2, 3). Returns the IMU rate in the IMU frame [rad/s]."""
    for i in range(encoder_adr.shape[1]):
        frame_q[i] = d[encoder_adr[0, i]]
        frame_q_dot[i] = d[encoder_adr[1, i]]
        q[pin_q[i]] = frame_q[i]
    w, x, y, z = d[imu_adr[0]], d[imu_adr[1]], d[imu_adr[2]], d[imu_adr[3]]
    q[3], q[4], q[5], q[6] = x, y, z, w
    R[0, 0], R[0, 1], R[0, 2] = w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z
    for s in range(2):
        for i in range(3):
            force[s, i] = -d[wrench_adr[s, 0, i]]
            torque[s, i] = -d[wrench_adr[s, 1, i]]
    return d[imu_adr[4]], d[imu_adr[5]], d[imu_adr[6]]


@kernel
def _rotate(R, x, y, z):
    """R (3, 3) times the vector (x, y, z), as three floats."""
    return (
        R[0, 0] * x + R[0, 1] * y + R[0, 2] * z,
        R[1, 0] * x + R[1, 1] * y + R[1, 2] * z,
        R[2, 0] * x + R[2, 1] * y + R[2, 2] * z,
    )


@kernel
def _minus(anchor, points, s, p):
    """The base position [m] that side ``s`` anchored at rolling point ``p`` gives, as three floats."""
    return anchor[s, 0] - points[s, p, 0], anchor[s, 1] - points[s, p, 1], anchor[s, 2] - points[s, p, 2]


@kernel
def _odometry(points, sole, force, settings, anchor, point, contact, loaded, previous, flags, reset_soles):
    """``LegOdometry.update``: the contact flags, anchors and rolling points from the points (2, 2, 3) and
    soles (2, 3) relative to the base origin [m] and the forces (2, 3) [N], world; returns the base
    position [m], world (coasting with the last base velocity while no foot is in contact)."""
    if flags[RESET_PENDING]:  # right after reset: anchors from the known sole positions
        for s in range(2):
            point[s] = 0
            for i in range(3):
                anchor[s, i] = reset_soles[s, i] + points[s, 0, i] - sole[s, i]
        flags[RESET_PENDING] = False
        (lx, ly, lz), (rx, ry, rz) = _minus(anchor, points, 0, 0), _minus(anchor, points, 1, 0)
        bx, by, bz = 0.5 * (lx + rx), 0.5 * (ly + ry), 0.5 * (lz + rz)
    else:
        bx, by, bz = previous[BASE, 0], previous[BASE, 1], previous[BASE, 2]
    for s in range(2):
        f = force[s, 2]
        if contact[s]:
            # A foot anchored at reset counts as loaded once it has carried the contact-on force.
            loaded[s] = loaded[s] or f > settings[ON_FORCE]
            if loaded[s] and f < settings[OFF_FORCE]:
                contact[s] = loaded[s] = False
                continue
            now = point[s]
            other = 1 - now
            if points[s, other, 2] < points[s, now, 2] - _ROLL_HYSTERESIS:  # rolled over
                for i in range(3):
                    anchor[s, i] = anchor[s, i] - points[s, now, i] + points[s, other, i]
                point[s] = other
        elif f > settings[ON_FORCE]:
            contact[s] = loaded[s] = True
            point[s] = p = 0 if points[s, 0, 2] <= points[s, 1, 2] else 1
            for i in range(3):
                anchor[s, i] = (bx, by, bz)[i] + points[s, p, i]
    if not contact[0] and not contact[1]:  # no foot on the ground: coast (at rest right after reset)
        dt, v = settings[DT], previous[V_BASE]
        return bx + v[0] * dt, by + v[1] * dt, bz + v[2] * dt
    if contact[0] != contact[1]:
        s = 0 if contact[0] else 1
        return _minus(anchor, points, s, point[s])
    wl, wr = max(force[0, 2], 1.0), max(force[1, 2], 1.0)
    (lx, ly, lz), (rx, ry, rz) = _minus(anchor, points, 0, point[0]), _minus(anchor, points, 1, point[1])
    total = wl + wr
    return (wl * lx + wr * rx) / total, (wl * ly + wr * ry) / total, (wl * lz + wr * rz) / total


@kernel
def estimate(
    sensordata, t, noise,  # MjData.sensordata, MjData.time [s], the tick's standard normals (sensor_noise)
    encoder_adr, imu_adr, wrench_adr, pin_q, settings,  # static EstimatorArrays fields
    parent, axis, q_index, placement_R, placement_p, mass, lever, frame_joint, frame_R, frame_p,  # tree
    oR, op, points,  # work
    anchor, point, contact, loaded, previous_t, previous, flags, reset_soles,  # persistent state
    noise_scale, noise_work,  # the noise's standard deviations and gyro bias (sensor_noise.noise_scale), work
    frame_q, frame_q_dot, q, base, base_rotation, base_velocity, angular_velocity, tilt, tilt_rate,  # out
    com, com_velocity, zmp, contact_out, foot_position, foot_rotation, foot_force, foot_torque,  # out
):  # fmt: skip
    """One tick of ``StateEstimator.update(SensorReader.read(data))`` with the IMU frame = the base frame and
    the sensor noise of one row ``noise`` of ``sensor_noise.draw`` (empty: ideal sensors); the other
    arguments are the fields of
    :class:`~lola_sim.control.compiled.estimator.EstimatorArrays` (the tree without ``v_index``) and
    :class:`~lola_sim.control.compiled.estimator.EstimateArrays`, in order
    (:func:`~lola_sim.control.compiled.estimator.run_estimate` passes them).

    Raises:
        UsageError: called before :func:`reset`.
    """
    if not flags[HAS_PREVIOUS] and not flags[RESET_PENDING]:
        raise UsageError("compiled estimate called before reset")
    R, force, torque, adr = base_rotation, foot_force, foot_torque, (encoder_adr, imu_adr, wrench_adr, pin_q)
    gx, gy, gz = _read_sensors(sensordata, *adr, frame_q, frame_q_dot, q, R, force, torque)
    if noise.shape[0] > 0:  # SensorReader._noisy: no row for ideal sensors
        readings = (frame_q, frame_q_dot, q, pin_q, R, force, torque, gx, gy, gz)
        gx, gy, gz = add_noise(noise, noise_scale, *readings, noise_work)
    wx, wy, wz = _rotate(R, gx, gy, gz)
    # One kinematics pass with the base at the origin: CoM, soles and rolling points relative to the base.
    q[0] = q[1] = q[2] = 0.0
    forward_kinematics(parent, axis, q_index, placement_R, placement_p, q, oR, op)
    center_of_mass(mass, lever, oR, op, com)
    for s in range(2):
        F = foot_rotation[s]
        frame_pose(frame_joint, frame_R, frame_p, oR, op, s, F, foot_position[s])
        for i in range(3):
            points[s, 0, i] = foot_position[s, i] + settings[HEEL_X] * F[i, 0]
            points[s, 1, i] = foot_position[s, i] + settings[TOE_X] * F[i, 0]
        # the wrench in world axes
        force[s, 0], force[s, 1], force[s, 2] = _rotate(F, force[s, 0], force[s, 1], force[s, 2])
        torque[s, 0], torque[s, 1], torque[s, 2] = _rotate(F, torque[s, 0], torque[s, 1], torque[s, 2])
    state = anchor, point, contact, loaded, previous, flags, reset_soles
    b = _odometry(points, foot_position, force, settings, *state)
    for i in range(3):
        base[i] = q[i] = b[i]
        com[i] = b[i] + com[i]
        foot_position[0, i] = b[i] + foot_position[0, i]
        foot_position[1, i] = b[i] + foot_position[1, i]
    angular_velocity[0], angular_velocity[1], angular_velocity[2] = wx, wy, wz
    a = settings[ALPHA]  # first-order low-pass on the differentiated positions (at rest after reset)
    k = a / max(t - previous_t[0], settings[DT]) if flags[HAS_PREVIOUS] else 0.0
    keep = 1.0 - a if flags[HAS_PREVIOUS] else 0.0
    for i in range(3):
        base_velocity[i] = keep * previous[V_BASE, i] + k * (base[i] - previous[BASE, i])
        com_velocity[i] = keep * previous[V_COM, i] + k * (com[i] - previous[COM, i])
    previous_t[0] = t
    previous[BASE], previous[V_BASE], previous[COM], previous[V_COM] = base, base_velocity, com, com_velocity
    flags[HAS_PREVIOUS] = True
    tilt[0], tilt[1] = math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s_ = math.cos(yaw), math.sin(yaw)
    tilt_rate[0], tilt_rate[1] = c * wx + s_ * wy, -s_ * wx + c * wy
    contact_out[:] = contact
    _zmp(foot_position, force, torque, settings[ZMP_MIN_FORCE], zmp)


@kernel
def _zmp(foot_position, foot_force, foot_torque, min_force, out) -> None:
    """``zmp_of_foot_wrenches`` into ``out`` (3,) [m] from the feet with more than ``min_force`` [N] of
    vertical force (sole points [m], forces [N], torques [N m] (2, 3), world); NaN when none."""
    x = y = z = total = sum_fx = sum_fy = 0.0
    for s in range(2):
        px, py, pz = foot_position[s, 0], foot_position[s, 1], foot_position[s, 2]
        fx, fy, fz = foot_force[s, 0], foot_force[s, 1], foot_force[s, 2]
        if fz <= min_force:
            continue
        total, sum_fx, sum_fy, z = total + fz, sum_fx + fx, sum_fy + fy, z + pz * fz
        x += px * fz - pz * fx - foot_torque[s, 1]
        y += py * fz - pz * fy + foot_torque[s, 0]
    if total == 0.0:
        out[:] = np.nan
    else:
        z0 = z / total
        out[0], out[1], out[2] = (x + z0 * sum_fx) / total, (y + z0 * sum_fy) / total, z0


# ---- The estimator's arrays: built from the model and the configuration, reset per run.


class EstimatorArrays(NamedTuple):
    """What :func:`estimate` reads and keeps between ticks (Python side); side first, world axes [m, N]."""

    # Static: sensordata addresses, where the encoders go in q, the settings and the kinematic tree.
    encoder_adr: np.ndarray  # int64 (2, n): joint angles (row 0) and rates (row 1), joint-table order
    imu_adr: np.ndarray  # int64 (7,): the IMU quaternion (w, x, y, z), then the gyro (x, y, z)
    wrench_adr: np.ndarray  # int64 (2, 2, 3): per side the force, torque sensors' x, y, z (sole frame)
    pin_q: np.ndarray  # int64 (n,): index in the Pinocchio configuration of each encoder angle
    # (7,): sole-frame x of the heel edge and toe axis [m], contact on and off forces [N], the ZMP's
    # minimum vertical force [N], the velocity low-pass gain, the tick [s] (HEEL_X, ..., DT)
    settings: np.ndarray
    tree: KinematicTree  # the Pinocchio model with the frames (left_sole, right_sole)
    # Work arrays, overwritten every tick.
    oR: np.ndarray  # (nj, 3, 3): joint rotations
    op: np.ndarray  # (nj, 3): joint origins relative to the base origin [m]
    points: np.ndarray  # (2, 2, 3): heel-edge and toe-axis points relative to the base origin [m]
    # Persistent state (LegOdometry and the velocity filters).
    anchor: np.ndarray  # (2, 3): world position [m] of each contact foot's anchored point
    point: np.ndarray  # int64 (2,): the anchored rolling point, 0 heel edge, 1 toe axis
    contact: np.ndarray  # bool (2,): is the foot in contact (vertical force with hysteresis)
    loaded: np.ndarray  # bool (2,): has the foot carried ON_FORCE since contact began (or the reset)
    previous_t: np.ndarray  # (1,): time of the last estimate [s]
    previous: np.ndarray  # (4, 3): rows BASE [m], V_BASE [m/s], COM [m], V_COM [m/s] of the last estimate
    flags: np.ndarray  # bool (2,): HAS_PREVIOUS (the filters run), RESET_PENDING (anchor at reset_soles)
    reset_soles: np.ndarray  # (2, 3): world sole positions [m] given to the last reset
    # The sensor noise (lola_sim.control.compiled.sensor_noise): its standard deviations and gyro bias, work.
    noise_scale: np.ndarray  # (11,): sensor_noise.noise_scale of the reader's SensorNoise
    noise_work: np.ndarray  # (2, 3, 3): the tilt noise's rotation and a copy of the IMU rotation

    def call_args(self) -> tuple:
        """The arguments of :func:`estimate` after ``sensordata, t, noise`` and before the outputs."""
        return (*self[:5], *self.tree[:3], *self.tree[4:], *self[6:])


class EstimateArrays(NamedTuple):
    """The outputs of :func:`estimate` (allocated once): ``EstimatedState`` and the frame's encoders."""

    frame_q: np.ndarray  # (n,): joint encoder angles [rad], joint-table order
    frame_q_dot: np.ndarray  # (n,): joint rates [rad/s]
    q: np.ndarray  # (nq,): estimated Pinocchio configuration (base, quaternion x y z w, joints)
    base: np.ndarray  # (3,): floating-base origin [m]
    base_rotation: np.ndarray  # (3, 3): world_R_base
    base_velocity: np.ndarray  # (3,): filtered base velocity [m/s]
    angular_velocity: np.ndarray  # (3,): upper-body angular velocity [rad/s]
    tilt: np.ndarray  # (2,): roll, pitch [rad] (Z-Y-X Euler angles)
    tilt_rate: np.ndarray  # (2,): roll, pitch rates [rad/s] (angular velocity in the heading frame)
    com: np.ndarray  # (3,): whole-body CoM [m]
    com_velocity: np.ndarray  # (3,): filtered CoM velocity [m/s]
    zmp: np.ndarray  # (3,): measured ZMP [m]; NaN when no foot carries ZMP_MIN_FORCE
    contact: np.ndarray  # bool (2,): contact flags
    foot_position: np.ndarray  # (2, 3): sole points [m]
    foot_rotation: np.ndarray  # (2, 3, 3): world_R_sole
    foot_force: np.ndarray  # (2, 3): ground reaction force on each foot [N]
    foot_torque: np.ndarray  # (2, 3): ground reaction torque about each sole point [N m]

    @classmethod
    def allocate(cls, n_joints: int, nq: int) -> EstimateArrays:
        """Zeroed outputs for ``n_joints`` encoders and a configuration of ``nq`` coordinates."""
        shapes = [(n_joints,), (n_joints,), (nq,), (3,), (3, 3), (3,), (3,), (2,), (2,), (3,), (3,), (3,)]
        more = [np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros((2, 3)), np.zeros((2, 3))]
        # (mypy cannot count the unpacked arrays: twelve of `shapes`, the contact flags, the four of `more`)
        return cls(*(np.zeros(shape) for shape in shapes), np.zeros(2, dtype=np.bool_), *more)  # type: ignore[call-arg]


def estimator_arrays(
    mj_model: mujoco.MjModel,
    joints: JointTable,
    robot: RobotDescription,
    config: EstimatorConfig | None = None,
    model: pin.Model | None = None,
    noise: SensorNoise | None = None,
) -> EstimatorArrays:
    """The arrays of ``StateEstimator(robot, joints, config, model)`` reading ``SensorReader(mj_model,
    joints, noise)`` (defaults: default config, ideal sensors), with a fresh state (:func:`reset` next). The
    noise itself comes per tick from the reader's generator (lola_sim.control.compiled.sensor_noise.draw).

    Raises:
        ModelError: the IMU site is not on the floating-base body, or it is rotated against it.
        ModelError: a sensor is missing or has the wrong dimension, or a sole frame is missing.
    """
    config = EstimatorConfig() if config is None else config
    noise = SensorNoise() if noise is None else noise
    model = robot.pinocchio_model() if model is None else model
    imu = model.frames[model.getFrameId("imu")]
    if imu.parentJoint != free_flyer_joint(model, robot.model_path):
        problem = "the IMU site must sit on the floating-base body (upper_body)"
        raise ModelError(str(robot.model_path), "", "", problem=problem)
    if not np.allclose(imu.placement.rotation, np.eye(3), atol=1e-12):
        problem = "the compiled estimator needs the IMU frame = the base frame; use StateEstimator"
        raise ModelError(str(robot.model_path), "", "", problem=problem)
    quat, gyro = _sensor_adr(mj_model, IMU_ORIENTATION, 4), _sensor_adr(mj_model, IMU_GYRO, 3)
    wrench = [
        [_sensor_adr(mj_model, f"{s}_foot_{k}", 3) + np.arange(3) for k in ("force", "torque")] for s in SIDES
    ]
    settings = np.empty(7)
    settings[HEEL_X], settings[TOE_X] = -robot.heel_length, robot.toe_axis_x
    settings[ON_FORCE], settings[OFF_FORCE] = config.contact_on_force, config.contact_off_force
    settings[ZMP_MIN_FORCE], settings[DT] = config.zmp_min_force, config.dt
    settings[ALPHA] = 1.0 - np.exp(-2.0 * np.pi * config.velocity_cutoff * config.dt)
    tree = build_tree(model, tuple(f"{s}_sole" for s in SIDES))
    nj = len(tree.parent)
    sensors = (
        np.array([joints.mj_pos_sensor, joints.mj_vel_sensor], dtype=np.int64),
        np.concatenate([quat + np.arange(4), gyro + np.arange(3)]).astype(np.int64),
        np.array(wrench, dtype=np.int64),
    )
    work = (np.zeros((nj, 3, 3)), np.zeros((nj, 3)), np.zeros((2, 2, 3)))
    contact, loaded, flags = (np.zeros(2, dtype=np.bool_) for _ in range(3))
    state = (np.zeros((2, 3)), np.zeros(2, dtype=np.int64), contact, loaded, np.zeros(1), np.zeros((4, 3)))
    pin_q = np.asarray(joints.pin_q, dtype=np.int64)
    return EstimatorArrays(
        *sensors,
        pin_q,
        settings,
        tree,
        *work,
        *state,
        flags,
        np.zeros((2, 3)),
        noise_scale(noise),
        np.zeros((2, 3, 3)),
    )


#: The noise row of ideal sensors.
NO_NOISE = np.zeros(0)


def run_reset(
    arrays: EstimatorArrays,
    out: EstimateArrays,
    sensordata: np.ndarray,
    t: float,
    foot_position: np.ndarray,
    noise: np.ndarray = NO_NOISE,
) -> None:
    """``StateEstimator.reset``: :func:`reset` at the world sole positions ``foot_position`` (2, 3) [m],
    then the first :func:`estimate` of ``sensordata`` at time ``t`` [s] into ``out`` (with the noise row
    ``noise`` of ``sensor_noise.draw``; none: ideal sensors)."""
    a = arrays
    reset(np.asarray(foot_position, dtype=float), a.reset_soles, a.contact, a.loaded, a.previous, a.flags)
    run_estimate(arrays, out, sensordata, t, noise)


def run_estimate(
    arrays: EstimatorArrays,
    out: EstimateArrays,
    sensordata: np.ndarray,
    t: float,
    noise: np.ndarray = NO_NOISE,
) -> None:
    """``StateEstimator.update(SensorReader.read(data))`` into ``out``: ``data.sensordata`` at ``t`` [s] with
    the noise row ``noise`` (``sensor_noise.draw``; none: ideal sensors)."""
    estimate(sensordata, float(t), noise, *arrays.call_args(), *out)
