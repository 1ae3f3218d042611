"""C functions the compiled loop calls without Python: MuJoCo's ``mj_step`` and the monotonic clock.

Both are declared as Numba external functions, resolved by symbol name when the compiled code is loaded, so
the functions that call them can be cached on disk. ``mj_step`` comes from the ``libmujoco`` the
``mujoco`` package ships and has loaded already: the same library, the same ``mjModel`` and ``mjData``
(their addresses are ``MjModel._address`` and ``MjData._address``).

One difference from calling ``mujoco.mj_step`` from Python: a MuJoCo *fatal* error (``mju_error``, for
example an arena too small for the contacts) is raised by the Python bindings as a C++ exception, which
cannot pass through compiled frames and ends the process. MuJoCo's warnings (an unstable simulation) are no
errors and behave the same.
"""

from __future__ import annotations

import glob
import os
import time

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import njit, types

from planners.errors import LolaSimError


def _load_mujoco() -> str:
    """Make the symbols of the ``mujoco`` package's shared library visible to compiled code."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    found += sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not found:
        raise LolaSimError(f"no libmujoco shared library next to {mujoco.__file__}")
    llvm.load_library_permanently(found[0])
    return found[0]


MUJOCO_LIBRARY = _load_mujoco()
"""Path of the shared library the compiled ``mj_step`` calls."""

mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))
"""``mj_step(const mjModel* m, mjData* d)``; call it with ``model._address, data._address``."""

_clock_gettime = types.ExternalFunction("clock_gettime", types.int32(types.int32, types.voidptr))
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC


def clock_buffer() -> np.ndarray:
    """The ``struct timespec`` (seconds, nanoseconds) :func:`monotonic` writes into."""
    return np.zeros(2, dtype=np.int64)


@njit(cache=True)
def monotonic(timespec) -> float:
    """Seconds of the monotonic clock (``clock_gettime(CLOCK_MONOTONIC)``), as ``time.monotonic``; the
    ``timespec`` buffer comes from :func:`clock_buffer`."""
    _clock_gettime(_CLOCK_MONOTONIC, timespec.ctypes.data)
    return timespec[0] + 1e-9 * timespec[1]
