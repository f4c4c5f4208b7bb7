"""The ``model`` section: the Q-network that reads the observations."""

from __future__ import annotations

from dataclasses import dataclass

from qexplore.config.value_checks import expect

MODEL_KINDS = ("two_stage", "end_to_end", "fine_tune")


@dataclass(frozen=True)
class ModelSection:
    """The Q-network (``model=end_to_end`` is short for ``model.kind=end_to_end``).

    Attributes:
        kind: ``two_stage`` (the paper: frozen pre-trained CNN features -> Fig. 2's
            network), ``end_to_end`` (the CNN's convolutions trained with the Q-network,
            from scratch, on the downsampled depth) or ``fine_tune`` (the same, starting from
            the pre-trained CNN, ``env.cnn_weights``).
        hidden: Widths of the three fully connected hidden layers.
        dueling: Dueling head (value and advantage streams, TorchRL's ``DuelingMlpDQNet``).
        frame_stack: Observations stacked on the channel axis (TorchRL's ``CatFrames``);
            the replay memory grows by the same factor.
        previous_action: The Q-network also reads the command it took last (one-hot, from
            ``qexplore.transforms.PreviousAction``), a one-step memory.
    """

    kind: str = "two_stage"
    hidden: tuple[int, ...] = (256, 128, 64)
    dueling: bool = False
    frame_stack: int = 1
    previous_action: bool = False

    def __post_init__(self) -> None:
        expect(self.kind in MODEL_KINDS, "model.kind", self.kind, f"one of {list(MODEL_KINDS)}")
        expect(
            len(self.hidden) == 3 and all(h >= 1 for h in self.hidden),
            "model.hidden",
            list(self.hidden),
            "three positive layer widths",
        )
        expect(self.frame_stack >= 1, "model.frame_stack", self.frame_stack, "must be >= 1")
        expect(
            self.kind != "fine_tune" or self.frame_stack == 1,
            "model.frame_stack",
            self.frame_stack,
            "must be 1 with model.kind=fine_tune (the pre-trained CNN reads one depth image)",
        )

    @property
    def observation_key(self) -> str:
        """What the Q-network reads: ``features`` (two-stage) or ``depth``."""
        return "features" if self.kind == "two_stage" else "depth"


def mirror_refusal(model: ModelSection) -> str | None:
    """Why a policy of ``model`` cannot be driven left-right symmetric, or ``None``.

    The mirror flips one view and swaps left and right; it has no mirror image of the
    command taken last, nor of past frames that a two-stage policy keeps as CNN features only.
    """
    if model.previous_action:
        return (
            "it reads its last command (model.previous_action=true), which the mirror does not swap"
        )
    if model.kind == "two_stage" and model.frame_stack > 1:
        return f"it stacks {model.frame_stack} frames of CNN features, whose past depth is not kept"
    return None


def check_mirrorable(model: ModelSection) -> None:
    """Refuse to drive a policy of ``model`` mirrored (`mirror_refusal()`).

    Raises:
        ValueError: Saying why, and to evaluate it without mirroring.
    """
    why = mirror_refusal(model)
    if why:
        raise ValueError(
            f"This policy cannot be driven mirrored ({why}); evaluate it without mirroring."
        )
