"""FMUs from the slaves: the build, the modelDescription patch, the on-demand cache."""

from __future__ import annotations

from pathlib import Path

# One place: `mrise build`, the master, the sweeps and the tests use it. Relative to the
# working directory (never inside the installed package); `mrise build --out` overrides it.
DEFAULT_DIR = Path("build") / "fmus"
