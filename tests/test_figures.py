"""Figures from a tiny synthetic run set: each file exists, and figures.md reports the numbers put in."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from synthetic_runs import write_run

from lola_sim.recording.reader import MissingSeries, read_recording
from lola_sim.simulation.planner_only import plan_walk
from lola_sim.studies.figures import BenchRuns, MissingRun, make_figures, velocity_rate
from lola_sim.world.scenario import load_scenario

AMPLITUDE = 0.1
"""Joint oscillation of the synthetic 'on' runs [rad]."""


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory, scene_model, robot):
    """platform_12_5, fast_walk and stairs_18 x {on, off}, one simulated second each."""
    out = tmp_path_factory.mktemp("bench")
    runs = out / "runs"
    runs.mkdir()
    specs = {
        ("platform_12_5", "on"): dict(knee_2d_offset=np.radians(5.0), z_max_excess=-0.01),
        ("platform_12_5", "off"): dict(z_max_excess=0.02, ankle_offset=-np.radians(3.0)),
        ("fast_walk", "on"): dict(velocity_amplitude=AMPLITUDE),
        ("fast_walk", "off"): dict(velocity_amplitude=2 * AMPLITUDE),
        ("stairs_18", "on"): dict(),
        ("stairs_18", "off"): dict(ankle_offset=-np.radians(60.0)),  # past the dorsiflexion limit
    }
    for (scenario, method), spec in specs.items():
        write_run(runs / f"{scenario}__{method}.rrd", scene_model, robot, **spec)
    return out


@pytest.fixture(scope="module")
def figures_md(bench_dir):
    paths = make_figures(bench_dir, dt_exp=False)
    return paths, (bench_dir / "figures" / "figures.md").read_text()


def row(md: str, file: str) -> str:
    lines = [line for line in md.splitlines() if line.startswith(f"| [{file}]")]
    assert len(lines) == 1, f"{file} not listed once in figures.md"
    return lines[0]


def test_every_listed_figure_is_a_nonempty_png(figures_md):
    paths, md = figures_md
    pngs = [p for p in paths if p.suffix == ".png"]
    assert len(pngs) == 7  # torso height x 3 scenarios, knee, ankle, velocity cost, stairs leg joints
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
        assert f"[{p.name}]" in md


def test_knee_figure_reports_the_2d_minus_3d_offset(figures_md):
    line = row(figures_md[1], "knee_2d_vs_3d_platform_12_5.png")
    assert "fig. 9" in line
    assert re.search(r"max abs\(2-D - 3-D\) = 5\.0 deg", line) and "(2-D - 3-D = +5.0 deg)" in line


def test_torso_figure_reports_each_methods_excess_over_z_max(figures_md):
    line = row(figures_md[1], "torso_height_platform_12_5.png")
    assert "fig. 10" in line
    assert "on: z_b 1.100..1.100 m, max z_b - z_max -1.0 cm" in line
    assert "off: z_b 1.100..1.100 m, max z_b - z_max +2.0 cm" in line


def test_ankle_figure_reports_the_smaller_margin_of_the_shifted_run(figures_md, robot):
    line = row(figures_md[1], "ankle_on_off_platform_12_5.png")
    margins = {
        m: float(v) for m, v in re.findall(r"left_ankle_pitch (on|off): min margin (-?[\d.]+) deg", line)
    }
    assert set(margins) == {"on", "off"}
    assert margins["on"] - margins["off"] == pytest.approx(3.0, abs=0.11)


def test_stairs_figure_reports_each_methods_smallest_sagittal_leg_margin(figures_md, scene_model, robot):
    line = row(figures_md[1], "leg_joints_stairs_18.png")
    pattern = r"(on|off): min margin (-?[\d.]+) deg \((\w+),"
    found = {m: (float(v), j) for m, v, j in re.findall(pattern, line)}
    assert set(found) == {"on", "off"}, line
    key = scene_model.key("stand").qpos
    names = [f"{side}_{j}" for side in ("left", "right") for j in ("hip_pitch", "knee", "ankle_pitch", "toe")]
    margins = {}
    for offset, method in ((0.0, "on"), (-np.radians(60.0), "off")):
        worst = {}
        for name in names:
            i = robot.joint_names.index(name)
            q = key[scene_model.joint(name).qposadr[0]] + (offset if name.endswith("ankle_pitch") else 0.0)
            worst[name] = min(q - robot.hardware_limits.lower[i], robot.hardware_limits.upper[i] - q)
        joint = min(worst, key=worst.get)
        margins[method] = (np.degrees(worst[joint]), joint)
    for method, (value, joint) in margins.items():
        assert found[method][0] == pytest.approx(value, abs=0.051)
        assert found[method][1] == joint
    assert found["off"][0] < 0.0 < found["on"][0]  # the shifted ankle is past its limit


def test_velocity_cost_figure_integrates_qdot_squared_of_all_joints(figures_md, robot):
    line = row(figures_md[1], "joint_velocity_cost_fast_walk.png")
    n = len(robot.joint_names)
    expected = {m: n * (2 * math.pi * a) ** 2 / 2 for m, a in (("on", AMPLITUDE), ("off", 2 * AMPLITUDE))}
    integral = re.search(r"integral on ([\d.]+), off ([\d.]+) rad\^2/s", line)
    assert integral, line
    assert float(integral.group(1)) == pytest.approx(expected["on"], abs=0.06)
    assert float(integral.group(2)) == pytest.approx(expected["off"], abs=0.06)
    assert "on -75.0 % against off" in line


def test_missing_runs_are_listed_as_not_made(figures_md):
    md = figures_md[1]
    assert "- torso height, podium: needs runs of podium" in md


def test_velocity_rate_matches_the_analytic_derivative(bench_dir, robot):
    t, rate = velocity_rate(read_recording(bench_dir / "runs" / "fast_walk__on.rrd"))
    expected = len(robot.joint_names) * (2 * math.pi * AMPLITUDE * np.cos(2 * math.pi * t)) ** 2
    assert t.size > 900
    np.testing.assert_allclose(rate, expected, atol=1e-3 * expected.max())


def test_only_restricts_the_runs_a_figure_may_use(bench_dir):
    runs = BenchRuns(bench_dir / "runs", only=[("fast_walk", "on")])
    assert runs.available() == [("fast_walk", "on")]
    with pytest.raises(MissingRun, match="platform_12_5 x on"):
        runs.get("platform_12_5", "on")


def test_a_missing_series_names_the_series_and_the_file(bench_dir):
    rec = read_recording(bench_dir / "runs" / "fast_walk__on.rrd")
    with pytest.raises(MissingSeries, match=r"torso_height/nope.*z_max"):
        rec.series("torso_height/nope")


def test_a_run_without_ticks_leaves_its_figures_not_made(tmp_path, scene_model, robot):
    import rerun as rr

    runs = tmp_path / "runs"
    runs.mkdir()
    write_run(runs / "fast_walk__off.rrd", scene_model, robot, velocity_amplitude=AMPLITUDE)
    empty = rr.RecordingStream("lola-sim-test", recording_id="empty")  # a run that failed at its first plan
    empty.save(runs / "fast_walk__on.rrd")
    empty.flush()
    empty.disconnect()
    paths = make_figures(tmp_path, dt_exp=False)
    md = (tmp_path / "figures" / "figures.md").read_text()
    assert "- joint-velocity cost: " in md and "fast_walk__on.rrd" in md
    assert "torso_height_fast_walk.png" not in md and [p.name for p in paths] == ["figures.md"]


def test_planner_only_walk_joins_its_cycles_and_covers_the_walk():
    walk = plan_walk(load_scenario("flat_walk"), "constant", max_steps=2)
    assert walk.failure is None and len(walk.patterns) >= 3
    for a, b in zip(walk.patterns, walk.patterns[1:], strict=False):
        assert b.t_start == pytest.approx(a.t_replan)
    t, z = walk.executed(lambda p, t: np.asarray(p.torso_point(t))[..., 2], dt=0.01)
    assert t[0] == 0.0 and t[-1] == pytest.approx(walk.t_final, abs=0.011)
    assert np.all(np.diff(t) > 0) and np.all(np.isfinite(z))


def test_dt_exp_figure_reports_the_height_difference(tmp_path):
    from lola_sim.studies.figures import dt_exp_figure

    figure = dt_exp_figure(tmp_path, "podium", max_steps=2)
    assert (tmp_path / figure.file).stat().st_size > 10_000
    match = re.search(r"max abs\(z_b difference\) ([\d.]+) mm", figure.numbers)
    assert match and float(match.group(1)) < 50.0
