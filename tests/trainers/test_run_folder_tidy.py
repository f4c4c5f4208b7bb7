"""A trained run folder holds no empty folder (TorchRL's CSVLogger makes two it never fills)."""


def test_a_finished_run_has_no_empty_folders(short_run):
    empty = [
        str(d.relative_to(short_run))
        for d in sorted(short_run.rglob("*"))
        if d.is_dir() and not any(d.iterdir())
    ]
    assert empty == []
    assert (short_run / "scalars" / "loss.csv").is_file()
