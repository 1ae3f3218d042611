"""Loading the Lola MJCF in MuJoCo, and the one table of joint indices in MuJoCo and Pinocchio."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from planners.errors import ModelError
from planners.robot import DEFAULT_MODEL_PATH

#: The flat-ground scene (floor, light, robot).
SCENE_PATH = DEFAULT_MODEL_PATH.parent / "scene.xml"


@dataclass(frozen=True)
class JointIndex:
    """Where one actuated joint lives in MuJoCo's and Pinocchio's arrays."""

    name: str
    mj_qpos: int
    """Index into MuJoCo ``qpos``."""
    mj_dof: int
    """Index into MuJoCo ``qvel`` / ``qfrc_*``."""
    mj_actuator: int
    """Index into MuJoCo ``ctrl`` (the position actuator of the same name)."""
    mj_pos_sensor: int
    """Address in ``sensordata`` of the joint encoder ``<name>_pos``."""
    mj_vel_sensor: int
    """Address in ``sensordata`` of the joint velocity sensor ``<name>_vel``."""
    pin_q: int
    """Index into a Pinocchio configuration."""
    pin_v: int
    """Index into a Pinocchio velocity."""


@dataclass(frozen=True)
class JointTable:
    """Joint names mapped to MuJoCo and Pinocchio indices; the only place that knows an index.

    Arrays such as :attr:`mj_qpos` let the 1 kHz loop gather all 24 joints with one fancy index.
    """

    joints: tuple[JointIndex, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def __getitem__(self, name: str) -> JointIndex:
        for j in self.joints:
            if j.name == name:
                return j
        raise ModelError("lola.xml", "joint", name, self.names)

    def __len__(self) -> int:
        return len(self.joints)

    def _array(self, attr: str) -> np.ndarray:
        return np.array([getattr(j, attr) for j in self.joints], dtype=int)

    @property
    def mj_qpos(self) -> np.ndarray:
        return self._array("mj_qpos")

    @property
    def mj_dof(self) -> np.ndarray:
        return self._array("mj_dof")

    @property
    def mj_actuator(self) -> np.ndarray:
        return self._array("mj_actuator")

    @property
    def mj_pos_sensor(self) -> np.ndarray:
        return self._array("mj_pos_sensor")

    @property
    def mj_vel_sensor(self) -> np.ndarray:
        return self._array("mj_vel_sensor")

    @property
    def pin_q(self) -> np.ndarray:
        return self._array("pin_q")

    @property
    def pin_v(self) -> np.ndarray:
        return self._array("pin_v")


def as_block(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice when they are one increasing block (the shipped model's joints, actuators and
    encoders are), else the index array itself: a slice assignment is cheaper than a gather in the tick."""
    indices = np.asarray(indices)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


def _named(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str, what: str) -> int:
    idx = mujoco.mj_name2id(model, objtype, name)
    if idx < 0:
        raise ModelError("lola.xml", what, name)
    return idx


def build_joint_table(mj_model: mujoco.MjModel, pin_model: pin.Model) -> JointTable:
    """Build the table for every hinge joint of ``mj_model`` (all actuated), checked against Pinocchio.

    Raises:
        ModelError: a joint lacks its actuator or sensors, or Pinocchio does not know it.
    """
    rows = []
    for j in range(mj_model.njnt):
        if mj_model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        name = mj_model.joint(j).name
        act = _named(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name, "actuator")
        spos = _named(mj_model, mujoco.mjtObj.mjOBJ_SENSOR, f"{name}_pos", "sensor")
        svel = _named(mj_model, mujoco.mjtObj.mjOBJ_SENSOR, f"{name}_vel", "sensor")
        if not pin_model.existJointName(name):
            raise ModelError("lola.xml (Pinocchio)", "joint", name, list(pin_model.names))
        pj = pin_model.getJointId(name)
        rows.append(
            JointIndex(
                name=name,
                mj_qpos=int(mj_model.jnt_qposadr[j]),
                mj_dof=int(mj_model.jnt_dofadr[j]),
                mj_actuator=act,
                mj_pos_sensor=int(mj_model.sensor_adr[spos]),
                mj_vel_sensor=int(mj_model.sensor_adr[svel]),
                pin_q=int(pin_model.idx_qs[pj]),
                pin_v=int(pin_model.idx_vs[pj]),
            )
        )
    return JointTable(tuple(rows))


def load_mujoco_model(path: str | Path = SCENE_PATH) -> mujoco.MjModel:
    """Compile an MJCF file (the scene by default) into a MuJoCo model.

    Raises:
        ModelError: the file does not exist.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(str(path), "file", path.name)
    return mujoco.MjModel.from_xml_path(str(path))
