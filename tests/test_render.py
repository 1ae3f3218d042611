"""lola-sim render: headless frames of a recorded walk as a PNG strip or an animated GIF of the right size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from synthetic_runs import write_run

from lola_sim.cli import commands as cli
from lola_sim.display.render import RenderConfig, frame_times, render_run
from lola_sim.world.scenario import load_scenario
from planners.errors import ConfigError

SMALL = dict(width=160, height=120, shadows=False)


@pytest.fixture(scope="module")
def swaying(tmp_path_factory, scene_model, robot) -> Path:
    path = tmp_path_factory.mktemp("render") / "sway.rrd"
    write_run(path, scene_model, robot, duration=1.0, velocity_amplitude=0.2)  # moves: no two frames alike
    return path


def test_png_strip_holds_the_frames_side_by_side(tmp_path, swaying):
    config = RenderConfig(out=tmp_path / "strip.png", strip_frames=3, **SMALL)
    rendered = render_run(load_scenario("flat_walk"), config, recording_path=swaying)
    image = np.asarray(Image.open(rendered.path).convert("RGB"))
    assert rendered.size == (3 * 160, 120) and image.shape == (120, 480, 3)
    assert rendered.frames == 1 and rendered.outcome == "replayed"
    for k in range(3):  # every frame shows something: not one flat colour
        assert image[:, 160 * k : 160 * (k + 1)].std() > 5.0


def test_gif_has_one_frame_per_1_over_fps_seconds(tmp_path, swaying):
    # 7 fps: no two consecutive poses of the 1 Hz sway are alike (Pillow would merge them)
    config = RenderConfig(out=tmp_path / "walk.gif", fps=7.0, **SMALL)
    rendered = render_run(load_scenario("flat_walk"), config, recording_path=swaying)
    with Image.open(rendered.path) as gif:
        assert gif.size == (160, 120) and gif.n_frames == rendered.frames
    assert rendered.frames == len(frame_times(1.0, config)) == 8


def test_render_of_a_closed_loop_walk_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "walk.png"
    args = ["render", "flat_walk", "--steps", "1", "--out", str(out), "--width", "200", "--height", "100"]
    status = cli.main([*args, "--frames", "2", "--fast", "--method", "on"])
    assert status == 0  # the one-step walk completes; a fall (exit 1) would still render, and fail here
    assert Image.open(out).size == (400, 100)
    assert f"{out}: 400 x 100 px" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("out", "walk.jpg"),
        ("fps", 0.0),
        ("fps", 1e11),
        ("width", 4000),
        ("strip_frames", 0),
        ("strip_frames", 10**11),
    ],
)
def test_bad_render_configuration_is_a_config_error(field, value):
    kwargs = {"out": Path("walk.gif"), field: Path(value) if field == "out" else value}
    with pytest.raises(ConfigError, match=field):
        RenderConfig(**kwargs)


def test_bad_render_output_exits_2(tmp_path, capsys):
    assert cli.main(["render", "flat_walk", "--out", str(tmp_path / "walk.jpg")]) == 2
    assert ".gif or .png" in capsys.readouterr().err
