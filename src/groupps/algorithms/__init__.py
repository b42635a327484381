"""Optimisers behind the ask/tell protocol, and a registry to build them by name."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from groupps.algorithms.base import Config, Optimizer, lookup_profile
from groupps.grouping import Grouping
from groupps.names import unknown_name

if TYPE_CHECKING:
    from groupps.algorithms.ars import ARS
    from groupps.algorithms.cmaes import CMAES
    from groupps.algorithms.enac import ENAC
    from groupps.algorithms.groups import GrouPS
    from groupps.algorithms.pepper import PePPEr
    from groupps.algorithms.power import PoWER


@dataclass(frozen=True)
class AlgorithmEntry:
    """One method of the registry: where its class and profiles are, and what it takes. Its module is
    imported when first asked for (GrouPS's imports numba and scipy, which the command line's
    start-up should not pay for).

    Attributes
    ----------
    module
        its module in ``groupps.algorithms``, which holds the class and its ``PROFILES``
    class_name
        its `Optimizer` subclass
    uses_groups
        whether it takes a grouping of the action dimensions
    reuses_samples
        whether it can be told earlier iterations' samples with its new ones
    takes_cma_options
        whether it takes pycma options (the CMA-ES family)
    profile_names
        the names of its profiles, declared here so that the command line's help names them
        without importing the module (a test ties them to `profiles`)
    variant
        the CMA-ES variant, whose profiles are the module's ``VARIANT_PROFILES[variant]``
    """

    module: str
    class_name: str
    profile_names: tuple[str, ...]
    uses_groups: bool = False
    reuses_samples: bool = True
    takes_cma_options: bool = False
    variant: str | None = None

    @property
    def optimizer(self) -> type[Optimizer]:
        """The method's class."""
        cls: type[Optimizer] = getattr(_module(self.module), self.class_name)
        return cls

    @property
    def profiles(self) -> Mapping[str, Config]:
        """The method's settings by profile name."""
        module = _module(self.module)
        found: Mapping[str, Config] = (
            module.PROFILES if self.variant is None else module.VARIANT_PROFILES[self.variant]
        )
        return found


def _module(name: str) -> Any:
    return importlib.import_module(f"groupps.algorithms.{name}")


def _cma(variant: str) -> AlgorithmEntry:
    # pycma must be told exactly the population it asked for: no reused samples
    profiles = ("paper", "default", "mirrored")
    return AlgorithmEntry(
        "cmaes", "CMAES", profiles, reuses_samples=False, takes_cma_options=True, variant=variant
    )


# latent_search.search_profiles
_LATENT_SEARCH = ("adaptive", "es", "unmirrored", "memory", "progress", "curvature", "moment")

ALGORITHMS: dict[str, AlgorithmEntry] = {
    "groups": AlgorithmEntry(
        "groups", "GrouPS", ("paper", "default", "classic", "rotation", *_LATENT_SEARCH), uses_groups=True
    ),
    "pepper": AlgorithmEntry(
        "pepper", "PePPEr", ("paper", "default", "classic", *_LATENT_SEARCH)
    ),  # one group
    "power": AlgorithmEntry("power", "PoWER", ("paper", "default")),
    "enac": AlgorithmEntry("enac", "ENAC", ("paper", "default")),
    "cmaes": _cma("full"),
    "sepcma": _cma("sep"),
    "vkdcma": _cma("vkd"),
    "ars": AlgorithmEntry("ars", "ARS", ("default", "all"), reuses_samples=False),
}
"""The registry: name -> entry, one per method."""

_CLASSES = {entry.class_name: entry for entry in ALGORITHMS.values()}


def optimizer_class(name: str) -> type[Optimizer]:
    """The optimiser class called ``name`` (``GrouPS``, ``CMAES``, ...); ``ValueError`` otherwise."""
    if name not in _CLASSES:
        raise unknown_name("optimiser class", name, _CLASSES)
    return _CLASSES[name].optimizer


def __getattr__(name: str) -> Any:
    if name in _CLASSES:
        return optimizer_class(name)
    raise AttributeError(f"module 'groupps.algorithms' has no attribute {name!r}")


def algorithm(name: str) -> AlgorithmEntry:
    """The registry's entry ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise unknown_name("algorithm", name, ALGORITHMS) from None


def uses_groups(name: str) -> bool:
    """Whether the algorithm ``name`` takes a grouping of the action dimensions."""
    return algorithm(name).uses_groups


def reuses_samples(name: str) -> bool:
    """Whether the algorithm ``name`` can be told earlier iterations' samples with its new ones."""
    return algorithm(name).reuses_samples


def takes_cma_options(name: str) -> bool:
    """Whether the algorithm ``name`` is of the CMA-ES family and takes pycma options."""
    return algorithm(name).takes_cma_options


def settings_of(name: str) -> tuple[str, ...]:
    """The names of the settings the algorithm ``name`` takes (the fields of its ``Config``)."""
    return tuple(algorithm(name).profiles["default"].settings())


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
    entry = algorithm(name)
    config = lookup_profile(entry.profiles, profile).scaled_exploration(exploration_scale)
    optimizer: Optimizer = entry.optimizer(features, grouping, config, seed=seed, **settings)
    return optimizer


__all__ = [
    "ALGORITHMS",
    "ARS",
    "CMAES",
    "ENAC",
    "AlgorithmEntry",
    "GrouPS",
    "Optimizer",
    "PePPEr",
    "PoWER",
    "algorithm",
    "make_optimizer",
    "optimizer_class",
    "reuses_samples",
    "settings_of",
    "takes_cma_options",
    "uses_groups",
]
