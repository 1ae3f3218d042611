"""The 1 kHz tick compiled with Numba: sensors, estimator, stabilizer and whole-body IK step in one call.

The Python modules (lola_sim.control.sensors, estimator, controller, planners.ik) are the reference
implementation; every function here is tested against its Python twin. See docs/DESIGN_NOTES.md "Compiled
tick".

Numba keys a cached function on its own file's time stamp only, so a cache made before a change to a
callee, a constant or the layout in another file would be loaded as if nothing had changed (measured: the
compiled tick kept an old stabilizer inlined, docs/DESIGN_NOTES.md "Stairs"). The cache therefore lives in a
folder named by a digest of every source the compiled code is built from (:func:`source_digest`): a change
to any of them compiles afresh, and the old folder is never read again.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[3]

#: The sources compiled code is built from: its own modules, the Python modules whose constants and
#: classes it takes (control), the shared names, and the planners' IK task layout and kinematics.
SOURCES = (
    "lola_sim/control/**/*.py",
    "lola_sim/control/**/*.c",
    "lola_sim/defaults.py",
    "planners/ik_tasks.py",
    "planners/ik_config.py",
    "planners/kinematics.py",
    "planners/robot.py",
    "planners/errors.py",
)


def source_digest(root: Path = _ROOT, patterns: tuple[str, ...] = SOURCES) -> str:
    """A hex digest (16 characters) of the names and bytes of the files ``patterns`` match below ``root``."""
    h = hashlib.sha256()
    for path in sorted({p for pattern in patterns for p in root.glob(pattern)}):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir(digest: str | None = None) -> Path:
    """Where Numba caches the compiled tick: ``$NUMBA_CACHE_DIR`` (else ``$XDG_CACHE_HOME/lola-sim/numba``,
    else ``~/.cache/lola-sim/numba``), then the sources' digest."""
    base = os.environ.get("NUMBA_CACHE_DIR") or Path(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "lola-sim", "numba"
    )
    return Path(base) / (digest or source_digest())


def cache_variable() -> str:
    """The environment variable that chose :func:`cache_dir`'s base (for messages): ``$NUMBA_CACHE_DIR``,
    ``$XDG_CACHE_HOME`` or ``$HOME`` (``~/.cache``)."""
    for name in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME"):
        if os.environ.get(name):
            return f"${name}"
    return "$HOME"


def check_cache_dir() -> Path:
    """:func:`cache_dir`, made (with its parents) and written to once: a folder that cannot hold the cache
    (a file, below a file, no write permission, a name too long) is an error here, before Numba is imported.
    Numba's JIT falls back to ``__pycache__`` next to the installed sources otherwise (it wrote 79 files
    into the package's own folder).

    Raises:
        ConfigError: naming the variable that chose the folder, the folder and the system's reason.
    """
    import tempfile

    from planners.errors import ConfigError

    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ConfigError(
            cache_variable(),
            "value",
            f"the compiled tick's cache folder {str(folder)!r} cannot be written: {exc.strerror or exc}",
            "a folder this user can write, or NUMBA_CACHE_DIR / XDG_CACHE_HOME set to one",
        ) from None
    return folder
