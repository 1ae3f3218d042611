"""lola-sim view: without a display it exits 2 and says what to use instead; the live loop it drives."""

from __future__ import annotations

import pytest

from lola_sim.cli import commands as cli
from lola_sim.display.viewer import NO_DISPLAY_MESSAGE, NoDisplay, has_display, view, walk_live
from lola_sim.world.scenario import load_scenario
from planners.errors import UnknownMethod


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_view_without_a_display_exits_2_and_suggests_render_and_rerun(no_display, capsys):
    assert cli.main(["view", "flat_walk"]) == 2
    err = capsys.readouterr().err
    assert NO_DISPLAY_MESSAGE in err
    assert "DISPLAY" in err and "lola-sim render" in err and "--record" in err


def test_view_raises_no_display_before_building_anything(no_display):
    assert not has_display()
    with pytest.raises(NoDisplay):
        view(load_scenario("flat_walk"))


def test_a_wayland_display_counts(monkeypatch, no_display):
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert has_display()


def test_live_loop_calls_back_every_tick_and_stops_when_asked():
    ticks = []

    def on_tick(model, data) -> bool:
        ticks.append(float(data.time))
        return len(ticks) < 50

    outcome, message = walk_live(load_scenario("flat_walk"), on_tick, method="constant", max_steps=1)
    assert outcome == "interrupted" and "stopped at t=0.050 s" in message
    assert len(ticks) == 50 and ticks[0] == pytest.approx(0.001) and ticks[-1] == pytest.approx(0.050)


def test_live_loop_rejects_an_unknown_method():
    with pytest.raises(UnknownMethod):
        walk_live(load_scenario("flat_walk"), lambda m, d: True, method="tallest")


def _in_frame(model, data, width: int = 640, height: int = 400) -> tuple[dict[int, int], float]:
    """Pixels per geom id seen by the viewer's camera (segmentation rendering, offscreen, the window's
    aspect ratio), and the mean image column [0..1] of the robot's pixels."""
    import mujoco
    import numpy as np

    from lola_sim.display.viewer import follow_camera

    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, follow_camera(model))
        seg = renderer.render()
    geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
    ids, counts = np.unique(seg[..., 0][geom], return_counts=True)
    robot = _robot_geoms(model)
    columns = np.nonzero(geom & np.isin(seg[..., 0], list(robot)))[1]
    return dict(zip(ids.tolist(), counts.tolist(), strict=True)), float(columns.mean() / width)


def _robot_geoms(model) -> set[int]:
    from lola_sim.world.scene import robot_bodies

    bodies = robot_bodies(model)
    return {g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_group[g] <= 2}


def _terrain_geoms(model) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom(g).name.startswith("terrain_")]


TERRAIN_SCENARIOS = ["platform_12_5", "step_up_7_5", "stairs", "podium"]


@pytest.mark.parametrize("name", TERRAIN_SCENARIOS)
def test_the_first_frame_shows_the_robot_in_the_middle_and_the_terrain(name):
    from lola_sim.display.viewer import start_frame

    model, data = start_frame(load_scenario(name))
    seen, robot_column = _in_frame(model, data)
    robot = _robot_geoms(model)
    assert sum(seen.get(g, 0) for g in robot) > 5000, "the robot fills a good part of the frame"
    assert 0.3 < robot_column < 0.7, robot_column
    terrain = _terrain_geoms(model)
    pixels = {model.geom(g).name: seen.get(g, 0) for g in terrain}
    assert terrain and sum(pixels.values()) > 5000, pixels  # a good part of the terrain ahead
    assert model.names.split(b"\0")[0].decode() == f"lola-sim view {name} --method on: walking"


def test_the_camera_follows_the_robot_onto_the_platform():
    """The walk's pose at t = 6 s (on the platform, about 2 m from the start) copied into the window's model
    as the viewer does: the robot still in the middle of the frame, the platform under it."""
    import mujoco

    from lola_sim.display.viewer import start_frame

    scenario = load_scenario("platform_12_5")
    poses = []

    def on_tick(model, data) -> bool:
        poses.append(data.qpos.copy())
        return data.time < 6.0

    outcome, _ = walk_live(scenario, on_tick)
    assert outcome == "interrupted"
    model, data = start_frame(scenario)
    start_x = float(data.qpos[0])
    data.qpos[:] = poses[-1]
    mujoco.mj_forward(model, data)
    assert data.qpos[0] - start_x > 1.5  # walked on
    seen, robot_column = _in_frame(model, data)
    assert sum(seen.get(g, 0) for g in _robot_geoms(model)) > 5000
    assert 0.3 < robot_column < 0.7, robot_column
    assert seen.get(model.geom("terrain_platform").id, 0) > 2000


def test_the_window_title_names_scenario_method_and_outcome():
    from lola_sim.display.viewer import window_title

    assert window_title("stairs", "off") == "lola-sim view stairs --method off: walking"
    assert window_title("stairs", "off", "fell") == "lola-sim view stairs --method off: fell"
