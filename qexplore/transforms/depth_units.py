"""The depth unit of qexplore's transforms, and a conversion from what depth cameras give.

``DepthDownsample``, ``DepthNoise`` and ``FrozenCNNFeatures`` read floating-point depth in
metres, with invalid pixels at ``INVALID_DEPTH`` (0.0), as the simulator renders it. Real depth
cameras and their drivers (Kinect, RealSense, ROS ``16UC1`` images) give ``uint16``
millimetres with 0 for no reading: [`DepthToMetres`][qexplore.transforms.DepthToMetres] converts
that, and the transforms refuse integer depth, and the noise model and the CNN depth beyond
`MAX_METRIC_DEPTH` or below 0, with a message naming the conversion.

Drivers that publish float metres (ROS ``32FC1``) mark a pixel without a reading as NaN, and
some as +-inf: every transform reads a non-finite pixel as no reading, ``INVALID_DEPTH``
(`finite_depth()`), as the exported ONNX graph and ``qexplore.zoo.GymPolicy`` do.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, TensorSpec, Unbounded
from torchrl.envs.transforms import Transform

from qexplore.envs.config import INVALID_DEPTH

#: Metres beyond any depth camera's range: depth above it is taken for millimetres.
MAX_METRIC_DEPTH = 100.0
#: Float sensor depth that reads below this everywhere is taken for metres already: as
#: millimetres it would be a frame within 2 cm of the camera.
METRES_IF_BELOW = 20.0
_CONVERT = (
    "Convert sensor depth first, e.g. uint16 millimetres with "
    "qexplore.transforms.DepthToMetres(scale=0.001)."
)


def check_dtype(dtype: torch.dtype, owner: str) -> None:
    """Raise ``ValueError`` unless ``dtype`` is a floating-point dtype (depth in metres)."""
    if not dtype.is_floating_point:
        raise ValueError(
            f"{owner} expects floating-point depth in metres, got {dtype}. " + _CONVERT
        )


def finite_depth(depth: torch.Tensor, invalid_value: float = INVALID_DEPTH) -> torch.Tensor:
    """``depth`` with every NaN and +-inf pixel at ``invalid_value``: no reading.

    Examples:
        >>> import torch
        >>> finite_depth(torch.tensor([1.5, float("nan"), float("inf"), -float("inf")]))
        tensor([1.5000, 0.0000, 0.0000, 0.0000])
    """
    # where + isfinite, not nan_to_num: ONNX export writes it as IsNaN / IsInf.
    return torch.where(torch.isfinite(depth), depth, torch.full_like(depth, invalid_value))


def check_metres(depth: torch.Tensor, owner: str) -> None:
    """Raise ``ValueError`` unless ``depth`` is floating-point metres, in [0, 100] m.

    Non-finite pixels are no readings (`finite_depth()`) and pass.
    """
    check_dtype(depth.dtype, owner)
    finite = depth[torch.isfinite(depth)]
    if not finite.numel():
        return
    if float(finite.amax()) > MAX_METRIC_DEPTH:
        raise ValueError(
            f"{owner} expects depth in metres, got values up to "
            f"{float(finite.amax()):g}, beyond {MAX_METRIC_DEPTH:g} m: "
            "millimetres? " + _CONVERT
        )
    if float(finite.amin()) < 0:
        raise ValueError(
            f"{owner} expects depth in metres, >= 0 (0 for no reading), got "
            f"values down to {float(finite.amin()):g}: is it a disparity or an "
            "offset image? " + _CONVERT
        )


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

    def __init__(
        self,
        scale: float = 0.001,
        sensor_invalid: float = 0,
        in_keys: Sequence | None = None,
        out_keys: Sequence | None = None,
        invalid_value: float = INVALID_DEPTH,
    ) -> None:
        if not scale > 0:  # also refuses nan
            raise ValueError(
                f"scale is metres per sensor unit and must be > 0 (0.001 for "
                f"millimetres), got {scale!r}."
            )
        in_keys = list(in_keys) if in_keys is not None else ["depth"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys) if out_keys else in_keys)
        self.scale = float(scale)
        self.sensor_invalid = sensor_invalid
        self.invalid_value = float(invalid_value)

    def _apply_transform(self, depth: torch.Tensor) -> torch.Tensor:
        if depth.dtype.is_floating_point and self.scale < 1 and depth.numel():
            finite = depth[torch.isfinite(depth)]
            if finite.numel() and float(finite.abs().amax()) < METRES_IF_BELOW:
                warnings.warn(
                    f"DepthToMetres(scale={self.scale:g}) got float depth that reads "
                    f"at most {float(finite.abs().amax()):g}: metres already? Then "
                    "give it as it is (or DepthToMetres(scale=1.0)).",
                    UserWarning,
                    stacklevel=2,
                )
        metres = depth.to(torch.float32) * self.scale
        unread = (depth == self.sensor_invalid) | ~torch.isfinite(metres)
        return torch.where(unread, torch.full_like(metres, self.invalid_value), metres)

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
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
        return (
            f"{type(self).__name__}(scale={self.scale}, in_keys={self.in_keys}, "
            f"out_keys={self.out_keys})"
        )
