"""``qexplore export --onnx`` refuses a file in a folder that does not exist, as ``cp`` does."""

import pytest

from qexplore import zoo
from qexplore.cli import main


def test_export_refuses_a_missing_folder_and_makes_none(tmp_path, capsys):
    target = tmp_path / "missing" / "deeper" / "p.onnx"
    assert main(["export", "zoo:procedural", "--onnx", str(target)]) != 0
    err = capsys.readouterr().err
    assert f"the folder {target.parent} does not exist" in err
    assert f"mkdir -p {target.parent}" in err
    assert not (tmp_path / "missing").exists()


def test_export_onnx_from_python_refuses_it_too(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        zoo.export_onnx("zoo:procedural", tmp_path / "missing" / "p.onnx", frame=(120, 160))
    assert not (tmp_path / "missing").exists()
