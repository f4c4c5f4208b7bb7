"""What the commands point an installed user to is on the documentation site."""

import re
from pathlib import Path

import yaml

from qexplore.cli import main
from qexplore.cli.commands import DOCS_SITE

ROOT = Path(__file__).resolve().parents[1]


def _anchors(page):
    """The heading anchors MkDocs gives a page (its toc slugs)."""
    headings = re.findall(r"^#+ (.+?)(?: \{ #([\w-]+) \})?$", page.read_text(), re.M)
    return {
        anchor or re.sub(r"[^\w\- ]", "", text).strip().lower().replace(" ", "-")
        for text, anchor in headings
    }


def test_worlds_points_at_the_map_format_on_the_site(capsys):
    assert DOCS_SITE == yaml.safe_load((ROOT / "mkdocs.yml").read_text())["site_url"]
    assert main(["worlds"]) == 0
    printed = capsys.readouterr().out
    links = re.findall(rf"{re.escape(DOCS_SITE)}([\w-]+)/#([\w-]+)", printed)
    assert links == [("simulator", "the-map-format")]
    assert "docs/" not in printed  # a path only the repository has
    for page, anchor in links:
        assert anchor in _anchors(ROOT / "docs" / f"{page}.md")
