"""Whole-process timings for ``lola-sim perf``: commands run as a user runs them, timed from outside.

Each command runs ``repeats`` times in a fresh process; the parent waits for it with ``os.wait4``, which
gives the child's own CPU time and peak resident memory (``ru_maxrss``), and times its wall clock. So the
numbers include what the result JSON leaves out: the interpreter, the imports, loading the compiled tick,
building the scene and writing the files. Wall-clock times on a shared machine vary: the report gives the
median, the minimum and the maximum of the repeats.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lola_sim.gl_backend as gl_backend
from lola_sim.defaults import DEFAULT_METHOD


@dataclass(frozen=True)
class ProcessCase:
    """One command line to time."""

    name: str
    """What the row says (``--help``, ``run platform_12_5 on``, ...)."""
    args: tuple[str, ...]
    """Arguments after ``lola-sim``; ``{tmp}`` stands for a fresh temporary folder of each run."""
    walks: bool = False
    """The command walks a scenario and writes ``{tmp}/result.json`` (its simulated time and loop-only
    real-time factor go into the row)."""


def cases(scenario: str = "platform_12_5", method: str = DEFAULT_METHOD) -> tuple[ProcessCase, ...]:
    """The commands of the report: start-up (help, an argument error, the scenario list) and one walk of
    ``scenario`` with ``method``, without and with recording."""
    run = ("run", scenario, "--method", method, "--json", "{tmp}/result.json")
    return (
        ProcessCase("--help", ("--help",)),
        ProcessCase("argument error (run --steps 0)", ("run", scenario, "--steps", "0")),
        ProcessCase("scenarios", ("scenarios",)),
        ProcessCase(f"run {scenario} --method {method}", run, walks=True),
        ProcessCase(f"run {scenario} --method {method} --record", (*run, "--record", "{tmp}/run.rrd"), True),
    )


def executable() -> list[str]:
    """How to start ``lola-sim``: the console script beside this Python, else ``python -m
    lola_sim.cli``."""
    script = Path(sys.executable).parent / "lola-sim"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "lola_sim.cli"]


#: Runs the command in a grandchild and reports its rusage: a child forked straight from a large parent (a
#: test session, the perf command itself) would report the parent's resident set as its own ``ru_maxrss``,
#: which Linux carries across ``exec``; this small, freshly exec'd interpreter forks the command instead.
_LAUNCHER = """
import json, os, sys, time
t0 = time.perf_counter()
pid = os.fork()
if pid == 0:
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    try:
        os.execvpe(sys.argv[1], sys.argv[1:], os.environ)
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "peak_rss": usage.ru_maxrss * 1024,
                  "exit": os.waitstatus_to_exitcode(status)}))
"""


def time_process(argv: list[str], env: dict[str, str]) -> dict:
    """Run ``argv`` once (output discarded): wall time [s], CPU time (user + system) [s], peak resident
    memory [bytes] (Linux ``ru_maxrss``, kB, converted), exit status; timed by a small launcher process
    (:data:`_LAUNCHER`) so that the memory is the command's own."""
    launcher = [sys.executable, "-I", "-S", "-c", _LAUNCHER, *argv]
    done = subprocess.run(launcher, capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout)


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def measure(case: ProcessCase, repeats: int = 3) -> dict:
    """``case`` ``repeats`` times: median / min / max of wall time, CPU time and peak memory; for a walk its
    simulated time [s], the end-to-end real-time factor (simulated time / median wall time) and the JSON's
    loop-only factor (the median of the repeats)."""
    env = gl_backend.caller_environment()  # the backend the command picks for itself (none for a walk)
    runs, loop_factors, sim_time, outcome, builds = [], [], None, None, set()
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="lola-sim-perf-") as tmp:
            argv = executable() + [a.replace("{tmp}", tmp) for a in case.args]
            runs.append(time_process(argv, env))
            if case.walks:
                result = json.loads(Path(tmp, "result.json").read_text(encoding="utf-8"))
                sim_time, outcome = result["sim_time"], result["outcome"]
                loop_factors.append(result["real_time_factor"])
                builds.add(str(result.get("extra", {}).get("tick_build", "?")))
    row: dict[str, Any] = {
        "name": case.name,
        "command": " ".join(["lola-sim", *case.args]),
        "repeats": repeats,
        "exit": sorted({r["exit"] for r in runs}),
        "wall": _spread([r["wall"] for r in runs]),
        "cpu": _spread([r["cpu"] for r in runs]),
        "peak_rss": _spread([r["peak_rss"] for r in runs]),
    }
    if case.walks:
        row |= {
            "outcome": outcome,
            "sim_time": sim_time,
            "real_time_factor": sim_time / row["wall"]["median"] if sim_time else None,
            "loop_real_time_factor": statistics.median(loop_factors),
            "tick_build": "/".join(sorted(builds)),  # aot (built ahead of time), jit (Numba's JIT), python
        }
    return row
