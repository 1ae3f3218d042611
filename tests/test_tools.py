"""The developer tools in tools/: the plan digest and the result comparison find a change, only a change."""

import importlib.util
import json
from pathlib import Path

import numpy as np

TOOLS = Path(__file__).parents[1] / "tools"


def _tool(name: str):
    spec = importlib.util.spec_from_file_location(f"tools_{name}", TOOLS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_plan_digest_is_equal_for_the_same_plans_and_finds_one_changed_sample(tmp_path, capsys):
    digest = _tool("plan_digest")
    a, b, c = (str(tmp_path / f"{n}.npz") for n in "abc")
    for path in (a, b):
        assert digest.main([path, "--scenarios", "flat_walk", "--methods", "on"]) == 0
    assert digest.main(["--compare", a, b]) == 0  # two runs: the same, the solver's timing left out
    arrays = dict(np.load(a))
    key = next(k for k in arrays if k.endswith("/com0"))
    arrays[key] = arrays[key].copy()
    arrays[key][10, 0] = np.nextafter(arrays[key][10, 0], np.inf)  # one bit of one sample
    np.savez_compressed(c, **arrays)
    capsys.readouterr()
    assert digest.main(["--compare", a, c]) == 1
    assert f"differs: {key}" in capsys.readouterr().out


def test_the_result_comparison_leaves_out_timings_and_names_what_differs(tmp_path, capsys):
    compare = _tool("compare_results")
    from lola_sim.result import TIMING_FIELDS

    result = {"outcome": "completed", "sim_time": 3.3, TIMING_FIELDS[0]: 1.0, "extra": {"ticks": 3320}}
    other = {**result, TIMING_FIELDS[0]: 2.0}
    paths = [tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"]
    for path, data in zip(paths, (result, other, {**other, "extra": {"ticks": 3321}}), strict=True):
        path.write_text(json.dumps(data))
    assert compare.main([str(paths[0]), str(paths[1])]) == 0
    assert compare.main([str(paths[0]), str(paths[2])]) == 1
    assert "/extra/ticks: 3320 / 3321" in capsys.readouterr().out
