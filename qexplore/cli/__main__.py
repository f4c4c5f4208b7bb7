"""``python -m qexplore.cli``: the ``qexplore`` command."""

import sys

from qexplore.cli import main

sys.exit(main())
