"""The compiled tick's Numba cache is keyed by the digest of every source it is built from."""

from __future__ import annotations

import numba

import lola_sim.control.compiled as compiled
from lola_sim.control.compiled import kernels, tick


def test_the_cache_folder_is_named_by_the_sources_digest():
    kernels.jit()  # Numba's cache folder is set when the kernels become dispatchers
    digest = compiled.source_digest()
    assert len(digest) == 16
    assert numba.config.CACHE_DIR == str(compiled.cache_dir(digest))
    assert tick.walk_ticks._cache._cache_path.startswith(numba.config.CACHE_DIR)


def test_a_change_to_any_source_changes_the_digest(tmp_path):
    (tmp_path / "lola_sim" / "control" / "compiled").mkdir(parents=True)
    (tmp_path / "planners").mkdir()
    stabilizer = tmp_path / "lola_sim" / "control" / "compiled" / "stabilizer.py"
    force_control = tmp_path / "lola_sim" / "control" / "force_control.py"
    ik_tasks = tmp_path / "planners" / "ik_tasks.py"
    for path in (stabilizer, force_control, ik_tasks):
        path.write_text("X = 1\n")
    before = compiled.source_digest(tmp_path)
    for path in (stabilizer, force_control, ik_tasks):  # a callee, a constant's module, the IK layout
        path.write_text("X = 2\n")
        assert compiled.source_digest(tmp_path) != before, path
        path.write_text("X = 1\n")
        assert compiled.source_digest(tmp_path) == before
    (tmp_path / "planners" / "zmp.py").write_text("Y = 1\n")  # planning code the tick does not compile
    assert compiled.source_digest(tmp_path) == before


def test_the_users_numba_cache_dir_is_kept_as_the_base(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compiled.cache_dir("abc") == tmp_path / "abc"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled.cache_dir("abc") == tmp_path / "xdg" / "lola-sim" / "numba" / "abc"
