"""The README and docs/: short, every relative link resolves, the generated pages are current,
the API example runs, and nothing cites a file outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.cli.docs import ports_page

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
OUTSIDE_NOTES = "MODEL" + "-NOTES"  # the design notes that are not part of the repository


def relative_links(page: Path) -> list[str]:
    return [t for t in LINK.findall(page.read_text())
            if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_the_readme_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    missing = [t for t in relative_links(page) if not (page.parent / t.split("#")[0]).exists()]
    assert not missing, missing


def test_the_link_check_sees_links():
    links = relative_links(ROOT / "README.md")
    assert "docs/img/letter_fig1_positions.png" in links and "docs/RESULTS.md" in links


def test_the_ports_page_is_generated_from_the_registry():
    assert (ROOT / "docs" / "PORTS.md").read_text() == ports_page()


def test_nothing_cites_the_notes_outside_the_repository():
    files = [p for top in ("mrise_fmu", "fmu_src", "harness", "tests", "docs", "scripts")
             for p in (ROOT / top).rglob("*") if p.suffix in (".py", ".md", ".toml")]
    files += [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "pyproject.toml"]
    citing = [str(p.relative_to(ROOT)) for p in files if OUTSIDE_NOTES in p.read_text()]
    assert not citing, citing


@pytest.mark.slow  # builds and runs the FMUs
def test_the_readme_api_example_runs(capsys):
    source = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.DOTALL)
    assert len(source) == 1
    exec(compile(source[0], "README.md", "exec"), {})  # noqa: S102 - our own example
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[:2] for line in out[:3]] == [["0.0", "ok"], ["0.1", "ok"],
                                                     ["0.2", "ok"]]
    assert out[3].startswith("ok ")
