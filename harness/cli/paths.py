"""Output paths of the commands, checked before any work so a run is never lost at the end.

A folder option (``run --out``, ``sweep --out``, ``convergence --out``) must be a folder or
a path that can be created in a writable folder; a file option (``ssp --out``,
``report --out``) must not be a folder and its folder must be creatable. Nothing is created
here (a probe folder is made and removed at once): a refused command leaves no trace.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class OutputPathError(ValueError):
    """An output path that cannot be written: one line naming the option and the path."""


def _creatable(path: Path, option: str) -> None:
    """`path` does not exist: its nearest existing ancestor must be a writable folder."""
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputPathError(f"{option}: {path} cannot be created: {ancestor} is a file, "
                              "not a folder")
    if not _writable(ancestor):
        raise OutputPathError(f"{option}: {path} cannot be created: {ancestor} is not "
                              "writable")


def _writable(folder: Path) -> bool:
    # A probe folder, made and removed at once: os.access says yes to root on /sys or /proc.
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".mrise-probe-", dir=folder))
    except OSError:
        return False
    return True


def check_out_dir(path: Path | None, option: str = "--out") -> None:
    """`path` is a writable folder or can be made one (None: nothing to check)."""
    if path is None:
        return
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputPathError(f"{option}: {path} exists and is not a folder")
        if not _writable(path):
            raise OutputPathError(f"{option}: {path} is not writable")
        return
    _creatable(path, option)


def check_out_file(path: Path | None, option: str = "--out") -> None:
    """`path` is a writable file or can be created (None: nothing to check)."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{option}: {path} is a folder; give a file name")
    if path.exists():
        if not os.access(path, os.W_OK):
            raise OutputPathError(f"{option}: {path} is not writable")
        return
    _creatable(path, option)
