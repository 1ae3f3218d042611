"""The versions of Python and of the installed distributions a result names, read without
``importlib.metadata`` (standard library only: the command line's ``--version`` uses it too)."""

from __future__ import annotations

import functools
import os
import platform
import re
import sys

#: Distributions whose versions go into every result file.
PACKAGES = ("lola-sim", "mujoco", "pin", "numpy", "scipy", "nlopt", "rerun-sdk", "dm-control")


def package_versions() -> dict[str, str | None]:
    """Python and the versions of the packages a run depends on (``None``: not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        out[name] = distribution_version(name)
    return out


def distribution_version(name: str) -> str | None:
    """The installed version of distribution ``name`` (``None``: not installed), as
    ``importlib.metadata.version`` gives it.

    Read from the ``Version:`` line of the first ``<name>-<version>.dist-info/METADATA`` on ``sys.path``, the
    file ``importlib.metadata`` reads: that module and its e-mail parser would add about 50 ms to every
    run's start-up. Other kinds of installs (``.egg-info``) fall back to ``importlib.metadata``.
    """
    found = _dist_infos(tuple(sys.path)).get(_normalized(name))
    if found is not None:
        try:
            with open(os.path.join(*found, "METADATA"), encoding="utf-8") as f:
                for line in f:
                    if not line.strip():
                        break  # the end of the headers
                    if line.startswith("Version:"):
                        return line.partition(":")[2].strip()
        except OSError:
            pass
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _normalized(name: str) -> str:
    """A distribution name as the packaging specification compares names (PEP 503)."""
    return re.sub(r"[-_.]+", "_", name).lower()


@functools.cache
def _dist_infos(path: tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """The first ``(folder, <name>-<version>.dist-info)`` of each normalized distribution name on ``path``
    (``sys.path``): each folder listed once per process (zips and missing folders have none)."""
    first: dict[str, tuple[str, str]] = {}
    for folder in path:
        try:
            entries = sorted(e for e in os.listdir(folder or ".") if e.endswith(".dist-info"))
        except OSError:
            continue
        for entry in entries:
            first.setdefault(_normalized(entry.partition("-")[0]), (folder or ".", entry))
    return first
