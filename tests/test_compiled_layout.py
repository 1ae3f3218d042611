"""The compiled tick's argument layout (lola_sim.control.compiled.layout) against the compiled functions'
parameter lists and the arrays built from it."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from lola_sim.control.compiled import layout
from lola_sim.control.compiled.estimator import EstimateArrays
from lola_sim.control.compiled.reference_arrays import ReferenceArrays
from lola_sim.control.compiled.stabilizer import (
    StabilizerOutput,
    StabilizerState,
    stabilize,
    stabilizer_gains,
)
from lola_sim.control.compiled.tick import control_tick
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.force_control import SoleRegion


def _parameters(function) -> list[str]:
    return list(inspect.signature(function.py_func).parameters)


def test_stabilize_takes_the_layouts_groups_in_order():
    """stabilize(t, *estimate, *reference, gains, *state, *out): its parameter names are the groups'
    fields (the estimate's sole points are ``foot_position_est``, the reference's fields ``ref_*``)."""
    names = _parameters(stabilize)
    estimate = [n.removesuffix("_est") for n in names[1 : 1 + len(layout.STABILIZER_ESTIMATE)]]
    rest = names[1 + len(layout.STABILIZER_ESTIMATE) :]
    reference = [n.removeprefix("ref_") for n in rest[: len(layout.STABILIZER_REFERENCE)]]
    rest = rest[len(layout.STABILIZER_REFERENCE) :]
    assert names[0] == "t"
    assert estimate == list(layout.STABILIZER_ESTIMATE)
    assert reference == list(layout.STABILIZER_REFERENCE)
    assert rest == ["gains", *StabilizerState._fields, *StabilizerOutput._fields]
    assert set(layout.STABILIZER_ESTIMATE) <= set(EstimateArrays._fields)
    assert set(layout.STABILIZER_REFERENCE) <= set(ReferenceArrays._fields)


def test_control_tick_takes_the_control_tuple_in_order():
    assert _parameters(control_tick) == ["t", *layout.ControlArgs._fields]
    assert layout.ControlArgs._fields[layout.CONTROL_OUT] == "out"
    assert layout.ControlArgs._fields[layout.CONTROL_TARGETS] == "targets"


def test_every_gain_is_at_its_named_place(robot):
    config = ControllerConfig(tilt_kp=611.0, dcm_gain=2.5, com_correction_limit=0.025, track_footholds=False)
    gains = stabilizer_gains(config, robot)
    assert gains.shape == (len(layout.GAIN_NAMES),) and gains.dtype == np.float64
    region = SoleRegion.of(robot, config.zmp_margin)
    expected = {
        "tilt_kp": 611.0,
        "dcm_gain": 2.5,
        "com_correction_limit": 0.025,
        "dt": config.dt,
        "region_x_max": region.x_max,
        "region_half_width": region.half_width,
        "track_footholds": 0.0,
        "toe_length": region.toe_length,
        "swing_leak": config.admittance_gains().swing_leak,
    }
    for name, value in expected.items():
        assert gains[layout.GAIN[name]] == value, name
    assert sorted(layout.GAIN.values()) == list(range(len(layout.GAIN_NAMES)))


def test_a_gain_outside_the_layout_is_refused():
    values = dict.fromkeys(layout.GAIN_NAMES, 0.0)
    with pytest.raises(KeyError, match="not gains"):
        layout.gains_array({**values, "tilt_ki": 1.0})
    with pytest.raises(KeyError):
        layout.gains_array({k: v for k, v in values.items() if k != "dt"})
