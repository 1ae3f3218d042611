"""The two LAPACK solves the planner needs, called in the LAPACK library SciPy ships, without importing SciPy.

``scipy.linalg`` costs a walk about 0.15 s and 24 MiB to import (it pulls ``numpy.f2py`` and ``numpy.ma``
through SciPy's array-API layer, docs/DESIGN_NOTES.md "End-to-end speed and memory"), for two routines:
the collocation's banded Cholesky solve (``dpbsv``, what ``scipy.linalg.solveh_banded`` calls) and the IK
step's dense one (``dposv``, ``scipy.linalg.lapack.dposv``). Here both are called through ``ctypes`` in the
same shared library (SciPy's bundled OpenBLAS, ``scipy.libs/libscipy_openblas*.so`` in a wheel), with the
same arguments SciPy's f2py wrappers pass, so the results are SciPy's to the bit (tests/test_lapack.py).

Where that library is not found (a SciPy built against a system LAPACK, another platform's layout), the
functions fall back to ``scipy.linalg``: slower to import, the same answers.
"""

from __future__ import annotations

import ctypes
import glob
import importlib.util
import os
from collections.abc import Callable

import numpy as np

_INT = ctypes.c_int
_P_DOUBLE = ctypes.POINTER(ctypes.c_double)


def _scipy_lapack() -> tuple[Callable[..., None], Callable[..., None]] | None:
    """``(dpbsv_, dposv_)`` of the LAPACK library in SciPy's wheel; ``None``: use ``scipy.linalg``."""
    spec = importlib.util.find_spec("scipy")  # finds the package without importing it
    if spec is None or spec.origin is None:
        return None
    package = os.path.dirname(spec.origin)
    candidates = sorted(
        glob.glob(os.path.join(os.path.dirname(package), "scipy.libs", "libscipy_openblas*.so*"))
    )
    candidates += sorted(glob.glob(os.path.join(package, ".dylibs", "libscipy_openblas*.dylib")))
    for path in candidates:
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_", ""):
            try:
                pbsv, posv = getattr(library, prefix + "dpbsv_"), getattr(library, prefix + "dposv_")
            except AttributeError:
                continue
            for routine in (pbsv, posv):
                routine.restype = None
            return pbsv, posv
    return None


_ROUTINES = _scipy_lapack()
"""SciPy's ``dpbsv_`` and ``dposv_`` (Fortran calling convention), or ``None``."""


def solveh_banded_upper(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b for a symmetric positive-definite banded A given in upper form, as
    ``scipy.linalg.solveh_banded(ab, b)`` does (LAPACK ``dpbsv``; neither input is changed).

    Args:
        ab: (kd + 1, n) the upper band of A, row kd the diagonal (SciPy's upper form); kd >= 2.
        b: (n,) or (n, k) the right-hand side(s).

    Returns:
        x, shaped as ``b``.

    Raises:
        numpy.linalg.LinAlgError: A is not positive definite (SciPy's message).
        ValueError: a non-finite input, or shapes that do not fit (SciPy's messages).
    """
    if _ROUTINES is None or ab.shape[0] < 3 or b.ndim > 2 or b.size == 0:  # SciPy's other paths
        from scipy.linalg import solveh_banded

        return solveh_banded(ab, b)
    a1 = np.array(ab, dtype=np.float64, order="F")  # copies, as f2py's intent(in,copy) does
    x = np.array(b, dtype=np.float64, order="F")
    if not (np.isfinite(a1).all() and np.isfinite(x).all()):
        raise ValueError("array must not contain infs or NaNs")
    if a1.shape[-1] != x.shape[0]:
        raise ValueError("shapes of ab and b are not compatible.")
    kd, n = a1.shape[0] - 1, a1.shape[1]
    nrhs = 1 if x.ndim == 1 else x.shape[1]
    info = _INT(0)
    pbsv = _ROUTINES[0]
    pbsv(
        ctypes.c_char_p(b"U"), ctypes.byref(_INT(n)), ctypes.byref(_INT(kd)), ctypes.byref(_INT(nrhs)),
        a1.ctypes.data_as(_P_DOUBLE), ctypes.byref(_INT(kd + 1)), x.ctypes.data_as(_P_DOUBLE),
        ctypes.byref(_INT(n)), ctypes.byref(info), ctypes.c_size_t(1),
    )  # fmt: skip
    if info.value > 0:
        raise np.linalg.LinAlgError(f"{info.value}th leading minor not positive definite")
    if info.value < 0:
        raise ValueError(f"illegal value in {-info.value}th argument of internal pbsv")
    return x


def posv_lower_in_place(a: np.ndarray, b: np.ndarray) -> int:
    """Solve A x = b in place for a symmetric positive-definite A whose lower triangle (column-major) is
    given, as ``scipy.linalg.lapack.dposv(a, b, lower=1, overwrite_a=1, overwrite_b=1)`` does on
    Fortran-ordered float64 arrays: ``a`` becomes the Cholesky factor, ``b`` the solution x.

    Args:
        a: (n, n) float64, Fortran-contiguous (e.g. the transpose of a C-ordered array).
        b: (n,) float64, contiguous.

    Returns:
        LAPACK's ``info``: 0 solved, > 0 the leading minor of that order is not positive definite.
    """
    if _ROUTINES is None:
        from scipy.linalg.lapack import dposv

        _, x, info = dposv(a, b, lower=1, overwrite_a=1, overwrite_b=1)
        if x is not b:
            b[:] = x
        return int(info)
    if not (
        a.flags.f_contiguous and a.dtype == np.float64 and b.flags.c_contiguous and b.dtype == np.float64
    ):
        raise ValueError("posv_lower_in_place: a must be Fortran-contiguous float64 and b contiguous float64")
    n = a.shape[0]
    info = _INT(0)
    posv = _ROUTINES[1]
    posv(
        ctypes.c_char_p(b"L"), ctypes.byref(_INT(n)), ctypes.byref(_INT(1)), a.ctypes.data_as(_P_DOUBLE),
        ctypes.byref(_INT(n)), b.ctypes.data_as(_P_DOUBLE), ctypes.byref(_INT(n)), ctypes.byref(info),
        ctypes.c_size_t(1),
    )  # fmt: skip
    return info.value


def posv_lower_bound(a: np.ndarray, b: np.ndarray) -> Callable[[], int]:
    """:func:`posv_lower_in_place` bound to two work arrays that are solved again and again (the IK step's
    normal equations): the ``ctypes`` arguments (the pointers to ``a`` and ``b``, the sizes) are built once
    here instead of at each call, which was most of the call's time (~10 us of ~15 us). Each call of the
    returned function solves the current contents of ``a`` and ``b`` in place, exactly as
    ``posv_lower_in_place(a, b)`` does (the same routine, the same arguments; tests/test_lapack.py), and
    returns LAPACK's ``info``. The arrays must stay alive and in place (never rebound, only written).

    Raises:
        ValueError: ``a`` is not Fortran-contiguous float64 or ``b`` not contiguous float64.
    """
    if not (
        a.flags.f_contiguous and a.dtype == np.float64 and b.flags.c_contiguous and b.dtype == np.float64
    ):
        raise ValueError("posv_lower_bound: a must be Fortran-contiguous float64 and b contiguous float64")
    if _ROUTINES is None:
        return lambda: posv_lower_in_place(a, b)
    n = a.shape[0]
    info = _INT(0)
    posv = _ROUTINES[1]
    arguments = (
        ctypes.c_char_p(b"L"), ctypes.byref(_INT(n)), ctypes.byref(_INT(1)), a.ctypes.data_as(_P_DOUBLE),
        ctypes.byref(_INT(n)), b.ctypes.data_as(_P_DOUBLE), ctypes.byref(_INT(n)), ctypes.byref(info),
        ctypes.c_size_t(1),
    )  # fmt: skip

    def solve() -> int:
        posv(*arguments)
        return info.value

    return solve
