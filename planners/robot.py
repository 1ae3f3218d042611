"""Robot description of the Lola-like biped, derived from the MJCF through Pinocchio (nothing typed twice)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError

#: The MJCF shared by MuJoCo (simulation) and Pinocchio (planning).
DEFAULT_MODEL_PATH = Path(__file__).resolve().parent.parent / "models" / "lola" / "lola.xml"

SIDES = ("left", "right")

#: Leg joints of one side, proximal to distal (LOLA_SPEC.md section 2).
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_roll", "ankle_pitch", "toe")
#: The 14 leg joints by name (both sides, hip yaw .. toe).
LEG_JOINT_NAMES = tuple(f"{side}_{joint}" for side in SIDES for joint in LEG_JOINTS)

#: Bodies whose mass the three-mass model lumps into each foot mass m_f (LOLA_SPEC.md section 6).
FOOT_MASS_BODIES = ("shank", "ankle_roll_link", "foot", "toe")

#: Lola's software joint limits are the hardware limits shrunk by 5 deg on each side, except the
#: adduction stop of the shoulder (torso contact), shrunk by 2 deg (iface_model_lola.hpp, LOLA_SPEC.md s. 3).
SOFTWARE_LIMIT_MARGIN = np.deg2rad(5.0)
SHOULDER_ADDUCTION_MARGIN = np.deg2rad(2.0)


@dataclass(frozen=True)
class JointLimits:
    """Position limits [rad] of the 24 actuated joints, in :attr:`RobotDescription.joint_names` order."""

    lower: np.ndarray
    upper: np.ndarray

    def margin(self, q: np.ndarray) -> np.ndarray:
        """Distance [rad] of ``q`` (..., 24) to the nearer limit; negative outside the range."""
        return np.minimum(q - self.lower, self.upper - q)


@dataclass(frozen=True)
class RobotDescription:
    """Geometry, masses and limits the planners need, read from the compiled MJCF.

    All lengths are in metres in the body frames of the zero configuration (x forward, y left, z up).
    """

    model_path: Path
    joint_names: tuple[str, ...]
    """The 24 actuated joints in model order (the same in MuJoCo and Pinocchio)."""
    thigh_length: float
    """l1 of the paper's Appendix: hip-pitch axis to knee axis [m]."""
    shank_length: float
    """l2 of the paper's Appendix: knee axis to ankle axes [m]."""
    ankle_height: float
    """Ankle axes above the sole plane [m]."""
    heel_length: float
    """Ankle to the back edge of the sole, along the foot's x axis [m]."""
    toe_axis_x: float
    """Ankle to the toe joint axis, along the foot's x axis [m] (the toe axis lies in the sole plane)."""
    toe_length: float
    """Toe joint axis to the toe tip [m]."""
    foot_width: float
    """Width of the sole [m]."""
    hip_offset: dict[str, np.ndarray]
    """Hip centre relative to the torso point r_b, in the upper-body frame at zero pelvis angles [m]."""
    torso_point_in_upper_body: np.ndarray
    """The paper's r_b (site ``torso_point``) in the upper-body (floating base) frame [m]."""
    total_mass: float
    """M [kg]."""
    foot_mass: float
    """m_f of the three-mass model (shank, ankle link, foot and toe of one leg) [kg]."""
    foot_mass_point: np.ndarray
    """Centre of mass of the m_f bodies relative to the sole point, in the sole frame, at ``stand`` [m].

    The three-mass model places m_f here, so that its superposed CoM tracks the full model's."""
    hardware_limits: JointLimits
    software_limits: JointLimits
    stand_configuration: np.ndarray = field(repr=False)
    """Pinocchio configuration of the ``stand`` keyframe (quaternion x, y, z, w)."""

    @property
    def upper_body_mass(self) -> float:
        """m_b = M - 2 m_f [kg]."""
        return self.total_mass - 2.0 * self.foot_mass

    @property
    def leg_length_max(self) -> float:
        """L_max = l1 + l2 of the paper's eq. (2), the stretched leg (knee angle 0) [m]."""
        return self.thigh_length + self.shank_length

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in the 24-vector of joint angles."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ModelError(str(self.model_path), "joint", name, self.joint_names) from None

    def leg_joint_indices(self, side: str) -> np.ndarray:
        """Indices of one leg's 7 joints (hip yaw .. toe) in the 24-vector."""
        return np.array([self.joint_index(f"{side}_{j}") for j in LEG_JOINTS])


def load_pinocchio_model(path: str | Path = DEFAULT_MODEL_PATH) -> pin.Model:
    """Load the MJCF as a Pinocchio model (free flyer from the MJCF's free joint)."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(str(path), "file", path.name)
    return pin.buildModelFromMJCF(str(path))


def _frame_placement(model: pin.Model, data: pin.Data, name: str, path: Path) -> pin.SE3:
    if not model.existFrame(name):
        raise ModelError(str(path), "frame", name, [f.name for f in model.frames])
    return data.oMf[model.getFrameId(name)]


def _joint_id(model: pin.Model, name: str, path: Path) -> int:
    if not model.existJointName(name):
        raise ModelError(str(path), "joint", name, list(model.names))
    return model.getJointId(name)


def _software_limits(names: tuple[str, ...], hw: JointLimits) -> JointLimits:
    lower = hw.lower + SOFTWARE_LIMIT_MARGIN
    upper = hw.upper - SOFTWARE_LIMIT_MARGIN
    # Shoulder adduction stop: +y-ward for the right arm (upper), -y-ward for the left (lower).
    for i, n in enumerate(names):
        if n == "right_shoulder_roll":
            upper[i] = hw.upper[i] - SHOULDER_ADDUCTION_MARGIN
        elif n == "left_shoulder_roll":
            lower[i] = hw.lower[i] + SHOULDER_ADDUCTION_MARGIN
    return JointLimits(lower=lower, upper=upper)


def _sole_box(geom_model: pin.GeometryModel, side: str) -> np.ndarray:
    for obj in geom_model.geometryObjects:
        if obj.name == f"{side}_foot_collision":
            return np.asarray(obj.geometry.halfSide) * 2.0
    raise ModelError("lola.xml", "geom", f"{side}_foot_collision")


def _stand_configuration(model: pin.Model, path: Path) -> np.ndarray:
    if "stand" not in model.referenceConfigurations:
        raise ModelError(str(path), "keyframe", "stand", list(model.referenceConfigurations.keys()))
    return np.array(model.referenceConfigurations["stand"])


def free_flyer_joint(model: pin.Model, path: Path | str) -> int:
    """Id of the one free-flyer joint of ``model`` (the upper body's 6-DoF root), after checking that every
    other joint is a one-coordinate hinge (what the joint tables and limit arrays assume).

    Raises:
        ModelError: not exactly one free-flyer joint, or a joint with other than one coordinate.
    """
    joints = range(1, model.njoints)  # joint 0 is the universe
    free = [j for j in joints if model.joints[j].shortname() == "JointModelFreeFlyer"]
    if len(free) != 1:
        found = ", ".join(model.names[j] for j in free) or "none"
        raise ModelError(
            str(path), "free-flyer joint", "", problem=f"needs exactly one free-flyer joint, found: {found}"
        )
    for j in joints:
        if j != free[0] and model.joints[j].nq != 1:
            nq = model.joints[j].nq
            problem = f"joint '{model.names[j]}' has {nq} coordinates; all but the base are hinges"
            raise ModelError(str(path), "joint", model.names[j], problem=problem)
    return free[0]


@cache
def _describe_cached(path: Path) -> RobotDescription:
    model = load_pinocchio_model(path)
    data = model.createData()
    base_joint = free_flyer_joint(model, path)
    actuated = [j for j in range(1, model.njoints) if j != base_joint]  # joint 0 is the universe
    names = tuple(model.names[j] for j in actuated)
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)

    def joint_pos(name: str) -> np.ndarray:
        return data.oMi[_joint_id(model, name, path)].translation.copy()

    def frame_pos(name: str) -> np.ndarray:
        return _frame_placement(model, data, name, path).translation.copy()

    side = "left"
    thigh = float(np.linalg.norm(joint_pos(f"{side}_knee") - joint_pos(f"{side}_hip_pitch")))
    shank = float(np.linalg.norm(joint_pos(f"{side}_ankle_pitch") - joint_pos(f"{side}_knee")))
    ankle = frame_pos(f"{side}_ankle")
    ankle_height = float(ankle[2] - frame_pos(f"{side}_sole")[2])
    toe_axis_x = float(frame_pos(f"{side}_toe_axis")[0] - ankle[0])
    toe_length = float(frame_pos(f"{side}_toe_tip")[0] - frame_pos(f"{side}_toe_axis")[0])

    geom_model = pin.buildGeomFromMJCF(model, str(path), pin.GeometryType.COLLISION)
    foot_box = _sole_box(geom_model, side)
    foot_obj = next(o for o in geom_model.geometryObjects if o.name == f"{side}_foot_collision")
    heel_length = float(foot_box[0] / 2.0 - foot_obj.placement.translation[0])

    base = data.oMi[base_joint]
    r_b = frame_pos("torso_point")
    r_b_local = base.actInv(r_b)
    hip_offset = {s: base.rotation.T @ (frame_pos(f"{s}_hip") - r_b) for s in SIDES}

    masses = [model.inertias[i].mass for i in range(model.njoints)]
    total = float(sum(masses))
    # The joints whose child bodies are FOOT_MASS_BODIES (shank, ankle link, foot, toe).
    foot_joints = ("knee", "ankle_roll", "ankle_pitch", "toe")
    foot_bodies = [_joint_id(model, f"{side}_{j}", path) for j in foot_joints]
    foot_mass = float(sum(masses[i] for i in foot_bodies))
    stand = _stand_configuration(model, path)
    pin.forwardKinematics(model, data, stand)
    pin.updateFramePlacements(model, data)
    foot_com = sum(model.inertias[i].mass * (data.oMi[i].act(model.inertias[i].lever)) for i in foot_bodies)
    foot_mass_point = _frame_placement(model, data, f"{side}_sole", path).actInv(foot_com / foot_mass)

    q_index = [model.joints[j].idx_q for j in actuated]  # one coordinate each (hinges)
    hw = JointLimits(lower=model.lowerPositionLimit[q_index], upper=model.upperPositionLimit[q_index])
    return RobotDescription(
        model_path=path,
        joint_names=names,
        thigh_length=thigh,
        shank_length=shank,
        ankle_height=ankle_height,
        heel_length=heel_length,
        toe_axis_x=toe_axis_x,
        toe_length=toe_length,
        foot_width=float(foot_box[1]),
        hip_offset=hip_offset,
        torso_point_in_upper_body=r_b_local,
        total_mass=total,
        foot_mass=foot_mass,
        foot_mass_point=foot_mass_point,
        hardware_limits=hw,
        software_limits=_software_limits(names, hw),
        stand_configuration=stand,
    )


def describe_robot(path: str | Path = DEFAULT_MODEL_PATH) -> RobotDescription:
    """Derive the :class:`RobotDescription` from an MJCF file (cached per resolved path).

    Raises:
        ModelError: the file, or a joint, site or keyframe the description needs, is missing.
    """
    return _describe_cached(Path(path).resolve())
