"""Talos in MuJoCo, built at run time from ``example-robot-data``'s URDF with MuJoCo's URDF compiler and
``MjSpec``, plus what MuJoCo needs and the URDF lacks (the model card: ``models/talos/README.md``).

From the URDF (through MuJoCo's parser): the kinematic tree, masses and inertias, joint ranges, effort
limits (as joint actuator-force limits), joint damping and friction, visual and collision meshes.
Added here: a free joint at the base, a position servo per joint, the sole boxes, the IMU, foot force/torque
and joint sensors, the contract's sites (at the placements of :func:`planners.robots.talos.contract_sites`,
read from the Pinocchio model's frames), the keyframes ``stand`` and ``zero``, and the ground of
``models/talos/scene.xml``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from planners.errors import ModelError
from planners.frames import pinocchio_q_to_mujoco
from planners.robots import talos

#: The ground (floor, light, materials) the robot is attached to.
SCENE_PATH = Path(__file__).resolve().parents[3] / "models" / "talos" / "scene.xml"

#: Servo stiffness: each joint's kp is its URDF effort limit over this angle, so that an error of
#: 0.05 rad (2.9 deg) calls for the full effort [rad].
SATURATION_ANGLE = 0.05
#: Servo damping: kv = kp * this time (Lola's servos have kv / kp of 0.013 .. 0.016 s) [s].
DAMPING_TIME = 0.015
#: Armature of the joints without rotor parameters in the SRDF (the two gripper joints) [kg m^2].
DEFAULT_ARMATURE = 0.01
#: Thickness of the sole boxes; their lower face is the sole plane [m].
SOLE_THICKNESS = 0.01
#: Contact of the soles: Lola's foot contact (models/lola/lola.xml, class ``foot_collision``).
SOLE_FRICTION = (1.0, 0.02, 0.002)
SOLE_SOLREF = (0.004, 1.0)
#: Robot collision geoms collide with the terrain (contype 1) and never with each other.
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
VISUAL_GROUP, COLLISION_GROUP, SITE_GROUP = 2, 3, 4
COLLISION_RGBA = (0.6, 0.6, 0.9, 0.4)


def sole_geom(side: str) -> str:
    """Name of the sole box of ``side`` (the only robot geom that may touch the ground)."""
    return f"{side}_foot_collision"


def _urdf_for_mujoco(pin_model: pin.Model) -> str:
    """The URDF, rewritten for MuJoCo's parser: geoms named ``<link>_visual<k>`` / ``<link>_collision<k>``,
    visual meshes kept, fixed links fused, and the joints in Pinocchio's depth-first order (MuJoCo builds its
    tree in the file's joint order), so that both libraries number the joints alike."""
    root = ET.parse(talos.urdf_path()).getroot()
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for k, element in enumerate(link.findall(kind)):
                element.set("name", f"{link.get('name')}_{kind}{k}")
    order = {f.name: i for i, f in enumerate(pin_model.frames) if f.type == pin.FrameType.BODY}
    joints = root.findall("joint")
    for joint in joints:
        root.remove(joint)
    for joint in sorted(joints, key=lambda j: order[_attribute(j, "child", "link", talos.urdf_path())]):
        root.append(joint)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="false", fusestatic="true")
    return ET.tostring(root, encoding="unicode")


def _rotor_armature() -> dict[str, float]:
    """Reflected rotor inertia I_rotor * n^2 of each joint in the SRDF's ``<rotor_params>`` [kg m^2]."""
    params = ET.parse(talos.srdf_path()).getroot().findall("rotor_params/joint")
    path = talos.srdf_path()
    return {
        _attribute(p, ".", "name", path): float(_attribute(p, ".", "mass", path))
        * float(_attribute(p, ".", "gear_ratio", path)) ** 2
        for p in params
    }


def _attribute(element: ET.Element, child: str, name: str, path: Path) -> str:
    """Attribute ``name`` of ``element``'s ``child`` (``.``: the element itself) in the file ``path``.

    Raises:
        ModelError: the child or the attribute is missing (a broken example-robot-data install).
    """
    found = element.find(child)
    value = None if found is None else found.get(name)
    if value is None:
        raise ModelError(str(path), "attribute", f"{element.tag}/{child}@{name}")
    return value


def _style_geoms(spec: mujoco.MjSpec) -> None:
    """Visual meshes: drawn, never colliding. Collision meshes: touch the terrain only (a touch is a fall).
    The foot's mesh gives way to the sole box."""
    feet = {f"{talos.leg_joint(s, 'ankle_roll').removesuffix('_joint')}_link_collision0" for s in talos.SIDES}
    for geom in spec.geoms:
        if "_visual" in geom.name:
            geom.group, geom.contype, geom.conaffinity = VISUAL_GROUP, 0, 0
        else:
            geom.group, geom.rgba = COLLISION_GROUP, COLLISION_RGBA
            colliding = geom.name not in feet
            geom.contype = ROBOT_CONTYPE if colliding else 0
            geom.conaffinity = ROBOT_CONAFFINITY if colliding else 0


def _body_of_joint(pin_model: pin.Model) -> dict[str, str]:
    """URDF child link (= MuJoCo body) of each Pinocchio joint."""
    bodies = {}
    for f in pin_model.frames:
        parent = pin_model.frames[f.parentFrame]
        if f.type == pin.FrameType.BODY and parent.type == pin.FrameType.JOINT:
            bodies[parent.name] = f.name
    bodies[talos.ROOT_JOINT] = talos.BASE_LINK
    return bodies


def _add_sites_and_soles(spec: mujoco.MjSpec, pin_model: pin.Model) -> None:
    """One site per operational frame of the Pinocchio model (the contract's sites), and the sole boxes."""
    bodies = _body_of_joint(pin_model)
    for f in pin_model.frames:
        if f.type != pin.FrameType.OP_FRAME:
            continue
        body = spec.body(bodies[pin_model.names[f.parentJoint]])
        quat = pin.Quaternion(f.placement.rotation)
        body.add_site(
            name=f.name, pos=f.placement.translation, quat=[quat.w, quat.x, quat.y, quat.z], group=SITE_GROUP
        )
    sole = talos.sole_size()
    for side in talos.SIDES:
        site = spec.site(f"{side}_sole")
        spec.body(site.parent.name).add_geom(
            name=sole_geom(side),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=np.asarray(site.pos) + np.array([0.0, 0.0, SOLE_THICKNESS / 2.0]),
            size=[sole.length / 2.0, sole.width / 2.0, SOLE_THICKNESS / 2.0],
            contype=ROBOT_CONTYPE,
            conaffinity=ROBOT_CONAFFINITY,
            group=COLLISION_GROUP,
            rgba=COLLISION_RGBA,
            friction=SOLE_FRICTION,
            solref=SOLE_SOLREF,
            priority=1,
            condim=3,
            density=0.0,
        )


def _add_servos_and_sensors(spec: mujoco.MjSpec, hinges: list[str]) -> None:
    """A position servo per hinge (kp from its effort limit), the IMU, foot F/T and joint sensors."""
    armature = _rotor_armature()
    for name in hinges:
        joint = spec.joint(name)
        joint.armature = armature.get(name, DEFAULT_ARMATURE)
        effort = float(joint.actfrcrange[1])
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        kp = effort / SATURATION_ANGLE
        actuator.set_to_position(kp=kp, kv=kp * DAMPING_TIME, inheritrange=True)
        actuator.forcelimited, actuator.forcerange = mujoco.mjtLimited.mjLIMITED_TRUE, [-effort, effort]
    site = mujoco.mjtObj.mjOBJ_SITE
    for sensor_name, kind in (
        ("imu_orientation", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        ("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO),
        ("imu_accel", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
    ):
        spec.add_sensor(name=sensor_name, type=kind, objtype=site, objname="imu")
    for side in talos.SIDES:
        for part, kind in (
            ("force", mujoco.mjtSensor.mjSENS_FORCE),
            ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            spec.add_sensor(name=f"{side}_foot_{part}", type=kind, objtype=site, objname=f"{side}_sole")
    for name in hinges:
        for suffix, kind in (
            ("pos", mujoco.mjtSensor.mjSENS_JOINTPOS),
            ("vel", mujoco.mjtSensor.mjSENS_JOINTVEL),
        ):
            spec.add_sensor(
                name=f"{name}_{suffix}", type=kind, objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name
            )


def build_robot_spec(pin_model: pin.Model | None = None) -> mujoco.MjSpec:
    """Talos alone (no ground, no keyframes) as an ``MjSpec``: the URDF plus the additions of this module.

    Raises:
        ModelError: ``example-robot-data`` is missing (the message says what to install), or MuJoCo numbers
            the joints unlike Pinocchio.
    """
    pin_model = talos.load_pinocchio_model() if pin_model is None else pin_model
    robots = talos.robots_dir()
    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(pin_model))
    for mesh in spec.meshes:
        mesh.file = str(robots / mesh.file.removeprefix(talos.MESH_URL_PREFIX))
    spec.body(talos.BASE_LINK).add_freejoint(name=talos.ROOT_JOINT)
    hinges = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    pin_hinges = [pin_model.names[j] for j in range(2, pin_model.njoints)]  # 0 universe, 1 the free flyer
    if hinges != pin_hinges:
        raise ModelError(
            str(talos.urdf_path()), "", "", problem="MuJoCo and Pinocchio order the joints apart"
        )
    _style_geoms(spec)
    _add_sites_and_soles(spec, pin_model)
    _add_servos_and_sensors(spec, hinges)
    return spec


#: Prefix of the attached robot's names while attaching (MuJoCo warns about an empty one); removed after.
_ATTACH_PREFIX = "talos_attach/"


def _attach(scene: mujoco.MjSpec, robot: mujoco.MjSpec) -> None:
    """Attach ``robot`` to ``scene``'s world body under its own names."""
    scene.attach(robot, prefix=_ATTACH_PREFIX, frame=scene.worldbody.add_frame())

    def strip(name: str) -> str:
        return name.removeprefix(_ATTACH_PREFIX)

    groups = (scene.bodies, scene.joints, scene.geoms, scene.sites, scene.actuators, scene.sensors)
    for group in (*groups, scene.meshes, scene.materials):
        for element in group:
            element.name = strip(element.name)
    for geom in scene.geoms:
        geom.meshname, geom.material = strip(geom.meshname), strip(geom.material)
    for actuator in scene.actuators:
        actuator.target = strip(actuator.target)
    for sensor in scene.sensors:
        sensor.objname = strip(sensor.objname)


def build_scene_spec(scene_path: str | Path = SCENE_PATH) -> mujoco.MjSpec:
    """The ground of ``scene_path`` with Talos attached and the keyframes ``stand`` and ``zero`` (``ctrl``
    holds the joint angles, so that the servos hold the pose).

    Raises:
        ModelError: the scene file or ``example-robot-data`` is missing.
    """
    path = Path(scene_path)
    if not path.is_file():
        raise ModelError(str(path), "file", path.name)
    pin_model = talos.load_pinocchio_model()
    scene = mujoco.MjSpec.from_file(str(path))
    _attach(scene, build_robot_spec(pin_model))
    scene.compiler.fusestatic = True  # as the URDF's (so that ``to_xml`` compiles to the same model)
    for name in ("stand", "zero"):
        qpos = pinocchio_q_to_mujoco(pin_model.referenceConfigurations[name])
        scene.add_key(name=name, qpos=qpos, ctrl=qpos[7:])
    return scene


def load_scene_model(scene_path: str | Path = SCENE_PATH) -> mujoco.MjModel:
    """Compile :func:`build_scene_spec`."""
    return build_scene_spec(scene_path).compile()
