"""The README's commands, snippet, scenario example and generated numbers stay true."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from lola_sim import load_scenario
from lola_sim.studies.docs_sync import ROOT, SECTIONS, synced

README = (ROOT / "README.md").read_text()


def _code_blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def test_readme_starts_with_the_demo_and_test_commands_and_ci_calls_the_test_command():
    first = _code_blocks("bash")[0]
    assert [line.split()[:2] for line in first.strip().splitlines()] == [["make", "demo"], ["make", "test"]]
    assert README.index("make demo") < README.index("## ")
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_readme_python_snippet_runs_and_writes_its_result_and_recording(tmp_path, monkeypatch):
    snippet, _, _ = _code_blocks("python")
    monkeypatch.chdir(tmp_path)
    exec(compile(snippet, "README.md", "exec"), {})
    result = json.loads((tmp_path / "out/api/result.json").read_text())
    assert result["scenario"] == "platform_12_5"
    assert result["method"] == "on"
    assert result["outcome"] == "completed"
    assert (tmp_path / "out/api/run.rrd").stat().st_size > 0


@pytest.mark.slow
def test_readme_sweep_example_walks_its_grid_into_its_folder(tmp_path):
    _, example, _ = _code_blocks("python")
    # In a fresh interpreter: the process pool's workers are spawned from it.
    command = [sys.executable, "-c", example]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["flat_walk__on__max_steps=2 completed 2",
                                        "flat_walk__on__max_steps=2,n_steps=3 completed 3"]  # fmt: skip
    assert (tmp_path / "out/my_sweep/study.json").is_file()


def test_readme_strategy_example_registers_a_method_that_walks(tmp_path):
    _, _, example = _code_blocks("python")
    # In a fresh interpreter: the example registers a method, which must not leak into the other tests.
    command = [sys.executable, "-c", example]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("completed "), done.stdout


def test_readme_scenario_example_loads_and_takes_heights_from_its_stairs(tmp_path):
    (example,) = _code_blocks("toml")
    path = tmp_path / "stairs.toml"
    path.write_text(example)
    scenario = load_scenario(path)
    assert len(scenario.steps) == 8
    heights = sorted({box.height for box in scenario.terrain.boxes})
    assert heights == pytest.approx([0.10, 0.20])


@pytest.mark.parametrize("name", sorted(SECTIONS))
def test_readme_generated_sections_hold_exactly_the_committed_reports(name):
    assert f"<!-- generated:{name} " in README
    assert (ROOT / SECTIONS[name]).is_file(), f"{SECTIONS[name]} missing: run `make docs`"
    assert synced(README) == README, "README.md is out of date: run `make docs`"


def test_readme_links_point_to_files_that_exist():
    links = re.findall(r"\]\(([^)#:]+)\)", README)
    assert links, "the README links nothing"
    missing = [link for link in links if not (ROOT / link).exists()]
    assert not missing, missing


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_design_notes_contents_list_every_section_and_link_to_it():
    notes = (ROOT / "docs" / "DESIGN_NOTES.md").read_text()
    contents, _, body = notes.partition("\n## ")
    headings = re.findall(r"^## (.+)$", "## " + body, flags=re.M)
    links = re.findall(r"\]\(#([^)]+)\)", contents)
    assert sorted(links) == sorted(_anchor(h) for h in headings)
