"""The policies a comparison drives and the episodes they drive.

A :class:`Policy` is one trained run of a labelled policy (a run folder, a zoo policy or a
baseline) with the choice of its checkpoints (:data:`CHECKPOINTS`), and
:func:`policies_from_runs` makes those of run folders and zoo names; a :class:`PolicyEpisode`
is one episode a policy drove in a world group, a row of ``compare.json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qexplore.evaluation import Episode
from qexplore.experiments.baselines import BC_WEIGHTS
from qexplore.experiments.sources import baseline_name, check_source, is_baseline, source_label
from qexplore.models import default_weights_path
from qexplore.runs.layout import find_checkpoint
from qexplore.runs.records import best_checkpoints, validated_rounds
from qexplore.zoo.catalog import find, is_zoo_name

#: Which checkpoints of a run are evaluated: its newest, that of its best evaluation round, or those
#: of its K best evaluation rounds as one ensemble (mean Q-values); ``validated`` ranks the rounds
#: by ``qexplore validate``'s ``validation.json`` instead of ``tests.json``.
CHECKPOINTS = ("final", "best", "best:K", "validated", "validated:K")


def checkpoint_count(choice: str) -> int:
    """How many checkpoints a :data:`CHECKPOINTS` choice evaluates together.

    Raises:
        ValueError: For anything but ``final``, ``best[:K]`` or ``validated[:K]``, K >= 1.
    """
    if choice in ("final", "best", "validated"):
        return 1
    kind, _, count = choice.partition(":")
    if kind not in ("best", "validated") or not count.isdigit() or int(count) < 1:
        raise ValueError(
            f"checkpoint must be one of {list(CHECKPOINTS)} (K >= 1 evaluation "
            f"rounds), got {choice!r}."
        )
    return int(count)


@dataclass(frozen=True)
class Policy:
    """One trained run of a policy: its label, seed, source and which checkpoints.

    ``source`` is a run folder, a zoo policy (``zoo:NAME``) or a baseline
    (``baseline:NAME``); a zoo policy is one checkpoint, the one it was packed with, and a
    baseline has none, whatever ``checkpoint`` says.

    ``checkpoint="best"`` takes the weights of the run's best evaluation round
    (:func:`~qexplore.runs.records.best_checkpoints`), ``"best:K"`` those of its K best
    rounds, driving on their mean Q-values; ``"validated"`` and ``"validated:K"`` rank the
    rounds by their scores in ``validation.json`` (:mod:`qexplore.experiments.validate`). A run
    trained on procedural corridors tests (and validates) on validation networks, so choosing
    among its checkpoints never looks at the held-out networks it is compared on; a run
    trained in one world tests in that world. ``mirror=True`` drives it left-right symmetric
    (:func:`~qexplore.experiments.loading.mirror_actor`), under the name ``<label>+mirror``.
    """

    label: str
    seed: int
    source: str | Path
    checkpoint: str = "final"
    mirror: bool = False

    def __post_init__(self) -> None:
        checkpoint_count(self.checkpoint)

    @property
    def name(self) -> str:
        """The policy's name in tables and caches: its label, ``+mirror`` when mirrored."""
        return f"{self.label}+mirror" if self.mirror else self.label

    def checkpoint_paths(self) -> tuple[Path, ...]:
        """The checkpoint (or zoo weights) files evaluated, together when more than one."""
        if is_baseline(self.source):  # the CNN a behaviour-cloning baseline reads
            weights = BC_WEIGHTS.get(baseline_name(str(self.source)))
            return (default_weights_path(weights),) if weights else ()
        if is_zoo_name(self.source):
            return (find(str(self.source)).weights,)
        run_dir = Path(self.source)
        if self.checkpoint == "final":
            return (find_checkpoint(run_dir)[0],)
        count = checkpoint_count(self.checkpoint)
        rounds = None
        if self.checkpoint.startswith("validated"):
            rounds = validated_rounds(run_dir)
            if len(rounds) < count:
                raise ValueError(
                    f"{run_dir} has {len(rounds)} validated rounds, fewer than "
                    f"the {count} asked for; validate more (qexplore validate "
                    f"{run_dir} --rounds {count}) or choose fewer."
                )
        return tuple(path for path, _, _ in best_checkpoints(run_dir, count, rounds))


@dataclass(frozen=True)
class PolicyEpisode:
    """One evaluation episode of a policy's training seed in a world group (``compare.json``).

    Attributes:
        label: The policy's name (`Policy.name`).
        seed: Its training seed.
        group: The world group the episode's world belongs to.
        episode: The episode, without its path.
        checkpoint: The checkpoint files driven, ``+``-joined, or the policy's source.
    """

    label: str
    seed: int
    group: str
    episode: Episode
    checkpoint: str = ""

    def to_json(self) -> dict[str, Any]:
        """The row as JSON's types: the policy's fields, then the episode's."""
        return {
            "label": self.label,
            "seed": self.seed,
            "group": self.group,
            "checkpoint": self.checkpoint,
            **self.episode.to_json(path=False),
        }

    @classmethod
    def from_json(cls, row: dict[str, Any]) -> PolicyEpisode:
        """The row that `to_json()` wrote.

        Raises:
            ValueError: If a key is missing or unknown.
            KeyError: If a policy field is missing.
        """
        values = dict(row)
        fields = {name: values.pop(name) for name in ("label", "seed", "group", "checkpoint")}
        return cls(**fields, episode=Episode.from_json(values))


def policies_from_runs(sources: Sequence[str | Path], checkpoint: str = "final") -> list[Policy]:
    """Policies of run folders (labelled by their names without ``_seedN``) and ``zoo:NAME``.

    Raises:
        ValueError: If a folder has no checkpoint or config, or (``checkpoint="best"``) no
            finished evaluation rounds; for an unknown zoo name.
    """
    policies = []
    for source in sources:
        source = check_source(source)
        label, seed = source_label(source)
        policies.append(Policy(label, seed, source, checkpoint))
        policies[-1].checkpoint_paths()  # too few rounds for "best": fail before any work
    return policies
