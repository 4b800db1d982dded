"""Shared fixtures, and the `slow` marker kept honest.

Tests under tests/core/ need only the core (numpy): the FMI stack (fmpy,
pythonfmu) is imported here only when the session collected a test outside it.
Every test that builds FMUs, starts a cluster or compiles a loop beyond the letter's is
marked `slow` (and the figures of the generated range-edge runs, docs/CONTRIBUTING.md);
`make test-fast` deselects them. Three checks keep the marker true: a test that uses a
fixture of SLOW_FIXTURES without it is refused at collection, and one that loads or builds
an FMU (fmus_only_in_slow_tests) or loads another compiled loop
(letter_loops_only_in_fast_tests) without it fails.
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "tests" / "core"
NUMBA_CACHE = ROOT / "build" / "numba"
pytest_plugins = ["tests.helpers.cpu_time"]  # --cpu-durations=N
SLOW_FIXTURES = {"small_fmus", "built_fmus", "built_fmus3", "unpacked", "checked",
                 "dask_cluster", "followed_repo"}
# Session fixtures too costly to make once per pytest-xdist worker (see shared_group).
SHARED_SESSION_FIXTURES = {"followed_repo"}


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--fmus", metavar="DIR", default=None,
                     help="test the FMUs in DIR (also MRISE_FMUS=DIR) instead of building them")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "xdist_group(name): run in one pytest-xdist worker "
                            "(added by shared_group)")
    # The compiled engine's numba cache: build/numba in the checkout (unless NUMBA_CACHE_DIR
    # is set), kept between sessions as the FMUs in build/fmus are, so each law's loop is
    # compiled once per checkout and source version (mrise_fmu.compiled.cache names the
    # folder by a hash of the sources), by this process or any it starts, not once per
    # session nor in the user's cache. Set before collection: the engine reads it on import.
    if "NUMBA_CACHE_DIR" not in os.environ:
        os.environ["NUMBA_CACHE_DIR"] = str(NUMBA_CACHE)
        config.add_cleanup(lambda: os.environ.pop("NUMBA_CACHE_DIR", None))


def pytest_collection_finish(session: pytest.Session) -> None:
    if any(CORE not in Path(item.path).parents for item in session.items):
        # Import the host's pythonfmu before any FMU is loaded: a loaded pythonfmu FMU
        # puts its resources/ (with its own bundled pythonfmu, which has no binaries) on
        # the interpreter's path, and a later first `import pythonfmu.builder` would get
        # that copy and build FMUs without binaries. Seen on a fresh clone, where the
        # real FMUs are built and loaded before the small test FMUs are built.
        import pythonfmu.builder  # noqa: F401


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        uses = SLOW_FIXTURES & set(getattr(item, "fixturenames", ()))
        if uses and item.get_closest_marker("slow") is None:
            raise pytest.UsageError(f"{item.nodeid} uses {', '.join(sorted(uses))}: "
                                    "mark it @pytest.mark.slow")
        group = shared_group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


def shared_group(item: pytest.Item) -> str | None:
    """Under pytest-xdist (`make test`: -n 2 --dist loadgroup), the tests that share a costly
    fixture run in one worker, so it is made once: a module-scoped fixture's tests by module,
    the followed copy of the repository's by name. None: any worker."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return None
    for name in item.fixturenames:
        definitions = info.name2fixturedefs.get(name)
        if not definitions:
            continue
        if name in SHARED_SESSION_FIXTURES:
            return name
        if definitions[-1].scope == "module":
            return item.module.__name__
    return None


@pytest.fixture(autouse=True)
def fmus_only_in_slow_tests(request, monkeypatch):
    """A test not marked `slow` that loads an FMU (fmpy's FMU classes) or builds the project's
    FMUs fails, naming itself: the marker stays true whatever fixture the test uses (or none),
    so `make test-fast` never builds or runs FMUs."""
    if request.node.get_closest_marker("slow") is not None or CORE in request.node.path.parents:
        return
    import fmpy.fmi1

    from harness.fmus import cache

    def refuse(*args, **kwargs):
        pytest.fail(f"{request.node.nodeid} loads or builds FMUs: mark it @pytest.mark.slow",
                    pytrace=False)

    monkeypatch.setattr(fmpy.fmi1._FMU, "__init__", refuse)
    monkeypatch.setattr(cache, "_build_in_child", refuse)


@cache
def letter_loops() -> frozenset[str]:
    """The generated modules the fast tier may load: the compiled engine's loop of every law
    of the package's registry it compiles (``Controller.compiles``; the built-in laws share
    one module; a law a test or a page adds is not one of them), with the letter's signals,
    and the batch engine's for the letter's law with the command filter."""
    from mrise_fmu.compiled import arguments, batch, engine
    from mrise_fmu.compiled import module as compiled_module
    from mrise_fmu.controllers import CONTROLLERS, controller
    from mrise_fmu.experiment import Experiment

    names = set()
    letter = Experiment()
    # The package's own laws only: a law a test registers before the first call (a module
    # fixture, a page followed) would otherwise pass as one of the fast tier's.
    for name in [c.name for c in CONTROLLERS.values()
                 if c.compiles and c.law.__name__.startswith("mrise_fmu.")]:
        run = letter.with_changes(controller=name)
        args = arguments.loop_arguments(run)
        layout, law = compiled_module.Layout.of(args), controller(name).law
        engine.loop_module(run, layout)  # the law's functions made jitable, as a run does
        names.add(compiled_module.module_name(law, layout)[0])
        if name == letter.controller:
            names.add(batch.module_name(law, layout, letter.substeps,
                                        batch.modes_of(law, args))[0])
    return frozenset(names)


@pytest.fixture(autouse=True)
def letter_loops_only_in_fast_tests(request, monkeypatch):
    """A test not marked `slow` that loads a compiled loop other than those of letter_loops
    (a law of its own, other signals or another set-up is a module numba compiles on its
    own, 5-25 s of CPU on a clean clone) fails, naming itself and the loop: on a clean clone
    the fast tier compiles those (two, for the built-in laws), whichever tests it runs."""
    if request.node.get_closest_marker("slow") is not None or CORE in request.node.path.parents:
        return
    try:
        from mrise_fmu.compiled import module as compiled_module
    except ImportError:  # no numba: no compiled loop either
        return
    allowed, load_text = letter_loops(), compiled_module.load_text

    def checked(name, text, folder):
        if name not in allowed:
            pytest.fail(f"{request.node.nodeid} loads the compiled loop {name}, not one of "
                        "the fast tier's (letter_loops): mark it @pytest.mark.slow", pytrace=False)
        return load_text(name, text, folder)

    monkeypatch.setattr(compiled_module, "load_text", checked)


@pytest.fixture(scope="session", autouse=True)
def scratch_cache(tmp_path_factory):
    """Scratch folders (harness.fmus.workdirs: extracted FMUs) of the tests and every process
    they start go to a session folder, not the user's cache."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
    yield Path(os.environ["XDG_CACHE_HOME"])
    if old is None:
        del os.environ["XDG_CACHE_HOME"]
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session", autouse=True)
def project_fmus(request, scratch_cache):
    """The project's FMI 2.0 FMUs built (or found current) before the first test, when the
    session runs slow tests and no --fmus: every test and every process it starts then
    finds them in build/fmus (harness.fmus.cache, one build per source hash under a file
    lock), and no test's captured stderr holds the build's line. The FMI 3.0 twins are
    built by the first test that asks for them (built_fmus3, ensure_fmus)."""
    if not any(item.get_closest_marker("slow") for item in request.session.items):
        return
    from tests.helpers.fmu_fixtures import given_fmus

    if given_fmus(request.config) is None:
        from harness.fmus import DEFAULT_DIR
        from harness.fmus.cache import ensure_fmus

        ensure_fmus(DEFAULT_DIR)


@pytest.fixture
def no_figures(monkeypatch):
    """`mrise run` without its four PNG figures (about 2 s of CPU a run, 7 s compared), for
    a test whose promise is not the figures: everything else of the run is written as
    always. The figures have their own tests (tests/results, tests/cli/test_run_streaming.py,
    tests/cli/test_run_cli.py)."""
    import harness.cli.run as run

    monkeypatch.setattr(run, "write_figures", lambda *args, **kwargs: [])


@pytest.fixture(scope="session")
def small_fmus(tmp_path_factory) -> dict[str, Path]:
    """The tiny test FMUs of tests/helpers/small_fmus.py, built once per session."""
    from tests.helpers.small_fmus import build_all

    return build_all(tmp_path_factory.mktemp("small_fmus"))


@pytest.fixture(scope="session")
def followed_repo(tmp_path_factory):
    """One copy of the repository with docs/ADD-A-CONTROLLER.md and docs/ADD-A-SIGNAL.md
    followed (tests/helpers/repo_copy.py), shared by both pages' tests."""
    from tests.helpers.repo_copy import followed_repository

    return followed_repository(tmp_path_factory.mktemp("followed") / "repo")
