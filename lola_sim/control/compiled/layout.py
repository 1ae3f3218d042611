"""The compiled tick's argument and output layout, written down once: the entries of the stabilizer's gains
array, the groups of :func:`~lola_sim.control.compiled.stabilizer.stabilize`'s arguments, and the tuple
:func:`~lola_sim.control.compiled.tick.control_tick` takes after the time.

Compiled functions take plain arrays and tuples of arrays (a NamedTuple argument costs about four times as
much to pass), so their arguments are positional. Every array, tuple and index of that layout is built from
the names here (``stabilizer_gains``, ``TickArguments``, the index constants of the compiled modules), and
``tests/test_compiled_layout.py`` holds the compiled functions' parameter lists to them: a field added in one
place and not in the other fails there, not as a wrong number in a walk.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: The stabilizer's ``gains`` array (float64), in order: tilt feedback (a) [N m/rad], [N m s/rad]; DCM gain
#: [-], CoM integral gain [1/s], its leak [1/s] and limit [m] (c); the tick dt [s]; the sole region (b): x
#: range and half width [m]; the wrench low-pass alpha [-]; the foothold-offset decay per tick [-]; the
#: admittance gains (moment, rotation leak and limit, force, height leak and limit, swing leak); whether
#: footholds are tracked (1.0 or 0.0); the sole region's toe segment: toe axis x, toe length, margin [m].
GAIN_NAMES = (
    "tilt_kp",
    "tilt_kd",
    "dcm_gain",
    "com_gain",
    "com_leak",
    "com_correction_limit",
    "dt",
    "region_x_min",
    "region_x_max",
    "region_half_width",
    "wrench_alpha",
    "support_keep",
    "moment_gain",
    "rotation_leak",
    "rotation_limit",
    "force_gain",
    "height_leak",
    "height_limit",
    "swing_leak",
    "track_footholds",
    "toe_axis_x",
    "toe_length",
    "region_margin",
)
#: Index of each gain in the array.
GAIN = {name: i for i, name in enumerate(GAIN_NAMES)}


def gains_array(values: dict[str, float]) -> np.ndarray:
    """The gains array of ``values`` (one per name of :data:`GAIN_NAMES`, no other).

    Raises:
        KeyError: a name is missing or unknown (a programming error in the layout's one caller).
    """
    unknown = set(values) - set(GAIN_NAMES)
    if unknown:
        raise KeyError(f"not gains of the compiled stabilizer: {sorted(unknown)}")
    return np.array([float(values[name]) for name in GAIN_NAMES])


#: The fields of ``EstimateArrays`` the stabilizer reads, in the order of its first arguments after ``t``.
STABILIZER_ESTIMATE = (
    "tilt",
    "tilt_rate",
    "com",
    "com_velocity",
    "contact",
    "foot_position",
    "foot_force",
    "foot_torque",
)

#: The fields of ``ReferenceArrays`` the stabilizer reads, in the order of its arguments after the estimate's
#: (the torso point and rotation go to the log and the IK instead).
STABILIZER_REFERENCE = (
    "t0",
    "dt",
    "n",
    "com",
    "com_velocity",
    "zmp",
    "omega",
    "torso_cos",
    "torso_sin",
    "foot_position",
    "foot_rotation",
    "foot_cos",
    "foot_sin",
    "toe_angle",
    "sole_x_cut",
)


class ControlArgs(NamedTuple):
    """What :func:`~lola_sim.control.compiled.tick.control_tick` takes after the time ``t``, in order (built
    once per planning cycle by ``TickArguments.use_reference``, passed as a plain tuple)."""

    estimate_in: tuple
    """The :data:`STABILIZER_ESTIMATE` arrays of the estimate."""
    reference: tuple
    """The :data:`STABILIZER_REFERENCE` arrays of the reference."""
    torso_rotation: np.ndarray
    """The reference's torso rotation per sample (n, 3, 3), for the IK."""
    gains: np.ndarray
    """The :data:`GAIN_NAMES` array."""
    state: tuple
    """The ``StabilizerState`` arrays (updated in place)."""
    out: tuple
    """The ``StabilizerOutput`` arrays (written)."""
    ik: tuple
    """The ``IKArrays`` fields."""
    q_ik: np.ndarray
    """The IK configuration (nq,), moved to the next one each tick."""
    q_next: np.ndarray
    """Scratch for the IK step's result (nq,)."""
    targets: np.ndarray
    """The joint targets [rad] (n_joints,), robot.joint_names order."""


#: Places in the :class:`ControlArgs` tuple (compile-time constants for Numba).
CONTROL_OUT = ControlArgs._fields.index("out")
CONTROL_TARGETS = ControlArgs._fields.index("targets")
