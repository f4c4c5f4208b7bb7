"""The depth unit of qexplore's transforms, and a conversion from what depth cameras give.

``DepthDownsample``, ``DepthNoise`` and ``FrozenCNNFeatures`` read floating-point depth in
metres, with invalid pixels at ``INVALID_DEPTH`` (0.0), as the simulator renders it. Real depth
cameras and their drivers (Kinect, RealSense, ROS ``16UC1`` images) give ``uint16``
millimetres with 0 for no reading: [`DepthToMetres`][qexplore.transforms.DepthToMetres] converts
that, and the transforms refuse integer depth, and the noise model and the CNN depth beyond
`MAX_METRIC_DEPTH`, with a message naming the conversion.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, TensorSpec, Unbounded
from torchrl.envs.transforms import Transform

from qexplore.envs.config import INVALID_DEPTH

#: Metres beyond any depth camera's range: depth above it is taken for millimetres.
MAX_METRIC_DEPTH = 100.0
_CONVERT = ("Convert sensor depth first, e.g. uint16 millimetres with "
            "qexplore.transforms.DepthToMetres(scale=0.001).")


def check_dtype(dtype: torch.dtype, owner: str) -> None:
    """Raise ``ValueError`` unless ``dtype`` is a floating-point dtype (depth in metres)."""
    if not dtype.is_floating_point:
        raise ValueError(f"{owner} expects floating-point depth in metres, got {dtype}. "
                         + _CONVERT)


def check_metres(depth: torch.Tensor, owner: str) -> None:
    """Raise ``ValueError`` unless ``depth`` is floating point and reads no more than 100 m."""
    check_dtype(depth.dtype, owner)
    if depth.numel() and float(depth.amax()) > MAX_METRIC_DEPTH:
        raise ValueError(f"{owner} expects depth in metres, got values up to "
                         f"{float(depth.amax()):g}, beyond {MAX_METRIC_DEPTH:g} m: millimetres? "
                         + _CONVERT)


class DepthToMetres(Transform):
    """Convert sensor depth (``uint16`` millimetres, say) to the float32 metres qexplore uses.

    Args:
        scale: Metres per sensor unit: 0.001 for millimetres (Kinect and RealSense drivers,
            ROS ``16UC1``), 1.0 for depth already in metres.
        sensor_invalid: The sensor's no-reading value (0 for those drivers); such pixels
            become ``invalid_value``.
        in_keys: Keys to convert (default ``["depth"]``).
        out_keys: Output keys (default: the same as ``in_keys``).
        invalid_value: The value that marks invalid pixels in the output.

    Raises:
        ValueError: If ``scale`` is not a positive number.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict({"depth": torch.tensor([[[0, 600, 3500]]], dtype=torch.uint16)}, [])
        >>> DepthToMetres(scale=0.001)(td)["depth"]
        tensor([[[0.0000, 0.6000, 3.5000]]])
    """

    def __init__(self, scale: float = 0.001, sensor_invalid: float = 0,
                 in_keys: Sequence | None = None, out_keys: Sequence | None = None,
                 invalid_value: float = INVALID_DEPTH) -> None:
        if not scale > 0:  # also refuses nan
            raise ValueError(f"scale is metres per sensor unit and must be > 0 (0.001 for "
                             f"millimetres), got {scale!r}.")
        in_keys = list(in_keys) if in_keys is not None else ["depth"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys) if out_keys else in_keys)
        self.scale = float(scale)
        self.sensor_invalid = sensor_invalid
        self.invalid_value = float(invalid_value)

    def _apply_transform(self, depth: torch.Tensor) -> torch.Tensor:
        metres = depth.to(torch.float32) * self.scale
        return torch.where(depth == self.sensor_invalid,
                           torch.full_like(metres, self.invalid_value), metres)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
               ) -> TensorDictBase:
        return self._call(tensordict_reset)

    def _metres_spec(self, spec: TensorSpec) -> TensorSpec:
        if isinstance(spec, Bounded):
            # Through float64: torch has no min or max of uint16 tensors.
            low = min(float(spec.space.low.double().min()) * self.scale, self.invalid_value)
            high = max(float(spec.space.high.double().max()) * self.scale, self.invalid_value)
            return Bounded(low, high, shape=spec.shape, dtype=torch.float32, device=spec.device)
        return Unbounded(shape=spec.shape, dtype=torch.float32, device=spec.device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        """Declare float32 metres (bounds scaled) for every output key."""
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            if in_key in observation_spec.keys(True):
                observation_spec[out_key] = self._metres_spec(observation_spec[in_key])
        return observation_spec

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(scale={self.scale}, in_keys={self.in_keys}, "
                f"out_keys={self.out_keys})")
