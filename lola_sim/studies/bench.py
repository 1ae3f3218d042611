"""``lola-sim bench``: the scenario x method matrix walked headless in parallel; JSON rows, table, figures.

Layout of the output folder (a study folder of :mod:`lola_sim.studies.runner`)::

    DIR/study.json                       the manifest: settings, every run's key and digest, the shard
    DIR/runs/<scenario>__<method>.json   RunResult JSON (resolved configuration, package versions)
    DIR/runs/<scenario>__<method>.rrd    the run's Rerun recording
    DIR/results.md                       the table (lola_sim.studies.bench_table), date and command line
    DIR/figures/*.png, figures.md        the paper's figures (lola_sim.studies.figures)

Each run is one task of the study runner (:func:`lola_sim.studies.sweep.walk`) on a local process pool or
on Ray; a bench run again into its folder keeps the rows it finished before. A run that falls, fails to
plan or raises is still a row: the worker turns an exception into the outcome ``error`` with the traceback
as its message, and a worker that dies is recorded the same way by the driver (and runs again on resume).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

from lola_sim.defaults import DEFAULT_METHODS, NOISE_LEVELS
from lola_sim.result import RunResult
from lola_sim.studies.bench_table import results_markdown, robot_of
from lola_sim.studies.runner import BACKENDS, JSON, Shard, Task, make_backend, run_study
from lola_sim.studies.sweep import rows_of, walk_kind, walk_point
from planners.errors import ConfigError, ScenarioError, UnknownMethod, UnknownRobot
from planners.robots import DEFAULT_ROBOT, ROBOTS
from planners.torso import available_strategies

#: The kind of a bench folder (its rows: ``runs/<scenario>__<method>.json``).
KIND = walk_kind("bench", "runs", title=lambda task: f"{task.point['scenario']} x {task.point['method']}")


@dataclass(frozen=True)
class BenchConfig:
    """What ``lola-sim bench`` runs, where it writes and on what."""

    scenarios: tuple[str, ...] = ()
    """Scenario names or files; empty: every shipped scenario."""
    methods: tuple[str, ...] = DEFAULT_METHODS
    """Torso-height methods, names from ``planners.torso.available_strategies()``."""
    out: Path = Path("out/bench")
    """Output folder."""
    jobs: int | None = None
    """Worker processes (pool) or CPUs of a local Ray instance; ``None``: ``runner.default_jobs`` (pool),
    every CPU (Ray)."""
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
    backend: str = "pool"
    """Where the runs walk: ``pool`` (this machine's processes) or ``ray`` (``runner.BACKENDS``)."""
    address: str | None = None
    """Ray only: ``HOST:PORT`` of a running cluster's head; ``None``: a local Ray instance."""
    shard: str | None = None
    """``K/N``: only every N-th run from the K-th on (one machine's part; ``lola-sim merge`` joins them)."""
    rerun: bool = False
    """Walk every run again, also those ``out`` holds from before (``False``: keep those, resume)."""
    robots: tuple[str, ...] = (DEFAULT_ROBOT,)
    """The robots (``planners.robots.ROBOTS``); each walks its own version of a scenario where it has one
    (``scenarios/<robot>/``), and leaves out the shipped scenarios it cannot walk."""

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
        if self.backend not in BACKENDS:
            raise ConfigError("BenchConfig", "backend", f"got {self.backend!r}", ", ".join(BACKENDS))
        if self.shard is not None:
            Shard.parse(self.shard)
        for method in self.methods:
            if method not in available_strategies():
                raise UnknownMethod(method, available_strategies())
        for robot in self.robots:
            if robot not in ROBOTS:
                raise UnknownRobot(robot, ROBOTS)

    def settings(self) -> dict[str, Any]:
        """What every run of the bench shares (the manifest's settings; merged folders must agree)."""
        return {
            "n_steps": self.n_steps,
            "max_steps": self.max_steps,
            "sensor_noise": self.sensor_noise,
            "noise_seed": self.noise_seed,
            "real_time": self.real_time,
            "record": self.record,
            "figures": self.figures,
        }


@dataclass(frozen=True)
class BenchResult:
    """What a bench wrote."""

    rows: tuple[RunResult, ...]
    """The rows of this bench's runs (of its shard), in table order."""
    results_md: Path
    figures: tuple[Path, ...]
    wall_time: float
    """Wall-clock time of the whole bench, figures included [s] (``results.md`` gives the runs' alone)."""
    ran: tuple[str, ...] = ()
    """Keys of the runs walked now (the others were kept from an earlier bench into the folder)."""


def tasks_of(config: BenchConfig) -> list[Task]:
    """The matrix in table order (robots, scenarios, then methods; repeats dropped), each scenario loaded to
    check it; keys ``<scenario>__<method>``, then ``__<robot>`` for a robot other than the default. Another
    robot leaves out the shipped scenarios it cannot walk (its feet, its reach) unless they were asked for.

    Raises:
        UnknownScenario: a name that is no shipped scenario or file.
        ScenarioError: a broken scenario file, or one a robot cannot walk.
    """
    from lola_sim.world.scenario import load_scenario, shipped_names
    from planners.robots import describe

    options = {"n_steps": config.n_steps, "max_steps": config.max_steps, "sensor_noise": config.sensor_noise,
               "real_time": config.real_time}  # fmt: skip
    tasks = []
    for robot in dict.fromkeys(config.robots):
        description, suffix = describe(robot), "" if robot == DEFAULT_ROBOT else f"__{robot}"
        for name in dict.fromkeys(config.scenarios) or shipped_names():
            try:
                scenario = load_scenario(name, robot=description)
            except ScenarioError:
                if config.scenarios or robot == DEFAULT_ROBOT:
                    raise
                continue
            for method in dict.fromkeys(config.methods):
                point = walk_point(scenario, method, options, config.noise_seed, config.record, robot)
                tasks.append(Task(f"{point['scenario']}__{method}{suffix}", point))
    return tasks


def _sensor_noise(settings: Mapping[str, Any]) -> str:
    noise = settings["sensor_noise"]
    return "ideal" if noise == "ideal" else f"{noise} (seed {settings['noise_seed']})"


def write_report(
    out: Path,
    rows: Sequence[RunResult],
    settings: Mapping[str, Any],
    *,
    command: str,
    runs_line: str,
    progress: TextIO | None = None,
) -> tuple[Path, tuple[Path, ...]]:
    """``results.md`` of ``rows`` and (``settings["figures"]``) the figures of their recordings."""
    figures = bool(settings.get("figures"))
    text = results_markdown(  # written before the figures: the table stands even if a figure fails
        rows,
        command=command,
        date=datetime.now().astimezone().isoformat(timespec="seconds"),
        runs_line=runs_line,
        figures_md="figures/figures.md" if figures else None,
        sensor_noise=_sensor_noise(settings),
    )
    results_md = out / "results.md"
    results_md.write_text(text, encoding="utf-8")
    if not figures:
        return results_md, ()
    from lola_sim.studies.figures import make_figures

    if progress is not None:
        print(f"lola-sim bench: table {results_md}; drawing the figures ...", file=progress, flush=True)
    only = [(r.scenario, r.method) for r in rows if robot_of(r) == DEFAULT_ROBOT]  # the figures are Lola's
    return results_md, tuple(make_figures(out, only=only, progress=progress))


def _scenarios_in_brief(scenarios: Sequence[str], shown: int = 4) -> str:
    """The scenarios of the first progress line: all of them up to ``shown + 1``, else the first ``shown``
    and how many more (``variations --sets all`` gives 183 paths: one line, not a screenful)."""
    names = [Path(s).stem if s.endswith(".toml") else s for s in scenarios]
    if len(names) <= shown + 1:
        return " ".join(names)
    return f"{len(names)} scenarios ({' '.join(names[:shown])} and {len(names) - shown} more)"


def run_bench(config: BenchConfig, progress: TextIO | None = sys.stderr) -> BenchResult:
    """Walk the matrix (the runs ``config.out`` does not hold yet), then write ``results.md`` and
    (``config.figures``) the figures.

    Raises:
        UnknownScenario, ScenarioError: a scenario cannot be loaded (checked before any run starts).
        StudyError: the folder holds another kind of study; Ray is missing or its cluster not reachable.
    """
    t0 = time.perf_counter()
    out = Path(config.out)
    if progress is not None:  # at once: loading the scenarios and starting the workers take seconds
        what = _scenarios_in_brief(config.scenarios) if config.scenarios else "every shipped scenario"
        print(f"lola-sim bench: {what} x {' '.join(config.methods)} -> {out}", file=progress, flush=True)
    tasks = tasks_of(config)
    backend = make_backend(config.backend, config.jobs, config.address)
    shard = None if config.shard is None else Shard.parse(config.shard)
    study = run_study(
        KIND, tasks, out, settings=config.settings(), backend=backend, shard=shard, command=config.command,
        progress=progress, rerun=config.rerun,
    )  # fmt: skip
    rows = rows_of(study)
    kept = f", {len(study.kept)} kept from an earlier run" if study.kept else ""
    part = f", shard {shard} of {len(tasks)} runs" if shard is not None else ""
    runs_line = (
        f"{len(rows)}{part}{kept}; {len(study.ran)} walked now on {study.workers} {backend.name} worker(s), "
        f"wall time {study.wall_time:.1f} s (without the figures)"
    )
    results_md, figures = write_report(
        out, rows, config.settings(), command=config.command, runs_line=runs_line, progress=progress
    )
    return BenchResult(rows, results_md, figures, time.perf_counter() - t0, study.ran)


def report_merged(
    out: Path, manifest: JSON, rows: Mapping[str, JSON], command: str, sources: str
) -> list[Path]:
    """The table and figures of a merged bench folder (:func:`lola_sim.studies.merge.merge`)."""
    results = [RunResult.from_dict(data, key) for key, data in rows.items()]
    line = f"{len(results)} of {len(manifest['tasks'])}, merged from {sources}"
    results_md, figures = write_report(out, results, manifest["settings"], command=command, runs_line=line)
    return [results_md, *figures]
