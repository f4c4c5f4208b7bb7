"""The README and the documentation site: short, linked, built, and in step with the code."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from qexplore.config import TrainConfig

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = sorted(DOCS.rglob("*.md"))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _cli_reference_module():
    spec = importlib.util.spec_from_file_location(
        "make_cli_reference", DOCS / "make_cli_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_cli_reference_is_the_parsers_and_names_every_option():
    make = _cli_reference_module()
    page = (DOCS / "cli.md").read_text()
    assert page == make.reference(), "docs/cli.md is stale: run python docs/make_cli_reference.py"
    from qexplore.cli.parser import build_parser

    for name, command in make._subcommands(build_parser()).items():
        section = page.split(f"## `qexplore {name}`", 1)[1].split("\n## ", 1)[0]
        for action in command._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help") and action.help != "==SUPPRESS==":
                    assert f"`{option}`" in section, f"qexplore {name} {option}"


def _config_keys(cls: type, prefix: str = "") -> list[str]:
    keys = []
    for field in dataclasses.fields(cls):
        inner = field.default_factory if field.default_factory is not dataclasses.MISSING else None
        if inner is not None and dataclasses.is_dataclass(inner):
            keys += _config_keys(inner, f"{prefix}{field.name}.")
        else:
            keys.append(prefix + field.name)
    return keys


def test_every_config_key_is_on_the_training_page():
    page = (DOCS / "training.md").read_text()
    keys = _config_keys(TrainConfig)
    assert len(keys) > 80 and "env.world" in keys and "seed" in keys
    missing = [key for key in keys if f"`{key}`" not in page]
    assert not missing, f"docs/training.md does not document {missing}"


def test_the_readme_is_short_and_starts_with_install_and_reproduce():
    lines = README.read_text().splitlines()
    assert len(lines) <= 300
    head = "\n".join(lines[:30])
    assert "pip install -e" in head and "qexplore reproduce" in head
    assert "python -m pytest" in head


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: str(p.relative_to(ROOT)))
def test_pages_hold_no_dates_hashes_or_hosts(path):
    """History goes in CHANGELOG.md and commit messages, not on the pages people read."""
    text = path.read_text()
    dates = re.findall(r"\b20\d\d-\d\d-\d\d\b", text)
    assert len(dates) <= (2 if path == README else 0), dates
    hashes = [
        h
        for h in re.findall(r"\b[0-9a-f]{7,12}\b", text)
        if re.search(r"[a-f]", h) and re.search(r"\d", h)
    ]
    assert not hashes, f"commit hashes {hashes}"
    assert not re.search(r"\b(later|previous|earlier) session\b|\bthe host of\b", text)


def _anchors(page: Path) -> set[str]:
    """The ids of a page's headings (MkDocs' and GitHub's slugs) and its explicit ``{#id}``."""
    anchors = set()
    in_code = False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("#"):
            continue
        title = line.lstrip("#").strip()
        explicit = re.search(r"\{\s*#([\w-]+)[^}]*\}\s*$", title)
        if explicit:
            anchors.add(explicit.group(1))
            title = title[: explicit.start()].strip()
        words = re.sub(r"[^\w\s-]", "", title.replace("`", "")).strip().lower()
        anchors.add(re.sub(r"[-\s]+", "-", words))  # MkDocs (Python-Markdown's toc)
        anchors.add(words.replace(" ", "-"))  # GitHub
    return anchors


@pytest.mark.parametrize(
    "path", [README, ROOT / "CHANGELOG.md", *PAGES], ids=lambda p: str(p.relative_to(ROOT))
)
def test_relative_links_resolve(path):
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        file, _, anchor = target.partition("#")
        linked = (path.parent / file).resolve() if file else path
        assert linked.exists(), f"{path.name} links to {target}, which does not exist"
        if anchor and linked.suffix == ".md":
            assert anchor in _anchors(linked), f"{path.name}: {target} has no such heading"


#: The public API that the reference pages must document from its docstrings: page -> objects.
API = {
    "envs": [
        "qexplore.envs.CorridorEnv",
        "qexplore.envs.CorridorGymEnv",
        "qexplore.envs.CorridorConfig",
    ],
    "transforms": [
        "qexplore.transforms.DepthDownsample",
        "qexplore.transforms.DepthNoise",
        "qexplore.transforms.FrozenCNNFeatures",
    ],
    "models": [
        "qexplore.models.DepthCNN",
        "qexplore.models.QNetwork",
        "qexplore.models.EGreedyPolicy",
    ],
    "evaluation": [
        "qexplore.evaluation.episodes.drive_episodes",
        "qexplore.evaluation.episode.Episode",
        "qexplore.evaluation.rounds.run_eval_round",
    ],
    "training": [
        "qexplore.trainers.dqn.train",
        "qexplore.config.TrainConfig",
        "qexplore.experiments.report.write_results",
        "qexplore.trainers.learner.Learner",
        *(
            f"qexplore.config.{section}"
            for section in (
                "EnvSection",
                "ModelSection",
                "CollectorSection",
                "ExplorationSection",
                "BufferSection",
                "OptimSection",
                "LossSection",
                "EvalSection",
                "LoggerSection",
                "RaySection",
            )
        ),
    ],
}


def test_the_site_builds_strict_with_the_api_reference(tmp_path):
    """A broken link, a missing page or a docstring that fails to render fails the build."""
    site = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=600,
    )
    assert build.returncode == 0, build.stderr[-4000:]
    for page, objects in API.items():
        html = (site / "api" / page / "index.html").read_text()
        for name in objects:
            # mkdocstrings gives each documented object an anchor named by its path, and its
            # docstring's summary line follows the signature.
            assert f'id="{name}"' in html, f"api/{page}.md does not document {name}"
