"""A controlled synergy task: the optimum is known and lies in a known group-structured subspace.

The action dimensions form ``n_groups`` groups of ``group_size`` *relevant* dimensions plus one
group of ``n_idle`` *idle* dimensions that the reward ignores (the irrelevant directions). The
optimal controller is ``K* = W* C*`` (relevant rows; the idle rows are free): ``W*`` has one column
per factor, and factor k is non-zero exactly in the groups of ``patterns[k]`` (by default factor k
is active in groups k and k + 1, modulo the number of groups, so every factor is shared by two groups
and neighbouring factors overlap). The entries of ``W*`` and ``C*`` are drawn once from
``structure_seed``; columns of ``W*`` have unit norm and the rows of ``K*`` are scaled so that
``K* phi_t`` has a root-mean-square of one.

Return, with the relevant rows' squared error relative to that of the zero controller::

    E(K) = sum_t |(K - K*)_rel phi_t|^2 / sum_t |K*_rel phi_t|^2,    R(K) = exp(-sharpness E(K))

so R(K*) = 1 is the maximum, R(0) = exp(-sharpness); with ``noise`` > 0 every rollout's return is
multiplied by exp(noise eps - noise^2 / 2), eps ~ N(0, 1), a mean-preserving log-normal factor. The
metric is the noise-free ``relative_error`` E(K) of the mean policy (0 at the optimum, 1 at the
start).

Difficulty knobs: the dimension (``n_groups``, ``group_size``, ``n_idle``), the number of factors
(``patterns``), the ``noise`` and the ``sharpness``.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from groupps.arrays import as_controllers
from groupps.checks import check_integer, check_positive
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping
from groupps.tasks.base import Task

Array = NDArray[np.float64]


def default_patterns(n_groups: int, n_factors: int) -> tuple[tuple[int, ...], ...]:
    """Factor k active in groups k and k + 1 (modulo ``n_groups``)."""
    return tuple(tuple(sorted({k % n_groups, (k + 1) % n_groups})) for k in range(n_factors))


def synergy_features() -> Array:
    """The synergy task's time features: 11 normalised Gaussian bases over 25 steps, shape (25, 11)."""
    return gaussian_time_features(25, np.arange(-3.0, 28.0, 3.0), 3.0)


def check_patterns(patterns: Sequence[Sequence[int]] | None, n_groups: int) -> tuple[tuple[int, ...], ...]:
    """The groups each factor is active in, as tuples (default `default_patterns` with 2
    factors); ``ValueError`` for an empty pattern or a group index outside 0..n_groups - 1."""
    checked = tuple(
        tuple(int(m) for m in p)
        for p in (patterns if patterns is not None else default_patterns(n_groups, 2))
    )
    if not checked or any(not p or min(p) < 0 or max(p) >= n_groups for p in checked):
        raise ValueError(f"patterns must be non-empty lists of group indices in 0..{n_groups - 1}")
    return checked


def group_synergies(
    groups: Sequence[Sequence[int]], patterns: Sequence[Sequence[int]], rows: int, rng: np.random.Generator
) -> Array:
    """W*, shape (rows, factors): factor k has N(0, 1) entries in the groups of ``patterns[k]`` (drawn
    factor by factor, group by group) and zeros elsewhere, its column scaled to unit norm."""
    w = np.zeros((rows, len(patterns)))
    for k, pattern in enumerate(patterns):
        for m in pattern:
            w[list(groups[m]), k] = rng.standard_normal(len(groups[m]))
    return w / np.linalg.norm(w, axis=0)


class PlantedSynergyTask(Task):
    """A task whose optimum is planted in the span of known group-sparse synergies ``W*``: the
    return ``exp(-sharpness E(K))`` of a relative error E that is 0 at the optimum and 1 at zero,
    times a mean-preserving log-normal factor with ``noise``; the metric is E of the mean policy.
    Subclasses set ``sharpness``, ``noise`` and ``rng`` (`_set_return_shape`), ``n_groups``,
    ``patterns`` (the groups each synergy is active in), ``synergies`` (W*, with a row per
    dimension that counts) and ``optimum``, and define `relative_error`."""

    metric = "relative_error"
    rng: np.random.Generator
    default_grouping = "true"
    sharpness: float
    noise: float
    n_groups: int
    patterns: tuple[tuple[int, ...], ...]
    synergies: Array
    optimum: Array

    def _set_return_shape(
        self, sharpness: float, noise: float, seed: int | np.random.SeedSequence | None
    ) -> None:
        """Check and set ``sharpness`` and ``noise``, and seed the noise's generator."""
        check_positive("sharpness", sharpness)
        if not (np.isfinite(noise) and noise >= 0):
            raise ValueError(f"noise must be finite and >= 0, got {noise}")
        self.sharpness, self.noise = float(sharpness), float(noise)
        self.rng = np.random.default_rng(seed)

    @abstractmethod
    def relative_error(self, controllers: Array) -> Array:
        """E(K) of controllers (H, D, p), shape (H,)."""

    def returns(self, controllers: Array) -> Array:
        """Returns exp(-sharpness E(K)), times the log-normal noise if any, shape (H,)."""
        returns = np.exp(-self.sharpness * self.relative_error(controllers))
        if self.noise > 0:
            eps = self.rng.standard_normal(returns.shape)
            returns = returns * np.exp(self.noise * eps - self.noise**2 / 2)
        return returns

    def evaluate(self, controller: Array) -> dict[str, float]:
        """The noise-free relative error and return of one controller (D, p)."""
        error = float(self.relative_error(np.asarray(controller, dtype=np.float64)[None])[0])
        return {"relative_error": error, "return": float(np.exp(-self.sharpness * error))}


class SynergyTask(PlantedSynergyTask):
    """The controlled synergy task (see the module's documentation).

    Parameters
    ----------
    n_groups, group_size
        the relevant action dimensions, ``n_groups * group_size`` of them
    n_idle
        action dimensions the reward ignores (their own group, ``idle``)
    patterns
        the groups each factor is active in; default `default_patterns` with 2 factors
    sharpness
        R(0) = exp(-sharpness)
    noise
        standard deviation of the log-normal return noise
    structure_seed
        seeds W* and C*
    seed
        seeds the return noise
    name
        registry name
    """

    def __init__(
        self,
        n_groups: int = 4,
        group_size: int = 3,
        n_idle: int = 4,
        patterns: Sequence[Sequence[int]] | None = None,
        *,
        sharpness: float = 3.0,
        noise: float = 0.0,
        structure_seed: int = 20160212,
        seed: int | np.random.SeedSequence | None = None,
        name: str = "synergy",
    ) -> None:
        check_integer("n_groups", n_groups)
        check_integer("group_size", group_size)
        check_integer("n_idle", n_idle, minimum=0)
        self._set_return_shape(sharpness, noise, seed)
        self.patterns = check_patterns(patterns, n_groups)
        self.name = name
        self.n_groups, self.group_size, self.n_idle = int(n_groups), int(group_size), int(n_idle)
        relevant = self.n_groups * self.group_size
        self.action_dim = relevant + self.n_idle
        self.joint_names = tuple(
            [f"g{m + 1}.{i + 1}" for m in range(self.n_groups) for i in range(self.group_size)]
            + [f"idle.{i + 1}" for i in range(self.n_idle)]
        )
        self.features: Array = synergy_features()
        groups = [list(range(m * self.group_size, (m + 1) * self.group_size)) for m in range(self.n_groups)]
        idle = [list(range(relevant, self.action_dim))] if self.n_idle else []
        self.groupings = {
            "true": Grouping.from_lists(groups + idle, "true"),
            "one": Grouping.from_lists([list(range(self.action_dim))], "one"),
        }
        structure = np.random.default_rng(structure_seed)
        self.synergies: Array = group_synergies(groups, self.patterns, relevant, structure)
        """W*, shape (relevant dimensions, factors): unit-norm columns."""
        optimum = self.synergies @ structure.standard_normal((len(self.patterns), self.features.shape[1]))
        scale = np.sqrt(np.mean((self.features @ optimum.T) ** 2))
        self.optimum: Array = np.vstack([optimum / scale, np.zeros((self.n_idle, self.features.shape[1]))])
        """K*, shape (D, p); its idle rows (zero here) do not matter."""
        self._relevant = relevant
        self._norm = float(np.sum((self.features @ self.optimum[:relevant].T) ** 2))

    def relative_error(self, controllers: Array) -> Array:
        """E(K) of controllers (H, D, p), shape (H,)."""
        k = as_controllers(controllers, self.optimum.shape)
        diff = (k - self.optimum)[:, : self._relevant]
        return np.sum(np.einsum("hdp,tp->htd", diff, self.features) ** 2, axis=(1, 2)) / self._norm


def subspace_angles_deg(synergies: Array, w: Array) -> Array:
    """The r principal angles in degrees between span(W*) (r columns) and the dominant
    r-dimensional subspace of a learned W (its top r left singular vectors), both over the relevant
    dimensions, largest first. A W of fewer than r columns spans less than W*: the angles it
    cannot close are 90."""
    from scipy.linalg import subspace_angles

    r = synergies.shape[1]
    u, _, _ = np.linalg.svd(np.asarray(w, dtype=np.float64)[: synergies.shape[0]], full_matrices=False)
    found = np.degrees(subspace_angles(synergies, u[:, :r]))
    return np.concatenate([np.full(r - found.size, 90.0), found])
