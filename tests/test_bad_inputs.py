"""The bad-input catalogue, Python API: each bad value raises a LolaSimError that names the field and what
is allowed, when the configuration is made (never an AttributeError or TypeError later, mid-walk)."""

from __future__ import annotations

import pytest

from lola_sim.closed_loop import FallDetection
from lola_sim.controller_config import ControllerConfig
from lola_sim.estimator import EstimatorConfig
from lola_sim.scenario import load_scenario
from lola_sim.sensors import SensorNoise
from lola_sim.simulation import RunConfig
from planners.errors import ConfigError, LolaSimError, UnknownMethod

FLAT = load_scenario("flat_walk")
NAN, INF = float("nan"), float("inf")
CE = ConfigError

# (case, the call, exception class, what the message must name)
API_CASES = [
    ("scenario given as its name", lambda: RunConfig("flat_walk"), CE, "'scenario': got 'flat_walk'"),
    ("scenario None", lambda: RunConfig(None), CE, "'scenario'"),
    ("n_steps as text", lambda: RunConfig(FLAT, n_steps="2"), CE, "'n_steps': got '2'"),
    ("n_steps 0", lambda: RunConfig(FLAT, n_steps=0), CE, "'n_steps': got 0 (allowed: an integer in"),
    ("n_steps huge", lambda: RunConfig(FLAT, n_steps=10_000), CE, "'n_steps'"),
    ("n_steps a bool", lambda: RunConfig(FLAT, n_steps=True), CE, "'n_steps'"),
    ("max_steps a float", lambda: RunConfig(FLAT, max_steps=1.5), CE, "'max_steps': got 1.5"),
    ("max_steps negative", lambda: RunConfig(FLAT, max_steps=-1), CE, "'max_steps'"),
    ("max_sim_time NaN", lambda: RunConfig(FLAT, max_sim_time=NAN), CE, "'max_sim_time': got nan"),
    ("max_sim_time inf", lambda: RunConfig(FLAT, max_sim_time=INF), CE, "'max_sim_time'"),
    ("max_sim_time 0", lambda: RunConfig(FLAT, max_sim_time=0.0), CE, "'max_sim_time'"),
    ("torso_options a string", lambda: RunConfig(FLAT, "on", torso_options="w_floor=1"), CE,
     "'torso_options'"),
    ("torso option unknown", lambda: RunConfig(FLAT, "on", torso_options={"w_flor": 1.0}), CE,
     "'w_flor': unknown option"),
    ("torso option dt tiny (memory)", lambda: RunConfig(FLAT, "on", torso_options={"dt": 1e-7}), CE,
     "'dt': got 1e-07 (allowed: a finite number in [0.001, 0.1])"),
    ("torso option dt as text, tiny", lambda: RunConfig(FLAT, "on", torso_options={"dt": "1e-7"}), CE,
     "'dt': got 1e-07"),
    ("torso option inf weight", lambda: RunConfig(FLAT, "on", torso_options={"w_floor": INF}), CE,
     "'w_floor'"),
    ("off candidates huge", lambda: RunConfig(FLAT, "off", torso_options={"max_candidates": 10**9}),
     CE, "'max_candidates': got 1000000000"),
    ("off dt tiny", lambda: RunConfig(FLAT, "off", torso_options={"dt": 1e-6}), CE, "'dt'"),
    ("on evaluations 0", lambda: RunConfig(FLAT, "on", torso_options={"max_evaluations": 0}), CE,
     "'max_evaluations'"),
    ("nishiwaki knot spacing tiny",
     lambda: RunConfig(FLAT, "nishiwaki", torso_options={"knot_spacing": 1e-6}), CE, "'knot_spacing'"),
    ("constant offset NaN", lambda: RunConfig(FLAT, "constant", torso_options={"height_offset": NAN}),
     CE, "'height_offset'"),
    ("unknown method", lambda: RunConfig(FLAT, "upright"), UnknownMethod,
     "unknown torso-height method 'upright'"),
    ("method None", lambda: RunConfig(FLAT, None), CE, "'torso_height': got None"),
    ("controller a dict", lambda: RunConfig(FLAT, controller={"tilt_kp": 1.0}), CE,
     "'controller': got {'tilt_kp': 1.0} (allowed: a ControllerConfig)"),
    ("estimator None", lambda: RunConfig(FLAT, estimator=None), CE, "'estimator'"),
    ("sensor noise a string", lambda: RunConfig(FLAT, sensor_noise="moderate"), CE, "'sensor_noise'"),
    ("tick unknown", lambda: RunConfig(FLAT, tick="numba"), CE, "'tick': got 'numba'"),
    ("real_time as text", lambda: RunConfig(FLAT, real_time="yes"), CE, "'real_time': got 'yes'"),
    ("record path empty", lambda: RunConfig(FLAT, record_path=""), CE, "'record_path': an empty path"),
    ("on_tick not callable", lambda: RunConfig(FLAT, on_tick=3), CE, "'on_tick'"),
    ("gain None", lambda: ControllerConfig(tilt_kp=None), CE, "'tilt_kp': got None"),
    ("gain as text", lambda: ControllerConfig(dcm_gain="2"), CE, "'dcm_gain': got '2'"),
    ("gain negative", lambda: ControllerConfig(com_gain=-1.0), CE, "'com_gain'"),
    ("gain inf", lambda: ControllerConfig(tilt_kd=INF), CE, "'tilt_kd'"),
    ("controller dt tiny", lambda: ControllerConfig(dt=1e-7), CE, "'dt'"),
    ("ik iterations huge", lambda: ControllerConfig(ik_iterations=10**6), CE, "'ik_iterations'"),
    ("ik iterations a float", lambda: ControllerConfig(ik_iterations=1.0), CE, "'ik_iterations'"),
    ("track_footholds as text", lambda: ControllerConfig(track_footholds="no"), CE, "'track_footholds'"),
    ("noise std negative", lambda: SensorNoise(gyro_std=-1.0), CE, "'gyro_std'"),
    ("noise std NaN", lambda: SensorNoise(force_std=NAN), CE, "'force_std': got nan"),
    ("noise std None", lambda: SensorNoise(accel_std=None), CE, "'accel_std'"),
    ("gyro bias of two", lambda: SensorNoise(gyro_bias=(0.0, 0.1)), CE,
     "'gyro_bias': got (0.0, 0.1) (allowed: 3 finite numbers)"),
    ("gyro bias NaN", lambda: SensorNoise(gyro_bias=(0.0, NAN, 0.0)), CE, "'gyro_bias[1]'"),
    ("noise seed a float", lambda: SensorNoise(seed=1.5), CE, "'seed'"),
    ("noise level unknown", lambda: SensorNoise.named("loud"), CE, "ideal, moderate"),
    ("estimator force NaN", lambda: EstimatorConfig(contact_on_force=NAN), CE, "'contact_on_force'"),
    ("fall height 0", lambda: FallDetection(min_upper_body_height=0.0), CE, "'min_upper_body_height'"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "call", "error", "names"), API_CASES, ids=[c[0] for c in API_CASES])
def test_python_api_bad_input_raises_a_lola_sim_error_naming_the_field(case, call, error, names):
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, LolaSimError)
    assert names in str(info.value), f"{case}: {info.value}"
