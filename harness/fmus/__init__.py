"""FMUs from the slaves: the build, the modelDescription patch, the on-demand cache."""

from __future__ import annotations

from pathlib import Path

# One place: `mrise build`, the master and the tests use it.
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "build" / "fmus"
