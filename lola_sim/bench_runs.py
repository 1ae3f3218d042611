"""A bench folder's runs (scenario x method): their recordings and result files, read on first use."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from planners.errors import LolaSimError

from .defaults import DEFAULT_METHODS
from .recording_reader import Recording, read_recording


class MissingRun(LolaSimError):
    """A figure needs a run (scenario x method) that the bench folder does not hold."""


class BenchRuns:
    """The recordings of a bench folder (``runs/<scenario>__<method>.rrd``), read on first use."""

    def __init__(self, runs_dir: Path, only: Iterable[tuple[str, str]] | None = None):
        """``only``: the (scenario, method) runs to use (e.g. those of the latest bench); ``None``: all."""
        self.runs_dir = Path(runs_dir)
        self.only = None if only is None else set(only)
        self._cache: dict[tuple[str, str], Recording] = {}

    def available(self) -> list[tuple[str, str]]:
        found = (tuple(p.stem.split("__", 1)) for p in self.runs_dir.glob("*__*.rrd"))
        return sorted(k for k in found if self.only is None or k in self.only)

    def methods(self, scenario: str) -> list[str]:
        order = list(DEFAULT_METHODS)  # the bench's order; other methods follow, by name
        found = [m for s, m in self.available() if s == scenario]
        return sorted(found, key=lambda m: (order.index(m) if m in order else len(order), m))

    def get(self, scenario: str, method: str) -> Recording:
        """Raises MissingRun when the bench has no recording of ``scenario`` x ``method``."""
        key = (scenario, method)
        if key not in self._cache:
            path = self.runs_dir / f"{scenario}__{method}.rrd"
            if not path.is_file() or (self.only is not None and key not in self.only):
                raise MissingRun(f"needs the run {scenario} x {method} ({path.name})")
            self._cache[key] = read_recording(path)
        return self._cache[key]


def result_velocity_costs(runs_dir: Path, scenario: str) -> dict[str, float]:
    """The result files' joint-velocity cost of ``scenario`` by method (to print next to the figure's)."""
    from .result import RunResult

    out = {}
    for path in sorted(runs_dir.glob(f"{scenario}__*.json")):
        result = RunResult.from_json(path)
        out[result.method] = result.joint_velocity_cost
    return out
