"""Test helper: a shipped scenario walked tick by tick by the Python closed loop, replanned as run() does."""

from __future__ import annotations

from lola_sim.control.controller import ControllerConfig
from lola_sim.control.python_tick import ClosedLoop, stand_at
from lola_sim.control.reference import sample_pattern
from lola_sim.world.scenario import load_scenario
from lola_sim.world.scene import build_scene
from planners.generator import PatternGenerator, PlannerConfig
from planners.robot import RobotDescription


class PythonWalk:
    """The Python loop (``loop``) reset at the scenario's start (sole poses ``feet``); :meth:`tick` walks one
    tick, after a planning cycle when one is due. The compiled tick's tests run their compiled twin beside
    it, on the same states."""

    def __init__(
        self, robot: RobotDescription, scenario: str = "flat_walk", config: ControllerConfig | None = None
    ):
        self.config = ControllerConfig() if config is None else config
        self.scenario = load_scenario(scenario, robot)
        s = self.scenario
        self.scene = build_scene(s.terrain)
        self.loop = ClosedLoop(self.scene, robot, self.config)
        ground = float(s.terrain.height_at(s.start[0], s.start[1]))
        self.qpos, self.feet = stand_at(self.scene.model, robot, s.start, ground)
        planner = PlannerConfig(n_steps=2, torso_height="constant", step_width=s.step_width)
        self.generator = PatternGenerator(
            robot, s.terrain, s.steps, self.feet, s.first_swing, planner, settle_time=s.settle_time
        )
        self.pattern = self.generator.first_pattern()
        self.loop.reset(self.qpos, self.feet, sample_pattern(self.pattern, 0.0, dt=self.config.dt))

    def replan_if_due(self) -> None:
        """A planning cycle when one is due now (as ``lola_sim.simulation.runner.run`` does before a tick)."""
        loop, dt = self.loop, self.config.dt
        t = loop.time
        if t >= self.pattern.t_replan - 0.5 * dt:
            self.pattern = self.generator.next_pattern(self.pattern)
            loop.set_reference(sample_pattern(self.pattern, t, dt=dt))

    def tick(self) -> None:
        """:meth:`replan_if_due`, then one tick of the loop."""
        self.replan_if_due()
        self.loop.step()
