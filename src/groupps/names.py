"""Errors for names that are not known: what was asked for, the close matches and the known names."""

from __future__ import annotations

from collections.abc import Iterable
from difflib import get_close_matches


def close_matches(name: str, known: Iterable[str]) -> list[str]:
    """The (at most three) names in ``known`` closest to ``name``, closest first."""
    return get_close_matches(name, list(known), n=3)


def unknown_name(kind: str, name: str, known: Iterable[str], context: str = "") -> ValueError:
    """A ``ValueError`` for an unknown ``kind`` called ``name`` (``context`` follows the name, for
    example " for task 'humanoid'"), suggesting the close matches among ``known``.

    >>> print(unknown_name("task", "bimanul", ["bimanual", "humanoid"]))
    unknown task 'bimanul' (did you mean 'bimanual'?); known: bimanual, humanoid
    """
    known = list(known)
    close = close_matches(name, known)
    hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
    return ValueError(f"unknown {kind} {name!r}{context}{hint}; known: {', '.join(known)}")
