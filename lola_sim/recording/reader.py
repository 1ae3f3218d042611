"""Reading a run's Rerun recording (.rrd) back: scalar series and body poses by entity path, as numpy arrays.

The entity layout is :mod:`lola_sim.recording.layout`'s. The figures (:mod:`lola_sim.studies.figures`) and the
replay renderer (:mod:`lola_sim.display.render`) read their data from here, so they show what the recording
holds.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from lola_sim.recording.layout import TIMELINE
from planners.errors import LolaSimError, ReadError

_SCALARS = "Scalars:scalars"
_RESULT, _TEXT = "result", "TextDocument:text"
_TRANSLATION = "Transform3D:translation"
_QUATERNION = "Transform3D:quaternion"


def _column(batch: pa.RecordBatch, name: str) -> np.ndarray:
    """A list-valued component column as an (n, width) float array (one instance per row)."""
    values = batch.column(name)
    while pa.types.is_list(values.type) or pa.types.is_fixed_size_list(values.type):
        values = values.flatten()
    return np.asarray(values, dtype=float).reshape(batch.num_rows, -1)


class MissingSeries(LolaSimError):
    """A recording lacks a series (for example a run that failed before its first tick)."""


@dataclass(frozen=True)
class Recording:
    """The time-varying content of one .rrd file (static content and blueprints are left out)."""

    path: Path
    scalars: dict[str, tuple[np.ndarray, np.ndarray]]
    """Entity path (no leading slash) -> (sim_time [s], values), sorted by time."""
    transforms: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    """Entity path -> (sim_time [s], translation (n, 3) [m], quaternion (n, 4) in (x, y, z, w))."""
    scenario: str | None = None
    """The scenario the run walked, from the result table the recorder writes at its close (static
    ``result`` text); ``None``: a recording without it."""

    def has(self, entity: str) -> bool:
        """Whether the recording holds the scalar series ``entity``."""
        return entity in self.scalars

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """(sim_time [s], values) of the scalar series ``entity`` (e.g. ``torso_height/z_max``).

        Raises:
            MissingSeries: the recording has no such series.
        """
        if entity not in self.scalars:
            near = sorted(e for e in self.scalars if e.split("/")[0] == entity.split("/")[0])
            raise MissingSeries(
                f"{self.path}: no scalar series '{entity}'; series under '{entity.split('/')[0]}': "
                f"{', '.join(near) or 'none'}"
            )
        return self.scalars[entity]

    def pose(self, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sim_time [s], translation (n, 3), quaternion (n, 4) xyzw) of ``world/robot/<body>`` poses.

        Raises:
            MissingSeries: the recording has no poses at ``entity``.
        """
        if entity not in self.transforms:
            raise MissingSeries(f"{self.path}: no body poses at '{entity}' ({len(self.transforms)} bodies)")
        return self.transforms[entity]


def read_recording(path: str | Path) -> Recording:
    """Read every scalar series and every body pose of an .rrd file written by :class:`Recorder`.

    Raises:
        ReadError: the file does not exist or is not a readable recording.
    """
    path = Path(path)
    if not path.is_file():
        raise ReadError(str(path), "no such recording")
    try:
        store = RrdReader(str(path)).stream().collect()
        chunks = store.stream().to_chunks()
    except Exception as exc:  # the reader raises its own (Rust) error types; name the file
        raise ReadError(str(path), f"not a readable Rerun recording: {exc}") from exc
    scalars: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    poses: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = defaultdict(list)
    scenario = None
    for chunk in chunks:
        if chunk.is_static:
            if chunk.entity_path.lstrip("/") == _RESULT:
                scenario = _scenario_of(chunk.to_record_batch()) or scenario
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if TIMELINE not in names:
            continue
        t = batch.column(TIMELINE).cast(pa.int64()).to_numpy() * 1e-9
        entity = chunk.entity_path.lstrip("/")
        if _SCALARS in names:
            scalars[entity].append((t, _column(batch, _SCALARS)[:, 0]))
        if _TRANSLATION in names and _QUATERNION in names:
            poses[entity].append((t, _column(batch, _TRANSLATION), _column(batch, _QUATERNION)))
    return Recording(
        path=path,
        scalars={e: cast(tuple[np.ndarray, np.ndarray], _sorted(parts)) for e, parts in scalars.items()},
        transforms={
            e: cast(tuple[np.ndarray, np.ndarray, np.ndarray], _sorted(parts)) for e, parts in poses.items()
        },
        scenario=scenario,
    )


def _scenario_of(batch: pa.RecordBatch) -> str | None:
    """The scenario's name in the recorder's result table (``| scenario | NAME |``), if there."""
    if _TEXT not in batch.schema.names:
        return None
    for texts in batch.column(_TEXT).to_pylist():
        for line in (texts or [""])[0].splitlines():
            cells = [c.strip() for c in line.strip("|").split("|")]
            if len(cells) == 2 and cells[0] == "scenario":
                return cells[1]
    return None


def _sorted(parts: Sequence[tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    arrays = [np.concatenate([p[k] for p in parts]) for k in range(len(parts[0]))]
    order = np.argsort(arrays[0], kind="stable")
    return tuple(a[order] for a in arrays)
