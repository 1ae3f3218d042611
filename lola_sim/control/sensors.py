"""Reading the simulated sensors (encoders, IMU, foot force/torque) by name into one frozen frame per tick.

The force/torque sign convention. MuJoCo's ``force`` and ``torque`` sensors at a site report the wrench
that the site's body (with its subtree) receives from its parent body, expressed in the site frame and, for
the torque, taken about the site. The sole sites sit on the ``<side>_foot`` bodies, so the standing robot
reads about -289 N along the sole z axis per foot: the ankle pushes the foot down. A real six-axis sensor
between ankle and sole plate measures the same load. Neglecting the foot's own weight and inertia (0.5 kg,
about 5 N), the ground reaction wrench on the foot about the sole point is the negative of that reading.
:class:`SensorFrame` holds that ground reaction wrench (force [N], torque about the sole point [N m]) in
the sole frame; the estimator rotates it into world-aligned axes with the measured foot orientation.

Timing: ``mj_step`` evaluates the sensors before it integrates, so a frame read right after ``mj_step``
describes the state at the start of that step. The controller thus sees the robot 1 ms late, as through
a real sensor bus; call ``mj_forward`` first to read the current state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from lola_sim.defaults import NOISE_LEVELS
from lola_sim.world.model import JointTable
from planners.errors import ConfigError, ModelError
from planners.frames import WXYZ_TO_XYZW
from planners.robot import SIDES
from planners.validate import check_fields

IMU_ORIENTATION = "imu_orientation"
IMU_GYRO = "imu_gyro"
IMU_ACCEL = "imu_accel"


@dataclass(frozen=True)
class SensorNoise:
    """Optional Gaussian noise and constant bias on the simulated sensors (all zero: ideal sensors)."""

    encoder_std: float = 0.0
    """Joint angle noise [rad] (one sigma)."""
    encoder_velocity_std: float = 0.0
    """Joint velocity noise [rad/s]."""
    gyro_std: float = 0.0
    """Angular rate noise per axis [rad/s]."""
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Constant angular rate bias in the IMU frame [rad/s]."""
    accel_std: float = 0.0
    """Linear acceleration noise per axis [m/s^2]."""
    tilt_std: float = 0.0
    """Orientation noise: a small random rotation about each IMU axis [rad]."""
    force_std: float = 0.0
    """Foot force noise per axis [N]."""
    torque_std: float = 0.0
    """Foot torque noise per axis [N m]."""
    seed: int = 0
    """Seed of the noise generator (runs are reproducible)."""

    def __post_init__(self) -> None:
        stds = ("encoder_std", "encoder_velocity_std", "gyro_std", "accel_std", "tilt_std", "force_std")
        ranges = {name: (0.0, None) for name in (*stds, "torque_std")}
        check_fields(self, {**ranges, "seed": (0, 2**63 - 1)})

    @classmethod
    def named(cls, level: str, seed: int = 0) -> SensorNoise:
        """The noise of a level of :data:`NOISE_LEVELS`: ``ideal`` (none) or ``moderate``.

        Raises:
            ConfigError: an unknown level.
        """
        if level == "ideal":
            return cls(seed=seed)
        if level == "moderate":
            return cls.moderate(seed=seed)
        raise ConfigError("sensor noise", "level", f"got {level!r}", ", ".join(NOISE_LEVELS))

    @classmethod
    def moderate(cls, seed: int = 0) -> SensorNoise:
        """White noise of about a Lola-class robot's sensors [E]: 17-bit absolute encoders (1e-4 rad,
        velocities 1e-2 rad/s), a high-grade IMU (rates 5e-3 rad/s, accelerations 0.05 m/s^2, orientation
        2e-4 rad) and 6-axis foot sensors (2 N, 0.2 N m). White at 1 kHz, so harsher than the filtered real
        signals; the tests walk the fast walk with it."""
        return cls(
            encoder_std=1e-4,
            encoder_velocity_std=1e-2,
            gyro_std=5e-3,
            accel_std=0.05,
            tilt_std=2e-4,
            force_std=2.0,
            torque_std=0.2,
            seed=seed,
        )

    @property
    def is_ideal(self) -> bool:
        """True when no noise and no bias is configured."""
        stds = (self.encoder_std, self.encoder_velocity_std, self.gyro_std, self.accel_std, self.tilt_std)
        return max(*stds, self.force_std, self.torque_std) == 0.0 and not any(self.gyro_bias)


class SensorFrame(NamedTuple):
    """What the robot's sensors report at one tick; the only input of the estimator and the controller.

    A NamedTuple (immutable, built every tick at less than half the cost of a frozen dataclass)."""

    t: float
    """Simulation time [s]."""
    q: np.ndarray
    """Joint encoder angles [rad], (24,) in :attr:`RobotDescription.joint_names` order."""
    q_dot: np.ndarray
    """Joint velocities [rad/s], (24,)."""
    imu_rotation: np.ndarray
    """Orientation of the IMU site in world, world_R_imu (3, 3)."""
    imu_gyro: np.ndarray
    """Angular velocity of the IMU in the IMU frame [rad/s] (3,)."""
    imu_accel: np.ndarray
    """Specific force (acceleration minus gravity) in the IMU frame [m/s^2] (3,)."""
    foot_force: dict[str, np.ndarray]
    """Ground reaction force on each foot in its sole frame [N] (3,) (+z: the ground pushes up)."""
    foot_torque: dict[str, np.ndarray]
    """Ground reaction torque on each foot about its sole point, in the sole frame [N m] (3,)."""
    foot_wrench: dict[str, np.ndarray]
    """Both as rows of one (2, 3) array per foot: force [N], torque [N m] (views of the same data)."""
    imu_quaternion: np.ndarray | None = None
    """world_R_imu of :attr:`imu_rotation` as a unit quaternion in Pinocchio order (x, y, z, w), gathered
    from the sensor with ``planners.frames.WXYZ_TO_XYZW``; ``None`` when only the matrix is given (noisy
    frames)."""


def _sensor_adr(mj_model: mujoco.MjModel, name: str, dim: int) -> int:
    sid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if sid < 0:
        names = [mj_model.sensor(i).name for i in range(mj_model.nsensor)]
        raise ModelError("lola.xml", "sensor", name, names)
    if int(mj_model.sensor_dim[sid]) != dim:
        raise ModelError("lola.xml", f"{dim}-dimensional sensor", name)
    return int(mj_model.sensor_adr[sid])


def _block_slices(blocks: dict[str, np.ndarray]) -> dict[str, slice]:
    """The slice of each named block in ``np.concatenate(list(blocks.values()))``."""
    slices, start = {}, 0
    for name, block in blocks.items():
        slices[name] = slice(start, start + len(block))
        start += len(block)
    return slices


class SensorReader:
    """Gathers the named sensors from ``MjData.sensordata`` with precomputed addresses (no ground truth)."""

    def __init__(self, mj_model: mujoco.MjModel, joints: JointTable, noise: SensorNoise = SensorNoise()):
        """Look up every sensor address once.

        Raises:
            ModelError: a sensor the reader needs is missing or has the wrong dimension.
        """
        # Two gathers per tick copy every reading the frame holds (two allocations); the frame's fields are
        # views of these copies. The encoders get their own array (angles, then rates) because the run log
        # keeps q and q_dot for the whole run: a view into a larger array would keep all of it alive. The
        # other array: the IMU quaternion in MuJoCo order (w, x, y, z) and in Pinocchio order (x, y, z, w),
        # gyro, accelerometer, then each foot's force and torque (side, force/torque, xyz).
        quat = _sensor_adr(mj_model, IMU_ORIENTATION, 4)
        gyro = _sensor_adr(mj_model, IMU_GYRO, 3)
        accel = _sensor_adr(mj_model, IMU_ACCEL, 3)
        wrench = [
            [_sensor_adr(mj_model, f"{s}_foot_{kind}", 3) + i for i in range(3)]
            for s in SIDES
            for kind in ("force", "torque")
        ]
        encoder_blocks = {"q": joints.mj_pos_sensor, "q_dot": joints.mj_vel_sensor}
        other_blocks = {
            "quat_wxyz": quat + np.arange(4),
            "quat_xyzw": quat + np.array(WXYZ_TO_XYZW),
            "gyro": gyro + np.arange(3),
            "accel": accel + np.arange(3),
            "wrench": np.ravel(wrench),
        }
        self._encoders = np.concatenate(list(encoder_blocks.values())).astype(np.intp)
        self._others = np.concatenate(list(other_blocks.values())).astype(np.intp)
        # The one layout of both gathered arrays: a slice per block, from the block lengths above.
        self._enc_slice = _block_slices(encoder_blocks)
        self._other_slice = _block_slices(other_blocks)
        self.noise = noise
        self._rng = None if noise.is_ideal else np.random.default_rng(noise.seed)

    @property
    def rng(self) -> np.random.Generator | None:
        """The noise generator (``None`` for ideal sensors): every :meth:`read` of noisy sensors draws from
        it (the compiled estimator draws the same numbers from it, lola_sim.control.compiled.sensor_noise)."""
        return self._rng

    def read(self, data: mujoco.MjData) -> SensorFrame:
        """The sensor frame of the current ``data`` (after ``mj_step`` or ``mj_forward``)."""
        s, es, os_ = data.sensordata, self._enc_slice, self._other_slice
        encoders = s[self._encoders]
        r = s[self._others]
        wrench = r[os_["wrench"]]
        np.negative(wrench, out=wrench)  # the ground reaction: minus the reading (module docstring)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, r[os_["quat_wxyz"]])
        first, second = SIDES
        wrench = wrench.reshape(2, 2, 3)
        w_first, w_second = wrench[0], wrench[1]
        frame = SensorFrame(
            t=float(data.time),
            q=encoders[es["q"]],
            q_dot=encoders[es["q_dot"]],
            imu_rotation=mat.reshape(3, 3),
            imu_gyro=r[os_["gyro"]],
            imu_accel=r[os_["accel"]],
            foot_force={first: w_first[0], second: w_second[0]},
            foot_torque={first: w_first[1], second: w_second[1]},
            foot_wrench={first: w_first, second: w_second},
            imu_quaternion=r[os_["quat_xyzw"]],
        )
        return frame if self._rng is None else self._noisy(frame)

    def _noisy(self, f: SensorFrame) -> SensorFrame:
        n, rng = self.noise, self._rng
        assert rng is not None  # read() calls this only with noise
        tilt = rng.normal(0.0, n.tilt_std, 3) if n.tilt_std > 0.0 else np.zeros(3)
        quat = np.zeros(4)
        angle = float(np.linalg.norm(tilt))
        mujoco.mju_axisAngle2Quat(quat, tilt / max(angle, 1e-12), angle)
        dmat = np.zeros(9)
        mujoco.mju_quat2Mat(dmat, quat)
        std = np.array([[n.force_std] * 3, [n.torque_std] * 3])
        wrench = {k: w + rng.normal(0.0, 1.0, (2, 3)) * std for k, w in f.foot_wrench.items()}
        return SensorFrame(
            t=f.t,
            q=f.q + rng.normal(0.0, n.encoder_std, f.q.shape),
            q_dot=f.q_dot + rng.normal(0.0, n.encoder_velocity_std, f.q_dot.shape),
            imu_rotation=f.imu_rotation @ dmat.reshape(3, 3),
            imu_gyro=f.imu_gyro + np.asarray(n.gyro_bias) + rng.normal(0.0, n.gyro_std, 3),
            imu_accel=f.imu_accel + rng.normal(0.0, n.accel_std, 3),
            foot_force={k: w[0] for k, w in wrench.items()},
            foot_torque={k: w[1] for k, w in wrench.items()},
            foot_wrench=wrench,
        )
