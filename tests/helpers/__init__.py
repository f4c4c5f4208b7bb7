"""Helpers shared by the test modules: each has one home here, and no test module imports another.

- :mod:`tests.helpers.envs`: the small camera size and the test data folder.
- :mod:`tests.helpers.runs`: the tiny training configs, crashes injected into training, run
  folders compared, and hand-made run folders and plans.
- :mod:`tests.helpers.cli`: the command line in a fresh interpreter.
- :mod:`tests.helpers.bars`: progress bars recorded instead of drawn.
- :mod:`tests.helpers.driving`: greedy episodes driven step by step.
- :mod:`tests.helpers.figures`: the texts a figure drew, read as it is saved.
- :mod:`tests.helpers.fake_env`: a seeded TorchRL env of random depth, for transform tests.
- ``tests/helpers/stop_at.py``: a script that pauses ``qexplore`` at one moment of a run.

The trained runs that several test modules read are session fixtures in ``tests/conftest.py``.
"""
