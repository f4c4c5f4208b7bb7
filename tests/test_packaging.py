import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_the_wheel_carries_the_presets_plans_maps_and_cnn_weights(tmp_path):
    """A `pip install qexplore` from a wheel has no checkout beside it: whatever the package
    reads at run time must be inside the wheel (the presets as qexplore/configs)."""
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("qexplore-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {
        f"qexplore/configs/{p.relative_to(ROOT / 'configs').as_posix()}"
        for p in (ROOT / "configs").rglob("*")
        if p.is_file()
    }
    assert shipped <= names and "qexplore/configs/paper.yaml" in shipped
    weights = {
        f"qexplore/models/weights/{p.name}"
        for p in (ROOT / "qexplore" / "models" / "weights").glob("*.pt")
    }
    assert weights and weights <= names
    assert "qexplore/envs/maps/junctions.map" in names
    # Every module of every package: a package missing from [tool.setuptools] packages is
    # left out of the wheel, and its imports fail only once installed.
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "qexplore").rglob("*.py")}
    assert modules <= names, f"not in the wheel: {sorted(modules - names)}"
