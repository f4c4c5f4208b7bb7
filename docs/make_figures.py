"""Draw the documentation figures that need a plotting library (pip install qexplore[plots]).

python docs/make_figures.py          # writes docs/depth_noise.png
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from qexplore.envs import CorridorEnv  # noqa: E402
from qexplore.transforms import DepthNoise  # noqa: E402

HERE = Path(__file__).parent


def depth_noise_figure(path: Path = HERE / "depth_noise.png") -> Path:
    """A clean Kinect frame of the circular corridor beside the same frame with DepthNoise."""
    env = CorridorEnv("circular")  # Kinect-native 640 x 480
    try:
        clean = env.reset()["depth"]
    finally:
        env.close()
    noisy = DepthNoise(seed=0)(TensorDict({"depth": clean.clone()}, []))["depth"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.9), constrained_layout=True)
    titles = ("clean depth", "DepthNoise (defaults)")
    for ax, image, title in zip(axes, (clean, noisy), titles, strict=True):
        shown = ax.imshow(image[0].numpy(), cmap="viridis", vmin=0, vmax=4)
        ax.set_title(title)
        ax.set_axis_off()
    fig.colorbar(shown, ax=axes, label="depth (m); 0 = invalid", shrink=0.9)
    fig.suptitle("Circular corridor, start pose, 640 x 480 Kinect v1 model")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(depth_noise_figure())
