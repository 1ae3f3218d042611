"""The push map: the bisection of the push force, the Markdown and figure writers, bad arguments, one run."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from lola_sim.studies.push_map import (
    Bracket,
    PushCell,
    PushSettings,
    Trial,
    bisect_push,
    main,
    push_map_figure,
    push_map_markdown,
)

SETTINGS = PushSettings("flat_walk", at=3.0, duration=0.1, high=400.0, trials=5)


def table(text: str) -> list[list[str]]:
    """The header and the rows of the first Markdown table of ``text`` (the separator dropped)."""
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in rows[:1] + rows[2:]]


def threshold(force_to_fall: float, outcome: str = "fell", fall_time: float | None = None):
    """A test double for a closed-loop trial: every force below ``force_to_fall`` [N] is survived, the others
    end with ``outcome`` at ``fall_time`` [s]."""
    tried: list[float] = []

    def trial(force: float) -> Trial:
        tried.append(force)
        survived = force < force_to_fall
        return Trial(force, "completed" if survived else outcome, None if survived else fall_time)

    return trial, tried


@pytest.mark.parametrize("trials", [1, 3, 5, 8])
@pytest.mark.parametrize("force_to_fall", [123.0, 0.5, 399.0, *np.random.default_rng(0).uniform(1, 399, 4)])
def test_bisection_brackets_the_threshold_within_high_over_two_to_the_trials(force_to_fall, trials):
    trial, tried = threshold(force_to_fall)
    bracket = bisect_push(trial, 400.0, trials)
    assert tried[:2] == [0.0, 400.0] and len(tried) == trials + 2
    assert bracket.survived < force_to_fall <= bracket.fell
    assert bracket.fell - bracket.survived == pytest.approx(400.0 / 2**trials)
    assert [t.force for t in bracket.trials] == tried


def test_the_123_n_threshold_is_bracketed_by_the_halvings_of_400_n():
    trial, tried = threshold(123.0)
    bracket = bisect_push(trial, 400.0, 5)
    assert tried == [0.0, 400.0, 200.0, 100.0, 150.0, 125.0, 112.5]
    assert (bracket.survived, bracket.fell) == (112.5, 125.0)
    assert bracket.text(0.1) == "survived 112.5 N (11.25 N s), fell at 125.0 N"


def test_a_walk_that_falls_unpushed_stops_after_the_first_trial():
    trial, tried = threshold(0.0)
    bracket = bisect_push(trial, 400.0, 5)
    assert tried == [0.0] and bracket.survived is None and bracket.fell == 0.0
    assert bracket.text(0.1) == "falls unpushed"


def test_a_walk_that_survives_high_stops_after_the_second_trial():
    trial, tried = threshold(1e9)
    bracket = bisect_push(trial, 400.0, 5)
    assert tried == [0.0, 400.0] and bracket.survived == 400.0 and bracket.fell is None
    assert bracket.text(0.1) == ">= 400.0 N (40.00 N s)"


def test_a_failure_that_is_no_fall_is_named_in_the_cell():
    trial, _ = threshold(123.0, outcome="plan_failed")
    assert bisect_push(trial, 400.0, 2).text(0.1) == "survived 100.0 N (10.00 N s), plan failed at 200.0 N"
    assert bisect_push(threshold(0.0, outcome="error")[0], 400.0, 2).text(0.1) == "error unpushed"


def test_the_bisection_starts_from_low_when_given():
    trial, tried = threshold(123.0)
    bracket = bisect_push(trial, 300.0, 2, low=100.0)
    assert tried == [100.0, 300.0, 200.0, 150.0] and (bracket.survived, bracket.fell) == (100.0, 150.0)


def cell(method: str, direction: str, force_to_fall: float, trials: int = 3) -> PushCell:
    """A hand-made cell (fall times 1 s after the push) for the writers."""
    bracket = bisect_push(threshold(force_to_fall, fall_time=4.1)[0], 400.0, trials)
    return PushCell(method, direction, bracket, wall_time=12.0)


@pytest.fixture
def hand_made_cells() -> list[PushCell]:
    return [
        cell("on", "forward", 260.0),
        cell("on", "left", 1e9),
        cell("constant", "forward", 0.0),
        cell("constant", "left", 90.0),
        PushCell("nishiwaki", "forward", Bracket(()), error="BrokenProcessPool: a worker died"),
        cell("nishiwaki", "left", 90.0),
    ]


def test_markdown_has_a_row_per_method_a_column_per_direction_and_every_trial(hand_made_cells):
    text = push_map_markdown(
        hand_made_cells,
        SETTINGS,
        command="python -m lola_sim.studies.push_map",
        date="2026-01-01",
        wall_time=3,
    )
    assert "- date: 2026-01-01" in text and "- command: `python -m lola_sim.studies.push_map`" in text
    assert "to the scenario's end" in text and "F2 - F = 12.5 N" in text and "5 halvings" in text
    assert table(text) == [
        ["method", "forward", "left"],
        ["on", "survived 250.0 N (25.00 N s), fell at 300.0 N", ">= 400.0 N (40.00 N s)"],
        ["constant", "falls unpushed", "survived 50.0 N (5.00 N s), fell at 100.0 N"],
        [
            "nishiwaki",
            "error: BrokenProcessPool: a worker died",
            "survived 50.0 N (5.00 N s), fell at 100.0 N",
        ],
    ]
    trials = [line for line in text.splitlines() if line.startswith("- on x forward")]
    assert trials == [
        "- on x forward (12 s): 0.0 N completed; 400.0 N fell at 4.10 s; 200.0 N completed; "
        "300.0 N fell at 4.10 s; 250.0 N completed"
    ]
    assert "- constant x forward (12 s): 0.0 N fell at 4.10 s" in text
    cut = PushSettings("flat_walk", 3.0, 0.1, 400.0, 5, max_sim_time=6.1)
    assert "stopped at t = 6.1 s" in push_map_markdown(hand_made_cells, cut, command="", date="", wall_time=0)


def test_figure_bars_are_as_high_as_the_largest_force_survived(tmp_path):
    cells = [cell("on", "forward", 310.0, trials=2), cell("off", "forward", 110.0, trials=2)]
    assert [c.bracket.survived for c in cells] == [300.0, 100.0]
    path = push_map_figure(cells, SETTINGS, tmp_path / "map.png")
    pixels = mpimg.imread(path)[..., :3].reshape(-1, 3)
    on, off = (np.count_nonzero(np.all(np.abs(pixels - to_rgb(c)) < 0.02, axis=1)) for c in ("C0", "C1"))
    assert off > 1000 and on / off == pytest.approx(3.0, rel=0.15)  # bars of equal width, legend patches


@pytest.mark.parametrize(
    ("args", "named", "allowed"),
    [
        (["--methods", "on", "upright"], "--methods", "one of constant, nishiwaki, off, on"),
        (["--directions", "up"], "--directions", "one of backward, forward, left, right"),
        (["--at", "-1"], "--at", "a number >= 0 s"),
        (["--duration", "0"], "--duration", "a positive number of seconds"),
        (["--high", "nan"], "--high", "a positive number of newtons"),
        (["--high", "inf"], "--high", "a positive number of newtons"),
        (["--trials", "0"], "--trials", "a positive integer"),
        (["--jobs", "two"], "--jobs", "a positive integer"),
        (["--max-sim-time", "3.05"], "--max-sim-time", "a time after the push's end 3.1 s"),
        (["--scenario", "nowhere"], "--scenario", "available: fast_walk, flat_walk"),
    ],
)
def test_bad_arguments_exit_2_naming_the_option_and_what_is_allowed(args, named, allowed, tmp_path, capsys):
    assert main([*args, "--out", str(tmp_path / "map")]) == 2
    err = capsys.readouterr().err
    assert f"argument {named}" in err and allowed in err
    assert not (tmp_path / "map").exists()


@pytest.mark.slow
def test_one_real_bisection_writes_the_map_and_counts_a_cut_run_as_survived(tmp_path, capsys):
    out = tmp_path / "map"
    args = ["--methods", "on", "--directions", "backward", "--trials", "1", "--max-sim-time", "4.5"]
    assert main([*args, "--jobs", "1", "--out", str(out)]) == 0
    text = (out / "push_map.md").read_text()
    # 400 N fells "on" at 4.16 s (4.19 s before the stabilizer's CoP region followed the toe and the knee
    # floor, DESIGN_NOTES "Stairs: the knee trap ..."); 200 N fells it only after the cut at 4.5 s: survived.
    assert table(text) == [["method", "backward"], ["on", "survived 200.0 N (20.00 N s), fell at 400.0 N"]]
    assert "0.0 N completed; 400.0 N fell at 4.16 s; 200.0 N completed" in text
    assert (out / "push_map.png").stat().st_size > 10_000
    assert capsys.readouterr().out.startswith("# lola-sim push map")
