"""The robot description contract: what the planners and the controller know of a robot, derived from its
Pinocchio model (nothing typed twice), and the declaration a robot provides to get one.

A robot declares (:class:`RobotDeclaration`): its Pinocchio model with the contract's frames (sites
``torso_point``, ``imu``, ``<side>_hip``, ``<side>_ankle``, ``<side>_sole``, ``<side>_toe_tip``, plus
``<side>_toe_axis`` if it has a toe joint) and the reference configuration ``stand``; its leg joints by role
(:data:`LEG_ROLES`; ``toe`` optional); its floating-base frame; its soles; its software-limit rule and fall
threshold. :func:`derive_description` turns that into a :class:`RobotDescription`. Lola's declaration is
:func:`mjcf_declaration` (an MJCF whose joints are named ``<side>_<role>``); Talos' is in
:mod:`planners.robots.talos`; :mod:`planners.robots` registers both by name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError

#: The MJCF shared by MuJoCo (simulation) and Pinocchio (planning).
DEFAULT_MODEL_PATH = Path(__file__).resolve().parent.parent / "models" / "lola" / "lola.xml"

SIDES = ("left", "right")

#: The roles of a leg's joints; every leg has the first six, ``toe`` is optional.
LEG_ROLES = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_roll", "ankle_pitch", "toe")
#: Roles every leg must have (a 6-DoF leg: three hip axes meeting, a knee, two ankle axes meeting).
REQUIRED_LEG_ROLES = LEG_ROLES[:6]

#: Leg joints of one side of Lola, proximal to distal (LOLA_SPEC.md section 2); named ``<side>_<role>``.
LEG_JOINTS = LEG_ROLES
#: Lola's 14 leg joints by name (both sides, hip yaw .. toe).
LEG_JOINT_NAMES = tuple(f"{side}_{joint}" for side in SIDES for joint in LEG_JOINTS)

#: Lola's bodies that the three-mass model lumps into each foot mass m_f (LOLA_SPEC.md section 6): the
#: subtree of the knee joint, as for every robot (:func:`derive_description`).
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
class Sole:
    """The sole rectangle of a foot, in the sole frame (x forward, y left; the sole point at the origin)."""

    heel_length: float
    """Sole point to the back edge [m]."""
    width: float
    """Across the foot [m]."""


@dataclass(frozen=True)
class RobotDeclaration:
    """What a robot provides to get a :class:`RobotDescription` (the contract; the guide
    ``docs/BRING_YOUR_OWN_ROBOT.md`` goes through it)."""

    name: str
    model_path: Path
    """The file the model is read from (an MJCF, or a URDF of an installed package)."""
    load_model: Callable[[], pin.Model] = field(repr=False)
    """The Pinocchio model: one free-flyer base, hinges otherwise, the contract's frames, ``stand``."""
    leg_joints: Mapping[str, Mapping[str, str]]
    """Per side, the joint name of each role of :data:`LEG_ROLES` (``toe`` left out when there is none)."""
    base_frame: str
    """Body frame of the floating base (the upper body that carries the IMU and the torso point)."""
    sole: Callable[[pin.Model, str], Sole] = field(repr=False)
    """The sole of ``side`` (the model is the one :attr:`load_model` returned)."""
    software_limits: Callable[[tuple[str, ...], JointLimits], JointLimits] = field(repr=False)
    """The software limits from the joint names and the hardware limits."""
    min_base_height: float
    """Fall threshold: the base frame this low above the ground [m] is a fall."""


@dataclass(frozen=True)
class RobotDescription:
    """Geometry, masses and limits the planners need, derived from a robot's Pinocchio model.

    All lengths are in metres in the body frames of the zero configuration (x forward, y left, z up).
    """

    model_path: Path
    joint_names: tuple[str, ...]
    """The actuated joints in model order (the same in MuJoCo and Pinocchio)."""
    thigh_length: float
    """l1 of the paper's Appendix: hip-pitch axis to knee axis [m]."""
    shank_length: float
    """l2 of the paper's Appendix: knee axis to ankle axes [m]."""
    ankle_height: float
    """Ankle axes above the sole plane [m]."""
    heel_length: float
    """Ankle to the back edge of the sole, along the foot's x axis [m]."""
    toe_axis_x: float
    """Ankle to the axis the foot rolls about at heel-off, along the foot's x axis [m]: the toe joint axis (in
    the sole plane), or the sole's front edge on a robot without a toe joint."""
    toe_length: float
    """Toe joint axis to the toe tip [m]; 0 without a toe joint."""
    foot_width: float
    """Width of the sole [m]."""
    hip_offset: dict[str, np.ndarray]
    """Hip centre relative to the torso point r_b, in the upper-body frame at zero pelvis angles [m]."""
    torso_point_in_upper_body: np.ndarray
    """The paper's r_b (site ``torso_point``) in the upper-body (floating base) frame [m]."""
    total_mass: float
    """M [kg]."""
    foot_mass: float
    """m_f of the three-mass model: the knee joint's subtree of one leg (shank, ankle links, foot) [kg]."""
    foot_mass_point: np.ndarray
    """Centre of mass of the m_f bodies relative to the sole point, in the sole frame, at ``stand`` [m].

    The three-mass model places m_f here, so that its superposed CoM tracks the full model's."""
    hardware_limits: JointLimits
    software_limits: JointLimits
    stand_configuration: np.ndarray = field(repr=False)
    """Pinocchio configuration of the ``stand`` keyframe (quaternion x, y, z, w)."""
    name: str = "lola"
    """The robot's registered name (:mod:`planners.robots`)."""
    leg_joints: dict[str, dict[str, str]] = field(default_factory=dict, repr=False)
    """Per side, the joint name of each role present (:data:`LEG_ROLES`)."""
    base_frame: str = "upper_body"
    """Body frame of the floating base."""
    pelvis_joints: dict[str, str] = field(default_factory=dict, repr=False)
    """The joints between the floating base and the hips, by the axis they turn about (``roll``, ``pitch``,
    ``yaw``), derived from the model: Lola's pelvis roll and yaw; none on Talos, whose legs hang from the
    base."""
    min_base_height: float = 0.6
    """Fall threshold on the base frame's height above the ground [m]."""
    load_model: Callable[[], pin.Model] | None = field(default=None, repr=False, compare=False)
    """A fresh Pinocchio model of the robot (see :meth:`pinocchio_model`)."""

    @property
    def upper_body_mass(self) -> float:
        """m_b = M - 2 m_f [kg]."""
        return self.total_mass - 2.0 * self.foot_mass

    @property
    def leg_length_max(self) -> float:
        """L_max = l1 + l2 of the paper's eq. (2), the stretched leg (knee angle 0) [m]."""
        return self.thigh_length + self.shank_length

    @property
    def has_toe(self) -> bool:
        """True if the legs end in a toe joint (Lola); else the foot rolls about the sole's front edge."""
        return all("toe" in roles for roles in self.leg_joints.values())

    def pinocchio_model(self) -> pin.Model:
        """A fresh Pinocchio model of the robot (free flyer, the contract's frames, ``stand``)."""
        return self.load_model() if self.load_model is not None else load_pinocchio_model(self.model_path)

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in the vector of joint angles."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ModelError(str(self.model_path), "joint", name, self.joint_names) from None

    def leg_joint(self, side: str, role: str) -> str:
        """Name of the joint with ``role`` (:data:`LEG_ROLES`) in the leg of ``side``.

        Raises:
            ModelError: the robot has no such joint (e.g. ``toe`` on a robot without toes).
        """
        try:
            return self.leg_joints[side][role]
        except KeyError:
            available = self.leg_joints.get(side, {}).keys()
            raise ModelError(self.name, f"{side} leg joint with the role", role, available) from None

    def role_index(self, side: str, role: str) -> int:
        """Index in the vector of joint angles of the joint with ``role`` on ``side``."""
        return self.joint_index(self.leg_joint(side, role))

    def leg_joint_indices(self, side: str) -> np.ndarray:
        """Indices of one leg's joints (hip yaw .. ankle, and the toe if any) in model order."""
        return np.array(sorted(self.joint_index(n) for n in self.leg_joints[side].values()))


def load_pinocchio_model(path: str | Path = DEFAULT_MODEL_PATH) -> pin.Model:
    """Load the MJCF as a Pinocchio model (free flyer from the MJCF's free joint): a fresh copy each call.

    The file is parsed once per version of it (path, modification time and size) and copied after that: a
    run asks for the model about six times (description, planner, estimator, start pose), and parsing
    took 4-9 ms each where a copy takes 0.03 ms.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(str(path), "file", path.name)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    parsed = _PARSED_MODELS.get(key)
    if parsed is None:
        parsed = _PARSED_MODELS[key] = pin.buildModelFromMJCF(str(path))
    return pin.Model(parsed)


#: Pinocchio models parsed from MJCF files, by (resolved path, mtime [ns], size [bytes]); never handed out.
_PARSED_MODELS: dict[tuple[str, int, int], pin.Model] = {}


def _frame_placement(model: pin.Model, data: pin.Data, name: str, path: Path) -> pin.SE3:
    if not model.existFrame(name):
        raise ModelError(str(path), "frame", name, [f.name for f in model.frames])
    return data.oMf[model.getFrameId(name)]


def _joint_id(model: pin.Model, name: str, path: Path) -> int:
    if not model.existJointName(name):
        raise ModelError(str(path), "joint", name, list(model.names))
    return model.getJointId(name)


def shrunk_limits(hw: JointLimits, margin: float = SOFTWARE_LIMIT_MARGIN) -> JointLimits:
    """Software limits as the hardware range shrunk by ``margin`` [rad] on each side."""
    return JointLimits(lower=hw.lower + margin, upper=hw.upper - margin)


def _software_limits(names: tuple[str, ...], hw: JointLimits) -> JointLimits:
    """Lola's: 5 deg inside the hardware range, 2 deg at the shoulder adduction stop."""
    lower = hw.lower + SOFTWARE_LIMIT_MARGIN
    upper = hw.upper - SOFTWARE_LIMIT_MARGIN
    # Shoulder adduction stop: +y-ward for the right arm (upper), -y-ward for the left (lower).
    for i, n in enumerate(names):
        if n == "right_shoulder_roll":
            upper[i] = hw.upper[i] - SHOULDER_ADDUCTION_MARGIN
        elif n == "left_shoulder_roll":
            lower[i] = hw.lower[i] + SHOULDER_ADDUCTION_MARGIN
    return JointLimits(lower=lower, upper=upper)


def _mjcf_sole(path: Path) -> Callable[[pin.Model, str], Sole]:
    """Lola's sole: the collision box ``<side>_foot_collision`` of the MJCF (heel edge to the toe axis)."""

    def sole(model: pin.Model, side: str) -> Sole:
        geom_model = pin.buildGeomFromMJCF(model, str(path), pin.GeometryType.COLLISION)
        for obj in geom_model.geometryObjects:
            if obj.name == f"{side}_foot_collision":
                box = np.asarray(obj.geometry.halfSide) * 2.0
                return Sole(
                    heel_length=float(box[0] / 2.0 - obj.placement.translation[0]), width=float(box[1])
                )
        raise ModelError(path.name, "geom", f"{side}_foot_collision")

    return sole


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


def mjcf_declaration(path: Path) -> RobotDeclaration:
    """Lola's declaration, for any MJCF that follows its names: joints ``<side>_<role>``, the base body
    ``upper_body``, the sole box ``<side>_foot_collision``, the keyframe ``stand``."""
    return RobotDeclaration(
        name="lola",
        model_path=path,
        load_model=lambda: load_pinocchio_model(path),
        leg_joints={s: {r: f"{s}_{r}" for r in LEG_ROLES} for s in SIDES},
        base_frame="upper_body",
        sole=_mjcf_sole(path),
        software_limits=_software_limits,
        min_base_height=0.6,
    )


#: The axis a hinge of each Pinocchio joint type turns about, as the role of a pelvis joint.
_HINGE_AXES = {"JointModelRX": "roll", "JointModelRY": "pitch", "JointModelRZ": "yaw"}


def derive_description(declaration: RobotDeclaration) -> RobotDescription:
    """The :class:`RobotDescription` of a declared robot (lengths, masses and limits from its model).

    Raises:
        ModelError: the model lacks a joint, frame or keyframe of the contract.
    """
    path = declaration.model_path
    model = declaration.load_model()
    data = model.createData()
    base_joint = free_flyer_joint(model, path)
    actuated = [j for j in range(1, model.njoints) if j != base_joint]  # joint 0 is the universe
    names = tuple(model.names[j] for j in actuated)
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    side = SIDES[0]
    leg = declaration.leg_joints[side]

    def joint_pos(role: str) -> np.ndarray:
        return data.oMi[_joint_id(model, leg[role], path)].translation.copy()

    def frame_pos(name: str) -> np.ndarray:
        return _frame_placement(model, data, name, path).translation.copy()

    thigh = float(np.linalg.norm(joint_pos("knee") - joint_pos("hip_pitch")))
    shank = float(np.linalg.norm(joint_pos("ankle_pitch") - joint_pos("knee")))
    ankle = frame_pos(f"{side}_ankle")
    ankle_height = float(ankle[2] - frame_pos(f"{side}_sole")[2])
    has_toe = "toe" in leg
    # Without a toe joint the foot rolls about the sole's front edge (site toe_tip): a toe of length 0.
    toe_axis = frame_pos(f"{side}_toe_axis") if has_toe else frame_pos(f"{side}_toe_tip")
    toe_axis_x = float(toe_axis[0] - ankle[0])
    toe_length = float(frame_pos(f"{side}_toe_tip")[0] - toe_axis[0])
    sole = declaration.sole(model, side)

    base = data.oMi[base_joint]
    r_b = frame_pos("torso_point")
    r_b_local = base.actInv(r_b)
    hip_offset = {s: base.rotation.T @ (frame_pos(f"{s}_hip") - r_b) for s in SIDES}

    masses = [model.inertias[i].mass for i in range(model.njoints)]
    total = float(sum(masses))
    # m_f: the bodies of the knee joint's subtree (for Lola: shank, ankle link, foot and toe).
    foot_bodies = list(model.subtrees[_joint_id(model, leg["knee"], path)])
    foot_mass = float(sum(masses[i] for i in foot_bodies))
    stand = _stand_configuration(model, path)
    pin.forwardKinematics(model, data, stand)
    pin.updateFramePlacements(model, data)
    foot_com = sum(model.inertias[i].mass * (data.oMi[i].act(model.inertias[i].lever)) for i in foot_bodies)
    foot_mass_point = _frame_placement(model, data, f"{side}_sole", path).actInv(foot_com / foot_mass)

    q_index = [model.joints[j].idx_q for j in actuated]  # one coordinate each (hinges)
    pelvis = {}
    for s in SIDES:  # the joints from the hip yaw's parent up to the base
        j = model.parents[_joint_id(model, declaration.leg_joints[s]["hip_yaw"], path)]
        while j != base_joint and j > 0:
            axis = _HINGE_AXES.get(model.joints[j].shortname())
            if axis is not None:
                pelvis[axis] = model.names[j]
            j = model.parents[j]
    hw = JointLimits(lower=model.lowerPositionLimit[q_index], upper=model.upperPositionLimit[q_index])
    return RobotDescription(
        model_path=path,
        joint_names=names,
        thigh_length=thigh,
        shank_length=shank,
        ankle_height=ankle_height,
        heel_length=sole.heel_length,
        toe_axis_x=toe_axis_x,
        toe_length=toe_length,
        foot_width=sole.width,
        hip_offset=hip_offset,
        torso_point_in_upper_body=r_b_local,
        total_mass=total,
        foot_mass=foot_mass,
        foot_mass_point=foot_mass_point,
        hardware_limits=hw,
        software_limits=declaration.software_limits(names, hw),
        stand_configuration=stand,
        name=declaration.name,
        leg_joints={s: dict(roles) for s, roles in declaration.leg_joints.items()},
        base_frame=declaration.base_frame,
        pelvis_joints=pelvis,
        min_base_height=declaration.min_base_height,
        load_model=declaration.load_model,
    )


@cache
def _describe_cached(path: Path) -> RobotDescription:
    return derive_description(mjcf_declaration(path))


def describe_robot(path: str | Path = DEFAULT_MODEL_PATH) -> RobotDescription:
    """Derive the :class:`RobotDescription` from an MJCF file that follows Lola's names (cached per
    resolved path); :func:`planners.robots.describe` takes a registered robot's name instead.

    Raises:
        ModelError: the file, or a joint, site or keyframe the description needs, is missing.
    """
    return _describe_cached(Path(path).resolve())


#: Axis of each role's joint in the base frame at the zero configuration (the sign conventions the 2-D
#: model, the IK and the controller assume: pitch joints about +y with knee flexion positive, roll about +x,
#: yaw about +z).
ROLE_AXES = {
    "hip_yaw": (0.0, 0.0, 1.0),
    "hip_roll": (1.0, 0.0, 0.0),
    "hip_pitch": (0.0, 1.0, 0.0),
    "knee": (0.0, 1.0, 0.0),
    "ankle_roll": (1.0, 0.0, 0.0),
    "ankle_pitch": (0.0, 1.0, 0.0),
    "toe": (0.0, 1.0, 0.0),
}
#: Tolerance of the geometric checks of :func:`check_description` [m], [rad].
CHECK_TOLERANCE = 1e-6


def check_description(robot: RobotDescription) -> list[str]:
    """The contract's checks on a described robot; each problem found as one sentence (none: ``[]``).

    Checked: every required role on both sides, each a hinge about its :data:`ROLE_AXES` axis at zero; the
    three hip axes meet at ``<side>_hip`` and the two ankle axes at ``<side>_ankle``; the sole frame lies
    ``ankle_height`` below the ankle, level with the base at zero; at ``stand`` the soles are level on z = 0,
    the CoM lies above the soles' rectangles, the leg joints inside their software limits and every other
    joint inside its hardware limits (a gripper may rest on its stop); the software limits lie inside the
    hardware limits; the lengths and the masses are positive.
    """
    problems: list[str] = []
    model = robot.pinocchio_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId(robot.base_frame)] if model.existFrame(robot.base_frame) else None
    if base is None:
        return [f"no base frame '{robot.base_frame}'"]
    frame = {f.name: i for i, f in enumerate(model.frames) if f.type == pin.FrameType.OP_FRAME}
    for name in (
        "torso_point",
        *(f"{s}_{site}" for s in SIDES for site in ("hip", "ankle", "sole", "toe_tip")),
    ):
        if name not in frame:
            problems.append(f"no site '{name}'")
    if problems:
        return problems
    for side in SIDES:
        roles = robot.leg_joints.get(side, {})
        for role in LEG_ROLES:
            if role not in roles:
                if role in REQUIRED_LEG_ROLES:
                    problems.append(f"{side} leg: no joint with the role '{role}'")
                continue
            if not model.existJointName(roles[role]):
                problems.append(f"{side} {role}: no joint '{roles[role]}'")
                continue
            j = model.getJointId(roles[role])
            motion = model.joints[j].shortname()
            axis = data.oMi[j].rotation @ _hinge_axis(motion) if motion.startswith("JointModelR") else None
            if axis is None or not np.allclose(base.rotation.T @ axis, ROLE_AXES[role], atol=CHECK_TOLERANCE):
                problems.append(
                    f"{side} {role} ('{roles[role]}'): not a hinge about {ROLE_AXES[role]} at zero"
                )
        if problems:
            continue

        def origin(role: str, roles: Mapping[str, str] = roles) -> np.ndarray:
            return data.oMi[model.getJointId(roles[role])].translation

        for site, group in (
            ("hip", ("hip_yaw", "hip_roll", "hip_pitch")),
            ("ankle", ("ankle_roll", "ankle_pitch")),
        ):
            at = data.oMf[frame[f"{side}_{site}"]].translation
            for role in group:
                # The axis through the joint's origin passes through the site.
                j = model.getJointId(roles[role])
                axis = data.oMi[j].rotation @ _hinge_axis(model.joints[j].shortname())
                offset = at - origin(role)
                if np.linalg.norm(offset - axis * (axis @ offset)) > CHECK_TOLERANCE:
                    problems.append(f"{side} {role}: its axis misses the site '{side}_{site}'")
        sole = data.oMf[frame[f"{side}_sole"]]
        ankle = data.oMf[frame[f"{side}_ankle"]].translation
        if not np.allclose(ankle - sole.translation, [0.0, 0.0, robot.ankle_height], atol=CHECK_TOLERANCE):
            problems.append(f"{side}_sole: not {robot.ankle_height:.4f} m straight below the ankle at zero")
        if not np.allclose(base.rotation.T @ sole.rotation, np.eye(3), atol=CHECK_TOLERANCE):
            problems.append(f"{side}_sole: not aligned with the base frame at zero")
    for name, value in (
        ("thigh length", robot.thigh_length),
        ("shank length", robot.shank_length),
        ("ankle height", robot.ankle_height),
        ("heel length", robot.heel_length),
        ("toe axis x", robot.toe_axis_x),
        ("foot width", robot.foot_width),
        ("foot mass m_f", robot.foot_mass),
        ("upper-body mass m_b", robot.upper_body_mass),
    ):
        if not value > 0.0:
            problems.append(f"{name} is {value:.4g}, must be positive")
    problems += _check_stand(robot, model, data, frame)
    hw, sw = robot.hardware_limits, robot.software_limits
    outside = [
        n
        for n, lo, hi, slo, shi in zip(robot.joint_names, hw.lower, hw.upper, sw.lower, sw.upper, strict=True)
        if not lo <= slo < shi <= hi
    ]
    if outside:
        problems.append(f"software limits not inside the hardware limits: {', '.join(outside)}")
    return problems


def _hinge_axis(shortname: str) -> np.ndarray:
    """The joint-frame axis of a Pinocchio revolute joint model (``JointModelRX`` .. ``RZ``)."""
    return {
        "X": np.array([1.0, 0.0, 0.0]),
        "Y": np.array([0.0, 1.0, 0.0]),
        "Z": np.array([0.0, 0.0, 1.0]),
    }.get(shortname.removeprefix("JointModelR")[:1], np.zeros(3))


def _check_stand(
    robot: RobotDescription, model: pin.Model, data: pin.Data, frame: dict[str, int]
) -> list[str]:
    problems = []
    stand = robot.stand_configuration
    pin.framesForwardKinematics(model, data, stand)
    com = pin.centerOfMass(model, data, stand)
    front = robot.toe_axis_x + robot.toe_length
    in_soles = []
    for side in SIDES:
        sole = data.oMf[frame[f"{side}_sole"]]
        if abs(sole.translation[2]) > CHECK_TOLERANCE or abs(sole.rotation[2, 2] - 1.0) > 1e-4:
            problems.append(f"stand: the {side} sole is not level on z = 0")
        in_soles.append(sole.actInv(com))
    left, right = in_soles
    along = all(-robot.heel_length <= p[0] <= front for p in in_soles)
    across = left[1] <= robot.foot_width / 2.0 and right[1] >= -robot.foot_width / 2.0
    if not (along and across):
        problems.append("stand: the CoM is not above the support polygon of the two soles")
    angles = stand[[model.joints[model.getJointId(n)].idx_q for n in robot.joint_names]]
    legs = {n for roles in robot.leg_joints.values() for n in roles.values()}
    hw, sw = robot.hardware_limits, robot.software_limits
    out = []
    for i, name in enumerate(robot.joint_names):
        lo, hi = (sw.lower[i], sw.upper[i]) if name in legs else (hw.lower[i], hw.upper[i])
        if not lo <= angles[i] <= hi:
            out.append(name)
    if out:
        problems.append(f"stand: outside the limits (software for the legs, hardware else): {', '.join(out)}")
    return problems
