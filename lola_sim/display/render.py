"""``lola-sim render``: headless pictures of a closed-loop run (animated GIF or PNG strip), replayed from its
recording with ``mujoco.Renderer``.

The run is :func:`lola_sim.simulation.runner.run` with a recording; the frames replay the recorded joint
angles and floating-base pose (``joints/<joint>/measured``, ``world/robot/<root body>``) through MuJoCo's
kinematics in the same scene, so the picture shows exactly what was simulated. Rendering is headless: set
``MUJOCO_GL=egl`` before mujoco is imported (the command line does; :func:`render_run` sets it if unset, which
helps only when mujoco is not imported yet).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lola_sim.defaults import (
    RENDER_HEIGHT_RANGE,
    RENDER_MAX_FPS,
    RENDER_MAX_STRIP_FRAMES,
    RENDER_WIDTH_RANGE,
)
from lola_sim.recording.reader import Recording, read_recording
from lola_sim.world.scenario import Scenario
from planners.errors import ConfigError, ModelError, ReadError
from planners.frames import quat_xyzw_to_wxyz

IMAGE_SUFFIXES = (".gif", ".png")


@dataclass(frozen=True)
class RenderConfig:
    """What to render and how."""

    out: Path
    """Image to write: ``.gif`` (animation) or ``.png`` (a strip of :attr:`strip_frames` frames)."""
    method: str = "on"
    """Torso-height method of the run."""
    fps: float = 10.0
    """Frames per simulated second [1/s]."""
    width: int = 480
    """Frame width [px] (at most the scene's offscreen width, 1280)."""
    height: int = 400
    """Frame height [px] (at most 720)."""
    strip_frames: int = 4
    """Frames side by side in a PNG strip (evenly spaced over the run)."""
    max_steps: int | None = None
    """Walk only the first N commanded steps; ``None``: all."""
    robot: str = "lola"
    """The robot (``planners.robots.ROBOTS``)."""
    shadows: bool = True
    """Shadows and floor reflections (about 5x the render time per frame with the software renderer)."""
    distance: float = 3.4
    """Camera distance from the upper body [m]."""
    azimuth: float = 135.0
    """Camera azimuth [deg]: the view direction in the xy plane from +x (135: from ahead and to the right)."""
    elevation: float = -20.0
    """Camera elevation [deg]."""

    def __post_init__(self) -> None:
        if Path(self.out).suffix.lower() not in IMAGE_SUFFIXES:
            raise ConfigError("RenderConfig", "out", f"'{self.out}'", "a file ending in .gif or .png")
        if not 0.0 < self.fps <= RENDER_MAX_FPS:  # a huge rate asked for terabytes of frame times
            raise ConfigError(
                "RenderConfig", "fps", f"got {self.fps}", f"(0, {RENDER_MAX_FPS:g}] frames per second"
            )
        for name, (low, top) in (("width", RENDER_WIDTH_RANGE), ("height", RENDER_HEIGHT_RANGE)):
            value = getattr(self, name)
            if not low <= value <= top:
                raise ConfigError("RenderConfig", name, f"got {value} px", f"{low} .. {top} px")
        if not 1 <= self.strip_frames <= RENDER_MAX_STRIP_FRAMES:
            raise ConfigError(
                "RenderConfig", "strip_frames", f"got {self.strip_frames}", f"1 .. {RENDER_MAX_STRIP_FRAMES}"
            )


@dataclass(frozen=True)
class Rendered:
    """What :func:`render_run` wrote."""

    path: Path
    size: tuple[int, int]
    """Image size (width, height) [px]; a GIF's frame size."""
    frames: int
    """Frames in the file: 1 for a PNG strip (:attr:`RenderConfig.strip_frames` side by side); a GIF merges
    identical consecutive frames."""
    outcome: str
    """The run's outcome (a fall is rendered up to the fall)."""


def frame_times(t_end: float, config: RenderConfig) -> np.ndarray:
    """Simulated times [s] of the frames: every 1/fps for a GIF, ``strip_frames`` evenly spaced for a PNG."""
    times = np.arange(0.0, t_end + 1e-9, 1.0 / config.fps)
    if Path(config.out).suffix.lower() == ".png":
        times = np.linspace(0.0, t_end, config.strip_frames) if config.strip_frames > 1 else np.array([t_end])
    return times


def replay_frames(scenario: Scenario, recording: Recording, config: RenderConfig) -> list[np.ndarray]:
    """Render the recorded motion at :func:`frame_times`: a list of (height, width, 3) uint8 images.

    Raises:
        ReadError: the recording lacks the joint angles or the floating-base pose (of another robot: it
            names the robot to render it with).
        ModelError: the scene has not one free joint.
    """
    import mujoco

    from lola_sim.world.scene import build_scene

    model = build_scene(scenario.terrain, robot=config.robot).model
    data = mujoco.MjData(model)
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if len(free) != 1:
        raise ModelError(
            "the render scene", "", "", problem=f"{len(free)} free joints, expected 1 (the floating base)"
        )
    root = model.body(model.jnt_bodyid[free[0]]).name
    if f"world/robot/{root}" not in recording.transforms:
        _check_robot(recording, config.robot)
    t_pose, position, quat_xyzw = recording.pose(f"world/robot/{root}")
    joints = [
        model.joint(j).name
        for j in range(model.njnt)
        if j != free[0] and recording.has(f"joints/{model.joint(j).name}/measured")
    ]
    if not joints:
        raise ReadError(str(recording.path), "no measured joint angles to replay")
    times = frame_times(float(t_pose[-1]), config)
    angles = {name: recording.series(f"joints/{name}/measured") for name in joints}
    camera = mujoco.MjvCamera()
    camera.distance, camera.azimuth, camera.elevation = config.distance, config.azimuth, config.elevation
    frames = []
    with mujoco.Renderer(model, height=config.height, width=config.width) as renderer:
        for t in times:
            k = int(np.clip(np.searchsorted(t_pose, t), 0, len(t_pose) - 1))
            adr = model.jnt_qposadr[free[0]]
            data.qpos[adr : adr + 3] = position[k]
            data.qpos[adr + 3 : adr + 7] = quat_xyzw_to_wxyz(quat_xyzw[k])
            for name, (tj, q) in angles.items():
                data.qpos[model.joint(name).qposadr[0]] = np.interp(t, tj, q)
            mujoco.mj_kinematics(model, data)
            camera.lookat[:] = [position[k][0], position[k][1], position[k][2] - 0.15]
            renderer.update_scene(data, camera)
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                renderer.scene.flags[flag] = config.shadows
            frames.append(renderer.render().copy())
    return frames


def save_image(frames: list[np.ndarray], config: RenderConfig) -> tuple[Path, tuple[int, int], int]:
    """Write ``frames`` as a GIF (an animation) or a PNG strip (side by side); returns path, size, count.

    The image is written to a temporary file next to ``config.out`` and renamed over it: a full disk
    leaves no half image.

    Raises:
        WriteError: the image cannot be written (a full disk), naming it.
    """
    from PIL import Image

    from lola_sim.output_paths import replacing

    out = Path(config.out)
    with replacing(out, out.suffix) as tmp:  # Pillow picks the format by the suffix
        if out.suffix.lower() == ".gif":
            images = [Image.fromarray(f).quantize(colors=128) for f in frames]
            images[0].save(
                tmp,
                save_all=True,
                append_images=images[1:],
                duration=round(1000.0 / config.fps),
                loop=0,
                optimize=True,
            )
            with Image.open(tmp) as gif:  # Pillow merges identical consecutive frames (standing still)
                size, count = images[0].size, int(getattr(gif, "n_frames", 1))  # (Pillow's GIF)
        else:
            strip = np.concatenate(frames, axis=1)
            Image.fromarray(strip).save(tmp)
            size, count = (strip.shape[1], strip.shape[0]), 1
    return out, size, count


#: What ``MUJOCO_GL`` can be for headless rendering on Linux (the message of :func:`check_rendering`).
RENDERING_BACKENDS = (
    "egl (headless, the default), osmesa where libOSMesa is installed, glfw or glx with a display"
)


def check_rendering() -> None:
    """Open and close a 16 x 16 ``mujoco.Renderer`` of an empty model: before the walk, so that a
    ``MUJOCO_GL`` that cannot render here (``disable``, ``osmesa`` without libOSMesa, ``glfw`` without a
    display) is one line and exit 2, not a traceback after the walk. About 80 ms of CPU with EGL.

    Raises:
        ConfigError: no OpenGL context could be made, naming ``$MUJOCO_GL`` and what it can be.
    """
    import gc
    import sys
    import warnings

    import mujoco

    value = os.environ.get("MUJOCO_GL", "")
    unraisable = sys.unraisablehook  # a half-made GL context complains from its __del__
    sys.unraisablehook = lambda _: None
    try:
        with warnings.catch_warnings():  # GLFW warns on stderr before it fails
            warnings.simplefilter("ignore")
            try:
                with mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), height=16, width=16):
                    pass
            except Exception as exc:
                why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
                del exc
                gc.collect()  # the half-made context's __del__ runs now, under the quiet hook
                raise ConfigError(
                    "$MUJOCO_GL", "value", f"{value!r} cannot render here: {why}", RENDERING_BACKENDS
                ) from None
    finally:
        sys.unraisablehook = unraisable


def _check_robot(recording: Recording, robot: str) -> None:
    """Raise :class:`ReadError` naming the robot whose joints ``recording`` holds, when that is a registered
    robot other than ``robot`` (a render of Talos' walk as Lola's, or the other way round)."""
    from planners.errors import LolaSimError
    from planners.robots import ROBOTS, describe

    recorded = {entity.split("/")[1] for entity in recording.scalars if entity.startswith("joints/")}
    for name in ROBOTS:
        if name == robot or not recorded:
            continue
        try:
            joints = set(describe(name).joint_names)
        except LolaSimError:  # its files are not installed: it made no recording here
            continue
        if recorded <= joints:
            raise ReadError(
                str(recording.path),
                f"a recording of {name}'s walk, not {robot}'s; render it with `--robot {name}`",
            )


def render_run(scenario: Scenario, config: RenderConfig, recording_path: Path | None = None) -> Rendered:
    """Walk ``scenario`` in closed loop with a recording (or take ``recording_path``), render, save.

    Args:
        scenario: the scenario to walk (and whose terrain is drawn).
        config: method, image file, size, frame rate.
        recording_path: replay this existing recording of ``scenario`` instead of running.

    Raises:
        ConfigError: bad configuration (from :class:`RenderConfig` or the run).
        ReadError: the recording is unreadable, of another scenario, or lacks what the replay needs.
        ConfigError: ``MUJOCO_GL`` cannot render here (:func:`check_rendering`).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    check_rendering()  # before the walk
    outcome = "replayed"
    with tempfile.TemporaryDirectory(prefix="lola-sim-render-") as tmp:
        if recording_path is None:
            import lola_sim.simulation.runner as simulation

            recording_path = Path(tmp) / "run.rrd"
            run_config = simulation.RunConfig(
                scenario=scenario,
                torso_height=config.method,
                record_path=recording_path,
                max_steps=config.max_steps,
                robot=config.robot,
            )
            outcome = simulation.run(run_config).outcome
        recording = read_recording(recording_path)
        if recording.scenario not in (None, scenario.name):
            raise ReadError(
                str(recording_path),
                f"a recording of scenario '{recording.scenario}', not '{scenario.name}'; "
                f"render it with `lola-sim render {recording.scenario} --recording {recording_path}`",
            )
        frames = replay_frames(scenario, recording, config)
    path, size, count = save_image(frames, config)
    return Rendered(path=path, size=size, frames=count, outcome=outcome)
