"""Videos of driven episodes: depth frames as pictures, written as GIF or MP4."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from qexplore._atomic import atomic_path
from qexplore._progress import progress_bar


def depth_to_rgb(depth: np.ndarray, max_depth: float = 4.0) -> np.ndarray:
    """(H, W) metres to an (H, W, 3) uint8 picture: near is bright, invalid (0) is black."""
    scaled = np.where(depth > 0, 1.0 - np.clip(depth / max_depth, 0, 1) * 0.85, 0.0)
    grey = (scaled * 255).astype(np.uint8)
    return np.repeat(grey[..., None], 3, axis=-1)


def check_video_path(path: str | Path) -> Path:
    """Refuse, before any frame is driven, a video path that :func:`write_video` cannot write.

    Raises:
        ValueError: If the name does not end in .gif or .mp4.
        ImportError: If the package that writes that format is missing.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"Videos are written as .gif or .mp4, got {path.name!r}.")
    try:
        if suffix == ".mp4":
            import imageio_ffmpeg  # noqa: F401
        else:
            from PIL import Image  # noqa: F401
    except ImportError:
        extra = (
            "imageio-ffmpeg: pip install 'qexplore[video]' (or write a .gif)"
            if suffix == ".mp4"
            else "Pillow: pip install 'qexplore[plots]'"
        )
        raise ImportError(f"{suffix[1:].upper()} videos need {extra}") from None
    return path


#: The commands' names, by action index, for the captions.
COMMANDS = ("left", "straight", "right")
#: The caption strip's height in pixels, under each frame.
CAPTION_HEIGHT = 14


def caption(frame: np.ndarray, step: int, command: int, q_values: list[float]) -> np.ndarray:
    """``frame`` with a strip under it: the step, the command given and its Q-values.

    Needs Pillow (the ``plots`` extra, which GIFs need anyway); without it the frame is
    returned as it is.
    """
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError:
        return frame
    strip = Image.new("RGB", (frame.shape[1], CAPTION_HEIGHT))
    values = " / ".join(f"{q:.1f}" for q in q_values)
    ImageDraw.Draw(strip).text(
        (4, 1),
        f"step {step} | {COMMANDS[command]} | Q left / straight / right: {values}",
        fill=(255, 255, 255),
        font=ImageFont.load_default(size=CAPTION_HEIGHT - 3),
    )
    return np.concatenate([frame, np.asarray(strip)], axis=0)


def write_video(
    frames: list[np.ndarray], path: str | Path, fps: float, progress: bool = False
) -> Path:
    """Write (H, W, 3) uint8 frames as an animated GIF or an H.264 MP4 (atomically).

    GIFs need Pillow (``plots`` extra), MP4s imageio-ffmpeg (``video`` extra). ``progress``
    shows a bar of the frames written (a 300-frame GIF takes half a minute).

    Raises:
        ValueError, ImportError: As :func:`check_video_path`.
    """
    path = check_video_path(path)
    shown = progress_bar(
        frames, desc=f"writing {path.name}", unit="frame", disable=not progress, leave=False
    )
    if path.suffix.lower() == ".mp4":
        return _write_mp4(shown, frames[0].shape[:2], path, fps)
    from PIL import Image

    images = (Image.fromarray(f) for f in shown)  # one at a time: 300 frames are ~100 MB
    with atomic_path(path) as partial:
        next(images).save(
            partial, save_all=True, append_images=images, duration=round(1000 / fps), loop=0
        )
    return path


def _write_mp4(frames: Iterable[np.ndarray], size: tuple[int, ...], path: Path, fps: float) -> Path:
    import imageio_ffmpeg

    height, width = size
    # H.264 players want sizes in multiples of 16: pad with black rather than resample.
    pad = ((0, -height % 16), (0, -width % 16), (0, 0))
    with atomic_path(path) as partial:
        writer = imageio_ffmpeg.write_frames(
            str(partial),
            (width + pad[1][1], height + pad[0][1]),
            fps=fps,
            codec="libx264",
            quality=7,
            macro_block_size=16,
        )
        writer.send(None)  # start the encoder
        for frame in frames:
            writer.send(np.ascontiguousarray(np.pad(frame, pad)))
        writer.close()
    return path
