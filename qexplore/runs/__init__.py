"""The run folder as a file format: names and paths, records, weight files, the map copy.

Everything that reads or writes a run folder without training depends on this package, not on
the training loop. It imports nothing from :mod:`qexplore.trainers`; only
:mod:`qexplore.runs.weights` imports torch, so that the command line can check a run folder
before torch loads.
"""
