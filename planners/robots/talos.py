"""PAL Robotics' Talos from the ``example-robot-data`` package: where its files are, its leg joints by role,
and the Pinocchio model of its URDF with the sites of the robot contract added as frames.

Nothing here imports MuJoCo: :mod:`lola_sim.world.robots.talos` builds the MuJoCo model from the same URDF
and puts its sites at the placements :func:`contract_sites` computes, so the two models cannot disagree on
where a site is. The model card is ``models/talos/README.md``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from planners.errors import ModelError
from planners.robot import RobotDeclaration, RobotDescription, Sole, derive_description, shrunk_limits

#: The PyPI distribution that ships Talos' URDF, SRDF and meshes.
PACKAGE = "example-robot-data"
#: What to install when :data:`PACKAGE` is missing.
INSTALL_HINT = "pip install 'lola-sim[talos]' (or: pip install example-robot-data)"
#: Where the distribution (a cmeel wheel, no Python module) puts its robots, relative to site-packages.
ROBOTS_DIR_IN_DISTRIBUTION = "cmeel.prefix/share/example-robot-data/robots"
#: Mesh file names in the URDF start with this prefix; it stands for the robots directory.
MESH_URL_PREFIX = "package://example-robot-data/robots/"
URDF_IN_PACKAGE = "talos_data/robots/talos_reduced.urdf"
SRDF_IN_PACKAGE = "talos_data/srdf/talos.srdf"

SIDES = ("left", "right")
#: The floating base: the URDF's root link (the pelvis; the torso joints sit above it).
BASE_LINK = "base_link"
#: Pinocchio's name of the free-flyer joint added at :data:`BASE_LINK`.
ROOT_JOINT = "root_joint"
#: Fall threshold: the base frame (the pelvis, 1.02 m up at ``stand``) this low is a fall [m]; Lola's value.
MIN_BASE_HEIGHT = 0.6
#: The SRDF's reference posture, the model's ``stand`` (feet flat, knees bent 49 deg).
STAND_STATE = "half_sitting"

#: Talos' six leg joints by role, proximal to distal (``leg_<side>_<n>_joint``); there is no toe joint.
LEG_JOINT_NUMBER = {"hip_yaw": 1, "hip_roll": 2, "hip_pitch": 3, "knee": 4, "ankle_pitch": 5, "ankle_roll": 6}


def leg_joint(side: str, role: str) -> str:
    """URDF name of the leg joint with ``role`` (a key of :data:`LEG_JOINT_NUMBER`) on ``side``."""
    return f"leg_{side}_{LEG_JOINT_NUMBER[role]}_joint"


def robots_dir() -> Path:
    """The ``robots`` directory of the installed :data:`PACKAGE`.

    Raises:
        ModelError: the package is not installed (the message says what to install).
    """
    try:
        dist = metadata.distribution(PACKAGE)
    except metadata.PackageNotFoundError:
        raise ModelError(
            PACKAGE, "", "", problem=f"the Talos robot needs {PACKAGE}: {INSTALL_HINT}"
        ) from None
    path = Path(str(dist.locate_file(ROBOTS_DIR_IN_DISTRIBUTION)))
    if not (path / URDF_IN_PACKAGE).is_file():
        problem = f"{PACKAGE} is installed but has no {URDF_IN_PACKAGE}; reinstall it: {INSTALL_HINT}"
        raise ModelError(str(path), "", "", problem=problem)
    return path


def urdf_path() -> Path:
    """Talos' URDF (``talos_reduced.urdf``: the 32 joints, gripper fingers fixed)."""
    return robots_dir() / URDF_IN_PACKAGE


def srdf_path() -> Path:
    """Talos' SRDF: reference postures, rotor parameters, foot sizes."""
    return robots_dir() / SRDF_IN_PACKAGE


@dataclass(frozen=True)
class SoleSize:
    """The sole rectangle of the SRDF's ``<specificities><feet>``, centred below the ankle [m]."""

    length: float
    """Along the foot's x axis (the SRDF's "width")."""
    width: float
    """Along the foot's y axis (the SRDF's "height")."""
    ankle_height: float
    """Ankle above the sole (the SRDF's "depth")."""


def sole_size(srdf: Path | None = None) -> SoleSize:
    """Read the left foot's sole size from the SRDF (both feet are the same there; a test checks it)."""
    srdf = srdf_path() if srdf is None else srdf
    size = ET.parse(srdf).getroot().find("specificities/feet/left/size")
    if size is None:
        raise ModelError(str(srdf), "element", "specificities/feet/left/size")
    values = [size.get(key) for key in ("width", "height", "depth")]
    for key, value in zip(("width", "height", "depth"), values, strict=True):
        if value is None:
            raise ModelError(str(srdf), "attribute", f"specificities/feet/left/size@{key}")
    width, height, depth = (float(v) for v in values if v is not None)
    return SoleSize(length=width, width=height, ankle_height=depth)


@dataclass(frozen=True)
class ContractSite:
    """A site of the robot contract: a frame fixed to the body of Pinocchio joint ``joint``."""

    name: str
    joint: str
    """Pinocchio joint whose body carries the site (:data:`ROOT_JOINT` for the floating base)."""
    placement: pin.SE3
    """Pose in that joint's frame (= the URDF child link's frame = the MuJoCo body frame) [m]."""


def _urdf_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())


def _sole_level_configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """``q`` with the base height shifted so that the two sole frames' mean height is 0 [m]."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    z = np.mean([data.oMf[model.getFrameId(f"{s}_sole_link")].translation[2] for s in SIDES])
    q = q.copy()
    q[2] -= z
    return q


def reference_configurations(model: pin.Model) -> dict[str, np.ndarray]:
    """``stand`` (the SRDF's :data:`STAND_STATE`) and ``zero`` (all joints 0), each with the soles' mean
    height at z = 0 (Pinocchio order, quaternion x, y, z, w)."""
    pin.loadReferenceConfigurations(model, str(srdf_path()), False)
    if STAND_STATE not in model.referenceConfigurations:
        raise ModelError(str(srdf_path()), "group_state", STAND_STATE, model.referenceConfigurations.keys())
    stand = np.array(model.referenceConfigurations[STAND_STATE])
    return {
        "stand": _sole_level_configuration(model, stand),
        "zero": _sole_level_configuration(model, pin.neutral(model)),
    }


def _upper_body_com_in_base(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """CoM of the bodies outside the two knee subtrees (m_b of the three-mass model), base frame [m]."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    knees = [model.getJointId(leg_joint(s, "knee")) for s in SIDES]
    below_knee = {j for k in knees for j in model.subtrees[k]}
    bodies = [j for j in range(1, model.njoints) if j not in below_knee]
    mass = sum(model.inertias[j].mass for j in bodies)
    com = sum(model.inertias[j].mass * data.oMi[j].act(model.inertias[j].lever) for j in bodies) / mass
    return data.oMi[model.getJointId(ROOT_JOINT)].actInv(com)


def contract_sites(model: pin.Model, stand: np.ndarray) -> tuple[ContractSite, ...]:
    """The contract's sites on Talos (the model card's "Sites" table says why each is where it is)."""
    sole = sole_size()
    identity = pin.SE3.Identity()
    sites = [
        ContractSite("imu", ROOT_JOINT, identity),
        ContractSite("torso_point", ROOT_JOINT, pin.SE3(np.eye(3), _upper_body_com_in_base(model, stand))),
    ]
    for s in SIDES:
        sole_frame = model.frames[model.getFrameId(f"{s}_sole_link")]
        ankle = leg_joint(s, "ankle_roll")
        if sole_frame.parentJoint != model.getJointId(ankle):
            raise ModelError(str(urdf_path()), "sole frame on joint", ankle)
        front = sole_frame.placement * pin.SE3(np.eye(3), np.array([sole.length / 2.0, 0.0, 0.0]))
        sites += [
            ContractSite(f"{s}_hip", leg_joint(s, "hip_yaw"), identity),
            ContractSite(f"{s}_ankle", ankle, identity),
            ContractSite(f"{s}_sole", ankle, sole_frame.placement),
            ContractSite(f"{s}_toe_tip", ankle, front),
        ]
    return tuple(sites)


@cache
def _load_cached() -> pin.Model:
    model = _urdf_model()
    for frame in (*(f"{s}_sole_link" for s in SIDES), BASE_LINK):
        if not model.existFrame(frame):
            raise ModelError(str(urdf_path()), "link", frame, [f.name for f in model.frames])
    references = reference_configurations(model)
    for site in contract_sites(model, references["stand"]):
        joint = model.getJointId(site.joint)
        parent_frame = model.getFrameId(model.names[joint], pin.FrameType.JOINT)
        model.addFrame(pin.Frame(site.name, joint, parent_frame, site.placement, pin.FrameType.OP_FRAME))
    for name, q in references.items():
        model.referenceConfigurations[name] = q
    return model


def load_pinocchio_model() -> pin.Model:
    """Talos' URDF as a Pinocchio model with a free flyer at :data:`BASE_LINK`, the contract's sites as
    operational frames and the reference configurations ``stand`` and ``zero``.

    Raises:
        ModelError: :data:`PACKAGE` is missing, or its files lack a frame or posture used here.
    """
    return pin.Model(_load_cached())  # a copy: callers may add frames


def declaration() -> RobotDeclaration:
    """Talos' side of the robot contract: the URDF's model, its leg joints by role, ``base_link`` as the
    floating base, the SRDF's sole rectangle centred below the ankle, software limits 5 deg inside the URDF's
    (the rule Lola's follow; PAL publishes none).

    Raises:
        ModelError: :data:`PACKAGE` is missing (the message says what to install).
    """
    size = sole_size()
    return RobotDeclaration(
        name="talos",
        model_path=urdf_path(),
        load_model=load_pinocchio_model,
        leg_joints={s: {role: leg_joint(s, role) for role in LEG_JOINT_NUMBER} for s in SIDES},
        base_frame=BASE_LINK,
        sole=lambda _model, _side: Sole(heel_length=size.length / 2.0, width=size.width),
        software_limits=lambda _names, hardware: shrunk_limits(hardware),
        min_base_height=MIN_BASE_HEIGHT,
    )


@cache
def describe() -> RobotDescription:
    """Talos' :class:`~planners.robot.RobotDescription` (cached).

    Raises:
        ModelError: :data:`PACKAGE` is missing (the message says what to install).
    """
    return derive_description(declaration())
