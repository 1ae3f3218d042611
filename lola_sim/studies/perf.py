"""``lola-sim perf``: speed and memory, reported next to DESIGN.md's budgets (never asserted).

Four measurements: (0) whole processes timed from outside (:mod:`lola_sim.studies.perf_processes`: ``--help``,
an argument error, ``scenarios``, ``run`` of :attr:`PerfConfig.scenario` without and with recording); (1)
planner-only cycles (:mod:`lola_sim.simulation.planner_only`) of one scenario per method and horizon n_steps,
timing the whole planning cycle and the torso-height strategy alone; (2) one long closed-loop walk with
recording (flat ground, ``long_walk``), run in a fresh worker process so that its peak resident memory
(``ru_maxrss``) is the run's: controller time per tick, real-time factor, peak memory, recording size per
simulated minute; (3) optionally the timings of a bench folder's runs.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import math
import multiprocessing
import os
import resource
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from lola_sim.defaults import DEFAULT_METHOD, DEFAULT_METHODS
from lola_sim.result import RunResult, package_versions, to_jsonable
from lola_sim.studies.perf_report import perf_markdown
from lola_sim.world.scenario import Scenario, load_scenario
from planners.errors import ConfigError, UnknownMethod
from planners.torso import available_strategies

#: DESIGN.md "Performance budgets".
BUDGETS = {
    "torso_optimization_median": 0.010,
    "torso_optimization_max": 0.040,
    "planning_cycle_median": 0.050,
    # issue 14: the paper's method's planning cycle (two-step horizon), median
    "planning_cycle_median_on": 0.005,
    "real_time_factor_min": 10.0,
    # whole processes (DESIGN.md "start-up", issue 14): --help, argument errors and the scenario list, one
    # run of a 12 s walk
    "start_up_wall_max": 0.5,
    "run_wall_max": 1.5,
    "run_real_time_factor_min": 8.0,
    "run_peak_memory_max": 300 * 1024 * 1024,
}


@dataclass(frozen=True)
class PerfConfig:
    """What ``lola-sim perf`` measures."""

    out: Path = Path("out/perf")
    """Folder for ``perf.md`` and ``perf.json`` (and the long run's recording)."""
    scenario: str = "platform_12_5"
    """Scenario of the planner-only timings."""
    methods: tuple[str, ...] = DEFAULT_METHODS
    horizons: tuple[int, ...] = (1, 2, 3, 4)
    """Planning horizons n_steps of the torso-optimization timings [steps]."""
    repeats: int = 2
    """Planner-only walks per method and horizon (all their cycles are pooled)."""
    long_run_time: float = 60.0
    """Simulated time of the long closed-loop walk with recording [s]."""
    long_run_method: str = DEFAULT_METHOD
    """Torso-height method of the long walk (default: the paper's); its planning cycles count in the run."""
    long_run_repeats: int = 3
    """Long walks, one after the other, each in a fresh process; the report gives the run with the median
    real-time factor and every run's factor (wall-clock times on a shared machine vary from run to run)."""
    bench: Path | None = None
    """A ``lola-sim bench`` folder whose runs' timings to summarize too; ``None``: none."""
    process_repeats: int = 3
    """Runs of each whole-process command (:mod:`lola_sim.studies.perf_processes`); 0: none."""

    def __post_init__(self) -> None:
        if not self.long_run_time > 0.0:
            raise ConfigError("PerfConfig", "long_run_time", f"got {self.long_run_time}", "> 0 s")
        if self.process_repeats < 0:
            got = f"got {self.process_repeats}"
            raise ConfigError("PerfConfig", "process_repeats", got, "an integer >= 0")
        for name in ("repeats", "long_run_repeats"):
            if getattr(self, name) < 1:
                raise ConfigError("PerfConfig", name, f"got {getattr(self, name)}", "an integer >= 1")
        if not self.horizons or min(self.horizons) < 1:
            raise ConfigError("PerfConfig", "horizons", f"got {self.horizons}", "integers >= 1")
        for method in (*self.methods, self.long_run_method):
            if method not in available_strategies():
                raise UnknownMethod(method, available_strategies())


def _stats(values) -> dict[str, float]:
    values = np.asarray(list(values), dtype=float)
    return {"median": float(np.median(values)), "max": float(values.max()), "n": int(values.size)}


def long_walk(duration: float, base: str = "flat_walk") -> Scenario:
    """``base`` (flat ground) with its regular step repeated until the walk lasts at least ``duration`` [s].

    The first commanded step is kept; every later one repeats the base's second step.
    """
    scenario = load_scenario(base)
    first, regular = scenario.steps[0], scenario.steps[min(1, len(scenario.steps) - 1)]
    n = math.ceil(duration / regular.duration) + 1
    steps = (first, *([regular] * n))
    return dataclasses.replace(scenario, name=f"{base}_{duration:g}s", steps=steps, step_sources=())


def planner_timings(config: PerfConfig, progress: TextIO | None = None) -> list[dict]:
    """Planning-cycle and torso-strategy timings [s] per method and horizon (planner only)."""
    from lola_sim.simulation.planner_only import plan_walk

    scenario = load_scenario(config.scenario)
    rows: list[dict[str, Any]] = []
    for method in config.methods:
        for n_steps in config.horizons:
            cycles: list[float] = []
            torso: list[float] = []
            failures: list[str] = []
            for _ in range(config.repeats):
                walk = plan_walk(scenario, method, n_steps=n_steps)
                cycles += walk.cycle_time
                torso += walk.torso_time
                if walk.failure:
                    failures.append(walk.failure)
            rows.append(
                {
                    "method": method,
                    "n_steps": n_steps,
                    "planning_cycle": _stats(cycles),
                    "torso_optimization": _stats(torso),
                    "failures": failures,
                }
            )
            if progress is not None:
                print(
                    f"perf: planner {method} n_steps={n_steps}: cycle median "
                    f"{1e3 * rows[-1]['planning_cycle']['median']:.1f} ms",
                    file=progress,
                )
    return rows


def process_timings(config: PerfConfig, progress: TextIO | None = None) -> dict:
    """Whole-process wall time, CPU time and peak memory of the commands of
    :func:`lola_sim.studies.perf_processes.cases` (``config.process_repeats`` runs each, one after the
    other)."""
    from lola_sim.studies.perf_processes import cases, measure

    rows = []
    for case in cases(config.scenario, config.long_run_method) if config.process_repeats else ():
        rows.append(measure(case, config.process_repeats))
        if progress is not None:
            row = rows[-1]
            print(
                f"perf: process `{row['command']}`: wall median {row['wall']['median']:.2f} s, "
                f"cpu {row['cpu']['median']:.2f} s, peak {row['peak_rss']['median'] / 2**20:.0f} MiB",
                file=progress,
            )
    return {"scenario": config.scenario, "method": config.long_run_method, "rows": rows}


def long_run_task(duration: float, method: str, record_path: str, tick: str = "compiled") -> dict:
    """Worker: the long walk with recording (the 1 kHz tick ``tick``, ``RunConfig.tick``); peak memory of
    this process and the recording's size."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import lola_sim.simulation.runner as simulation

    scenario = long_walk(duration)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kB
    config = simulation.RunConfig(
        scenario=scenario,
        torso_height=method,
        record_path=Path(record_path),
        max_sim_time=duration,
        tick=tick,
    )
    result = simulation.run(config)
    rss_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {
        "result": result.to_dict(),
        "rss_after_imports": rss_before,
        "rss_peak": rss_peak,
        "recording_bytes": Path(record_path).stat().st_size,
    }


def median_index(values: list[float | None]) -> int:
    """Index of the median of ``values`` (the lower one of an even count); a missing or non-finite value
    (a run that could not time itself) counts as the smallest."""

    def key(i: int) -> float:
        v = values[i]
        return v if v is not None and math.isfinite(v) else -math.inf

    return sorted(range(len(values)), key=key)[(len(values) - 1) // 2]


def long_run(config: PerfConfig) -> dict:
    """The long walk ``config.long_run_repeats`` times, each in a fresh (spawned) process: the numbers of
    the run with the median real-time factor, and every run's factor (``real_time_factor_runs``); then once
    with the Python tick, the reference implementation (``python_tick``: its factor and tick times)."""
    path = Path(config.out) / "long_run.rrd"
    path.parent.mkdir(parents=True, exist_ok=True)
    raws, paths = [], [path.with_suffix(f".{k}.rrd") for k in range(config.long_run_repeats)]
    for run_path in paths:
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
            task = pool.submit(long_run_task, config.long_run_time, config.long_run_method, str(run_path))
            raws.append(task.result())
    factors = [r["result"]["real_time_factor"] for r in raws]
    median = median_index(factors)
    paths[median].replace(path)  # keep the median run's recording; drop the others
    for k, run_path in enumerate(paths):
        if k != median:
            run_path.unlink(missing_ok=True)
    raw = raws[median]
    result = raw["result"]
    sim_time = result["sim_time"] or 0.0
    reference_path = path.with_suffix(".python.rrd")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        args = (config.long_run_time, config.long_run_method, str(reference_path), "python")
        reference = pool.submit(long_run_task, *args).result()["result"]
    reference_path.unlink(missing_ok=True)
    return {
        "scenario": result["scenario"],
        "method": result["method"],
        "outcome": result["outcome"],
        "message": result["message"],
        "sim_time": sim_time,
        "wall_time": result["wall_time"],
        "real_time_factor": result["real_time_factor"],
        "real_time_factor_runs": factors,
        "controller_tick_time": result["controller_tick_time"],
        "tick_sections": result["extra"].get("tick_sections", {}),
        "python_tick": {
            "outcome": reference["outcome"],
            "real_time_factor": reference["real_time_factor"],
            "controller_tick_time": reference["controller_tick_time"],
            "tick_sections": reference["extra"].get("tick_sections", {}),
        },
        "planning_cycle": {k: result["planning_time"].get(k) for k in ("median", "max")},
        "torso_optimization": {k: result["torso_optimization_time"].get(k) for k in ("median", "max")},
        "rss_after_imports": raw["rss_after_imports"],
        "rss_peak": raw["rss_peak"],
        "recording": str(path),
        "recording_bytes": raw["recording_bytes"],
        "recording_bytes_per_sim_minute": raw["recording_bytes"] / sim_time * 60.0 if sim_time > 0 else None,
    }


def bench_timings(bench_dir: Path) -> list[dict]:
    """Per run of a bench folder: planning, torso optimization and controller tick times, real-time factor."""
    rows = []
    for path in sorted(Path(bench_dir, "runs").glob("*__*.json")):
        r = RunResult.from_json(path)
        rows.append(
            {
                "scenario": r.scenario,
                "method": r.method,
                "outcome": r.outcome,
                "planning_cycle": {k: r.planning_time.get(k) for k in ("median", "max")},
                "torso_optimization": {k: r.torso_optimization_time.get(k) for k in ("median", "max")},
                "controller_tick_time": r.controller_tick_time,
                "real_time_factor": r.real_time_factor,
            }
        )
    return rows


@dataclass(frozen=True)
class PerfResult:
    data: dict = field(default_factory=dict)
    """Everything measured (what ``perf.json`` holds)."""
    markdown: Path | None = None
    json: Path | None = None


def run_perf(
    config: PerfConfig, progress: TextIO | None = sys.stderr, command: str = "lola-sim perf"
) -> PerfResult:
    """Measure, then write ``perf.md`` and ``perf.json`` into ``config.out``.

    Raises:
        UnknownScenario, ScenarioError, UnknownMethod, ConfigError: bad configuration.
        PlanningError: the first planning cycle of the planner-only scenario fails.
    """
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    data = {
        "command": command,
        "budgets": BUDGETS,
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg(),
        "versions": package_versions(),
        "processes": process_timings(config, progress),
        "planner": {
            "scenario": config.scenario,
            "repeats": config.repeats,
            "rows": planner_timings(config, progress),
        },
    }
    if progress is not None:
        what = f"{config.long_run_time:g} s simulated with recording, {config.long_run_repeats} x"
        print(f"perf: long run, {what} ...", file=progress)
    data["long_run"] = long_run(config)
    if config.bench is not None:
        data["bench"] = {"folder": str(config.bench), "rows": bench_timings(config.bench)}
    json_path, md_path = out / "perf.json", out / "perf.md"
    json_path.write_text(json.dumps(to_jsonable(data), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    md_path.write_text(perf_markdown(data), encoding="utf-8")
    return PerfResult(data=data, markdown=md_path, json=json_path)
