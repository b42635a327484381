"""Optimisers behind the ask/tell protocol, and a registry to build them by name."""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from groupps.algorithms.base import Optimizer, lookup_profile
from groupps.grouping import Grouping
from groupps.names import unknown_name

if TYPE_CHECKING:
    from groupps.algorithms.ars import ARS
    from groupps.algorithms.cmaes import CMAES
    from groupps.algorithms.enac import ENAC
    from groupps.algorithms.groups import GrouPS
    from groupps.algorithms.pepper import PePPEr
    from groupps.algorithms.power import PoWER

_ENTRIES: dict[str, tuple[str, str | None]] = {
    "groups": ("groups", None),
    "pepper": ("pepper", None),
    "power": ("power", None),
    "enac": ("enac", None),
    "cmaes": ("cmaes", None),
    "sepcma": ("cmaes", "sep"),
    "vkdcma": ("cmaes", "vkd"),
    "ars": ("ars", None),
}
"""Registry name -> (module of ``groupps.algorithms``, CMA-ES variant or None)."""


@cache
def _entry(name: str) -> Any:
    module_name, variant = _ENTRIES[name]
    module = importlib.import_module(f"groupps.algorithms.{module_name}")
    return module if variant is None else module.registry_entry(variant)


class _Registry(Mapping[str, Any]):
    """The registry: its names cost nothing, a module is imported when first looked up (GrouPS's
    imports numba and scipy, which the command line's start-up should not pay for)."""

    def __getitem__(self, name: str) -> Any:
        if name not in _ENTRIES:
            raise KeyError(name)
        return _entry(name)

    def __iter__(self) -> Iterator[str]:
        return iter(_ENTRIES)

    def __len__(self) -> int:
        return len(_ENTRIES)


ALGORITHMS: Mapping[str, Any] = _Registry()
"""Registry name -> module (or namespace) with ``OPTIMIZER`` (the class), ``PROFILES`` (name ->
an instance of the class's ``Config``) and ``USES_GROUPS``; optional flags ``REUSES_SAMPLES``
(default True) and ``TAKES_CMA_OPTIONS`` (default False: pycma options apply to the CMA-ES family)."""

_CLASSES = {
    "GrouPS": "groups",
    "PePPEr": "pepper",
    "PoWER": "power",
    "ENAC": "enac",
    "CMAES": "cmaes",
    "ARS": "ars",
}
"""Optimiser class -> its module, imported when the class is first looked up."""


def optimizer_class(name: str) -> type[Optimizer]:
    """The optimiser class called ``name`` (one of `_CLASSES`); ``ValueError`` otherwise."""
    if name not in _CLASSES:
        raise unknown_name("optimiser class", name, _CLASSES)
    cls: type[Optimizer] = getattr(importlib.import_module(f"groupps.algorithms.{_CLASSES[name]}"), name)
    return cls


def __getattr__(name: str) -> Any:
    if name in _CLASSES:
        return optimizer_class(name)
    raise AttributeError(f"module 'groupps.algorithms' has no attribute {name!r}")


def algorithm_module(name: str) -> Any:
    """The registry module of ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise unknown_name("algorithm", name, ALGORITHMS) from None


def uses_groups(name: str) -> bool:
    """Whether the algorithm ``name`` takes a grouping of the action dimensions."""
    return bool(algorithm_module(name).USES_GROUPS)


def reuses_samples(name: str) -> bool:
    """Whether the algorithm ``name`` can be told earlier iterations' samples with its new ones."""
    return bool(getattr(algorithm_module(name), "REUSES_SAMPLES", True))


def takes_cma_options(name: str) -> bool:
    """Whether the algorithm ``name`` is of the CMA-ES family and takes pycma options."""
    return bool(getattr(algorithm_module(name), "TAKES_CMA_OPTIONS", False))


def settings_of(name: str) -> tuple[str, ...]:
    """The names of the settings the algorithm ``name`` takes (the fields of its ``Config``)."""
    return tuple(algorithm_module(name).PROFILES["default"].settings())


def make_optimizer(
    name: str,
    features: np.ndarray,
    grouping: Grouping,
    *,
    profile: str = "default",
    seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    exploration_scale: float = 1.0,
    **settings: Any,
) -> Optimizer:
    """An optimiser by registry name, with a profile's settings, its exploration's variance at the
    start scaled by ``exploration_scale`` (a task's
    [`exploration_scale`][groupps.tasks.base.Task.exploration_scale])
    and single ``settings`` changed (a variance given there is taken as it is).

    ``ValueError`` names an unknown algorithm, profile or setting.
    """
    module = algorithm_module(name)
    config = lookup_profile(module.PROFILES, profile).scaled_exploration(exploration_scale)
    optimizer: Optimizer = module.OPTIMIZER(features, grouping, config, seed=seed, **settings)
    return optimizer


__all__ = [
    "ALGORITHMS",
    "ARS",
    "CMAES",
    "ENAC",
    "GrouPS",
    "Optimizer",
    "PePPEr",
    "PoWER",
    "algorithm_module",
    "make_optimizer",
    "optimizer_class",
    "reuses_samples",
    "settings_of",
    "takes_cma_options",
    "uses_groups",
]
