"""The cost's curvature over the joints, read from the mirrored pairs: where the landscape is a
valley, its flat directions are the synergies the exploration should open up.

On a quadratic cost ``f`` a mirrored pair ``M +- y`` gives ``f(M + y) + f(M - y) = 2 f(M) + tr(H_y)``
with no trace of the gradient. When the exploration is ``Sigma (x) I_p`` and the cost's Hessian is
``I_p (x) A`` in the features' metric (the valley task's, and any cost whose curvature is shared
by the time features), that is ``2 f(M) + tr(A S)`` with ``S = y C y^T`` (D, D). The pairs' sums
are linear measurements of A, and for steps with iid ``N(0, Sigma)`` columns

    Cov(tr(A S), S) = 2 tr(C^2) Sigma A Sigma,

so the sample covariance of the sums with ``S``, whitened on both sides by ``Sigma^-1`` and divided
by ``2 tr(C^2)``, estimates A. The sums are first regressed on ``tr S`` and the residuals used,
which takes the isotropic part of A (the largest part of every sum's spread) out of the noise; the
regression's slope b gives it back as ``b I`` (`curvature_estimate`).

The noise of one iteration's estimate is largest where the exploration is narrow (the whitening
amplifies it there) and where it is wide along steep directions (the sums then spread much more
than the curvature's contrast). `PairCurvature` therefore weighs each iteration by the inverse
square of its residual part's norm, which the noise dominates, and offers the exploration a moment
along the directions the sum finds flatter than average (`PairCurvature.flat_moment`), so that it
widens where the cost curves least, as ``A^-1`` would. Its share is earned as the evolution
path's is (`groupps.algorithms.progress_path`): by how much less the next iteration's pairs, which
the moment has not seen, curve over its directions than elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from groupps.algorithms.progress_path import CurvatureEvidence, pair_regression
from groupps.state import StateReader

Array = NDArray[np.float64]

MINIMUM_PAIRS = 4
"""Fewer pairs leave too few residuals after the regression on an intercept and ``tr S``."""
FLAT_RATIO_CAP = 30.0
"""The largest ratio of the mean curvature to a direction's that `PairCurvature.flat_moment`
follows: a direction measured flatter (or with a curvature at or below zero, which only noise
gives on a convex cost) gets the weight of this ratio. Set once, not tuned."""


@dataclass(frozen=True)
class CurvatureEstimate:
    """One iteration's estimate of A, the cost's curvature over the joints.

    Attributes
    ----------
    hessian
        (D, D) symmetric, A in the units of the pairs' sums (a sum ``2 f(M) + tr(A S)``)
    noise
        the Frobenius norm of its residual part ``hessian - b I``, which the estimate's noise
        dominates (> 0)
    """

    hessian: Array
    noise: float


def curvature_estimate(
    pair_sums: Array, steps: Array, metric: Array, covariance: Array
) -> CurvatureEstimate | None:
    """One iteration's estimate of the cost's curvature over the joints (module docstring).

    Parameters
    ----------
    pair_sums
        (J,) ``f(M + y_j) + f(M - y_j)``, ``f`` the cost
    steps
        (J, D, p) the pairs' steps y_j
    metric
        (p, p) the features' metric C (symmetric positive definite)
    covariance
        (D, D) Sigma, the covariance of the steps' columns that drew them (symmetric positive
        definite)

    Returns
    -------
    The estimate, or None with fewer than `MINIMUM_PAIRS` pairs or sums that the regression
    explains exactly (a cost that curves alike in every direction: no residual to read A from).
    """
    j, d, p = steps.shape
    if pair_sums.shape != (j,) or metric.shape != (p, p) or covariance.shape != (d, d):
        raise ValueError(
            f"for steps of shape {steps.shape}, pair_sums, metric and covariance must have shapes "
            f"{(j,)}, {(p, p)} and {(d, d)}, got {pair_sums.shape}, {metric.shape} and {covariance.shape}"
        )
    if j < MINIMUM_PAIRS:
        return None
    in_metric = steps @ np.linalg.cholesky(metric)  # y_j L with L L^T = C
    moments = np.einsum("jdp,jep->jde", in_metric, in_metric)  # S_j = y_j C y_j^T
    design = np.column_stack([np.ones(j), np.trace(moments, axis1=1, axis2=2)])
    coefficients = np.linalg.lstsq(design, pair_sums, rcond=None)[0]
    residuals = pair_sums - design @ coefficients
    if not np.any(np.abs(residuals) > 1e-12 * np.max(np.abs(pair_sums))):
        return None
    spread = np.tensordot(residuals, moments - moments.mean(axis=0), axes=1) / j
    inverse = np.linalg.inv(covariance)
    residual_part = inverse @ spread @ inverse / (2 * np.trace(metric @ metric))
    residual_part = (residual_part + residual_part.T) / 2
    return CurvatureEstimate(
        residual_part + coefficients[1] * np.eye(d), float(np.linalg.norm(residual_part))
    )


def flat_moment_along(curvatures: Array, directions: Array, mean: float) -> Array | None:
    """(D, D) positive semi-definite, trace 1: ``sum_i g_i v_i v_i^T / sum_i g_i`` over the
    orthonormal ``directions`` (D, m) v_i with ``curvatures`` (m,) lambda_i, ``g_i = max(mean /
    lambda_i - 1, 0)`` (lambda_i below ``mean / FLAT_RATIO_CAP`` counted as that), ``mean`` the
    curvature's mean over all D directions: the directions flatter than average, the flatter the
    wider. None when the mean is not positive or no direction is flatter than it."""
    if not mean > 0.0:
        return None
    gains = np.maximum(mean / np.maximum(curvatures, mean / FLAT_RATIO_CAP) - 1.0, 0.0)
    if not gains.sum() > 0.0:
        return None
    return (directions * (gains / gains.sum())) @ directions.T


PATH_GATE = (1.5, 2.5)
"""The `path_concentration` at which `path_gate` opens: closed at or below the first, open at or
above the second. Set from one seed's traces, where the concentration is 3 to 8 from the 10th
iteration on `valley-36` and 1.2 to 1.5 over 1000 iterations on `bimanual-25`, then measured on
10 seeds (``docs/valley.md``)."""


def path_concentration(flat_moment: Array, path_moment: Array) -> float:
    """``D tr(F Pi) / tr(Pi)``: how much more of the evolution path's spread lies along the flat
    moment's directions than along a random direction's, 1 for a path spread alike over the
    joints and up to D times F's largest eigenvalue.

    Parameters
    ----------
    flat_moment
        (D, D) F, positive semi-definite with trace 1 (`PairCurvature.flat_moment`)
    path_moment
        (D, D) Pi, the path's moment over the joints (``P C P^T``), positive semi-definite and
        not zero
    """
    d = flat_moment.shape[0]
    if flat_moment.shape != (d, d) or path_moment.shape != (d, d):
        raise ValueError(
            f"flat_moment and path_moment must be square of one size, got {flat_moment.shape} and "
            f"{path_moment.shape}"
        )
    total = float(np.trace(path_moment))
    if not total > 0.0:
        raise ValueError(f"the path's moment must have a positive trace, got {total}")
    return d * float(np.trace(flat_moment @ path_moment)) / total


def path_gate(concentration: float) -> float:
    """The part of the flat share a `path_concentration` lets through: 0 at or below
    ``PATH_GATE[0]``, 1 at or above ``PATH_GATE[1]``, linear between. On a valley the search
    moves along the flat directions; on a null space (a redundant arm's joints) they are as flat
    but the search does not move along them, and exploring there gains nothing."""
    low, high = PATH_GATE
    return float(np.clip((concentration - low) / (high - low), 0.0, 1.0))


FLAT_EVIDENCE_RATE = 0.1
"""The rate at which `PairCurvature`'s evidence forgets the iterations' regressions (the evolution
path's default rate)."""


@dataclass
class PairCurvature:
    """The iterations' curvature estimates, each weighed by ``1 / noise^2``, summed, and the evidence
    that the directions they find flat are flatter on the next iteration's pairs.

    Attributes
    ----------
    total
        (D, D) ``sum_t hessian_t / noise_t^2``; zero before the first estimate
    evidence
        the `CurvatureEvidence` of the `flat_moment` against the pairs drawn after it
        (`pair_regression`, out of sample), whose `CurvatureEvidence.share` sets the flat
        moment's share of the memory
    """

    total: Array
    evidence: CurvatureEvidence

    @classmethod
    def empty(cls, action_dim: int) -> PairCurvature:
        """No estimate yet, for D = ``action_dim``."""
        return cls(np.zeros((action_dim, action_dim)), CurvatureEvidence(FLAT_EVIDENCE_RATE))

    def observe(self, pair_sums: Array, steps: Array, metric: Array, covariance: Array) -> None:
        """One iteration's pairs (as `curvature_estimate` takes them): first the evidence on the
        flat moment as it stood, then their estimate added."""
        previous = self.flat_moment()
        if previous is not None:
            self.evidence.observe(pair_regression(pair_sums, steps, metric, previous))
        estimate = curvature_estimate(pair_sums, steps, metric, covariance)
        if estimate is not None:
            self.total = self.total + estimate.hessian / estimate.noise**2

    def flat_moment(self) -> Array | None:
        """(D, D) positive semi-definite, trace 1: ``sum_i g_i v_i v_i^T / sum_i g_i`` over the
        eigenvectors v_i of `total` with eigenvalues lambda_i, ``g_i = max(mean / lambda_i - 1,
        0)`` (lambda_i below ``mean / FLAT_RATIO_CAP`` counted as that), ``mean`` the eigenvalues'
        mean: the directions flatter than average, the flatter the wider. None before an estimate,
        or when no direction is flatter than average or the mean is not positive."""
        eigenvalues, vectors = np.linalg.eigh(self.total)
        return flat_moment_along(eigenvalues, vectors, float(eigenvalues.mean()))

    STATE_KEY: ClassVar[str] = "pair_curvature"
    """The key of `state` in a search's checkpoint."""

    def state(self) -> dict[str, Any]:
        """The summed estimates and the evidence, for a checkpoint."""
        return {"total": self.total, **self.evidence.state()}

    def restore(self, state: StateReader) -> None:
        """Read back what `state` wrote; ``ValueError`` naming what is damaged."""
        d = self.total.shape[0]
        self.total = state.array("total", (d, d))
        self.evidence.restore(state)
