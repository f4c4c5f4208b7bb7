"""qexplore: depth-based robot exploration with deep Q-learning (Tai & Liu 2016).

Importing qexplore registers the Gymnasium ids ``qexplore/StraightCorridor-v0``,
``qexplore/CircularCorridor-v0`` and ``qexplore/Corridor-v0``; without the import,
``gymnasium.make("qexplore:qexplore/Corridor-v0")`` imports it first.
"""

from qexplore._quiet_pybullet import import_pybullet

import_pybullet()  # before any module imports it

from qexplore import envs  # noqa: E402, F401  (registers the Gymnasium ids)

__version__ = "0.1.0"
