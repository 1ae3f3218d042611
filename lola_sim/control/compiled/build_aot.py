"""Build the ahead-of-time compiled tick (lola_sim.control.compiled.aot), run as ``python -m`` in a child.

``python -m lola_sim.control.compiled.build_aot REQUEST.json`` reads the exports' argument types (``specs``,
:func:`lola_sim.control.compiled.aot.type_spec`'s form) and the output file, compiles the kernels with
Numba's JIT first (for their return types; from Numba's disk cache when it holds them) and then with
``numba.pycc`` into the extension (for the request's target CPU), with ``guard.c``. Exit 0 and the file
written, or an error. This process imports Numba; the walking process that asked for the build does not.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path
from typing import ClassVar


def numba_type(spec: list):
    """The Numba type of a :func:`~lola_sim.control.compiled.aot.type_spec`."""
    import numpy as np
    from numba import types
    from numba.np import numpy_support

    kind = spec[0]
    if kind == "array":
        _, dtype, ndim, layout, readonly = spec
        return types.Array(numpy_support.from_dtype(np.dtype(dtype)), ndim, layout, readonly=readonly)
    if kind == "tuple":
        return types.BaseTuple.from_types([numba_type(s) for s in spec[1]])
    if kind == "scalar":
        return numpy_support.from_dtype(np.dtype(spec[1]))
    raise ValueError(f"unknown type spec {spec!r}")


def build(specs: dict[str, list], output: Path, cpu: str = "host") -> None:
    """Compile the exports ``specs`` (export name -> argument type specs) into the extension ``output``, for
    LLVM's target CPU ``cpu`` (``host``: this machine's, as Numba's JIT; ``""``: LLVM's generic x86-64)."""
    import numba.pycc.compiler as pycc_compiler
    from numba.pycc import CC

    from lola_sim.control.compiled import aot, kernels

    kernels.jit()
    nogil = kernels.nogil_functions()
    compile_extra = pycc_compiler.compile_extra

    def compile_export(typingctx, targetctx, func, args, return_type, flags, **kwargs):
        """pycc's compile of one export, with Numba's ``nogil`` for the kernels that have it: the export's
        CPython wrapper then releases the GIL around the call, as the JIT's dispatcher does."""
        if func in nogil:
            flags = flags.copy()
            flags.release_gil = True
        return compile_extra(typingctx, targetctx, func, args, return_type, flags, **kwargs)

    # this child process builds nothing else (Numba's stub types compile_extra narrower than it is called)
    pycc_compiler.compile_extra = compile_export  # type: ignore[assignment]

    class TickCC(CC):  # the guard's C source compiled and linked into the extension with Numba's helpers
        # CC assigns it per instance in its __init__ from the class attribute (mypy: an instance variable)
        _mixin_sources: ClassVar[list[str]] = [*CC._mixin_sources, str(aot.GUARD_SOURCE)]  # type: ignore[misc]

    cc = TickCC(output.name.split(".")[0])
    cc.output_dir = str(output.parent)
    cc.output_file = output.name
    cc.target_cpu = cpu
    for name, arg_specs in specs.items():
        module, attr = aot.EXPORTS[name]
        dispatcher = getattr(importlib.import_module(f"lola_sim.control.compiled.{module}"), attr)
        signature = tuple(numba_type(s) for s in arg_specs)
        dispatcher.compile(signature)
        returns = dispatcher.overloads[signature].signature.return_type
        cc.export(name, returns(*signature))(dispatcher.py_func)
    cc.compile()


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m lola_sim.control.compiled.build_aot REQUEST.json", file=sys.stderr)
        return 2
    request = json.loads(Path(argv[0]).read_text())
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    build(request["specs"], Path(request["output"]), request.get("cpu", "host"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
