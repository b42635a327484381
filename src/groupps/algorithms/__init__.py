"""Optimisers behind the ask/tell protocol."""

from groupps.algorithms.base import Optimizer
from groupps.algorithms.groups import GrouPS

__all__ = ["GrouPS", "Optimizer"]
