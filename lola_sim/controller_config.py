"""The stabilizer's configuration: ControllerConfig, the validated gains and limits of lola_sim.controller."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from planners.ik_config import IKConfig
from planners.validate import check_fields

from .force_control import AdmittanceGains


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
    """Shift the IK frame by the measured foothold errors (lola_sim.support) so that contact feet stay
    where they stand and the next foothold lands on its planned world position."""
    foothold_offset_decay: float = 5.0
    """How fast a swinging foot's foothold offset returns to zero [1/s]."""
    wrench_cutoff: float = 50.0
    """Cut-off of the first-order low-pass on the measured foot wrenches [Hz]."""
    ik_iterations: int = 1
    """(d) Gauss-Newton iterations of the whole-body IK per tick (warm-started)."""
    ik: IKConfig = field(
        default_factory=lambda: IKConfig(foot_position_weight=100.0, foot_rotation_weight=100.0)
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
        """(b) The gains of :class:`lola_sim.force_control.FootAdmittance` this configuration sets."""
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
