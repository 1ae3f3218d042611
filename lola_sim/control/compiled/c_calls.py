"""C functions the compiled loop calls without Python: MuJoCo's ``mj_step`` and the monotonic clock.

Both are declared as Numba external functions, resolved by symbol name when the compiled code is loaded, so
the functions that call them can be cached on disk. ``mj_step`` comes from the ``libmujoco`` the
``mujoco`` package ships and has loaded already: the same library, the same ``mjModel`` and ``mjData``
(their addresses are ``MjModel._address`` and ``MjData._address``).

MuJoCo's *fatal* errors (``mju_error``, for example an arena too small for the contacts): called from
Python, the bindings turn one into ``mujoco.FatalError``; called from compiled code, MuJoCo's default
handler would print the message and end the process (``exit(1)``). So the compiled loop calls ``mj_step``
through a guard (:data:`mj_step`): a few lines of LLVM IR, compiled in this process by llvmlite (no C
compiler needed), that install MuJoCo's ``mju_user_error`` hook for the step, ``setjmp`` before it and
``longjmp`` back from the hook with MuJoCo's message, so the step returns 1 instead
(:func:`mujoco_error_message` gives the text). MuJoCo is C: nothing is left to unwind, but the ``mjData`` is
half-stepped and only good for reading (the run ends there). The hook is process-global for the duration of
the step: the guard is for one simulating thread, as the compiled loop runs. MuJoCo's warnings (an
unstable simulation) are no errors and behave as from Python.
"""

from __future__ import annotations

import ctypes
import glob
import os
import time

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import njit, types

from planners.errors import ReadError


def _load_mujoco() -> str:
    """Make the symbols of the ``mujoco`` package's shared library visible to compiled code."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    found += sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not found:
        raise ReadError(os.path.dirname(mujoco.__file__), "no libmujoco shared library in the mujoco package")
    llvm.load_library_permanently(found[0])
    return found[0]


MUJOCO_LIBRARY = _load_mujoco()
"""Path of the shared library the compiled ``mj_step`` calls."""

#: The guard around ``mj_step`` (module docstring). ``jump`` holds a ``jmp_buf`` (200 bytes on x86-64
#: glibc, 312 on AArch64), ``message`` MuJoCo's text (``mju_error`` formats at most 1000 characters).
_GUARD_IR = r"""
@jump = internal global [64 x i64] zeroinitializer, align 16
@message = internal global [1024 x i8] zeroinitializer, align 16
@saved_hook = internal global ptr null
@mju_user_error = external global ptr

declare i32 @_setjmp(ptr) returns_twice
declare void @longjmp(ptr, i32) noreturn
declare ptr @strncpy(ptr, ptr, i64)
declare void @mj_step(ptr, ptr)

define internal void @on_mujoco_error(ptr %text) noreturn {
  call ptr @strncpy(ptr @message, ptr %text, i64 1023)
  call void @longjmp(ptr @jump, i32 1)
  unreachable
}

define i32 @lola_sim_guarded_mj_step(ptr %m, ptr %d) {
entry:
  %hook = load ptr, ptr @mju_user_error
  store ptr %hook, ptr @saved_hook
  store ptr @on_mujoco_error, ptr @mju_user_error
  %jumped = call i32 @_setjmp(ptr @jump) returns_twice
  %first = icmp eq i32 %jumped, 0
  br i1 %first, label %step, label %failed
step:
  call void @mj_step(ptr %m, ptr %d)
  %h0 = load ptr, ptr @saved_hook
  store ptr %h0, ptr @mju_user_error
  ret i32 0
failed:
  %h1 = load ptr, ptr @saved_hook
  store ptr %h1, ptr @mju_user_error
  ret i32 1
}

define ptr @lola_sim_mujoco_error_message() {
  ret ptr @message
}
"""


def _compile_guard() -> tuple[object, int]:
    """Compile :data:`_GUARD_IR` into this process and publish ``lola_sim_guarded_mj_step`` to compiled code.

    Returns:
        The execution engine (it owns the machine code: keep it alive) and the address of the function that
        returns the message buffer.
    """
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    module = llvm.parse_assembly(_GUARD_IR)
    module.triple = llvm.get_process_triple()
    module.verify()
    engine = llvm.create_mcjit_compiler(
        module, llvm.Target.from_triple(module.triple).create_target_machine()
    )
    engine.finalize_object()
    llvm.add_symbol("lola_sim_guarded_mj_step", engine.get_function_address("lola_sim_guarded_mj_step"))
    return engine, engine.get_function_address("lola_sim_mujoco_error_message")


_GUARD_ENGINE, _MESSAGE_ADDRESS = _compile_guard()

mj_step = types.ExternalFunction("lola_sim_guarded_mj_step", types.int32(types.voidptr, types.voidptr))
"""``mj_step(const mjModel* m, mjData* d)`` with MuJoCo's fatal errors caught (module docstring); call it
with ``model._address, data._address``. Returns 0 after the step, 1 when ``mju_error`` stopped it
(:func:`mujoco_error_message` then holds MuJoCo's text)."""


def mujoco_error_message() -> str:
    """MuJoCo's text of the last fatal error :data:`mj_step` caught in this process (``""``: none yet)."""
    address = ctypes.CFUNCTYPE(ctypes.c_void_p)(_MESSAGE_ADDRESS)()
    return ctypes.string_at(address).decode("utf-8", "replace").strip()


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
