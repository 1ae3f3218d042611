"""MuJoCo's OpenGL backend per command (lola_sim/gl_backend.py): off for a walk, EGL for rendering, the
caller's choice always kept."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import lola_sim.gl_backend as gl_backend

ROOT = Path(__file__).parents[1]


@pytest.fixture
def fresh(monkeypatch):
    """An environment without MUJOCO_GL or a display, as if mujoco were not imported yet."""
    for name in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(gl_backend, "_defaulted", False)
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)


@pytest.mark.parametrize(
    ("command", "backend"), [("run", "disable"), ("demo", "disable"), ("render", "egl"), ("bench", "egl")]
)
def test_the_headless_default_follows_the_command(fresh, command, backend):
    gl_backend.default_headless()
    assert os.environ["MUJOCO_GL"] == "egl"
    gl_backend.for_command(command)
    assert os.environ["MUJOCO_GL"] == backend


def test_the_callers_choice_and_an_imported_mujoco_are_kept(fresh, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    gl_backend.default_headless()
    gl_backend.for_command("run")
    assert os.environ["MUJOCO_GL"] == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    gl_backend.default_headless()
    monkeypatch.setitem(sys.modules, "mujoco", object())
    gl_backend.for_command("run")
    assert os.environ["MUJOCO_GL"] == "egl"  # mujoco already chose: changing the variable would lie


def test_the_viewer_keeps_a_display_default(fresh, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":99")
    gl_backend.default_headless()
    gl_backend.for_command("view")
    assert "MUJOCO_GL" not in os.environ


def test_a_walk_from_the_command_line_imports_no_opengl(tmp_path):
    """The program's own start-up: ``lola-sim run`` without MUJOCO_GL walks without PyOpenGL."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT)
    code = (
        "import sys; from lola_sim.cli import main; "
        f"code = main(['run', 'flat_walk', '--steps', '1', '--json', {str(tmp_path / 'r.json')!r}]); "
        "print('OPENGL', 'OpenGL' in sys.modules, code)"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert "OPENGL False 0" in out.stdout, out.stdout + out.stderr


def test_a_child_command_chooses_its_own_backend(fresh, monkeypatch):
    gl_backend.default_headless()
    assert "MUJOCO_GL" not in gl_backend.caller_environment()
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setattr(gl_backend, "_defaulted", False)
    assert gl_backend.caller_environment()["MUJOCO_GL"] == "osmesa"
