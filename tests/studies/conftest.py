"""The studies' fixtures."""

from __future__ import annotations

import pytest

from tests.helpers.dask_cluster import local_cluster


@pytest.fixture(scope="package")
def dask_cluster():
    """A local dask.distributed cluster on loopback: 2 worker processes, 1 thread each, shut
    down after the last test of tests/studies (idle workers keep using CPU)."""
    pytest.importorskip("distributed")
    cluster = local_cluster(2)
    yield cluster
    cluster.close()
