"""``python -m harness.cli``: the same as ``mrise``."""

import sys

from harness.cli import main

sys.exit(main())
