"""The compiled 1 kHz tick: control and IK, MuJoCo's step, estimation, log row, fall check, in Numba.

:func:`control_tick` and :func:`sense_tick` are the two halves of one tick (called from Python around
``mujoco.mj_step`` by :meth:`~lola_sim.control.compiled.loop.CompiledClosedLoop.step`); :func:`walk_ticks`
runs whole ticks, MuJoCo's step included (lola_sim.control.compiled.c_calls), until a count is reached or the
fall detector's quick check fires, with no Python between the ticks.
"""

from __future__ import annotations

from lola_sim.control.compiled.c_calls import mj_step, monotonic
from lola_sim.control.compiled.estimator import EstimateArrays, estimate
from lola_sim.control.compiled.ik_step import IKArrays, ik_track
from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.compiled.layout import CONTROL_OUT, CONTROL_TARGETS
from lola_sim.control.compiled.stabilizer import StabilizerOutput, stabilize
from lola_sim.control.compiled.tick_record import record_tick

# Places of fields in the plain tuples the compiled functions take (compile-time constants for Numba).
_JOINT_Q = IKArrays._fields.index("joint_q")  # the q index of each joint, robot.joint_names order
_FRAME_Q, _FRAME_Q_DOT, _ZMP = (EstimateArrays._fields.index(f) for f in ("frame_q", "frame_q_dot", "zmp"))
_FOOT_FORCE, _FOOT_TORQUE = (EstimateArrays._fields.index(f) for f in ("foot_force", "foot_torque"))
_COM_REFERENCE, _ZMP_REFERENCE = (
    StabilizerOutput._fields.index(f) for f in ("com_reference", "zmp_reference")
)
_COM_TARGET, _FOOT_POSITION, _FOOT_ROTATION, _TOE_ANGLE = (
    StabilizerOutput._fields.index(f) for f in ("com_target", "foot_position", "foot_rotation", "toe_angle")
)


#: The wall-clock sections of a compiled tick (``CompiledClosedLoop.SECTIONS``): stabilizer and IK step,
#: MuJoCo's step, the estimate with the tick's log row and recorded quantities, the fall detector's check.
SECTIONS = ("control", "physics", "sensing_estimation", "fall_check")

#: How :func:`walk_ticks` ended: every tick ran (or the fall check fired), the IK failed, MuJoCo failed.
WALKED, IK_FAILED, MUJOCO_ERROR = 0, 1, 2


#: Places in :func:`walk_ticks`' ``control`` tuple (:func:`control_tick`'s arguments after ``t``).
_OUT, _TARGETS = CONTROL_OUT, CONTROL_TARGETS


@kernel
def control_tick(t, estimate_in, reference, torso_rotation, gains, state, out, ik, q_ik, q_next, targets):
    """Stabilizer and one IK step at the estimate's time ``t`` [s]: ``q_ik`` moves to the next IK
    configuration and ``targets`` (24,) gets its joint angles [rad]. Returns the reference index and the IK
    residual [m or rad].

    The groups are plain tuples of arrays (a NamedTuple argument costs about four times as much to pass):
    ``estimate_in`` the stabilizer's inputs from :class:`EstimateArrays`, ``reference`` the stabilizer's
    fields of :class:`ReferenceArrays`, ``state`` and ``out`` the :class:`StabilizerState` and
    :class:`StabilizerOutput`, ``ik`` the fields of :class:`~lola_sim.control.compiled.ik_step.IKArrays`.
    """
    k = stabilize(t, *estimate_in, *reference, gains, *state, *out)
    residual = ik_track(
        *ik,
        q_ik,
        out[_COM_TARGET],
        torso_rotation[k],
        out[_FOOT_POSITION],
        out[_FOOT_ROTATION],
        out[_TOE_ANGLE],
        q_next,
    )
    q_ik[:] = q_next
    joint_q = ik[_JOINT_Q]
    for i in range(targets.shape[0]):
        targets[i] = q_ik[joint_q[i]]
    return k, residual


@kernel
def write_ctrl(ctrl, actuators, targets) -> None:
    """The position-actuator targets [rad]: ``ctrl[actuators[i]] = targets[i]``."""
    for i in range(actuators.shape[0]):
        ctrl[actuators[i]] = targets[i]


@kernel
def sense_tick(sensordata, t, noise, estimator, estimate_out, log, row, com_true, out, residual) -> None:
    """The compiled estimator on ``sensordata`` at ``t`` [s] with the noise row ``noise``
    (lola_sim.control.compiled.sensor_noise; empty: ideal sensors), then row ``row`` of the tick log (see
    :func:`log_tick`)."""
    estimate(sensordata, t, noise, *estimator, *estimate_out)
    log_tick(log, row, estimate_out, com_true, out, residual)


@kernel
def write_row(log, row, q, q_dot, com, com_planned, zmp, zmp_planned, ik_residual) -> None:
    """Row ``row`` of the :meth:`~lola_sim.control.tick.TickLog.arrays` tuple ``log`` from one tick's values
    (tick time aside)."""
    log_q, log_q_dot, log_com, log_com_planned, log_zmp, log_zmp_planned, log_residual = log
    log_q[row, :] = q
    log_q_dot[row, :] = q_dot
    log_com[row, :] = com
    log_com_planned[row, :] = com_planned
    log_zmp[row, :] = zmp
    log_zmp_planned[row, :] = zmp_planned
    log_residual[row] = ik_residual


@kernel
def log_tick(log, row, estimate_out, com_true, out, residual) -> None:
    """Row ``row`` of the tick log: encoders, the ground-truth CoM ``com_true`` (3,) [m], the planned CoM
    and ZMP of ``out`` (:class:`StabilizerOutput`), the measured ZMP, the IK ``residual``."""
    e = estimate_out
    write_row(
        log,
        row,
        e[_FRAME_Q],
        e[_FRAME_Q_DOT],
        com_true,
        out[_COM_REFERENCE],
        e[_ZMP],
        out[_ZMP_REFERENCE],
        residual,
    )


@kernel
def terrain_height(boxes, x, y) -> float:
    """Terrain height [m] under (x, y) [m]: ``planners.terrain.Terrain.height_at`` on the boxes (n, 5) of
    (centre x, centre y, size x, size y, height) [m] (the floor is at 0; the highest box wins)."""
    z = 0.0
    for b in range(boxes.shape[0]):
        cx, cy, sx, sy, h = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3], boxes[b, 4]
        if abs(x - cx) <= sx / 2.0 and abs(y - cy) <= sy / 2.0 and h > z:
            z = h
    return z


@kernel
def fall_suspected(
    sensordata, t_step, fall_adr, xpos, upper_body, boxes, min_height, clock_adr, dt, warnings, watched
) -> bool:
    """The fall detector of ``ClosedLoop.fallen`` as a quick check: a contact sensor of a robot geom that may
    not touch (lola_sim.world.scene ``fall_contact_*``) counts a contact, or the upper-body origin is less
    than ``min_height`` [m] above the terrain; also true when MuJoCo's clock sensor (``clock_adr``) is not at
    ``t_step``, the time [s] at the start of the step (tick ``dt`` [s]): MuJoCo reset the unstable
    simulation; and when one of MuJoCo's warning counters ``warnings`` (``MjData.warning.number``) at the
    indices ``watched`` (``python_tick.SIMULATION_WARNINGS``) is not zero. The caller asks
    ``ClosedLoop.check_stable`` and ``ClosedLoop.fallen`` for the verdict."""
    if abs(sensordata[clock_adr] - t_step) > 0.5 * dt:
        return True
    for i in range(watched.shape[0]):
        if warnings[watched[i]] > 0:
            return True
    for i in range(fall_adr.shape[0]):
        if sensordata[fall_adr[i]] > 0.0:
            return True
    x, y, z = xpos[upper_body, 0], xpos[upper_body, 1], xpos[upper_body, 2]
    return z - terrain_height(boxes, x, y) < min_height


@kernel(nogil=True)  # a planning thread runs meanwhile (simulation/runner.py)
def walk_ticks(
    n, t, dt, model, data, clock, control, ctrl, actuators, sensordata, estimator, estimate_out,
    log, row, com_true, tick_time, sections, fall, record, noise,
):  # fmt: skip
    """Up to ``n`` whole ticks from time ``t`` [s] (tick ``dt`` [s]): per tick :func:`control_tick` on the
    ``control`` tuple (its arguments after ``t``), the actuator targets into ``ctrl``, ``mj_step(model,
    data)`` (addresses), :func:`sense_tick`, log row ``row + i`` with its wall-clock ``tick_time`` [s]
    (control plus sensing) and ``sections`` (control, physics, sensing and estimation, fall check [s]), then
    :func:`fall_suspected` on ``fall`` (its arguments after ``sensordata``) and
    :func:`~lola_sim.control.compiled.tick_record.record_tick` on ``record`` (its record tuple, the torso
    site's position, the reference's torso points, MuJoCo's ``xpos`` and ``xquat``); ``noise`` (n, m) holds
    each tick's sensor-noise row (m = 0: ideal sensors).

    Returns:
        (ticks walked, time after them [s], last reference index, last IK residual, fall suspected, why the
        tick after the ones walked failed: :data:`WALKED` (none failed), :data:`IK_FAILED` (a non-finite IK
        task error) or :data:`MUJOCO_ERROR` (``mju_error`` in MuJoCo's step)).
    """
    k, residual = 0, 0.0
    for i in range(n):
        c0 = monotonic(clock)
        try:  # the IK's non-finite task error: stop here, with the ticks so far kept
            # (arguments written out: Numba compiles no star-argument call inside a try block)
            c = control
            k, residual = control_tick(t, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9])
        except Exception:  # Numba catches by class only; the IK raises NumericalError alone
            return i, t, k, residual, False, IK_FAILED
        write_ctrl(ctrl, actuators, control[_TARGETS])
        c1 = monotonic(clock)
        if mj_step(model, data) != 0:  # mju_error: the step did not finish (c_calls.mujoco_error_message)
            return i, t, k, residual, False, MUJOCO_ERROR
        c2 = monotonic(clock)
        t = t + dt  # MuJoCo's own time update (mj_step: d->time += m->opt.timestep)
        out = control[_OUT]
        sense_tick(sensordata, t, noise[i], estimator, estimate_out, log, row + i, com_true, out, residual)
        force, torque = estimate_out[_FOOT_FORCE], estimate_out[_FOOT_TORQUE]
        record_tick(record[0], row + i, t, k, control[_TARGETS], record[1], record[2], force, torque,
                    record[3], record[4])  # fmt: skip
        c3 = monotonic(clock)
        suspect = fall_suspected(sensordata, t - dt, *fall)
        c4 = monotonic(clock)
        tick_time[row + i] = (c1 - c0) + (c3 - c2)
        sections[row + i, 0], sections[row + i, 1] = c1 - c0, c2 - c1
        sections[row + i, 2], sections[row + i, 3] = c3 - c2, c4 - c3
        if suspect:
            return i + 1, t, k, residual, True, WALKED
    return n, t, k, residual, False, WALKED
