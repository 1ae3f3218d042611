"""The paper's figures (9-11, 14-17) regenerated from a bench folder's recordings, with the numbers they show.

Every figure reads its time series from the runs' .rrd files (:class:`BenchRuns`), except
fig. 15, which is planner-only (:mod:`lola_sim.simulation.planner_only`). A figure whose run is missing from
the bench is listed in ``figures.md`` as not made, with the run it needs. Joint angles are always drawn
against their hardware limits (solid) and software limits (dashed).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO, cast

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt
import numpy as np

from lola_sim.defaults import DEFAULT_METHODS
from lola_sim.recording.reader import MissingSeries, Recording, read_recording
from planners.errors import LolaSimError

# ---- A bench folder's runs (scenario x method): their recordings and result files, read on first use.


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
        found = (cast(tuple[str, str], tuple(p.stem.split("__", 1))) for p in self.runs_dir.glob("*__*.rrd"))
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
    from lola_sim.result import RunResult

    out = {}
    for path in sorted(runs_dir.glob(f"{scenario}__*.json")):
        result = RunResult.from_json(path)
        if result.config.get("robot", "lola") == "lola":  # the figures are Lola's (another robot: __<robot>)
            out[result.method] = result.joint_velocity_cost
    return out


# ---- The figures.

#: Method colours, the same in every figure.
COLORS = {"on": "tab:green", "off": "tab:blue", "constant": "tab:gray", "nishiwaki": "tab:purple"}
TORSO_FIGURES = {
    "platform_12_5": "fig. 10",
    "podium": "fig. 14",
    "fast_walk": "fig. 16",
    "stairs_18": "beyond",
}
"""Scenarios whose torso height is drawn -> the paper's figure it redraws ("beyond": not in the paper)."""
STAIRS_SCENARIO = "stairs_18"
"""The building stairs whose leg joints are drawn against their limits (issue 11)."""
STAIRS_JOINTS = ("hip_pitch", "knee", "ankle_pitch", "toe")
DT_EXP = (0.012, 0.0015)
"""2-D model integration steps compared in fig. 15 [s] (paper: 8 x 1.5 ms against 1.5 ms)."""


@dataclass(frozen=True)
class Figure:
    """One figure file and what it reports."""

    file: str
    """File name in the figures folder."""
    paper: str
    """The paper's figure it redraws, e.g. "fig. 10"."""
    title: str
    numbers: str
    """The numbers the figure shows, one Markdown line."""


def _limits(ax, rec: Recording, joint: str, label: bool = True) -> None:
    for series, style in (("lower", "-"), ("upper", "-"), ("soft_lower", "--"), ("soft_upper", "--")):
        if rec.has(f"joints/{joint}/{series}"):
            value = np.degrees(rec.series(f"joints/{joint}/{series}")[1][0])
            name = ("hardware limit" if style == "-" else "software limit") if label else None
            ax.axhline(value, color="tab:red", ls=style, lw=1.0, label=name if "lower" in series else None)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def torso_height_figure(runs: BenchRuns, scenario: str, out: Path) -> Figure:
    """z_b of every method on ``scenario`` with z_min / z_max of the 2-D model (paper figs. 10, 14, 16)."""
    methods = runs.methods(scenario)
    if not methods:
        raise MissingRun(f"needs runs of {scenario}")
    fig, ax = plt.subplots(figsize=(9, 4))
    bounded = [
        m for m in ("on", *methods) if m in methods and runs.get(scenario, m).has("torso_height/z_max")
    ]
    numbers = []
    if bounded:
        ref = runs.get(scenario, bounded[0])
        t_b, z_max = ref.series("torso_height/z_max")
        _, z_min = ref.series("torso_height/z_min")
        top = max(z_max.max(), z_min.max()) + 0.05
        ax.fill_between(t_b, z_max, top, color="0.85", label=f"above z_max ('{bounded[0]}' run)")
        ax.fill_between(t_b, z_min.min() - 0.05, z_min, color="0.93", label="below z_min")
    for m in methods:
        rec = runs.get(scenario, m)
        t, z = rec.series("torso_height/planned")
        ax.plot(t, z, color=COLORS.get(m), lw=1.6, label=f"z_b planned, {m}")
        text = f"{m}: z_b {z.min():.3f}..{z.max():.3f} m"
        if rec.has("torso_height/z_max"):
            tb, zmax = rec.series("torso_height/z_max")
            above = z - np.interp(t, tb, zmax)
            text += f", max z_b - z_max {100 * above.max():+.1f} cm"
        numbers.append(text)
    ax.set(xlabel="t [s]", ylabel="torso height z_b [m]", title=f"{scenario}: torso height")
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    file = f"torso_height_{scenario}.png"
    _save(fig, out / file)
    return Figure(file, TORSO_FIGURES.get(scenario, ""), f"torso height, {scenario}", "; ".join(numbers))


def _lola():
    """Lola's description: the figures are drawn from a bench's Lola runs (another robot's rows carry
    ``__<robot>`` in their names and are left out)."""
    from planners.robots import describe

    return describe("lola")


def knee_model_figure(runs: BenchRuns, out: Path, scenario: str = "platform_12_5") -> Figure:
    """Left knee of the 2-D model against the 3-D model and the measured angle, method ``on`` (fig. 9)."""
    rec = runs.get(scenario, "on")
    joint = _lola().leg_joint("left", "knee")
    t2, q2 = rec.series(f"joints/{joint}/planned_2d")
    t3, q3 = rec.series(f"joints/{joint}/planned")
    tm, qm = rec.series(f"joints/{joint}/measured")
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t2, np.degrees(q2), color="tab:green", label="2-D model")
    ax.plot(t3, np.degrees(q3), color="tab:orange", label="3-D model (joint target)")
    ax.plot(tm, np.degrees(qm), color="tab:blue", lw=0.8, label="measured")
    _limits(ax, rec, joint)
    diff = np.degrees(q2 - np.interp(t2, t3, q3))
    k = int(np.argmax(np.abs(diff)))
    ax.set(xlabel="t [s]", ylabel=f"{joint} [deg]", title=f"{scenario}, on: knee, 2-D against 3-D model")
    ax.legend(fontsize=7)
    file = f"knee_2d_vs_3d_{scenario}.png"
    _save(fig, out / file)
    numbers = (
        f"max abs(2-D - 3-D) = {abs(diff[k]):.1f} deg at t = {t2[k]:.2f} s (2-D - 3-D = {diff[k]:+.1f} deg); "
        f"rms {np.sqrt(np.mean(diff**2)):.1f} deg"
    )
    return Figure(file, "fig. 9", f"left knee, 2-D vs 3-D model, {scenario}", numbers)


def ankle_figure(runs: BenchRuns, out: Path, scenario: str = "platform_12_5") -> Figure:
    """Ankle pitch of both legs, ``on`` against ``off``, with the limits (fig. 11)."""
    recs = {m: runs.get(scenario, m) for m in ("on", "off")}
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    numbers = []
    for ax, side in zip(axes, ("left", "right"), strict=True):
        joint = _lola().leg_joint(side, "ankle_pitch")
        for m, rec in recs.items():
            t, q = rec.series(f"joints/{joint}/measured")
            ax.plot(t, np.degrees(q), color=COLORS[m], label=m)
            low, up = (rec.series(f"joints/{joint}/{s}")[1][0] for s in ("lower", "upper"))
            margin = np.minimum(q - low, up - q)
            k = int(np.argmin(margin))
            numbers.append(f"{joint} {m}: min margin {np.degrees(margin[k]):.1f} deg at t = {t[k]:.2f} s")
        _limits(ax, recs["on"], joint, label=side == "left")
        ax.set(ylabel=f"{joint} [deg]")
        ax.legend(fontsize=7, loc="lower left")
    axes[0].set_title(f"{scenario}: ankle pitch, on against off")
    axes[-1].set(xlabel="t [s]")
    file = f"ankle_on_off_{scenario}.png"
    _save(fig, out / file)
    return Figure(file, "fig. 11", f"ankle pitch, on vs off, {scenario}", "; ".join(numbers))


def stairs_joints_figure(runs: BenchRuns, out: Path, scenario: str = STAIRS_SCENARIO) -> Figure:
    """The sagittal leg joints of every method on ``scenario`` (measured) against their hardware and
    software limits: where on the stairs each method runs out of range (beyond the paper's figures)."""
    methods = runs.methods(scenario)
    if not methods:
        raise MissingRun(f"needs runs of {scenario}")
    recs = {m: runs.get(scenario, m) for m in methods}
    fig, axes = plt.subplots(len(STAIRS_JOINTS), 2, figsize=(11, 2.2 * len(STAIRS_JOINTS)), sharex=True)
    worst: dict[str, tuple[float, str, float]] = {}
    for row, name in enumerate(STAIRS_JOINTS):
        for col, side in enumerate(("left", "right")):
            ax, joint = axes[row, col], _lola().leg_joint(side, name)
            for m, rec in recs.items():
                t, q = rec.series(f"joints/{joint}/measured")
                ax.plot(t, np.degrees(q), color=COLORS.get(m), lw=1.0, label=m)
                low, up = (rec.series(f"joints/{joint}/{s}")[1][0] for s in ("lower", "upper"))
                margin = np.minimum(q - low, up - q)
                k = int(np.argmin(margin))
                if m not in worst or margin[k] < worst[m][0]:
                    worst[m] = (float(margin[k]), joint, float(t[k]))
            _limits(ax, recs[methods[0]], joint, label=row == 0 and col == 0)
            ax.set_ylabel(f"{joint} [deg]", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="lower left", ncol=3)
    axes[-1, 0].set(xlabel="t [s]")
    axes[-1, 1].set(xlabel="t [s]")
    fig.suptitle(f"{scenario}: sagittal leg joints against their limits (measured)")
    file = f"leg_joints_{scenario}.png"
    _save(fig, out / file)
    numbers = "; ".join(
        f"{m}: min margin {np.degrees(v):.1f} deg ({joint}, t = {t:.2f} s)"
        for m, (v, joint, t) in worst.items()
    )
    return Figure(file, "beyond", f"leg joints against limits, {scenario}", numbers)


def velocity_rate(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], q_dot^T q_dot [rad^2/s^2]) of all joints, from the measured angles by finite differences."""
    joints = sorted(
        {e.split("/")[1] for e in rec.scalars if e.startswith("joints/") and e.endswith("/measured")}
    )
    if not joints:
        raise MissingRun(f"{rec.path}: no measured joint angles")
    t = rec.series(f"joints/{joints[0]}/measured")[0]
    q = np.stack([rec.series(f"joints/{j}/measured")[1] for j in joints], axis=1)
    if t.size < 2:
        raise MissingRun(f"{rec.path}: fewer than two ticks of joint angles")
    q_dot = np.diff(q, axis=0) / np.diff(t)[:, None]
    return 0.5 * (t[1:] + t[:-1]), np.sum(q_dot**2, axis=1)


def velocity_cost_figure(
    runs: BenchRuns, out: Path, scenario: str = "fast_walk", results: Mapping | None = None
) -> Figure:
    """Joint-velocity cost rate and its integral over time, ``on`` against ``off`` (fig. 17)."""
    fig, (ax, ax_int) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    totals = {}
    for m in ("on", "off"):
        t, rate = velocity_rate(runs.get(scenario, m))
        window = max(1, round(0.05 / np.median(np.diff(t))))
        smooth = np.convolve(rate, np.ones(window) / window, mode="same")
        ax.plot(t, smooth, color=COLORS[m], lw=1.0, label=m)
        cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
        ax_int.plot(t, cumulative, color=COLORS[m], label=m)
        totals[m] = cumulative[-1]
    ax.set(
        ylabel="q_dot^T q_dot [rad^2/s^2]", title=f"{scenario}: joint-velocity cost, all joints (50 ms mean)"
    )
    ax_int.set(xlabel="t [s]", ylabel="integral [rad^2/s]")
    ax.legend(fontsize=7)
    file = f"joint_velocity_cost_{scenario}.png"
    _save(fig, out / file)
    change = 100.0 * (totals["on"] / totals["off"] - 1.0) if totals["off"] > 0 else math.nan
    numbers = (
        f"integral on {totals['on']:.1f}, off {totals['off']:.1f} rad^2/s (on {change:+.1f} % against off)"
    )
    if results:
        numbers += "; result files: " + ", ".join(
            f"{m} {results[m]:.1f}" for m in ("on", "off") if m in results
        )
    return Figure(file, "fig. 17", f"joint-velocity cost, on vs off, {scenario}", numbers)


def dt_exp_figure(out: Path, scenario: str = "podium", max_steps: int | None = None) -> Figure:
    """z_b of ``on`` planned with dt_exp = 12 ms and 1.5 ms, planner only (fig. 15)."""
    from lola_sim.simulation.planner_only import plan_walk
    from lola_sim.world.scenario import load_scenario

    sc = load_scenario(scenario)
    walks = {dt: plan_walk(sc, "on", {"dt": dt}, max_steps=max_steps) for dt in DT_EXP}
    fig, (ax, ax_diff) = plt.subplots(2, 1, figsize=(9, 5), sharex=True, height_ratios=[3, 1])
    series = {}
    for dt, walk in walks.items():
        t, z = walk.executed(lambda p, t: np.asarray(p.torso_point(t))[..., 2])
        series[dt] = (t, z)
        ax.plot(t, z, lw=1.4, ls="-" if dt == DT_EXP[0] else "--", label=f"dt_exp = {1e3 * dt:g} ms")
    (ta, za), (tb, zb) = series[DT_EXP[0]], series[DT_EXP[1]]
    n = min(len(ta), len(tb))
    diff = za[:n] - zb[:n]
    ax_diff.plot(ta[:n], 1e3 * diff, color="k", lw=1.0)
    ax.set(ylabel="z_b [m]", title=f"{scenario}, on: 2-D model step dt_exp")
    ax_diff.set(xlabel="t [s]", ylabel="difference [mm]")
    ax.legend(fontsize=7)
    file = f"dt_exp_{scenario}.png"
    _save(fig, out / file)
    k = int(np.argmax(np.abs(diff)))
    times = ", ".join(
        f"{1e3 * dt:g} ms: median {1e3 * np.median(w.torso_time):.1f} ms" for dt, w in walks.items()
    )
    numbers = (
        f"max abs(z_b difference) {1e3 * abs(diff[k]):.1f} mm at t = {ta[k]:.2f} s over the common "
        f"{ta[n - 1]:.2f} s; torso opt. {times}"
    )
    failures = [f"dt_exp {1e3 * dt:g} ms: {w.failure}" for dt, w in walks.items() if w.failure]
    if failures:
        numbers += "; planning stopped early: " + "; ".join(failures)
    return Figure(file, "fig. 15", f"dt_exp 12 ms vs 1.5 ms, {scenario}", numbers)


def make_figures(
    bench_dir: str | Path,
    dt_exp: bool | None = None,
    only: Iterable[tuple[str, str]] | None = None,
    progress: TextIO | None = None,
) -> list[Path]:
    """Draw every figure the bench folder has the runs for into ``bench_dir/figures`` with ``figures.md``.

    Args:
        bench_dir: a ``lola-sim bench`` output folder (``runs/`` inside).
        dt_exp: make the planner-only fig. 15; ``None``: when the bench ran ``podium``.
        only: use only these (scenario, method) runs; ``None``: every run in ``runs/``.
        progress: a line per figure as it is made (``None``: quiet).

    Returns:
        The files written (PNGs, then ``figures.md``).
    """
    bench_dir = Path(bench_dir)
    only = None if only is None else set(only)
    out = bench_dir / "figures"
    out.mkdir(parents=True, exist_ok=True)
    runs = BenchRuns(bench_dir / "runs", only)
    results = {
        m: c
        for m, c in result_velocity_costs(bench_dir / "runs", "fast_walk").items()
        if only is None or ("fast_walk", m) in only
    }
    makers: list[tuple[str, Callable[[], Figure]]] = [
        *[(f"torso height, {s}", lambda s=s: torso_height_figure(runs, s, out)) for s in TORSO_FIGURES],
        ("knee, 2-D vs 3-D", lambda: knee_model_figure(runs, out)),
        ("ankle, on vs off", lambda: ankle_figure(runs, out)),
        ("leg joints on the stairs", lambda: stairs_joints_figure(runs, out)),
        ("joint-velocity cost", lambda: velocity_cost_figure(runs, out, results=results)),
    ]
    if dt_exp if dt_exp is not None else any(s == "podium" for s, _ in runs.available()):
        makers.append(("dt_exp", lambda: dt_exp_figure(out)))
    figures, skipped = [], []
    for k, (name, make) in enumerate(makers, start=1):
        t0 = time.perf_counter()
        try:
            figures.append(make())
            done = f"{figures[-1].file}"
        except (MissingRun, MissingSeries) as exc:  # listed in figures.md as not made, with the reason
            skipped.append(f"{name}: {exc}")
            done = "not made (runs missing)"
        if progress is not None:
            elapsed = time.perf_counter() - t0
            print(f"figures: {k}/{len(makers)} {name}: {done} ({elapsed:.1f} s)", file=progress, flush=True)
    lines = ["# Figures", "", "| file | paper | shows | numbers |", "| --- | --- | --- | --- |"]
    lines += [f"| [{f.file}]({f.file}) | {f.paper} | {f.title} | {_cell(f.numbers)} |" for f in figures]
    if skipped:
        lines += ["", "Not made (the bench did not run what they need):", ""] + [f"- {s}" for s in skipped]
    (out / "figures.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [out / f.file for f in figures] + [out / "figures.md"]


def _cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")
