"""The lola-sim command line: listing, exit statuses, bad-input messages, run and demo plumbing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lola_sim.cli import commands as cli
from lola_sim.control.sensors import SensorNoise
from lola_sim.result import RunResult
from lola_sim.world.scenario import list_scenarios
from planners.torso import available_strategies

VENV_BIN = Path(sys.executable).parent
GOOD = """
description = "test"
[walk]
[[walk.steps]]
length = 0.3
"""


needs_constant = pytest.mark.skipif(
    "constant" not in available_strategies(),
    reason="the 'constant' torso-height strategy is not registered yet",
)


def scenario_file(tmp_path: Path, text: str) -> str:
    path = tmp_path / "case.toml"
    path.write_text(text)
    return str(path)


def fake_result(config, outcome: str) -> RunResult:
    return RunResult(
        scenario=config.scenario.name, method=config.torso_height, outcome=outcome,
        message="fake run", fall_time=1.5 if outcome == "fell" else None, sim_time=1.5, wall_time=0.1,
        real_time_factor=15.0, planning_time={"median": 0.01, "max": 0.02, "cycles": [0.01, 0.02]},
        torso_optimization_time={"median": 0.001, "max": 0.002, "cycles": [0.001, 0.002]},
        controller_tick_time={"median": 5e-5, "max": 1e-4}, joint_limit_margin={"left_knee": 0.3},
        time_at_limit={"left_knee": 0.0}, joint_velocity_cost=1.0,
        com_tracking_error={"rms": 0.001, "max": 0.002}, zmp_tracking_error={"rms": 0.01, "max": 0.02},
        final_position=[0.3, 0.0],
        planned_final_position=[0.3, 0.0], final_position_error=0.0,
        config={"max_steps": config.max_steps, "n_steps": config.n_steps, "record": str(config.record_path)},
    )  # fmt: skip


@pytest.fixture
def fake_simulation(monkeypatch):
    """Replace the closed-loop run by a stub that records its configuration and returns a result."""
    simulation = pytest.importorskip("lola_sim.simulation.runner")
    calls = []

    def fake_run(config):
        calls.append(config)
        return fake_result(config, calls_outcome[0])

    calls_outcome = ["completed"]
    monkeypatch.setattr(simulation, "run", fake_run)
    return calls, calls_outcome


def test_scenarios_lists_every_shipped_scenario_with_its_description(capsys):
    assert cli.main(["scenarios"]) == 0
    out = capsys.readouterr().out
    listed = 0
    for s in list_scenarios():
        assert f"| {s.name} |" in out and s.description in out
        listed += 1
    shipped = sorted(p.stem for p in (Path(__file__).parents[1] / "scenarios").glob("*.toml"))
    assert listed == len(shipped) >= 9 and sorted(s.name for s in list_scenarios()) == shipped
    assert "platform 12.5 cm" in out


def _off_option(option: str) -> list[str]:
    return ["run", "flat_walk", "--method", "off", "--torso-option", option]


BAD_INPUT = [
    ("missing field", lambda p: ["run", scenario_file(p, GOOD.replace("length = 0.3", "lateral = 0.1"))],
     "field 'walk.steps[0].length': missing field"),
    ("wrong type", lambda p: ["run", scenario_file(p, GOOD.replace("0.3", '"far"'))],
     "field 'walk.steps[0].length': expected a number, got the string 'far'"),
    ("unknown scenario", lambda p: ["run", "stairway_to_heaven"],
     "unknown scenario 'stairway_to_heaven'; available: fast_walk, flat_walk"),
    ("foothold out of reach", lambda p: ["run", scenario_file(p, GOOD.replace("0.3", "0.59"))],
     "step 0 (left foot): infeasible step: step longer than the legs reach"),
    ("unknown method", lambda p: ["run", "flat_walk", "--method", "magic"],
     "unknown torso-height method 'magic'; available:"),
    ("bad step count", lambda p: ["run", "flat_walk", "--steps", "0"],
     "expected an integer in [1, 100000], got 0"),
    ("bad horizon", lambda p: ["run", "flat_walk", "--n-steps", "two"],
     "expected an integer in [1, 10], got 'two'"),
    ("unknown option", lambda p: ["run", "flat_walk", "--fast"], "unrecognized arguments: --fast"),
    ("torso option without value", lambda p: ["run", "flat_walk", "--torso-option", "w_floor"],
     "expected KEY=VALUE (e.g. w_floor=1e4), got 'w_floor'"),
    ("unknown torso option", lambda p: ["run", "flat_walk", "--method", "off", "--torso-option", "w=1"],
     "torso method 'off': 'w': unknown option (allowed: dt,"),
    ("torso option not a number", lambda p: _off_option("w_floor=abc"),
     "torso method 'off': 'w_floor': got 'abc' (allowed: a finite number)"),
    ("torso option not an integer", lambda p: _off_option("max_candidates=2.5"),
     "'max_candidates': got '2.5' (allowed: an integer)"),
    ("torso option twice", lambda p: [*_off_option("w_floor=1"), "--torso-option", "w_floor=2"],
     "--torso-option: 'w_floor': given more than once (allowed: each option once)"),
    ("torso option not text", lambda p: _off_option("evaluation=x"),
     "'evaluation': got 'x' (allowed: a EvaluationConfig"),
    ("unknown noise", lambda p: ["run", "flat_walk", "--sensor-noise", "loud"], "invalid choice: 'loud'"),
    ("unknown tick", lambda p: ["run", "flat_walk", "--tick", "cython"], "invalid choice: 'cython'"),
    ("negative noise seed", lambda p: ["run", "flat_walk", "--noise-seed", "-1"],
     "expected an integer in [0, 9223372036854775807], got -1"),
    ("no command", lambda p: [], "required: COMMAND"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "argv", "message"), BAD_INPUT, ids=[b[0] for b in BAD_INPUT])
def test_bad_input_exits_2_with_the_message_and_no_traceback(tmp_path, capsys, case, argv, message):
    assert cli.main(argv(tmp_path)) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert "Traceback" not in captured.err and captured.out == ""


def test_help_exits_0(capsys):
    assert cli.main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--method METHOD" in out and "default: on" in out
    assert "--torso-height" not in out  # the old spelling works but is not advertised


def test_installed_entry_point_reports_a_broken_file_with_status_2(tmp_path):
    exe = VENV_BIN / "lola-sim"
    assert exe.is_file(), "the package is installed in the venv (pip install -e .)"
    path = scenario_file(tmp_path, GOOD.replace("length", "lenght"))
    proc = subprocess.run([str(exe), "run", path], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert f"{path}: field 'walk.steps[0].length': missing field (found 'lenght': a typo?)" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_installed_entry_point_ends_a_walk_with_its_files_and_output_complete(tmp_path):
    """The program ends ``run`` without the interpreter's teardown (lola_sim.cli.QUICK_EXIT): the exit status,
    the summary on a pipe, the result file and the recording are all there."""
    json_path, recording = tmp_path / "r.json", tmp_path / "r.rrd"
    argv = ["run", "flat_walk", "--steps", "2", "--json", str(json_path), "--record", str(recording)]
    proc = subprocess.run([str(VENV_BIN / "lola-sim"), *argv], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.rstrip().splitlines()[-1]  # the summary's last line reached the pipe
    assert last.startswith(f"recording: {recording}") and last.endswith(f"rerun {recording})")
    assert json.loads(json_path.read_text())["outcome"] == "completed"
    check = subprocess.run([str(VENV_BIN / "rerun"), "rrd", "verify", str(recording)], capture_output=True)
    assert check.returncode == 0, check.stderr


def test_installed_entry_point_lists_scenarios(tmp_path):
    proc = subprocess.run(
        [str(VENV_BIN / "lola-sim"), "scenarios"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and "| podium |" in proc.stdout


@pytest.mark.parametrize(("outcome", "status"), [("completed", 0), ("fell", 1), ("plan_failed", 1),
                                                 ("interrupted", 1)])  # fmt: skip
def test_run_writes_the_json_prints_the_summary_and_maps_the_outcome(tmp_path, capsys, fake_simulation,
                                                                     outcome, status):  # fmt: skip
    calls, outcomes = fake_simulation
    outcomes[0] = outcome
    method = available_strategies()[0]
    argv = ["run", "flat_walk", "--method", method, "--json", str(tmp_path / "r.json"),
            "--record", str(tmp_path / "r.rrd"), "--steps", "3", "--n-steps", "3"]  # fmt: skip
    assert cli.main(argv) == status
    (config,) = calls
    assert config.scenario.name == "flat_walk" and config.torso_height == method
    assert (config.max_steps, config.n_steps, config.record_path) == (3, 3, tmp_path / "r.rrd")
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["outcome"] == outcome and data["scenario"] == "flat_walk"
    out = capsys.readouterr().out
    assert f"| outcome | {outcome}" in out and str(tmp_path / "r.json") in out


def test_demo_runs_flat_walk_into_the_folder_with_the_papers_method(tmp_path, capsys, fake_simulation):
    calls, _ = fake_simulation
    assert cli.main(["demo", "--out", str(tmp_path / "demo")]) == 0
    (config,) = calls
    assert config.scenario.name == "flat_walk" and config.record_path == tmp_path / "demo" / "run.rrd"
    assert config.torso_height == "on"
    assert RunResult.from_json(tmp_path / "demo" / "result.json").outcome == "completed"
    assert "| scenario | flat_walk |" in capsys.readouterr().out


def test_sensor_noise_and_its_seed_reach_the_run_config(tmp_path, fake_simulation):
    calls, _ = fake_simulation
    argv = ["run", "flat_walk", "--json", str(tmp_path / "r.json"), "--sensor-noise", "moderate",
            "--noise-seed", "7"]  # fmt: skip
    assert cli.main(argv) == 0
    (config,) = calls
    assert config.sensor_noise == SensorNoise.moderate(seed=7)
    assert cli.main(["run", "flat_walk", "--json", str(tmp_path / "s.json")]) == 0
    assert calls[1].sensor_noise.is_ideal


def test_the_tick_implementation_reaches_the_run_config(tmp_path, fake_simulation):
    calls, _ = fake_simulation
    assert cli.main(["run", "flat_walk", "--json", str(tmp_path / "r.json"), "--tick", "python"]) == 0
    assert cli.main(["run", "flat_walk", "--json", str(tmp_path / "s.json")]) == 0
    assert [c.tick for c in calls] == ["python", "compiled"]


def test_torso_options_reach_the_run_config_with_their_types(tmp_path, fake_simulation):
    calls, _ = fake_simulation
    argv = ["run", "flat_walk", "--method", "off", "--json", str(tmp_path / "r.json"),
            "--torso-option", "w_floor=1e4", "--torso-option", "max_candidates=4"]  # fmt: skip
    assert cli.main(argv) == 0
    (config,) = calls
    assert dict(config.torso_options) == {"w_floor": 1e4, "max_candidates": 4}
    assert isinstance(config.torso_options["max_candidates"], int)


@pytest.mark.slow
@needs_constant
def test_real_run_of_two_steps_writes_result_and_recording(tmp_path):
    from rerun.chunk import RrdReader

    argv = ["run", "flat_walk", "--steps", "2", "--json", str(tmp_path / "r.json"), "--record",
            str(tmp_path / "r.rrd")]  # fmt: skip
    status = cli.main(argv)
    result = RunResult.from_json(tmp_path / "r.json")
    assert status == (0 if result.completed else 1)
    assert result.scenario == "flat_walk" and result.sim_time > 0.0
    entities = {c.entity_path for c in RrdReader(str(tmp_path / "r.rrd")).stream().to_chunks()}
    assert "/joints/left_knee/measured" in entities and "/result" in entities


@pytest.mark.slow
@needs_constant
def test_real_demo_walks_flat_walk_to_the_end(tmp_path):
    assert cli.main(["demo", "--out", str(tmp_path)]) == 0
    assert RunResult.from_json(tmp_path / "result.json").completed
    assert (tmp_path / "run.rrd").stat().st_size > 0


def test_the_papers_method_is_the_default_of_every_command_and_of_the_api(tmp_path, fake_simulation):
    from lola_sim.cli.args import build_parser
    from lola_sim.simulation.runner import RunConfig
    from lola_sim.studies.bench import BenchConfig
    from lola_sim.studies.perf import PerfConfig

    calls, _ = fake_simulation
    assert cli.main(["run", "flat_walk", "--json", str(tmp_path / "r.json")]) == 0
    assert calls[-1].torso_height == "on"
    assert RunConfig(list_scenarios()[0]).torso_height == "on"
    assert cli.RunCommand("flat_walk").method == "on"
    parser = build_parser()
    for argv in (["run", "x"], ["demo"], ["render", "x"], ["view", "x"], ["perf"]):
        assert parser.parse_args(argv).method == "on", argv
    for argv in (["bench"], ["perf"]):
        assert parser.parse_args(argv).methods[0] == "on", argv
    assert BenchConfig().methods[0] == "on" and PerfConfig().long_run_method == "on"


def test_one_option_name_for_the_method_and_its_plural_for_a_matrix(capsys):
    from lola_sim.cli.args import build_parser

    parser = build_parser()
    single = {"run": ["x"], "demo": [], "render": ["x"], "view": ["x"], "perf": []}
    for command, rest in single.items():
        assert parser.parse_args([command, *rest, "--method", "off"]).method == "off", command
    for command in ("bench", "perf"):
        assert parser.parse_args([command, "--methods", "off", "nishiwaki"]).methods == ["off", "nishiwaki"]
    # The old spellings still work, say what to write instead, and are not in the help.
    assert parser.parse_args(["run", "x", "--torso-height", "off"]).method == "off"
    assert parser.parse_args(["perf", "--long-run-method", "off"]).method == "off"
    err = capsys.readouterr().err
    assert "--torso-height is deprecated; use --method" in err
    assert "--long-run-method is deprecated; use --method" in err


def test_version_prints_the_installed_version(capsys):
    from importlib import metadata

    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"lola-sim {metadata.version('lola-sim')}"


def test_the_recording_hint_names_the_rerun_executable_that_is_installed(tmp_path, capsys, fake_simulation):
    argv = ["run", "flat_walk", "--json", str(tmp_path / "r.json"), "--record", str(tmp_path / "r.rrd")]
    assert cli.main(argv) == 0
    hint = capsys.readouterr().out.split("view with: ")[1].split(")")[0]
    exe, path = hint.split()
    assert Path(exe).name == "rerun" and Path(exe).resolve() == (VENV_BIN / "rerun").resolve()
    assert path == str(tmp_path / "r.rrd")


def test_the_readme_command_table_names_every_command_and_every_module_entry_point():
    from lola_sim.cli.args import build_parser

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    table = readme[readme.index("| command | what it does |") :].split("\n\n")[0]
    (sub,) = [a for a in build_parser()._actions if a.dest == "command"]
    for command in sub.choices:
        assert f"`lola-sim {command}" in table, command
    assert "--version" in table
    assert "`python -m lola_sim.studies.docs_sync" in table


def _modules_after(code: str) -> set[str]:
    """The top-level packages a fresh interpreter has imported after running ``code``."""
    probe = f"{code}\nimport sys\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return set(done.stdout.split())


HEAVY = {"mujoco", "numba", "llvmlite", "rerun", "pyarrow", "dm_control", "matplotlib", "scipy", "pinocchio",
         "ray"}  # fmt: skip


def test_help_and_argument_errors_import_none_of_the_heavy_packages():
    """``--help``, ``--version`` and a bad argument answer without MuJoCo, Numba, Rerun, SciPy, Pinocchio."""
    for argv in (["--help"], ["run", "--help"], ["--version"], ["run", "flat_walk", "--steps", "0"],
                 ["bench", "--help"], ["merge", "--help"], ["bench", "--address", "head:6379"]):  # fmt: skip
        code = f"from lola_sim import cli\ntry:\n    cli.main({argv!r})\nexcept SystemExit:\n    pass"
        loaded = _modules_after(code) & HEAVY
        assert not loaded, (argv, loaded)


def test_listing_scenarios_needs_only_numpy_and_pinocchio():
    loaded = _modules_after("from lola_sim.cli import commands as cli\ncli.main(['scenarios'])") & HEAVY
    assert loaded <= {"pinocchio"}, loaded


def test_a_walk_without_recording_imports_neither_rerun_nor_dm_control_nor_matplotlib():
    loaded = _modules_after(
        "import lola_sim.simulation.runner, lola_sim.control.compiled.loop\n"
        "from planners.torso import make_strategy\nmake_strategy('on')"
    )
    assert {"mujoco", "nlopt"} <= loaded  # the probe does load the simulator and the method
    assert not loaded & {"rerun", "pyarrow", "dm_control", "matplotlib", "numba", "llvmlite"}, loaded


def test_a_walk_with_the_ahead_of_time_tick_imports_neither_numba_nor_llvmlite():
    """The compiled tick's extension built ahead of time (lola_sim.control.compiled.aot) walks without Numba
    and LLVM in the process; ``aot`` makes a missing build an error instead of Numba's JIT."""
    probe = (
        "from lola_sim.world.scenario import load_scenario\n"
        "from lola_sim.simulation.runner import RunConfig, run\n"
        "result = run(RunConfig(load_scenario('flat_walk'), max_steps=2))\n"
        "assert result.outcome == 'completed' and result.extra['ticks'] > 1000, result.message\n"
        "assert result.extra['tick_build'] == 'aot', result.extra['tick_build']\n"
        "import sys\nprint(' '.join(sorted(sys.modules)))"
    )
    env = {**os.environ, "LOLA_SIM_TICK_BUILD": "aot"}
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert not {m for m in loaded if m.split(".")[0] in ("numba", "llvmlite")}, loaded
    assert "lola_sim.control.compiled.kernels" in loaded and "mujoco" in loaded
    assert "numpy.ma" not in loaded  # np.unique/np.median/np.percentile import it (18 ms): not on this path


def test_planning_with_the_papers_method_imports_no_scipy_interpolation_or_optimizers():
    """PPoly and the B-spline basis are NumPy code (planners/polynomial.py, planners/bspline.py), and only the
    method a run uses is imported: SciPy's interpolation package (0.2 s, 25 MiB) and optimizers stay out."""
    probe = (
        "from lola_sim.world.scenario import load_scenario\n"
        "from lola_sim.simulation.planner_only import plan_walk\n"
        "plan_walk(load_scenario('flat_walk'), 'on', max_steps=2)\n"
        "import sys\nprint(' '.join(sorted(sys.modules)))"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert not {m for m in loaded if m.startswith(("scipy.interpolate", "scipy.optimize"))}
    assert "planners.torso.on" in loaded
    assert not loaded & {"planners.torso.off", "planners.torso.nishiwaki"}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["speed-map", "--jobs", "0"],
            "lola-sim speed-map: error: argument --jobs: expected a positive integer",
        ),
        (["push-map", "--address", "head:6379"], "argument --address: expected --backend ray with it"),
        (["bench", "--shard", "3/2"], "argument --shard: expected K/N with integers 1 <= K <= N"),
        (["zmp-check", "moon_walk"], "lola-sim zmp-check: error: unknown scenario 'moon_walk'"),
        (["findings", "--bogus"], "lola-sim findings: error: unrecognized arguments: --bogus"),
        (["merge", ".", "--out", "merged"], "not a study folder (no study.json inside)"),
    ],
)
def test_the_study_commands_refuse_bad_input_with_exit_2_and_one_message(argv, message, tmp_path, capsys,
                                                                         monkeypatch):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
