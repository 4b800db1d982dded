"""Where numba keeps the compiled closed loop, and whether this version has compiled it,
known without importing numba (``mrise_fmu.compiled`` imports numba and uses this folder).

``$XDG_CACHE_HOME/mrise-fmu/numba`` (``~/.cache/...``), or ``$NUMBA_CACHE_DIR/mrise-fmu``
when that is set, in a subfolder named by a hash of the package's sources: numba checks
only the compiled function's own file when it loads a cache, not the files of the
functions it calls nor the constants it froze in.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

LOOP = "_steps"  # the compiled function every run calls: its index file marks a compiled loop


def cache_dir() -> Path:
    """This version's folder (see the module docstring)."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parent
    for path in sorted(package.rglob("*.py")):  # the kernels and the constants frozen in
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        base = Path(user) / "mrise-fmu"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mrise-fmu"
        base = base / "numba"
    return base / digest.hexdigest()[:16]


def is_compiled(function: str, folder: Path | None = None) -> bool:
    """Whether numba has written ``function`` of ``mrise_fmu.compiled`` into ``folder``
    (default: this version's) on this machine (its index file is there)."""
    return any((folder or cache_dir()).rglob(f"*{function}*.nbi"))
