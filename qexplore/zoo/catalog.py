"""Which policies the zoo holds, where, and what each file of one says; no torch import.

A packed policy ``NAME`` is three files in the zoo folder: ``NAME.safetensors`` (the
Q-network's weights), ``NAME.json`` (the run's config, the checkpoint, the SHA-256 of the
weights file, the qexplore version) and ``NAME.md`` (its model card). The zoo folder is the
package's ``qexplore/zoo/policies``, or the folder named by the environment variable
:data:`ZOO_ENV` (a zoo of one's own, or a test's). Commands name a policy ``zoo:NAME``
wherever they take a run folder; they read it here before torch loads, so that a wrong name
fails at once.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qexplore._suggest import did_you_mean
from qexplore.config import TrainConfig, dotted, load_config, load_run_config
from qexplore.runs.layout import find_checkpoint

#: How a command line names a zoo policy instead of a run folder: ``zoo:procedural``.
PREFIX = "zoo:"
#: The environment variable that points the zoo at another folder than the package's.
ZOO_ENV = "QEXPLORE_ZOO"
#: The policies shipped in the package.
SHIPPED = Path(__file__).resolve().parent / "policies"
#: The suffix of a zoo policy's weights file, ``NAME.safetensors``.
WEIGHTS_SUFFIX = ".safetensors"
#: The format of ``NAME.json`` and its version.
META_FORMAT = "qexplore.zoo-policy"
META_VERSION = 1


def zoo_dir(folder: str | Path | None = None) -> Path:
    """The zoo folder: ``folder``, else ``$QEXPLORE_ZOO``, else the shipped policies."""
    if folder is not None:
        return Path(folder)
    return Path(os.environ[ZOO_ENV]) if os.environ.get(ZOO_ENV) else SHIPPED


def is_zoo_name(source: object) -> bool:
    """Whether a run argument names a zoo policy (``zoo:NAME``) rather than a path."""
    return isinstance(source, str) and source.startswith(PREFIX)


def names(folder: str | Path | None = None) -> list[str]:
    """The policies of the zoo folder, sorted (those with both weights and metadata)."""
    root = zoo_dir(folder)
    return sorted(p.stem for p in root.glob("*.json") if p.with_suffix(WEIGHTS_SUFFIX).is_file())


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's bytes, as ``sha256sum`` prints it."""
    digest = hashlib.sha256()
    with path.open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class ZooPolicy:
    """One packed policy: its name and the folder its three files lie in."""

    name: str
    folder: Path

    @property
    def weights(self) -> Path:
        """``NAME.safetensors``: the Q-network's weights."""
        return self.folder / f"{self.name}{WEIGHTS_SUFFIX}"

    @property
    def meta_path(self) -> Path:
        """``NAME.json``: config, checkpoint, checksum, version."""
        return self.folder / f"{self.name}.json"

    @property
    def card(self) -> Path:
        """``NAME.md``: the model card."""
        return self.folder / f"{self.name}.md"

    def meta(self) -> dict[str, Any]:
        """The contents of ``NAME.json``.

        Raises:
            ValueError: If it is not a zoo policy file of this version.
        """
        fix = (
            f"pack the policy again (qexplore.zoo.pack) or remove {self.name}.* from {self.folder}"
        )
        try:
            meta = json.loads(self.meta_path.read_text("utf-8"))
        except (OSError, ValueError) as err:
            raise ValueError(f"{self.meta_path} cannot be read ({err}); {fix}.") from None
        if not isinstance(meta, dict) or meta.get("format") != META_FORMAT:
            raise ValueError(f"{self.meta_path} is not a qexplore zoo policy file; {fix}.")
        if meta.get("version") != META_VERSION:
            raise ValueError(
                f"{self.meta_path} is of format version {meta.get('version')!r}; "
                f"this qexplore reads version {META_VERSION}: upgrade qexplore "
                f"or {fix}."
            )
        return meta

    def config(self) -> TrainConfig:
        """The config the policy was trained with, validated as a preset's is."""
        return meta_config(self.meta())

    def check_digest(self) -> None:
        """Refuse weights whose SHA-256 is not the one ``NAME.json`` names.

        Raises:
            ValueError: If the weights file was changed or damaged.
        """
        expected = self.meta()["sha256"]
        if file_digest(self.weights) != expected:
            raise ValueError(
                f"{self.weights} is corrupt: its SHA-256 is not the {expected} "
                f"that {self.meta_path.name} names. Reinstall qexplore, or pack "
                "the policy again."
            )

    def summary(self) -> str:
        """One line for ``qexplore zoo``: what it was trained on and its first score."""
        meta = self.meta()
        return f"{self.name:<16} {meta.get('summary', '')}"


def find(name: str, folder: str | Path | None = None) -> ZooPolicy:
    """The zoo policy ``name`` (``zoo:`` in front or not).

    Raises:
        ValueError: For a name the zoo folder does not hold, listing those it does.
    """
    bare = name[len(PREFIX) :] if name.startswith(PREFIX) else name
    root = zoo_dir(folder)
    known = names(root)
    if bare not in known:
        where = f" in {root}" + (f" (${ZOO_ENV})" if folder is None and root != SHIPPED else "")
        shipped = ", ".join(known) if known else "none"
        raise ValueError(
            f"Unknown zoo policy {bare!r}{did_you_mean(bare, known)}; the zoo"
            f"{where} holds: {shipped}. `qexplore zoo` lists them."
        )
    return ZooPolicy(bare, root)


def meta_config(meta: dict[str, Any]) -> TrainConfig:
    """A :class:`TrainConfig` from the config a zoo policy file holds.

    Every key is set as an override on the ``paper`` preset, so the values are checked as
    ``qexplore train`` checks them; a key that a later qexplore adds takes the preset's value.
    """
    overrides = [f"{key}={json.dumps(value)}" for key, value in dotted(meta["config"]).items()]
    return load_config("paper", overrides)[0]


def resolve(
    source: str | Path, folder: str | Path | None = None
) -> tuple[Path, TrainConfig, ZooPolicy | None]:
    """The weights file and config of a run folder, a checkpoint or a zoo policy.

    A zoo policy is named ``zoo:NAME`` (in ``folder``, see :func:`zoo_dir`) or by the path
    of its ``NAME.safetensors``, which worker processes are given so that they read the same
    files whatever their environment says.

    Returns:
        The checkpoint (or zoo weights) file, the config its policy was trained with, and
        the zoo policy (``None`` for a run folder or checkpoint).

    Raises:
        ValueError: For an unknown zoo name, a missing run or checkpoint, or a broken config.
    """
    if is_zoo_name(source):
        policy = find(str(source), folder)
        return policy.weights, policy.config(), policy
    if Path(source).suffix == WEIGHTS_SUFFIX:
        policy = ZooPolicy(Path(source).stem, Path(source).parent)
        return policy.weights, policy.config(), policy
    checkpoint, run_dir = find_checkpoint(source)
    return checkpoint, load_run_config(run_dir), None
