"""The 1 kHz stabilizing controller: inclination, foot force/moment admittance, CoM tracking, whole-body IK.

Hybrid force/position control as on Lola (LOLA_SPEC.md section 8.3, DESIGN.md "Feedback control"). Every
tick, from the estimated state (sensors only) and the pattern sampled at that tick:

(a) inclination control: the upper-body tilt error (roll, pitch) corrects the desired contact moments,
    dT = -(K_p theta + K_d theta_dot), i.e. shifts the desired ZMP by dT / F_z;
(c) CoM tracking: the divergent component of motion (DCM) xi = c + c_dot / omega feeds back into the
    desired ZMP, p_d = p_ref + K_xi (xi - xi_ref) + dp_tilt, and a leaky integral of the CoM error shifts
    the CoM target of the IK;
(b) force/moment control: p_d is split between the contact feet (force share alpha along the line between
    the soles, the rest as a common CoP offset, clamped to the part of each sole that touches: the toe
    segment of a heel-up foot, force_control.SoleRegion); each contact foot is rotated
    (roll, pitch) and, in double support, lifted or lowered against the other, by a leaky, limited
    admittance law on the low-passed measured wrench: d(phi)/dt = K_T (T_meas - T_des) - phi / T_leak;
(d) whole-body IK (planners.ik.WholeBodyIK.track: one step warm-started from the last tick) turns the
    modified CoM, foot and torso targets into joint position targets for the position actuators.

The IK works in its own copy of the world, shifted by the measured foothold errors (lola_sim.control.support);
the joint targets carry the feedback only through the modified targets. Torque sign conventions (ground
reaction moment about the sole point, foot heading frame): T_x = p_y F_z, T_y = -p_x F_z for a CoP
offset (p_x, p_y).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from lola_sim.control.estimator import EstimatedState
from lola_sim.control.force_control import (
    AdmittanceGains,
    FootAdmittance,
    SolePlacement,
    SoleRegion,
    distribute_zmp,
    roll_pitch_matrix,
)
from lola_sim.control.reference import ReferenceSamples
from lola_sim.control.support import SupportOffsets
from planners.errors import UsageError
from planners.ik import IKResult, IKStep, WholeBodyIK
from planners.ik_config import IKConfig
from planners.ik_targets import IKTargets
from planners.robot import SIDES, RobotDescription
from planners.validate import check_fields

# ---- The stabilizer's configuration: the validated gains and limits.

#: The controller IK's lower clamp of the knees [rad] (IKConfig.min_knee_flexion): 2 deg, above the
#: hyperextended hardware limits, so that a leg stretched for a moment comes back bent (DESIGN_NOTES.md).
MIN_KNEE_FLEXION = 0.035


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and limits of the stabilizer (defaults: tuned for the Lola-like model at 1 kHz)."""

    tilt_kp: float = 600.0
    """(a) Contact-moment correction per rad of upper-body tilt error [N m/rad]."""
    tilt_kd: float = 60.0
    """(a) Contact-moment correction per rad/s of tilt rate [N m s/rad]."""
    dcm_gain: float = 2.0
    """(c) Desired-ZMP shift per metre of DCM error, K_xi [-] (0 disables); why 2.0: docs/DESIGN_NOTES.md."""
    com_gain: float = 2.0
    """(c) Integral gain of the CoM error into the IK's CoM target [1/s]."""
    com_leak: float = 0.5
    """(c) Leak rate of the CoM-target correction [1/s]."""
    com_correction_limit: float = 0.03
    """(c) Largest horizontal CoM-target correction [m]."""
    zmp_margin: float = 0.015
    """(b) Desired CoPs stay this far inside the sole's edges [m]."""
    foot_moment_gain: float = 0.006
    """(b) Foot-rotation admittance K_T [rad/(N m s)]."""
    foot_rotation_leak: float = 2.0
    """(b) Leak rate of the foot rotation back to the plan, 1 / T_leak [1/s]."""
    foot_rotation_limit: float = 0.1
    """(b) Largest foot roll or pitch modification [rad]."""
    foot_force_gain: float = 1e-4
    """(b) Foot-height admittance on the vertical force difference of the two feet [m/(N s)]."""
    foot_height_leak: float = 2.0
    """(b) Leak rate of the height modification [1/s]."""
    foot_height_limit: float = 0.03
    """(b) Largest foot height modification [m]."""
    swing_leak: float = 10.0
    """(b) Leak rate of the modifications of a foot without contact [1/s]."""
    track_footholds: bool = True
    """Shift the IK frame by the measured foothold errors (lola_sim.control.support) so that contact feet stay
    where they stand and the next foothold lands on its planned world position."""
    foothold_offset_decay: float = 5.0
    """How fast a swinging foot's foothold offset returns to zero [1/s]."""
    wrench_cutoff: float = 50.0
    """Cut-off of the first-order low-pass on the measured foot wrenches [Hz]."""
    ik_iterations: int = 1
    """(d) Gauss-Newton iterations of the whole-body IK per tick (warm-started)."""
    ik: IKConfig = field(
        default_factory=lambda: IKConfig(
            foot_position_weight=100.0, foot_rotation_weight=100.0, min_knee_flexion=MIN_KNEE_FLEXION
        )
    )
    """(d) Task weights of the IK. The soles weigh 100x the CoM and torso: when a target is out of reach (a
    joint at its limit), the CoM and torso give way, never a standing foot (which would tip the robot)."""
    ik_tolerance: float = 1e-7
    """(d) IK stops early below this task error [m or rad]."""
    dt: float = 0.001
    """Controller tick [s]."""

    def __post_init__(self) -> None:
        # Every gain, leak, limit and cut-off a finite number >= 0 (a None or text gain never reaches a tick);
        # the tick and the IK iterations bounded, as they set the time a run takes.
        ranges = {f.name: (0.0, None) for f in fields(self)}
        check_fields(self, {**ranges, "dt": (1e-4, 0.01), "ik_iterations": (1, 50)})

    def admittance_gains(self) -> AdmittanceGains:
        """(b) The gains of :class:`lola_sim.control.force_control.FootAdmittance` this configuration sets."""
        return AdmittanceGains(
            moment_gain=self.foot_moment_gain,
            rotation_leak=self.foot_rotation_leak,
            rotation_limit=self.foot_rotation_limit,
            force_gain=self.foot_force_gain,
            height_leak=self.foot_height_leak,
            height_limit=self.foot_height_limit,
            swing_leak=self.swing_leak,
            dt=self.dt,
        )


class ControllerOutput(NamedTuple):
    """What one tick commands, plus the intermediate quantities the recording and the result use.

    A NamedTuple (immutable, built every tick at less than half the cost of a frozen dataclass)."""

    joint_targets: np.ndarray
    """Position-actuator targets [rad], (24,) in ``robot.joint_names`` order."""
    q_ik: np.ndarray
    """The IK configuration (the IK frame of lola_sim.control.support) the targets come from."""
    com_reference: np.ndarray
    """Planned CoM [m]."""
    com_target: np.ndarray
    """CoM target handed to the IK (plan plus correction, in the IK frame of lola_sim.control.support) [m]."""
    zmp_reference: np.ndarray
    """Planned ZMP (x, y) [m]."""
    zmp_desired: np.ndarray
    """Desired ZMP after inclination and DCM feedback (x, y) [m]."""
    ik_residual: float
    """Largest IK task error after this tick's iterations [m or rad]. With the default single iteration it is
    linearized at the warm start (``planners.ik.IKStep``): it leaves out the step's second-order
    terms, which matter only when a target jumps (a touch-down shifting the IK frame)."""
    reference_index: int
    """Index of the reference sample this tick tracked (``reference.index(state.t)``): every planned
    quantity logged for the tick comes from this sample."""


class _Columns(NamedTuple):
    """The reference samples the controller reads as floats every tick, as Python lists: one ``tolist`` per
    planning cycle instead of a view plus a conversion per tick and quantity. Kept as columns (one list
    per coordinate, ``com[1][k]`` is the y of sample k): a list per sample would be thousands of objects
    per cycle for the garbage collector."""

    com: list[list[float]]
    com_velocity: list[list[float]]
    zmp: list[list[float]]
    foot_position: dict[str, list[list[float]]]
    toe_angle: dict[str, list[float]]
    sole_x_cut: dict[str, list[list[float]]]
    """(lo, hi) columns per side; empty lists: nothing cut."""

    @classmethod
    def of(cls, ref: ReferenceSamples) -> _Columns:
        return cls(
            com=ref.com.T.tolist(),
            com_velocity=ref.com_velocity.T.tolist(),
            zmp=ref.zmp.T.tolist(),
            foot_position={s: ref.foot_position[s].T.tolist() for s in SIDES},
            toe_angle={s: np.asarray(ref.toe_angle[s], dtype=float).tolist() for s in SIDES},
            sole_x_cut={s: ref.sole_x_cut[s].T.tolist() if ref.sole_x_cut else [] for s in SIDES},
        )


class WalkingController:
    """The stabilizer of the module docstring; :meth:`set_reference` after each planning cycle."""

    # B008: ControllerConfig is a frozen dataclass, so one shared default instance is safe.
    def __init__(self, robot: RobotDescription, config: ControllerConfig = ControllerConfig()):
        self.robot, self.config = robot, config
        self.ik = WholeBodyIK(robot, config.ik)
        self._joint_q = self.ik.kinematics.joint_q_index
        self._ref: ReferenceSamples | None = None
        self._columns: _Columns | None = None
        self._q_ik: np.ndarray | None = None
        self._region = SoleRegion.of(robot, config.zmp_margin)
        self.admittance = FootAdmittance(config.admittance_gains())
        self.support = SupportOffsets(config.foothold_offset_decay, config.dt)
        self._alpha_wrench = 1.0 - math.exp(-2.0 * math.pi * config.wrench_cutoff * config.dt)
        self.ik_time = 0.0
        """Wall-clock time [s] of the last tick's IK (targets and step), for the timing breakdown."""
        self.reset_feedback()

    def reset_feedback(self) -> None:
        """Zero every feedback state (admittance, CoM integral, wrench filters)."""
        self.admittance.reset()
        self.support.reset()
        self._dc = [0.0, 0.0]  # CoM target correction (x, y) [m]
        self._wrench = {s: [0.0, 0.0, 0.0] for s in SIDES}  # filtered (T_x, T_y, F_z), heading frame

    @property
    def reference(self) -> ReferenceSamples | None:
        """The pre-sampled pattern in use."""
        return self._ref

    def set_reference(self, reference: ReferenceSamples) -> None:
        """Use a new pre-sampled pattern from now on (after a planning cycle)."""
        self._ref = reference
        self._columns = _Columns.of(reference)

    @property
    def q_ik(self) -> np.ndarray | None:
        """The last tick's IK configuration, the next one's warm start (``None`` before :meth:`reset`)."""
        return self._q_ik

    def reset(self, q_ik: np.ndarray) -> None:
        """Warm start of the IK: a Pinocchio configuration in the pattern's world frame."""
        self._q_ik = np.array(q_ik, dtype=float)
        self.reset_feedback()

    def update(self, state: EstimatedState) -> ControllerOutput:
        """One tick: the joint targets for the estimated state at ``state.t``.

        Raises:
            UsageError: called before :meth:`set_reference` and :meth:`reset`.
        """
        if self._ref is None or self._columns is None or self._q_ik is None:
            raise UsageError("WalkingController.update called before set_reference and reset")
        cfg, ref, col = self.config, self._ref, self._columns
        first, second = SIDES  # per-side dicts written out: a comprehension costs a call every tick
        k = ref.index(state.t)
        force = self._filter_wrenches(state, ref, k)
        f_total = max(force[first][2] + force[second][2], 1.0)
        (x1, y1, _), (x2, y2, _) = col.foot_position[first], col.foot_position[second]
        planned = {first: (x1[k], y1[k]), second: (x2[k], y2[k])}
        if cfg.track_footholds:
            self.support.update(state, planned, {first: force[first][2], second: force[second][2]})
        offset = self.support.offset

        # (a) inclination control: desired contact moments from the tilt, as a ZMP shift (heading frame).
        (roll, pitch), (roll_rate, pitch_rate) = state.tilt.tolist(), state.tilt_rate.tolist()
        dtx = -(cfg.tilt_kp * roll + cfg.tilt_kd * roll_rate)
        dty = -(cfg.tilt_kp * pitch + cfg.tilt_kd * pitch_rate)
        cy, sy = ref.torso_cos[k], ref.torso_sin[k]
        dpx_h, dpy_h = -dty / f_total, dtx / f_total
        # (c) DCM feedback into the desired ZMP and the CoM integral.
        omega = ref.omega[k]
        (com_x, com_y, com_z), (com_vx, com_vy, _) = col.com, col.com_velocity
        cx, cy_, cz, vx, vy = com_x[k], com_y[k], com_z[k], com_vx[k], com_vy[k]
        (mx, my, _), (mvx, mvy, _) = state.com.tolist(), state.com_velocity.tolist()
        ex, ey, evx, evy = mx - cx, my - cy_, mvx - vx, mvy - vy
        zx, zy = col.zmp[0][k], col.zmp[1][k]
        px = zx + cfg.dcm_gain * (ex + evx / omega) + cy * dpx_h - sy * dpy_h
        py = zy + cfg.dcm_gain * (ey + evy / omega) + sy * dpx_h + cy * dpy_h
        lim = cfg.com_correction_limit
        dc = self._dc
        dc[0] = min(lim, max(-lim, dc[0] + cfg.dt * (-cfg.com_gain * ex - cfg.com_leak * dc[0])))
        dc[1] = min(lim, max(-lim, dc[1] + cfg.dt * (-cfg.com_gain * ey - cfg.com_leak * dc[1])))

        # (b) force distribution and admittance.
        soles = {}
        for s in SIDES:
            if state.contact[s]:
                (x, y), o, cut = planned[s], offset[s], col.sole_x_cut[s]
                soles[s] = SolePlacement(
                    x + o[0], y + o[1], ref.foot_cos[s][k], ref.foot_sin[s][k], col.toe_angle[s][k],
                    *((cut[0][k], cut[1][k]) if cut else ()),
                )  # fmt: skip
        self.admittance.update(distribute_zmp((px, py), f_total, soles, self._region), force)

        # (d) whole-body IK on the modified targets.
        shift = self.support.shift
        com_target = np.array([cx + dc[0] - shift[0], cy_ + dc[1] - shift[1], cz])
        t_ik = time.perf_counter()
        result: IKStep | IKResult
        if cfg.ik_iterations == 1:  # the default: one step, no second model evaluation for the residual
            foot_position, foot_rotation = self._modified_feet(k)
            result = self.ik.track(
                self._q_ik,
                com_target,
                ref.torso_rotation[k],
                foot_position,
                foot_rotation,
                {first: col.toe_angle[first][k], second: col.toe_angle[second][k]},
                t=state.t,
            )
        else:
            result = self.ik.solve(
                self._targets(k, com_target),
                self._q_ik,
                max_iterations=cfg.ik_iterations,
                tolerance=cfg.ik_tolerance,
                t=state.t,
            )
        self._q_ik = result.q
        self.ik_time = time.perf_counter() - t_ik
        return ControllerOutput(
            joint_targets=result.q[self._joint_q],
            q_ik=result.q,
            com_reference=ref.com[k],
            com_target=com_target,
            zmp_reference=ref.zmp[k],
            zmp_desired=np.array([px, py]),
            ik_residual=result.residual,
            reference_index=k,
        )

    def converged_ik(self, q_init: np.ndarray, t: float) -> np.ndarray:
        """The IK of the unmodified reference at ``t`` [s], iterated to convergence from ``q_init``.

        Raises:
            LolaSimError: no reference yet.
            IKNotConverged: the reference is not reachable from ``q_init``.
        """
        if self._ref is None:
            raise UsageError("WalkingController.converged_ik called before set_reference")
        k = self._ref.index(t)
        targets = self._targets(k, self._ref.com[k], modified=False)
        return self.ik.solve_or_raise(targets, q_init, max_iterations=200, tolerance=1e-9, t=t).q

    def joint_targets_now(self) -> np.ndarray:
        """Joint angles [rad] of the current IK configuration (24,), for the first tick's actuators.

        Raises:
            UsageError: called before :meth:`reset`.
        """
        if self._q_ik is None:
            raise UsageError("WalkingController.joint_targets_now called before reset")
        return self._q_ik[self._joint_q]

    # ------------------------------------------------------------------ internals
    def _modified_feet(self, k: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Sole targets of sample ``k`` in the IK frame with the admittance modifications: positions [m] and
        orientations per side (what :meth:`_targets` puts into its :class:`IKTargets`)."""
        ref, col = self._loaded("_modified_feet")
        admittance, offset = self.admittance, self.support.offset
        d0, d1 = self.support.shift
        position, rotation = {}, {}
        for s in SIDES:
            xs, ys, zs = col.foot_position[s]
            x, y, z = xs[k], ys[k], zs[k]
            o = offset[s]
            position[s] = np.array((x + (o[0] - d0), y + (o[1] - d1), z + admittance.height(s)))
            # .dot: the same product as @, with less call overhead on (3, 3) arrays
            rotation[s] = ref.foot_rotation[s][k].dot(roll_pitch_matrix(*admittance.rotation[s]))
        return position, rotation

    def _targets(self, k: int, com_target: np.ndarray, modified: bool = True) -> IKTargets:
        """IK targets of sample ``k``: CoM target, torso heading, soles with the admittance modifications of
        :meth:`_modified_feet` (``modified``) or as planned."""
        ref, col = self._loaded("_targets")
        if modified:
            foot_position, foot_rotation = self._modified_feet(k)
        else:
            foot_position = {s: ref.foot_position[s][k].copy() for s in SIDES}
            foot_rotation = {s: ref.foot_rotation[s][k] for s in SIDES}
        return IKTargets(
            com=com_target,
            torso_rotation=ref.torso_rotation[k],
            foot_position=foot_position,
            foot_rotation=foot_rotation,
            toe_angle={s: col.toe_angle[s][k] for s in SIDES},
        )

    def _loaded(self, caller: str) -> tuple[ReferenceSamples, _Columns]:
        """The reference and its columns (:meth:`set_reference`).

        Raises:
            UsageError: no reference yet.
        """
        if self._ref is None or self._columns is None:
            raise UsageError(f"WalkingController.{caller} called before set_reference")
        return self._ref, self._columns

    def _filter_wrenches(
        self, state: EstimatedState, ref: ReferenceSamples, k: int
    ) -> dict[str, list[float]]:
        """Low-pass the measured (T_x, T_y, F_z) of each foot, moments in the foot's heading frame."""
        a = self._alpha_wrench
        for s in SIDES:
            tx, ty, _ = state.foot_torque[s].tolist()
            fz = state.foot_force[s].item(2)
            c, sn = ref.foot_cos[s][k], ref.foot_sin[s][k]
            w = self._wrench[s]
            w[0] += a * (c * tx + sn * ty - w[0])
            w[1] += a * (-sn * tx + c * ty - w[1])
            w[2] += a * (fz - w[2])
        return self._wrench
