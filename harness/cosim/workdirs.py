"""Per-process scratch folders (extracted FMUs, sweep marks) under one per-user cache folder.

Every process that needs scratch space gets one folder,
``<user cache>/mrise-fmu/work/<pid>-<random>/`` (the user cache is platformdirs',
``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux), and holds an exclusive ``flock`` on the
``lock`` file inside it for as long as it lives. The kernel drops that lock whatever
ends the process, SIGKILL included, so "the lock can be taken" is an exact test that the
owner is gone, immune to PID reuse. The folder is removed:

- at normal exit (``atexit``) and on SIGTERM (a handler that removes it, then lets the
  signal end the process as it would have), and
- otherwise (SIGKILL, a crash in native code, power loss) by the next process that
  creates its own folder: it removes every folder whose lock it can take.

The lock file is created as ``lock.new``, locked, then renamed to ``lock``, so a folder
whose ``lock`` exists is always locked while its owner lives; a folder without one is
either being created (its owner, named by the PID in its name, is alive) or was left by
a process killed in between.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import shutil
import signal
import threading
import uuid
from pathlib import Path
from typing import IO

import platformdirs

LOCK = "lock"

_lock = threading.Lock()
_mine: tuple[int, Path, IO[bytes]] | None = None  # (owner pid, folder, locked file)


def root() -> Path:
    """The folder holding every process's scratch folder."""
    return Path(platformdirs.user_cache_dir("mrise-fmu", appauthor=False)) / "work"


def process_dir() -> Path:
    """This process's scratch folder, created (and stale ones reclaimed) on first use."""
    global _mine
    with _lock:
        if _mine is not None and _mine[0] == os.getpid():
            return _mine[1]
        # A forked child inherits the parent's record: it makes its own folder.
        base = root()
        base.mkdir(parents=True, exist_ok=True)
        reclaim(base)
        folder = base / f"{os.getpid()}-{uuid.uuid4().hex[:8]}"
        folder.mkdir()
        fh = open(folder / f"{LOCK}.new", "wb")  # noqa: SIM115 - held for the process life
        fcntl.flock(fh, fcntl.LOCK_EX)
        os.replace(folder / f"{LOCK}.new", folder / LOCK)
        first = _mine is None
        _mine = (os.getpid(), folder, fh)
        if first:
            atexit.register(cleanup)
        _remove_on_sigterm()
        return folder


def new_dir(prefix: str) -> Path:
    """A fresh sub-folder of this process's scratch folder."""
    path = process_dir() / f"{prefix}-{uuid.uuid4().hex[:8]}"
    path.mkdir()
    return path


def cleanup() -> None:
    """Remove this process's scratch folder (idempotent, and re-entrant: SIGTERM may
    arrive while the exit-time call runs, and its handler then does the whole job)."""
    global _mine
    mine = _mine
    if mine is None or mine[0] != os.getpid():
        return
    pid, folder, fh = mine
    # Contents first and the lock last: a half-removed folder stays locked, so no other
    # process sees it as stale while it is still being removed.
    for entry in list(folder.iterdir()) if folder.exists() else []:
        if entry.name != LOCK:
            _remove(entry)
    with contextlib.suppress(OSError):
        (folder / LOCK).unlink()
    with contextlib.suppress(OSError):
        folder.rmdir()
    fh.close()
    _mine = None


def reclaim(base: Path | None = None) -> list[Path]:
    """Remove the scratch folders of processes that are gone; returns the ones removed."""
    base = root() if base is None else base
    removed = []
    for folder in sorted(base.iterdir()) if base.is_dir() else []:
        if folder.is_dir() and _is_stale(folder):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def _is_stale(folder: Path) -> bool:
    if _mine is not None and folder == _mine[1]:
        return False
    try:
        fh = open(folder / LOCK, "rb")  # noqa: SIM115 - closed below
    except FileNotFoundError:
        return not _pid_alive(folder.name.split("-", 1)[0])
    except OSError:
        return False
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False  # its owner holds it: alive
        return True


def _pid_alive(text: str) -> bool:
    try:
        os.kill(int(text), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def _remove_on_sigterm() -> None:
    """Make SIGTERM remove the folder before it ends the process, if nobody else handles
    SIGTERM here (a sweep, a pool worker or Dask install their own, which clean up too)."""
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _cleanup_then_die)


def _cleanup_then_die(signum: int, frame: object) -> None:
    cleanup()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)
