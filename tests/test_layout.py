"""The package's layout: no import circles, no import from a higher floor, no long module.

The import graph is read from the source with ``ast``, imports inside functions included, so
an import deferred into a function to hide a circle is a circle here too, and so is one under
``if TYPE_CHECKING:``.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import qexplore

PACKAGE = Path(qexplore.__file__).parent

#: Floors, bottom up: a module imports only from its own floor or those below it.
FLOORS = (
    ("_atomic", "_versioned", "_quiet_pybullet", "_pool", "_suggest", "_progress", "_memory"),
    ("envs",),
    ("models",),
    ("transforms",),
    ("runs",),
    ("config",),
    ("pipeline",),
    ("evaluation",),
    ("zoo",),
    ("trainers",),
    ("experiments",),
    ("cli", "__main__"),
)

#: Modules still over :data:`MAX_LINES`, each to be split; every one must still be over it.
TOO_LONG: frozenset[str] = frozenset()

MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}


def _imported(path: Path, name: str, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``path`` (module ``name``) imports, anywhere in it."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            # ``from qexplore.trainers import dqn`` imports the module qexplore.trainers.dqn.
            targets = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                for alias in node.names
            ]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imported(path, name, modules) for name, path in modules.items()}


def _floor(name: str) -> int | None:
    """The floor of a module; ``None`` for the package itself (``qexplore/__init__.py``)."""
    top = name.split(".")[1] if "." in name else None
    if top is None:
        return None
    for index, floor in enumerate(FLOORS):
        if top in floor:
            return index
    raise AssertionError(f"{name} is on no floor: add qexplore.{top} to FLOORS")


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph``, as the modules along it, or ``None``."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                return path[path.index(target) :] + [target]
            if target not in state and (found := visit(target)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_package_has_no_import_circle_counting_imports_inside_functions():
    cycle = _cycle(_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_no_module_imports_from_a_higher_floor():
    upward = []
    for name, targets in _graph().items():
        floor = _floor(name)
        for target in sorted(targets):
            target_floor = _floor(target)
            if floor is not None and target_floor is not None and target_floor > floor:
                upward.append(f"{name} -> {target}")
    assert not upward, "imports from a higher floor: " + ", ".join(upward)


def test_the_checks_find_a_circle_and_an_upward_import():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    assert _floor("qexplore.trainers.dqn") > _floor("qexplore.runs.layout")
    assert _floor("qexplore.cli") > _floor("qexplore.experiments")


def test_imports_inside_functions_are_counted(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from qexplore.trainers import dqn\n")
    modules = {"qexplore.trainers": Path(), "qexplore.trainers.dqn": Path()}
    assert _imported(module, "qexplore.envs.m", modules) == {"qexplore.trainers.dqn"}
    module.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
        "    from qexplore.trainers import dqn\n"
    )
    assert _imported(module, "qexplore.envs.m", modules) == {"qexplore.trainers.dqn"}


@pytest.mark.parametrize("name", sorted(_modules()))
def test_no_module_is_over_600_lines(name):
    lines = len(_modules()[name].read_text().splitlines())
    if name in TOO_LONG:
        assert lines > MAX_LINES, f"{name} has {lines} lines now: remove it from TOO_LONG"
    else:
        assert lines <= MAX_LINES, f"{name} has {lines} lines, more than {MAX_LINES}: split it"


def test_the_config_package_imports_no_torch():
    code = (
        "import sys, qexplore.config; "
        "print(sorted(m for m in ('torch', 'torchrl', 'tensordict') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_the_zoo_does_not_import_the_trainers():
    graph = _graph()
    found = [
        f"{name} -> {target}"
        for name, targets in graph.items()
        if name.startswith("qexplore.zoo")
        for target in sorted(targets)
        if target.startswith("qexplore.trainers")
    ]
    assert not found, "the zoo loads shipped policies without training code: " + ", ".join(found)
