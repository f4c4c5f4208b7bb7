import pytest

from qexplore.cli import main


def test_worlds_lists_builtins(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out
    for name in ("straight", "circular", "pretrain", "procedural:<seed>"):
        assert name in out


def test_worlds_draw_writes_pngs(tmp_path, capsys, map_path):
    assert main(["worlds", "--draw", "straight", "procedural:2", str(map_path),
                 "--out", str(tmp_path), "--pixels", "120"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["procedural_2.png", "square_loop.png", "straight.png"]
    assert "start (0.60, 0.00, 0 deg)" in capsys.readouterr().out


def test_unknown_world_is_a_clear_error(capsys):
    assert main(["worlds", "--draw", "nowhere"]) == 2
    assert "Unknown world 'nowhere'" in capsys.readouterr().err


def test_rollout_summary(capsys):
    assert main(["rollout", "--world", "straight", "--episodes", "2", "--size", "80x60",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| episode | steps | return | end |" in out and "mean steps" in out


def test_bad_size_is_rejected():
    with pytest.raises(SystemExit):
        main(["rollout", "--size", "big"])
