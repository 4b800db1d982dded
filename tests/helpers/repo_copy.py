"""A copy of the repository to follow a doc page in, and commands run there with its own
packages (the doc-following tests of docs/ADD-A-CONTROLLER.md and docs/ADD-A-SIGNAL.md)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def copy_repository(dest: Path) -> Path:
    """The repository's sources in `dest` (no git, venv, builds, outputs or caches)."""
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "out", "__pycache__", "*.egg-info", ".pytest_cache",
        ".ruff_cache"))
    return dest


def run_in(repo: Path, args: list[str], expect: int = 0) -> subprocess.CompletedProcess:
    """``python *args`` in `repo` with its packages first; a failure names the failed tests
    and shows the output's ends."""
    env = {**os.environ, "PYTHONPATH": str(repo)}  # the copy's packages, not this checkout's
    done = subprocess.run([sys.executable, *args], cwd=repo, env=env, capture_output=True,
                          text=True, timeout=1800)
    if done.returncode != expect:
        summary = [line for line in done.stdout.splitlines()
                   if line.startswith(("FAILED", "ERROR"))]
        pytest.fail("\n".join([f"{args}: exit {done.returncode}", *summary,
                               done.stdout[-3000:], done.stderr[-3000:]]), pytrace=False)
    return done


def fast_checks(repo: Path) -> None:
    """make test-fast in `repo`: ruff and the tests not marked slow."""
    run_in(repo, ["-m", "ruff", "check", "."])
    run_in(repo, ["-m", "pytest", "-q", "-m", "not slow", "-p", "no:cacheprovider"])


def run_commands(repo: Path, block: str, shorten: list[str]) -> None:
    """Each `mrise ...` line of a page's sh `block` (comments cut) in `repo`, with `shorten`
    appended (a sweep: one cell on one worker)."""
    for command in block.splitlines():
        argv = command.split("#")[0].split()[1:]
        if argv[0] == "sweep":
            argv += ["--unc", "0", "--magnitude", "1", "--workers", "1"]
        run_in(repo, ["-m", "harness.cli", *argv, *shorten])


def load_metrics(repo: Path, outs: tuple[str, ...]) -> dict[str, dict]:
    """Each run folder's metrics.json, by folder."""
    return {out: json.loads((repo / out / "metrics.json").read_text()) for out in outs}
