"""``lola-sim merge``: study folders of one kind (the shards of several machines, or parts run by hand)
joined into one folder, and its report (table, figures) written from the joined rows.

Which module reads a kind's folders and writes its report: :data:`KINDS` (each has ``KIND``, and
``report_merged`` when the kind has a report).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path

from lola_sim.studies.runner import Merged, StudyError, StudyKind, merge_folders

#: Kind name (the manifest's ``kind``) -> the module of that study.
KINDS = {
    "bench": "lola_sim.studies.bench",
    "speed-map": "lola_sim.studies.speed_map",
    "push-map": "lola_sim.studies.push_map",
    "sweep": "lola_sim.studies.sweep",
}


def kind_of(name: str) -> StudyKind:
    """The study kind of a manifest's ``kind``.

    Raises:
        StudyError: no such kind.
    """
    if name not in KINDS:
        raise StudyError(f"unknown study kind {name!r}; lola-sim merges {', '.join(KINDS)}")
    return importlib.import_module(KINDS[name]).KIND


def merge_studies(sources: Sequence[Path], out: Path, command: str = "lola-sim merge") -> tuple[Merged, list]:
    """Join the study folders ``sources`` into ``out`` (:func:`lola_sim.studies.runner.merge_folders`) and
    write the merged report; returns the merge and the report's files.

    Raises:
        StudyError: the folders cannot be merged (no manifest, other kinds, other settings or points).
    """
    merged = merge_folders(kind_of, sources, out)
    report = getattr(importlib.import_module(KINDS[merged.manifest["kind"]]), "report_merged", None)
    if report is None:
        return merged, []
    where = ", ".join(str(s) for s in sources)
    return merged, list(report(Path(out), merged.manifest, merged.rows, command, where))
