"""Scene building: the flat scene of ``scene.xml`` plus terrain boxes, compiled with MuJoCo's ``MjSpec``.

``MjSpec`` (MuJoCo's own model editor) replaced dm_control.mjcf here: the same compiled physics (a test
compares every array), without importing dm_control (half a second and about 70 MiB at start-up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np

from lola_sim.world.robots import flat_scene_spec
from planners.errors import ModelError, TerrainError
from planners.robot import SIDES
from planners.robots import DEFAULT_ROBOT
from planners.terrain import Terrain, TerrainBox

#: Prefix of the static geom that represents a :class:`~planners.terrain.TerrainBox` named ``<name>``.
TERRAIN_GEOM_PREFIX = "terrain_"

#: Material of the terrain geoms (defined in ``scene.xml``).
TERRAIN_MATERIAL = "terrain"

#: The floor geom of ``scene.xml``; terrain boxes copy its friction.
FLOOR_GEOM = "floor"

#: Collision geoms a robot may stand on (the robot contract's names): the sole of each foot, and each toe if
#: the robot has toes. A contact of any other robot geom is a fall.
SOLE_GEOMS = tuple(f"{side}_foot_collision" for side in SIDES)
TOE_GEOMS = tuple(f"{side}_toe_collision" for side in SIDES)
#: Lola's: soles and toes.
ROBOT_CONTACT_GEOMS = tuple(g for pair in zip(SOLE_GEOMS, TOE_GEOMS, strict=True) for g in pair)

#: Terrain collides with the robot's collision geoms (contype 2, conaffinity 1) like the floor does.
_TERRAIN_CONTYPE = 1
_TERRAIN_CONAFFINITY = 1

#: Prefix of the contact sensor (``data="found"``) that counts the contacts of a robot collision geom that
#: is no support geom: ``fall_contact_<geom name>``. The fall detector reads them, the controller never does.
FALL_SENSOR_PREFIX = "fall_contact_"

#: A clock sensor (``MjData.time`` at the step's sensor stage): the compiled tick compares it with its own
#: time, so that an unstable simulation, which MuJoCo resets (time back to 0), stops the walk at once.
CLOCK_SENSOR = "sim_clock"


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: robot, floor, light and terrain boxes."""

    model: mujoco.MjModel
    """The compiled MuJoCo model (keyframes ``stand`` and ``zero`` included)."""
    spec: mujoco.MjSpec = field(repr=False)
    """The spec :attr:`model` was compiled from (not to be edited: :attr:`xml` writes it out)."""
    terrain: Terrain
    """The terrain the boxes were built from."""
    terrain_geoms: tuple[str, ...]
    """Names of the terrain geoms, ``terrain_<box name>``, in the order of ``terrain.boxes``."""
    support_geom_ids: frozenset[int] = field(repr=False)
    """Ids of the robot geoms allowed to touch the ground (:data:`ROBOT_CONTACT_GEOMS`)."""
    fall_geoms: tuple[str, ...]
    """The robot's collision geoms other than the support geoms: a contact of any of them is a fall. Each has
    a contact sensor ``fall_contact_<name>`` (:meth:`fall_sensor_addresses`)."""

    @cached_property
    def xml(self) -> str:
        """The MJCF of the whole scene as one string (``MjSpec.to_xml``, written on first use: about 25 ms
        that a walk does not need); ``scene.xml`` has no file assets, so
        ``mujoco.MjModel.from_xml_string(xml)`` compiles it on its own (to the model up to the rounding of the
        numbers written out: :attr:`model` is compiled from the spec itself)."""
        return self.spec.to_xml()

    def fall_sensor_addresses(self) -> np.ndarray:
        """Where the :attr:`fall_geoms`' contact counts are in ``MjData.sensordata`` (int64, same order)."""
        return np.array(
            [self.model.sensor_adr[self.model.sensor(FALL_SENSOR_PREFIX + g).id] for g in self.fall_geoms],
            dtype=np.int64,
        )

    def clock_sensor_address(self) -> int:
        """Where the :data:`CLOCK_SENSOR`'s time [s] is in ``MjData.sensordata``."""
        return int(self.model.sensor_adr[self.model.sensor(CLOCK_SENSOR).id])

    def is_support_geom(self, geom_id: int) -> bool:
        """True if ``geom_id`` is a foot or toe collision geom of the robot."""
        return int(geom_id) in self.support_geom_ids

    @property
    def terrain_geom_ids(self) -> tuple[int, ...]:
        """Ids of :attr:`terrain_geoms` in :attr:`model`."""
        return tuple(self.model.geom(name).id for name in self.terrain_geoms)


def terrain_geom_name(box: TerrainBox) -> str:
    """Name of the static geom that represents ``box``."""
    return f"{TERRAIN_GEOM_PREFIX}{box.name}"


def support_geom_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """The geoms of ``model`` the robot may stand on: :data:`SOLE_GEOMS`, and :data:`TOE_GEOMS` if the robot
    has toes (a geom ``left_toe_collision``); for Lola :data:`ROBOT_CONTACT_GEOMS`."""
    has_toes = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TOE_GEOMS[0]) >= 0
    return ROBOT_CONTACT_GEOMS if has_toes else SOLE_GEOMS


def robot_root_body(model: mujoco.MjModel) -> int:
    """Id of the robot's floating base: the body of the model's free joint.

    Raises:
        ModelError: the model has no free joint.
    """
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if not free:
        raise ModelError("scene", "", "", problem="the robot needs a free joint at its floating base")
    return int(model.jnt_bodyid[free[0]])


def support_geom_ids(model: mujoco.MjModel) -> frozenset[int]:
    """Ids of the foot (and toe) collision geoms (:func:`support_geom_names`) in ``model``.

    Raises:
        ModelError: one of the geoms is missing.
    """
    ids = []
    for name in support_geom_names(model):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if gid < 0:
            raise ModelError("scene", "geom", name)
        ids.append(gid)
    return frozenset(ids)


def is_support_geom(model: mujoco.MjModel, geom_id: int) -> bool:
    """True if ``geom_id`` is one of the robot's foot or toe collision geoms.

    Raises:
        ModelError: ``model`` lacks one of :func:`support_geom_names`.
    """
    return int(geom_id) in support_geom_ids(model)


def robot_bodies(model: mujoco.MjModel) -> set[int]:
    """Ids of the bodies of the robot: :func:`robot_root_body` and its subtree."""
    root = robot_root_body(model)
    bodies = {root}
    for b in range(model.nbody):
        parent = b
        while parent > 0 and parent not in bodies:
            parent = int(model.body_parentid[parent])
        if parent in bodies:
            bodies.add(b)
    return bodies


def fall_geom_ids(model: mujoco.MjModel) -> list[int]:
    """Ids of the robot geoms that collide (contype or conaffinity set) and are no support geom."""
    support, bodies = support_geom_ids(model), robot_bodies(model)
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies
        and g not in support
        and (model.geom_contype[g] != 0 or model.geom_conaffinity[g] != 0)
    ]


def _add_fall_sensors(spec: mujoco.MjSpec, geoms: list[str]) -> None:
    """A contact sensor (:data:`FALL_SENSOR_PREFIX`) counting the contacts of each of ``geoms``: MJCF's
    ``<contact geom1=... data="found"/>`` (intprm: data ``found`` = bit 0, reduce none, num 1); then the
    :data:`CLOCK_SENSOR` (MJCF's ``<clock/>``)."""
    for g in geoms:
        spec.add_sensor(
            name=FALL_SENSOR_PREFIX + g,
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=g,
            intprm=[1, 0, 1],
        )
    spec.add_sensor(name=CLOCK_SENSOR, type=mujoco.mjtSensor.mjSENS_CLOCK)


def _check_box_names(terrain: Terrain) -> None:
    seen: set[str] = set()
    for box in terrain.boxes:
        if not box.name or "/" in box.name:
            raise TerrainError(box.name, "name must be non-empty and must not contain '/'")
        if box.name in seen:
            raise TerrainError(box.name, "two terrain boxes share this name; names must be unique")
        seen.add(box.name)


def _add_box(spec: mujoco.MjSpec, box: TerrainBox, friction: np.ndarray) -> None:
    """Add ``box`` as a static geom: footprint centred on ``center_xy``, from z = 0 to z = height [m]."""
    sx, sy = box.size_xy
    spec.worldbody.add_geom(
        name=terrain_geom_name(box),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[box.center_xy[0], box.center_xy[1], box.height / 2.0],
        size=[sx / 2.0, sy / 2.0, box.height / 2.0],
        contype=_TERRAIN_CONTYPE,
        conaffinity=_TERRAIN_CONAFFINITY,
        friction=friction,
        material=TERRAIN_MATERIAL,
    )


def build_scene(
    terrain: Terrain | None = None, scene_path: str | Path | None = None, robot: str = DEFAULT_ROBOT
) -> Scene:
    """Build and compile the scene of ``robot`` (robot, floor, light) with ``terrain``'s boxes.

    Each :class:`~planners.terrain.TerrainBox` becomes a static box geom ``terrain_<name>`` on the floor,
    with the floor's friction and the ``terrain`` material.

    Args:
        terrain: Boxes to add; ``None`` or an empty terrain gives the flat-ground scene.
        scene_path: The scene MJCF (default: the robot's, e.g. ``models/lola/scene.xml``); it must define the
            floor geom and the ``terrain`` material.
        robot: A registered robot (:data:`planners.robots.ROBOTS`).

    Raises:
        ModelError: the scene file, its floor geom or its ``terrain`` material is missing, or the robot
            lacks a foot or toe collision geom, or its files are missing.
        UnknownRobot: ``robot`` is not registered.
        TerrainError: two boxes share a name, or a name is empty or contains '/'.
    """
    terrain = Terrain() if terrain is None else terrain
    _check_box_names(terrain)
    spec, path = flat_scene_spec(robot, scene_path)
    floor = spec.geom(FLOOR_GEOM)
    if floor is None:
        raise ModelError(str(path), "geom", FLOOR_GEOM)
    if spec.material(TERRAIN_MATERIAL) is None:
        raise ModelError(str(path), "material", TERRAIN_MATERIAL)
    for box in terrain.boxes:
        _add_box(spec, box, np.array(floor.friction))
    model = spec.compile()
    fall_geoms = []
    for g in fall_geom_ids(model):
        name = model.geom(g).name
        if not name:
            raise ModelError(str(path), "name of the robot collision geom", f"id {g}")
        fall_geoms.append(name)
    _add_fall_sensors(spec, fall_geoms)
    model = spec.compile()
    return Scene(
        model=model,
        spec=spec,
        terrain=terrain,
        terrain_geoms=tuple(terrain_geom_name(b) for b in terrain.boxes),
        support_geom_ids=support_geom_ids(model),
        fall_geoms=tuple(fall_geoms),
    )
