"""Checks of the scalar settings users pass: a ``ValueError`` naming the setting and the value."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_integer(name: str, value: Any, minimum: int = 1) -> None:
    """``ValueError`` unless ``value`` is an integer (or an integral number, NumPy's included) of at
    least ``minimum``."""
    if not (_is_number(value) and math.isfinite(value) and int(value) == value and value >= minimum):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")


def check_positive(name: str, value: Any) -> None:
    """``ValueError`` unless ``value`` is a finite number > 0."""
    if not (_is_number(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")


def check_finite(name: str, value: Any) -> None:
    """``ValueError`` unless ``value`` is a finite number."""
    if not (_is_number(value) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


def check_choice(name: str, value: Any, choices: Sequence[str]) -> None:
    """``ValueError`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be {' or '.join(map(repr, choices))}, got {value!r}")
