"""Child processes that end with their parent, however and whenever the parent ends.

A pool worker calls :func:`die_with_parent` first thing, with the PID its parent had
when it started the pool. Three layers, because each alone has a hole:

1. ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` (Linux): the kernel signals the worker when its
   parent dies, even by SIGKILL. It only covers deaths *after* the call, and a spawned
   worker makes the call only after its interpreter has started (about a second).
2. So right after it, the worker compares ``getppid()`` with the parent's PID: if the
   parent died before step 1, the worker has been re-parented and ends now.
3. A watchdog thread repeats that comparison every ``interval`` seconds, for systems
   without ``prctl`` and for a worker that ignored or missed the signal.

``on_orphan`` is what ends the worker (it must clean up and exit); the SIGTERM from step 1
goes to whatever SIGTERM handler the worker installed, which should do the same.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
from collections.abc import Callable

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int, on_orphan: Callable[[], None],
                    interval: float = 1.0) -> None:
    """Arrange for this process to end (through ``on_orphan``) when ``parent_pid`` ends."""
    with contextlib.suppress(Exception):  # not Linux, or no libc: the checks still work
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:
        on_orphan()
        return

    def watch() -> None:
        while not stop.wait(interval):
            if os.getppid() != parent_pid:
                on_orphan()
                return

    stop = threading.Event()
    threading.Thread(target=watch, name="mrise-parent-watchdog", daemon=True).start()
