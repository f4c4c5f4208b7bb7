"""The depth CNN of Fig. 1: three [conv, max-pool, ReLU] blocks and a softmax classifier.

For a 1 x 120 x 160 input the last ReLU gives 64 x 15 x 20 feature maps, the Q-network's input
in the paper. Weights are saved with metadata (input size, normalisation, class order, how
they were made) and checked when loaded.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import torch
from torch import nn

from qexplore._versioned import load_versioned, save_versioned
from qexplore.envs.config import INVALID_DEPTH
from qexplore.envs.core import ACTIONS

#: The CNN's labels: the moving commands, in the simulator's order.
CLASSES = ACTIONS
FORMAT = "qexplore-depth-cnn"
FORMAT_VERSION = 1
#: Every CNN shipped with the package, by the name ``load_cnn`` and ``env.cnn_weights`` take:
#: ``pretrain`` (the default, made by ``qexplore pretrain`` with the default config: the
#: pre-training loop and the junctions grid) and ``procedural`` (the same plus procedural
#: training corridors; docs/perception.md).
SHIPPED_WEIGHTS = {"pretrain": "depth_cnn.pt", "procedural": "depth_cnn_procedural.pt"}


class DepthCNN(nn.Module):
    """Fig. 1 of the paper: 3 x [conv, max-pool 2x2, ReLU], then a linear softmax classifier.

    Args:
        input_size: (height, width) of the depth input; both divisible by 8.
        channels: Output channels of the three convolutions (the last is the feature depth).
        kernels: Kernel sizes of the three convolutions (odd, 'same' padding).
        max_depth: Depth is divided by this before the first convolution.
        num_classes: Number of moving commands.
        in_channels: Depth images stacked on the channel axis (1 for the paper's CNN).

    Raises:
        ValueError: If ``input_size`` is not divisible by 8, or ``channels`` and ``kernels``
            are not three entries each with odd kernels.

    Examples:
        >>> cnn = DepthCNN()
        >>> cnn.features(torch.zeros(2, 1, 120, 160)).shape
        torch.Size([2, 64, 15, 20])
    """

    def __init__(
        self,
        input_size: Sequence[int] = (120, 160),
        channels: Sequence[int] = (8, 32, 64),
        kernels: Sequence[int] = (5, 3, 3),
        max_depth: float = 4.0,
        num_classes: int = len(CLASSES),
        in_channels: int = 1,
    ) -> None:
        super().__init__()
        height, width = (int(s) for s in input_size)
        if height % 8 or width % 8:
            raise ValueError(
                f"input_size {tuple(input_size)} must be divisible by 8 (three 2x2 poolings)."
            )
        if len(channels) != 3 or len(kernels) != 3 or any(k % 2 == 0 for k in kernels):
            raise ValueError("channels and kernels need 3 entries each; kernels must be odd.")
        self.input_size = (height, width)
        self.channels = tuple(int(c) for c in channels)
        self.kernels = tuple(int(k) for k in kernels)
        self.max_depth = float(max_depth)
        layers: list[nn.Module] = []
        self.in_channels = int(in_channels)
        previous = self.in_channels
        for out, k in zip(self.channels, self.kernels, strict=True):
            layers += [nn.Conv2d(previous, out, k, padding=k // 2), nn.MaxPool2d(2), nn.ReLU()]
            previous = out
        # Channels-last weights make the convolutions' outputs channels-last, where CPU
        # max-pooling is about 4x faster than on NCHW maps: the whole forward pass runs
        # 1.8-4x faster (batch 1 to 32), backward 1.8x; a batch still gives exactly the
        # features of its images one by one.
        self.conv = nn.Sequential(*layers).to(memory_format=torch.channels_last)
        self.feature_shape = (self.channels[-1], height // 8, width // 8)
        self.classifier = nn.Linear(int(torch.tensor(self.feature_shape).prod()), num_classes)

    def features(self, depth: torch.Tensor) -> torch.Tensor:
        """The last ReLU's feature maps, the Q-network's input in the paper.

        Invalid pixels (``INVALID_DEPTH``, mostly sky beyond the walls or past 4 m) are read as
        far (``max_depth``), not as the nearest possible obstacle; then depth is scaled to
        [0, 1].

        Args:
            depth: Depth (N, in_channels, H, W) in metres.

        Returns:
            Feature maps (N, C, H/8, W/8): (N, 64, 15, 20) for the default CNN.
        """
        far = torch.where(depth == INVALID_DEPTH, torch.full_like(depth, self.max_depth), depth)
        return self.conv(far / self.max_depth).contiguous()

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        """Class logits of depth images.

        Args:
            depth: Depth (N, in_channels, H, W) in metres.

        Returns:
            Logits (N, num_classes); their softmax is the command distribution.
        """
        return self.classifier(self.features(depth).flatten(1))

    def architecture(self) -> dict[str, Any]:
        """The constructor arguments (saved with the weights)."""
        return {
            "input_size": list(self.input_size),
            "channels": list(self.channels),
            "kernels": list(self.kernels),
            "max_depth": self.max_depth,
            "num_classes": self.classifier.out_features,
            "in_channels": self.in_channels,
        }


def save_cnn(cnn: DepthCNN, path: str | Path, meta: dict[str, Any]) -> Path:
    """Save weights, architecture and metadata to ``path`` atomically (temp file + rename).

    Args:
        cnn: The network.
        path: The file to write (``.pt``).
        meta: JSON-like metadata, e.g. ``{"downsample_mode": "min"}``, which
            [`load_cnn()`][qexplore.models.load_cnn] returns and
            [`FrozenCNNFeatures`][qexplore.transforms.FrozenCNNFeatures] checks.

    Returns:
        The path written.
    """
    return save_versioned(
        path,
        FORMAT,
        FORMAT_VERSION,
        {
            "architecture": cnn.architecture(),
            "classes": list(CLASSES),
            "meta": meta,
            "state_dict": {k: v.detach().cpu() for k, v in cnn.state_dict().items()},
        },
    )


def default_weights_path(name: str = "pretrain") -> Path:
    """Path of CNN weights shipped inside the package.

    Args:
        name: A [`SHIPPED_WEIGHTS`][qexplore.models.SHIPPED_WEIGHTS] name.

    Returns:
        The weights file's path inside the installed package.

    Raises:
        KeyError: If ``name`` is not a shipped name.
    """
    return Path(str(resources.files("qexplore.models").joinpath("weights", SHIPPED_WEIGHTS[name])))


def load_cnn(path: str | Path | None = None) -> tuple[DepthCNN, dict[str, Any]]:
    """Load a CNN saved by [`save_cnn()`][qexplore.models.save_cnn].

    Args:
        path: A weights file, the name of shipped weights
            ([`SHIPPED_WEIGHTS`][qexplore.models.SHIPPED_WEIGHTS]) or ``None`` for the shipped
            default (``pretrain``).

    Returns:
        The network (in eval mode) and its metadata.

    Examples:
        >>> from qexplore.models import load_cnn
        >>> cnn, meta = load_cnn("pretrain")
        >>> cnn.input_size, meta["downsample_mode"]
        ((120, 160), 'min')

    Raises:
        ValueError: If the file is missing, not a qexplore CNN file, truncated or corrupt, of
            another format version, or its weights do not fit its architecture.
    """
    if path is None or str(path) in SHIPPED_WEIGHTS:
        path = default_weights_path(str(path or "pretrain"))
        hint = " Run `qexplore pretrain` to make it (see the README)."
    else:
        path = Path(path)
        hint = f" Give a file from `qexplore pretrain` or a shipped name {list(SHIPPED_WEIGHTS)}."
    if not path.is_file():
        raise ValueError(f"CNN weights file {str(path)!r} does not exist.{hint}")
    payload = load_versioned(
        path, FORMAT, FORMAT_VERSION, "depth-CNN file", "Make one with `qexplore pretrain`."
    )
    if payload.get("classes") != list(CLASSES):
        raise ValueError(
            f"{path} predicts classes {payload.get('classes')}, expected {list(CLASSES)}."
        )
    try:
        cnn = DepthCNN(**payload["architecture"])
        cnn.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, RuntimeError, ValueError) as err:
        raise ValueError(
            f"{path}: the weights do not match their architecture "
            f"{payload.get('architecture')}: {err}"
        ) from None
    return cnn.eval(), dict(payload.get("meta", {}))
