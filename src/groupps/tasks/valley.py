"""A valley task: cheap along a group-structured subspace of the actions, steep across it, so that
the exploration that pays lies in the model class of GrouPS.

The D action dimensions form ``n_groups`` groups of ``group_size`` plus one group of ``n_extra``
(``extra``). ``W*`` (D, r) holds r synergies, factor k non-zero exactly in the groups of
``patterns[k]`` (by default groups k and k + 1, as on the synergy task); the extra group holds none.
With ``P`` the orthogonal projector onto span(W*) and the cost metric ``A = P + condition (I - P)``,
the relative error and the return are::

    E(K) = sum_t (K - K*) phi_t . A (K - K*) phi_t / sum_t K* phi_t . A K* phi_t
    R(K) = exp(-sharpness E(K))

with the optimum ``K* = W* C*`` inside the valley (``C*`` drawn once from ``structure_seed``; the
rows scaled so that ``K* phi_t`` has a root-mean-square of one over steps and dimensions). E(0) = 1
and E(K*) = 0; with ``noise`` the return is multiplied by a mean-preserving log-normal factor.

With the ``orthonormal`` basis (the cosine features, ``phi^T phi = T I``) the cost's Hessian is
proportional to ``I_p ⊗ A``, and the exploration that matches it, its inverse, is
``A^{-1} = P + P_perp / condition``: a factor model ``(W W^T + diag(1/tau)) ⊗ I_p`` with W spanning
``W*`` (sparse by group) and one noise variance for every group holds it exactly. With the
``gaussian`` basis (the synergy task's features), the Hessian is ``phi^T phi ⊗ A`` and the time features
add their own conditioning.

The exploration scale ([`exploration_scale`][groupps.tasks.base.Task.exploration_scale]) is chosen as the
synergy task's: at the start, a rollout drawn with isotropic variance ``exploration_scale`` per
entry around the start is worse than the start by the same expected relative error as on the
synergy task at variance 1 (0.288): ``scale = 0.288 / (mean_t |phi_t|^2 tr(A) / D)``. The steep
directions then set the scale, and the search must widen its exploration along the valley by up to
``condition`` times in variance.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from groupps.arrays import as_controllers
from groupps.checks import check_choice, check_integer, check_positive
from groupps.grouping import Grouping
from groupps.tasks.synergy import PlantedSynergyTask, check_patterns, group_synergies, synergy_features

Array = NDArray[np.float64]

BASES = ("orthonormal", "gaussian")
"""The valley task's choices of time features (``basis``; ``features`` is the name the task
registry keeps for a task's kind of features)."""


def cosine_features(n_steps: int, n_features: int) -> Array:
    """The cosine basis (DCT-II) over ``n_steps`` steps: phi_t0 = 1, phi_tj = sqrt(2) cos(pi j
    (t + 1/2) / T), orthonormal up to ``T``: ``phi^T phi = T I``; shape (T, p)."""
    check_integer("n_features", n_features)
    if n_features > n_steps:
        raise ValueError(f"n_features must be at most n_steps ({n_steps}), got {n_features}")
    t = np.arange(n_steps) + 0.5
    j = np.arange(n_features)
    phi = np.sqrt(2.0) * np.cos(np.pi * np.outer(t, j) / n_steps)
    phi[:, 0] = 1.0
    return phi


def start_excess(features: Array, metric_trace_per_dim: float) -> float:
    """How much worse than the start, in relative error, a rollout drawn with variance 1 per
    controller entry is in expectation: ``mean_t |phi_t|^2 tr(A) / D``."""
    return float(np.mean(np.sum(features**2, axis=1)) * metric_trace_per_dim)


SYNERGY_START_EXCESS = start_excess(synergy_features(), 1.0)
"""The synergy task's expected excess at variance 1 per entry (0.288), the reference of the scale."""


class ValleyTask(PlantedSynergyTask):
    """The valley task (see the module's documentation).

    Parameters
    ----------
    n_groups, group_size
        the groups the synergies live in, ``n_groups * group_size`` dimensions
    n_extra
        dimensions in a group of their own (``extra``) that no synergy uses; steep like every
        direction outside the valley
    patterns
        the groups each factor is active in; default factor k in groups k and k + 1, 2 factors
    condition
        the curvature across the valley relative to along it (1: an isotropic bowl)
    basis
        the time features, ``"orthonormal"`` (the cosine basis, 11 over 25 steps) or
        ``"gaussian"`` (the synergy task's 11 normalised Gaussian bases)
    sharpness, noise, structure_seed, seed, name
        as for [`SynergyTask`][groupps.tasks.synergy.SynergyTask]
    """

    def __init__(
        self,
        n_groups: int = 4,
        group_size: int = 8,
        n_extra: int = 4,
        patterns: Sequence[Sequence[int]] | None = None,
        *,
        condition: float = 30.0,
        basis: str = "orthonormal",
        sharpness: float = 3.0,
        noise: float = 0.0,
        structure_seed: int = 20160212,
        seed: int | np.random.SeedSequence | None = None,
        name: str = "valley",
    ) -> None:
        check_integer("n_groups", n_groups)
        check_integer("group_size", group_size)
        check_integer("n_extra", n_extra, minimum=0)
        check_positive("condition", condition)
        check_choice("basis", basis, BASES)
        self._set_return_shape(sharpness, noise, seed)
        self.patterns = check_patterns(patterns, n_groups)
        self.name = name
        self.n_groups, self.group_size, self.n_extra = int(n_groups), int(group_size), int(n_extra)
        self.condition = float(condition)
        self.basis = basis
        self.action_dim = self.n_groups * self.group_size + self.n_extra
        d = self.action_dim
        self.joint_names = tuple(
            [f"g{m + 1}.{i + 1}" for m in range(self.n_groups) for i in range(self.group_size)]
            + [f"extra.{i + 1}" for i in range(self.n_extra)]
        )
        self.features: Array = cosine_features(25, 11) if basis == "orthonormal" else synergy_features()
        size = self.group_size
        groups = [list(range(m * size, (m + 1) * size)) for m in range(self.n_groups)]
        extra = [list(range(d - self.n_extra, d))] if self.n_extra else []
        self.groupings = {
            "true": Grouping.from_lists(groups + extra, "true"),
            "one": Grouping.from_lists([list(range(d))], "one"),
        }
        structure = np.random.default_rng(structure_seed)
        self.synergies: Array = group_synergies(groups, self.patterns, d, structure)
        """W*, shape (D, factors): unit-norm columns, zero outside their groups."""
        span = np.linalg.qr(self.synergies)[0]  # orthonormal columns spanning W*
        self.metric_matrix: Array = self.condition * np.eye(d) - (self.condition - 1.0) * span @ span.T
        """A = P + condition (I - P), shape (D, D)."""
        optimum = self.synergies @ structure.standard_normal((len(self.patterns), self.features.shape[1]))
        self.optimum: Array = optimum / np.sqrt(np.mean((self.features @ optimum.T) ** 2))
        """K* = W* C*, shape (D, p)."""
        self._norm = self._cost(self.optimum[None])[0]
        self.exploration_scale = SYNERGY_START_EXCESS / start_excess(
            self.features, float(np.trace(self.metric_matrix)) / d
        )

    def _cost(self, k: Array) -> Array:
        """sum_t K phi_t . A K phi_t of controllers (H, D, p), shape (H,)."""
        actions = np.einsum("hdp,tp->htd", k, self.features)
        return np.einsum("htd,de,hte->h", actions, self.metric_matrix, actions)

    def relative_error(self, controllers: Array) -> Array:
        """E(K) of controllers (H, D, p), shape (H,)."""
        return self._cost(as_controllers(controllers, self.optimum.shape) - self.optimum) / self._norm
