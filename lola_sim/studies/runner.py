"""The one study runner: a study's tasks run on a local process pool or on Ray; every task's row is kept in
the study folder, finished rows are skipped when the study runs again (resume), and the folders of several
machines merge into one.

A study folder::

    DIR/study.json            the manifest: the kind, its settings, every task's key and digest, the shard
    DIR/<rows>/<key>.json     one row per task (JSON); the runner notes the task's key and digest in it
    DIR/<rows>/<key><suffix>  files that come with a row (a run's recording: ``.rrd``)

A row depends only on its task's point (plain JSON data): the worker gets the point and nothing else and
returns the row's JSON and its files; the driver writes them, so a worker on another machine needs no access
to the folder, and the same point gives the same row on either backend. A kept row is one whose digest is
the task's (same point), that its kind calls final (a run interrupted by Ctrl-C is not) and whose files are
there; every other task runs. :class:`PoolBackend` (spawned processes) is the default; :class:`RayBackend`
runs on a local Ray instance or on a cluster's head (``HOST:PORT``) and imports Ray only then.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import math
import multiprocessing
import os
import re
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TextIO

from lola_sim.output_paths import replacing
from planners.errors import ConfigError, LolaSimError, ReadError

#: The manifest's file name inside a study folder.
MANIFEST = "study.json"
#: Written into every manifest; bump when a field changes meaning.
SCHEMA = "lola-sim/study/1"
#: While tasks are in flight and none has finished, a progress line at least this often [s].
HEARTBEAT = 5.0
#: The backends' names (``--backend``).
BACKENDS = ("pool", "ray")

JSON = dict[str, Any]
_KEY = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.,=+-]*")


class StudyError(LolaSimError):
    """A study folder that cannot be run into, resumed or merged: names the folder and what is wrong."""


def digest(point: Mapping[str, Any]) -> str:
    """A short hash of ``point`` (its canonical JSON): equal points, equal digests.

    Raises:
        ConfigError: ``point`` is not plain JSON data (a NaN, a Path, a set ...).
    """
    try:
        text = json.dumps(point, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        allowed = "str, numbers, lists, dicts"
        raise ConfigError("study task", "point", f"not plain JSON data: {exc}", allowed) from None
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Task:
    """One grid point of a study: its row's file stem and everything the row depends on."""

    key: str
    """The row's file stem, unique in the study (letters, digits and ``_ . , = + -``)."""
    point: Mapping[str, Any]
    """Plain JSON data; the worker gets this and nothing else."""

    def __post_init__(self) -> None:
        if not isinstance(self.key, str) or not _KEY.fullmatch(self.key):
            allowed = "letters, digits and _ . , = + - (not first)"
            raise ConfigError("study task", "key", f"got {self.key!r}", allowed)
        digest(self.point)  # a point that is no JSON fails here, not in a worker

    @property
    def digest(self) -> str:
        return digest(self.point)


@dataclass(frozen=True)
class Row:
    """What a worker returns: the row's JSON object and the files that come with it."""

    data: JSON
    files: Mapping[str, bytes] = field(default_factory=dict)
    """File suffix (``.rrd``) -> content, written next to the row as ``<key><suffix>``."""


def _always_final(data: JSON) -> bool:
    return True


def _failure_row(task: Task, message: str) -> Row:
    return Row({"error": message})


def _key_title(task: Task) -> str:
    return task.key


def _no_label(data: JSON) -> str:
    return "error" if "error" in data else "done"


@dataclass(frozen=True)
class StudyKind:
    """A kind of study (bench, speed map, push map, sweep): how its tasks run and how its rows are kept."""

    name: str
    """Written into the manifest; only folders of one kind merge."""
    work: Callable[[Mapping[str, Any]], Row]
    """A module-level function (workers import it by name): a task's point -> its row."""
    rows_dir: str = "rows"
    """The rows' folder inside the study folder."""
    marker: tuple[str, ...] = ("study",)
    """Where in a row's JSON the runner notes the task (a path of keys)."""
    suffixes: tuple[str, ...] = ()
    """Suffixes of the files a row may come with (a stale one is removed when the row is rewritten)."""
    final: Callable[[JSON], bool] = _always_final
    """Whether a stored row counts as done (``False``: the task runs again on resume)."""
    failed: Callable[[Task, str], Row] = _failure_row
    """The row of a task whose worker died or raised (it runs again on resume)."""
    label: Callable[[JSON], str] = _no_label
    """A row's outcome in a few words, for the progress line."""
    title: Callable[[Task], str] = _key_title
    """A task's name on the progress line (default: its key)."""
    union_settings: tuple[str, ...] = ()
    """Settings (lists) that merging folders joins; every other setting must be equal in them."""
    place: Callable[[Task, Row, Path], Row] | None = None
    """Driver side, before a row is written into the rows' folder (given): e.g. name its files there."""


@dataclass(frozen=True)
class Shard:
    """Every ``count``-th task from the ``index``-th on (1-based): one machine's part of a study."""

    index: int
    count: int

    def __post_init__(self) -> None:
        k, n = self.index, self.count
        if not (isinstance(k, int) and isinstance(n, int) and 1 <= k <= n):
            raise ConfigError("shard", "K/N", f"got {self.index}/{self.count}", "integers with 1 <= K <= N")

    @classmethod
    def parse(cls, text: str) -> Shard:
        """``K/N`` (e.g. ``2/3``). Raises ConfigError for anything else."""
        k, sep, n = text.partition("/")
        try:
            if not sep:
                raise ValueError(text)
            return cls(int(k), int(n))
        except ValueError:
            raise ConfigError("shard", "K/N", f"got {text!r}", "K/N with integers 1 <= K <= N") from None

    def select(self, tasks: Sequence[Task]) -> list[Task]:
        return list(tasks[self.index - 1 :: self.count])

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


@dataclass(frozen=True)
class Finished:
    """A backend's report of one task: its row, or why its worker failed."""

    task: Task
    row: Row | None
    failure: str = ""


class Backend(Protocol):
    """Runs the work of tasks somewhere; yields a :class:`Finished` per task in the order they finish, and
    a tuple of the tasks in flight when :data:`HEARTBEAT` passed without one."""

    @property
    def name(self) -> str:
        """What the progress lines and the report call it (``pool``, ``ray``)."""
        ...

    def workers(self, n_tasks: int) -> int: ...

    def run(
        self, work: Callable[[Mapping[str, Any]], Row], tasks: Sequence[Task]
    ) -> Iterator[Finished | tuple[Task, ...]]: ...


#: On two CPUs, the task count from which two workers are faster than one (measured at 6; at 2 they were
#: not always).
TWO_WORKERS_FROM = 6


def default_jobs(n_runs: int, cpus: int | None = None) -> int:
    """Worker processes when none are asked for: one on one CPU; on two CPUs two from
    :data:`TWO_WORKERS_FROM` tasks on, else one; on more CPUs one per four tasks up to all CPUs but one.

    Each spawned worker pays its own start-up (the imports and loading the compiled tick), and the parent and
    the operating system need a CPU too. Since the tick is built ahead of time a worker starts in about 0.5 s
    of CPU instead of 3 s, and on the 2-core machine two workers walk 6 runs in 0.84 of one worker's time
    (2 runs: 0.92, one pair of three slower; docs/DESIGN_NOTES.md "Bench jobs"); a larger machine has CPUs
    to spare for workers that each walk several runs.
    """
    if cpus is None:
        cpus = os.cpu_count() or 1
    if cpus <= 1:
        return 1
    if cpus == 2:
        return 2 if n_runs >= TWO_WORKERS_FROM else 1
    return max(1, min(cpus - 1, math.ceil(n_runs / 4)))


@dataclass(frozen=True)
class PoolBackend:
    """Spawned worker processes on this machine (``concurrent.futures``; workers import everything afresh)."""

    jobs: int | None = None
    """Worker processes; ``None``: :func:`default_jobs`."""
    name: str = "pool"

    def __post_init__(self) -> None:
        if self.jobs is not None and self.jobs < 1:
            raise ConfigError("PoolBackend", "jobs", f"got {self.jobs}", "None or an integer >= 1")

    def workers(self, n_tasks: int) -> int:
        return max(1, min(self.jobs or default_jobs(n_tasks), n_tasks))

    def run(self, work, tasks):
        if not tasks:
            return
        jobs = self.workers(len(tasks))
        pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = {pool.submit(work, dict(task.point)): task for task in tasks}
            pending = set(futures)
            while pending:
                done, pending = cf.wait(pending, timeout=HEARTBEAT, return_when=cf.FIRST_COMPLETED)
                if not done:
                    yield tuple(futures[f] for f in pending if f.running())
                for future in sorted(done, key=lambda f: tasks.index(futures[f])):
                    try:
                        yield Finished(futures[future], future.result())
                    except Exception as exc:  # the worker died (BrokenProcessPool) or its row did not pickle
                        yield Finished(futures[future], None, f"worker failed: {type(exc).__name__}: {exc}")
        finally:  # on Ctrl-C: tasks not started are cancelled; running runs end "interrupted"
            pool.shutdown(wait=True, cancel_futures=True)


#: How long ``--address HOST:PORT`` may take to accept a connection before the study gives up [s].
HEAD_CONNECT_TIMEOUT = 5.0


def _check_head(address: str) -> None:
    """Refuse an ``--address`` that no one answers at, at once: ``ray.init`` retries a refused or silent
    address for minutes (the fuzz driver of session 9 stopped ``--address 127.0.0.1:1`` after 180 s).

    ``auto`` and ``ray://`` addresses are left to Ray.

    Raises:
        StudyError: not ``HOST:PORT`` with a port in 1..65535, or nothing accepts a TCP connection there
            within :data:`HEAD_CONNECT_TIMEOUT`.
    """
    import socket

    if address == "auto" or "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise StudyError(f"--address {address!r}: expected HOST:PORT (e.g. 10.0.0.5:6379), or auto")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=HEAD_CONNECT_TIMEOUT).close()
    except OSError as exc:
        why = f"no answer within {HEAD_CONNECT_TIMEOUT:g} s" if isinstance(exc, TimeoutError) else exc
        raise StudyError(
            f"--address {address}: no Ray head there ({getattr(why, 'strerror', None) or why}); start one "
            "with 'ray start --head' or leave --address out for a local instance"
        ) from None


class RayBackend:
    """Ray tasks of one CPU each: on a local Ray instance started here, or on a running cluster."""

    name = "ray"

    def __init__(self, address: str | None = None, jobs: int | None = None):
        """``address``: ``HOST:PORT`` of a cluster's head (``ray start --head``), ``auto`` for the one on
        this machine; ``None``: a local instance for this study (stopped at its end). ``jobs``: CPUs of a
        local instance; ``None``: all of this machine's (ignored with an ``address``)."""
        if jobs is not None and jobs < 1:
            raise ConfigError("RayBackend", "jobs", f"got {jobs}", "None or an integer >= 1")
        self.address, self.jobs, self._started = address, jobs, False

    def connect(self):
        """Ray, initialized: connected to ``address`` or a local instance started (once)."""
        ray = _import_ray()
        if not ray.is_initialized():
            options: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
            if self.address is None:
                options["num_cpus"] = self.jobs or os.cpu_count() or 1
            else:
                _check_head(self.address)
            try:
                ray.init(address=self.address, **options)
            except (ConnectionError, ValueError, RuntimeError) as exc:
                raise StudyError(f"--address {self.address}: cannot connect to Ray: {exc}") from None
            self._started = True
        return ray

    def workers(self, n_tasks: int) -> int:
        """The cluster's CPUs (at most ``n_tasks``): connects."""
        cpus = int(self.connect().cluster_resources().get("CPU", 1))
        return max(1, min(cpus, n_tasks))

    def run(self, work, tasks):
        if not tasks:
            return
        ray = self.connect()
        remote = ray.remote(num_cpus=1)(work)
        refs = {remote.remote(dict(task.point)): task for task in tasks}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1, timeout=HEARTBEAT)
                if not done:
                    yield tuple(refs[r] for r in pending[: self.workers(len(pending))])
                for ref in done:
                    try:
                        yield Finished(refs[ref], ray.get(ref))
                    except Exception as exc:  # the task raised, or its worker or node died
                        yield Finished(refs[ref], None, f"worker failed: {type(exc).__name__}: {exc}")
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if self._started:  # a local instance or connection of this study's own
                ray.shutdown()
                self._started = False


def _import_ray():
    try:
        import ray
    except ImportError:
        raise StudyError("the ray backend needs Ray: pip install 'lola-sim[ray]'") from None
    return ray


def make_backend(name: str = "pool", jobs: int | None = None, address: str | None = None) -> Backend:
    """The backend of ``--backend NAME [--jobs N] [--address HOST:PORT]``.

    Raises:
        ConfigError: an unknown name, or an address for the pool.
    """
    if name == "pool":
        if address is not None:
            raise ConfigError("study", "address", f"{address!r} with the pool backend", "--backend ray")
        return PoolBackend(jobs)
    if name == "ray":
        return RayBackend(address, jobs)
    raise ConfigError("study", "backend", f"got {name!r}", ", ".join(BACKENDS))


class ProgressBar:
    """A plain-text progress bar on a stream: redrawn in place on a terminal, one line per task otherwise."""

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
        filled = round(self.width * self.done / max(self.total, 1))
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


# --- the rows in a folder -------------------------------------------------------------------------------


def _get(data: Mapping[str, Any], path: Sequence[str]) -> Any:
    value: Any = data
    for key in path:
        value = value.get(key) if isinstance(value, Mapping) else None
    return value


def _write_atomic(path: Path, content: bytes) -> None:
    with replacing(path) as tmp:
        tmp.write_bytes(content)


def stored_row(kind: StudyKind, out: Path, task: Task) -> JSON | None:
    """The row of ``task`` kept in the folder ``out``, or ``None`` when it must run (missing, unreadable,
    made for another point, not final, or a file of it missing)."""
    folder = Path(out) / kind.rows_dir
    try:
        data = json.loads((folder / f"{task.key}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    note = _get(data, kind.marker) if isinstance(data, dict) else None
    if not isinstance(note, dict) or note.get("digest") != task.digest or not note.get("final"):
        return None
    if not all((folder / f"{task.key}{s}").is_file() for s in note.get("files", ())):
        return None
    return data if kind.final(data) else None


def store_row(kind: StudyKind, out: Path, task: Task, row: Row, final: bool = True) -> JSON:
    """Write ``row`` of ``task`` into ``out``: its files first, then the JSON with the task noted in it (at
    ``kind.marker``); each file whole or not at all. Returns the JSON as written.

    Raises:
        WriteError: a file cannot be written.
    """
    folder = Path(out) / kind.rows_dir
    for suffix in set(kind.suffixes) - set(row.files):  # a stale file of an earlier row of this key
        (folder / f"{task.key}{suffix}").unlink(missing_ok=True)
    for suffix, content in row.files.items():
        _write_atomic(folder / f"{task.key}{suffix}", content)
    data = dict(row.data)
    *parents, last = kind.marker
    node = data
    for key in parents:
        node[key] = node = dict(node.get(key) or {})
    node[last] = {"key": task.key, "digest": task.digest, "final": final, "files": sorted(row.files)}
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    _write_atomic(folder / f"{task.key}.json", text.encode("utf-8"))
    return data


# --- the manifest ---------------------------------------------------------------------------------------


def write_manifest(
    out: Path,
    kind: StudyKind,
    settings: Mapping[str, Any],
    tasks: Sequence[Task],
    shard: Shard | None = None,
    command: str = "",
) -> Path:
    """``out/study.json``: what the folder holds (kind, settings, every task's key and digest, shard)."""
    manifest = {
        "schema": SCHEMA,
        "kind": kind.name,
        "command": command,
        "settings": dict(settings),
        "rows": kind.rows_dir,
        "shard": None if shard is None else str(shard),
        "tasks": [{"key": t.key, "digest": t.digest} for t in tasks],
    }
    digest(manifest)  # settings that are no JSON fail here
    path = Path(out) / MANIFEST
    _write_atomic(path, (json.dumps(manifest, indent=2) + "\n").encode("utf-8"))
    return path


def read_manifest(out: Path) -> JSON:
    """The manifest of the study folder ``out``.

    Raises:
        ReadError: no manifest, or not one of this schema.
    """
    path = Path(out) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReadError(str(out), f"not a study folder (no {MANIFEST} inside)") from None
    except (OSError, ValueError) as exc:
        raise ReadError(str(path), f"not a readable study manifest: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise ReadError(str(path), f"not a study manifest of schema '{SCHEMA}'")
    missing = sorted({"kind", "settings", "tasks", "rows"} - set(data))
    if missing:
        raise ReadError(str(path), f"manifest fields missing: {', '.join(missing)}")
    for name, kind, what in (("kind", str, "a string"), ("settings", dict, "a JSON object"),
                             ("rows", str, "a string"), ("tasks", list, "a JSON array")):  # fmt: skip
        if not isinstance(data[name], kind):
            raise ReadError(str(path), f"manifest field '{name}': got {data[name]!r:.60} (allowed: {what})")
    for k, entry in enumerate(data["tasks"]):
        if not (isinstance(entry, dict) and all(isinstance(entry.get(f), str) for f in ("key", "digest"))):
            raise ReadError(
                str(path),
                f"manifest field 'tasks[{k}]': got {entry!r:.60} (allowed: strings 'key', 'digest')",
            )
    return data


# --- running --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did."""

    rows: dict[str, JSON]
    """Key -> row JSON of every task of the shard, in task order (a failed task's row too)."""
    ran: tuple[str, ...]
    """Keys of the tasks that ran now."""
    kept: tuple[str, ...]
    """Keys of the rows kept from an earlier run (not run again)."""
    skipped: tuple[str, ...]
    """Keys of the tasks of other shards."""
    workers: int
    """Worker processes (pool) or CPUs (Ray) the tasks ran on (0: nothing ran)."""
    wall_time: float
    """Wall-clock time of the study [s]."""


def run_study(
    kind: StudyKind,
    tasks: Sequence[Task],
    out: Path,
    *,
    settings: Mapping[str, Any] | None = None,
    backend: Backend | None = None,
    shard: Shard | None = None,
    command: str = "",
    progress: TextIO | None = sys.stderr,
    rerun: bool = False,
) -> StudyRun:
    """Run the tasks of ``shard`` (all: ``None``) whose rows ``out`` does not keep yet (``rerun``: every
    one); write each row as it comes back; returns them all. Ctrl-C stops the study: the rows written so far
    stay (resume later).

    Raises:
        ConfigError: two tasks with one key.
        StudyError: ``out`` holds a study of another kind.
        ReadError: ``out`` holds a broken manifest.
        WriteError: a row or the manifest cannot be written.
    """
    t0 = time.perf_counter()
    out = Path(out)
    backend = PoolBackend() if backend is None else backend
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        twice = sorted({k for k in keys if keys.count(k) > 1})
        raise ConfigError(kind.name, "tasks", f"keys given twice: {', '.join(twice)}", "each key once")
    if (out / MANIFEST).exists():  # a folder or a device there: read_manifest says so, before any run
        held = read_manifest(out)["kind"]
        if held != kind.name:
            raise StudyError(f"{out}: holds a {held} study, not a {kind.name} one; choose another folder")
    write_manifest(out, kind, settings or {}, tasks, shard, command)
    mine = shard.select(tasks) if shard is not None else list(tasks)
    rows = {} if rerun else {t.key: d for t in mine if (d := stored_row(kind, out, t)) is not None}
    kept = tuple(rows)
    todo = [t for t in mine if t.key not in rows]
    workers = backend.workers(len(todo)) if todo else 0
    if progress is not None:
        where = f"{backend.name}, {workers} worker(s)" if todo else "nothing to run"
        part = f" (shard {shard}: {len(mine)} of {len(tasks)})" if shard is not None else ""
        print(
            f"{kind.name}: {len(mine)} task(s){part}, {len(kept)} kept from an earlier run, "
            f"{len(todo)} to run ({where}) -> {out}",
            file=progress,
            flush=True,
        )
    bar = ProgressBar(len(todo), progress)
    ran = []
    try:
        for event in backend.run(kind.work, todo):
            if isinstance(event, tuple):  # a heartbeat: still running
                running = ", ".join(kind.title(t) for t in event) or "starting the worker(s)"
                bar.status(f"running: {running}")
                continue
            final, row = event.row is not None, event.row
            if row is None:
                row = kind.failed(event.task, event.failure)
            if kind.place is not None:
                row = kind.place(event.task, row, out / kind.rows_dir)
            rows[event.task.key] = store_row(kind, out, event.task, row, final)
            ran.append(event.task.key)
            bar.update(f"{kind.title(event.task)}: {kind.label(rows[event.task.key])}")
    finally:
        bar.close()
    return StudyRun(
        rows={t.key: rows[t.key] for t in mine},
        ran=tuple(ran),
        kept=kept,
        skipped=tuple(k for k in keys if k not in {t.key for t in mine}),
        workers=workers,
        wall_time=time.perf_counter() - t0,
    )


# --- merging --------------------------------------------------------------------------------------------


def _combine_settings(kind: StudyKind, manifests: Sequence[tuple[Path, JSON]]) -> JSON:
    """One settings object for the merged folder: ``kind.union_settings`` joined, the rest equal."""
    (first, _), out = manifests[0], dict(manifests[0][1]["settings"])
    for folder, manifest in manifests[1:]:
        settings = manifest["settings"]
        for key in sorted(set(settings) | set(out)):
            if key in kind.union_settings:
                joined = list(out.get(key) or [])
                out[key] = joined + [v for v in settings.get(key) or [] if v not in joined]
            elif settings.get(key) != out.get(key):
                raise StudyError(
                    f"{folder}: setting '{key}' is {settings.get(key)!r}, in {first} {out.get(key)!r}; "
                    "only studies with equal settings merge"
                )
    return out


@dataclass(frozen=True)
class Merged:
    """What :func:`merge_folders` wrote."""

    manifest: JSON
    rows: dict[str, JSON]
    """Key -> row of every task that some folder had finished, in task order."""
    sources: dict[str, Path]
    """Key -> the folder its row came from."""
    missing: tuple[str, ...]
    """Keys of tasks that no folder had finished."""


def merge_folders(kind_of: Callable[[str], StudyKind], sources: Sequence[Path], out: Path) -> Merged:
    """Merge the study folders ``sources`` (one kind; e.g. the shards of several machines) into ``out``: the
    union of their tasks, each task's finished row (with its files) from the first folder that has it.

    Raises:
        ReadError: a folder without a readable manifest.
        StudyError: folders of different kinds or settings, or one key with two different points.
    """
    out = Path(out)
    manifests = [(Path(s), read_manifest(s)) for s in sources]
    if not manifests:
        raise StudyError("merge: no folder given")
    names = {m["kind"] for _, m in manifests}
    if len(names) > 1:
        held = ", ".join(f"{folder}: {m['kind']}" for folder, m in manifests)
        raise StudyError(f"only studies of one kind merge; got {held}")
    try:
        kind = kind_of(manifests[0][1]["kind"])
    except StudyError as exc:
        raise StudyError(f"{manifests[0][0] / MANIFEST}: {exc}") from None
    settings = _combine_settings(kind, manifests)
    tasks: dict[str, str] = {}
    for folder, manifest in manifests:
        for entry in manifest["tasks"]:
            known = tasks.setdefault(entry["key"], entry["digest"])
            if known != entry["digest"]:
                raise StudyError(
                    f"{folder}: task {entry['key']} has another point than in the folders before it; "
                    "only studies of the same grid points merge"
                )
    rows, where = {}, {}
    for key, task_digest in tasks.items():
        task = _Stored(key, task_digest)
        for folder, _ in manifests:
            data = stored_row(kind, folder, task)  # type: ignore[arg-type]
            if data is None:
                continue
            if folder.resolve() != out.resolve():
                _copy_row(kind, folder, out, key, data)
            rows[key], where[key] = data, folder
            break
    merged = {**manifests[0][1], "settings": settings, "shard": None}
    merged["tasks"] = [{"key": k, "digest": d} for k, d in tasks.items()]
    merged["command"] = manifests[0][1].get("command", "")
    path = out / MANIFEST
    _write_atomic(path, (json.dumps(merged, indent=2) + "\n").encode("utf-8"))
    missing = tuple(k for k in tasks if k not in rows)
    return Merged(merged, rows, where, missing)


@dataclass(frozen=True)
class _Stored:
    """A task known by its key and digest only (as a manifest lists it)."""

    key: str
    digest: str


def _copy_row(kind: StudyKind, source: Path, out: Path, key: str, data: JSON) -> None:
    src, dst = source / kind.rows_dir, out / kind.rows_dir
    dst.mkdir(parents=True, exist_ok=True)
    for suffix in [*_get(data, kind.marker).get("files", ()), ".json"]:  # the row's JSON last
        _write_atomic(dst / f"{key}{suffix}", (src / f"{key}{suffix}").read_bytes())
