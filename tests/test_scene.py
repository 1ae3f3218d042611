"""Scenes with terrain boxes compile, keep the robot's keyframes and put the surfaces where declared."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lola_sim.world.model import SCENE_PATH, build_joint_table
from lola_sim.world.scene import (
    CLOCK_SENSOR,
    ROBOT_CONTACT_GEOMS,
    TERRAIN_MATERIAL,
    build_scene,
    is_support_geom,
    support_geom_ids,
)
from planners.errors import ModelError, TerrainError
from planners.terrain import Terrain, TerrainBox

PLATFORM_HEIGHT = 0.125  # [m], the paper's platform
#: The platform's near edge 5 cm in front of the toe tips of the robot standing at the origin.
PLATFORM = Terrain(
    (TerrainBox("platform", center_xy=(0.25 + 0.6, 0.0), size_xy=(1.2, 1.0), height=PLATFORM_HEIGHT),)
)
#: Three 10 cm steps with 30 cm treads, each box standing on the floor.
STAIR = Terrain(
    tuple(
        TerrainBox(
            f"step_{i}", center_xy=(0.4 + 0.3 * i + 0.15, 0.0), size_xy=(0.3, 1.0), height=0.1 * (i + 1)
        )
        for i in range(3)
    )
)


@pytest.fixture(scope="module")
def platform_scene():
    return build_scene(PLATFORM)


@pytest.fixture(scope="module")
def stair_scene():
    return build_scene(STAIR)


def _ray_down(model: mujoco.MjModel, data: mujoco.MjData, x: float, y: float) -> tuple[float, int]:
    """Height [m] and geom id where a ray from z = 2 m straight down first hits static geometry."""
    geom_id = np.zeros(1, dtype=np.int32)
    start = np.array([x, y, 2.0])
    dist = mujoco.mj_ray(model, data, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom_id)
    return float(start[2] - dist), int(geom_id[0])


@pytest.mark.parametrize("terrain", [PLATFORM, STAIR], ids=["platform", "stair"])
def test_terrain_scene_compiles_with_its_geoms_and_keyframes(terrain):
    scene = build_scene(terrain)
    assert scene.terrain_geoms == tuple(f"terrain_{b.name}" for b in terrain.boxes)
    floor = scene.model.geom("floor")
    for name, box in zip(scene.terrain_geoms, terrain.boxes, strict=True):
        geom = scene.model.geom(name)
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        assert geom.bodyid[0] == 0  # static
        assert (geom.contype[0], geom.conaffinity[0]) == (1, 1)
        np.testing.assert_array_equal(geom.friction, floor.friction)
        assert scene.model.material(geom.matid[0]).name == TERRAIN_MATERIAL
        np.testing.assert_allclose(geom.size, [box.size_xy[0] / 2, box.size_xy[1] / 2, box.height / 2])
    assert [scene.model.key(i).name for i in range(scene.model.nkey)] == ["stand", "zero"]
    flat = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    np.testing.assert_array_equal(scene.model.key("stand").qpos, flat.key("stand").qpos)
    np.testing.assert_array_equal(scene.model.key("stand").ctrl, flat.key("stand").ctrl)


def test_flat_scene_is_the_same_model_as_scene_xml(scene_model):
    """The same model plus the fall detector's contact sensors and the clock, after the robot's sensors."""
    scene = build_scene()
    built = scene.model
    assert (built.nq, built.nv, built.nu, built.nbody, built.ngeom, built.nsensor) == (
        scene_model.nq,
        scene_model.nv,
        scene_model.nu,
        scene_model.nbody,
        scene_model.ngeom,
        scene_model.nsensor + len(scene.fall_geoms) + 1,
    )
    assert built.sensor(built.nsensor - 1).name == CLOCK_SENSOR
    own = scene_model.nsensor
    assert [built.sensor(i).name for i in range(own)] == [scene_model.sensor(i).name for i in range(own)]
    np.testing.assert_array_equal(built.sensor_adr[:own], scene_model.sensor_adr[:own])
    for attr in (
        "body_mass",
        "body_inertia",
        "body_pos",
        "jnt_range",
        "geom_size",
        "actuator_gainprm",
        "key_qpos",
    ):
        np.testing.assert_array_equal(getattr(built, attr), getattr(scene_model, attr), err_msg=attr)
    names = [scene_model.geom(i).name for i in range(scene_model.ngeom)]
    assert [built.geom(i).name for i in range(built.ngeom)] == names


def test_every_robot_collision_geom_but_the_feet_and_toes_has_a_fall_contact_sensor():
    scene = build_scene()
    model = scene.model
    colliding = {
        model.geom(g).name
        for g in range(model.ngeom)
        if model.geom_bodyid[g] != 0 and (model.geom_contype[g] or model.geom_conaffinity[g])
    }
    assert set(scene.fall_geoms) == colliding - set(ROBOT_CONTACT_GEOMS)
    assert {"upper_body_collision", "left_shank_collision", "head_collision"} <= set(scene.fall_geoms)
    data = mujoco.MjData(model)
    data.qpos[:] = model.key("stand").qpos
    mujoco.mj_forward(model, data)
    counts = data.sensordata[scene.fall_sensor_addresses()]
    assert not counts.any()  # standing: only the soles touch
    data.qpos[2] = 0.2  # the robot 0.8 m down: legs and pelvis in the floor
    mujoco.mj_forward(model, data)
    counts = data.sensordata[scene.fall_sensor_addresses()]
    touching = {model.geom(g).name for pair in data.contact.geom for g in pair}
    assert set(np.asarray(scene.fall_geoms)[counts > 0]) == touching & set(scene.fall_geoms) != set()


def test_scene_xml_string_compiles_on_its_own(platform_scene):
    model = mujoco.MjModel.from_xml_string(platform_scene.xml)
    assert model.ngeom == platform_scene.model.ngeom
    assert model.geom("terrain_platform").size[2] == pytest.approx(PLATFORM_HEIGHT / 2)


@pytest.mark.parametrize("terrain", [PLATFORM, STAIR], ids=["platform", "stair"])
def test_terrain_surface_is_at_the_declared_height_everywhere(terrain):
    """Rays from above hit z = Terrain.height_at(x, y) on every box and on the floor around them."""
    scene = build_scene(terrain)
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    rng = np.random.default_rng(1)
    terrain_ids = set(scene.terrain_geom_ids)
    hits_on_boxes = 0
    for x, y in rng.uniform([0.2, -0.7], [2.0, 0.7], size=(300, 2)):
        near_edge = any(
            min(
                abs(abs(x - b.center_xy[0]) - b.size_xy[0] / 2),
                abs(abs(y - b.center_xy[1]) - b.size_xy[1] / 2),
            )
            < 1e-3
            for b in terrain.boxes
        )
        if near_edge:
            continue
        z, geom = _ray_down(scene.model, data, x, y)
        assert z == pytest.approx(float(terrain.height_at(x, y)), abs=1e-9), (x, y)
        hits_on_boxes += geom in terrain_ids
    assert hits_on_boxes > 50


def test_robot_standing_next_to_the_platform_never_touches_it(platform_scene, pin_model):
    model = platform_scene.model
    table = build_joint_table(model, pin_model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    data.ctrl[table.mj_actuator] = model.key("stand").qpos[table.mj_qpos]
    terrain_ids = set(platform_scene.terrain_geom_ids)
    floor_contacts = 0
    for _ in range(500):
        mujoco.mj_step(model, data)
        pairs = {(c.geom1, c.geom2) for c in data.contact[: data.ncon]}
        assert not any(g1 in terrain_ids or g2 in terrain_ids for g1, g2 in pairs)
        floor_contacts += len(pairs)
    assert floor_contacts > 0  # it does stand on the floor
    toe_tip = data.site("left_toe_tip").xpos[0]
    assert 0.0 < PLATFORM.boxes[0].center_xy[0] - PLATFORM.boxes[0].size_xy[0] / 2 - toe_tip < 0.1


def test_only_feet_and_toes_are_support_geoms(platform_scene):
    model = platform_scene.model
    ids = support_geom_ids(model)
    assert {model.geom(i).name for i in ids} == set(ROBOT_CONTACT_GEOMS)
    assert platform_scene.support_geom_ids == ids
    checked = 0
    for g in range(model.ngeom):
        expected = model.geom(g).name in ROBOT_CONTACT_GEOMS
        assert platform_scene.is_support_geom(g) == expected
        assert is_support_geom(model, g) == expected
        checked += 1
    assert checked == model.ngeom


def test_support_geoms_of_a_model_without_feet_raise_model_error():
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom size='1 1 1' type='box'/></worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match="left_foot_collision"):
        support_geom_ids(model)


def test_two_terrain_boxes_with_one_name_raise_terrain_error():
    box = TerrainBox("step", center_xy=(1.0, 0.0), size_xy=(0.3, 1.0), height=0.1)
    with pytest.raises(TerrainError, match="'step'"):
        build_scene(Terrain((box, box)))


def test_missing_scene_file_raises_model_error(tmp_path):
    with pytest.raises(ModelError, match=r"missing\.xml"):
        build_scene(PLATFORM, scene_path=tmp_path / "missing.xml")


@pytest.mark.parametrize(("size", "height"), [((1.0, 0.0), 0.1), ((1.0, 1.0), 0.0)])
def test_a_box_without_size_or_height_raises_terrain_error_naming_it(size, height):
    with pytest.raises(TerrainError, match=r"terrain box 'flat': size .* must be positive"):
        TerrainBox("flat", (0.0, 0.0), size, height)


def _dm_control_model(terrain: Terrain) -> mujoco.MjModel:
    """The scene as dm_control.mjcf built it before ``MjSpec``: parse, add the boxes, write XML, compile."""
    import xml.etree.ElementTree as ET

    mjcf = pytest.importorskip("dm_control.mjcf")
    root = mjcf.from_path(str(SCENE_PATH))
    friction = root.find("geom", "floor").friction
    for box in terrain.boxes:
        sx, sy = box.size_xy
        root.worldbody.add(
            "geom", name=f"terrain_{box.name}", type="box", contype=1, conaffinity=1, friction=friction,
            pos=[*box.center_xy, box.height / 2.0], size=[sx / 2.0, sy / 2.0, box.height / 2.0],
            material=TERRAIN_MATERIAL,
        )  # fmt: skip
    tree = ET.fromstring(root.to_xml_string())
    for element in tree.iter():
        if element.get("name", "").startswith("//unnamed_"):
            del element.attrib["name"]
    sensors = tree.find("sensor")
    for g in build_scene(terrain).fall_geoms:
        ET.SubElement(sensors, "contact", name=f"fall_contact_{g}", geom1=g, data="found")
    ET.SubElement(sensors, "clock", name=CLOCK_SENSOR)
    return mujoco.MjModel.from_xml_string(ET.tostring(tree, encoding="unicode"), root.get_assets())


@pytest.mark.parametrize("terrain", [Terrain(), PLATFORM, STAIR], ids=["flat", "platform", "stair"])
def test_the_scene_is_the_model_dm_control_compiled_array_for_array(terrain):
    """Every array of the compiled model equals the dm_control-built one's; only the materials' order
    differs (compared by name), which no physics reads."""
    ours, theirs = build_scene(terrain).model, _dm_control_model(terrain)
    material_arrays = {"geom_matid", "name_matadr", "names_map", "names"}
    compared = 0
    for name in dir(ours):
        value = getattr(ours, name)
        if name.startswith("_") or not isinstance(value, np.ndarray) or name in material_arrays:
            continue
        if name.startswith("mat_"):
            continue
        np.testing.assert_array_equal(value, getattr(theirs, name), err_msg=name)
        compared += 1
    assert compared > 200
    for g in range(ours.ngeom):
        assert ours.geom(g).name == theirs.geom(g).name
        mat_ours, mat_theirs = ours.geom_matid[g], theirs.geom_matid[g]
        assert (mat_ours < 0) == (mat_theirs < 0)
        if mat_ours >= 0:
            assert ours.material(mat_ours).name == theirs.material(mat_theirs).name
            np.testing.assert_array_equal(ours.mat_rgba[mat_ours], theirs.mat_rgba[mat_theirs])


@pytest.mark.parametrize("robot", ["lola", "talos"])
def test_the_scene_textures_are_small(robot):
    """MuJoCo builds every builtin texture at each compile: the skybox at 512 x 3072 took 50-60 ms of a
    scene's ~60 ms compile, twice per run (models/lola/CHANGELOG.md 0.1.3). All textures together stay
    under 1 MB (the 300 x 300 checker and the 64 x 384 gradient: 0.34 MB of RGB; the old skybox: 4.7 MB)."""
    from lola_sim.world.robots import flat_scene_spec

    spec, _ = flat_scene_spec(robot, None)
    model = spec.compile()
    assert model.ntex >= 2  # the floor's checker and the skybox are still there
    assert model.ntexdata < 1_000_000, f"{model.ntexdata} bytes of texture data"
