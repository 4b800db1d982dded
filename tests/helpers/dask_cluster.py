"""The tests' dask.distributed cluster: worker processes on loopback."""

from __future__ import annotations

from typing import Any


def local_cluster(workers: int) -> Any:
    """A LocalCluster of ``workers`` processes, 1 thread each, on 127.0.0.1. Its scheduler's
    HTTP server takes a free port: with ``dashboard_address=None`` it still binds 8787, so two
    clusters at once (two xdist workers) warned "Port 8787 is already in use"."""
    import distributed

    return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    host="127.0.0.1", dashboard_address="127.0.0.1:0")
