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


def test_core_tests_import_only_the_core():
    for path in sorted(Path(__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad = [n for n in names if n.split(".")[0] in (*FMI_STACK, "tests")]
            assert not bad, f"{path.name} imports {bad}"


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

