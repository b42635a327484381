"""The evolution path of the mean's shifts, and the curvature along it that decides its share.

The path ``P <- (1 - c) P + sqrt(c (2 - c) mu_eff) shift`` (D, p) accumulates the consistent
direction of the mean's shifts, which no single iteration's noisy shift shows (Hansen's rank-one
path: under random selection P is distributed as one draw of the exploration). Its moment
``Pi = P C P^T`` (D, D; ``C`` the features' metric) can take a share of the exploration's memory,
so that the direction of progress enters W.

Whether that pays depends on the landscape. GrouPS's exploration is ``Sigma_D (x) I_p``: a share of
the path widens every feature of the path's joints, not only the path. Along a valley, where the
cost curves less over those joints than elsewhere, that is the exploration the landscape wants; on
a bowl that curves alike in every direction it only adds spread where none is needed. A mirrored
pair of rollouts ``M +- y`` measures the curvature along ``y`` whatever the gradient: on a
quadratic cost ``f``, ``f(M + y) + f(M - y) - 2 f(M) = y^T H y``. `pair_regression` regresses the
pairs' sums on how much of each pair's spread lies over the path's joints and how much elsewhere,
which gives the two curvatures; their ratio sets the share (`CurvatureEvidence.share`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.state import StateReader

Array = NDArray[np.float64]


def pair_regression(
    pair_sums: Array, steps: Array, metric: Array, path_moment: Array
) -> tuple[Array, Array, int] | None:
    """One iteration's evidence on the curvature of the cost over the path's joints and elsewhere,
    from mirrored pairs: the normal equations of the least squares
    ``pair_sums = 2 f(M) + h_path a_j + h_rest b_j``, with the pairs' intercept 2 f(M) removed.

    Parameters
    ----------
    pair_sums
        (J,) ``f(M + y_j) + f(M - y_j)`` for each pair, ``f`` the cost (minus the log of the
        positive return)
    steps
        (J, D, p) the pairs' steps y_j
    metric
        (p, p) the features' metric C
    path_moment
        (D, D) Pi, the path's moment ``P C P^T`` (any positive multiple)

    Returns
    -------
    ``(X^T X, X^T y, J)``, (2, 2), (2,) and the number of pairs J, over the pairs' centred
    regressors ``a_j = tr(Pi_hat y_j C y_j^T)`` (``Pi_hat = Pi / lambda_max(Pi)``, the path's joints
    as a soft projector) and ``b_j = tr(y_j C y_j^T) - a_j`` and centred sums, each divided by the
    sums' spread so that iterations at any scale weigh alike (the ratio of the two curvatures does
    not change; ``y^T y = J``); None when there are fewer than four pairs, the sums are all equal or
    the path is still zero.
    """
    scale = float(np.linalg.eigvalsh(path_moment)[-1]) if path_moment.size else 0.0
    if pair_sums.shape[0] < 4 or scale <= 0.0:
        return None
    weighted = steps @ metric  # y_j C, (J, D, p)
    total = np.einsum("jdp,jdp->j", steps, weighted)  # tr(y_j C y_j^T)
    along = np.einsum("jdp,jdp->j", path_moment @ steps, weighted) / scale  # tr(Pi y_j C y_j^T)
    design = np.column_stack([along, total - along])
    design -= design.mean(axis=0)
    sums = pair_sums - pair_sums.mean()
    size = float(np.sqrt(np.mean(sums**2)))
    if not size > 0.0:
        return None
    design, sums = design / size, sums / size
    return design.T @ design, design.T @ sums, pair_sums.shape[0]


FULL_SHARE_RATIO = 0.9
"""``h_path / h_rest`` at or below which the path takes its whole ``path_weight``."""
NO_SHARE_RATIO = 1.05
"""``h_path / h_rest`` at or above which it takes none: the cost curves alike over the path's joints
and elsewhere, with a margin for the estimate's noise."""
EVIDENCE_RATE = 0.3
"""How fast the share turns from the path's whole weight to the share the curvatures earn: the
`ProgressPath.evidence` after n iterations with pairs is ``1 - (1 - 0.3)^n``. Chosen between 0.1 (the
path's rate) and 0.3 on `valley-36`, `valley-72`, `synergy-60` and `synergy-120` (``docs/valley.md``):
the slower turn costs the bowls (`synergy-120` 0.0997 against 0.0897) more than it gains on the
valleys (`valley-36` 0.398 against 0.420)."""


@dataclass
class CurvatureEvidence:
    """The evidence, remembered over iterations, that the cost curves less over some joints (a
    moment's, such as the path's) than elsewhere: the iterations' `pair_regression`.

    Attributes
    ----------
    rate
        c in (0, 1], the rate at which the regressions are forgotten
    normal, moment
        (2, 2) and (2,), the iterations' `pair_regression`, each forgotten by (1 - c) an iteration
    pairs, freedom
        the iterations' numbers of pairs J (with the sums at unit mean square, their ``y^T y``) and
        of the degrees of freedom their centred sums leave, J - 1, forgotten alike; `rest_t` reads
        the residuals' variance from them
    evidence
        in [0, 1), how much evidence there is: ``1 - (1 - EVIDENCE_RATE)^n`` after n iterations
        with pairs
    """

    rate: float
    normal: Array = field(default_factory=lambda: np.zeros((2, 2)))
    moment: Array = field(default_factory=lambda: np.zeros(2))
    pairs: float = 0.0
    freedom: float = 0.0
    evidence: float = 0.0

    def observe(self, regression: tuple[Array, Array, int] | None) -> None:
        """Remember one iteration's `pair_regression` (None: nothing to remember)."""
        if regression is None:
            return
        decay = 1.0 - self.rate
        self.normal = decay * self.normal + regression[0]
        self.moment = decay * self.moment + regression[1]
        self.pairs = decay * self.pairs + regression[2]
        self.freedom = decay * self.freedom + regression[2] - 1
        self.evidence = (1.0 - EVIDENCE_RATE) * self.evidence + EVIDENCE_RATE

    @property
    def _solvable(self) -> bool:
        """Whether the remembered normal equations determine the two curvatures."""
        return not np.linalg.det(self.normal) <= 1e-12 * np.trace(self.normal) ** 2

    @property
    def curvature_ratio(self) -> float | None:
        """h_path / h_rest from the remembered evidence; None while it cannot say (no evidence,
        or a curvature elsewhere that is not positive)."""
        if not self._solvable:
            return None
        h_path, h_rest = np.linalg.solve(self.normal, self.moment)
        return float(h_path / h_rest) if h_rest > 0.0 else None

    @property
    def rest_t(self) -> float | None:
        """The t statistic of h_rest, the curvature elsewhere, in the remembered least squares:
        ``h_rest / sqrt(s^2 (X^T X)^-1_rest)``, s^2 the residuals' sum of squares over the degrees
        of freedom (`freedom` less the two curvatures'); infinite where the sums are fitted exactly,
        None while it cannot say. Under returns that carry no information it is of order one, and the
        ratio of two noises says nothing."""
        if not self._solvable or self.freedom <= 2.0:
            return None
        inverse = np.linalg.inv(self.normal)
        h = inverse @ self.moment
        variance = max(self.pairs - float(h @ self.moment), 0.0) / (self.freedom - 2.0)
        spread = np.sqrt(variance * inverse[1, 1])
        if spread > 0.0:
            return float(h[1] / spread)
        return None if h[1] == 0.0 else float(np.copysign(np.inf, h[1]))  # sums fitted exactly

    def share(self, weight: float, *, earned_only: bool = False, min_t: float = 0.0) -> float:
        """The share of the memory that ``weight`` earns: ``weight`` times ``(1 - e) + e g``, with
        e the `evidence` and g the share the curvatures earn, 1 at a `curvature_ratio` of
        `FULL_SHARE_RATIO` or less, 0 at `NO_SHARE_RATIO` or more (and while the ratio cannot be
        told), linear between. Until the evidence builds up the moment keeps its weight: early on
        the path's joints are still mostly noise, and on a valley the share it takes then is what
        lets W find the valley. ``earned_only``: ``weight`` times ``e g``, nothing before the
        evidence builds up (for a moment fitted to the same few pairs it is judged on). ``min_t``:
        the ratio counts only where the curvature elsewhere is told from noise, its `rest_t` at
        least this (0: wherever it is positive)."""
        ratio = self.curvature_ratio
        if ratio is not None and min_t > 0.0 and not (self.rest_t or 0.0) >= min_t:
            ratio = None
        earned = 0.0 if ratio is None else (NO_SHARE_RATIO - ratio) / (NO_SHARE_RATIO - FULL_SHARE_RATIO)
        e = self.evidence
        g = float(np.clip(earned, 0.0, 1.0))
        return weight * (e * g if earned_only else (1.0 - e) + e * g)

    def state(self) -> dict[str, Any]:
        """The regressions and the evidence, for a checkpoint."""
        return {
            "normal": self.normal,
            "moment": self.moment,
            "pairs": self.pairs,
            "freedom": self.freedom,
            "evidence": self.evidence,
        }

    def restore(self, state: StateReader) -> None:
        """Read back what `state` wrote; ``ValueError`` naming what is damaged."""
        self.normal = state.array("normal", (2, 2))
        self.moment = state.array("moment", (2,))
        # not in the checkpoints written before they were kept: the counts restart
        for name in ("pairs", "freedom"):
            setattr(self, name, state.number(name) if name in state.tree else 0.0)
            if getattr(self, name) < 0.0:
                raise state.error(name, "must not be negative")
        self.evidence = state.number("evidence")
        if not 0.0 <= self.evidence < 1.0:
            raise state.error("evidence", "must be in [0, 1)")


@dataclass
class ProgressPath:
    """The path at unit scale and the evidence, remembered over iterations, that it runs along a
    valley.

    Attributes
    ----------
    vector
        P (D, p)
    rate
        c in (0, 1], the path's rate, and the rate at which the evidence is forgotten
    curvature
        the `CurvatureEvidence` over the path's joints, at the path's rate
    """

    vector: Array
    rate: float
    curvature: CurvatureEvidence = field(init=False)

    def __post_init__(self) -> None:
        self.curvature = CurvatureEvidence(self.rate)

    def advance(self, shift: Array, shift_sample_size: float) -> None:
        """Add an iteration's shift of the mean (D, p) at unit scale, of effective sample size
        mu_eff."""
        c = self.rate
        self.vector = (1 - c) * self.vector + np.sqrt(c * (2 - c) * shift_sample_size) * shift
