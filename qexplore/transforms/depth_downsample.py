"""Resize depth images to the CNN's input size, aware of invalid pixels (no torchvision)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, TensorSpec, Unbounded
from torchrl.envs.transforms import Transform

from qexplore.envs.config import DOWNSAMPLE_MODES as MODES
from qexplore.envs.config import INVALID_DEPTH
from qexplore.transforms.depth_units import check_dtype, finite_depth


class DepthDownsample(Transform):
    """Resize ``(..., 1, H, W)`` depth to ``(..., 1, h, w)``, ignoring invalid pixels.

    Each output pixel summarises the input pixels of its cell (adaptive pooling, so any input
    size works, including non-integer ratios):

    - ``"mean"``: the mean of the valid pixels;
    - ``"min"``: the nearest valid pixel (conservative for obstacles);
    - ``"nearest"``: the input pixel at the cell's position (invalid pixels pass through).

    A cell with no valid pixel gets ``invalid_value``. Pixels equal to ``invalid_value`` (the
    camera's out-of-range value, 0.0) are never read as obstacles.

    Depth must be floating point (float32 or float16; metres in qexplore, though pooling
    works in any unit). Integer depth, such as the ``uint16`` millimetres of depth cameras,
    is refused with a clear error: convert it first with
    [`DepthToMetres`][qexplore.transforms.DepthToMetres].

    Args:
        size: Output (height, width); default (120, 160), the CNN's input.
        mode: ``"min"`` (the default: the shipped CNNs were trained on min-pooled depth),
            ``"mean"`` or ``"nearest"``.
        in_keys: Keys to transform (default ``["depth"]``).
        out_keys: Output keys (default: the same as ``in_keys``).
        invalid_value: The value that marks invalid pixels.

    Raises:
        ValueError: If ``mode`` or ``size`` is invalid; when the env is built or at run time, if
            the depth is not (..., 1, H, W) floating point.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> t = DepthDownsample(size=(2, 2), mode="min")
        >>> td = TensorDict({"depth": torch.arange(1., 17.).reshape(1, 4, 4)}, [])
        >>> t(td)["depth"]
        tensor([[[ 1.,  3.],
                 [ 9., 11.]]])
    """

    def __init__(
        self,
        size: Sequence[int] = (120, 160),
        mode: str = "min",
        in_keys: Sequence | None = None,
        out_keys: Sequence | None = None,
        invalid_value: float = INVALID_DEPTH,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}.")
        if len(size) != 2 or any(int(s) < 1 for s in size):
            raise ValueError(f"size must be (height, width) with positive values, got {size}.")
        in_keys = list(in_keys) if in_keys is not None else ["depth"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys) if out_keys else in_keys)
        self.size = (int(size[0]), int(size[1]))
        self.mode = mode
        self.invalid_value = float(invalid_value)

    def _apply_transform(self, depth: torch.Tensor) -> torch.Tensor:
        if depth.ndim < 3 or depth.shape[-3] != 1:
            raise ValueError(
                f"DepthDownsample expects (..., 1, H, W) depth, got shape {tuple(depth.shape)}."
            )
        check_dtype(depth.dtype, "DepthDownsample")
        depth = finite_depth(depth, self.invalid_value)  # NaN and inf: no reading
        if tuple(depth.shape[-2:]) == self.size:
            return depth
        lead = depth.shape[:-3]
        flat = depth.reshape(-1, 1, *depth.shape[-2:])
        if self.mode == "nearest":
            out = F.interpolate(flat, size=self.size, mode="nearest")
        else:
            valid = flat != self.invalid_value
            if self.mode == "mean":
                total = F.adaptive_avg_pool2d(torch.where(valid, flat, 0.0), self.size)
                count = F.adaptive_avg_pool2d(valid.to(flat.dtype), self.size)
                out = total / count.clamp_min(1e-12)
                empty = count == 0
            else:
                inf = torch.tensor(float("inf"), dtype=flat.dtype, device=flat.device)
                out = -F.adaptive_max_pool2d(-torch.where(valid, flat, inf), self.size)
                empty = torch.isinf(out)
            out = torch.where(empty, torch.full_like(out, self.invalid_value), out)
        return out.reshape(*lead, 1, *self.size)

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return self._call(tensordict_reset)

    def _resized_spec(self, spec: TensorSpec) -> TensorSpec:
        check_dtype(spec.dtype, "DepthDownsample")  # when the env is built, not at its first step
        shape = (*spec.shape[:-2], *self.size)
        if isinstance(spec, Bounded):
            low, high = spec.space.low.min(), spec.space.high.max()
            return Bounded(low, high, shape=shape, dtype=spec.dtype, device=spec.device)
        return Unbounded(shape=shape, dtype=spec.dtype, device=spec.device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        """Declare the resized depth spec for every output key."""
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            if in_key in observation_spec.keys(True):
                observation_spec[out_key] = self._resized_spec(observation_spec[in_key])
        return observation_spec

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(size={self.size}, mode={self.mode!r}, "
            f"in_keys={self.in_keys}, out_keys={self.out_keys})"
        )
