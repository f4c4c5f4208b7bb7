"""Frozen pre-trained CNN features as a TorchRL transform (the Q-network's observation)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Compose, Transform

from qexplore.models.cnn import DepthCNN, load_cnn
from qexplore.transforms.depth_downsample import DepthDownsample
from qexplore.transforms.depth_units import check_dtype, check_metres, finite_depth


class FrozenCNNFeatures(Transform):
    """Replace nothing, add ``features``: the last-ReLU maps of a frozen depth CNN.

    The CNN stays in eval mode with ``requires_grad=False`` even under ``env.train()``; one
    batched forward pass covers any leading batch dimensions; ``.to(device)`` moves it.

    Depth must be floating point in metres with invalid pixels at 0.0, as the simulator
    renders it: the CNN reads invalid pixels as 4 m and divides by 4 m. Integer depth and
    depth beyond 100 m (millimetres, most likely) are refused; convert sensor depth with
    [`DepthToMetres`][qexplore.transforms.DepthToMetres]. A
    [`DepthDownsample`][qexplore.transforms.DepthDownsample] before it in the same env whose
    ``mode`` differs from the one the weights were trained on (their ``downsample_mode`` metadata;
    ``"min"`` for the shipped ones) gives a ``UserWarning``.

    Args:
        weights: A weights file from ``qexplore pretrain``, a
            [`DepthCNN`][qexplore.models.DepthCNN], the name of weights shipped with qexplore
            (``"pretrain"``, ``"procedural"``) or ``None`` for ``"pretrain"``.
        in_keys: Depth key(s) read (default ``["depth"]``), shape (..., 1, 120, 160).
        out_keys: Feature key(s) written (default ``["features"]``).
        flatten: Write (..., 19200) vectors instead of (..., 64, 15, 20) maps.

    Raises:
        ValueError: If the weights cannot be loaded, or (at run time) the depth size is not
            the CNN's input size.

    Examples:
        >>> from qexplore.envs import CorridorEnv
        >>> from torchrl.envs import TransformedEnv
        >>> env = TransformedEnv(CorridorEnv("straight", width=160, height=120),
        ...                      FrozenCNNFeatures())
        >>> env.reset()["features"].shape
        torch.Size([64, 15, 20])
        >>> env.close()
    """

    def __init__(
        self,
        weights: str | Path | DepthCNN | None = None,
        in_keys: Sequence | None = None,
        out_keys: Sequence | None = None,
        flatten: bool = False,
    ) -> None:
        in_keys = list(in_keys) if in_keys is not None else ["depth"]
        out_keys = list(out_keys) if out_keys is not None else ["features"]
        if len(in_keys) != len(out_keys):
            raise ValueError(
                f"in_keys {in_keys} and out_keys {out_keys} must have the same length."
            )
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.meta: dict[str, Any]
        if isinstance(weights, DepthCNN):
            cnn, self.meta = weights, {}
        else:
            cnn, self.meta = load_cnn(weights)
        self.cnn = cnn.eval().requires_grad_(False)
        self.flatten = flatten
        shape = cnn.feature_shape
        self.feature_shape = (int(torch.tensor(shape).prod()),) if flatten else tuple(shape)

    def _check_size(self, shape: Sequence[int]) -> None:
        size = self.cnn.input_size
        if len(shape) < 3 or tuple(shape[-3:]) != (1, *size):
            raise ValueError(
                f"FrozenCNNFeatures expects depth of shape (..., 1, {size[0]}, {size[1]}) (the "
                f"CNN's input), got {tuple(shape)}. Put DepthDownsample(size={size}) before it."
            )

    def check_metadata(self, **expected: object) -> None:
        """Check the weights' metadata, e.g. how the depth they were trained on was pooled.

        ``check_metadata(downsample_mode="min")`` makes sure weights trained on min-pooled
        depth are used in a pipeline that min-pools.

        Args:
            **expected: Metadata keys and the values they must hold.

        Raises:
            ValueError: If a key is missing from the weights' metadata or holds another value.
        """
        for key, value in expected.items():
            if key not in self.meta:
                raise ValueError(
                    f"The CNN weights carry no metadata {key!r} (known: "
                    f"{sorted(self.meta)}); cannot check it is {value!r}."
                )
            if self.meta[key] != value:
                raise ValueError(
                    f"The CNN weights were made with {key}={self.meta[key]!r} but "
                    f"this pipeline uses {value!r}; retrain with `qexplore "
                    "pretrain` or change the pipeline."
                )

    def train(self, mode: bool = True) -> FrozenCNNFeatures:
        """Keep the CNN in eval mode whatever the parent module does (it is frozen)."""
        super().train(mode)
        self.cnn.eval()
        return self

    def _warn_on_downsample_mismatch(self) -> None:
        """Warn if a DepthDownsample feeding this transform pools unlike the CNN's data."""
        trained = self.meta.get("downsample_mode")
        parent = self.parent
        if trained is None or parent is None:
            return
        before = parent.transform
        for t in before if isinstance(before, Compose) else [before]:
            if (
                isinstance(t, DepthDownsample)
                and t.mode != trained
                and set(map(str, t.out_keys)) & set(map(str, self.in_keys))
            ):
                warnings.warn(
                    f"DepthDownsample(mode={t.mode!r}) feeds CNN weights trained on depth "
                    f"pooled with mode={trained!r}: the features will differ from those the "
                    f"weights were trained and evaluated on. Use "
                    f"DepthDownsample(mode={trained!r}).",
                    UserWarning,
                    stacklevel=3,
                )

    @torch.no_grad()
    def _apply_transform(self, depth: torch.Tensor) -> torch.Tensor:
        check_metres(depth, "FrozenCNNFeatures")  # the units first: mm frames are also larger
        self._check_size(depth.shape)
        depth = finite_depth(depth)  # NaN and inf: no reading
        size = self.cnn.input_size
        lead = depth.shape[:-3]
        weight = self.cnn.classifier.weight
        features = self.cnn.features(depth.reshape(-1, 1, *size).to(weight.device, weight.dtype))
        # Back where the depth came from: a CNN on the GPU serves an env on the CPU.
        return features.reshape(*lead, *self.feature_shape).to(depth.device)

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        reset = tensordict.get("_reset", None) if tensordict is not None else None
        if reset is None or not tensordict_reset.batch_dims or bool(reset.all()):
            return self._call(tensordict_reset)
        # A partial reset of batched envs: TorchRL keeps the other envs' step output (it merges
        # by the mask), so only the envs being reset get a forward pass; the others' rows are
        # zeros that nothing reads. Their features equal those of the whole batch's pass.
        rows = reset.reshape(tensordict_reset.batch_size)
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            depth = tensordict_reset.get(in_key)
            features = self._apply_transform(depth[rows])
            full = features.new_zeros((*tensordict_reset.batch_size, *features.shape[1:]))
            full[rows] = features
            tensordict_reset.set(out_key, full)
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        """Declare the features spec; fails early if the depth spec has the wrong size."""
        self._warn_on_downsample_mismatch()
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            if in_key in observation_spec.keys(True):
                spec = observation_spec[in_key]
                self._check_size(spec.shape)
                check_dtype(spec.dtype, "FrozenCNNFeatures")
                observation_spec[out_key] = Unbounded(
                    shape=(*spec.shape[:-3], *self.feature_shape),
                    dtype=torch.float32,
                    device=spec.device,
                )
        return observation_spec

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(feature_shape={self.feature_shape}, "
            f"in_keys={self.in_keys}, out_keys={self.out_keys})"
        )
