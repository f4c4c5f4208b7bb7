"""The policy zoo: trained policies shipped in the package, with their model cards.

Each policy is ``zoo:NAME`` wherever a command takes a run folder (``qexplore evaluate
zoo:procedural``, ``qexplore play zoo:circular --out lap.gif``, ``qexplore export
zoo:procedural --onnx policy.onnx``); ``qexplore zoo`` lists them and ``qexplore zoo show
NAME`` prints a card. From Python:

- :func:`load` gives the TorchRL actor and its config, :func:`make_env` its TorchRL env;
- :class:`GymPolicy` is ``policy(obs) -> action`` on a Gymnasium env's depth;
- :func:`names` lists the policies, :func:`pack` packs a trained run into a zoo folder.

The zoo folder is the package's ``qexplore/zoo/policies``, or ``$QEXPLORE_ZOO``
(:mod:`qexplore.zoo.catalog`). Importing this package loads no torch: the names that need
it are imported when first used, so that the command line checks a ``zoo:`` name at once.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from qexplore.zoo.catalog import PREFIX, ZOO_ENV, find, names

if TYPE_CHECKING:
    from qexplore.zoo.api import DepthPolicy, GymPolicy, load, make_env
    from qexplore.zoo.export import export_onnx
    from qexplore.zoo.pack import pack

#: The names that need torch, and the module each lives in.
_LAZY = {
    "load": "api",
    "make_env": "api",
    "GymPolicy": "api",
    "DepthPolicy": "api",
    "pack": "pack",
    "export_onnx": "export",
}

__all__ = [
    "PREFIX",
    "ZOO_ENV",
    "DepthPolicy",
    "GymPolicy",
    "export_onnx",
    "find",
    "load",
    "make_env",
    "names",
    "pack",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"qexplore.zoo.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'qexplore.zoo' has no attribute {name!r}")
