"""The core is plain Python and numpy: importing it loads no FMI stack, and its tests need none."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FMI_STACK = ("fmpy", "pythonfmu", "harness", "libcosimpy", "matplotlib", "distributed")


def test_importing_every_core_module_loads_no_fmi_stack():
    modules = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                     for p in (ROOT / "mrise_fmu").rglob("*.py"))
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            f"print(sorted({{n.split('.')[0] for n in sys.modules}} & set({FMI_STACK!r})))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, check=True)
    assert done.stdout.strip() == "[]", done.stdout


def _imports(path: Path) -> list[str]:
    return [n for node in ast.walk(ast.parse(path.read_text()))
            for n in ([a.name for a in node.names] if isinstance(node, ast.Import)
                      else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])]


def _stack_imports(path: Path, seen: set[Path]) -> list[str]:
    """The FMI-stack modules `path` imports, directly or through the test helpers it
    imports (a helper is allowed only while it, too, imports nothing of the stack)."""
    bad = []
    for name in _imports(path):
        if name.split(".")[0] in FMI_STACK:
            bad.append(name)
        elif name.split(".")[0] == "tests":
            helper = ROOT.joinpath(*name.split(".")).with_suffix(".py")
            if not helper.is_file():
                bad.append(name)  # a package or conftest: not a plain helper module
            elif helper not in seen:
                seen.add(helper)
                bad += [f"{name} -> {b}" for b in _stack_imports(helper, seen)]
    return bad


def test_core_tests_import_only_the_core():
    for path in sorted(Path(__file__).parent.glob("*.py")):
        bad = _stack_imports(path, set())
        assert not bad, f"{path.name} imports {bad}"


def test_the_import_check_follows_test_helpers(tmp_path, monkeypatch):
    helpers = tmp_path / "tests" / "helpers"
    helpers.mkdir(parents=True)
    (helpers / "clean.py").write_text("import numpy\n")
    (helpers / "dirty.py").write_text("from harness.cosim import master\n")
    probe = tmp_path / "probe.py"
    probe.write_text("from tests.helpers.clean import x\nfrom tests.helpers.dirty import y\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert _stack_imports(probe, set()) == ["tests.helpers.dirty -> harness.cosim"]


def test_a_core_only_session_does_not_import_the_fmi_stack(tmp_path):
    probe = tmp_path / "conftest_probe.py"
    probe.write_text("import sys\n\ndef pytest_sessionfinish(session):\n"
                     "    print('LOADED', sorted({n.split('.')[0] for n in sys.modules} & "
                     "{'fmpy', 'pythonfmu'}))\n")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-p", "conftest_probe", "-s", "tests/core/test_controllers.py"],
                          capture_output=True, text=True, cwd=ROOT, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "LOADED []" in done.stdout, done.stdout[-2000:]

