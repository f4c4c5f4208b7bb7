"""The shipped model cards say what their configs did: generated from them, the prose agreeing."""

import json
from pathlib import Path

import pytest
import yaml

from qexplore.zoo.card import render_card

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "qexplore" / "zoo" / "policies"
PLAN = yaml.safe_load((ROOT / "configs" / "zoo.yaml").read_text())["policies"]


@pytest.mark.parametrize("name", sorted(PLAN))
def test_a_shipped_card_is_its_config_rendered_and_its_summary_agrees(name):
    meta = json.loads((SHIPPED / f"{name}.json").read_text())
    card = (SHIPPED / f"{name}.md").read_text()
    assert card == render_card(meta, meta["scores"], PLAN[name].get("limits") or ())
    assert meta["summary"] == PLAN[name]["summary"]
    env, evaluation = meta["config"]["env"], meta["config"]["eval"]
    trained_on = card.split("## Trained on")[1].split("##")[0]
    assert ("clean depth" in trained_on) is not env["noise"]
    assert ("eval.noisy_too" in trained_on) is evaluation["noisy_too"]
    if not env["noise"]:  # a summary that names noise says it chose on it, not trained on it
        assert "noisy" not in meta["summary"] or "clean depth" in meta["summary"]
