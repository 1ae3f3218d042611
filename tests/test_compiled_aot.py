"""The compiled tick built ahead of time (lola_sim.control.compiled.aot): the argument types it is built for,
the build under a lock, the JIT fallback, and the same runs as Numba's JIT build."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import threading
import time

import numba
import numpy as np
import pytest

from lola_sim.control.compiled import aot, tick_arguments
from lola_sim.control.compiled.build_aot import numba_type
from lola_sim.control.sensors import SensorNoise
from lola_sim.result import without_timings
from lola_sim.simulation.runner import RunConfig, _Run, run
from lola_sim.world.scenario import load_scenario
from planners.errors import ConfigError, UsageError


def _tick(**config) -> tick_arguments.TickArguments:
    return _Run(RunConfig(load_scenario(config.pop("scenario", "flat_walk")), **config)).loop.tick


@pytest.fixture(scope="module")
def lola():
    return _tick()


def test_the_type_specs_are_numbas_types_of_every_compiled_call():
    """type_spec (no Numba) gives what numba.typeof gives for every argument of every export, for both
    robots, noisy sensors and a terrain with boxes; all four share one extension (one key)."""
    keys = set()
    for config in (
        {},
        {"robot": "talos"},
        {"sensor_noise": SensorNoise.moderate()},
        {"scenario": "stairs_18"},
    ):
        calls = _tick(**config).compiled_calls()
        assert set(calls) == set(aot.EXPORTS)
        for name, args in calls.items():
            for i, arg in enumerate(args):
                assert numba_type(aot.type_spec(arg)) == numba.typeof(arg), (config, name, i)
        keys.add(aot.extension_key(aot.signature_specs(calls)))
    assert len(keys) == 1


def test_the_type_spec_tells_layouts_and_refuses_what_it_does_not_know():
    a = np.zeros((4, 3))
    assert aot.type_spec(a) == ["array", "<f8", 2, "C", False]
    assert aot.type_spec(a.T)[3] == "F" and aot.type_spec(a[:, :2])[3] == "A"
    a.flags.writeable = False
    assert aot.type_spec(a)[4] is True
    assert aot.type_spec((1, 2.0, True, np.int32(3))) == [
        "tuple",
        [["scalar", "<i8"], ["scalar", "<f8"], ["scalar", "|b1"], ["scalar", "<i4"]],
    ]
    with pytest.raises(ConfigError, match="a Point"):
        from typing import NamedTuple

        class Point(NamedTuple):
            x: float

        aot.type_spec(Point(1.0))  # Numba types a NamedTuple differently from a plain tuple


def test_the_extension_refuses_arguments_of_other_types(lola):
    """An export unboxes an array by its item size only; the check before each call refuses a wrong layout."""
    if lola.functions.build != "aot":
        pytest.skip("the ahead-of-time tick is not built here (no C compiler)")
    args = list(lola.compiled_calls()["write_ctrl"])
    lola.functions.check("write_ctrl", tuple(args))
    args[2] = np.zeros((len(args[2]), 2))[:, 0]  # a strided view: layout A, not C
    with pytest.raises(UsageError, match=r"write_ctrl got argument 2 .* \(set LOLA_SIM_TICK_BUILD=jit"):
        lola.functions.check("write_ctrl", tuple(args))


_RACER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from lola_sim.control.compiled import aot
    out, counter = Path(sys.argv[1]), Path(sys.argv[2])
    def fake_build(request):  # stands in for the child that runs numba.pycc: slow, counted
        script = ("import json, sys, time; from pathlib import Path;"
                  "r = json.loads(Path(sys.argv[1]).read_text());"
                  f"open({str(counter)!r}, 'a').write('built\\\\n'); time.sleep(1.0);"
                  "Path(r['output']).write_text('so')")
        return [sys.executable, "-c", script, str(request)]
    aot._build_command = fake_build
    aot._build({"walk_ticks": []}, out, out.with_suffix(".failed"), lambda line: None)
    print(out.read_text())
    """
)


def test_processes_that_build_at_once_build_once_and_see_the_whole_file(tmp_path):
    """The bench's pool: two processes asking for the same missing extension; one builds (under the lock, into
    a temporary folder renamed into place), the other waits and finds it."""
    out, counter = tmp_path / "aot" / "lola_tick_x.so", tmp_path / "builds.txt"
    racers = [
        subprocess.Popen(
            [sys.executable, "-c", _RACER, str(out), str(counter)], stdout=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    outputs = [r.communicate(timeout=120)[0].strip() for r in racers]
    assert [r.returncode for r in racers] == [0, 0]
    assert outputs == ["so", "so"]
    assert counter.read_text() == "built\n"
    assert sorted(p.name for p in out.parent.iterdir()) == [".lock", "lola_tick_x.so"]  # no temporary left


def test_a_failed_build_is_said_once_and_not_retried(tmp_path, monkeypatch):
    out = tmp_path / "aot" / "lola_tick_y.so"
    monkeypatch.setattr(
        aot, "_build_command", lambda request: [sys.executable, "-c", "raise SystemExit('no')"]
    )
    with pytest.raises(RuntimeError, match="the build failed: no"):
        aot._build({}, out, out.with_suffix(".failed"), lambda line: None)
    monkeypatch.setattr(aot, "_build_command", lambda request: pytest.fail("retried"))
    with pytest.raises(RuntimeError, match="its build failed before"):
        aot._build({}, out, out.with_suffix(".failed"), lambda line: None)


def test_without_a_c_compiler_the_jit_build_runs_with_one_line(lola, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(aot, "extension_path", lambda key: tmp_path / "aot" / f"lola_tick_{key}.so")
    monkeypatch.setattr(aot, "c_compiler", lambda: None)
    monkeypatch.setattr(tick_arguments, "_FALLBACK", [])
    calls = lola.compiled_calls()
    assert isinstance(tick_arguments.tick_functions(calls), tick_arguments.JitTick)
    assert isinstance(tick_arguments.tick_functions(calls), tick_arguments.JitTick)
    err = capsys.readouterr().err
    assert (
        err == "lola-sim: no ahead-of-time tick (no C compiler (sysconfig CC) on PATH); using Numba's JIT\n"
    )
    monkeypatch.setenv("LOLA_SIM_TICK_BUILD", "aot")  # asked for explicitly: an error
    with pytest.raises(ConfigError, match=r"LOLA_SIM_TICK_BUILD.*'aot'.*no C compiler.*auto"):
        tick_arguments.tick_functions(calls)
    monkeypatch.setenv("LOLA_SIM_TICK_BUILD", "fast")
    with pytest.raises(ConfigError, match=r"LOLA_SIM_TICK_BUILD.*'fast'.*auto or aot or jit"):
        tick_arguments.tick_functions(calls)


@pytest.mark.slow
@pytest.mark.parametrize(
    "scenario, noise",
    [("platform_12_5", "ideal"), ("stairs_18", "ideal"), ("flat_walk", "ideal"), ("flat_walk", "moderate")],
)
def test_the_ahead_of_time_and_the_jit_builds_walk_the_same_run(scenario, noise, monkeypatch):
    """The same kernels through numba.pycc and through Numba's JIT: the same result file to the bit (timings,
    versions and the build's name aside)."""
    config = RunConfig(load_scenario(scenario), "on", sensor_noise=SensorNoise.named(noise))
    results = {}
    for build in ("aot", "jit"):
        monkeypatch.setenv("LOLA_SIM_TICK_BUILD", build)
        result = run(config)
        assert result.extra["tick_build"] == build
        results[build] = json.dumps(without_timings(result.to_dict()), sort_keys=True)
    assert results["aot"] == results["jit"]


@pytest.mark.parametrize("build", ["aot", "jit"])
def test_whole_ticks_release_the_gil_in_both_builds(build, monkeypatch):
    """walk_ticks is ``nogil`` (a planning thread runs meanwhile, simulation/runner.py): the extension's
    export releases the GIL as Numba's dispatcher does. With a switch interval of 30 s nothing else makes the
    walking thread let go, so a counting thread advances during the call only if the call released it."""
    monkeypatch.setenv("LOLA_SIM_TICK_BUILD", build)
    walk = _Run(RunConfig(load_scenario("flat_walk"), max_sim_time=0.05))
    walk.execute()
    tick, n = walk.loop.tick, 300
    assert tick.functions.build == build
    tick.log.reserve(n)
    tick.record.reserve(tick.log.rows + n, n)
    args = (n, walk.loop._t, *tick._walk_arguments(tick.log.rows), tick.noise(n))
    counts, stop = [0], threading.Event()

    def count():
        while not stop.is_set():
            counts[0] += 1
            time.sleep(0)  # lets go of the GIL at every count

    thread = threading.Thread(target=count)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        thread.start()
        time.sleep(0.05)
        before = counts[0]
        ran = tick.functions.walk_ticks(*args)[0]
        during = counts[0] - before
        ctrl = tick.compiled_calls()["write_ctrl"]  # an export without nogil, called for about as long
        tick.functions.write_ctrl(*ctrl)  # loaded (the JIT's dispatcher reads its disk cache on first call)
        before = counts[0]
        for _ in range(20_000):
            tick.functions.write_ctrl(*ctrl)
        held = counts[0] - before
    finally:
        stop.set()
        sys.setswitchinterval(interval)
        thread.join()
    assert ran == n and during > 0 and held == 0


@pytest.mark.parametrize("build", ["aot", "jit"])
def test_both_builds_raise_the_projects_errors(build, monkeypatch):
    """An exception raised in compiled code (the estimate before its reset) reaches Python as the project's
    class in either build (the extension unpickles it with pickle, not Numba)."""
    monkeypatch.setenv("LOLA_SIM_TICK_BUILD", build)
    tick = _tick()
    assert tick.functions.build == build
    with pytest.raises(UsageError, match="compiled estimate called before reset"):
        tick.functions.estimate(*tick.compiled_calls()["estimate"])
