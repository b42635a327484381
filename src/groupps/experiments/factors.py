"""What GrouPS found: the factors of W, which groups each one is active in, and how strongly they
couple the groups (the figure of W is `groupps.experiments.figures.synergy_figure`).

Factor activity follows the rule of `groupps.algorithms.activity`. A factor active in two or more
groups is *shared*, in exactly one *specific*, in none *off*.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.algorithms.activity import DEFAULT_THRESHOLD, effective_latent_dim, factor_activity


def classify(active: NDArray[np.bool_]) -> list[str]:
    """``"shared"``, ``"specific"`` or ``"off"`` for every factor (column of ``active`` (G, K))."""
    counts = active.sum(axis=0)
    return ["shared" if c >= 2 else "specific" if c == 1 else "off" for c in counts]


def group_members(group_of: ArrayLike, joint_names: Sequence[str]) -> dict[str, str]:
    """Short group names (``g1``, ``g2``, ...) and their joints, for example ``{"g1": "1l 2l 3l 4l"}``."""
    group_of = np.asarray(group_of)
    return {
        f"g{m + 1}": " ".join(joint_names[int(d)] for d in np.flatnonzero(group_of == m))
        for m in range(int(group_of.max()) + 1)
    }


def activity_table(
    alpha: ArrayLike, group_of: ArrayLike, joint_names: Sequence[str], threshold: float = DEFAULT_THRESHOLD
) -> list[dict[str, Any]]:
    """One row per factor: ``factor`` (1-based), ``kind``, ``active_in`` (short group names, see
    `group_members`) and ``scale g1``, ``scale g2``, ... for every group."""
    a = np.asarray(alpha, dtype=np.float64)
    active = factor_activity(a, threshold)
    labels = list(group_members(group_of, joint_names))
    if len(labels) != a.shape[0]:
        raise ValueError(f"alpha has {a.shape[0]} groups but group_of names {len(labels)}")
    rows = []
    for k, kind in enumerate(classify(active)):
        row: dict[str, Any] = {
            "factor": k + 1,
            "kind": kind,
            "active_in": " ".join(label for label, on in zip(labels, active[:, k], strict=True) if on),
        }
        row.update({f"scale {label}": float(a[m, k] ** -0.5) for m, label in enumerate(labels)})
        rows.append(row)
    return rows


def _latent_variance(
    w: ArrayLike, group_of: ArrayLike, alpha: ArrayLike, threshold: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``|w_k^(m)|^2`` (G, K), factor k's weights restricted to group m's rows, and the activity
    (G, K) of `factor_activity`."""
    w = np.asarray(w, dtype=np.float64)
    group_of = np.asarray(group_of)
    active = factor_activity(alpha, threshold)
    g, k = active.shape
    if w.ndim != 2 or w.shape[1] != k or group_of.shape != (w.shape[0],) or group_of.max() + 1 != g:
        raise ValueError(
            f"W (D, {k}), group_of (D,) naming {g} groups and alpha ({g}, {k}) must agree, got W "
            f"{w.shape}, group_of {group_of.shape}"
        )
    variance = np.zeros((g, k))
    np.add.at(variance, group_of, w**2)
    return variance, active


def _fraction(part: NDArray[np.float64], total: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.divide(part, total, out=np.zeros(np.broadcast(part, total).shape), where=total > 0)


def group_coupling(
    w: ArrayLike, group_of: ArrayLike, alpha: ArrayLike, threshold: float = DEFAULT_THRESHOLD
) -> NDArray[np.float64]:
    """How much of each group's latent exploration it shares with each other group, shape (G, G).

    Group m's actions receive latent variance ``sum_k |w_k^(m)|^2`` (per unit of s, since
    z ~ N(0, s I)), where ``w_k^(m)`` is factor k's column of W restricted to group m's rows. Entry
    (m, n) is the fraction of it that comes from factors active (`factor_activity`) in both m
    and n: the share of group m's synergies that also move group n. The diagonal is the fraction
    from factors active in m at all (near 1: inactive factors have small weights).

    Parameters
    ----------
    w
        (D, K)
    group_of
        (D,) group indices 0..G-1
    alpha
        (G, K) E[alpha]
    """
    variance, active = _latent_variance(w, group_of, alpha, threshold)
    both = active[:, None, :] & active[None, :, :]  # (G, G, K): factor k active in m and in n
    return _fraction(np.einsum("mk,mnk->mn", variance, both), variance.sum(axis=1)[:, None])


def shared_fraction(
    w: ArrayLike, group_of: ArrayLike, alpha: ArrayLike, threshold: float = DEFAULT_THRESHOLD
) -> NDArray[np.float64]:
    """Per group, the fraction of its latent variance (see `group_coupling`) that comes from
    factors active in at least one other group too, shape (G,)."""
    variance, active = _latent_variance(w, group_of, alpha, threshold)
    shared = active & (active.sum(axis=0) >= 2)
    return _fraction((variance * shared).sum(axis=1), variance.sum(axis=1))


__all__ = [
    "DEFAULT_THRESHOLD",
    "activity_table",
    "classify",
    "effective_latent_dim",
    "factor_activity",
    "group_coupling",
    "group_members",
    "shared_fraction",
]
