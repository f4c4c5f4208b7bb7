"""Figures of a run folder, drawn like the paper's (needs ``pip install qexplore[plots]``).

- ``fig4_loss.png``: batch loss per iteration, raw and smoothed (Fig. 4);
- ``fig5_qvalues.png``: mean Q-value of the fixed test set per command at each checkpoint (Fig. 5);
- ``fig6_scores.png``: mean score of the greedy test episodes (Fig. 6), and of the clean and
  the noisy ones apart for runs tested on both (``eval.noisy_too``);
- ``trajectories.png``: the last test episodes' paths on the top-down map, collisions marked.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from qexplore._atomic import atomic_path
from qexplore.config import EnvSection, load_run_config
from qexplore.envs.core import ACTIONS
from qexplore.envs.topdown import TopDownRenderer
from qexplore.experiments.paper import PAPER
from qexplore.runs.records import read_scalar, read_summary, read_tests


def _pyplot():  # type: ignore[no-untyped-def]
    try:
        import matplotlib
    except ImportError:
        raise ImportError("Figures need matplotlib: pip install 'qexplore[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plural(count: int, noun: str) -> str:
    """``count`` and ``noun``, with an s unless ``count`` is 1: ``1 step``, ``2 steps``."""
    return f"{count} {noun}{'' if count == 1 else 's'}"


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (the first points average what exists so far)."""
    if len(values) == 0:
        return values
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    counts = np.minimum(np.arange(1, len(values) + 1), window)
    return (cumulative[1:] - cumulative[np.arange(1, len(values) + 1) - counts]) / counts


def plot_run(run_dir: str | Path, world: str) -> list[Path]:
    """Draw the four figures of a run folder next to its data; returns their paths."""
    plt = _pyplot()
    run_dir = Path(run_dir)
    written = []

    steps, loss = read_scalar(run_dir, "loss")
    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    ax.plot(steps, loss, color="0.75", linewidth=0.6, label="batch loss")
    ax.plot(steps, smooth(loss, 100), color="C0", label="moving average (100)")
    ax.set(xlabel="iteration", ylabel="loss", title=f"Fig. 4: batch loss, {world}")
    if len(loss) and loss.min() > 0:
        ax.set_yscale("log")
    ax.legend()
    written.append(_save(fig, run_dir / "fig4_loss.png", plt))

    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    for command in ACTIONS:
        s, q = read_scalar(run_dir, f"q_{command}")
        ax.plot(s, q, marker=".", label=command)
    ax.set(
        xlabel="iteration",
        ylabel="mean Q-value of the test set",
        title=f"Fig. 5: Q-values, {world}",
    )
    ax.legend()
    written.append(_save(fig, run_dir / "fig5_qvalues.png", plt))

    s, score = read_scalar(run_dir, "test_score")
    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    ax.plot(s, score, marker="o", label="all test episodes")
    for depth in ("clean", "noisy"):  # logged by runs tested on both (eval.noisy_too)
        s_depth, score_depth = read_scalar(run_dir, f"test_score_{depth}")
        if len(s_depth):
            ax.plot(s_depth, score_depth, marker=".", linestyle="--", label=f"{depth} depth")
    ax.set(xlabel="iteration", ylabel="mean test score", title=f"Fig. 6: test score, {world}")
    if len(ax.get_lines()) > 1:
        ax.legend()
    written.append(_save(fig, run_dir / "fig6_scores.png", plt))

    tests = read_tests(run_dir)
    if tests:
        env = load_run_config(run_dir).env
        written.append(plot_trajectories(tests[-1], env, run_dir / "trajectories.png"))
    return written


def plot_comparison(runs: dict[Path, str], out: str | Path) -> list[Path]:
    """Figs. 4-6 of several runs, one column per world, seeds overlaid; returns the paths.

    Named after the runs' preset (their ``summary.json``): ``paper_fig4_loss.png``,
    ``paper_fig5_qvalues.png`` and ``paper_fig6_scores.png`` in ``out`` for the paper's, and
    ``tuned_fig4_loss.png`` etc. for ``tuned`` (a YAML preset gives its file's stem). Fig. 6
    marks the paper's own score.

    Args:
        runs: Run folder -> its world.
        out: Folder for the figures.
    """
    plt = _pyplot()
    out = Path(out)
    prefix = "_".join(dict.fromkeys(Path(read_summary(run)["preset"]).stem for run in runs))
    worlds = list(dict.fromkeys(runs.values()))
    by_world = {w: [r for r, rw in runs.items() if rw == w] for w in worlds}

    def figure(title: str):  # type: ignore[no-untyped-def]
        fig, axes = plt.subplots(
            1, len(worlds), figsize=(5.2 * len(worlds), 3.6), constrained_layout=True, squeeze=False
        )
        fig.suptitle(title)
        return fig, axes[0]

    written = []
    fig, axes = figure("Fig. 4: batch loss (grey: raw, first seed; lines: moving average of 100)")
    for ax, world in zip(axes, worlds, strict=True):
        for i, run in enumerate(by_world[world]):
            steps, loss = read_scalar(run, "loss")
            if i == 0:
                ax.plot(steps, loss, color="0.8", linewidth=0.5)
            ax.plot(steps, smooth(loss, 100), linewidth=1, label=run.name)
        ax.set(xlabel="iteration", ylabel="loss", title=world, yscale="log")
        ax.legend(fontsize=7)
    written.append(_save(fig, out / f"{prefix}_fig4_loss.png", plt))

    fig, axes = figure("Fig. 5: mean Q-value of the fixed test states (mean over seeds)")
    for ax, world in zip(axes, worlds, strict=True):
        for command in ACTIONS:
            series = [read_scalar(run, f"q_{command}") for run in by_world[world]]
            length = min(len(s[1]) for s in series)
            ax.plot(
                series[0][0][:length],
                np.mean([s[1][:length] for s in series], axis=0),
                marker=".",
                label=command,
            )
        ax.set(xlabel="iteration", ylabel="mean Q-value", title=world)
        ax.legend(fontsize=7)
    written.append(_save(fig, out / f"{prefix}_fig5_qvalues.png", plt))

    fig, axes = figure("Fig. 6: mean score of the greedy test episodes")
    for ax, world in zip(axes, worlds, strict=True):
        for run in by_world[world]:
            steps, score = read_scalar(run, "test_score")
            ax.plot(steps, score, marker="o", markersize=3, linewidth=1, label=run.name)
        if world in PAPER:
            stat, value, _ = PAPER[world]
            ax.axhline(
                value, color="k", linestyle="--", linewidth=1, label=f"paper ({stat}): {value:g}"
            )
        ax.set(xlabel="iteration", ylabel="mean test score", title=world)
        ax.legend(fontsize=7)
    written.append(_save(fig, out / f"{prefix}_fig6_scores.png", plt))
    return written


def plot_trajectories(test: dict, env: EnvSection, path: Path) -> Path:
    """The paths of one evaluation round on the top-down map; a red x where an episode collided.

    Args:
        test: One round of ``tests.json``.
        env: The run's env settings, which say what world each episode drove: runs trained
            on procedural corridors test in several validation networks, and the first
            episode's network is drawn with the episodes driven in it.
        path: The PNG to write.
    """
    plt = _pyplot()
    world = test["episodes"][0].get("world", env.world)
    episodes = [e for e in test["episodes"] if e.get("world", env.world) == world]
    renderer = TopDownRenderer(env.episode_world(world), max_pixels=800)
    legend_rows = -(-len(episodes) // 2)  # two columns, below the map
    fig, ax = plt.subplots(
        figsize=(6, 6 * renderer.shape[0] / renderer.shape[1] + 0.4 + 0.16 * legend_rows),
        constrained_layout=True,
    )
    ax.imshow(renderer.draw(show_start=True))
    for i, episode in enumerate(episodes):
        poses = np.asarray(episode["path"])
        rows, cols = renderer.to_pixels(poses[:, 0], poses[:, 1])
        noisy = " (noisy depth)" if episode.get("noisy") else ""  # eval.noisy_too
        ax.plot(
            cols,
            rows,
            linewidth=1.5,
            linestyle="--" if noisy else "-",
            label=f"episode {i + 1}{noisy}: {plural(episode['steps'], 'step')}, "
            f"score {episode['score']:.0f}",
        )
        if episode["cause"] != 0:
            ax.plot(cols[-1], rows[-1], "rx", markersize=10, markeredgewidth=2)
    _scale_bar(ax, renderer)
    ax.set_axis_off()
    ax.set_title(f"test episodes at iteration {test['iteration']}, {world} (x: collision)")
    fig.legend(loc="outside lower center", fontsize=7, ncol=2)  # below the map, not on it
    return _save(fig, path, plt)


#: The lengths a map's scale bar may have, in metres: the longest within a quarter of the map.
SCALE_BAR_LENGTHS = (10.0, 5.0, 2.0, 1.0, 0.5)


def _scale_bar(ax, renderer: TopDownRenderer) -> float:  # type: ignore[no-untyped-def]
    """Draw a labelled scale bar at the bottom left of a top-down map; return its metres."""
    width_m = renderer.shape[1] / renderer.scale
    metres = next((m for m in SCALE_BAR_LENGTHS if m <= width_m / 4), SCALE_BAR_LENGTHS[-1])
    row, col = renderer.shape[0] - 0.15 * renderer.scale, 0.15 * renderer.scale
    ax.plot(
        [col, col + metres * renderer.scale],
        [row, row],
        color="black",
        linewidth=3,
        solid_capstyle="butt",
    )
    ax.text(
        col + metres * renderer.scale / 2,
        row - 0.05 * renderer.scale,
        f"{metres:g} m",
        ha="center",
        va="bottom",
        fontsize=8,
    )
    return metres


def plot_survival(rows: list[dict[str, Any]], path: Path) -> Path:
    """Survival rate per policy and world group with 95 % intervals, clean above noisy.

    ``rows`` are :func:`qexplore.experiments.compare_summary.summarise` rows.
    """
    plt = _pyplot()
    modes = sorted({row["noisy"] for row in rows})
    groups = list(dict.fromkeys(row["group"] for row in rows))
    labels = list(dict.fromkeys(row["policy"] for row in rows))
    columns = min(4, len(labels))  # of the legend, below the bars, which reach the top at 100 %
    rows_of_labels = -(-len(labels) // columns)
    legend_height = 0.25 * rows_of_labels + 0.3  # inches
    width = min(14.0, 2.0 + 0.3 * len(groups) * max(3, len(labels)))
    height = 2.6 * len(modes) + legend_height + 0.4
    fig, axes = plt.subplots(
        len(modes), 1, figsize=(width, height), squeeze=False, sharex=True, sharey=True
    )
    bar = 0.8 / len(labels)
    for ax, noisy in zip(axes[:, 0], modes, strict=True):
        for i, label in enumerate(labels):
            found = {
                row["group"]: row
                for row in rows
                if row["policy"] == label and row["noisy"] == noisy
            }
            mean = np.array([100 * found[g]["survival"][0] if g in found else 0 for g in groups])
            interval = (
                np.array([found[g]["survival_ci"] if g in found else (0, 0) for g in groups]) * 100
            )
            errors = [mean - interval[:, 0], interval[:, 1] - mean]  # the 95 % interval
            bars = ax.bar(
                np.arange(len(groups)) + (i - (len(labels) - 1) / 2) * bar,
                mean,
                bar,
                yerr=errors,
                capsize=2,
                label=label,
            )
            # Each bar's rate on its end: a 0 % bar has no height to be seen by.
            ax.bar_label(
                bars,
                [f"{m:.0f}" if g in found else "" for m, g in zip(mean, groups, strict=True)],
                label_type="edge",
                padding=1,
                fontsize=6,
            )
        ax.set(
            title=f"{'noisy' if noisy else 'clean'} depth",
            ylim=(0, 105),
            ylabel="survival, % (95 % interval)",
        )
    axes[-1][0].set_xticks(np.arange(len(groups)), groups)
    fig.legend(
        *axes[0][0].get_legend_handles_labels(), fontsize=8, ncol=columns, loc="lower center"
    )
    fig.tight_layout(rect=(0, legend_height / height, 1, 1))
    return _save(fig, path, plt)


def plot_profiles(rows: list[dict[str, Any]], path: Path) -> Path:
    """Performance profiles: the share of episodes still driving after each number of steps.

    One panel per world group (columns) and depth (rows), one line per policy with its 95 %
    band.

    ``rows`` are :func:`qexplore.experiments.compare_summary.summarise` rows.
    """
    plt = _pyplot()
    modes = sorted({row["noisy"] for row in rows})
    groups = list(dict.fromkeys(row["group"] for row in rows))
    labels = list(dict.fromkeys(row["policy"] for row in rows))
    fig, axes = plt.subplots(
        len(modes),
        len(groups),
        figsize=(3.2 * len(groups) + 0.6, 2.6 * len(modes) + 0.8),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for row in rows:
        ax = axes[modes.index(row["noisy"])][groups.index(row["group"])]
        profile, colour = row["steps_profile"], colours[labels.index(row["policy"]) % 10]
        ax.plot(
            profile["steps"], np.array(profile["share"]) * 100, color=colour, label=row["policy"]
        )
        ax.fill_between(
            profile["steps"],
            np.array(profile["low"]) * 100,
            np.array(profile["high"]) * 100,
            color=colour,
            alpha=0.2,
            lw=0,
        )
        ax.set_title(f"{row['group']}, {'noisy' if row['noisy'] else 'clean'} depth", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("steps driven")
    for ax in axes[:, 0]:
        ax.set_ylabel("episodes still driving, %")
    columns = min(4, len(labels))
    fig.legend(
        *axes[0][0].get_legend_handles_labels(), fontsize=8, ncol=columns, loc="lower center"
    )
    fig.tight_layout(rect=(0, 0.05 * -(-len(labels) // columns) + 0.02, 1, 1))
    return _save(fig, path, plt)


def _save(fig, path: Path, plt) -> Path:  # type: ignore[no-untyped-def]
    with atomic_path(path) as partial:
        fig.savefig(partial, dpi=100)
    plt.close(fig)
    return path
