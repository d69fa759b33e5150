"""``python -m engine`` runs the ``kbsdm`` command line."""

import sys

from engine.cli import entry

sys.exit(entry())
