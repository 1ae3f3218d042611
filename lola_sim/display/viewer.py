"""``lola-sim view``: a scenario walked in closed loop inside MuJoCo's interactive viewer (needs a display).

The loop (:func:`walk_live`) is :func:`lola_sim.simulation.runner.run` itself, through its ``on_tick`` hook.
The window shows a copy of the walk: its own model of the same scene (:func:`display_model`, named by
:func:`window_title`, since MuJoCo's viewer titles its window "MuJoCo : <model name>") and its own data,
into which the hook copies the run's joint positions at :data:`SYNC_PERIOD` and paces the run to real time.
So the run's model and data are never touched by the viewer's thread, and the window is up, the robot
standing at the start and the camera on it (:func:`follow_camera`), before the first planning cycle.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from lola_sim.defaults import DEFAULT_METHOD
from lola_sim.world.scenario import Scenario
from planners.errors import LolaSimError
from planners.robots import DEFAULT_ROBOT

if TYPE_CHECKING:
    import mujoco

#: What ``lola-sim view`` prints (exit status 2) when there is no display.
NO_DISPLAY_MESSAGE = (
    "lola-sim view needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set. Headless, use "
    "`lola-sim render SCENARIO --out walk.gif` for pictures of the walk, or "
    "`lola-sim run SCENARIO --record run.rrd` and open the Rerun recording (`.venv/bin/rerun run.rrd`) "
    "where there is a display."
)
SYNC_PERIOD = 1.0 / 60.0
"""Simulated time between two viewer syncs [s] (60 Hz)."""

CAMERA_DISTANCE = 3.4
"""Distance of the viewer's camera from the robot's upper body [m] (``lola-sim render``'s)."""
CAMERA_AZIMUTH = 110.0
"""Azimuth of the viewer's camera [deg]: looking along +y, turned 20 deg toward the start, i.e. from the
robot's right and a little ahead, so the walk goes left to right with the terrain ahead in view (135, the
render's angle, hides all but a corner of a platform 1.3 m ahead behind the picture's edge)."""
CAMERA_ELEVATION = -20.0
"""Elevation of the viewer's camera [deg] (looking down a little)."""


class NoDisplay(LolaSimError):
    """The interactive viewer was asked for where there is no display."""

    def __init__(self, message: str = NO_DISPLAY_MESSAGE) -> None:
        super().__init__(message)


def _check_display_opens() -> None:
    """Raise :class:`NoDisplay` when the configured display cannot be opened (GLFW fails to start): checked
    here, because inside MuJoCo's viewer thread the failure ends the process with exit status 1."""
    import warnings

    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # GLFW's own warning; the message below says it once
        opened = glfw.init()
    if not opened:
        where = os.environ.get("WAYLAND_DISPLAY") or os.environ.get("DISPLAY")
        raise NoDisplay(
            f"lola-sim view: the display {where!r} cannot be opened. " + NO_DISPLAY_MESSAGE.split(". ", 1)[1]
        )
    glfw.terminate()


def has_display() -> bool:
    """Whether an X11 or Wayland display is configured for this process."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def window_title(scenario: str, method: str, outcome: str | None = None) -> str:
    """What the window's title says after "MuJoCo : ": scenario, method and outcome (``walking`` until the
    run ends)."""
    return f"lola-sim view {scenario} --method {method}: {outcome or 'walking'}"


def display_model(scene_xml: str, title: str) -> mujoco.MjModel:
    """The scene of ``scene_xml`` (``Scene.xml``) compiled for the window, named ``title``: the same bodies,
    joints and geoms as the run's model, so the run's ``qpos`` shows as it is."""
    import mujoco

    spec = mujoco.MjSpec.from_string(scene_xml)
    spec.modelname = title
    return spec.compile()


def follow_camera(model: mujoco.MjModel, camera: mujoco.MjvCamera | None = None) -> mujoco.MjvCamera:
    """A camera tracking the robot's upper body (the root of its tree) from :data:`CAMERA_DISTANCE` at
    :data:`CAMERA_AZIMUTH` and :data:`CAMERA_ELEVATION`: the robot stays in the middle of the picture and
    the terrain around it in view. Sets ``camera`` (the viewer's) when given, else a new one."""
    import mujoco

    from lola_sim.world.scene import robot_root_body

    camera = mujoco.MjvCamera() if camera is None else camera
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = robot_root_body(model)
    camera.fixedcamid = -1
    camera.distance, camera.azimuth, camera.elevation = CAMERA_DISTANCE, CAMERA_AZIMUTH, CAMERA_ELEVATION
    return camera


def walk_live(
    scenario: Scenario,
    on_tick: Callable[[object, object], bool],
    method: str = DEFAULT_METHOD,
    max_steps: int | None = None,
    robot: str = DEFAULT_ROBOT,
) -> tuple[str, str]:
    """Plan and walk ``scenario`` in closed loop, calling ``on_tick(mj_model, mj_data)`` after every tick.

    This is :func:`lola_sim.simulation.runner.run` with its ``on_tick`` hook and no recording.

    Args:
        scenario: the walk.
        on_tick: called after each 1 ms tick; return ``False`` to stop (outcome ``interrupted``).
        method: torso-height method.
        max_steps: walk only the first N commanded steps; ``None``: all.
        robot: a registered robot (``planners.robots.ROBOTS``).

    Returns:
        (outcome, message): ``completed``, ``fell``, ``plan_failed`` or ``interrupted``, and why.

    Raises:
        UnknownMethod: no such torso-height method.
        LolaSimError: the scene or the closed loop cannot be built (a planning error is the outcome).
    """
    from lola_sim.simulation.runner import RunConfig, run

    config = RunConfig(
        scenario=scenario, torso_height=method, max_steps=max_steps, on_tick=on_tick, robot=robot
    )
    result = run(config)
    return result.outcome, result.message


def start_frame(
    scenario: Scenario, method: str = DEFAULT_METHOD, robot: str = DEFAULT_ROBOT
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The window's first picture: its model (:func:`display_model`, titled for ``method``) and data with the
    robot standing at the scenario's start, as the run starts it (``closed_loop.stand_at``)."""
    import mujoco

    from lola_sim.control.python_tick import stand_at
    from lola_sim.world.scene import build_scene
    from planners.robots import describe

    scene = build_scene(scenario.terrain, robot=robot)
    model = display_model(scene.xml, window_title(scenario.name, method))
    data = mujoco.MjData(model)
    ground = float(scenario.terrain.height_at(scenario.start[0], scenario.start[1]))
    data.qpos[:] = stand_at(model, describe(robot), scenario.start, ground)[0]
    mujoco.mj_forward(model, data)
    return model, data


class _Window:
    """The viewer window: its model and data (a copy of the walk), the pacing to real time."""

    def __init__(self, scenario: Scenario, method: str, speed: float, robot: str = DEFAULT_ROBOT):
        import mujoco.viewer

        self.scenario, self.method, self.speed, self.robot = scenario, method, speed, robot
        self.model, self.data = start_frame(scenario, method, robot)
        self.handle = mujoco.viewer.launch_passive(
            self.model, self.data, show_left_ui=False, show_right_ui=False
        )
        with self.handle.lock():
            follow_camera(self.model, self.handle.cam)
        self.handle.sync()
        self.wall0: float | None = None
        self.next_sync = 0.0

    def on_tick(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The run's hook: copy the walk into the window at 60 Hz and wait for real time (``speed`` x)."""
        import mujoco

        if self.wall0 is None:  # the first tick: the walk's clock starts now
            self.wall0 = time.perf_counter() - data.time / self.speed
        if not self.handle.is_running():
            return False
        if data.time >= self.next_sync:
            self.next_sync = data.time + SYNC_PERIOD
            with self.handle.lock():
                self.data.qpos[:] = data.qpos
                self.data.time = data.time
                mujoco.mj_forward(self.model, self.data)
            self.handle.sync()
            lag = data.time / self.speed - (time.perf_counter() - self.wall0)
            if lag > 0.0:
                time.sleep(lag)
        return True

    def show_outcome(self, outcome: str) -> None:
        """Retitle the window with the outcome: MuJoCo's viewer takes its title from the model it loads, so
        load the same scene named by :func:`window_title` with the last pose."""
        import mujoco

        sim = self.handle._get_sim()  # the viewer's Simulate; the Handle has no public way to reload
        if sim is None:
            return
        from lola_sim.world.scene import build_scene

        title = window_title(self.scenario.name, self.method, outcome)
        model = display_model(build_scene(self.scenario.terrain, robot=self.robot).xml, title)
        data = mujoco.MjData(model)
        data.qpos[:], data.time = self.data.qpos, self.data.time
        mujoco.mj_forward(model, data)
        sim.load(model, data, "")
        self.model, self.data = model, data
        with self.handle.lock():
            follow_camera(model, self.handle.cam)

    def wait_until_closed(self) -> None:
        while self.handle.is_running():
            self.handle.sync()
            time.sleep(0.05)
        self.handle.close()


def view(
    scenario: Scenario,
    method: str = DEFAULT_METHOD,
    max_steps: int | None = None,
    speed: float = 1.0,
    robot: str = DEFAULT_ROBOT,
) -> str:
    """Open the interactive viewer and walk ``scenario`` in it at ``speed`` x real time; returns the outcome.

    The window opens with the robot standing at the start, the camera following it; its title names the
    scenario, the method and, once the walk is over, the outcome. It stays open until it is closed.

    Raises:
        NoDisplay: no DISPLAY / WAYLAND_DISPLAY (checked before any GL library is touched), or the display
            cannot be opened.
        UnknownMethod, LolaSimError: as :func:`walk_live`.
    """
    if not has_display():
        raise NoDisplay()
    _check_display_opens()
    window = _Window(scenario, method, speed, robot)
    outcome, message = walk_live(scenario, window.on_tick, method, max_steps, robot)
    print(f"{window_title(scenario.name, method, outcome)} ({message}); close the window to quit")
    if window.handle.is_running():
        window.show_outcome(outcome)
    window.wait_until_closed()
    return outcome
