"""Where a sweep's runs execute: in this process, a local process pool, or a Dask cluster.

All executors take a *runner factory*: a picklable, hashable, zero-argument callable (a frozen
dataclass) that builds a :class:`~.sweep.CaseRunner`. Building it is the expensive part
(extracting and instantiating the FMU set), so every worker process builds it once and reuses
it for all the cases it gets (the runner resets its FMUs between runs). Every run goes through
:func:`.sweep.run_case`, so a given case gives the same row whichever executor ran it.

Failures never stop a sweep: an exception in a run, a runner that cannot be built, or a worker
process that dies in native code each become an ``error`` row for the case concerned.
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import os
import shutil
import signal
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from harness.fmus import workdirs
from harness.studies import pool_size
from harness.studies.lifecycle import die_with_parent
from harness.studies.sweep import Case, CaseRunner, Executor, Row, error_row, run_case

RunnerFactory = Callable[[], CaseRunner]


class ExecutorError(RuntimeError):
    """The executor itself cannot work (e.g. the Dask scheduler cannot be reached)."""


class ClusterLostError(ExecutorError):
    """The cluster went away mid-sweep (scheduler gone, or no worker left): the finished
    runs are stored, the others are not run (a resume runs them)."""


@dataclass(frozen=True)
class ExecutorSettings:
    """How to execute a sweep: ``scheduler`` (a Dask address) wins over ``workers``."""

    workers: int | None = None  # None: chosen per sweep (harness.studies.pool_size)
    scheduler: str | None = None

    def oversubscription(self) -> str | None:
        """A warning when more than twice as many local workers as cores are asked for:
        they only add memory (each holds its own FMU set), not speed."""
        cores = default_workers()
        if self.scheduler or self.workers is None or self.workers <= 2 * cores:
            return None
        return (f"--workers {self.workers} is more than twice the {cores} core(s) this "
                f"process may use; the extra workers add memory, not speed")


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def make_executor(settings: ExecutorSettings, factory: RunnerFactory) -> Executor:
    if settings.scheduler:
        executor = DaskExecutor(factory, settings.scheduler)
        executor.check_reachable()  # before the sweep writes anything
        return executor
    if settings.workers is not None and settings.workers < 1:
        raise ValueError(f"workers: must be >= 1, got {settings.workers}")
    return ProcessExecutor(factory, settings.workers)


def _setup_message(exc: BaseException) -> str:
    return f"runner setup failed: {type(exc).__name__}: {exc}"


class SerialExecutor:
    """Runs the cases one after the other in this process (debugging, tests, one core)."""

    def __init__(self, factory: RunnerFactory) -> None:
        self.factory = factory

    def run(self, cases: Sequence[Case]) -> Iterator[Row]:
        if not cases:
            return
        try:
            runner = self.factory()
        except Exception as exc:  # noqa: BLE001 - reported per case, like the other executors
            for case in cases:
                yield error_row(case, _setup_message(exc))
            return
        try:
            for case in cases:
                yield run_case(runner, case)
        finally:
            close = getattr(runner, "close", None)
            if callable(close):
                close()


# Process pool -------------------------------------------------------------------
# Module-level state of a pool worker process, set once by the initializer.
_RUNNER: CaseRunner | None = None
_SETUP_ERROR: str | None = None
_MARKS: Path | None = None


def _mark_path() -> Path | None:
    return None if _MARKS is None else _MARKS / str(os.getpid())


def _end_worker() -> None:
    """End this pool worker, cleanly: its mark and its scratch folder (extracted FMUs) go.

    The pool terminates the surviving workers when one dies: they remove their mark so
    that only the worker that really crashed points at its case."""
    path = _mark_path()
    if path is not None:
        with contextlib.suppress(OSError):
            path.unlink()
    workdirs.cleanup()
    os._exit(0)


def _on_sigterm(signum: int, frame: object) -> None:
    _end_worker()


def _init_worker(factory: RunnerFactory, marks: str, parent_pid: int) -> None:
    global _RUNNER, _SETUP_ERROR, _MARKS
    _MARKS = Path(marks)
    # Ctrl-C reaches the whole process group; the parent alone decides what to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    # A killed sweep leaves no orphan simulations behind (see harness.studies.lifecycle).
    die_with_parent(parent_pid, _end_worker)
    try:
        # A factory may make its runner differently in a worker of its own (in_worker: the
        # process runs nothing else); Dask's workers are shared, they call the factory.
        _RUNNER = getattr(factory, "in_worker", factory)()
    except Exception as exc:  # noqa: BLE001 - every case of this worker reports it
        _SETUP_ERROR = _setup_message(exc)


def _pool_task(case: Case) -> Row:
    mark = _mark_path()
    if mark is not None:
        mark.write_text(case.case_id)
    try:
        if _RUNNER is None:
            return error_row(case, _SETUP_ERROR or "runner not initialised")
        return run_case(_RUNNER, case)
    finally:
        if mark is not None:
            with contextlib.suppress(OSError):
                mark.unlink()


CRASH_MESSAGE = ("worker process died while running this case (a crash in native code, "
                 "out of memory, or killed)")


class ProcessExecutor:
    """A pool of ``workers`` processes, each with its own runner built once (None: as many
    as pay for their start-up, chosen per run from its cases: harness.studies.pool_size).

    Workers are spawned, not forked: a fork would copy whatever FMUs, threads or Dask clients
    the parent holds. When a worker dies in native code, the case it was running (found from
    the mark file it writes before each run) is recorded as an error and a fresh pool takes
    the remaining cases. Each pool records its start-up and its runs' time per step for the
    next choice.
    """

    max_pool_restarts = 20
    window_per_worker = 4  # cases submitted ahead of each worker

    def __init__(self, factory: RunnerFactory, workers: int | None = None) -> None:
        self.factory = factory
        self.requested = workers
        self.workers = workers or default_workers()  # the last run's pool size
        self.startup_s: float | None = None  # the last pool's start-up (to its first row)

    def run(self, cases: Sequence[Case]) -> Iterator[Row]:
        pending = list(cases)
        if not pending:
            return
        self.workers = self.requested or pool_size.choose(pending, self._kind, default_workers())
        marks = workdirs.new_dir("sweep-marks")
        try:
            for _ in range(self.max_pool_restarts + 1):
                pending, crashed = yield from self._one_pool(pending, marks)
                for case in crashed:
                    yield error_row(case, CRASH_MESSAGE)
                if not pending:
                    return
            raise ExecutorError(f"the process pool broke {self.max_pool_restarts} times "
                               "without a case to blame; giving up")
        finally:
            shutil.rmtree(marks, ignore_errors=True)

    @property
    def _kind(self) -> str:
        return type(self.factory).__name__

    def _one_pool(self, cases: list[Case], marks: Path
                  ) -> Iterator[Row]:  # generator returning (unfinished, crashed)
        ctx = multiprocessing.get_context("spawn")
        before = set(multiprocessing.active_children())  # the pool's workers are the new ones
        size = min(self.workers, len(cases))
        started = time.perf_counter()
        startup: float | None = None
        timed: list[tuple[float, float]] = []  # (wall, steps) of the runs
        pool = ProcessPoolExecutor(max_workers=size, mp_context=ctx,
                                   initializer=_init_worker,
                                   initargs=(self.factory, str(marks), os.getpid()))
        # A bounded window of submitted cases: `wait` costs O(pending futures) per call, so
        # submitting a 60,000-run Monte Carlo at once made the parent as busy as a worker.
        queued = collections.deque(cases)
        futures: dict[Future[Row], Case] = {}

        def submit(n: int) -> bool:
            """Submit up to n more cases; False when the pool broke (the case stays queued)."""
            for _ in range(min(n, len(queued))):
                try:
                    futures[pool.submit(_pool_task, queued[0])] = queued[0]
                except BrokenProcessPool:
                    return False
                queued.popleft()
            return True

        broken = False
        try:
            broken = not submit(self.window_per_worker * self.workers)
            while futures and not broken:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    try:
                        row = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as exc:  # noqa: BLE001 - e.g. a row that cannot be pickled
                        row = error_row(futures[fut], f"{type(exc).__name__}: {exc}")
                    wall = float(row.get("wall_time_s") or 0.0)
                    if startup is None:  # the pool's start-up: to its first row, less its run
                        startup = time.perf_counter() - started - wall
                    timed.append((wall, pool_size.case_steps(futures[fut])))
                    del futures[fut]
                    yield row
                if broken or not submit(len(done)):
                    broken = True
                    break
        finally:
            _stop(pool, before)
            pool_size.record(self._kind, size, startup, timed)
            self.startup_s = startup
        if not broken:
            return [], []
        crashed_ids = {p.read_text() for p in marks.iterdir() if p.is_file()}
        for p in marks.iterdir():
            p.unlink()
        unfinished = [c for c in futures.values() if c.case_id not in crashed_ids]
        crashed = [c for c in futures.values() if c.case_id in crashed_ids]
        return unfinished + list(queued), crashed


def _stop(pool: ProcessPoolExecutor, before: set[multiprocessing.process.BaseProcess]) -> None:
    """Shut the pool down now: cancel queued runs and end the running ones (on Ctrl-C the
    user wants the prompt back, and an unfinished run is simply redone on resume).

    The pool's workers are this process's children that were not there `before` it
    (``multiprocessing.active_children``; the pool has no public list before 3.14).
    """
    processes = [p for p in multiprocessing.active_children() if p not in before]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(timeout=10)


# Dask --------------------------------------------------------------------------
# Runners cached per worker thread: a Dask worker process is long-lived and runs many tasks,
# and one runner must not be used by two threads at once.
_DASK_LOCAL = threading.local()


def _dask_runner(factory: RunnerFactory) -> CaseRunner | str:
    cache: dict[RunnerFactory, CaseRunner | str] = getattr(_DASK_LOCAL, "runners", None) or {}
    _DASK_LOCAL.runners = cache
    if factory not in cache:
        try:
            cache[factory] = factory()
        except Exception as exc:  # noqa: BLE001 - every case on this worker reports it
            cache[factory] = _setup_message(exc)
    return cache[factory]


def _dask_task(case: Case, factory: RunnerFactory) -> Row:
    runner = _dask_runner(factory)
    if isinstance(runner, str):
        return error_row(case, runner)
    return run_case(runner, case)


class DaskExecutor:
    """Runs the cases on a dask.distributed cluster at ``address``.

    Workers need this package installed (same version). Start them with ``--nthreads 1``:
    pythonfmu FMUs hold the GIL, so threads add nothing but memory. A worker that dies is
    retried by Dask on another one; a case that kills workers repeatedly comes back as
    ``KilledWorker`` and is recorded as an error. A scheduler that dies, or a cluster left
    without any worker for ``no_worker_grace_s``, ends the sweep with
    :class:`ClusterLostError`: the unfinished cases get no row (never an error row), so a
    resume runs them.
    """

    connect_timeout = "20s"
    poll_s = 2.0  # how often a sweep waiting for results checks that the cluster lives
    no_worker_grace_s = 60.0  # no worker this long: the cluster is gone (none will come)

    def __init__(self, factory: RunnerFactory, address: str) -> None:
        self.factory = factory
        self.address = address

    def check_reachable(self) -> None:
        """Refuse a malformed or unreachable address at once. A ``Client`` that fails to
        connect is left half-built, and its finaliser then blocks the exit for twice the
        timeout before printing "Exception ignored ... TimeoutError"."""
        from distributed.comm.addressing import parse_address, parse_host_port

        try:
            scheme, location = parse_address(self.address)
            host, port = parse_host_port(location)
        except ValueError as exc:
            raise ExecutorError(f"--scheduler {self.address!r} is not a Dask scheduler address "
                                f"({exc}); give e.g. tcp://host:8786") from None
        if scheme not in ("tcp", "tls"):
            return
        timeout = float(self.connect_timeout.rstrip("s"))
        try:
            socket.create_connection((host, port), timeout=timeout).close()
        except OSError as exc:
            raise ExecutorError(f"cannot connect to the Dask scheduler at {self.address!r}: "
                                f"{exc.strerror or exc}") from None

    def _rows(self, client, futures: list, by_key: dict[str, Case]) -> Iterator[Row]:
        """The rows as they finish. A case whose run killed its workers (``KilledWorker``)
        is an error row; a lost scheduler or a cluster without workers is not the cases'
        fault: :class:`ClusterLostError`, and the unfinished cases get no row."""
        import time

        from distributed import as_completed
        from distributed.client import FutureCancelledError

        try:
            from distributed.scheduler import KilledWorker
        except ImportError:  # moved between versions
            from distributed import KilledWorker  # type: ignore[no-redef]
        finished = as_completed(futures, loop=client.loop)
        workerless_since, checked = None, time.monotonic()
        while not finished.is_empty():
            done = finished.next_batch(block=False)
            for fut in done:
                case = by_key[fut.key]
                try:
                    row = fut.result()
                except KilledWorker as exc:
                    row = error_row(case, f"dask: KilledWorker: {exc}")
                except (FutureCancelledError, OSError) as exc:  # the scheduler went away
                    raise ClusterLostError(self._lost(f"{type(exc).__name__}: {exc}")
                                           ) from None
                except Exception as exc:  # noqa: BLE001 - the case's own failure
                    if fut.status == "cancelled":
                        raise ClusterLostError(self._lost(str(exc))) from None
                    row = error_row(case, f"dask: {type(exc).__name__}: {exc}")
                yield row
            if done:
                continue
            time.sleep(0.05)
            if time.monotonic() - checked >= self.poll_s:
                workerless_since = self._check_alive(client, workerless_since)
                checked = time.monotonic()

    def _check_alive(self, client, workerless_since: float | None) -> float | None:
        """Raise ClusterLostError when the scheduler is gone or has had no worker for
        ``no_worker_grace_s``; returns since when it has had none (None: it has some)."""
        import time

        if client.status not in ("running", "connecting"):
            raise ClusterLostError(self._lost(f"the client is {client.status}"))
        try:
            workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        except TypeError:  # older distributed: no n_workers argument
            workers = len(client.scheduler_info().get("workers", {}))
        except Exception as exc:  # noqa: BLE001 - unreachable scheduler
            raise ClusterLostError(self._lost(f"{type(exc).__name__}: {exc}")) from None
        if workers:
            return None
        now = time.monotonic()
        if workerless_since is not None and now - workerless_since > self.no_worker_grace_s:
            raise ClusterLostError(self._lost(f"no worker for {self.no_worker_grace_s:g} s"))
        return now if workerless_since is None else workerless_since

    def _lost(self, why: str) -> str:
        return (f"the Dask cluster at {self.address} was lost ({why}); the finished runs are "
                "stored, the others were not run: resume with the same command (another "
                "--scheduler, or none)")

    def run(self, cases: Sequence[Case]) -> Iterator[Row]:
        if not cases:
            return
        from distributed import Client

        self.check_reachable()
        try:
            client = Client(self.address, set_as_default=False, timeout=self.connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"cannot connect to the Dask scheduler at {self.address!r}: "
                                f"{exc}") from None
        futures = []
        quiet = _quiet_dask()
        quiet.__enter__()
        try:
            # Keys must be unique per submission: a re-run of a case in another sweep session
            # must not collide with a result the scheduler still remembers.
            token = uuid.uuid4().hex[:8]
            by_key = {f"mrise-run-{c.case_id}-{token}": c for c in cases}
            futures = client.map(_dask_task, list(by_key.values()), factory=self.factory,
                                 key=list(by_key), pure=False)
            yield from self._rows(client, futures, by_key)
        finally:
            with contextlib.suppress(Exception):
                client.cancel(futures)
            with contextlib.suppress(Exception):  # a lost scheduler: do not wait long
                client.close(timeout=10)
            quiet.__exit__(None, None, None)


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log lines and tracebacks (a lost scheduler makes its client log one per
    retry, from its own threads) are not the command's output: while a sweep's client
    lives, they go nowhere; what happened is the sweep's one line (ClusterLostError)."""
    import logging

    roots = ("distributed", "tornado", "asyncio")
    # Dask's logging configuration sets levels on children too (distributed.client).
    names = [n for n in logging.Logger.manager.loggerDict
             if any(n == r or n.startswith(r + ".") for r in roots)] + list(roots)
    previous = {n: (logging.getLogger(n).level, logging.getLogger(n).propagate,
                    list(logging.getLogger(n).handlers)) for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 10)
    try:
        yield
    finally:
        for n, (level, propagate, handlers) in previous.items():
            logger = logging.getLogger(n)
            logger.setLevel(level)
            logger.propagate = propagate
            logger.handlers[:] = handlers
