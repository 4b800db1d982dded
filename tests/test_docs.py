"""The README and docs/: short, every relative link resolves, the generated pages are current,
the API example runs, and nothing cites a file outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.cli.docs import ports_page
from harness.fmus.build import fmu_names

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
OUTSIDE_NOTES = "MODEL" + "-NOTES"  # the design notes that are not part of the repository


def relative_links(page: Path) -> list[str]:
    return [t for t in LINK.findall(page.read_text())
            if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_the_readme_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


WORD_BUDGET = {"HOSTS.md": 3000, "RESULTS.md": 3000, "PERFORMANCE.md": 3000}  # issue 27, item 7


def words(text: str) -> int:
    return len(re.findall(r"\S+", text))


@pytest.mark.parametrize("name", sorted(WORD_BUDGET))
def test_the_long_pages_stay_within_their_word_budget(name):
    """docs/HOSTS.md, RESULTS.md and PERFORMANCE.md have at most 3,000 words each. A word
    is a run of non-whitespace characters, ``re.findall(r"\\S+", text)`` over the whole file: table
    cells, pipes and code blocks count. What does not fit goes into a table row, a
    generated page (docs/results/) or CHANGELOG.md (history), not into a second copy."""
    count = words((ROOT / "docs" / name).read_text())
    assert count <= WORD_BUDGET[name], f"docs/{name}: {count} words > {WORD_BUDGET[name]}"


def test_the_word_count_counts_tables_and_code():
    assert words("| `mrise check` | a table |\n\n```sh\nx = 1\n```\n") == 12


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    missing = [t for t in relative_links(page) if not (page.parent / t.split("#")[0]).exists()]
    assert not missing, missing


def test_the_link_check_sees_links():
    links = relative_links(ROOT / "README.md")
    assert "docs/img/letter_fig1_positions.png" in links and "docs/RESULTS.md" in links


FENCE = re.compile(r"^```.*?^```", re.M | re.S)
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*$", re.M)


def slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: the link text of links, lower case, every
    character but letters, digits, '_', '-' and spaces dropped, spaces as '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a page's headings (outside code blocks; a repeated one gets -1, -2)."""
    seen: dict[str, int] = {}
    out = set()
    for heading in HEADING.findall(FENCE.sub("", page.read_text())):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_the_anchor_rule_is_githubs():
    assert slug("`mrise check`: the FMU it checks cannot decide the verdict") == \
        "mrise-check-the-fmu-it-checks-cannot-decide-the-verdict"
    assert slug("Non-Python hosts (libcosim, ecos, C masters)") == \
        "non-python-hosts-libcosim-ecos-c-masters"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_to_a_heading_finds_it(page):
    """A link's #anchor names a heading of the page it points to (or of its own page)."""
    missing = []
    for target in LINK.findall(page.read_text()):
        if "#" not in target or re.match(r"[a-z]+:", target):
            continue
        path, anchor = target.split("#", 1)
        linked = page if not path else page.parent / path
        if linked.suffix == ".md" and linked.exists() and anchor not in anchors(linked):
            missing.append(target)
    assert not missing, missing


# A section named in prose or a docstring: PAGE.md, "Its title", PAGE.md ("Its title" or
# [PAGE.md](PAGE.md) ("Its title".
SECTION_REF = re.compile(r'\b([A-Z][A-Z0-9-]*\.md)(?:\]\([^)]*\))?(?:,?\s+\(?|,)"([^"]+)"')


def _words_of(text: str) -> str:
    return " ".join(text.replace("`", "").replace("*", "").lower().split())


def _sections(page: Path) -> list[str]:
    """What a title may name: a heading, a bold lead-in, or the start of a line."""
    text = FENCE.sub("", page.read_text())
    lines = [line.lstrip("#-| ").strip() for line in text.splitlines()]
    return [_words_of(t) for t in (*re.findall(r"\*\*(.+?)\*\*", text), *lines) if t]


def test_every_section_named_by_its_title_exists():
    """The quoted title starts a heading, a bold lead-in or a line of that page (docs/ or
    the top): a section renamed or cut leaves no reference to it behind (CHANGELOG.md names
    sections as they were then)."""
    missing = []
    for source in dict.fromkeys([*SOURCES, *PAGES, *(ROOT / "tests").rglob("*.py")]):
        if source in (Path(__file__), ROOT / "CHANGELOG.md"):  # examples; history's names
            continue
        for page, title in SECTION_REF.findall(source.read_text()):
            linked = next((p for p in (ROOT / "docs" / page, ROOT / page) if p.exists()), None)
            starts = _sections(linked) if linked else []
            if not any(s.startswith(_words_of(title)) for s in starts):
                missing.append(f"{source.relative_to(ROOT)}: {page}, {title!r}")
    assert not missing, missing


def test_the_section_check_sees_references():
    found = SECTION_REF.findall('docs/RESULTS.md, "The claims", MODEL.md ("A real x"), '
                                'CORE-API.md "Sampled" and [SWEEPS.md](SWEEPS.md) ("Results"')
    assert found == [("RESULTS.md", "The claims"), ("MODEL.md", "A real x"),
                     ("CORE-API.md", "Sampled"), ("SWEEPS.md", "Results")]


def test_the_ports_page_is_generated_from_the_registry():
    assert (ROOT / "docs" / "PORTS.md").read_text() == ports_page()


def test_nothing_cites_the_notes_outside_the_repository():
    files = [p for top in ("mrise_fmu", "fmu_src", "harness", "tests", "docs", "scripts")
             for p in (ROOT / top).rglob("*") if p.suffix in (".py", ".md", ".toml")]
    files += [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "pyproject.toml"]
    citing = [str(p.relative_to(ROOT)) for p in files if OUTSIDE_NOTES in p.read_text()]
    assert not citing, citing


SOURCES = [p for top in ("mrise_fmu", "fmu_src", "harness", "docs", "scripts")
           for p in (ROOT / top).rglob("*") if p.suffix in (".py", ".md", ".toml", ".c")]
SOURCES += [ROOT / "README.md", ROOT / "pyproject.toml", ROOT / "Makefile"]
REPO_PATH = re.compile(r"(?<![\w/.-])((?:harness|mrise_fmu|fmu_src|tests|scripts|docs)/[\w/.-]*\w)")
DOTTED = re.compile(r"(?<![\w./])((?:harness|mrise_fmu)(?:\.[A-Za-z_]\w*)+)")
# What docs/ADD-A-*.md tell a contributor to create: named before they exist.
# What the pages ADD-A-CONTROLLER.md and ADD-A-SIGNAL.md have a contributor create.
TO_BE_CREATED = {"mrise_fmu/controllers/pid.py", "mrise_fmu.controllers.pid",
                 "mrise_fmu/kernels/circle.py", "mrise_fmu.kernels.circle",
                 "mrise_fmu/kernels/gust.py", "mrise_fmu.kernels.gust"}
NUMBERS = {w: n for n, w in enumerate(("one", "two", "three", "four", "five", "six", "seven",
                                       "eight", "nine", "ten", "eleven", "twelve"), start=1)}
FMU_COUNT = re.compile(r"\b(" + "|".join(NUMBERS) + r")\b(?: FMI 2\.0 Co-Simulation)? FMUs\b")


def _resolves(dotted: str) -> bool:
    """A module, or an attribute chain on one (``harness.cosim.master.Master``)."""
    import importlib

    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            found: object = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for name in parts[k:]:
            if not hasattr(found, name):
                return False
            found = getattr(found, name)
        return True
    return False


def test_every_path_and_module_the_sources_and_docs_name_exists():
    # Paths in the tests are often ones a test creates; their module names are checked.
    stale = []
    for page in [*SOURCES, *(ROOT / "tests").rglob("*.py")]:
        text = page.read_text()
        if page in SOURCES:
            stale += [f"{page.relative_to(ROOT)}: {m}" for m in REPO_PATH.findall(text)
                      if m not in TO_BE_CREATED and not any(ROOT.glob(m + "*"))]
        stale += [f"{page.relative_to(ROOT)}: {m}" for m in set(DOTTED.findall(text))
                  if m not in TO_BE_CREATED and not _resolves(m)]
    assert not stale, stale


def test_no_page_counts_the_fmus():
    # A count goes stale with the next registered law ("five FMUs" outlived two of them);
    # the pages name the list instead (PORTS.md, generated).
    counted = [(page.name, line) for page in PAGES if page.name != "CHANGELOG.md"
               for line in page.read_text().splitlines()
               if (m := FMU_COUNT.search(line))
               and (NUMBERS[m[1]] == len(fmu_names()) or "build" in line
                    or re.search(r"\ball\b", line))]
    assert not counted, counted


@pytest.mark.slow  # builds and runs the FMUs
def test_the_readme_api_example_runs(capsys):
    source = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.DOTALL)
    assert len(source) == 1
    exec(compile(source[0], "README.md", "exec"), {})  # noqa: S102 - our own example
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[:2] for line in out[:3]] == [["0.0", "ok"], ["0.1", "ok"],
                                                     ["0.2", "ok"]]
    assert out[3].startswith("ok ")


# Each thing said once: no paragraph or long sentence twice across the pages (a page that
# repeated its own first block, another that pointed to itself for its details).
PROSE = [p for p in PAGES if p.name not in ("CHANGELOG.md", "PORTS.md")]


def _paragraphs(page: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.DOTALL)
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", text)]


def _repeated(pages: list[Path]) -> list[str]:
    seen: dict[str, str] = {}
    repeated = []
    for page in pages:
        for paragraph in _paragraphs(page):
            pieces = [paragraph] + re.split(r"(?<=\.)\s+", paragraph)
            for piece in dict.fromkeys(p for p in pieces if len(p) >= 80
                                       and not p.startswith("|")):
                if piece in seen:
                    repeated.append(f"{page.name} repeats {seen[piece]}: {piece[:80]}...")
                seen.setdefault(piece, page.name)
    return repeated


def test_no_page_repeats_a_paragraph_or_points_to_itself():
    assert not _repeated(PROSE), _repeated(PROSE)
    to_itself = [p.name for p in PROSE if re.search(rf"`docs/{re.escape(p.name)}`", p.read_text())]
    assert not to_itself, to_itself


def test_the_repetition_check_sees_a_repeated_sentence(tmp_path):
    sentence = ("Rows go to DIR/runs.csv as the runs finish; a killed sweep resumes without "
                "losing a run.")
    (tmp_path / "A.md").write_text(f"# A\n\n{sentence} More.\n")
    (tmp_path / "B.md").write_text(f"# B\n\nFirst. {sentence}\n")
    assert _repeated([tmp_path / "A.md", tmp_path / "B.md"]) == [
        f"B.md repeats A.md: {sentence[:80]}..."]


def test_docs_readme_is_the_index_of_every_page():
    """docs/README.md: one row per page of docs/ (and its reader), no page left out."""
    index = (ROOT / "docs" / "README.md").read_text()
    rows = [line for line in index.splitlines() if line.startswith("| [")]
    listed = [LINK.search(row)[1] for row in rows]
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md") if p.name != "README.md")
    assert sorted(t for t in listed if "/" not in t) == pages
    assert all(len([c for c in row.split("|") if c.strip()]) == 3 for row in rows), rows
