"""The bad-input catalogue, Python API: each bad value raises a LolaSimError that names the field and what
is allowed, when the configuration is made (never an AttributeError or TypeError later, mid-walk)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lola_sim.cli import commands as cli
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.estimator import EstimatorConfig
from lola_sim.control.python_tick import FallDetection
from lola_sim.control.sensors import SensorNoise
from lola_sim.simulation.runner import RunConfig
from lola_sim.world.scenario import load_scenario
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


# The command line and scenario files: (case, argv from the test's folder, exit code, what stderr names).
def _file(tmp: Path, name: str, data: bytes) -> str:
    (tmp / name).write_bytes(data)
    return str(tmp / name)


def _fifo(tmp: Path, name: str) -> str:
    os.mkfifo(tmp / name)
    return str(tmp / name)


LONG_WALK = (
    "description = 'long'\n[walk]\nsteps = [{ repeat = 100, steps = ["
    + ", ".join(["{ length = 0.3 }"] * 100)
    + "] }]\n"
).encode()
LONG = "a" * 300  # longer than a file name may be (255 bytes)


def _flat(*args: str):
    """The argv of ``lola-sim run flat_walk ARGS`` (the test's folder not needed)."""
    return lambda t: ["run", "flat_walk", *args]


FLAT_TOML = (Path(__file__).parents[1] / "scenarios" / "flat_walk.toml").read_bytes()

CLI_CASES = [
    ("unknown scenario", lambda t: ["run", "nosuch"], 2, "unknown scenario 'nosuch'; available: fast_walk"),
    ("scenario a folder", lambda t: ["run", str(t)], 2, "field '(file)': is a folder"),
    ("scenario with a byte-order mark", lambda t: ["run", _file(t, "bom.toml", b"\xef\xbb\xbfx = 1\n")], 2,
     "field 'description': missing field"),  # past the BOM: the TOML is read, what is missing named
    ("scenario not TOML", lambda t: ["run", _file(t, "bad.toml", b"[walk\n")], 2, "field '(syntax)'"),
    ("scenario not UTF-8", lambda t: ["run", _file(t, "latin.toml", b"description = \"\xe9\"\n")], 2,
     "field '(encoding)'"),
    ("scenario field unknown", lambda t: ["run", _file(t, "x.toml", FLAT_TOML + b"\nspeed = 3\n")], 2,
     "speed"),
    ("steps 0", _flat("--steps", "0"), 2, "argument --steps: expected an integer in [1, 100000], got 0"),
    ("steps a float", _flat("--steps", "1.5"), 2, "argument --steps"),
    ("horizon 0", _flat("--n-steps", "0"), 2, "argument --n-steps"),
    ("horizon 99", _flat("--n-steps", "99"), 2, "argument --n-steps: expected an integer in [1, 10], got 99"),
    ("sim time NaN", _flat("--max-sim-time", "nan"), 2, "argument --max-sim-time"),
    ("sim time negative", _flat("--max-sim-time", "-1"), 2, "argument --max-sim-time"),
    ("method unknown", _flat("--method", "upright"), 2, "unknown torso-height method"),
    ("torso option without =", _flat("--torso-option", "dt"), 2, "expected KEY=VALUE"),
    ("torso option dt tiny", _flat("--torso-option", "dt=1e-7"), 2,
     "'dt': got 1e-07 (allowed: a finite number in [0.001, 0.1])"),
    ("torso option not a number", _flat("--torso-option", "dt=abc"), 2, "'dt': got 'abc'"),
    ("torso option unknown", _flat("--torso-option", "nope=1"), 2, "'nope': unknown option"),
    ("torso option twice", _flat("--torso-option", "dt=0.01", "--torso-option",
     "dt=0.02"), 2, "given more than once"),
    ("noise seed negative", _flat("--noise-seed", "-1"), 2, "argument --noise-seed"),
    ("noise level unknown", _flat("--sensor-noise", "loud"), 2, "argument --sensor-noise"),
    ("tick unknown", _flat("--tick", "numba"), 2, "argument --tick"),
    ("unknown option", _flat("--bogus"), 2, "unrecognized arguments: --bogus"),
    ("--json a folder", lambda t: ["run", "flat_walk", "--json", str(t)], 2, "--json"),
    ("--json empty", _flat("--json", ""), 2, "argument --json: expected a file name, got an empty path ''"),
    ("--json below a file", lambda t: ["run", "flat_walk", "--json", _file(t, "f", b"") + "/r.json"], 2,
     "is a file, not a folder"),
    ("--record below a file", lambda t: ["run", "flat_walk", "--record", _file(t, "f", b"") + "/a/r.rrd"], 2,
     "--record"),
    ("--record a folder", lambda t: ["run", "flat_walk", "--record", str(t)], 2,
     "is a folder; give a file name"),
    ("--json in a system folder", _flat("--json", "/proc/r.json"), 2,
     "cannot write in the folder /proc"),
    ("--json and --record one file", lambda t: ["run", "flat_walk", "--json", str(t / "x"), "--record",
     str(t / "x")], 2, "--record"),
    ("bench --out a file", lambda t: ["bench", "--out", _file(t, "f", b"")], 2, "--out"),
    ("bench --jobs 0", lambda t: ["bench", "--jobs", "0"], 2, "argument --jobs"),
    ("bench unknown method", lambda t: ["bench", "--methods", "upright", "--out", str(t / "b")], 2,
     "unknown torso-height method"),
    ("perf --out a file", lambda t: ["perf", "--out", _file(t, "f", b"")], 2, "is a file; give a folder"),
    ("perf --bench missing", lambda t: ["perf", "--bench", str(t / "nosuch"), "--out", str(t / "p")], 2,
     "--bench"),
    ("demo --out a file", lambda t: ["demo", "--out", _file(t, "f", b"")], 2, "--out"),
    ("figures of no bench", lambda t: ["figures", str(t / "nosuch")], 2, "not a bench folder"),
    ("render --out a folder", lambda t: ["render", "flat_walk", "--out", str(t)], 2, "--out"),
    ("render a missing recording",
     lambda t: ["render", "flat_walk", "--recording", str(t / "no.rrd"), "--out", str(t / "r.png")], 2,
     "no such recording"),
    ("render not a recording", lambda t: ["render", "flat_walk", "--recording", _file(t, "x.rrd", b"junk"),
     "--out", str(t / "r.png")], 2, "not a readable Rerun recording"),
    # Found by the fuzz driver of session 9 (docs/DESIGN_NOTES.md, "Inputs fuzzed (session 9)"): each gave a
    # traceback-free but wrong answer before (exit 3, a file written where none was asked, or the message
    # naming RunConfig's field instead of the option typed).
    ("--json a pipe (as root: a device replaced)", lambda t: ["run", "flat_walk", "--json", _fifo(t, "p")], 2,
     "is not a regular file (a device, pipe or socket); give a file name"),
    ("--record a pipe", lambda t: ["run", "flat_walk", "--record", _fifo(t, "p.rrd")], 2,
     "is not a regular file"),
    ("--json ending in a slash", _flat("--json", "out/"), 2,
     "argument --json: expected a file name, got the folder name 'out/'"),
    ("render --out ending in a slash", lambda t: ["render", "flat_walk", "--out", "pictures/"], 2,
     "argument --out: expected a file name"),
    ("--json name too long", _flat("--json", LONG + ".json"), 2, "cannot be used: File name too long"),
    ("bench --out name too long", lambda t: ["bench", "--out", LONG], 2, "cannot be used: File name too"),
    ("scenario a pipe", lambda t: ["run", _fifo(t, "s.toml")], 2,
     "field '(file)': is not a regular file (a device, pipe or socket)"),
    ("scenario name too long", lambda t: ["run", LONG], 2, f"unknown scenario '{LONG}'"),
    ("scenario path too long", lambda t: ["run", f"{t}/{LONG}.toml"], 2,
     "field '(file)': cannot be used as a file name: File name too long"),
    ("steps beyond RunConfig's", _flat("--steps", "100001"), 2,
     "argument --steps: expected an integer in [1, 100000], got 100001"),
    ("sim time inf", _flat("--max-sim-time", "inf"), 2, "argument --max-sim-time: expected a number in"),
    ("sim time 1e20", _flat("--max-sim-time", "1e20"), 2, "argument --max-sim-time"),
    ("noise seed 2**64", _flat("--noise-seed", str(2**64)), 2, "argument --noise-seed: expected an integer"),
    ("bench horizon 11", lambda t: ["bench", "--n-steps", "11"], 2, "argument --n-steps"),
    ("render fps inf", lambda t: ["render", "flat_walk", "--fps", "inf"], 2,
     "argument --fps: expected a number in (0, 100], got inf"),
    ("view speed inf", lambda t: ["view", "flat_walk", "--speed", "inf"], 2, "argument --speed"),
    ("perf long run inf", lambda t: ["perf", "--long-run-time", "inf"], 2, "argument --long-run-time"),
    ("bench --address where no Ray head is (hung for minutes)", lambda t: [
     "bench", "--backend", "ray", "--address", "127.0.0.1:1", "--scenarios", "flat_walk", "--methods",
     "constant", "--out", str(t / "b")], 2, "--address 127.0.0.1:1: no Ray head there (Connection refused)"),
    ("speed-map --out a file (a traceback)", lambda t: ["speed-map", "--out", _file(t, "f", b"")], 2,
     "speed_map: error: --out"),
    ("push-map --out a file (a traceback)", lambda t: ["push-map", "--out", _file(t, "f", b"")], 2,
     "push_map: error: --out"),
    ("findings --out a folder (a traceback after minutes)", lambda t: ["findings", "--out", str(t)], 2,
     "is a folder; give a file name"),
    ("render fps huge (a memory error)", lambda t: ["render", "flat_walk", "--fps", "1e11"], 2,
     "argument --fps: expected a number in (0, 100]"),
    ("render frames huge (a memory error)", lambda t: ["render", "flat_walk", "--frames", "99999999999"], 2,
     "argument --frames: expected an integer in [1, 20]"),
    ("render width beyond the buffer", lambda t: ["render", "flat_walk", "--width", "20000"], 2,
     "argument --width: expected an integer in [16, 1280]"),
    ("findings --out below a file", lambda t: ["findings", "--out", _file(t, "f", b"") + "/x.md"], 2,
     "is a file, not a folder"),
    ("zmp-check --dt inf (a traceback)", lambda t: ["zmp-check", "flat_walk", "--dt", "inf"], 2,
     "argument --dt: expected a sample spacing in [0.001, 0.1] s, got inf"),
    ("zmp-check --dt 0", lambda t: ["zmp-check", "flat_walk", "--dt", "0"], 2, "argument --dt"),
    ("variations --out a file (a traceback)", lambda t: ["variations", "--out", _file(t, "f", b"")], 2,
     "lola-sim variations: error: --out"),
    ("variations --out below a file", lambda t: ["variations", "--out", _file(t, "f", b"") + "/v"], 2,
     "is a file, not a folder"),
    ("variations --out empty (wrote into the working folder)", lambda t: ["variations", "--out", ""], 2,
     "argument --out: expected a folder, got an empty path"),
    ("perf --scenario unknown (a timed subprocess's file named)", lambda t: ["perf", "--scenario", "nosuch",
     "--out", str(t / "p")], 2, "unknown scenario 'nosuch'"),
    ("torso option negative weight", _flat("--torso-option", "w_floor=-1"), 2,
     "torso method 'on' (OnConfig): 'w_floor': got -1.0 (allowed: a number >= 0)"),
    ("demo --out empty (wrote into the working folder)", lambda t: ["demo", "--out", ""], 2,
     "argument --out: expected a folder, got an empty path"),
    ("bench --out empty", lambda t: ["bench", "--out", " "], 2, "argument --out: expected a folder"),
    ("speed-map --out empty", lambda t: ["speed-map", "--out", ""], 2, "argument --out: expected a folder"),
    ("10000 steps (about 20 GB to walk)", lambda t: ["run", _file(t, "long.toml", LONG_WALK)], 2,
     "field 'walk.steps': 10000 steps once repeats and groups are expanded (allowed: at most 1000 steps"),
    ("bench --address without a port", lambda t: ["bench", "--backend", "ray", "--address", "head",
     "--scenarios", "flat_walk", "--methods", "constant", "--out", str(t / "b")], 2,
     "--address 'head': expected HOST:PORT"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "argv", "code", "names"), CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_command_line_bad_input_exits_with_a_message_naming_the_problem(
    case, argv, code, names, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv(tmp_path)) == code, capsys.readouterr().err
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert names in err, f"{case}: {err}"
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err  # one message (argparse puts its usage lines before it)


def test_a_scenario_file_with_a_byte_order_mark_loads_as_without(tmp_path):
    bom = load_scenario(_file(tmp_path, "flat_bom.toml", b"\xef\xbb\xbf" + FLAT_TOML))
    assert bom.description == FLAT.description and bom.steps == FLAT.steps


def test_the_catalogue_holds_at_least_60_cases():
    """With tests/test_faults.py (signals, full disks, concurrent writers, unstable simulations) on top."""
    assert len(API_CASES) + len(CLI_CASES) >= 60


def test_view_with_a_display_that_cannot_be_opened_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":987")  # no X server answers there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", "flat_walk"]) == 2
    err = capsys.readouterr().err
    assert "the display ':987' cannot be opened" in _one_error(err)


def _one_error(err: str) -> str:
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err
    return errors[0]


def test_render_of_another_scenarios_recording_names_both(tmp_path, capsys):
    from lola_sim.simulation.runner import run

    recording = tmp_path / "stairs.rrd"
    run(RunConfig(load_scenario("stairs"), "constant", max_steps=1, record_path=recording))
    out = tmp_path / "r.png"
    assert cli.main(["render", "flat_walk", "--recording", str(recording), "--out", str(out)]) == 2
    message = _one_error(capsys.readouterr().err)
    assert "a recording of scenario 'stairs', not 'flat_walk'" in message
    assert not out.exists()


def test_render_of_another_robots_recording_names_the_robot_to_render_it_with(tmp_path, capsys):
    from lola_sim.simulation.runner import run

    recording = tmp_path / "lola.rrd"
    run(RunConfig(load_scenario("flat_walk"), "constant", max_steps=1, record_path=recording))
    out = tmp_path / "r.png"
    args = ["render", "flat_walk", "--robot", "talos", "--recording", str(recording), "--out", str(out)]
    assert cli.main(args) == 2
    message = _one_error(capsys.readouterr().err)
    assert "lola.rrd: a recording of lola's walk, not talos's; render it with `--robot lola`" in message
    assert not out.exists()
