"""The import graph of the code: no cycle, and imports only go down the layers.

core (mrise_fmu) <- slaves (fmu_src) <- harness.fmus <- harness.cosim <- harness.interop
<- harness.studies <- harness.results <- harness.bench <- harness.cli

The graph is read from the source (ast), so no module is imported to check it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("mrise_fmu", "fmu_src", "harness.fmus", "harness.cosim", "harness.interop",
          "harness.studies", "harness.results", "harness.bench", "harness.cli")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    found = {}
    for top in ("mrise_fmu", "fmu_src", "harness"):
        for path in sorted((ROOT / top).rglob("*.py")):
            found[module_name(path)] = path
    return found


MODULES = modules()
# The slave scripts import each other as top-level modules (their folder is the FMU's path).
SLAVES = {name.split(".")[1]: name for name in MODULES if name.startswith("fmu_src.")}


def resolve(name: str) -> str | None:
    """The module of ours that `name` (dotted) lands in, or None for third-party modules."""
    if name.split(".")[0] in SLAVES:
        return SLAVES[name.split(".")[0]]
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str, path: Path) -> set[str]:
    """Every module of ours imported anywhere in the file (also inside functions)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    targets: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # `from pkg import sub` imports the module pkg.sub when there is one
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                     for a in node.names]
        else:
            continue
        targets |= {t for n in names if (t := resolve(n)) is not None and t != module}
    return targets


GRAPH = {m: imports_of(m, p) for m, p in MODULES.items()}


def layer(module: str) -> int:
    for rank in range(len(LAYERS) - 1, -1, -1):
        if module == LAYERS[rank] or module.startswith(LAYERS[rank] + "."):
            return rank
    raise AssertionError(f"{module} is in no layer: put it in one of {', '.join(LAYERS)}")


def test_every_module_is_in_a_layer():
    for module in MODULES:
        if module != "harness":  # the namespace of the layers
            layer(module)


def test_imports_only_go_down():
    upward = [f"{m} (layer {LAYERS[layer(m)]}) imports {t} (layer {LAYERS[layer(t)]})"
              for m, targets in GRAPH.items() if m != "harness"
              for t in sorted(targets) if t != "harness" and layer(t) > layer(m)]
    assert not upward, "\n".join(upward)


def test_no_import_cycle():
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    cycles: list[str] = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(GRAPH[m]):
            if state.get(t) == 1:
                cycles.append(" -> ".join([*path[path.index(t):], t]))
            elif t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("source, target", [("harness.cosim.recorder", "harness.cosim.master"),
                                            ("harness.fmus.build", "harness.fmus.cache"),
                                            ("harness.cosim.wiring", "harness.fmus.build")])
def test_the_former_cycles_stay_broken(source, target):
    assert target not in GRAPH[source]


def test_the_checker_sees_imports_inside_functions_and_relative_ones():
    # A check that finds nothing must be able to find something.
    assert "harness.cosim.master" in GRAPH["harness.cosim.experiment"]
    assert "mrise_fmu.params" in GRAPH["mrise_fmu.controllers"]  # from ..params import
    assert "harness.fmus.cache" in GRAPH["harness.cosim.experiment"]  # inside a method
    assert "fmu_src.mrise_slave_base" in GRAPH["fmu_src.mrise_quadrotor_plant"]


# One experiment type (issue 21): mrise_fmu.experiment.Experiment describes an experiment;
# these names were the other descriptions of the same fields and must not come back.
FORMER_EXPERIMENT_TYPES = ("Scenario", "LetterScenario", "LetterCase", "SweepScenario")


def experiment_types() -> set[tuple[str, str]]:
    """(module, class name) of every class named like a former experiment description."""
    return {(module, node.name) for module, path in MODULES.items()
            for node in ast.walk(ast.parse(path.read_text(), str(path)))
            if isinstance(node, ast.ClassDef) and node.name in FORMER_EXPERIMENT_TYPES}


def test_one_experiment_type():
    assert experiment_types() == set()
    classes = {(m, n.name) for m, p in MODULES.items()
               for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.ClassDef)}
    assert [m for m, name in classes if name == "Experiment"] == ["mrise_fmu.experiment"]


def test_the_guard_sees_a_second_experiment_type(tmp_path, monkeypatch):
    path = tmp_path / "again.py"
    path.write_text("from dataclasses import dataclass\n\n@dataclass\nclass LetterCase:\n"
                    "    unc: float = 0.2\n")
    module = f"harness.cosim.{path.stem}"  # a module of the cosim layer, written here
    monkeypatch.setitem(MODULES, module, path)
    assert (module, "LetterCase") in experiment_types()
