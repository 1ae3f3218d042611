"""The walking pattern: the planning cycle's output, continuous in time (DESIGN.md "The planning cycle").

Conventions every stage shares:

* World frame x forward, y left, z up; SI units, radians.
* A *foot pose* is the pose of the sole point (MJCF site ``<side>_sole``: directly below the ankle, in the
  sole plane) with rotation ``R = Rz(yaw) @ Ry(pitch)``. ``pitch`` is the paper's foot angle phi:
  positive pitches the toe down / heel up (heel-off, rotation about the toe axis), negative lifts the toe
  (heel strike). The foot never rolls (terrain is level boxes).
* ``toe_angle`` is the toe joint angle phi_toe in the joint's own sign (negative = toe up relative to the
  foot). With the toe flat on the ground during heel-off, ``toe_angle = -pitch``.
* A *step* runs from mid double support to mid double support: ``t_start`` (paper t0), lift-off of the
  swing foot, touch-down, ``t_end`` (paper t3). Each double-support phase is split in half between the
  step before and the step after, so lift-off and touch-down both lie inside the step (the paper's t1 is
  lift-off going up and touch-down going down).
* ``torso_point`` is the paper's r_b = (x_b, y_b, z_b): the upper-body mass point m_b of the three-mass
  model (MJCF site ``torso_point``). ``com`` is the superposed CoM of m_b and the two m_f.

Every trajectory attribute is a :class:`Trajectory`: a vectorized callable ``f(t, nu=0)`` returning the
``nu``-th time derivative, as ``scipy.interpolate.PPoly`` / ``CubicSpline`` / ``BPoly`` are.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Protocol

import numpy as np

from .polynomial import derivatives


class Trajectory(Protocol):
    """A C^k function of time [s]; ``f(t, nu)`` is its ``nu``-th derivative, shape ``t.shape + value``."""

    def __call__(self, t: np.ndarray | float, nu: int = 0) -> np.ndarray: ...


@dataclass(frozen=True)
class StepCommand:
    """One commanded step, relative to the stance foot (what a scenario file lists)."""

    length: float
    """Forward advance of the swing foot past the stance foot, in the stance foot's heading frame [m]."""
    lateral: float = 0.0
    """Extra sideways displacement of the swing foot (+left) beyond the nominal step width [m]."""
    turn: float = 0.0
    """Heading change of the swing foot relative to the stance foot [rad] (+ counter-clockwise)."""
    duration: float = 0.8
    """Step time T_step [s], mid double support to mid double support (paper: 0.6 .. 1.2 s)."""
    double_support_share: float = 0.2
    """Share of ``duration`` spent in double support (half at each end of the step) [-]."""
    clearance: float = 0.06
    """Swing-foot height above the higher of the two footholds (and any edge in between) [m]."""


@dataclass(frozen=True)
class FootPose:
    """A foothold: sole-point position in world [m] and heading yaw [rad]."""

    position: np.ndarray
    yaw: float


@dataclass(frozen=True)
class Step:
    """Walking parameters p_wp of one step (planning-cycle stage 1)."""

    index: int
    """Step number in the scenario (0 = first step)."""
    swing_side: str
    """``"left"`` or ``"right"``; the other foot is the stance foot."""
    start: Mapping[str, FootPose]
    """Both feet at ``t_start``."""
    target: FootPose
    """Where the swing foot lands (z from the terrain under it)."""
    t_start: float
    t_liftoff: float
    t_touchdown: float
    t_end: float
    clearance: float
    """Swing apex above the higher foothold [m]."""
    final_torso_height: float | None = None
    """H of the ``off`` method: z_b at ``t_end`` [m]; ``None`` until stage 6 chooses it."""
    settle_time: float = 0.0
    """Standing time at the end of the step after its closing double-support half [s] (> 0 only for the
    walk's closing step: the robot comes to rest at ``t_end - settle_time`` and stays there)."""

    @property
    def stance_side(self) -> str:
        return "right" if self.swing_side == "left" else "left"

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def mid_single_support(self) -> float:
        """The paper's t2: middle of single support [s]."""
        return 0.5 * (self.t_liftoff + self.t_touchdown)

    @property
    def height_change(self) -> float:
        """Target height minus the swing foot's start height [m] (> 0 going up)."""
        return float(self.target.position[2] - self.start[self.swing_side].position[2])


@dataclass(frozen=True)
class PlannedState:
    """Position, velocity and acceleration of r_b at one instant: where a new plan must join the old (C2)."""

    t: float
    position: np.ndarray
    """r_b [m]."""
    velocity: np.ndarray
    """dr_b/dt [m/s]."""
    acceleration: np.ndarray
    """d2r_b/dt2 [m/s^2]."""


@dataclass(frozen=True)
class TorsoSolveReport:
    """What one torso-height solve did: the solver's status, the eq. (7) costs, its effort and the
    optimizer's time (the whole stage's is :attr:`TorsoHeightPlan.solve_time`).

    A field is ``None`` where the method has no such number (``constant`` solves nothing). The result file
    keeps every solve's report (``extra["torso_height_cycles"]``, :meth:`row`).
    """

    cost_initial: float | None = None
    """Eq. (7) at the start of the search (``on``: the nominal-height spline) [-]."""
    cost_final: float | None = None
    """Eq. (7) of the height returned (``on``: the 2-D model's; ``off``: the full model's; NaN when the
    height was given) [-]."""
    status: str | None = None
    """Why the solver stopped: ``on`` NLopt's result (``success``, ``ftol_reached``, ``xtol_reached``,
    ``maxeval_reached`` at the counted budget, ``maxtime_reached`` at the real-time cap, ...); ``off``
    ``converged``, ``max_candidates``, ``max_time`` or ``given``; ``nishiwaki`` ``optimal``."""
    evaluations: int | None = None
    """The solver's iterations, counted as cost evaluations (``on``: SLSQP's; ``off``: candidate heights)."""
    optimize_time: float | None = None
    """Timing: the optimizer alone, without the set-up of the 2-D problem [s] (``on``)."""
    ik_residual_max: float | None = None
    """Largest IK residual of the chosen candidate's full-model evaluation [m or rad] (``off``)."""
    max_slack: float | None = None
    """Largest slack of the softened bounds in the LP's solution [m, m/s or m/s^2] (``nishiwaki``)."""

    def row(self) -> dict[str, object]:
        """The numbers the method has (``None`` fields left out): one cycle of the result's
        ``extra["torso_height_cycles"]``."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return {name: value for name, value in values.items() if value is not None}


@dataclass(frozen=True)
class TorsoHeightPlan:
    """Stage 4's output: z_b(t), its time, the sampled quantities the recording draws, the solve's report."""

    method: str
    z_b: Trajectory
    """Torso height [m] over the horizon."""
    solve_time: float = 0.0
    """Timing: wall-clock time of the strategy [s] (the result's ``torso_optimization_time``)."""
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    """Strategy-specific samples for the recording and the figures (``t``, ``z_min``, ``z_max``, ``q_2d``,
    the knots or the candidate heights)."""
    report: TorsoSolveReport = field(default_factory=TorsoSolveReport)
    """Status, costs and effort of the solve (empty for a method that solves nothing)."""


@dataclass(frozen=True)
class Pattern:
    """The ideal walking pattern over one planning horizon (n_steps steps)."""

    steps: tuple[Step, ...]
    """The steps of the horizon; ``steps[0]`` is executed, the rest is the preview."""
    t_start: float
    t_end: float
    t_replan: float
    """When the next planning cycle starts (the end of ``steps[0]``) [s]."""
    foot_position: Mapping[str, Trajectory]
    """Sole point in world [m], per side."""
    foot_yaw: Mapping[str, Trajectory]
    foot_pitch: Mapping[str, Trajectory]
    """The paper's phi [rad], per side."""
    toe_angle: Mapping[str, Trajectory]
    """The paper's phi_toe [rad] (toe joint angle), per side."""
    torso_point: Trajectory
    """r_b(t) = (x_b, y_b, z_b) [m]."""
    com: Trajectory
    """Superposed CoM of the three-mass model [m]; what the feedback control tracks."""
    torso_yaw: Trajectory
    """Heading of the upper body [rad]."""
    zmp: Trajectory
    """Reference ZMP (x, y) [m] on the support surface."""
    contact_moments: Trajectory
    """(T_x, T_y) [N m] of eq. (1) about the world origin."""
    torso_height: TorsoHeightPlan
    contact: Mapping[str, Trajectory]
    """1.0 while a foot is (planned to be) in contact, else 0.0, per side (piecewise constant)."""
    timings: Mapping[str, float] = field(default_factory=dict)
    """Wall-clock time [s] of each stage of the cycle that made this pattern, and ``"total"``."""
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    """Numbers of the cycle beyond timings (e.g. the CoM solution's collocation times and ZMP residual)."""

    def state_at(self, t: float) -> PlannedState:
        """The planned r_b state at ``t``, for the next cycle to join C2-smoothly (one evaluation of r_b for
        the three orders where it offers ``derivatives``)."""
        position, velocity, acceleration = derivatives(self.torso_point, t, (0, 1, 2))
        return PlannedState(
            t=t,
            position=np.asarray(position),
            velocity=np.asarray(velocity),
            acceleration=np.asarray(acceleration),
        )
