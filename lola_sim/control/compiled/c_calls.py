"""C functions the compiled loop calls without Python: MuJoCo's ``mj_step`` and the monotonic clock.

Both are external C functions to compiled code, resolved by symbol name when the compiled code is loaded, so
the functions that call them can be cached on disk or built ahead of time. ``mj_step`` comes from the
``libmujoco`` the ``mujoco`` package ships and has loaded already: the same library, the same ``mjModel``
and ``mjData`` (their addresses are ``MjModel._address`` and ``MjData._address``).

MuJoCo's *fatal* errors (``mju_error``, for example an arena too small for the contacts): called from
Python, the bindings turn one into ``mujoco.FatalError``; called from compiled code, MuJoCo's default
handler would print the message and end the process (``exit(1)``). So the compiled loop calls ``mj_step``
through a guard (:data:`mj_step`) that installs MuJoCo's ``mju_user_error`` hook for the step, calls
``setjmp`` before it and ``longjmp`` back from the hook with MuJoCo's message, so the step returns 1 instead.
The guard exists twice, the same few lines: as LLVM IR compiled in this process by llvmlite for Numba's JIT
build (:func:`load_for_jit`, no C compiler needed), and as C (``guard.c``) compiled into the ahead-of-time
built extension (lola_sim.control.compiled.aot). MuJoCo is C: nothing is left to unwind, but the ``mjData``
is half-stepped and only good for reading (the run ends there). The hook is process-global for the
duration of the step: the guard is for one simulating thread, as the compiled loop runs. MuJoCo's warnings
(an unstable simulation) are no errors and behave as from Python.

Nothing here imports Numba or llvmlite at import time (lola_sim.control.compiled.kernels).
"""

from __future__ import annotations

import ctypes
import glob
import os
import time

import mujoco
import numpy as np

from lola_sim.control.compiled.kernels import before_jit, kernel, numba_global
from planners.errors import ReadError


def _find_mujoco() -> str:
    """The path of the ``mujoco`` package's shared library."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    found += sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not found:
        raise ReadError(os.path.dirname(mujoco.__file__), "no libmujoco shared library in the mujoco package")
    return found[0]


MUJOCO_LIBRARY = _find_mujoco()
"""Path of the shared library the compiled ``mj_step`` calls."""

_GLOBAL_MUJOCO: list[ctypes.CDLL] = []


def load_mujoco_globally() -> None:
    """Make libmujoco's symbols visible to shared libraries loaded from now on (``RTLD_GLOBAL``): the
    ahead-of-time built extension resolves ``mj_step`` and ``mju_user_error`` there. The library is the one
    ``import mujoco`` loaded already (the same handle, the same globals)."""
    if not _GLOBAL_MUJOCO:
        _GLOBAL_MUJOCO.append(ctypes.CDLL(MUJOCO_LIBRARY, mode=ctypes.RTLD_GLOBAL))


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
    import llvmlite.binding as llvm

    llvm.load_library_permanently(MUJOCO_LIBRARY)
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


_JIT_GUARD: list[tuple[object, int]] = []  # (the execution engine, the message function's address)


def load_for_jit() -> None:
    """Make ``mj_step``'s guard and libmujoco's symbols visible to Numba's in-process linking (the JIT build;
    called by :func:`lola_sim.control.compiled.kernels.jit`). Imports llvmlite."""
    if not _JIT_GUARD:
        _JIT_GUARD.append(_compile_guard())


before_jit(load_for_jit)


#: The guard's symbol in both builds.
GUARDED_STEP = "lola_sim_guarded_mj_step"

mj_step = numba_global(
    GUARDED_STEP,
    lambda nb: nb.types.ExternalFunction(GUARDED_STEP, nb.int32(nb.types.voidptr, nb.types.voidptr)),
)
"""``mj_step(const mjModel* m, mjData* d)`` with MuJoCo's fatal errors caught (module docstring); call it
with ``model._address, data._address``. Returns 0 after the step, 1 when ``mju_error`` stopped it
(:func:`mujoco_error_message` then holds MuJoCo's text)."""


def mujoco_error_message(address: int | None = None) -> str:
    """MuJoCo's text of the last fatal error :data:`mj_step` caught in this process (``""``: none yet): the
    JIT build's guard's, or the buffer at ``address`` (the ahead-of-time extension's guard)."""
    if address is None:
        if not _JIT_GUARD:
            return ""
        address = ctypes.CFUNCTYPE(ctypes.c_void_p)(_JIT_GUARD[0][1])()
    return ctypes.string_at(address).decode("utf-8", "replace").strip()


_clock_gettime = numba_global(
    "clock_gettime",
    lambda nb: nb.types.ExternalFunction("clock_gettime", nb.int32(nb.int32, nb.types.voidptr)),
)
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC


def clock_buffer() -> np.ndarray:
    """The ``struct timespec`` (seconds, nanoseconds) :func:`monotonic` writes into."""
    return np.zeros(2, dtype=np.int64)


@kernel
def monotonic(timespec) -> float:
    """Seconds of the monotonic clock (``clock_gettime(CLOCK_MONOTONIC)``), as ``time.monotonic``; the
    ``timespec`` buffer comes from :func:`clock_buffer`."""
    _clock_gettime(_CLOCK_MONOTONIC, timespec.ctypes.data)
    return timespec[0] + 1e-9 * timespec[1]
