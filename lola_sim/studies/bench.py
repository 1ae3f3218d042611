"""``lola-sim bench``: the scenario x method matrix walked headless in parallel; JSON rows, table, figures.

Layout of the output folder::

    DIR/runs/<scenario>__<method>.json   RunResult JSON (resolved configuration, package versions)
    DIR/runs/<scenario>__<method>.rrd    the run's Rerun recording
    DIR/results.md                       the table (lola_sim.studies.bench_table), date and command line
    DIR/figures/*.png, figures.md        the paper's figures (lola_sim.studies.figures)

Each run is one task of a ``ProcessPoolExecutor`` (spawn context: workers import everything afresh). A run
that falls, fails to plan or raises is still a row: the worker turns an exception into the outcome
``error`` with the traceback as its message, and a worker that dies is recorded the same way by the parent.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import sys
import time
import traceback
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TextIO

from lola_sim.defaults import DEFAULT_METHODS, NOISE_LEVELS
from lola_sim.result import Outcome, RunResult
from lola_sim.studies.bench_table import results_markdown
from planners.errors import ConfigError, UnknownMethod
from planners.torso import available_strategies

#: While runs are in flight and none has finished, a progress line at least this often [s].
HEARTBEAT = 5.0

#: Methods of a default bench: the paper's two, the usual practice and the peer baseline.


@dataclass(frozen=True)
class BenchConfig:
    """What ``lola-sim bench`` runs and where it writes."""

    scenarios: tuple[str, ...] = ()
    """Scenario names or files; empty: every shipped scenario."""
    methods: tuple[str, ...] = DEFAULT_METHODS
    """Torso-height methods, names from ``planners.torso.available_strategies()``."""
    out: Path = Path("out/bench")
    """Output folder."""
    jobs: int | None = None
    """Worker processes; ``None``: ``os.cpu_count()``."""
    max_steps: int | None = None
    """Walk only the first N commanded steps of each scenario; ``None``: all."""
    n_steps: int = 2
    """Planning horizon [steps]."""
    figures: bool = True
    """Make the figures after the runs (they need the recordings)."""
    record: bool = True
    """Write each run's Rerun recording (``False``: JSON rows only, to save disk; needs ``figures=False``)."""
    sensor_noise: str = "ideal"
    """``ideal`` or ``moderate`` (``SensorNoise.moderate``); every run uses ``noise_seed``."""
    noise_seed: int = 0
    """Seed of the sensor noise of every run."""
    real_time: bool = False
    """Real-time mode for every run (``RunConfig.real_time``): the torso-height search also stops at its
    wall-clock cap; the rows then say ``wall_clock_bounded`` and may depend on the machine's load."""
    command: str = "lola-sim bench"
    """The command line, written into ``results.md``."""

    def __post_init__(self) -> None:
        if self.jobs is not None and self.jobs < 1:
            raise ConfigError("BenchConfig", "jobs", f"got {self.jobs}", "None or an integer >= 1")
        if self.max_steps is not None and self.max_steps < 1:
            raise ConfigError("BenchConfig", "max_steps", f"got {self.max_steps}", "None or an integer >= 1")
        if self.n_steps < 1:
            raise ConfigError("BenchConfig", "n_steps", f"got {self.n_steps}", "an integer >= 1")
        if not self.methods:
            raise ConfigError("BenchConfig", "methods", "empty", ", ".join(available_strategies()))
        if not isinstance(self.real_time, bool):
            raise ConfigError("BenchConfig", "real_time", f"got {self.real_time!r}", "True or False")
        if self.figures and not self.record:
            raise ConfigError("BenchConfig", "record", "False with figures=True", "True, or figures=False")
        if self.sensor_noise not in NOISE_LEVELS:
            noise = self.sensor_noise
            raise ConfigError("BenchConfig", "sensor_noise", f"got {noise!r}", ", ".join(NOISE_LEVELS))
        for method in self.methods:
            if method not in available_strategies():
                raise UnknownMethod(method, available_strategies())


@dataclass(frozen=True)
class BenchTask:
    """One run of the matrix, as sent to a worker (plain, picklable data)."""

    scenario: str
    """Scenario name (the row's name)."""
    scenario_path: str
    method: str
    runs_dir: str
    max_steps: int | None
    n_steps: int
    sensor_noise: str = "ideal"
    noise_seed: int = 0
    record: bool = True
    real_time: bool = False

    @property
    def stem(self) -> str:
        return f"{self.scenario}__{self.method}"

    @property
    def json_path(self) -> Path:
        return Path(self.runs_dir) / f"{self.stem}.json"

    @property
    def rrd_path(self) -> Path:
        return Path(self.runs_dir) / f"{self.stem}.rrd"


@dataclass(frozen=True)
class BenchResult:
    """What a bench wrote."""

    rows: tuple[RunResult, ...]
    results_md: Path
    figures: tuple[Path, ...]
    wall_time: float
    """Wall-clock time of the whole bench, figures included [s] (``results.md`` gives the runs' alone)."""


def error_result(task: BenchTask, message: str) -> RunResult:
    """The row of a run that raised instead of returning a result (outcome ``error``)."""
    nan = float("nan")
    return RunResult(
        scenario=task.scenario,
        method=task.method,
        outcome=Outcome.ERROR,
        message=message,
        fall_time=None,
        sim_time=nan,
        wall_time=nan,
        real_time_factor=nan,
        planning_time={},
        torso_optimization_time={},
        controller_tick_time={},
        joint_limit_margin={},
        time_at_limit={},
        joint_velocity_cost=nan,
        com_tracking_error={},
        zmp_tracking_error={},
        final_position=[],
        planned_final_position=[],
        final_position_error=nan,
        config={
            "scenario": task.scenario,
            "scenario_path": task.scenario_path,
            "torso_height": task.method,
            "n_steps": task.n_steps,
            "max_steps": task.max_steps,
        },
    )


def run_task(task: BenchTask) -> str:
    """Worker: walk one scenario x method (recorded if ``task.record``), write its JSON row; returns its path.

    Never raises for a failed run: an exception becomes a row with outcome ``error``.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")  # before dm_control / mujoco pick a GL backend
    task.rrd_path.unlink(missing_ok=True)  # a run that fails before recording leaves no stale file
    try:
        import lola_sim.simulation.runner as simulation
        from lola_sim.control.sensors import SensorNoise
        from lola_sim.world.scenario import load_scenario

        config = simulation.RunConfig(
            scenario=load_scenario(task.scenario_path),
            torso_height=task.method,
            n_steps=task.n_steps,
            record_path=task.rrd_path if task.record else None,
            max_steps=task.max_steps,
            sensor_noise=SensorNoise.named(task.sensor_noise, task.noise_seed),
            real_time=task.real_time,
        )
        result = simulation.run(config)
    except Exception:  # a bug or bad configuration in one run: keep it as the row's message
        result = error_result(task, traceback.format_exc())
    recording = str(task.rrd_path) if task.record else None
    result.extra["bench"] = {"recording": recording, "worker_pid": os.getpid()}
    result.to_json(task.json_path)
    return str(task.json_path)


class ProgressBar:
    """A plain-text progress bar on a stream: redrawn in place on a terminal, one line per run otherwise."""

    def __init__(self, total: int, stream: TextIO | None, width: int = 24):
        self.total, self.stream, self.width, self.done = total, stream, width, 0
        self.t0 = time.perf_counter()
        self.tty = stream is not None and hasattr(stream, "isatty") and stream.isatty()

    def update(self, label: str) -> None:
        """One more item done: redraw with ``label``."""
        self.done += 1
        self.status(label)

    def status(self, label: str) -> None:
        """Redraw with ``label`` (what is going on) without counting an item."""
        if self.stream is None:
            return
        filled = round(self.width * self.done / self.total)
        elapsed = time.perf_counter() - self.t0
        eta = f"{elapsed / self.done * (self.total - self.done):3.0f} s" if self.done else "  ?"
        line = (
            f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} "
            f"{elapsed:5.0f} s (eta {eta}) {label}"
        )
        self.stream.write(f"\r{line:<100}" if self.tty else line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.stream is not None and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def default_jobs(n_runs: int, cpus: int | None = None) -> int:
    """Worker processes when ``--jobs`` is not given: one on a machine with one or two CPUs, else one per
    four runs up to all CPUs but one.

    Each spawned worker pays its own start-up (the imports and loading the compiled tick: about 3 s of CPU,
    as much as two or three recorded runs), and the parent and the operating system need a CPU too. On the
    2-core machine two workers were slower than one, under load and without (docs/DESIGN_NOTES.md "Bench
    jobs"); a larger machine has CPUs to spare for workers that each walk several runs.
    """
    if cpus is None:
        cpus = os.cpu_count() or 1
    if cpus <= 2:
        return 1
    return max(1, min(cpus - 1, math.ceil(n_runs / 4)))


def tasks_of(config: BenchConfig) -> list[BenchTask]:
    """The matrix in table order (scenarios, then methods; repeats dropped), each scenario loaded to check it.

    Raises:
        UnknownScenario: a name that is no shipped scenario or file.
        ScenarioError: a broken scenario file.
    """
    from lola_sim.world.scenario import list_scenarios, load_scenario

    names = dict.fromkeys(config.scenarios)
    scenarios = [load_scenario(s) for s in names] if names else list(list_scenarios())
    runs_dir = str(Path(config.out) / "runs")
    return [
        BenchTask(
            s.name,
            str(s.path),
            m,
            runs_dir,
            config.max_steps,
            config.n_steps,
            config.sensor_noise,
            config.noise_seed,
            config.record,
            config.real_time,
        )
        for s in scenarios
        for m in dict.fromkeys(config.methods)
    ]


def run_bench(config: BenchConfig, progress: TextIO | None = sys.stderr) -> BenchResult:
    """Run the matrix in parallel, then write ``results.md`` and (``config.figures``) the figures.

    Raises:
        UnknownScenario, ScenarioError: a scenario cannot be loaded (checked before any run starts).
    """
    t0 = time.perf_counter()
    out = Path(config.out)
    if progress is not None:  # at once: loading the scenarios and starting the workers take seconds
        what = " ".join(config.scenarios) if config.scenarios else "every shipped scenario"
        print(f"lola-sim bench: {what} x {' '.join(config.methods)} -> {out}", file=progress, flush=True)
    tasks = tasks_of(config)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    jobs = min(config.jobs or default_jobs(len(tasks)), len(tasks))
    if progress is not None:
        print(
            f"lola-sim bench: {len(tasks)} runs on {jobs} process(es); starting the worker(s) "
            "(imports and the compiled tick, a few seconds each)",
            file=progress,
            flush=True,
        )
    bar = ProgressBar(len(tasks), progress)
    rows: dict[str, RunResult] = {}
    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(run_task, task): task for task in tasks}
        pending = set(futures)
        while pending:
            finished, pending = cf.wait(pending, timeout=HEARTBEAT, return_when=cf.FIRST_COMPLETED)
            if not finished:  # still walking: say which runs are in flight
                running = [f"{futures[f].scenario} x {futures[f].method}" for f in pending if f.running()]
                bar.status(f"walking: {', '.join(running[:jobs]) or 'starting the worker(s)'}")
            for future in sorted(finished, key=lambda f: tasks.index(futures[f])):
                task = futures[future]
                try:
                    rows[task.stem] = RunResult.from_json(future.result())
                except Exception as exc:  # the worker died (BrokenProcessPool) or its row is unreadable
                    result = error_result(task, f"worker failed: {type(exc).__name__}: {exc}")
                    result.to_json(task.json_path)
                    rows[task.stem] = result
                bar.update(f"{task.scenario} x {task.method}: {rows[task.stem].outcome}")
    finally:  # on Ctrl-C: runs not started are cancelled, running ones end "interrupted" and keep their rows
        pool.shutdown(wait=True, cancel_futures=True)
        bar.close()
    ordered = tuple(rows[t.stem] for t in tasks)
    text = results_markdown(  # written before the figures: the table stands even if a figure fails
        ordered,
        command=config.command,
        date=datetime.now().astimezone().isoformat(timespec="seconds"),
        wall_time=time.perf_counter() - t0,
        jobs=jobs,
        figures_md="figures/figures.md" if config.figures else None,
        sensor_noise=(
            "ideal" if config.sensor_noise == "ideal" else f"{config.sensor_noise} (seed {config.noise_seed})"
        ),
    )
    results_md = out / "results.md"
    results_md.write_text(text, encoding="utf-8")
    figure_paths: tuple[Path, ...] = ()
    if config.figures:
        from lola_sim.studies.figures import make_figures

        if progress is not None:
            print(f"lola-sim bench: table {results_md}; drawing the figures ...", file=progress, flush=True)
        only = [(t.scenario, t.method) for t in tasks]
        figure_paths = tuple(make_figures(out, only=only, progress=progress))
    wall = time.perf_counter() - t0
    return BenchResult(rows=ordered, results_md=results_md, figures=figure_paths, wall_time=wall)
