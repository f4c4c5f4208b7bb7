"""What a finished run leaves for people to read: ``results.md`` and a video of its best weights.

The paper's own results (Sec. IV.B, Fig. 6) are :data:`~qexplore.experiments.paper.PAPER`;
every table puts ours beside them.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tensordict import TensorDictBase

from qexplore._atomic import atomic_path
from qexplore.config import load_run_config
from qexplore.envs.topdown import TopDownRenderer
from qexplore.evaluation import Episode, run_episodes
from qexplore.experiments.figures import plot_run, plural
from qexplore.experiments.loading import load_run
from qexplore.experiments.paper import PAPER, PAPER_STEP_CAP
from qexplore.experiments.video import caption, depth_to_rgb, write_video
from qexplore.runs.records import (
    best_checkpoint,
    depth_scores,
    mean_score,
    read_summary,
    read_tests,
)


@dataclass
class Drive:
    """A recorded greedy episode: its video frames, their rate and the episode."""

    frames: list[np.ndarray]
    fps: float
    episode: Episode


def drive(
    run_or_checkpoint: str | Path,
    max_steps: int,
    seed: int = 0,
    progress: bool = False,
    speed: float = 1.0,
    **run_options: Any,
) -> Drive:
    """Drive one greedy episode, keeping depth view + top-down view frames side by side.

    Each frame has a caption: the step, the command the policy gave and its Q-values.
    ``run_options`` are :func:`~qexplore.experiments.loading.load_run`'s (``world``, start jitter,
    ``noise``, ``mirror``); ``progress`` shows a bar of the steps; ``speed`` plays the video
    that many times faster than the robot drove (1: real time, a frame per 0.4 s command).

    Raises:
        ValueError: If ``speed`` is not a positive number; as ``load_run``.
    """
    if not speed > 0:
        raise ValueError(f"speed must be > 0 (1 plays in real time), got {speed!r}.")
    _, _, env, actor = load_run(run_or_checkpoint, seed, max_steps, keep_depth=True, **run_options)
    fps = speed / env.base_env.config.control_period  # speed 1: one frame per command
    frames: list[np.ndarray] = []
    path: list[np.ndarray] = []
    renderers: list[TopDownRenderer] = []

    def record(td: TensorDictBase) -> None:
        if not renderers:  # after the reset: with a procedural world it builds the network
            renderers.append(TopDownRenderer(env.base_env.world, max_pixels=240))
        path.append(td["pose"].numpy())
        depth = depth_to_rgb(td["depth"][0].numpy())
        scale = max(1, 240 // depth.shape[0])  # show small depth images enlarged
        depth = depth.repeat(scale, 0).repeat(scale, 1)
        top = renderers[0].draw(td["pose"].numpy(), np.stack(path))
        height = max(depth.shape[0], top.shape[0])
        pad = [np.pad(im, ((0, height - im.shape[0]), (0, 4), (0, 0))) for im in (depth, top)]
        frames.append(
            caption(
                np.concatenate(pad, axis=1),
                len(frames),
                int(td["action"]),
                td["action_value"].tolist(),
            )
        )

    try:
        (episode,) = run_episodes(
            actor,
            env,
            1,
            max_steps,
            progress=progress,
            watch=record,
            desc=f"driving {Path(run_or_checkpoint).name}",
        )
    finally:
        env.close()
    return Drive(frames, fps, episode)


def write_results(
    run_dir: str | Path, video_steps: int = 300, progress: bool = False
) -> tuple[Path, list[Path]]:
    """Write the figures, ``results.md`` and ``best.gif`` of a finished run.

    Figures and video need the ``plots`` extra; without it ``results.md`` says so.

    Args:
        run_dir: The run folder.
        video_steps: Step cap of the video of the best checkpoint.
        progress: Show bars of the video's steps driven and frames written.

    Returns:
        The path of ``results.md`` and those of the figures drawn.
    """
    # The finished training graph's reference cycles (TorchRL modules) still hold the replay
    # memory until a collection; free it before drawing and recording.
    gc.collect()

    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    world = summary["world"]
    checkpoint, best_iteration, best_score = best_checkpoint(run_dir)
    cap = load_run_config(run_dir).eval.max_steps
    lines = [
        f"# {run_dir.name}",
        "",
        f"Preset `{summary['preset']}`, world `{world}`, seed {summary['seed']}, "
        f"{summary['iterations']} iterations in {summary['wall_time_s']:.0f} s.",
        "",
        "| | step cap | final test score | best test score |",
        "|---|---:|---:|---:|",
        f"| this run | {cap} | {summary['final_test_score']:.1f} | {best_score:.1f} "
        f"(iteration {best_iteration}) |",
    ]
    if world in PAPER:
        stat, value, meaning = PAPER[world]
        cells = [f"{value:g}: {meaning}" if stat == s else "" for s in ("final", "best")]
        lines.append(f"| paper (Fig. 6) | {PAPER_STEP_CAP} | {cells[0]} | {cells[1]} |")
        if cap != PAPER_STEP_CAP:
            lines += [
                "",
                f"This run's evaluation episodes stop after {cap} steps, the paper's "
                f"after {PAPER_STEP_CAP}: a score here is at most {cap}. Train with "
                f"`eval.max_steps={PAPER_STEP_CAP}` to compare like with like.",
            ]
    tests = read_tests(run_dir)
    if depth_scores(tests[-1]):
        clean = [mean_score(t, noisy=False) for t in tests]
        lines += [
            "",
            f"Tested on clean and noisy depth (`eval.noisy_too`): the scores above are "
            f"the mean of both; the clean episodes alone score {clean[-1]:.1f} in the "
            f"final round and {max(clean):.1f} at best.",
        ]
    lines += [
        "",
        "Evaluation rounds (greedy episodes from jittered starts):",
        "",
        "| iteration | mean score | steps per episode | ends |",
        "|---:|---:|---|---|",
    ]
    for test in tests:
        episodes = [Episode.from_json(row) for row in test["episodes"]]
        score = f"{mean_score(test):.1f}"
        if depths := depth_scores(test):  # eval.noisy_too: the clean episodes come first
            score += f" (clean {depths['clean']:.1f}, noisy {depths['noisy']:.1f})"
        lines.append(
            f"| {test['iteration']} | {score} | "
            f"{', '.join(str(e.steps) for e in episodes)} | "
            f"{', '.join(e.end for e in episodes)} |"
        )
    try:
        figures = plot_run(run_dir, world)
        lines += ["", " ".join(f"![{f.stem}]({f.name})" for f in figures), ""]
    except ImportError as err:
        figures, lines = [], lines + ["", f"No figures: {err}", ""]
    try:
        # A run trained on procedural corridors is filmed in a held-out network.
        recorded = drive(
            checkpoint,
            video_steps,
            progress=progress,
            world="procedural:heldout" if world == "procedural" else None,
        )
        write_video(recorded.frames, run_dir / "best.gif", fps=recorded.fps, progress=progress)
        lines += [
            f"Video of the best checkpoint ({checkpoint.name}): `best.gif`, "
            f"{plural(recorded.episode.steps, 'step')}, score "
            f"{recorded.episode.score:.0f}, ends: {recorded.episode.end}.",
            "",
            "![best](best.gif)",
            "",
        ]
    except ImportError as err:
        lines += [f"No video: {err}", ""]
    with atomic_path(run_dir / "results.md") as partial:
        partial.write_text("\n".join(lines))
    return run_dir / "results.md", figures
