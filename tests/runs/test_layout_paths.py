import pytest

from qexplore.runs.layout import checkpoint_path, find_checkpoint


@pytest.fixture
def run(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text("seed: 0\n")
    for iteration in (300, 600):
        checkpoint_path(run, iteration).write_bytes(b"weights")
    return run


def test_a_run_folder_gives_its_latest_checkpoint_and_a_file_its_run(run, monkeypatch):
    assert find_checkpoint(run) == (run / "checkpoints" / "iter_000600.pt", run)
    first = run / "checkpoints" / "iter_000300.pt"
    assert find_checkpoint(first) == (first, run)
    monkeypatch.chdir(run / "checkpoints")  # a file named from inside its own folder
    checkpoint, found = find_checkpoint("iter_000300.pt")
    assert checkpoint.resolve() == first.resolve() and found.resolve() == run.resolve()


def test_paths_that_are_no_checkpoint_of_a_run_are_named_for_what_they_are(run, tmp_path):
    with pytest.raises(ValueError, match="'.*missing' does not exist; give a run folder"):
        find_checkpoint(tmp_path / "missing")
    copied = tmp_path / "copied.pt"
    copied.write_bytes(b"weights")
    with pytest.raises(
        ValueError,
        match="is not inside a run folder: a checkpoint is read with its run's config.yaml",
    ):
        find_checkpoint(copied)
    (run / "config.yaml").unlink()  # checkpoints/ without its run's config
    with pytest.raises(ValueError, match="is not inside a run folder"):
        find_checkpoint(run / "checkpoints" / "iter_000300.pt")
    with pytest.raises(ValueError, match="has no checkpoints/iter_"):
        find_checkpoint(tmp_path)
