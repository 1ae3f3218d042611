"""What a run reads of the compiled loop after a tick: copies of its arrays as frame, state and output."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lola_sim.control.compiled.estimator import EstimateArrays
from lola_sim.control.compiled.stabilizer import StabilizerOutput
from planners.robot import SIDES


class CompiledFrame(NamedTuple):
    """The sensor values a run reads after a tick (copies of the compiled estimate's)."""

    t: float
    q: np.ndarray
    q_dot: np.ndarray


class CompiledState(NamedTuple):
    """The parts of :class:`~lola_sim.control.estimator.EstimatedState` a run reads (copies, world axes)."""

    t: float
    base_position: np.ndarray
    tilt: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    zmp: np.ndarray
    contact: dict[str, bool]
    foot_position: dict[str, np.ndarray]
    foot_force: dict[str, np.ndarray]
    foot_torque: dict[str, np.ndarray]


class CompiledOutput(NamedTuple):
    """The parts of :class:`~lola_sim.control.controller.ControllerOutput` a run reads (copies)."""

    joint_targets: np.ndarray
    com_reference: np.ndarray
    com_target: np.ndarray
    zmp_reference: np.ndarray
    zmp_desired: np.ndarray
    ik_residual: float
    reference_index: int


def frame_snapshot(t: float, e: EstimateArrays) -> CompiledFrame:
    """The encoders of the estimate ``e`` at time ``t`` [s]."""
    return CompiledFrame(t, e.frame_q.copy(), e.frame_q_dot.copy())


def state_snapshot(t: float, e: EstimateArrays) -> CompiledState:
    """The estimate ``e`` at time ``t`` [s], per-side arrays as dicts by side name."""
    per_side = {s: i for i, s in enumerate(SIDES)}
    return CompiledState(
        t=t,
        base_position=e.base.copy(),
        tilt=e.tilt.copy(),
        com=e.com.copy(),
        com_velocity=e.com_velocity.copy(),
        zmp=e.zmp.copy(),
        contact={s: bool(e.contact[i]) for s, i in per_side.items()},
        foot_position={s: e.foot_position[i].copy() for s, i in per_side.items()},
        foot_force={s: e.foot_force[i].copy() for s, i in per_side.items()},
        foot_torque={s: e.foot_torque[i].copy() for s, i in per_side.items()},
    )


def output_snapshot(targets: np.ndarray, out: StabilizerOutput, residual: float, k: int) -> CompiledOutput:
    """The joint targets [rad], the stabilizer's output, the IK residual and the reference index of a tick."""
    return CompiledOutput(
        joint_targets=targets.copy(),
        com_reference=out.com_reference.copy(),
        com_target=out.com_target.copy(),
        zmp_reference=out.zmp_reference.copy(),
        zmp_desired=out.zmp_desired.copy(),
        ik_residual=residual,
        reference_index=k,
    )
