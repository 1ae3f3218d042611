"""Write a staircase scenario from a few numbers, walk it with two torso-height methods, compare them.

    .venv/bin/python examples/custom_staircase.py --risers 3 --rise 0.06 --methods on off

The scenario is generated as TOML text (the format of scenarios/README.md), written to
``out/examples/<name>.toml`` and loaded like a shipped one, so every field is checked the same way. One
foot per tread: each tread is one step long, and every sole lands centred on its tread.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

from lola_sim import RunConfig, load_scenario, run
from lola_sim.world.scenario import EDGE_MARGIN
from planners.errors import LolaSimError
from planners.robot import LEG_JOINT_NAMES, describe_robot

#: Approach: a 0.15 m first step, then 0.3 m steps on the ground.
APPROACH = (0.15, 0.3, 0.3, 0.3)


def sole_extent() -> tuple[float, float]:
    """How far the sole reaches behind and ahead of the sole point [m] (heel, toe tip), from the model."""
    robot = describe_robot()
    return robot.heel_length, robot.toe_axis_x + robot.toe_length


def shortest_tread() -> float:
    """The shortest tread [m] a sole fits on with the scenario loader's edge margin on both sides (and
    5 mm to spare: at exactly the margin, rounding decides)."""
    heel, toe = sole_extent()
    return heel + toe + 2.0 * EDGE_MARGIN + 0.005


def staircase_toml(risers: int, rise: float, tread: float, landing: float) -> str:
    """The scenario file: ``risers`` steps of ``rise`` [m] up to a ``landing`` [m], mirrored down; every
    foothold centres the sole on its tread (``tread`` >= :func:`shortest_tread`, ``landing`` >= ``tread``)."""
    heel, toe = sole_extent()
    margin = 0.5 * (tread + heel - toe)  # sole point behind the riser it crossed: the sole centred
    first_riser = sum(APPROACH) + tread - margin  # the first step up lands ``margin`` past it
    lines = [
        f'description = "{risers} risers of {100 * rise:g} cm up to a {landing:g} m landing and down again"',
        "",
        "[[terrain.stairs]]",
        'name = "stairs"',
        f"start = {first_riser:.4f}",
        f"n = {risers}",
        f"rise = {rise}",
        f"run = {tread}",
        f"top = {landing}",
        "down = true",
        "",
        "[walk]",
        'first_swing = "left"',
    ]

    def steps(length: float, repeat: int = 1) -> None:
        lines.extend(["", "[[walk.steps]]", *([f"repeat = {repeat}"] if repeat > 1 else [])])
        lines.append(f"length = {length:.4f}")

    steps(APPROACH[0])
    steps(APPROACH[1], len(APPROACH) - 1)
    steps(tread, risers)  # one tread per step, the last onto the landing
    # Along the landing: the first step down (one tread) starts from the landing's last foothold, so the
    # landing steps cover landing - tread, each at most a tread long.
    if landing > tread + 1e-9:
        across = math.ceil((landing - tread) / tread - 1e-9)
        steps((landing - tread) / across, across)
    steps(tread, risers)  # down, the last onto the ground
    steps(0.3, 2)
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--risers", type=int, default=3)
    parser.add_argument("--rise", type=float, default=0.06, help="m per riser")
    parser.add_argument("--tread", type=float, default=0.4, help="m per tread (one step)")
    parser.add_argument("--landing", type=float, default=0.8, help="m")
    parser.add_argument("--methods", nargs="+", default=["on", "off"])
    parser.add_argument("--out", type=Path, default=Path("out/examples"))
    args = parser.parse_args(argv)
    if args.tread < shortest_tread():
        parser.error(
            f"--tread {args.tread} m is shorter than a sole with its edge margins ({shortest_tread():.2f} m)"
        )
    if args.landing < args.tread:
        parser.error(f"--landing {args.landing} m must be at least one tread ({args.tread} m)")
    args.out.mkdir(parents=True, exist_ok=True)
    mm = {k: round(1000 * getattr(args, k)) for k in ("rise", "tread", "landing")}
    name = f"staircase_{args.risers}x{mm['rise']}mm_tread{mm['tread']}_top{mm['landing']}"
    path = args.out / f"{name}.toml"
    path.write_text(staircase_toml(args.risers, args.rise, args.tread, args.landing))
    try:
        scenario = load_scenario(path)  # checked like a shipped file: errors name the field
    except LolaSimError as exc:
        parser.error(str(exc))
    print(f"{path}: {scenario.description}, {len(scenario.steps)} steps")
    header = ("method", "outcome", "leg margin [deg]", "joint-velocity cost [rad^2/s]", "final error [mm]")
    print("| " + " | ".join(header) + " |")
    print("|" + " --- |" * len(header))
    completed = 0
    for method in args.methods:
        result = run(RunConfig(scenario, method, record_path=args.out / f"{path.stem}-{method}.rrd"))
        legs = {k: v for k, v in result.joint_limit_margin.items() if k in LEG_JOINT_NAMES}
        joint = min(legs, key=legs.get)
        print(
            f"| {method} | {result.outcome} | {math.degrees(legs[joint]):.1f} ({joint}) | "
            f"{result.joint_velocity_cost:.1f} | {1e3 * result.final_position_error:.1f} |"
        )
        completed += result.completed
    return 0 if completed == len(args.methods) else 1


if __name__ == "__main__":
    raise SystemExit(main())
