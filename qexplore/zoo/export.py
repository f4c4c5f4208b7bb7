"""A policy as one ONNX graph, for a robot: raw depth in metres to the command and Q-values.

The graph holds what :class:`~qexplore.zoo.api.DepthPolicy` does: ``DepthDownsample`` from
the camera's full frame to the CNN's 160 x 120, the frozen CNN and the Q-head, then the
greedy command. Input ``depth``: float32 (B, 1, H, W) metres, 0 (or NaN, or +-inf) for no
reading (H x W fixed when exporting, the batch free); the graph cannot refuse millimetres or
negative depth, so its caller checks the units. Outputs ``command`` (int64 (B,), 0 left, 1 straight,
2 right) and ``q_values`` (float32 (B, 3)). Needs the ``export`` extra
(``pip install -e '.[export]'`` in the clone: onnx, and onnxruntime to run it).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
from torch import nn

from qexplore._atomic import atomic_path, refuse_missing_folder
from qexplore.zoo.api import DepthPolicy, depth_policy

#: The depth frame a graph reads by default: the Kinect v1's full frame (height, width).
FRAME = (480, 640)
#: The ONNX operator set written.
OPSET = 17


class _Greedy(nn.Module):
    """Q-values and their argmax, the two outputs of the graph."""

    def __init__(self, policy: DepthPolicy) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, depth: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        q = self.policy(depth)
        return q.argmax(-1), q


def export_onnx(
    source: str | Path,
    path: str | Path,
    frame: tuple[int, int] = FRAME,
    folder: str | Path | None = None,
) -> Path:
    """Write the policy of a run folder, checkpoint or ``zoo:NAME`` as one ONNX graph.

    Args:
        source: The policy.
        path: The ``.onnx`` file to write.
        frame: The camera frame the graph reads, (height, width) pixels.
        folder: The zoo folder, for a ``zoo:`` name.

    Returns:
        ``path``.

    Raises:
        ImportError: Without onnx (the ``export`` extra).
        ValueError: For a policy that reads more than one frame, a frame smaller than the
            CNN's input, or a ``path`` whose folder does not exist (it is not made, as ``cp``
            does not make it).
    """
    try:
        import onnx  # noqa: F401  (torch's exporter needs it)
    except ImportError:
        raise ImportError(
            "ONNX export needs onnx: pip install onnx onnxruntime (the export "
            "extra: pip install -e '.[export]' in the clone)"
        ) from None
    refuse_missing_folder(path)
    height, width = frame
    if height < 120 or width < 160:
        raise ValueError(
            f"frame {width}x{height} is smaller than the CNN's 160x120 input; "
            "give the camera's full frame, e.g. 640x480."
        )
    policy, _ = depth_policy(source, folder)
    example = torch.zeros(1, 1, height, width)
    with atomic_path(path) as partial, torch.no_grad(), warnings.catch_warnings():
        # The tracer warns of each shape check it bakes in: the frame size is fixed here.
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        # The TorchScript exporter needs onnx alone; the dynamo one needs onnxscript too,
        # so the former is used, and its notice that it is the legacy one is not shown.
        warnings.filterwarnings(
            "ignore", "You are using the legacy TorchScript", DeprecationWarning
        )
        torch.onnx.export(
            _Greedy(policy),
            (example,),
            str(partial),
            dynamo=False,
            input_names=["depth"],
            output_names=["command", "q_values"],
            opset_version=OPSET,
        )
    return Path(path)
