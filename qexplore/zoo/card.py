"""A zoo policy's model card (``NAME.md``): what it is, how to make it again, how it scores.

The card is written from ``NAME.json`` and the scores measured for it, never by hand, so it
says what the files hold. Scores are a list of rows, one per world group and depth, as
``qexplore compare`` summarises them (``compare.json``'s ``summary``), with the command that
measured them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: What every policy of the zoo cannot do, whatever it was trained on.
COMMON_LIMITS = (
    "Three commands at a fixed speed (left, straight, right): in a 1.5 m corridor it cannot "
    "turn out of a dead end, and an episode that drives into one ends in a collision.",
    "It reads one depth frame and keeps no memory: where two turns look alike it takes the "
    "same one each time, and it does not know which corridors it has driven already.",
    "Trained in simulation (PyBullet, the paper's robot and camera); on a real robot the "
    "depth must be metres with 0 for no reading (qexplore.transforms.DepthToMetres), and "
    "real depth differs from the simulator's and from its Kinect noise model.",
)


def _value(value: Any) -> float:
    """A mean from a summary row: compare writes (mean, spread) pairs."""
    return float(value[0] if isinstance(value, (list, tuple)) else value)


def scores_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The scores as a Markdown table, a row per group and depth.

    Survival has its 95 % interval where the row holds one (``survival_ci``), then steps,
    score and episodes.
    """
    lines = [
        "| worlds | depth | survival % | 95 % interval | steps before collision | score | "
        "episodes |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        depth = "noisy" if row["noisy"] else "clean"
        interval = "-"
        if row.get("survival_ci"):
            low, high = row["survival_ci"]
            interval = f"{100 * low:.0f}-{100 * high:.0f}"
        lines.append(
            f"| {row['group']} | {depth} | {100 * _value(row['survival']):.0f} | "
            f"{interval} | {_value(row['steps']):.0f} | {_value(row['score']):.0f} | "
            f"{row['episodes']} |"
        )
    return lines


def render_card(
    meta: dict[str, Any], scores: dict[str, Any] | None, limits: Sequence[str] = ()
) -> str:
    """The Markdown of a model card.

    Args:
        meta: The contents of ``NAME.json`` (see :func:`qexplore.zoo.pack.pack`).
        scores: ``{"command": ..., "rows": [...]}``, the measured scores and the command that
            measured them; ``None`` when none were measured yet (the card says so).
        limits: What this policy cannot do, before :data:`COMMON_LIMITS`.
    """
    env, check = meta["config"]["env"], meta["checkpoint"]
    noise = (
        f"noisy depth (DepthNoise) in {env['noise_probability']:.0%} of episodes"
        if env["noise"]
        else "clean depth"
    )
    if meta["config"]["eval"]["noisy_too"]:  # the rounds that chose the checkpoint
        noise += " (its evaluation rounds drove clean and noisy depth: eval.noisy_too)"
    lines = [
        f"# zoo:{meta['name']}",
        "",
        meta.get("summary", ""),
        "",
        "## Trained on",
        "",
        f"World `{env['world']}`, depth rendered at {env['width']} x "
        f"{env['height']} and pooled to the CNN's 160 x 120 ({env['downsample_mode']}"
        f"), {noise}; CNN weights `{env['cnn_weights'] or 'pretrain'}`; model "
        f"{meta['config']['model']['kind']} with hidden layers "
        f"{meta['config']['model']['hidden']}; "
        f"{meta['config']['collector']['iterations']} iterations.",
        "",
        "## Reproduce",
        "",
        "```",
        meta["command"],
        "```",
        "",
        f"Seed {meta['config']['seed']}. `qexplore zoo build configs/zoo.yaml` trains, "
        "scores and packs every policy of the zoo.",
        "",
        "## Checkpoint",
        "",
        f"Iteration {check['iteration']}, chosen as `{check['choice']}`: {check['why']}",
        "",
        "## Scores",
        "",
    ]
    if scores:
        lines += [
            f"Measured with `{scores['command']}` (the paper's reward; survival: "
            "episodes that reached the step cap; 95 % intervals by rliable's stratified "
            "bootstrap, or Wilson's score interval where every episode agreed).",
            "",
            *scores_table(scores["rows"]),
        ]
    else:
        lines.append("Not measured yet.")
    lines += [
        "",
        "## Files",
        "",
        f"- `{meta['name']}.safetensors`: the Q-network's {meta['parameters']:,} weights "
        f"in {meta['dtype']}, SHA-256 `{meta['sha256']}`",
        f"- packed by qexplore {meta['qexplore_version']}",
        "",
        "## Known limits",
        "",
        *(f"- {limit}" for limit in (*limits, *COMMON_LIMITS)),
        "",
    ]
    return "\n".join(lines)
