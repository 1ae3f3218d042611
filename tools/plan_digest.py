"""Are two versions of the planner's plans the same to the bit? Digest every planning cycle, then compare.

A refactoring of the planner that claims "the same plans" is checked with this: every shipped scenario (or
the ones named) with every method, planner only (``plan_walk``), each cycle's pattern sampled at 397 times
over its window (r_b, CoM with two derivatives, ZMP, contact moments, torso yaw, feet with derivatives,
pitch, toe, yaw and contact, z_b) plus the torso report (its wall-clock ``optimize_time`` left out).

    python tools/plan_digest.py before.npz                  # on the old tree (PYTHONPATH=<old tree>)
    python tools/plan_digest.py after.npz                   # on the new one
    python tools/plan_digest.py --compare before.npz after.npz

``--compare`` prints each array that differs and its largest difference, and exits 1 if any does.
Run it as a script (not ``python -m``): then ``PYTHONPATH`` picks the tree whose planner is digested.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

import numpy as np

_TIMING = re.compile(r"'optimize_time': [-+0-9.e]+,? ?")


def digest(scenarios: list[str] | None, methods: list[str]) -> dict[str, np.ndarray]:
    """Every cycle's arrays of each (scenario, method) walk, by ``<scenario>/<method>/<cycle>/<name>``."""
    from lola_sim.simulation.planner_only import plan_walk
    from lola_sim.world.scenario import load_scenario, shipped_names

    out: dict[str, np.ndarray] = {}
    for name in scenarios or shipped_names():
        scenario = load_scenario(name)
        for method in methods:
            walk = plan_walk(scenario, method)
            out[f"{name}/{method}/failure"] = np.array(str(walk.failure))
            for i, p in enumerate(walk.patterns):
                t = np.linspace(p.t_start, p.t_end, 397)
                key = f"{name}/{method}/{i}"
                for nu in (0, 1, 2):
                    out[f"{key}/torso{nu}"] = np.asarray(p.torso_point(t, nu))
                    out[f"{key}/com{nu}"] = np.asarray(p.com(t, nu))
                out[f"{key}/zmp"] = np.asarray(p.zmp(t))
                out[f"{key}/moments"] = np.asarray(p.contact_moments(t))
                out[f"{key}/yaw"] = np.asarray(p.torso_yaw(t))
                for side in ("left", "right"):
                    for nu in (0, 1, 2):
                        out[f"{key}/foot_{side}{nu}"] = np.asarray(p.foot_position[side](t, nu))
                    out[f"{key}/pitch_{side}"] = np.asarray(p.foot_pitch[side](t))
                    out[f"{key}/toe_{side}"] = np.asarray(p.toe_angle[side](t))
                    out[f"{key}/foot_yaw_{side}"] = np.asarray(p.foot_yaw[side](t))
                    out[f"{key}/contact_{side}"] = np.asarray(p.contact[side](t))
                out[f"{key}/z_b"] = np.asarray(p.torso_height.z_b(t))
                report = p.torso_height.report.row() if p.torso_height.report else None
                out[f"{key}/report"] = np.array(_TIMING.sub("", str(report)))
    return out


def compare(before: str, after: str, show: int = 30) -> int:
    """Print the arrays that differ between two digests; the number of them."""
    a, b = np.load(before), np.load(after)
    differ, largest = 0, 0.0
    for key in sorted(set(a.files) ^ set(b.files)):
        print("only in one:", key)
        differ += 1
    for key in sorted(set(a.files) & set(b.files)):
        x, y = a[key], b[key]
        if x.dtype.kind in "US":
            same = _TIMING.sub("", str(x)) == _TIMING.sub("", str(y))
            difference = 0.0 if same else np.inf
        elif x.shape != y.shape:
            same, difference = False, np.inf
        else:
            same = np.array_equal(x, y, equal_nan=True)
            difference = 0.0 if same else float(np.nanmax(np.abs(x - y)))
        if not same:
            if differ < show:
                print(f"differs: {key} (largest difference {difference:g})")
            differ += 1
            largest = max(largest, difference)
    print(f"{len(set(a.files) & set(b.files))} arrays, {differ} differ, largest difference {largest:g}")
    return differ


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", help="the digest file to write (.npz)")
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="compare two digests")
    parser.add_argument("--methods", nargs="+", default=["on", "off", "constant", "nishiwaki"])
    parser.add_argument("--scenarios", nargs="+", default=None, help="shipped names (default: all)")
    args = parser.parse_args(argv)
    if args.compare:
        return 1 if compare(*args.compare) else 0
    if not args.out:
        parser.error("give the digest file to write, or --compare BEFORE AFTER")
    arrays: dict[str, Any] = digest(args.scenarios, args.methods)  # (numpy's stub types **kwds as bool)
    np.savez_compressed(args.out, **arrays)
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
