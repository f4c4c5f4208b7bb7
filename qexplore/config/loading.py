"""A run's config from a preset and overrides, and the run folder's saved config.

Presets are YAML files in the repository's ``configs/`` folder (which a wheel carries as
``qexplore/configs``), found by name; any YAML path works too; dotted overrides such as
``optim.lr=1e-4`` replace single values. Every key and value is checked before any work
starts, and errors name the key, the value and what is allowed. A key that was renamed
(`RENAMED_KEYS`) still loads under its old name, with a ``FutureWarning``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
import warnings
from pathlib import Path
from typing import Any

import yaml

from qexplore._atomic import atomic_path
from qexplore._suggest import did_you_mean
from qexplore.config.model import ModelSection
from qexplore.config.run import TrainConfig
from qexplore.runs.layout import RUN_CONFIG
from qexplore.runs.maps import own_map_copy, same_map

#: Config keys that were renamed, dotted, old name -> new name. A preset, a run folder's
#: ``config.yaml`` or an override that sets an old key loads as if it set the new one, with a
#: ``FutureWarning``; one that sets both is refused.
RENAMED_KEYS: dict[str, str] = {
    # The names CorridorConfig gives the image size (its camera_height is in metres).
    "env.camera_width": "env.width",
    "env.camera_height": "env.height",
    # The eval section's own words: its rounds are evaluation rounds, not "tests".
    "eval.test_interval": "eval.interval",
    "eval.test_episodes": "eval.episodes",
    "eval.test_max_steps": "eval.max_steps",
}


def _coerce_number(key: str, value: Any, annotation: type) -> int | float:
    if isinstance(value, bool):
        raise ValueError(f"Config key {key} needs a number, got {value!r}.")
    try:
        number = float(value)  # YAML reads 1e-4 as a string; float() takes it
    except (TypeError, ValueError):
        raise ValueError(f"Config key {key} needs a number, got {value!r}.") from None
    if not math.isfinite(number):
        raise ValueError(f"Config key {key} needs a finite number, got {value!r}.")
    if annotation is float:
        return number
    if number != int(number):
        raise ValueError(f"Config key {key} needs a whole number, got {value!r}.")
    return int(number)


def _coerce(key: str, value: Any, annotation: Any) -> Any:
    """Convert a YAML or command-line value to a field's type, or raise naming the key."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):  # X | None
        if value is None:
            return None
        annotation = next(a for a in typing.get_args(annotation) if a is not type(None))
    if typing.get_origin(annotation) is tuple:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"Config key {key} needs a list, got {value!r}.")
        item = typing.get_args(annotation)[0]
        return tuple(_coerce(f"{key}[{i}]", v, item) for i, v in enumerate(value))
    if annotation is bool:
        if not isinstance(value, bool):
            raise ValueError(f"Config key {key} needs true or false, got {value!r}.")
        return value
    if annotation in (int, float):
        return _coerce_number(key, value, annotation)
    if annotation is str and isinstance(value, str):
        return value
    empty = " (an empty or null value)" if value is None else ""
    raise ValueError(
        f"Config key {key} needs a {getattr(annotation, '__name__', annotation)}, "
        f"got {value!r}{empty}."
    )


def _build(cls: type, values: dict[str, Any], prefix: str) -> Any:
    if not isinstance(values, dict):
        section = prefix.rstrip(".") or "root"
        raise ValueError(
            f"Config section {section} must be a mapping of its keys (override "
            f"one with {section}.KEY=VALUE), got {values!r}."
        )
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - fields)
    if unknown:
        where = f"section '{prefix.rstrip('.')}'" if prefix else "the config"
        close = "".join(did_you_mean(k, fields, prefix) for k in unknown)
        raise ValueError(
            f"Unknown config key(s) {[prefix + k for k in unknown]} in {where}"
            f"{close}; valid keys: {sorted(prefix + f for f in fields)}."
        )
    kwargs = {}
    for name, value in values.items():
        annotation = hints[name]
        if dataclasses.is_dataclass(annotation):
            if annotation is ModelSection and isinstance(value, str):
                value = {"kind": value}  # model=end_to_end
            kwargs[name] = _build(annotation, value, f"{prefix}{name}.")  # type: ignore[arg-type]
        else:
            kwargs[name] = _coerce(prefix + name, value, annotation)
    return cls(**kwargs)


def _preset_dir() -> Path:
    root = Path(__file__).resolve().parents[2]
    # A checkout (or an editable install) reads the repository's configs/; a wheel carries a
    # copy of it as the package qexplore.configs (pyproject.toml). In site-packages, parents[2]
    # is site-packages itself, where another distribution's configs/ may sit.
    if (root / "pyproject.toml").is_file() and (root / "configs" / "paper.yaml").is_file():
        return root / "configs"
    return Path(__file__).resolve().parents[1] / "configs"


#: The preset folder: the repository's ``configs/``, or its copy in an installed wheel.
PRESET_DIR = _preset_dir()


def preset_names() -> list[str]:
    """Names of the presets in ``configs/`` (empty if the folder is not there)."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def _section_at(
    values: dict[str, Any], path: list[str], create: bool = False
) -> dict[str, Any] | None:
    """The mapping at ``path`` in nested ``values`` (made where missing, with ``create``)."""
    node: Any = values
    for part in path:
        if part not in node and create:
            node[part] = {}
        node = node.get(part)
        if not isinstance(node, dict):
            return None
    return node


def _rename_keys(values: dict[str, Any], source: str, renamed: dict[str, list[str]]) -> None:
    """Move every old key of `RENAMED_KEYS` that ``values`` sets to its new name, in place.

    Args:
        values: A nested config dict, from ``source``.
        source: Where the values come from, for messages (``preset 'paper'``).
        renamed: Old key -> the sources that set it; the keys moved here are added.

    Raises:
        ValueError: If ``values`` sets both a key's old name and its new one.
    """
    for old, new in RENAMED_KEYS.items():
        *old_path, old_name = old.split(".")
        parent = _section_at(values, old_path)
        if parent is None or old_name not in parent:
            continue
        *new_path, new_name = new.split(".")
        target = _section_at(values, new_path, create=True)
        if target is None:  # the new key's section is not a mapping: _build says so
            continue
        if new_name in target:
            raise ValueError(
                f"Both {old} and {new} are set in {source}: they are the old "
                f"and the new name of one key; keep only {new}."
            )
        target[new_name] = parent.pop(old_name)
        renamed.setdefault(old, []).append(source)


def _rename_overrides(
    overrides: list[str] | tuple[str, ...], renamed: dict[str, list[str]]
) -> list[str]:
    """``overrides``, each ``OLD=VALUE`` of a renamed key written ``NEW=VALUE``.

    Raises:
        ValueError: If the overrides set both a key's old name and its new one.
    """
    keys = [o.partition("=")[0].strip() for o in overrides]
    result = []
    for override, key in zip(overrides, keys, strict=True):
        new = RENAMED_KEYS.get(key)
        if new is None or "=" not in override:
            result.append(override)
            continue
        if new in keys:
            raise ValueError(
                f"Both {key} and {new} are set in the overrides: they are the old "
                f"and the new name of one key; keep only {new}."
            )
        renamed.setdefault(key, []).append("the overrides")
        result.append(f"{new}={override.partition('=')[2]}")
    return result


def _warn_renamed(renamed: dict[str, list[str]]) -> None:
    for old, sources in renamed.items():
        # FutureWarning, not DeprecationWarning: it is meant for the config's author, and
        # Python shows it by default.
        warnings.warn(
            f"Config key {old} is now called {RENAMED_KEYS[old]}: rename it in "
            f"{' and '.join(dict.fromkeys(sources))}. The old name still loads, "
            "but a later qexplore will refuse it.",
            FutureWarning,
            stacklevel=3,
        )


def _read_preset(preset: str | Path, renamed: dict[str, list[str]]) -> tuple[dict[str, Any], str]:
    path = Path(preset)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ValueError(f"Config file {str(path)!r} does not exist.")
        name = path.stem
    elif str(preset) in preset_names():
        path, name = PRESET_DIR / f"{preset}.yaml", str(preset)
    else:
        where = "" if PRESET_DIR.is_dir() else f" (no preset folder at {PRESET_DIR})"
        close = did_you_mean(str(preset), preset_names())
        raise ValueError(
            f"Unknown preset {str(preset)!r}{close}; use one of {preset_names()} "
            f"or a .yaml file path{where}."
        )
    # A run folder's config.yaml is not a preset: its errors name the run's file and the fix.
    run = path.name == RUN_CONFIG
    what, where = (f"The run config {path}", "") if run else (f"Preset {name!r}", f" ({path})")
    fix = " (put back the config.yaml that `qexplore train` wrote in the run folder)" * run
    try:
        values = yaml.safe_load(path.read_text("utf-8")) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ValueError(f"{what}{where} is not valid YAML{fix}: {err}") from None
    if not isinstance(values, dict):
        raise ValueError(
            f"{what} must be a YAML mapping of sections (env:, optim:, "
            f"...){fix}, got a {type(values).__name__}."
        )
    _rename_keys(values, f"{what[0].lower()}{what[1:]}{where}", renamed)
    return values, name


def _set_dotted(values: dict[str, Any], override: str) -> None:
    key, sep, raw = override.partition("=")
    if not sep or not key:
        raise ValueError(
            f"Override {override!r} must look like section.key=value (e.g. optim.lr=1e-4)."
        )
    parts = key.strip().split(".")
    node = values
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ValueError(f"Override {override!r}: {part!r} is not a section.")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as err:
        raise ValueError(
            f"Override {override!r}: the value is not valid YAML "
            f"({str(err).splitlines()[0]}); quote strings, write lists as "
            "[1, 2]."
        ) from None
    if isinstance(node.get(parts[-1]), dict) and isinstance(value, str) and parts == ["model"]:
        node["model"]["kind"] = value  # model=end_to_end keeps the preset's other model keys
        return
    node[parts[-1]] = value


def load_config(
    preset: str | Path = "paper", overrides: list[str] | tuple[str, ...] = ()
) -> tuple[TrainConfig, str]:
    """Read a preset (a name or a YAML path), apply dotted overrides and validate everything.

    A run folder's ``config.yaml`` reads a map world from the folder's own copy, wherever the
    folder lies now.

    Args:
        preset: A preset name (one of [`preset_names()`][qexplore.config.preset_names])
            or the path of a YAML file.
        overrides: Dotted ``section.key=value`` changes; values are YAML
            (``optim.lr=1e-4``, ``model.hidden=[512,256,64]``, ``logger.name=null``);
            ``model=end_to_end`` is short for ``model.kind=end_to_end``.

    Returns:
        The config and the preset's name.

    Raises:
        ValueError: Naming the key and the allowed values, for an unknown preset, key or
            section, a value of the wrong type, or an out-of-range or contradictory value;
            or naming both keys, for a preset or overrides that set a renamed key
            (`RENAMED_KEYS`) by its old and its new name.

    Warns:
        FutureWarning: Once for each old name of a renamed key that the preset or the
            overrides set (the value is taken as the new key's).

    Examples:
        >>> from qexplore.config import load_config
        >>> config, name = load_config("paper", ["optim.lr=1e-4", "env.world=circular"])
        >>> name, config.optim.lr, config.env.world, config.buffer.size
        ('paper', 0.0001, 'circular', 5000)
    """
    renamed: dict[str, list[str]] = {}
    values, name = _read_preset(preset, renamed)
    env = values.get("env")
    if (
        Path(preset).name == RUN_CONFIG
        and isinstance(env, dict)
        and isinstance(env.get("world"), str)
    ):  # a run folder's: its own map, wherever it lies
        env["world"] = own_map_copy(Path(preset).parent, env["world"])
    for override in _rename_overrides(overrides, renamed):
        _set_dotted(values, override)
    _rename_keys(values, "the overrides", renamed)  # a whole section set: env={...}
    _warn_renamed(renamed)
    return _build(TrainConfig, values, ""), name


def load_run_config(
    run_dir: str | Path, overrides: list[str] | tuple[str, ...] = ()
) -> TrainConfig:
    """The config a run folder was trained with, its map world read from the folder's copy.

    ``config.yaml`` holds absolute paths, so a moved folder's saved map path may be gone or
    name another folder's copy; the folder's own copy is the map the run trained on.

    Args:
        run_dir: The run folder.
        overrides: Dotted ``KEY=VALUE`` changes, as
            [`load_config()`][qexplore.config.load_config] takes them.

    Returns:
        The validated config.

    Raises:
        ValueError: If the folder has no ``config.yaml``, or it is not a valid config.
    """
    path = Path(run_dir) / RUN_CONFIG
    if not path.is_file():
        raise ValueError(
            f"{run_dir} is not a qexplore run folder (no {RUN_CONFIG}): name the "
            f"run folder itself, or put back its {RUN_CONFIG} if it was removed."
        )
    return load_config(path, overrides)[0]


def with_run_map(config: TrainConfig, run_dir: str | Path) -> TrainConfig:
    """``config``, its map world replaced by the run folder's copy where they hold the same bytes.

    A plan names its own map file; the run trained on its copy (`own_map_copy()`), so
    comparing the two configs compares the maps' contents, not their paths.
    """
    if not config.env.world.endswith(".map") or not (Path(run_dir) / RUN_CONFIG).is_file():
        return config
    copy = load_run_config(run_dir).env.world
    if copy == config.env.world or not same_map(config.env.world, copy):
        return config
    return dataclasses.replace(config, env=dataclasses.replace(config.env, world=copy))


def config_values(config: TrainConfig) -> dict[str, Any]:
    """Every key of ``config``, dotted (``optim.lr``), with JSON's types (a tuple as a list)."""
    return dotted(config.to_dict())


def dotted(values: dict[str, Any]) -> dict[str, Any]:
    """A nested config dict (``{"optim": {"lr": ...}}``) by dotted key (``optim.lr``)."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}{key}.", item)
        else:
            flat[prefix[:-1]] = value

    walk("", values)
    return flat


def config_changes(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``key: old -> new`` for each dotted key (`config_values()`) whose value differs.

    A key under its old name (`RENAMED_KEYS`), as a resume point saved before the rename holds
    it, is compared under its new one.
    """
    old, new = current_names(old), current_names(new)
    return [
        f"{key}: {old.get(key)!r} -> {new.get(key)!r}"
        for key in sorted(old.keys() | new)
        if old.get(key) != new.get(key)
    ]


def current_names(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted config values with each old key of `RENAMED_KEYS` under its new name."""
    return {RENAMED_KEYS.get(key, key): value for key, value in values.items()}


def dump_config(config: TrainConfig, path: str | Path) -> Path:
    """Write the resolved config as YAML, atomically (temp file + rename)."""
    with atomic_path(path) as partial:
        partial.write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    return Path(path)
