"""Nothing lost: signals at start-up, mid-walk and while closing, a full disk, concurrent writers, and an
unstable simulation or a MuJoCo fatal error in either tick. The command line runs as a real process
(``lola-sim run``); the recordings are checked with ``rerun rrd verify``, the result files by reading them
back."""

from __future__ import annotations

import ctypes
import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from lola_sim.result import RunResult
from lola_sim.simulation import runner
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.model import SCENE_PATH
from lola_sim.world.scenario import load_scenario
from lola_sim.world.scene import build_scene

RERUN = Path(sys.executable).parent / "rerun"
LOLA_SIM = [sys.executable, "-m", "lola_sim.cli"]


def _start(tmp_path: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(Path(__file__).parents[1])}
    return subprocess.Popen(
        [*LOLA_SIM, "run", *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip


def _handlers_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM (its handler from lola_sim.simulation.interrupts is in place)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


def _wait_for(condition, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.01)


def _verify(recording: Path) -> None:
    check = subprocess.run([str(RERUN), "rrd", "verify", str(recording)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr


def _one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def _walking(tmp_path: Path, proc: subprocess.Popen) -> None:
    """Wait until the walk has started: the recorder's temporary file exists."""
    _wait_for(lambda: any(tmp_path.glob(".run.rrd.*.partial")) or proc.poll() is not None)
    assert proc.poll() is None, proc.communicate()
    time.sleep(0.3)


@pytest.mark.slow
@pytest.mark.parametrize(
    "signals",
    [["SIGTERM"], ["SIGINT"], ["SIGHUP"], ["SIGINT"] * 8, ["SIGTERM", "SIGINT"] * 4, ["SIGINT", "SIGHUP"]],
)
def test_signals_mid_walk_leave_an_interrupted_result_and_a_valid_recording(tmp_path, signals):
    proc = _start(tmp_path, "stairs", "--method", "off", "--tick", "python", "--record", "run.rrd",
                  "--json", "run.json")  # fmt: skip
    _walking(tmp_path, proc)
    for name in signals:  # repeated ones arrive while the result and the recording are being written
        proc.send_signal(getattr(signal, name))
        time.sleep(0.02)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    result = RunResult.from_json(tmp_path / "run.json")
    assert result.outcome == "interrupted" and signals[0] in result.message
    _verify(tmp_path / "run.rrd")
    assert not list(tmp_path.glob(".*.partial")) and not list(tmp_path.glob(".*.tmp"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_at_start_up_gives_one_line_and_no_files(tmp_path, name):
    proc = _start(tmp_path, "flat_walk", "--record", "run.rrd", "--json", "run.json")
    _wait_for(lambda: proc.poll() is not None or _handlers_installed(proc.pid))
    proc.send_signal(getattr(signal, name))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert f"interrupted ({name}) before the walk started" in _one_line(err)
    assert not list(tmp_path.iterdir())


#: The console script's own lines (pip writes them for ``lola-sim = "lola_sim.cli:main"``), with a signal
#: sent by the process to itself while it imports the command line's modules (``lola_sim.cli.commands``).
_SIGNAL_WHILE_IMPORTING = """
import os, signal, sys
class SignalOnImport:
    def find_spec(self, name, path=None, target=None):
        if name == "lola_sim.cli.commands":
            os.kill(os.getpid(), signal.{name})
        return None
sys.meta_path.insert(0, SignalOnImport())
from lola_sim.cli import main
sys.exit(main())
"""


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_while_the_program_imports_gives_one_line_and_exit_130(tmp_path, name):
    """The console script's entry point handles signals before the command line's modules import: a signal
    then (SIGTERM used to end the process silently, SIGINT with a traceback) gets the one line and 130."""
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["lola-sim"] == "lola_sim.cli:main"  # what the program below runs
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(Path(__file__).parents[1])}
    program = _SIGNAL_WHILE_IMPORTING.replace("{name}", name)
    args = ["run", "flat_walk", "--record", "run.rrd", "--json", "run.json"]
    done = subprocess.run([sys.executable, "-c", program, *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 130, done.stderr
    assert f"interrupted ({name}) before the walk started" in _one_line(done.stderr)
    assert not list(tmp_path.iterdir())


def test_importing_the_entry_point_leaves_the_signal_handlers_alone():
    """``import lola_sim.cli`` (tests, callers in Python) installs nothing; only ``main()`` of the program.
    Compared with the handlers the child started with (a background job starts with SIGINT ignored)."""
    done = subprocess.run(
        [sys.executable, "-c", "import signal\nbefore = [signal.getsignal(s) for s in (signal.SIGTERM, "
         "signal.SIGINT)]\nimport lola_sim.cli\nafter = [signal.getsignal(s) for s in (signal.SIGTERM, "
         "signal.SIGINT)]\nprint(before == after, len(after) == 2)"],
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}, capture_output=True, text=True,
    )  # fmt: skip
    assert done.stdout.split() == ["True", "True"], done.stderr


def test_a_signal_inside_an_extension_modules_import_is_an_interruption(monkeypatch, capsys):
    """A signal while a C extension initializes (``import mujoco`` in ``lola-sim run``, measured at 0.4 s)
    reaches the command line as ``ImportError("initialization failed")`` caused by the KeyboardInterrupt:
    the one line and 130, as for any signal before the walk; any other ImportError is no interruption."""
    from lola_sim.cli import commands

    def interrupted_import(argv):
        try:
            raise KeyboardInterrupt("SIGTERM")
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(commands, "_main", interrupted_import)
    assert commands.main([]) == 130
    assert "interrupted (SIGTERM) before the walk started" in _one_line(capsys.readouterr().err)

    def missing(argv):
        raise ImportError("no module named x")

    monkeypatch.setattr(commands, "_main", missing)
    with pytest.raises(ImportError, match="no module named x"):
        commands.main([])


def _mount_full_disk(path: Path) -> None:
    path.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(path)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")


@pytest.mark.slow
def test_a_full_disk_while_recording_keeps_the_json_with_one_line_and_exit_3(tmp_path):
    full = tmp_path / "full"
    _mount_full_disk(full)
    try:
        args = ("flat_walk", "--method", "constant", "--steps", "3", "--record", "full/run.rrd")
        proc = _start(tmp_path, *args, "--json", "run.json")
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 3, err
        assert "could not write full/run.rrd: no space left on the device" in _one_line(err)
        assert RunResult.from_json(tmp_path / "run.json").outcome == "completed"  # the walk is kept
        assert not list(full.iterdir())  # no unfinished recording left behind
    finally:
        subprocess.run(["umount", str(full)], check=False)


@pytest.mark.slow
def test_a_full_disk_for_the_json_gives_one_line_and_exit_3(tmp_path):
    full = tmp_path / "full"
    _mount_full_disk(full)
    try:
        fill = os.open(full / "fill", os.O_WRONLY | os.O_CREAT)  # fill the file system to the last block
        try:
            while os.write(fill, b"\0" * 4096):
                pass
        except OSError:
            pass
        finally:
            os.close(fill)
        args = ("flat_walk", "--method", "constant", "--steps", "2", "--json", "full/run.json")
        proc = _start(tmp_path, *args)
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 3, err
        assert "could not write full/run.json: no space left on the device" in _one_line(err)
        assert "| outcome | completed |" in out  # the summary still reaches the user
        assert sorted(p.name for p in full.iterdir()) == ["fill"]
    finally:
        subprocess.run(["umount", str(full)], check=False)


@pytest.mark.slow
def test_two_runs_writing_the_same_files_at_once_leave_whole_files(tmp_path):
    args = ("flat_walk", "--method", "constant", "--steps", "2", "--record", "run.rrd", "--json", "run.json")
    procs = [_start(tmp_path, *args) for _ in range(2)]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    assert RunResult.from_json(tmp_path / "run.json").outcome == "completed"
    _verify(tmp_path / "run.rrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.rrd"]  # no temporary file left


def _unstable_after(t: float):
    """An on_tick hook that makes MuJoCo's state non-finite after ``t`` [s] (MuJoCo then resets the data)."""

    def hook(model, data) -> bool:
        if data.time > t:
            data.qvel[6] = 1e30
        return True

    return hook


@pytest.mark.parametrize("tick", ["compiled", "python"])
def test_an_unstable_simulation_is_outcome_error_with_its_time_and_mujocos_message(tmp_path, tick):
    config = RunConfig(load_scenario("flat_walk"), "constant", max_steps=2, tick=tick,
                       on_tick=_unstable_after(0.5), record_path=tmp_path / "run.rrd")  # fmt: skip
    result = run(config)
    assert result.outcome == "error"
    assert "simulation error at t=0.501 s" in result.message
    assert "Nan, Inf or huge value in QVEL" in result.message  # MuJoCo's own words
    # the ticks up to the reset are kept, none after it (the compiled tick logs the reset tick's row too)
    assert result.extra["ticks"] == (501 if tick == "compiled" else 500)
    _verify(tmp_path / "run.rrd")
    result.to_json(tmp_path / "run.json")
    assert json.loads((tmp_path / "run.json").read_text())["outcome"] == "error"


def _small_arena_scene(tmp_path: Path, memory: str = "4K") -> Path:
    """The shipped scene with MuJoCo's arena cut to ``memory``: the second step overflows MuJoCo's stack
    (``mju_error`` "mj_stackAlloc: out of memory"), a fatal error, not a warning."""
    folder = tmp_path / "scene"
    shutil.copytree(SCENE_PATH.parent, folder)
    scene = folder / SCENE_PATH.name
    include = '<include file="lola.xml"/>'
    text = scene.read_text()
    assert include in text
    scene.write_text(text.replace(include, f'{include}\n  <size memory="{memory}"/>'))
    return scene


@pytest.mark.parametrize(
    "tick, hook, build",
    [
        ("compiled", None, "aot"),
        ("compiled", None, "jit"),
        ("compiled", "on_tick", "aot"),
        ("python", None, ""),
    ],
)
def test_a_mujoco_fatal_error_in_either_tick_is_outcome_error_with_mujocos_message(
    tmp_path, monkeypatch, tick, hook, build
):
    # compiled without a hook: the whole ticks inside compiled code (walk_ticks' guarded mj_step: guard.c in
    # the ahead-of-time extension, the LLVM IR guard with Numba's JIT); with on_tick: tick by tick, MuJoCo's
    # step from Python
    if build:
        monkeypatch.setenv("LOLA_SIM_TICK_BUILD", build)
    scene = _small_arena_scene(tmp_path)
    monkeypatch.setattr(runner, "build_scene", functools.partial(build_scene, scene_path=scene))
    config = RunConfig(load_scenario("flat_walk"), "constant", max_steps=2, tick=tick,
                       on_tick=(lambda model, data: True) if hook else None,
                       record_path=tmp_path / "run.rrd")  # fmt: skip
    result = run(config)  # a process that survives: the compiled tick's mju_error used to end it
    assert result.outcome == "error"
    assert result.message.startswith("simulation error at t=0.001 s: MuJoCo error: mj_stackAlloc: out of")
    assert 'increase <size memory="..."/>' in result.message  # MuJoCo's own words, whole
    assert result.extra["ticks"] == 1 and result.sim_time == pytest.approx(0.001)  # the tick before is kept
    assert result.extra["tick_build"] == (build or "python")
    _verify(tmp_path / "run.rrd")


@pytest.mark.parametrize("tick", ["compiled", "python"])
def test_an_arena_too_small_for_the_constraints_is_outcome_error_not_a_fall(tmp_path, monkeypatch, tick):
    """With 8K of arena MuJoCo steps on but leaves constraints out (a warning, not mju_error), and the robot
    sinks into the floor: that is MuJoCo's failure, said in its words, not a fall of the controller."""
    scene = _small_arena_scene(tmp_path, memory="8K")
    monkeypatch.setattr(runner, "build_scene", functools.partial(build_scene, scene_path=scene))
    result = run(RunConfig(load_scenario("flat_walk"), "constant", max_steps=2, tick=tick))
    assert result.outcome == "error" and result.fall_time is None
    assert result.message.startswith(
        "simulation error at t=0.002 s: MuJoCo: Insufficient arena memory for the"
    )
    # the ticks up to the warning are kept (the compiled tick logs the warning's tick too, as for a reset)
    assert result.extra["ticks"] == (2 if tick == "compiled" else 1)


def test_the_compiled_step_guard_returns_mujocos_error_and_gives_the_hook_back(tmp_path):
    """The guarded ``mj_step`` of compiled code: 0 after a step, 1 and MuJoCo's text after ``mju_error``;
    then MuJoCo's error hook is as before, so a step from Python still raises the bindings' FatalError."""
    import mujoco
    from numba import njit

    from lola_sim.control.compiled import kernels

    kernels.jit()  # the JIT build's guard (LLVM IR); the extension's (guard.c) is in the runs above
    from lola_sim.control.compiled.c_calls import MUJOCO_LIBRARY, mj_step, mujoco_error_message

    @njit
    def guarded_step(model, data):
        return mj_step(model, data)

    model = build_scene(scene_path=_small_arena_scene(tmp_path)).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert guarded_step(model._address, data._address) == 0 and data.time == pytest.approx(0.001)
    assert guarded_step(model._address, data._address) == 1  # the second step overflows (as in a run)
    assert mujoco_error_message().startswith("mj_stackAlloc: out of memory")
    assert ctypes.c_void_p.in_dll(ctypes.CDLL(MUJOCO_LIBRARY), "mju_user_error").value is None
    fresh = mujoco.MjData(model)
    mujoco.mj_forward(model, fresh)
    with pytest.raises(mujoco.FatalError, match="mj_stackAlloc: out of memory"):
        for _ in range(2):
            mujoco.mj_step(model, fresh)


def test_a_mujoco_fatal_error_ends_the_program_with_exit_1_a_result_and_a_recording(tmp_path):
    """The command line itself (a real process): exit 1 as for other simulation errors, the result JSON
    says ``error`` with MuJoCo's message, the recording verifies, no traceback."""
    scene = _small_arena_scene(tmp_path)
    program = (
        "import functools, sys\n"
        "import lola_sim.simulation.runner as s\n"
        "from lola_sim.world.scene import build_scene\n"
        f"s.build_scene = functools.partial(build_scene, scene_path={str(scene)!r})\n"
        "from lola_sim.cli.commands import main\n"
        "sys.exit(main())\n"
    )
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(Path(__file__).parents[1])}
    args = [
        "run",
        "flat_walk",
        "--method",
        "constant",
        "--steps",
        "2",
        "--record",
        "run.rrd",
        "--json",
        "run.json",
    ]
    done = subprocess.run([sys.executable, "-c", program, *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    result = RunResult.from_json(tmp_path / "run.json")
    assert result.outcome == "error" and "MuJoCo error: mj_stackAlloc" in result.message
    _verify(tmp_path / "run.rrd")
