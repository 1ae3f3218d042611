"""The terrain variation generator (lola_sim.studies.variations): every file loads, the sets have their sizes,
and the generator's default cases are the shipped files they were modelled on."""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.cli import main as cli_main
from lola_sim.studies import variations as var
from lola_sim.world.scenario import load_scenario


def _feet(scenario) -> list[tuple[float, float]]:
    return [(round(c.length, 6), c.duration) for c in scenario.steps]


def test_every_file_loads(tmp_path):
    paths = var.write_variations(tmp_path)  # each text checked by the loader, swings included
    assert len(paths) == 48 + 8 + 12
    assert sorted(p.name for p in tmp_path.glob("*.toml")) == sorted(p.name for p in paths)
    for path in paths:
        scenario = load_scenario(path, check_swings=False)  # the file on disk (its swings checked above)
        assert scenario.name == path.stem
        assert scenario.description.startswith("Variation: ")


def test_sets_and_overhang_fields():
    names = {s: [v.name for v in var.variations([s])] for s in var.SETS}
    assert [len(names[s]) for s in var.SETS] == [48, 8, 12, 9, 20, 18, 16, 24, 28]
    every = [n for s in var.SETS for n in names[s]]
    assert len(every) == len(set(every))  # unique across the sets (one bench folder holds them all)
    short = var.staircase_text(0.15, 3, 0.28, 0.8)
    assert "overhang = 0.02" in short
    assert "overhang" not in var.staircase_text(0.15, 3, 0.31, 0.8)
    assert "overhang = 0.05" in var.staircase_text(0.1, 3, 0.30, 1.0, hang=0.04, overhang=0.05)
    assert "overhang = 0.02" in var.staircase_text(0.15, 3, 0.26, 0.8)  # what the sole reaches over
    assert "overhang = 0.03" in var.staircase_text(0.15, 3, 0.25, 0.8)
    with pytest.raises(ValueError, match=r"0\.21 m tread is shorter than the robot can stand on"):
        var.staircase_text(0.15, 3, 0.21, 0.8)
    with pytest.raises(ValueError, match="unknown variation set"):
        list(var.variations(["ramps"]))


@pytest.mark.parametrize(
    ("text", "shipped"),
    [
        (lambda: var.staircase_text(0.15, 3, 0.34, 0.8), "stairs_15"),
        (lambda: var.staircase_text(0.18, 5, 0.31, 1.0), "stairs_18"),
        (lambda: var.platform_text(0.20, 0.35, 0.8), "platform_20"),
    ],
)
def test_default_cases_are_the_shipped_files(tmp_path, text, shipped):
    path = tmp_path / "v.toml"
    path.write_text(text())
    generated, ship = load_scenario(path), load_scenario(shipped)
    assert _feet(generated) == _feet(ship)
    assert generated.terrain == ship.terrain


def test_command_line(tmp_path, capsys):
    assert cli_main(["variations", "--out", str(tmp_path), "--sets", "platforms"]) == 0
    assert len(list(tmp_path.glob("platform_*.toml"))) == 12
    assert "lola-sim bench --scenarios" in capsys.readouterr().out
    assert cli_main(["variations", "--sets", "ramps"]) == 2


NEW_SETS = ("step_times", "rises", "long", "high_steps", "stones")


def test_new_sets_load(tmp_path):
    paths = var.write_variations(tmp_path, NEW_SETS)  # each text checked by the loader, swings included
    assert len(paths) == 9 + 20 + 18 + 16 + 24
    assert len({p.name for p in paths}) == len(paths)
    for path in paths:
        assert load_scenario(path, check_swings=False).name == path.stem


def _stairs(scenario):
    return sorted({b.height for b in scenario.terrain.boxes})


@pytest.mark.parametrize("kind", ["step_times", "rises", "long"])
def test_stairs_names_say_the_parameters(tmp_path, kind):
    """``stairs[_up]_{n}x{rise mm}mm_tread{run mm}_{step time ms}ms``: the treads, rise, run, step time and
    (``_up``) no way down are what the loaded scenario holds."""
    for v in var.variations([kind]):
        path = tmp_path / f"{v.name}.toml"
        path.write_text(v.text)
        sc = load_scenario(path, check_swings=False)
        head, tread, ms = v.name.split("_")[-3:]
        n, rise = head.split("x")
        n, rise = int(n), int(rise.removesuffix("mm")) / 1000.0
        run, t = int(tread.removeprefix("tread")) / 1000.0, int(ms.removesuffix("ms")) / 1000.0
        assert all(c.duration == pytest.approx(t) for c in sc.steps)
        assert _stairs(sc) == pytest.approx([rise * (i + 1) for i in range(n)])
        up_only = "_up_" in v.name
        assert len(sc.terrain.boxes) == (n if up_only else 2 * n - 1)
        lengths = [c.length for c in sc.steps]
        assert lengths.count(pytest.approx(run)) >= (n - 1 if up_only else 2 * n - 2)
        end = sc.terrain.height_at(sum(lengths), 0.09)
        assert end == pytest.approx(rise * n if up_only else 0.0)


@pytest.mark.parametrize("up", [True, False])
def test_high_steps(up):
    """One step of the name's rise: up onto a platform the walk ends on, or down from one it starts on."""
    for v in var.variations(["high_steps"]):
        if v.name.startswith("step_up_") != up:
            continue
        rise = int(v.name.split("_")[2].removesuffix("mm")) / 1000.0
        sc = var.scenario_from_text(v.text, f"{v.name}.toml")
        (box,) = sc.terrain.boxes
        assert box.height == pytest.approx(rise)
        start_z = sc.terrain.height_at(0.0, 0.09)
        end_z = sc.terrain.height_at(sum(c.length for c in sc.steps), 0.09)
        assert (start_z, end_z) == pytest.approx((0.0, rise) if up else (rise, 0.0))
        assert all(c.duration == pytest.approx(int(v.name.split("_")[-1][:-2]) / 1000.0) for c in sc.steps)


def test_stones_heights_and_gaps():
    """``stones_{heights cm}cm_gap{gap mm}mm_{ms}ms``: one stone per step, at the heights and gaps named."""
    for v in var.variations(["stones"]):
        _, cm, gap, _ = v.name.split("_")
        heights = [int(h) / 100.0 for h in cm.removesuffix("cm").split("-")]
        gap = int(gap.removeprefix("gap").removesuffix("mm")) / 1000.0
        sc = var.scenario_from_text(v.text, f"{v.name}.toml")
        boxes = sorted(sc.terrain.boxes, key=lambda b: b.center_xy[0])
        assert [b.height for b in boxes] == pytest.approx([h for h in heights if h > 0.0])
        x = var.STONE_FIRST  # the left sole point after the first step; then one stone per step
        step = var.STONE_LENGTH + gap
        assert [c.length for c in sc.steps[1 : len(heights) + 1]] == pytest.approx([step] * len(heights))
        for i, h in enumerate(heights):
            assert sc.terrain.height_at(x + (i + 1) * step + 0.07, 0.09) == pytest.approx(h)
        centres = [b.center_xy[0] for b in boxes]
        idx = [i for i, h in enumerate(heights) if h > 0.0]
        for k in range(len(idx) - 1):
            assert centres[k + 1] - centres[k] == pytest.approx((idx[k + 1] - idx[k]) * step)
        if idx[1] == idx[0] + 1:
            assert boxes[1].center_xy[0] - boxes[0].center_xy[0] - var.STONE_LENGTH == pytest.approx(gap)


def test_new_sets_from_the_command_line(tmp_path):
    assert cli_main(["variations", "--out", str(tmp_path), "--sets", "all"]) == 0
    assert len(list(tmp_path.glob("*.toml"))) == 68 + 87 + 28


def test_building_set_loads(tmp_path):
    paths = var.write_variations(tmp_path, ["building"])  # each text checked by the loader, swings included
    assert len(paths) == 24 + 4


@pytest.mark.parametrize("way", ["", "up", "down"])
def test_building_names_say_the_parameters(way):
    """``stairs[_up|_down]_{n}x{rise mm}mm_tread{run mm}_{ms}ms``: short treads up and down, the storey up
    only (ending on its top landing) or down only (starting on it), one tread per step (the loader has
    checked every foothold's 2 cm at the riser)."""
    for v in var.variations(["building"]):
        parts = v.name.split("_")
        if (parts[1] if parts[1] in ("up", "down") else "") != way:
            continue
        n, rise = parts[-3].split("x")
        n, rise = int(n), int(rise.removesuffix("mm")) / 1000.0
        run, t = int(parts[-2].removeprefix("tread")) / 1000.0, int(parts[-1].removesuffix("ms")) / 1000.0
        sc = var.scenario_from_text(v.text, f"{v.name}.toml")
        assert all(c.duration == pytest.approx(t) for c in sc.steps)
        assert max(b.height for b in sc.terrain.boxes) == pytest.approx(n * rise)
        assert all(b.overhang == pytest.approx(0.02) for b in sc.terrain.boxes)
        assert sorted(b.size_xy[0] for b in sc.terrain.boxes)[0] == pytest.approx(run)
        x, z = 0.0, []  # the left sole point and the terrain under each foothold
        for c in sc.steps:
            x += c.length
            z.append(sc.terrain.height_at(x, 0.09))
        start, end = sc.terrain.height_at(0.0, 0.09), z[-1]
        climbs = np.diff([start, *z])
        assert climbs.max() <= rise + 1e-9 and climbs.min() >= -rise - 1e-9
        if way == "down":
            assert (start, end) == pytest.approx((n * rise, 0.0))
            assert np.count_nonzero(np.abs(climbs + rise) < 1e-9) == n  # one tread per step down
        else:
            assert start == 0.0 and end == pytest.approx(n * rise if way == "up" else 0.0)
            assert np.count_nonzero(np.abs(climbs - rise) < 1e-9) == n
