"""``python -m qexplore``: the ``qexplore`` command, for environments without its script."""

import sys

from qexplore.cli import main

sys.exit(main())
