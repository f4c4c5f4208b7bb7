"""A Kinect v1 depth noise model as a TorchRL transform (the paper's future work).

The model is described in [`DepthNoise`][qexplore.transforms.DepthNoise].
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from qexplore.envs.config import INVALID_DEPTH
from qexplore.transforms.depth_units import check_metres, finite_depth

KINECT_BASELINE = 0.075
KINECT_FOCAL_PX = 580.0
SUBPIXEL_STEPS = 8.0


def axial_sigma(z: torch.Tensor) -> torch.Tensor:
    """Kinect v1 axial noise standard deviation at depth ``z`` (Nguyen, Izadi & Lovell 2012).

    Args:
        z: Depth in metres.

    Returns:
        ``0.0012 + 0.0019 (z - 0.4)^2`` metres, elementwise.
    """
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


class DepthNoise(Transform):
    """Add Kinect v1 noise to depth images.

    Four effects, each with its own strength, applied in this order to valid pixels:

    1. **Disparity quantisation**: the Kinect measures disparity in 1/8 pixel steps, so depth comes
       in steps that grow with z^2: ``z_q = b f / (round(8 b f / z) / 8)`` with baseline
       ``b = 0.075 m`` and focal length ``f = 580 px`` (640 x 480 sensor).
    2. **Axial noise**: Gaussian with ``sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2`` metres
       (Nguyen, Izadi & Lovell 2012), scaled by ``axial_scale``.
    3. **Edge noise**: pixels on depth discontinuities (a jump larger than ``edge_threshold`` to a
       neighbour) are dropped with probability ``edge_dropout`` (the Kinect's shadowed borders).
    4. **Pixel dropout**: any valid pixel is dropped with probability ``dropout``.

    Dropped pixels, and noisy values that leave the sensor range, read ``invalid_value``.
    The model's constants are in metres, so depth must be floating point in metres (as the
    simulator renders it); integer depth and depth beyond 100 m (millimetres, most likely) are
    refused with a clear error: convert sensor depth with
    [`DepthToMetres`][qexplore.transforms.DepthToMetres]. The transform owns a seeded
    ``torch.Generator``: the same seed gives the same noise. With ``episode_probability`` below 1
    each episode is noisy or clean, drawn at its reset (a mix of sensor conditions in one training
    run, as domain randomisation does).

    Reads and writes depth of any shape.

    Args:
        axial_scale: Multiplier of the axial noise sigma (0 = off, 1 = Kinect v1).
        quantisation: Apply disparity quantisation.
        dropout: Probability that a valid pixel is dropped.
        edge_dropout: Probability that a pixel on a depth edge is dropped.
        edge_threshold: Depth jump (metres) to a neighbour that marks an edge.
        min_range: Nearest valid depth; noisier values become invalid.
        max_range: Farthest valid depth; noisier values become invalid.
        seed: Seed of the transform's own generator.
        episode_probability: Probability that an episode is noisy, drawn at each reset (1:
            every step is noisy, the default; 0: none). One draw covers everything the
            transform sees, so a batched env's episodes share it: give each env its own.
        in_keys: Keys to transform (default ``["depth"]``).
        out_keys: Output keys (default: the same as ``in_keys``).
        invalid_value: The value marking invalid pixels.

    Raises:
        ValueError: If a probability is outside [0, 1], ``axial_scale`` is negative or
            ``edge_threshold`` is not positive; at run time, if the depth is not floating point
            in metres.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> noise = DepthNoise(seed=0)
        >>> td = TensorDict({"depth": torch.full((1, 4, 4), 2.0)}, [])
        >>> noisy = noise(td.clone())["depth"]
        >>> bool((noisy - 2.0).abs().max() < 0.2)
        True
    """

    def __init__(
        self,
        axial_scale: float = 1.0,
        quantisation: bool = True,
        dropout: float = 0.005,
        edge_dropout: float = 0.3,
        edge_threshold: float = 0.1,
        min_range: float = 0.5,
        max_range: float = 4.0,
        seed: int | None = 0,
        episode_probability: float = 1.0,
        in_keys: Sequence | None = None,
        out_keys: Sequence | None = None,
        invalid_value: float = INVALID_DEPTH,
    ) -> None:
        for name, p in (
            ("dropout", dropout),
            ("edge_dropout", edge_dropout),
            ("episode_probability", episode_probability),
        ):
            if not 0 <= p <= 1:
                raise ValueError(f"{name} is a probability in [0, 1], got {p}.")
        if axial_scale < 0 or edge_threshold <= 0:
            raise ValueError(
                f"axial_scale must be >= 0 and edge_threshold > 0, got "
                f"{axial_scale} and {edge_threshold}."
            )
        in_keys = list(in_keys) if in_keys is not None else ["depth"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys) if out_keys else in_keys)
        self.axial_scale = float(axial_scale)
        self.quantisation = bool(quantisation)
        self.dropout = float(dropout)
        self.edge_dropout = float(edge_dropout)
        self.edge_threshold = float(edge_threshold)
        self.min_range, self.max_range = float(min_range), float(max_range)
        self.invalid_value = float(invalid_value)
        self.episode_probability = float(episode_probability)
        self.active = self.episode_probability > 0  # whether this episode is noisy
        self.generator = torch.Generator()
        self.set_seed(seed)

    def set_seed(self, seed: int | None) -> None:
        """Reseed the noise generator.

        Args:
            seed: The new seed; ``None`` for a non-deterministic one.
        """
        if seed is None:
            self.generator.seed()
        else:
            self.generator.manual_seed(int(seed))

    def _edges(self, depth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        flat = depth.reshape(-1, 1, *depth.shape[-2:])
        padded = F.pad(flat, (1, 1, 1, 1), mode="replicate")
        centre = padded[..., 1:-1, 1:-1]
        jumps = torch.stack(
            [
                (padded[..., 1:-1, :-2] - centre).abs(),
                (padded[..., 1:-1, 2:] - centre).abs(),
                (padded[..., :-2, 1:-1] - centre).abs(),
                (padded[..., 2:, 1:-1] - centre).abs(),
            ]
        ).amax(0)
        return (jumps > self.edge_threshold).reshape(depth.shape) & valid

    def _uniform(self, like: torch.Tensor) -> torch.Tensor:
        return torch.rand(like.shape, generator=self.generator).to(like.device)

    @torch.no_grad()
    def _apply_transform(self, depth: torch.Tensor) -> torch.Tensor:
        check_metres(depth, "DepthNoise")  # millimetres would all leave max_range: all invalid
        depth = finite_depth(depth, self.invalid_value)  # NaN and inf: no reading
        if not self.active:
            return depth
        valid = depth != self.invalid_value
        z = torch.where(valid, depth, torch.ones_like(depth))
        if self.quantisation:
            bf = KINECT_BASELINE * KINECT_FOCAL_PX
            z = bf / (torch.round(SUBPIXEL_STEPS * bf / z) / SUBPIXEL_STEPS)
        if self.axial_scale > 0:
            noise = torch.randn(z.shape, generator=self.generator).to(z.device)
            z = z + self.axial_scale * axial_sigma(z) * noise
        keep = valid & (z >= self.min_range) & (z <= self.max_range)
        if self.edge_dropout > 0:
            keep &= ~(self._edges(depth, valid) & (self._uniform(z) < self.edge_dropout))
        if self.dropout > 0:
            keep &= self._uniform(z) >= self.dropout
        return torch.where(keep, z, torch.full_like(z, self.invalid_value)).to(depth.dtype)

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        if 0 < self.episode_probability < 1:  # no draw otherwise: the noise stream is unchanged
            self.active = bool(torch.rand((), generator=self.generator) < self.episode_probability)
        return self._call(tensordict_reset)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(axial_scale={self.axial_scale}, "
            f"quantisation={self.quantisation}, dropout={self.dropout}, "
            f"edge_dropout={self.edge_dropout}, "
            f"episode_probability={self.episode_probability}, in_keys={self.in_keys})"
        )
