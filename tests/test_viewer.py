"""lola-sim view: without a display it exits 2 and says what to use instead; the live loop it drives."""

from __future__ import annotations

import pytest

from lola_sim import cli
from lola_sim.scenario import load_scenario
from lola_sim.viewer import NO_DISPLAY_MESSAGE, NoDisplay, has_display, view, walk_live
from planners.errors import UnknownMethod


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_view_without_a_display_exits_2_and_suggests_render_and_rerun(no_display, capsys):
    assert cli.main(["view", "flat_walk"]) == 2
    err = capsys.readouterr().err
    assert NO_DISPLAY_MESSAGE in err
    assert "DISPLAY" in err and "lola-sim render" in err and "--record" in err


def test_view_raises_no_display_before_building_anything(no_display):
    assert not has_display()
    with pytest.raises(NoDisplay):
        view(load_scenario("flat_walk"))


def test_a_wayland_display_counts(monkeypatch, no_display):
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert has_display()


def test_live_loop_calls_back_every_tick_and_stops_when_asked():
    ticks = []

    def on_tick(model, data) -> bool:
        ticks.append(float(data.time))
        return len(ticks) < 50

    outcome, message = walk_live(load_scenario("flat_walk"), on_tick, method="constant", max_steps=1)
    assert outcome == "interrupted" and "stopped at t=0.050 s" in message
    assert len(ticks) == 50 and ticks[0] == pytest.approx(0.001) and ticks[-1] == pytest.approx(0.050)


def test_live_loop_rejects_an_unknown_method():
    with pytest.raises(UnknownMethod):
        walk_live(load_scenario("flat_walk"), lambda m, d: True, method="tallest")
