"""Shared fixtures. `small_fmus`: the tiny test FMUs of small_fmus.py, built once per session."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# Import the host's pythonfmu before any FMU is loaded: a loaded pythonfmu FMU
# puts its resources/ (with its own bundled pythonfmu, which has no binaries)
# on the interpreter's path, and a later first `import pythonfmu.builder` would
# get that copy and build FMUs without binaries. Seen on a fresh clone, where
# the real FMUs are built and loaded before the small test FMUs are built.
import pythonfmu.builder  # noqa: F401, E402

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session", autouse=True)
def scratch_cache(tmp_path_factory):
    """Scratch folders (harness.workdirs: extracted FMUs) of the tests and every process
    they start go to a session folder, not the user's cache."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
    yield Path(os.environ["XDG_CACHE_HOME"])
    if old is None:
        del os.environ["XDG_CACHE_HOME"]
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session")
def small_fmus(tmp_path_factory) -> dict[str, Path]:
    from small_fmus import build_all

    return build_all(tmp_path_factory.mktemp("small_fmus"))


@pytest.fixture(scope="session")
def dask_cluster():
    """A local dask.distributed cluster on loopback: 2 worker processes, 1 thread each."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    yield cluster
    cluster.close()
