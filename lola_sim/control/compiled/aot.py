"""The compiled tick built ahead of time: an extension of the same tick functions, loaded without Numba.

Numba's JIT build needs Numba and LLVM in the walking process (about 0.4 s of CPU and 140 MiB: its import,
its cache, libllvmlite.so mapped, scipy.linalg through numba.np.linalg). ``numba.pycc`` compiles the same
kernels (lola_sim.control.compiled.kernels) into a CPython extension module that imports neither: the NRT and
Numba's helpers are compiled into it as C, and the ``mj_step`` guard is ``guard.c`` next to this module
(the LLVM IR guard of lola_sim.control.compiled.c_calls in C).

- **Signatures**: an export takes fixed argument types. They are the types of a run's real arguments
  (:func:`type_spec`, what ``numba.typeof`` gives, without Numba: dtype, dimensions, layout, read-only, nested
  tuples), so the extension's name holds a digest of them: a run whose arguments have other types gets its
  own extension. Every call checks its arguments' types against the export's (an extension function
  unboxes an array by its item size only, so a wrong layout would be read wrongly, not refused).
- **Where**: ``cache_dir()/aot/lola_tick_<key>.<ext>`` (:func:`~lola_sim.control.compiled.cache_dir`, named
  by the sources' digest), built on the first walk that needs it, in a child process
  (lola_sim.control.compiled.build_aot, about 20 s of CPU), under an exclusive lock on ``aot/.lock``, into
  a temporary folder and renamed into place: processes that start together (the bench's pool) build once and
  never see half a file. A failed build leaves ``<name>.failed`` (its reason) and is not retried for the
  same key; a machine without a C compiler does not try.
- **Loading**: libmujoco's symbols made global first (``RTLD_GLOBAL``: the guard calls ``mj_step`` and sets
  ``mju_user_error`` there), then the module from its path.

``LOLA_SIM_TICK_BUILD`` picks the build: ``auto`` (default: ahead of time, Numba's JIT when that cannot be
built, with one line on stderr saying why), ``aot`` (ahead of time or an error), ``jit`` (Numba's JIT).
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from lola_sim.control.compiled import cache_dir, check_cache_dir
from lola_sim.control.compiled.c_calls import load_mujoco_globally, mujoco_error_message
from planners.errors import ConfigError, UsageError

#: The environment variable that picks the tick's build, and its values (module docstring).
BUILD_VARIABLE = "LOLA_SIM_TICK_BUILD"
BUILDS = ("auto", "aot", "jit")

#: The C source of the ``mj_step`` guard compiled into the extension.
GUARD_SOURCE = Path(__file__).with_name("guard.c")

#: LLVM's target CPU for the extension's code: ``host`` (as Numba's JIT, which compiles for this CPU).
#: The extension is built on the machine that runs it (the user's cache folder).
TARGET_CPU = "host"

#: The exported functions: name -> (module of lola_sim.control.compiled, kernel's name there).
EXPORTS = {
    "walk_ticks": ("tick", "walk_ticks"),
    "estimate": ("estimator", "estimate"),
    "reset": ("estimator", "reset"),
    "control_tick": ("tick", "control_tick"),
    "write_ctrl": ("tick", "write_ctrl"),
    "sense_tick": ("tick", "sense_tick"),
    "record_tick": ("tick_record", "record_tick"),
}

#: How long a build may take [s] before it counts as failed (about 20 s of CPU on this machine's 2 cores).
BUILD_TIMEOUT = 900.0


#: Numba's variables that its import parses, and that it rejects with a traceback (0, negative) or with a
#: warning that prints one (not a whole number): the JIT build and the ahead-of-time build import Numba.
NUMBA_THREAD_VARIABLES = ("NUMBA_NUM_THREADS",)


def check_numba_environment() -> None:
    """Refuse a :data:`NUMBA_THREAD_VARIABLES` value Numba cannot use, before Numba is imported.

    Raises:
        ConfigError: not a whole number >= 1, naming the variable.
    """
    for name in NUMBA_THREAD_VARIABLES:
        value = os.environ.get(name)
        if value is None:
            continue
        try:
            ok = int(value.strip()) >= 1
        except ValueError:
            ok = False
        if not ok:
            raise ConfigError(f"${name}", "value", f"got {value!r}", "a whole number >= 1, or unset")


def requested_build() -> str:
    """The value of :data:`BUILD_VARIABLE` (``auto`` when unset), once Numba's own variables are checked
    (:func:`check_numba_environment`) and the cache folder is made (:func:`check_cache_dir`).

    Raises:
        ConfigError: another value, a Numba variable Numba would reject, or a cache folder that cannot be
            written.
    """
    check_numba_environment()
    check_cache_dir()
    value = os.environ.get(BUILD_VARIABLE, "auto").strip().lower() or "auto"
    if value not in BUILDS:
        raise ConfigError(f"${BUILD_VARIABLE}", "value", f"got {value!r}", " or ".join(BUILDS))
    return value


def type_spec(value: object) -> list:
    """The Numba type ``numba.typeof(value)`` gives, as plain data (JSON), computed without Numba: arrays
    (``["array", dtype, ndim, layout, readonly]``, layout ``C``, ``F`` or ``A`` as Numba maps NumPy's
    flags), plain tuples (``["tuple", [...]]``), ``bool``, Python and NumPy integers and floats.

    Raises:
        ConfigError: another type (a NamedTuple, whose Numba type differs from a plain tuple's, among them).
    """
    if isinstance(value, np.ndarray):
        flags = value.flags
        layout = "C" if flags.c_contiguous else "F" if flags.f_contiguous else "A"
        return ["array", value.dtype.str, value.ndim, layout, not flags.writeable]
    if type(value) is tuple:
        return ["tuple", [type_spec(v) for v in value]]
    if isinstance(value, bool | np.bool_):
        return ["scalar", "|b1"]
    if isinstance(value, np.integer | np.floating):
        return ["scalar", value.dtype.str]
    if isinstance(value, int):
        if not -(2**63) <= value < 2**63:
            raise ConfigError("aot.type_spec", "value", f"the integer {value} outside int64", "an int64")
        return ["scalar", "<i8"]
    if isinstance(value, float):
        return ["scalar", "<f8"]
    raise ConfigError("aot.type_spec", "value", f"a {type(value).__name__}", "arrays, plain tuples, scalars")


def signature_specs(calls: dict[str, tuple]) -> dict[str, list]:
    """:func:`type_spec` of each export's arguments (``calls``: export name -> arguments)."""
    unknown = sorted(set(calls) - set(EXPORTS))
    if unknown:
        raise ConfigError("aot.signature_specs", "calls", f"unknown exports {unknown}", f"{sorted(EXPORTS)}")
    return {name: [type_spec(a) for a in args] for name, args in calls.items()}


def extension_key(specs: dict[str, list]) -> str:
    """A digest (16 hex characters) of the signatures, the target CPU, Python's and NumPy's versions."""
    text = json.dumps(
        {"specs": specs, "cpu": TARGET_CPU, "python": sys.version, "numpy": np.__version__}, sort_keys=True
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def extension_path(key: str, folder: Path | None = None) -> Path:
    """Where the extension of ``key`` lives (``cache_dir()/aot`` unless ``folder``)."""
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return (cache_dir() / "aot" if folder is None else folder) / f"lola_tick_{key}{suffix}"


def c_compiler() -> str | None:
    """The C compiler Python's build configuration names (``sysconfig``'s ``CC``), if it is on ``PATH``."""
    cc = sysconfig.get_config_var("CC") or "cc"
    program = shlex.split(cc)[0] if cc.strip() else "cc"
    return shutil.which(program)


class TickFunctions:
    """The tick's functions of one build, an attribute per name of :data:`EXPORTS` (set by the build:
    :class:`AotTick`, ``tick_arguments.JitTick``); the annotations say what a caller may use."""

    walk_ticks: Callable[..., Any]
    estimate: Callable[..., Any]
    reset: Callable[..., Any]
    control_tick: Callable[..., Any]
    write_ctrl: Callable[..., Any]
    sense_tick: Callable[..., Any]
    record_tick: Callable[..., Any]


class AotTick(TickFunctions):
    """The functions of one built extension (the names of :data:`EXPORTS`), with their argument types."""

    build = "aot"

    def __init__(self, module: ModuleType, path: Path, specs: dict[str, list]):
        self.module, self.path, self.specs = module, path, specs
        for name in EXPORTS:
            setattr(self, name, getattr(module, name))
        library = ctypes.CDLL(str(path))  # the loaded extension's own handle (same globals)
        self._message = library.lola_sim_mujoco_error_message
        self._message.restype = ctypes.c_void_p

    def check(self, name: str, args: tuple) -> None:
        """Refuse arguments whose types are not the export's (it would read them wrongly).

        Raises:
            UsageError: the types differ (names the export and the first argument that differs).
        """
        expected = self.specs[name]
        for i, arg in enumerate(args):
            got = type_spec(arg)
            if i >= len(expected) or got != expected[i]:
                raise UsageError(
                    f"the ahead-of-time tick's {name} got argument {i} of type {got}, built for "
                    f"{expected[i] if i < len(expected) else 'no such argument'} "
                    f"(set {BUILD_VARIABLE}=jit to run Numba's JIT build)"
                )

    def error_message(self) -> str:
        """MuJoCo's text of the last fatal error the extension's guard caught."""
        return mujoco_error_message(self._message())


def _load(path: Path, specs: dict[str, list]) -> AotTick:
    load_mujoco_globally()
    name = path.name.split(".")[0]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return AotTick(module, path, specs)


_LOADED: dict[Path, AotTick] = {}


def load(calls: dict[str, tuple], announce=None) -> AotTick:
    """The ahead-of-time tick for these arguments (export name -> arguments): loaded, or built first (in a
    child process, under the lock; ``announce`` gets one line before a build starts).

    Raises:
        RuntimeError: it cannot be built (no C compiler, the build failed now or before for this key) or
            loaded; the message says why.
    """
    specs = signature_specs(calls)
    path = extension_path(extension_key(specs))
    if path in _LOADED:
        return _LOADED[path]
    failed = path.with_suffix(".failed")
    if not path.exists():
        _build(specs, path, failed, announce or (lambda line: print(line, file=sys.stderr, flush=True)))
    tick = _load(path, specs)
    _LOADED[path] = tick
    return tick


def _build_command(request: Path) -> list[str]:
    """The child process that builds the extension a request file asks for."""
    return [sys.executable, "-m", "lola_sim.control.compiled.build_aot", str(request)]


def _build(specs: dict[str, list], path: Path, failed: Path, announce) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / ".lock", "a+") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes (or the process ends)
        if path.exists():  # another process built it meanwhile
            return
        if failed.exists():
            raise RuntimeError(f"its build failed before ({failed}): {failed.read_text().strip()}")
        if c_compiler() is None:
            raise RuntimeError("no C compiler (sysconfig CC) on PATH")
        announce(f"lola-sim: building the compiled tick ahead of time into {path} (once per source change)")
        work = Path(tempfile.mkdtemp(prefix=".build-", dir=path.parent))
        try:
            request = work / "request.json"
            order = {"specs": specs, "output": str(work / path.name), "cpu": TARGET_CPU}
            request.write_text(json.dumps(order))
            try:
                done = subprocess.run(
                    _build_command(request), capture_output=True, text=True, timeout=BUILD_TIMEOUT
                )
            except subprocess.TimeoutExpired:
                failed.write_text(f"the build took more than {BUILD_TIMEOUT:.0f} s\n")
                raise RuntimeError(f"the build took more than {BUILD_TIMEOUT:.0f} s") from None
            built = work / path.name
            if done.returncode != 0 or not built.exists():
                lines = (done.stderr or done.stdout).strip().splitlines()
                why = lines[-1] if lines else f"exit {done.returncode}"
                failed.write_text(f"{why}\n\n{done.stderr}")
                raise RuntimeError(f"the build failed: {why} (details in {failed})")
            os.replace(built, path)  # atomic: other processes see no file or the whole one
        finally:
            shutil.rmtree(work, ignore_errors=True)
