"""The Q-network of Fig. 2: flattened CNN features, three hidden layers, one Q-value per command."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import QValueActor

from qexplore.models.cnn import CLASSES


class QNetwork(nn.Module):
    """Fig. 2 of the paper: features (..., 64, 15, 20) or (..., 19200) -> 3 Q-values.

    Args:
        in_features: Size of the flattened feature map (64 * 15 * 20 for the default CNN).
        hidden: Widths of the three fully connected hidden layers (ReLU).
        num_actions: Number of moving commands.

    Examples:
        >>> QNetwork()(torch.zeros(4, 64, 15, 20)).shape
        torch.Size([4, 3])
    """

    def __init__(self, in_features: int = 64 * 15 * 20, hidden: Sequence[int] = (256, 128, 64),
                 num_actions: int = len(CLASSES)) -> None:
        super().__init__()
        if len(hidden) != 3 or any(int(h) < 1 for h in hidden):
            raise ValueError(f"hidden must be three positive layer widths (Fig. 2), got "
                             f"{tuple(hidden)}.")
        self.in_features = int(in_features)
        layers: list[nn.Module] = []
        previous = self.in_features
        for width in hidden:
            layers += [nn.Linear(previous, int(width)), nn.ReLU()]
            previous = int(width)
        layers.append(nn.Linear(previous, num_actions))
        self.mlp = nn.Sequential(*layers)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Q-values (..., num_actions) of feature maps or flattened features."""
        if features.shape[-1] != self.in_features and features.ndim >= 3:
            features = features.flatten(-3)  # (..., C, H, W) maps
        if features.shape[-1] != self.in_features:
            raise ValueError(f"QNetwork expects {self.in_features} features per state, got "
                             f"shape {tuple(features.shape)}.")
        return self.mlp(features)


def make_qvalue_actor(action_spec: TensorSpec, hidden: Sequence[int] = (256, 128, 64),
                      in_features: int = 64 * 15 * 20, in_key: str = "features") -> QValueActor:
    """A TorchRL ``QValueActor`` (argmax head) around a :class:`QNetwork`.

    It reads ``in_key`` and writes ``action_value``, ``chosen_action_value`` and ``action``.
    """
    return QValueActor(QNetwork(in_features, hidden, action_spec.space.n), in_keys=[in_key],
                       spec=action_spec)
