"""Groups of action dimensions: a validated partition of 0..D-1."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Grouping:
    """A partition of the action dimensions 0..D-1 into non-empty groups.

    Parameters
    ----------
    groups
        One tuple of action indices per group.
    name
        A label for reports (for example ``"four"``).
    """

    groups: tuple[tuple[int, ...], ...]
    name: str = "custom"

    def __post_init__(self) -> None:
        if len(self.groups) == 0:
            raise ValueError("groups must contain at least one group")
        seen: dict[int, int] = {}
        for m, group in enumerate(self.groups):
            if len(group) == 0:
                raise ValueError(f"group {m} is empty")
            for d in group:
                if d in seen:
                    raise ValueError(f"action index {d} is in group {seen[d]} and in group {m}")
                seen[d] = m
        dim = len(seen)
        missing = sorted(set(range(dim)) - set(seen))
        if missing or min(seen) < 0:
            bad = sorted(d for d in seen if d < 0 or d >= dim)
            raise ValueError(f"groups must partition 0..{dim - 1}: missing {missing}, out of range {bad}")

    @classmethod
    def from_lists(cls, groups: Sequence[Sequence[int]], name: str = "custom") -> Grouping:
        """Build from lists of integer action indices."""
        converted = []
        for m, group in enumerate(groups):
            arr = np.asarray(group)
            if arr.ndim != 1 or (arr.size and not np.issubdtype(arr.dtype, np.integer)):
                raise ValueError(f"group {m} must be a list of integer indices, got {group!r}")
            converted.append(tuple(int(d) for d in arr))
        return cls(tuple(converted), name)

    @property
    def action_dim(self) -> int:
        """D, the number of action dimensions partitioned."""
        return sum(len(g) for g in self.groups)

    @property
    def n_groups(self) -> int:
        """G, the number of groups."""
        return len(self.groups)

    @cached_property
    def sizes(self) -> NDArray[np.int64]:
        """D_m for every group, shape (G,)."""
        return np.array([len(g) for g in self.groups], dtype=np.int64)

    @cached_property
    def group_of(self) -> NDArray[np.int64]:
        """The group of every action dimension, shape (D,)."""
        out = np.empty(self.action_dim, dtype=np.int64)
        for m, group in enumerate(self.groups):
            out[list(group)] = m
        return out

    def check_action_dim(self, dim: int) -> None:
        """Raise ``ValueError`` unless the groups partition exactly ``dim`` action dimensions."""
        if self.action_dim != dim:
            raise ValueError(
                f"grouping {self.name!r} partitions {self.action_dim} action dimensions, "
                f"but the actions have {dim}"
            )


def as_grouping(groups: Grouping | Sequence[Sequence[int]], name: str = "custom") -> Grouping:
    """Accept a `Grouping` or lists of action indices."""
    if isinstance(groups, Grouping):
        return groups
    return Grouping.from_lists(groups, name)
