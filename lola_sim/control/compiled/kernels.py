"""The compiled tick's functions without Numba at import: ``@kernel`` in place of ``@numba.njit(cache=True)``.

A walk with the ahead-of-time built tick (lola_sim.control.compiled.aot) runs the extension module's machine
code and must not import Numba (0.4 s of CPU and 140 MiB: LLVM's shared library, scipy.linalg). The modules
of this package define the tick's functions in Python syntax, next to the array-building code a walk needs
either way, so their decorator must not need Numba:

- :func:`kernel` records the Python function and returns a :class:`Kernel`; calling one (or ``.compile``,
  ``.dispatcher``) compiles them all with Numba (:func:`jit`) and forwards to the function's Numba dispatcher.
- The Numba names compiled code uses as globals (the C functions of lola_sim.control.compiled.c_calls,
  ``uint64``) are :class:`NumbaGlobal` placeholders.
- :func:`jit` imports Numba, points its disk cache at :func:`~lola_sim.control.compiled.cache_dir`, makes a
  ``numba.njit(cache=True)`` dispatcher of every kernel and then puts the dispatchers and the real Numba
  objects into the globals of this package's modules in place of the kernels and placeholders: Numba reads a
  function's globals when it compiles it, so the compiled code calls dispatchers as before (and the disk
  cache's entries are the same as with the decorator written out). Kernels defined after :func:`jit` are
  dispatchers at once.

The ahead-of-time build (lola_sim.control.compiled.build_aot) calls :func:`jit` too and hands the kernels'
Python functions to ``numba.pycc``: one source for both builds.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any

#: The modules that define kernels; :func:`jit` imports them all before it compiles any.
KERNEL_MODULES = (
    "c_calls",
    "tree",
    "sensor_noise",
    "estimator",
    "reference_arrays",
    "stabilizer",
    "ik_step",
    "tick_record",
    "tick",
)
_PACKAGE = __name__.rpartition(".")[0]

_KERNELS: list[Kernel] = []
_BEFORE_JIT: list[Callable[[], None]] = []
_JITTED = False


def before_jit(prepare: Callable[[], None]) -> None:
    """Have :func:`jit` call ``prepare`` before it compiles (at once if it has run)."""
    if _JITTED:
        prepare()
    else:
        _BEFORE_JIT.append(prepare)


class NumbaGlobal:
    """A Numba object compiled code uses as a global (a type, an external C function), made by :func:`jit`.

    ``make`` is called with the ``numba`` module and returns the object."""

    def __init__(self, name: str, make: Callable[[Any], Any]):
        self.name, self.make = name, make
        self._value: Any = None

    def resolve(self) -> Any:
        """The Numba object (imports Numba)."""
        if self._value is None:
            import numba

            self._value = self.make(numba)
        return self._value

    def __repr__(self) -> str:
        return f"NumbaGlobal({self.name!r})"


def numba_global(name: str, make: Callable[[Any], Any]) -> Any:
    """A :class:`NumbaGlobal` (after :func:`jit`: the object itself)."""
    placeholder = NumbaGlobal(name, make)
    return placeholder.resolve() if _JITTED else placeholder


class Kernel:
    """A function of the compiled tick, compiled by Numba on first use (module docstring)."""

    def __init__(self, py_func: Callable, nogil: bool = False):
        self.py_func = py_func
        """The Python function (what Numba and ``numba.pycc`` compile)."""
        self.nogil = nogil
        """Does a call from Python release the GIL (Numba's ``nogil``; the extension's export too)?"""
        self.__name__, self.__qualname__ = py_func.__name__, py_func.__qualname__
        self.__module__, self.__doc__ = py_func.__module__, py_func.__doc__
        self._dispatcher: Any = None

    @property
    def dispatcher(self) -> Any:
        """Numba's ``njit(cache=True)`` dispatcher of :attr:`py_func` (compiles every kernel: :func:`jit`)."""
        if self._dispatcher is None:
            jit()
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        return self.dispatcher(*args)

    def compile(self, signature: tuple) -> Any:
        """``Dispatcher.compile``: compile (or load from the disk cache) for these argument types."""
        return self.dispatcher.compile(signature)

    def __getattr__(self, name: str) -> Any:  # the dispatcher's other attributes (overloads, _cache, ...)
        if name.startswith("__") or name == "_dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        state = "compiled" if self._dispatcher is not None else "not compiled"
        return f"<kernel {self.__module__}.{self.__qualname__} ({state})>"


def kernel(py_func: Callable | None = None, *, nogil: bool = False) -> Any:
    """The decorator of the compiled tick's functions, ``@kernel`` or ``@kernel(nogil=True)`` (a call from
    Python releases the GIL: no Python object inside): a :class:`Kernel` (after :func:`jit`: a dispatcher)."""
    if py_func is None:
        return lambda f: kernel(f, nogil=nogil)
    if _JITTED:
        import numba

        return numba.njit(cache=True, nogil=nogil)(py_func)
    k = Kernel(py_func, nogil)
    _KERNELS.append(k)
    return k


def nogil_functions() -> set[Callable]:
    """The Python functions of the kernels made with ``nogil=True``."""
    return {k.py_func for k in _KERNELS if k.nogil}


def jitted() -> bool:
    """Has :func:`jit` run in this process (Numba imported, dispatchers in place)?"""
    return _JITTED


def jit() -> None:
    """Compile every kernel with Numba from now on (module docstring). Idempotent."""
    global _JITTED
    if _JITTED:
        return
    import numba

    from lola_sim.control.compiled import cache_dir

    # read when each cached function is decorated (below); numba.config sets its names at import (untyped)
    numba.config.CACHE_DIR = str(cache_dir())  # type: ignore[attr-defined]
    for name in KERNEL_MODULES:
        importlib.import_module(f"{_PACKAGE}.{name}")
    for prepare in _BEFORE_JIT:  # c_calls: libmujoco's symbols and the mj_step guard, for Numba's linking
        prepare()
    for k in _KERNELS:
        k._dispatcher = numba.njit(cache=True, nogil=k.nogil)(k.py_func)
    _JITTED = True
    for module_name, module in list(sys.modules.items()):
        if module is None or not (module_name == _PACKAGE or module_name.startswith(_PACKAGE + ".")):
            continue
        namespace = vars(module)
        for name, value in list(namespace.items()):
            if isinstance(value, Kernel):
                namespace[name] = value.dispatcher
            elif isinstance(value, NumbaGlobal):
                namespace[name] = value.resolve()
