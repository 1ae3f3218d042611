"""The largest push a walk survives, found by bisection over the force of a short push on the upper body.

    .venv/bin/python examples/push_recovery.py flat_walk --method on --direction backward --at 3.0

Each trial is one closed-loop run with ``RunConfig(on_tick=...)``: the hook writes MuJoCo's
``xfrc_applied`` of the upper body during [at, at + duration) and leaves everything else to the controller,
which sees only its sensors. Prints every trial and the bracket [survived, fell] in newtons and N s.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

from lola_sim import RunConfig, load_scenario, run

#: Push directions: (component of xfrc_applied, sign) in the world frame.
DIRECTIONS = {"forward": (0, 1.0), "backward": (0, -1.0), "left": (1, 1.0), "right": (1, -1.0)}


def push_hook(force: float, direction: str, at: float, duration: float) -> Callable[[object, object], bool]:
    """An ``on_tick`` hook that pushes the upper body with ``force`` [N] from ``at`` for ``duration`` [s]."""
    axis, sign = DIRECTIONS[direction]
    body: list[int] = []

    def hook(model, data) -> bool:
        if not body:
            body.append(model.body("upper_body").id)
        data.xfrc_applied[body[0], axis] = sign * force if at <= data.time < at + duration else 0.0
        return True  # never stop the run

    return hook


def survives(scenario, method: str, force: float, direction: str, at: float, duration: float) -> bool:
    result = run(RunConfig(scenario, method, on_tick=push_hook(force, direction, at, duration)))
    print(f"  {force:7.1f} N ({force * duration:5.1f} N s): {result.outcome}", flush=True)
    return result.completed


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="flat_walk")
    parser.add_argument("--method", default="on")
    parser.add_argument("--direction", choices=sorted(DIRECTIONS), default="backward")
    parser.add_argument("--at", type=float, default=3.0, help="push start [s]")
    parser.add_argument("--duration", type=float, default=0.1, help="push length [s]")
    parser.add_argument("--low", type=float, default=0.0, help="a force known to be survived [N]")
    parser.add_argument("--high", type=float, default=400.0, help="a force expected to topple [N]")
    parser.add_argument("--trials", type=int, default=5, help="bisection steps")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    print(f"{scenario.name} x {args.method}, {args.direction} push at t = {args.at} s for {args.duration} s:")
    low, high = args.low, args.high
    if survives(scenario, args.method, high, args.direction, args.at, args.duration):
        print(f"survives even {high} N: raise --high")
        return 0
    for _ in range(args.trials):
        middle = 0.5 * (low + high)
        if survives(scenario, args.method, middle, args.direction, args.at, args.duration):
            low = middle
        else:
            high = middle
    impulse = args.duration
    print(f"survived {low:.0f} N ({low * impulse:.1f} N s), fell at {high:.0f} N ({high * impulse:.1f} N s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
