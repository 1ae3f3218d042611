"""The terrain variation generator (lola_sim.studies.variations): every file loads, the sets have their sizes,
and the generator's default cases are the shipped files they were modelled on."""

from __future__ import annotations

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
    assert [len(names[s]) for s in var.SETS] == [48, 8, 12]
    short = var.staircase_text(0.15, 3, 0.28, 0.8)
    assert "overhang = 0.02" in short
    assert "overhang" not in var.staircase_text(0.15, 3, 0.31, 0.8)
    assert "overhang = 0.05" in var.staircase_text(0.1, 3, 0.30, 1.0, hang=0.04, overhang=0.05)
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
