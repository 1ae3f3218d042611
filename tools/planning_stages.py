"""Where a planning cycle's time goes: the generator's stage laps, medians over a walk's cycles.

    python tools/planning_stages.py [SCENARIO] [METHOD] [--walks N]

Plans the scenario without simulation (``plan_walk``) once to warm up, then N times, and prints per walk the
median over its cycles (the first excepted: it also plans the walking parameters) of each stage lap of
``PatternGenerator._cycle`` (steps, feet, zmp, estimate, torso_height, com, total) and the cycle's median and
maximum, in ms of wall-clock time. In-process figures: quote them next to a second run of the old tree made
in turn on the same machine, never alone.
"""

from __future__ import annotations

import argparse
import statistics


def main(argv: list[str] | None = None) -> int:
    from lola_sim.simulation.planner_only import plan_walk
    from lola_sim.world.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="platform_12_5")
    parser.add_argument("method", nargs="?", default="on")
    parser.add_argument("--walks", type=int, default=2)
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    plan_walk(scenario, args.method)
    for _ in range(args.walks):
        walk = plan_walk(scenario, args.method)
        cycles = walk.patterns[1:] or walk.patterns
        laps = " ".join(
            f"{k}={1e3 * statistics.median(p.timings[k] for p in cycles):.2f}" for k in cycles[0].timings
        )
        cycle = walk.cycle_time
        print(f"{laps}  cycle median={1e3 * statistics.median(cycle):.2f} max={1e3 * max(cycle):.1f} [ms]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
