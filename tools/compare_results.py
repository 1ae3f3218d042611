"""Are two result files of ``lola-sim run`` the same run? Compare them without their timings.

    python tools/compare_results.py before.json after.json

Prints every field that differs (``lola_sim.result.without_timings`` leaves out the wall-clock figures, the
package versions and how the tick was built) and exits 1 if any does. Runs of one configuration outside the
real-time mode are deterministic, so after a change that claims the same behaviour nothing may differ but
``config.scenario_path`` when the two trees live in different folders.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from lola_sim.result import without_timings


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """The paths at which two JSON values differ."""
    if type(a) is not type(b):
        return [f"{path}: {type(a).__name__} / {type(b).__name__}"]
    if isinstance(a, dict):
        out = [f"{path}/{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} / {len(b)} items"]
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} / {b!r}"]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    before, after = (without_timings(json.loads(open(p, encoding="utf-8").read())) for p in argv)
    found = differences(before, after)
    for line in found:
        print(line)
    print(f"{len(found)} difference(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
