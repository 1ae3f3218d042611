"""The environment and file system a user's machine has, and the files lola-sim reads back (round 2 of the
fuzzing, docs/DESIGN_NOTES.md "Inputs fuzzed, round 2 (session 10)"): each case failed before its fix with
a traceback or a wrong exit status; now one line naming the variable, folder or file, and exit 2.

Where mujoco must not be imported yet (``MUJOCO_GL`` is read once, at its import) the case is a subprocess
of the command line, as a user runs it; the others call :func:`lola_sim.cli.commands.main`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lola_sim.cli import commands as cli
from lola_sim.control.compiled import aot, tick_arguments

ROOT = Path(__file__).resolve().parent.parent


def _lola(argv, cwd: Path, **env) -> subprocess.CompletedProcess:
    environment = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")
    }
    environment.update(PYTHONPATH=str(ROOT), **env)
    return subprocess.run([sys.executable, "-m", "lola_sim.cli", *argv], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=60)  # fmt: skip


def _one_error(err: str) -> str:
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err
    return errors[0]


@pytest.mark.parametrize("argv", [["run", "flat_walk", "--json", "r.json"], ["zmp-check", "flat_walk"]])
def test_a_mujoco_gl_mujoco_refuses_is_one_line_naming_the_variable(argv, tmp_path):
    """Was: mujoco's import raised RuntimeError (a traceback, exit 1, no result file)."""
    p = _lola(argv, tmp_path, MUJOCO_GL="garbage")
    assert p.returncode == 2, p.stderr
    assert "$MUJOCO_GL: 'value': got 'garbage' (allowed: egl" in _one_error(p.stderr)
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("backend", ["disable", "glfw"])
def test_render_with_a_backend_that_cannot_render_here_stops_before_the_walk(backend, tmp_path):
    """Was: the walk, then a traceback from mujoco.Renderer (AttributeError for disable, mujoco.FatalError
    for glfw without a display, OpenGL's NullFunctionError for osmesa without libOSMesa)."""
    p = _lola(["render", "flat_walk", "--out", "x.png"], tmp_path, MUJOCO_GL=backend)
    assert p.returncode == 2, p.stderr
    message = _one_error(p.stderr)
    assert f"$MUJOCO_GL: 'value': '{backend}' cannot render here" in message and "allowed: egl" in message
    assert not (tmp_path / "x.png").exists() and "lola-sim render:" not in p.stderr  # no walk, no progress


@pytest.mark.parametrize("value", ["0", "-1", "abc", ""])
def test_a_numba_thread_count_numba_rejects_is_one_line(value, tmp_path, monkeypatch, capsys):
    """Was (with the JIT build, or the first build of a source change): Numba's ValueError traceback, exit
    1; ``abc`` printed Numba's warning with a traceback in it."""
    monkeypatch.setenv("NUMBA_NUM_THREADS", value)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "flat_walk", "--steps", "1", "--json", "r.json"]) == 2
    assert f"$NUMBA_NUM_THREADS: 'value': got '{value}' (allowed: a whole number >= 1" in _one_error(
        capsys.readouterr().err
    )


def test_aot_asked_for_where_it_cannot_be_built_is_one_line_naming_the_variable(
    tmp_path, monkeypatch, capsys
):
    """Was: ``LOLA_SIM_TICK_BUILD=aot`` with ``CC=/nonexistent`` or no compiler on PATH: RuntimeError
    traceback, exit 1, no result file."""
    monkeypatch.setattr(aot, "extension_path", lambda key: tmp_path / "aot" / f"lola_tick_{key}.so")
    monkeypatch.setattr(aot, "c_compiler", lambda: None)
    monkeypatch.setattr(tick_arguments, "_FALLBACK", [])
    monkeypatch.setenv("LOLA_SIM_TICK_BUILD", "aot")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "flat_walk", "--steps", "1", "--json", "r.json"]) == 2
    message = _one_error(capsys.readouterr().err)
    assert (
        "$LOLA_SIM_TICK_BUILD: 'value': 'aot', but the ahead-of-time tick cannot be had here: no C compiler"
        in (message)
    )
    assert "(allowed: auto" in message


@pytest.mark.parametrize("argv", [["scenarios"], ["bench", "--scenarios", "flat_walk", "--methods", "on"]])
def test_a_deleted_working_folder_is_one_line(argv, tmp_path, monkeypatch, capsys):
    """Was (bench with an absolute --out): ``lola-sim: error: : No such file or directory``, exit 3, from
    an import's look into the missing folder."""
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()
    assert cli.main([*argv, *(["--out", str(tmp_path / "b")] if argv[0] == "bench" else [])]) == 2
    assert "the working folder no longer exists" in _one_error(capsys.readouterr().err)
    assert not (tmp_path / "b").exists()


def _file_below(tmp: Path) -> dict[str, str]:
    (tmp / "afile").write_text("x")
    return {"NUMBA_CACHE_DIR": str(tmp / "afile")}


@pytest.mark.parametrize(
    ("case", "env", "named"),
    [
        ("NUMBA_CACHE_DIR a file", lambda t: _file_below(t), "$NUMBA_CACHE_DIR"),
        (
            "XDG_CACHE_HOME below a file",
            lambda t: {**_file_below(t), "NUMBA_CACHE_DIR": "", "XDG_CACHE_HOME": str(t / "afile" / "sub")},
            "$XDG_CACHE_HOME",
        ),
        (
            "NUMBA_CACHE_DIR a 300-character name",
            lambda t: {"NUMBA_CACHE_DIR": str(t / ("x" * 300))},
            "$NUMBA_CACHE_DIR",
        ),
    ],
)
def test_a_cache_folder_that_cannot_be_written_is_one_line_naming_the_variable(
    case, env, named, tmp_path, monkeypatch, capsys
):
    """Was: "no ahead-of-time tick ([Errno 20] Not a directory ...); using Numba's JIT", and Numba's JIT
    then wrote its cache (79 files) into ``__pycache__`` beside the installed sources."""
    for name, value in env(tmp_path).items():
        monkeypatch.setenv(name, value)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "flat_walk", "--steps", "1", "--json", "r.json"]) == 2
    message = _one_error(capsys.readouterr().err)
    assert f"{named}: 'value': the compiled tick's cache folder" in message and "cannot be written" in message
    assert not (tmp_path / "r.json").exists()
    # No Numba cache beside the sources (their byte code is there after `make setup`: that is no Numba's)
    beside = ROOT / "lola_sim" / "control" / "compiled" / "__pycache__"
    assert not [p.name for p in beside.glob("*.nb[ic]")]


# --- files read back: result rows of a bench folder (figures, merge, bench's resume) -----------------------


@pytest.fixture(scope="module")
def bench_folder(tmp_path_factory) -> Path:
    """A one-run bench folder (flat_walk x constant, 1 step, no figures)."""
    out = tmp_path_factory.mktemp("bench") / "b"
    argv = ["bench", "--scenarios", "flat_walk", "--methods", "constant", "--steps", "1", "--jobs", "1"]
    assert cli.main([*argv, "--no-figures", "--out", str(out)]) == 0
    return out


def _copy(bench: Path, tmp: Path) -> tuple[Path, Path]:
    import shutil

    shutil.copytree(bench, tmp / "b")
    return tmp / "b", tmp / "b" / "runs" / "flat_walk__constant.json"


def _edited(row: Path, field: str, value) -> bytes:
    import json

    data = json.loads(row.read_text())
    data[field] = value
    return json.dumps(data).encode()


ROW_EDITS = [
    ("config a string", lambda row: _edited(row, "config", "text"), "field 'config': got 'text' (allowed"),
    ("config null", lambda row: _edited(row, "config", None), "result field 'config': got None"),
    ("method a number", lambda row: _edited(row, "method", 3.0), "field 'method': got 3.0 (allowed"),
    ("sim_time a string", lambda row: _edited(row, "sim_time", "x"), "field 'sim_time': got 'x' (allowed"),
    ("sim_time a list", lambda row: _edited(row, "sim_time", [1]), "field 'sim_time': got [1]"),
    ("outcome a number", lambda row: _edited(row, "outcome", 12.5), "'outcome': got 12.5 (allowed"),
    ("UTF-16", lambda row: row.read_text().encode("utf-16"), "not a readable result file: 'utf-8' codec"),
    ("a 5000-digit number", lambda row: row.read_bytes().replace(b"{", b'{"x": 1' + b"0" * 5000 + b",", 1),
     "not a readable result file: Exceeds the limit"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "edit", "named"), ROW_EDITS, ids=[c[0] for c in ROW_EDITS])
def test_figures_of_a_row_of_another_type_names_the_file_and_field(
    case, edit, named, bench_folder, tmp_path, capsys
):
    """Was: AttributeError, ValueError, TypeError, UnicodeDecodeError tracebacks from RunResult.from_json."""
    folder, row = _copy(bench_folder, tmp_path)
    row.write_bytes(edit(row))
    (folder / "runs" / "fast_walk__on.json").write_bytes(
        row.read_bytes()
    )  # the figures read fast_walk's rows
    assert cli.main(["figures", str(folder), "--no-dt-exp"]) == 2
    message = _one_error(capsys.readouterr().err)
    assert "fast_walk__on.json: " in message and named in message


@pytest.mark.parametrize(("case", "edit", "named"), ROW_EDITS[:6], ids=[c[0] for c in ROW_EDITS[:6]])
def test_merge_and_resume_take_a_row_of_another_type_as_not_finished(
    case, edit, named, bench_folder, tmp_path, capsys
):
    """Was: merge's AttributeError traceback (``'float' object has no attribute 'replace'``) or a message
    naming the task key only; bench's resume kept the row and failed the same way. Now the row is not
    finished: merge says so (exit 1), the same bench command walks it again (exit 0) and the row is valid."""
    from lola_sim.result import RunResult

    folder, row = _copy(bench_folder, tmp_path)
    row.write_bytes(edit(row))
    assert cli.main(["merge", str(folder), "--out", str(tmp_path / "m")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "no finished row in any folder: flat_walk__constant" in err
    argv = ["bench", "--scenarios", "flat_walk", "--methods", "constant", "--steps", "1", "--jobs", "1"]
    assert cli.main([*argv, "--no-figures", "--out", str(folder)]) == 0, capsys.readouterr().err
    assert RunResult.from_json(row).outcome == "completed"


def _manifest(folder: Path, **changes) -> None:
    import json

    path = folder / "study.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **changes}))


MANIFEST_EDITS = [
    ("kind unknown", {"kind": "nosuch"}, "study.json: unknown study kind 'nosuch'"),
    ("kind a number", {"kind": 3}, "study.json: manifest field 'kind': got 3 (allowed: a string)"),
    ("tasks a string", {"tasks": "abc"}, "study.json: manifest field 'tasks': got 'abc' (allowed: a JSON"),
    ("a task without digest", {"tasks": [{"key": 1}]}, "manifest field 'tasks[0]': got {'key': 1} (allowed"),
    ("settings null", {"settings": None}, "study.json: manifest field 'settings': got None (allowed: a JSON"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "changes", "named"), MANIFEST_EDITS, ids=[c[0] for c in MANIFEST_EDITS])
def test_merge_of_a_manifest_of_other_types_names_the_file(
    case, changes, named, bench_folder, tmp_path, capsys
):
    """Was: TypeError / KeyError tracebacks, or "unknown study kind" without the file."""
    folder, _ = _copy(bench_folder, tmp_path)
    _manifest(folder, **changes)
    assert cli.main(["merge", str(folder), "--out", str(tmp_path / "m")]) == 2
    assert named in _one_error(capsys.readouterr().err)


def test_bench_into_a_folder_whose_manifest_is_a_folder_stops_before_the_runs(bench_folder, tmp_path, capsys):
    """Was: exit 3 ("could not write .../study.json: Is a directory") after deciding what to run."""
    folder, row = _copy(bench_folder, tmp_path)
    (folder / "study.json").unlink()
    (folder / "study.json").mkdir()
    row.unlink()
    argv = ["bench", "--scenarios", "flat_walk", "--methods", "constant", "--steps", "1", "--jobs", "1"]
    assert cli.main([*argv, "--no-figures", "--out", str(folder)]) == 2
    assert "study.json: not a readable study manifest: [Errno 21] Is a directory" in _one_error(
        capsys.readouterr().err
    )
    assert not row.exists()


def test_figures_where_the_figures_folder_is_a_file_is_bad_input(bench_folder, tmp_path, capsys):
    """Was: exit 3, ``.../figures: File exists``."""
    folder, _ = _copy(bench_folder, tmp_path)
    (folder / "figures").write_text("a file")
    assert cli.main(["figures", str(folder), "--no-dt-exp"]) == 2
    assert "DIR/figures" in _one_error(capsys.readouterr().err)


def test_a_scenario_only_lola_walks_given_to_talos_says_whose_legs(tmp_path, monkeypatch, capsys):
    """Was: the foothold's message as for Lola (it named the file and field, not the robot)."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "stairs_18", "--robot", "talos", "--json", "r.json"]) == 2
    message = _one_error(capsys.readouterr().err)
    assert "stairs_18.toml: field 'walk.steps[2]'" in message and "for the robot talos" in message
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("study", ["variations", "zmp-check", "findings"])
def test_a_study_command_interrupted_says_what_finished_is_written(study, monkeypatch, capsys):
    """Was: ``interrupted (SIGINT) before the walk started; nothing written`` and exit 130 from
    ``variations`` after it had written 40 of its scenario files."""
    import importlib

    module = {"variations": "variations", "zmp-check": "zmp_check", "findings": "findings.report"}[study]

    def interrupted(argv, prog):
        raise KeyboardInterrupt("SIGTERM")

    monkeypatch.setattr(importlib.import_module(f"lola_sim.studies.{module}"), "main", interrupted)
    assert cli.main([study]) == 1
    err = capsys.readouterr().err
    assert err == f"lola-sim {study}: interrupted (SIGTERM); what finished is written\n"


def test_findings_stop_at_an_interrupted_run_instead_of_reading_its_recording(monkeypatch):
    """Was: ``findings`` interrupted mid-run read the cut-short recording and said ``error: /tmp/.../off.rrd:
    no scalar series 'joints/left_ankle_pitch/measured'``, exit 2 (bad input)."""
    import types

    from lola_sim.studies.findings import ankle

    monkeypatch.setattr(ankle, "run", lambda config: types.SimpleNamespace(outcome="interrupted", message=""))
    monkeypatch.setattr(
        ankle, "read_recording", lambda path: pytest.fail("read an interrupted run's recording")
    )
    with pytest.raises(KeyboardInterrupt):
        ankle.ankle_step_down()


def test_a_signal_inside_an_extensions_import_mid_command_is_an_interruption(tmp_path, monkeypatch, capsys):
    """Was: ``perf`` given SIGHUP 5 s in (a module importing as it went): ``interrupted (SIGHUP) before the
    walk started; nothing written``, exit 130, with perf's first numbers measured."""
    from lola_sim.studies import perf

    def interrupted(config, progress, command):
        try:
            raise KeyboardInterrupt("SIGHUP")
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(perf, "run_perf", interrupted)
    assert cli.main(["perf", "--out", str(tmp_path / "p")]) == 1
    assert capsys.readouterr().err == "lola-sim: interrupted; what finished is written\n"


# --- a full disk -------------------------------------------------------------------------------------------


@pytest.fixture
def full_disk(tmp_path):
    """A 200 KiB tmpfs filled to its last block (skipped where it cannot be mounted)."""
    full = tmp_path / "full"
    full.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(full)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
    fill = os.open(full / "fill", os.O_WRONLY | os.O_CREAT)
    try:
        while os.write(fill, b"\0" * 4096):
            pass
    except OSError:
        pass
    finally:
        os.close(fill)
    yield full
    subprocess.run(["umount", str(full)], check=False)


def _left(full: Path) -> list[str]:
    return sorted(str(p.relative_to(full)) for p in full.rglob("*") if p.name != "fill")


def test_variations_on_a_full_disk_names_the_file_exit_3(full_disk, capsys):
    """Was: ``lola-sim variations: error: : No space left on device`` (no file named), exit 3."""
    assert cli.main(["variations", "--out", str(full_disk / "v")]) == 3
    message = _one_error(capsys.readouterr().err)
    assert f"could not write {full_disk}/v/" in message and "no space left on the device" in message
    assert all(not Path(p).name.startswith(".") for p in _left(full_disk))


def test_a_render_on_a_full_disk_leaves_no_half_image(full_disk):
    """Was: ``error: : No space left on device`` and a truncated x.png left looking like an image."""
    import numpy as np

    from lola_sim.display.render import RenderConfig, save_image
    from planners.errors import WriteError

    frames = [np.random.default_rng(0).integers(0, 255, (200, 300, 3), dtype=np.uint8)] * 2
    for name in ("x.png", "x.gif"):
        with pytest.raises(
            WriteError, match=f"could not write {full_disk}/{name}: no space left on the device"
        ):
            save_image(frames, RenderConfig(out=full_disk / name))
    assert _left(full_disk) == []


def test_a_recording_that_cannot_be_opened_on_a_full_disk_is_one_line_exit_3(full_disk, tmp_path, capsys):
    """Was: Rerun's ``RuntimeError: Failed to encode LogMsg: ... No space left on device`` traceback."""
    argv = ["run", "flat_walk", "--steps", "1", "--json", str(tmp_path / "r.json")]
    assert cli.main([*argv, "--record", str(full_disk / "r.rrd")]) == 3
    assert f"could not write {full_disk}/r.rrd: no space left on the device" in _one_error(
        capsys.readouterr().err
    )
    assert _left(full_disk) == []


def test_write_text_on_a_full_disk_names_the_file_and_leaves_nothing(full_disk):
    """speed-map's and push-map's reports and scenario files (were: ``error: : No space left on device``)."""
    from lola_sim.output_paths import write_text
    from planners.errors import WriteError

    with pytest.raises(WriteError, match=r"could not write .*/s\.toml: no space left on the device"):
        write_text(full_disk / "s.toml", "x" * 100_000)
    assert _left(full_disk) == []


def test_every_lola_sim_error_pickles_as_it_was():
    """Was: a WriteError in a process pool's worker (perf's long run on a full disk) came back as
    ``TypeError: WriteError.__init__() missing 1 required positional argument`` and BrokenProcessPool."""
    import pickle

    from planners.errors import ConfigError, InfeasibleStep, ReadError, ScenarioError, WriteError

    errors = [
        WriteError("/x.rrd", "no space left on the device"),
        ScenarioError("f.toml", "walk", "bad", "ok"),
    ]
    errors += [
        ConfigError("C", "f", "p", "a"),
        InfeasibleStep(3, 1.0, "why", a=1.0),
        ReadError("r.json", "bad"),
    ]
    for exc in errors:
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc) and back.__dict__ == exc.__dict__
