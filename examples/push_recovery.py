"""The largest push a walk survives, found by bisection over the force of a short push on the upper body.

    .venv/bin/python examples/push_recovery.py flat_walk --method on --direction backward --at 3.0

Each trial is one closed-loop run with the ``on_tick`` hook of ``lola_sim.world.disturbance.push``, which
writes MuJoCo's ``xfrc_applied`` on the upper body during [at, at + duration); the controller sees only its
sensors. The walk must complete with ``--low`` and fall with ``--high`` (both are tried first); then each
trial halves the bracket (``lola_sim.studies.push_map.bisect_push``; ``lola-sim push-map``
bisects every method x direction). Prints every trial and the bracket [survived, fell] in N and N s; exit
status 1 when there is no bracket.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from lola_sim import RunConfig, load_scenario, run
from lola_sim.studies.push_map import Trial, bisect_push
from lola_sim.world.disturbance import DIRECTIONS, push


def trial(scenario, method: str, force: float, direction: str, at: float, duration: float) -> Trial:
    """One whole run of ``scenario`` pushed with ``force`` [N] from ``at`` [s] for ``duration`` [s]."""
    result = run(RunConfig(scenario, method, on_tick=push(force, direction, at, duration)))
    print(f"  {force:7.1f} N ({force * duration:5.2f} N s): {result.outcome}", flush=True)
    return Trial(force, result.outcome, result.fall_time)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="flat_walk")
    parser.add_argument("--method", default="on")
    parser.add_argument("--direction", choices=sorted(DIRECTIONS), default="backward")
    parser.add_argument("--at", type=float, default=3.0, help="push start [s]")
    parser.add_argument("--duration", type=float, default=0.1, help="push length [s]")
    parser.add_argument("--low", type=float, default=0.0, help="a force the walk survives [N] (checked)")
    parser.add_argument("--high", type=float, default=400.0, help="a force that topples it [N] (checked)")
    parser.add_argument("--trials", type=int, default=5, help="bisection steps after the two checks")
    args = parser.parse_args(argv)
    if not 0.0 <= args.low < args.high or args.trials < 1 or args.duration <= 0.0:
        parser.error("need 0 <= --low < --high, --trials >= 1 and --duration > 0")
    scenario = load_scenario(args.scenario)
    print(f"{scenario.name} x {args.method}, {args.direction} push at t = {args.at} s for {args.duration} s:")
    bracket = bisect_push(
        lambda force: trial(scenario, args.method, force, args.direction, args.at, args.duration),
        args.high,
        args.trials,
        low=args.low,
    )
    low, high = bracket.survived, bracket.fell
    if low is None:
        print(f"falls even at --low {args.low} N: no bracket")
        return 1
    if high is None:
        print(f"survives even --high {args.high} N (or the push comes after the walk's end): no bracket")
        return 1
    d = args.duration
    print(f"survived {low:.1f} N ({low * d:.2f} N s), fell at {high:.1f} N ({high * d:.2f} N s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
