"""SensorReader's noise (lola_sim.control.sensors.SensorNoise) in compiled code, from normals drawn in Python.

The Python reader draws, per tick and in this order: the IMU tilt (3, only when ``tilt_std > 0``), each foot's
wrench (force 3, torque 3; SIDES order), the encoder angles and rates (24 each), the gyro (3) and the
accelerometer (3). :func:`draw` takes the same numbers from the same generator in one block (a
Generator's normals are drawn one after the other whatever the block shape, so the stream is the Python
reader's, bit for bit), and :func:`add_noise` applies one tick's row as ``SensorReader._noisy`` does.
"""

from __future__ import annotations

import math

import numpy as np

from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.sensors import SensorNoise

# Places in the :func:`noise_scale` array.
HAS_TILT, TILT, FORCE, TORQUE, ENCODER, ENCODER_VELOCITY, GYRO, ACCEL, BIAS = range(9)


def noise_scale(noise: SensorNoise) -> np.ndarray:
    """The standard deviations of ``noise`` and its gyro bias as one float array (indices: the constants)."""
    n = noise
    return np.array([float(n.tilt_std > 0.0), n.tilt_std, n.force_std, n.torque_std, n.encoder_std,
                     n.encoder_velocity_std, n.gyro_std, n.accel_std, *n.gyro_bias], dtype=float)  # fmt: skip


def draws_per_tick(noise: SensorNoise, n_joints: int) -> int:
    """How many standard normals the Python reader draws per tick."""
    return (3 if noise.tilt_std > 0.0 else 0) + 12 + 2 * n_joints + 6


def draw(rng: np.random.Generator, ticks: int, per_tick: int) -> np.ndarray:
    """The next ``ticks`` ticks' standard normals (ticks, per_tick) of ``rng`` (the reader's generator)."""
    return rng.standard_normal((ticks, per_tick))


@kernel
def _quat_to_mat(w, x, y, z, R) -> None:
    """``mju_quat2Mat`` of (w, x, y, z) into ``R`` (3, 3)."""
    if w == 1.0 and x == 0.0 and y == 0.0 and z == 0.0:
        for a in range(3):
            for b in range(3):
                R[a, b] = 1.0 if a == b else 0.0
        return
    R[0, 0], R[0, 1], R[0, 2] = w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z


@kernel
def matrix_quaternion(R, q) -> None:
    """The unit quaternion of the rotation ``R`` into ``q[3:7]`` as (x, y, z, w): Eigen's conversion, as
    ``pin.Quaternion(R).coeffs()`` computes it (the same sign)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        x, y, z = (R[2, 1] - R[1, 2]) * t, (R[0, 2] - R[2, 0]) * t, (R[1, 0] - R[0, 1]) * t
    else:  # the largest diagonal element i, then j = i + 1, k = i + 2 (mod 3)
        i = 0
        if R[1, 1] > R[0, 0]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        t = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        ci = 0.5 * t
        t = 0.5 / t
        w, cj, ck = (R[k, j] - R[j, k]) * t, (R[j, i] + R[i, j]) * t, (R[k, i] + R[i, k]) * t
        if i == 0:
            x, y, z = ci, cj, ck
        elif i == 1:
            x, y, z = ck, ci, cj
        else:
            x, y, z = cj, ck, ci
    q[3], q[4], q[5], q[6] = x, y, z, w


@kernel
def add_noise(z, scale, frame_q, frame_q_dot, q, pin_q, R, force, torque, gx, gy, gz, work):
    """One tick's noise row ``z`` (:func:`draw`) on the readings, as ``SensorReader._noisy``: the IMU
    rotation ``R`` turned by the tilt noise (and ``q[3:7]`` from it), the wrenches (2, 3) [N, N m], the
    encoders (and their places ``pin_q`` in ``q``); returns the gyro (gx, gy, gz) [rad/s] with bias and noise.
    ``work``: (2, 3, 3)."""
    k = 0
    if scale[HAS_TILT] != 0.0:
        tx, ty, tz = scale[TILT] * z[0], scale[TILT] * z[1], scale[TILT] * z[2]
        angle = math.sqrt(tx * tx + ty * ty + tz * tz)
        d = max(angle, 1e-12)
        if angle == 0.0:
            w, x, y, zz = 1.0, 0.0, 0.0, 0.0
        else:
            s = math.sin(angle * 0.5)
            w, x, y, zz = math.cos(angle * 0.5), tx / d * s, ty / d * s, tz / d * s
        _quat_to_mat(w, x, y, zz, work[0])
        work[1, :, :] = R
        for a in range(3):
            for b in range(3):
                r, m = work[1], work[0]
                R[a, b] = r[a, 0] * m[0, b] + r[a, 1] * m[1, b] + r[a, 2] * m[2, b]
        k = 3
    for s in range(2):
        for i in range(3):
            force[s, i] = force[s, i] + z[k + i] * scale[FORCE]
            torque[s, i] = torque[s, i] + z[k + 3 + i] * scale[TORQUE]
        k += 6
    n = frame_q.shape[0]
    for i in range(n):
        frame_q[i] = frame_q[i] + scale[ENCODER] * z[k + i]
        frame_q_dot[i] = frame_q_dot[i] + scale[ENCODER_VELOCITY] * z[k + n + i]
        q[pin_q[i]] = frame_q[i]
    k += 2 * n
    matrix_quaternion(R, q)
    return (
        (gx + scale[BIAS]) + scale[GYRO] * z[k],
        (gy + scale[BIAS + 1]) + scale[GYRO] * z[k + 1],
        (gz + scale[BIAS + 2]) + scale[GYRO] * z[k + 2],
    )
