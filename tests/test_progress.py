"""Every progress bar of the package goes through ``qexplore._progress.progress_bar``."""

import ast
import io
from pathlib import Path

import qexplore
from qexplore._progress import progress_bar

PACKAGE = Path(qexplore.__file__).parent


def test_no_module_but_the_progress_module_draws_tqdm_bars_itself():
    direct = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.ImportFrom)
                and (node.module or "").startswith("tqdm")
                or isinstance(node, ast.Import)
                and any(a.name.startswith("tqdm") for a in node.names)
            ):
                direct.append(str(path.relative_to(PACKAGE)))
    assert direct == ["_progress.py"]


def test_into_a_log_file_the_bar_redraws_at_most_every_30_seconds(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())  # nohup, SLURM: stderr is a file
    assert progress_bar(range(3)).mininterval == 30.0
    assert progress_bar(range(3), mininterval=2).mininterval == 2  # one given wins
