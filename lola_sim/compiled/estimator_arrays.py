"""The compiled estimator's arrays and calls (Python side): sensordata addresses, settings, state, outputs."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
import pinocchio as pin

from planners.errors import LolaSimError
from planners.robot import SIDES, RobotDescription, free_flyer_joint, load_pinocchio_model

from ..estimator import EstimatorConfig
from ..model import JointTable
from ..sensors import IMU_GYRO, IMU_ORIENTATION, SensorNoise, _sensor_adr
from .estimator import ALPHA, DT, HEEL_X, OFF_FORCE, ON_FORCE, TOE_X, ZMP_MIN_FORCE, estimate, reset
from .sensor_noise import noise_scale
from .tree import KinematicTree, build_tree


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
    # The sensor noise (lola_sim.compiled.sensor_noise): its standard deviations and gyro bias, work.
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
        return cls(*(np.zeros(shape) for shape in shapes), np.zeros(2, dtype=np.bool_), *more)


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
    noise itself comes per tick from the reader's generator (lola_sim.compiled.sensor_noise.draw).

    Raises:
        LolaSimError: the IMU site is not on the floating-base body, or it is rotated against it.
        ModelError: a sensor is missing or has the wrong dimension, or a sole frame is missing.
    """
    config = EstimatorConfig() if config is None else config
    noise = SensorNoise() if noise is None else noise
    model = load_pinocchio_model(robot.model_path) if model is None else model
    imu = model.frames[model.getFrameId("imu")]
    if imu.parentJoint != free_flyer_joint(model, robot.model_path):
        raise LolaSimError("the IMU site must sit on the floating-base body (upper_body)")
    if not np.allclose(imu.placement.rotation, np.eye(3), atol=1e-12):
        raise LolaSimError("the compiled estimator needs the IMU frame = the base frame; use StateEstimator")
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
