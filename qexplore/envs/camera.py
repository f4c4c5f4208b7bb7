"""Kinect v1 depth camera rendered with PyBullet's ``getCameraImage``.

The OpenGL depth buffer is converted to metric z-depth (distance along the optical axis, the
quantity a Kinect reports), not left as the raw non-linear buffer.
"""

from __future__ import annotations

import math
import pkgutil
import warnings

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from qexplore.envs.config import INVALID_DEPTH, CorridorConfig

#: Clip planes of the projection; far beyond ``max_range`` so out-of-range is detectable.
NEAR_PLANE = 0.02
FAR_PLANE = 20.0


def projection_matrix(
    hfov_deg: float, vfov_deg: float, near: float = NEAR_PLANE, far: float = FAR_PLANE
) -> list[float]:
    """OpenGL projection (column-major) with independent horizontal and vertical FOV.

    ``computeProjectionMatrixFOV`` ties both FOVs to the aspect ratio; the Kinect's 57 x 43
    degrees at 640 x 480 does not have square pixels in that sense, so we build it directly.
    """
    fx = 1.0 / math.tan(math.radians(hfov_deg) / 2)
    fy = 1.0 / math.tan(math.radians(vfov_deg) / 2)
    a = -(far + near) / (far - near)
    b = -2.0 * far * near / (far - near)
    return [fx, 0, 0, 0, 0, fy, 0, 0, 0, 0, a, -1, 0, 0, b, 0]


def buffer_to_metric(
    buffer: np.ndarray, near: float = NEAR_PLANE, far: float = FAR_PLANE
) -> np.ndarray:
    """Convert an OpenGL depth buffer in [0, 1] to metric z-depth in metres (float32)."""
    buffer = buffer.astype(np.float64, copy=False)
    return (far * near / (far - (far - near) * buffer)).astype(np.float32)


def load_egl(client: BulletClient) -> bool:
    """Load PyBullet's EGL renderer plugin into ``client``; return whether it loaded."""
    loader = pkgutil.get_loader("eglRenderer")
    if loader is None:
        return False
    plugin = client.loadPlugin(loader.get_filename(), "_eglRendererPlugin")  # type: ignore
    return plugin >= 0


class KinectCamera:
    """A forward-facing depth camera attached to the robot base.

    Args:
        client: The env's own PyBullet client.
        config: Resolution, field of view, range, mounting and renderer.

    Raises:
        RuntimeError: If ``renderer="egl"`` and the EGL plugin does not load.
    """

    def __init__(self, client: BulletClient, config: CorridorConfig) -> None:
        self._client = client
        self._config = config
        self._projection = projection_matrix(config.hfov_deg, config.vfov_deg)
        self._offset = np.array(
            [config.camera_forward, 0.0, config.camera_height - config.wheel_radius]
        )
        self.renderer_name = "tiny"
        self._renderer = pybullet.ER_TINY_RENDERER
        if config.renderer in ("egl", "auto"):
            if load_egl(client):
                self.renderer_name = "egl"
                self._renderer = pybullet.ER_BULLET_HARDWARE_OPENGL
            elif config.renderer == "egl":
                raise RuntimeError(
                    "renderer='egl' was asked for but PyBullet's EGL plugin did not load "
                    "(no EGL driver?). Use renderer='tiny' (CPU, works everywhere) or 'auto'."
                )
            else:
                warnings.warn(
                    "EGL plugin did not load; falling back to TinyRenderer.",
                    RuntimeWarning,
                    stacklevel=2,
                )

    def render_metric(
        self, position: tuple[float, ...], quaternion: tuple[float, ...]
    ) -> np.ndarray:
        """Render metric z-depth (H, W) in metres, with no range limits applied."""
        rot = np.array(self._client.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
        eye = np.asarray(position) + rot @ self._offset
        forward, up = rot[:, 0], rot[:, 2]
        view = self._client.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())
        cfg = self._config
        _, _, _, buffer, _ = self._client.getCameraImage(
            cfg.width,
            cfg.height,
            view,
            self._projection,
            renderer=self._renderer,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            shadow=0,
        )
        return buffer_to_metric(np.reshape(buffer, (cfg.height, cfg.width)))

    def apply_range(self, metric: np.ndarray) -> np.ndarray:
        """The sensor reading: pixels outside [min_range, max_range] become ``INVALID_DEPTH``."""
        cfg = self._config
        valid = (metric >= cfg.min_range) & (metric <= cfg.max_range)
        return np.where(valid, metric, np.float32(INVALID_DEPTH))
