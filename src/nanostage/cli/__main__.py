"""``python -m nanostage.cli``."""

import sys

from . import run

sys.exit(run())
