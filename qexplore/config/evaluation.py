"""The ``eval`` section: checkpoints, resume points and the evaluation rounds of a run."""

from __future__ import annotations

from dataclasses import dataclass

from qexplore.config.env import checked_corridor
from qexplore.config.value_checks import expect

KEPT_WEIGHTS = ("tested", "all")


@dataclass(frozen=True)
class EvalSection:
    """The paper's evaluation (Sec. IV.B, Figs. 5 and 6).

    Attributes:
        checkpoint_interval: Iterations between checkpoints and test-set Q-values (paper: 300).
        resume_interval: Iterations between resume points (``<run>/resume/``). Each holds the
            whole replay buffer (about 200 MB for the paper preset), so they are rarer than
            the weight checkpoints; a stop by Ctrl-C or SIGTERM writes one at once, only a
            hard kill loses the iterations since the last one.
        interval: Iterations between evaluation rounds of greedy episodes (paper: 1000,
            Fig. 6).
        episodes: Episodes of each evaluation round (paper: 5).
        max_steps: Step cap of an evaluation episode.
        qvalue_states: Size of the fixed test set of states for Fig. 5.
        start_jitter_xy: Start position jitter of test episodes (metres). The simulator is
            deterministic, so without jitter the test episodes would all be the same one.
        start_jitter_yaw: Start heading jitter of test episodes (radians).
        start_jitter_along: Start jitter of test episodes along the start heading (metres),
            ``start_jitter_xy`` then being the jitter across it. ``0`` (the default) tests
            from the start's distance along the corridor, as the paper tests from "the start
            position": on a dead end, the score then measures the policy, not where the
            jitter put the start. ``None`` jitters both world axes by ``start_jitter_xy``.
        background: Drive the evaluation rounds in a worker process while training goes on
            (`qexplore.trainers.testers`): the same episodes, number for number, and
            a core that would idle does the testing. The worker holds its own torch, test env
            and Q-network (about 0.5 GB); ``qexplore reproduce`` turns it on.
        noisy_too: Drive each evaluation round's episodes twice, on clean depth and with
            ``DepthNoise`` at its default strength (a second test env seeded like the first:
            every validation network once per round in both). The round's score, which
            ``compare --checkpoint best`` selects on, is then the mean of both, so the weights
            chosen are those that drive well with the noise the comparison also tests. Only
            for runs trained on clean depth (``env.noise=false``).
        keep_weights: Which Q-network weight files (19.8 MB each for the paper's networks)
            ``checkpoints/`` keeps: ``"tested"`` (the default) those of the evaluation rounds, which
            ``evaluate``, ``play``, ``validate`` and ``compare --checkpoint
            best/ensemble/validated`` drive (Fig. 5's Q-values are logged at every
            ``checkpoint_interval`` all the same); ``"all"`` every ``checkpoint_interval``
            too.
        keep_resume_point: A finished run keeps one resume point, its end state, so that
            ``qexplore train --resume RUN collector.iterations=N`` trains it longer (about
            200 MB for the paper preset: the replay buffer); ``false`` deletes it.
    """

    checkpoint_interval: int = 300
    resume_interval: int = 1000
    interval: int = 1000
    episodes: int = 5
    max_steps: int = 1000
    qvalue_states: int = 64
    start_jitter_xy: float = 0.1
    start_jitter_yaw: float = 0.1
    start_jitter_along: float | None = 0.0
    background: bool = False
    noisy_too: bool = False
    keep_weights: str = "tested"
    keep_resume_point: bool = True

    def __post_init__(self) -> None:
        expect(
            self.keep_weights in KEPT_WEIGHTS,
            "eval.keep_weights",
            self.keep_weights,
            f"one of {list(KEPT_WEIGHTS)}",
        )
        for name in (
            "checkpoint_interval",
            "resume_interval",
            "interval",
            "episodes",
            "max_steps",
            "qvalue_states",
        ):
            expect(getattr(self, name) >= 1, f"eval.{name}", getattr(self, name), "must be >= 1")
        checked_corridor(self, "eval")  # start_jitter_*: the test env's, CorridorConfig checks them
