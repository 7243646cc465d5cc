"""``python -m wrinkle_cq ...``: the ``wrinkle-cq`` command line."""

import sys

from .apps.cli import run

sys.exit(run())
