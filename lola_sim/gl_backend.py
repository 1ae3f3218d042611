"""MuJoCo's OpenGL backend (``MUJOCO_GL``), chosen before mujoco is imported: it reads the variable once,
on import (and dm_control too). Standard library only.

:func:`default_headless` runs when ``lola_sim`` is imported: without a display the headless EGL backend,
unless the caller chose. The command line then adjusts per command (:func:`for_command`).
"""

from __future__ import annotations

import os
import sys

#: Commands that never render: MuJoCo's OpenGL backend stays off for them unless the caller chose one.
NO_RENDERING = ("run", "demo", "scenarios")

_defaulted = False  # MUJOCO_GL was set by default_headless, not by the caller


def default_headless() -> None:
    """Without a display (``DISPLAY``, ``WAYLAND_DISPLAY``) and an explicit ``MUJOCO_GL``: ``egl``."""
    global _defaulted
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if "MUJOCO_GL" not in os.environ and not display:
        os.environ["MUJOCO_GL"] = "egl"
        _defaulted = True


def for_command(command: str) -> None:
    """The backend for ``command`` where the caller did not choose one: none for :data:`NO_RENDERING`
    (``disable``: mujoco's import then skips its EGL context and PyOpenGL, about 0.1 s of a run's start-up),
    the headless EGL for the others, the default (a window) for ``view``. Nothing once mujoco is imported."""
    chosen = "MUJOCO_GL" in os.environ and not _defaulted
    if chosen or "mujoco" in sys.modules:
        return
    if command in NO_RENDERING:
        os.environ["MUJOCO_GL"] = "disable"
    elif command != "view":
        os.environ.setdefault("MUJOCO_GL", "egl")


#: The values of ``MUJOCO_GL`` that mujoco's import accepts on Linux (any case, blanks around ignored;
#: ``mujoco/rendering/classic/gl_context.py``): a backend, or rendering turned off.
VALID_VALUES = ("", "enable", "enabled", "on", "true", "1", "glfw", "glx", "egl", "osmesa",
                "disable", "disabled", "off", "false", "0")  # fmt: skip


def check_value() -> None:
    """Refuse a ``MUJOCO_GL`` that mujoco's import would reject with a ``RuntimeError`` (every command
    imports mujoco): call before mujoco is imported.

    Raises:
        ConfigError: another value, naming the variable and the values allowed.
    """
    from planners.errors import ConfigError

    value = os.environ.get("MUJOCO_GL")
    if value is not None and value.strip().lower() not in VALID_VALUES and "mujoco" not in sys.modules:
        raise ConfigError(
            "$MUJOCO_GL",
            "value",
            f"got {value!r}",
            "egl (headless), osmesa, glfw or glx (a display), disable",
        )


def caller_environment() -> dict[str, str]:
    """``os.environ`` without a ``MUJOCO_GL`` that :func:`default_headless` set: for a child ``lola-sim``
    process that should choose its own backend as a user's command does."""
    env = dict(os.environ)
    if _defaulted:
        env.pop("MUJOCO_GL", None)
    return env
