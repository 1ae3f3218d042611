"""A sweep of closed-loop runs: a grid of scenarios x methods x options x seeds -> one result row per point.

The Python API for a user's own study, and the runs of ``lola-sim bench`` and the speed map::

    from lola_sim.studies import sweep
    grid = sweep.Grid(["flat_walk", "turn"], methods=["on", "off"],
                      options=[{}, {"torso_options": {"w_floor": 1e4}}], seeds=[0])
    result = sweep.sweep(grid, out="out/my_sweep")              # a local process pool
    result = sweep.sweep(grid, out="out/my_sweep", backend="ray")  # a local Ray instance or a cluster
    for row in result.rows: print(row.scenario, row.method, row.outcome)

In a script, call ``sweep`` under ``if __name__ == "__main__":`` (the pool's spawned workers import the
script; README "Studies").

Each point's row is a :class:`lola_sim.result.RunResult` file ``DIR/rows/<key>.json`` (the key:
``<scenario>__<method>``, then ``__<options>`` and ``__seed<N>`` when the grid has more than one of those).
A point carries the scenario file's text, so a worker on another machine walks the same steps; a sweep that
stopped runs again into its folder without redoing its finished rows (:mod:`lola_sim.studies.runner`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import sys
import tempfile
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from lola_sim.defaults import DEFAULT_METHODS, NOISE_LEVELS, TICKS
from lola_sim.result import Outcome, RunResult
from lola_sim.studies.runner import (
    JSON,
    Backend,
    Row,
    Shard,
    StudyKind,
    StudyRun,
    Task,
    digest,
    make_backend,
    run_study,
)
from planners.errors import ConfigError, ReadError
from planners.robot import DEFAULT_MODEL_PATH
from planners.robots import DEFAULT_ROBOT, describe

#: The options a grid varies (``RunConfig`` fields) and their defaults.
RUN_OPTIONS: Mapping[str, Any] = {
    "torso_options": {},
    "n_steps": 2,
    "max_steps": None,
    "max_sim_time": None,
    "sensor_noise": "ideal",
    "tick": "compiled",
    "real_time": False,
}
_LABEL = re.compile(r"[A-Za-z0-9_.,=+-]{1,40}")


@functools.cache
def code_digest() -> str:
    """A hash of the code and the robot model a run executes (``lola_sim``, ``planners``, ``models/``): part
    of every point, so that a resumed study reruns its rows after a code change and a merge refuses rows of
    other code. Compiled caches and ``__pycache__`` are left out."""
    root = Path(DEFAULT_MODEL_PATH).parents[2]
    files = [p for d in ("lola_sim", "planners") for p in (root / d).rglob("*.py")]
    files += list((root / "models").rglob("*.xml"))
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def walk_point(
    scenario,
    method: str,
    options: Mapping[str, Any] | None = None,
    seed: int = 0,
    record=False,
    robot: str = DEFAULT_ROBOT,
) -> dict[str, Any]:
    """The point of one run: the scenario (its name, path and text) x method x run options x noise seed, and
    the code that walks it (:func:`code_digest`). ``scenario``: a loaded ``Scenario``, a shipped name or a
    file (a shipped name: ``robot``'s own version where it has one). A robot other than the default is part
    of the point (``robot``); the default's points have no such key.

    Raises:
        UnknownScenario, ScenarioError: the scenario cannot be loaded.
        UnknownMethod, ConfigError: a bad method, option name or value (as ``RunConfig`` says).
    """
    from lola_sim.world.scenario import Scenario, load_scenario

    options = dict(options or {})
    unknown = sorted(set(options) - set(RUN_OPTIONS))
    if unknown:
        raise ConfigError("sweep", "options", f"unknown: {', '.join(unknown)}", ", ".join(RUN_OPTIONS))
    loaded = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, robot=describe(robot))
    text = loaded.path.read_text(encoding="utf-8-sig")
    point = {
        "scenario": loaded.name,
        "scenario_path": str(loaded.path),
        "scenario_toml": text,
        "method": method,
        **{k: options.get(k, v) for k, v in RUN_OPTIONS.items()},
        "torso_options": dict(options.get("torso_options") or {}),
        "noise_seed": seed,
        "record": bool(record),
        "code": code_digest(),
        **({} if robot == DEFAULT_ROBOT else {"robot": robot}),
    }
    run_config(point, loaded)  # a bad option fails here, before any worker
    return point


def run_config(point: Mapping[str, Any], scenario=None, record_path: Path | None = None):
    """The ``RunConfig`` of a point (its scenario parsed from the point's text unless given)."""
    from lola_sim.control.sensors import SensorNoise
    from lola_sim.simulation import RunConfig
    from lola_sim.world.scenario import scenario_from_text

    robot = point.get("robot", DEFAULT_ROBOT)
    if point["sensor_noise"] not in NOISE_LEVELS:
        raise ConfigError("sweep", "sensor_noise", f"got {point['sensor_noise']!r}", ", ".join(NOISE_LEVELS))
    if point["tick"] not in TICKS:
        raise ConfigError("sweep", "tick", f"got {point['tick']!r}", ", ".join(TICKS))
    return RunConfig(
        scenario=scenario
        or scenario_from_text(point["scenario_toml"], point["scenario_path"], describe(robot)),
        torso_height=point["method"],
        torso_options=dict(point["torso_options"]),
        n_steps=point["n_steps"],
        record_path=record_path,
        max_steps=point["max_steps"],
        max_sim_time=point["max_sim_time"],
        sensor_noise=SensorNoise.named(point["sensor_noise"], point["noise_seed"]),
        tick=point["tick"],
        real_time=point["real_time"],
        robot=robot,
    )


def error_result(point: Mapping[str, Any], message: str) -> RunResult:
    """The row of a run that raised instead of returning a result (outcome ``error``)."""
    nan = float("nan")
    return RunResult(
        scenario=point["scenario"],
        method=point["method"],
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
            "scenario": point["scenario"],
            "scenario_path": point["scenario_path"],
            "torso_height": point["method"],
            "n_steps": point["n_steps"],
            "max_steps": point["max_steps"],
            "robot": point.get("robot", DEFAULT_ROBOT),
        },
    )


def walk(point: Mapping[str, Any]) -> Row:
    """Worker: walk one point in closed loop (recorded if ``point["record"]``); its result row, and the
    recording as the file ``.rrd``. Never raises for a failed run: an exception becomes outcome ``error``."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # before dm_control / mujoco pick a GL backend
    files = {}
    with tempfile.TemporaryDirectory(prefix="lola-sim-walk-") as tmp:
        record = Path(tmp) / "run.rrd" if point["record"] else None
        try:
            from lola_sim.simulation import run

            result = run(run_config(point, record_path=record))
        except Exception:  # a bug or bad configuration in one run: keep it as the row's message
            result = error_result(point, traceback.format_exc())
        if record is not None and record.is_file():
            files[".rrd"] = record.read_bytes()
    result.extra["bench"] = {"recording": None, "worker_pid": os.getpid()}
    return Row(result.to_dict(), files)


def place_walk(task: Task, row: Row, rows_dir: Path) -> Row:
    """Driver side: the recording's place in the row (``config.record_path`` relative to the row's folder,
    as it stays through a merge; ``extra.bench.recording``: where this study wrote it)."""
    data = dict(row.data)
    recording = f"{task.key}.rrd" if ".rrd" in row.files else None
    data["config"] = {**data["config"], "record_path": recording}
    bench = dict(data["extra"].get("bench") or {})
    bench["recording"] = None if recording is None else str(rows_dir / recording)
    data["extra"] = {**data["extra"], "bench": bench}
    return Row(data, row.files)


def walk_final(data: JSON) -> bool:
    """A stored run counts unless Ctrl-C interrupted it (an error or a fall is a result) or it does not read
    back as a result (another schema, a field missing or of another type: edited, or of another version);
    such a row runs again on resume, and a merge finds no finished row in it."""
    if data.get("outcome") == "interrupted":
        return False
    try:
        RunResult.from_dict(data)
    except ReadError:
        return False
    return True


def _failed_walk(task: Task, message: str) -> Row:
    return Row(error_result(task.point, message).to_dict())


def _walk_label(data: JSON) -> str:
    return str(data.get("outcome"))


def walk_kind(name: str, rows_dir: str, title=None) -> StudyKind:
    """A study of closed-loop runs, its rows ``RunResult`` files in ``rows_dir`` (bench: ``runs``);
    ``title``: a task's name on the progress line (default: its key)."""
    return StudyKind(
        name=name,
        work=walk,
        rows_dir=rows_dir,
        marker=("extra", "study"),
        suffixes=(".rrd",),
        final=walk_final,
        failed=_failed_walk,
        label=_walk_label,
        place=place_walk,
        **({} if title is None else {"title": title}),
    )


#: The kind of :func:`sweep`'s folders.
KIND = walk_kind("sweep", "rows")


def options_label(options: Mapping[str, Any]) -> str:
    """A key part for a variant's options: ``n_steps=3,w_floor=10000.0`` when short, else a digest."""
    flat = {**{k: v for k, v in options.items() if k != "torso_options"}, **options.get("torso_options", {})}
    text = ",".join(f"{k}={v}" for k, v in sorted(flat.items())) or "default"
    return text if _LABEL.fullmatch(text) else "o" + digest(dict(options))[:8]


@dataclass(frozen=True)
class Grid:
    """Scenarios x methods x options x seeds; every combination is one run."""

    scenarios: Sequence[str | Path] = ()
    """Shipped scenario names or scenario files; empty: every shipped scenario."""
    methods: Sequence[str] = DEFAULT_METHODS
    """Torso-height methods (``planners.torso.available_strategies()``)."""
    options: Sequence[Mapping[str, Any]] = ({},)
    """Run options per variant, keys of :data:`RUN_OPTIONS` (e.g. ``{"torso_options": {"w_floor": 1e4}}``,
    ``{"max_steps": 2}``); a key not given has its default."""
    seeds: Sequence[int] = (0,)
    """Sensor-noise seeds (they matter with ``sensor_noise`` ``moderate``)."""
    record: bool = False
    """Keep each run's Rerun recording next to its row (``<key>.rrd``)."""
    key_parts: tuple[str, ...] = field(default=(), compare=False)
    """Parts of the key beyond scenario and method: ``options``, ``seed``; empty: those with more than one
    value in the grid."""

    def tasks(self) -> list[Task]:
        """Every point, in order (scenarios, methods, options, seeds; repeats dropped), each checked.

        Raises:
            UnknownScenario, ScenarioError, UnknownMethod, ConfigError: a bad scenario, method or option.
        """
        from lola_sim.world.scenario import load_scenario, shipped_names

        scenarios = [load_scenario(s) for s in dict.fromkeys(self.scenarios) or shipped_names()]
        methods = list(dict.fromkeys(self.methods))
        if not methods or not self.options or not self.seeds:
            raise ConfigError("Grid", "methods, options, seeds", "one is empty", "at least one of each")
        variants = [dict(o) for i, o in enumerate(self.options) if dict(o) not in map(dict, self.options[:i])]
        seeds = list(dict.fromkeys(self.seeds))
        parts = self.key_parts or tuple(
            p for p, n in (("options", len(variants)), ("seed", len(seeds))) if n > 1
        )
        tasks = []
        for scenario in scenarios:
            for method in methods:
                for options in variants:
                    for seed in seeds:
                        point = walk_point(scenario, method, options, seed, self.record)
                        key = f"{point['scenario']}__{method}"
                        key += f"__{options_label(options)}" if "options" in parts else ""
                        key += f"__seed{seed}" if "seed" in parts else ""
                        tasks.append(Task(key, point))
        return tasks


@dataclass(frozen=True)
class SweepResult:
    """The rows of a sweep, in grid order (of the shard), and what ran."""

    rows: tuple[RunResult, ...]
    keys: tuple[str, ...]
    study: StudyRun


def rows_of(study: StudyRun) -> tuple[RunResult, ...]:
    """The ``RunResult`` of every row of a study of runs."""
    return tuple(RunResult.from_dict(data, key) for key, data in study.rows.items())


def sweep(
    grid: Grid,
    out: str | Path,
    *,
    backend: str | Backend = "pool",
    jobs: int | None = None,
    address: str | None = None,
    shard: Shard | str | None = None,
    progress: TextIO | None = sys.stderr,
    command: str = "lola_sim.studies.sweep.sweep",
    rerun: bool = False,
) -> SweepResult:
    """Run every point of ``grid`` (of ``shard``: ``"2/3"``) whose row ``out`` does not hold yet (``rerun``:
    every point).

    Args:
        backend: ``pool`` (this machine's processes, ``jobs`` of them), ``ray`` (a local Ray instance with
            ``jobs`` CPUs, or the cluster at ``address``), or a backend object.

    Raises:
        UnknownScenario, ScenarioError, UnknownMethod, ConfigError: bad grid (before any run starts).
        StudyError: ``out`` holds another kind of study; Ray is not installed or not reachable.
    """
    tasks = grid.tasks()
    if isinstance(backend, str):
        backend = make_backend(backend, jobs, address)
    if isinstance(shard, str):
        shard = Shard.parse(shard)
    settings = {"record": grid.record}
    study = run_study(
        KIND, tasks, Path(out), settings=settings, backend=backend, shard=shard, command=command,
        progress=progress, rerun=rerun,
    )  # fmt: skip
    return SweepResult(rows_of(study), tuple(study.rows), study)
