"""Run ``qexplore`` and pause it at one moment of a training run, for the data-safety tests.

``python tests/helpers/stop_at.py MOMENT ACTION FLAG_FILE -- qexplore-args...``: at ``MOMENT``
(``startup``: while the run is being built; ``midrun``: the third iteration; ``end``: while
the finished run writes its outcome) the run writes ``FLAG_FILE`` and then, for ``ACTION``
``pause``, sleeps until the test signals it, or for ``raise``, raises an exception there.
"""

import sys
import time
from pathlib import Path

from qexplore.cli import main
from qexplore.trainers import dqn
from qexplore.trainers.learner import Learner


def _at(moment_reached, action, flag):
    flag.write_text("")
    if action == "raise":
        raise RuntimeError(f"injected failure at {moment_reached}")
    time.sleep(5)  # the test signals at once; a stop that only asks waits for this to end


def _hook(owner, name, moment, action, flag, when=lambda calls: True):
    real, calls = getattr(owner, name), [0]

    def hooked(*args, **kwargs):
        calls[0] += 1
        if when(calls[0]):
            _at(moment, action, flag)
        return real(*args, **kwargs)

    setattr(owner, name, hooked)


if __name__ == "__main__":
    moment, action, flag = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    owner, name, when = {
        "startup": (dqn, "make_tester", lambda calls: True),
        "midrun": (Learner, "step", lambda calls: calls == 3),
        "end": (dqn, "_finish", lambda calls: True),
    }[moment]
    _hook(owner, name, moment, action, flag, when)
    sys.exit(main(sys.argv[sys.argv.index("--") + 1 :]))
