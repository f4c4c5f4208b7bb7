"""``qexplore evaluate --out`` writes every episode, and Ctrl-C keeps those already driven."""

import csv
import json

import pytest

import qexplore.evaluation as evaluation
from qexplore.cli import main

ARGS = [
    "evaluate",
    "zoo:procedural",
    "--world",
    "circular",
    "--episodes",
    "3",
    "--max-steps",
    "12",
    "--quiet",
]


def test_evaluate_writes_every_episode_as_json_or_csv(tmp_path, capsys):
    assert main([*ARGS, "--out", str(tmp_path / "e.json")]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("zoo:procedural in circular")  # the name given, not a path
    rows = json.loads((tmp_path / "e.json").read_text())
    assert len(rows) == 3 and {r["steps"] for r in rows} == {12}
    assert evaluation.Episode.from_json(rows[0]).end == "step cap"
    assert main([*ARGS, "--out", str(tmp_path / "e.csv")]) == 0
    with (tmp_path / "e.csv").open() as file:
        table = list(csv.DictReader(file))
    assert [r["steps"] for r in table] == ["12"] * 3 and table[0]["end"] == "step cap"
    assert [float(r["score"]) for r in table] == [r["score"] for r in rows]


def test_evaluate_refuses_a_bad_or_existing_out_before_driving(tmp_path, capsys):
    assert main([*ARGS, "--out", str(tmp_path / "e.txt")]) == 2
    (tmp_path / "e.csv").write_text("mine")
    assert main([*ARGS, "--out", str(tmp_path / "e.csv")]) == 2
    err = capsys.readouterr().err
    assert "must end in one of ['.json', '.csv']" in err and "exists already" in err
    assert (tmp_path / "e.csv").read_text() == "mine"


def test_ctrl_c_keeps_the_episodes_already_driven(tmp_path, capsys, monkeypatch):
    real = evaluation.drive_episodes

    def stopped_after_two(*args, **kwargs):
        for k, episode in enumerate(real(*args, **kwargs)):
            if k == 2:
                raise KeyboardInterrupt
            yield episode

    monkeypatch.setattr(evaluation, "drive_episodes", stopped_after_two)
    assert main([*ARGS, "--out", str(tmp_path / "e.json")]) == 130
    captured = capsys.readouterr()
    assert "| 1 | 12 |" in captured.out and "| 2 |" not in captured.out
    assert "stopped after 2 of 3 episodes" in captured.err
    assert len(json.loads((tmp_path / "e.json").read_text())) == 2


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_an_empty_evaluation_writes_an_empty_file(tmp_path, monkeypatch, suffix):
    def stopped_at_once(*args, **kwargs):
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(evaluation, "drive_episodes", stopped_at_once)
    assert main([*ARGS, "--out", str(tmp_path / f"e{suffix}")]) == 130
    text = (tmp_path / f"e{suffix}").read_text()
    assert text.strip() == (
        "[]"
        if suffix == ".json"
        else "score,steps,cause,world,reward_sum,noisy,distance_m,coverage_m2,end"
    )
