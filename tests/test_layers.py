"""The package layers of docs/DESIGN_NOTES.md ("Packages and layers"): no module imports a higher layer or a
sibling package, and there is no import circle between modules.

Every import counts: at module level, inside functions (deferred for start-up time) and under
``TYPE_CHECKING``, since each is a dependency a reader has to follow.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Layer of each package (and of the top-level contract modules); a module may import its own package and
#: any lower layer, never a higher one nor another package of its own layer.
LAYERS = {
    "planners": 0,
    "lola_sim.defaults": 1,
    "lola_sim.arguments": 1,
    "lola_sim.result": 1,
    "lola_sim.output_paths": 1,
    "lola_sim.versions": 1,
    "lola_sim.gl_backend": 1,
    "lola_sim.world": 2,
    "lola_sim.control": 3,
    "lola_sim.recording": 3,
    "lola_sim.simulation": 4,
    "lola_sim.display": 5,
    "lola_sim.studies": 6,
    "lola_sim.cli": 7,
}
#: The top-level contract modules form one unit: they may import each other.
CONTRACTS = (
    "lola_sim.defaults",
    "lola_sim.arguments",
    "lola_sim.result",
    "lola_sim.output_paths",
    "lola_sim.versions",
    "lola_sim.gl_backend",
)
#: The package's public face re-exports from the layers below it (lazily, PEP 562).
FACADE = "lola_sim"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _unit(module: str) -> str | None:
    """The layer unit (a package, or the contract modules together) ``module`` belongs to."""
    best = None
    for unit in LAYERS:
        if (module == unit or module.startswith(unit + ".")) and (best is None or len(unit) > len(best)):
            best = unit
    return "lola_sim contracts" if best in CONTRACTS else best


def _layer(unit: str) -> int:
    return LAYERS[CONTRACTS[0] if unit == "lola_sim contracts" else unit]


def _imports(path: Path) -> set[str]:
    """The absolute names of the project modules ``path`` imports (relative imports resolved)."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.add(name)
            found |= {f"{name}.{a.name}" for a in node.names}  # ``from pkg import module``
    return {n for n in found if n.split(".")[0] in ("lola_sim", "planners")}


def _project_modules() -> dict[str, Path]:
    paths = sorted((ROOT / "lola_sim").rglob("*.py")) + sorted((ROOT / "planners").rglob("*.py"))
    return {_module_name(p): p for p in paths}


MODULES = _project_modules()


def _known(name: str) -> str | None:
    """The project module ``name`` refers to (an attribute import resolves to its module), if any."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def test_every_module_belongs_to_a_layer():
    unplaced = [m for m in MODULES if m != FACADE and _unit(m) is None]
    assert not unplaced, f"modules outside every layer of tests/test_layers.py LAYERS: {unplaced}"


def wrong_imports(module: str, imports: set[str]) -> list[str]:
    """The names of ``imports`` that ``module`` may not import: a higher layer, a sibling package, the
    facade."""
    unit, wrong = _unit(module), []
    for name in sorted(imports):
        target = _known(name)
        if target is None:
            continue
        if target == FACADE:
            wrong.append(f"{name} (the facade lola_sim/__init__.py: import the module that defines it)")
            continue
        other = _unit(target)
        if other != unit and _layer(other) >= _layer(unit):
            wrong.append(f"{name} ({other}, layer {_layer(other)})")
    return wrong


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != FACADE))
def test_imports_go_down_the_layers(module):
    wrong = wrong_imports(module, _imports(MODULES[module]))
    assert not wrong, f"{module} ({_unit(module)}, layer {_layer(_unit(module))}) imports {wrong}"


def test_no_import_circle():
    graph = {m: {t for n in _imports(p) if (t := _known(n)) and t != m} for m, p in MODULES.items()}
    # a package's __init__ importing its own modules is not a circle with them
    for m in graph:
        graph[m] = {t for t in graph[m] if not (MODULES[t].name == "__init__.py" and m.startswith(t + "."))}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                return [*stack[stack.index(t) :], t]
            if t not in state and (cycle := visit(t)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import circle: " + " -> ".join(cycle))


def test_the_check_sees_wrong_imports():
    """The rule itself: a tick importing the recorder, a world module the controller, the planners the
    simulator, a study the facade are refused; importing down the layers is not."""
    assert wrong_imports("lola_sim.control.sensors", {"lola_sim.recording.recorder.Recorder"})
    assert wrong_imports("lola_sim.world.scene", {"lola_sim.control.controller"})
    assert wrong_imports("planners.zmp", {"lola_sim.world.model"})
    assert wrong_imports("lola_sim.studies.bench", {"lola_sim"})
    assert not wrong_imports("lola_sim.simulation.runner", {"lola_sim.control.sensors", "lola_sim.recording"})
    assert not wrong_imports("lola_sim.result", {"lola_sim.output_paths.temporary_name"})
