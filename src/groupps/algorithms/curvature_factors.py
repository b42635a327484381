"""The cost's curvature over the joints as a few factors, fitted to the mirrored pairs' sums: the
valley's flat directions from as many pairs as the factors have numbers.

On a cost that sums a quadratic in the actions over the steps, ``f(K) = 1/2 sum_t (K phi_t)^T A
(K phi_t) + (linear in K)``, a mirrored pair ``M +- y`` gives ``f(M + y) + f(M - y) = 2 f(M) +
tr(A y C y^T)`` exactly, ``C = sum_t phi_t phi_t^T`` the features' metric, whatever the
gradient. `PairCurvature` reads A from the sums' covariance with ``y C y^T``: an estimate of all
D (D + 1) / 2 entries, whose flattest directions need many more pairs than there are entries
before they settle. Where
the cost is a valley, A is a constant curvature less a few directions: ``A = a I - U U^T``, U
(D, r) with ``r << D``, the same shape as GrouPS's exploration ``W W^T + diag(1/tau)`` turned
over. Fitted in that form, the sums pin U down once they outnumber its D r numbers (matrix
sensing: a phase transition, not a slow average), and the flat moment lies along span(U).

`fit_curvature_factors` fits ``sums_j = c_t(j) + a tr(Y_j Y_j^T) - |Y_j^T U|^2`` (``Y_j = y_j L``,
``L L^T = C``) by least squares, with an intercept ``c_t = 2 f(M_t)`` for every iteration and a
shared a, both profiled out, over U by L-BFGS. `FactorCurvature` keeps the pairs of the last
`WINDOW` iterations, refits from its last U every iteration (from a fixed random start the first
time, so that a resumed search repeats itself exactly), in units of the constant curvature the
sums show without U (so that the search is the same in any units of the controllers), and offers
the flat moment
along span(U) with the share the next iteration's pairs earn it, as `PairCurvature` does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from groupps.algorithms.pair_curvature import FLAT_EVIDENCE_RATE, MINIMUM_PAIRS, flat_moment_along
from groupps.algorithms.progress_path import CurvatureEvidence, pair_regression
from groupps.state import StateReader

Array = NDArray[np.float64]

WINDOW = 60
"""The iterations whose pairs the fit sees: at 15 pairs an iteration, 900 sums, as many as the
D r = 864 numbers of six factors over 144 joints. Set once, not tuned."""
MAX_ITERATIONS = 30
"""L-BFGS iterations per refit. From the last iteration's U a refit needs few once U is pinned
down; before that the fit has fewer sums than numbers and each refit is a guess. (At 100 the
first seed of `valley-72` and `valley-144` ends within 0.01 of its value at 30, in a fifth more
time.)"""
NEGLIGIBLE = 1e-3
"""U's largest squared singular value below this fraction of a: the factors flatten no direction,
and `FactorCurvature.flat_moment` offers none (probe: the search on a bowl is then the same in
any units of the controllers to 4e-15, against 0.09 without it)."""
TOLERANCE = 1e-10
"""L-BFGS stops when an iteration lowers the loss (1 at U = 0) by less than this, or the gradient
is this small."""
START_SCALE = 0.3
"""The first fit starts from U with N(0, START_SCALE^2 / D) entries, in the units in which the fit
runs: those of the constant curvature that the sums show without U (a of order one)."""


def factor_squares(steps: Array, form: str) -> Callable[[Array], tuple[Array, Callable[[Array], Array]]]:
    """``|Y_j^T U|^2`` for the steps (n, D, p) as a function of U (D, r): it gives the squares (n,)
    and the gradient in U of ``2 sum_j e_j |Y_j^T U|^2`` as a function of e (n,), giving (D, r).

    ``form``: ``"rows"`` through the n p columns of the steps (n p D r a call), ``"gram"`` through
    the steps' Gram matrices ``Y_j Y_j^T`` as ``<Y_j Y_j^T, U U^T>`` (n D^2 a call, after n D^2 p
    to form them once); the same numbers either way."""
    n, d, p = steps.shape
    if form == "gram":
        grams = (steps @ steps.transpose(0, 2, 1)).reshape(n, d * d)

        def through_grams(u: Array) -> tuple[Array, Callable[[Array], Array]]:
            return grams @ (u @ u.T).ravel(), lambda error: 4.0 * (error @ grams).reshape(d, d) @ u

        return through_grams
    if form == "rows":
        rows = steps.transpose(0, 2, 1).reshape(n * p, d)  # row (j, i): column i of Y_j

        def through_rows(u: Array) -> tuple[Array, Callable[[Array], Array]]:
            projected = rows @ u  # (n p, r), once for the squares and their gradient
            squares = (projected**2).reshape(n, -1).sum(axis=1)
            return squares, lambda error: 4.0 * rows.T @ (np.repeat(error, p)[:, None] * projected)

        return through_rows
    raise ValueError(f"form must be 'rows' or 'gram', got {form!r}")


def curvature_factor_loss(
    steps: Array, sums: Array, iteration: NDArray[np.intp], *, form: str = "rows"
) -> Callable[[Array], tuple[float, Array, float]]:
    """The least squares of the factor model of the pairs' sums, as a function of U.

    Parameters
    ----------
    steps
        (n, D, p) the pairs' steps in the features' metric, ``Y_j = y_j L``
    sums
        (n,) their sums of the cost
    iteration
        (n,) labels 0..m-1 of the iteration each pair is from (its intercept)
    form
        how ``|Y_j^T U|^2`` is computed (`factor_squares`)

    Returns
    -------
    A function of U (D, r) that gives ``(loss, gradient, a)``: the residual sum of squares of
    ``sums_j = c_t(j) + a tr(Y_j Y_j^T) - |Y_j^T U|^2`` at the best intercepts and a, divided by
    its value at U = 0 (0 when the sums are explained without U), its gradient (D, r), and that a.
    """
    squares_at = factor_squares(steps, form)
    counts = np.bincount(iteration).astype(np.float64)

    def centred(values: Array) -> Array:  # less the mean over the rows of the same iteration
        return values - (np.bincount(iteration, values) / counts)[iteration]

    trace = centred(np.einsum("jdp,jdp->j", steps, steps))
    trace_norm = float(trace @ trace)

    def residuals(values: Array) -> tuple[Array, float]:
        values = centred(values)
        slope = float(trace @ values) / trace_norm
        return values - slope * trace, slope

    baseline, _ = residuals(sums)
    base = float(baseline @ baseline)

    def loss(u: Array) -> tuple[float, Array, float]:
        squares, gradient_of = squares_at(u)
        error, slope = residuals(sums + squares)
        if not base > 0.0:
            return 0.0, np.zeros_like(u), slope
        return float(error @ error) / base, gradient_of(error) / base, slope

    return loss


def fit_curvature_factors(
    steps: Array, sums: Array, iteration: NDArray[np.intp], start: Array
) -> tuple[Array, float, float]:
    """U, a and the relative loss of `curvature_factor_loss`, fitted by L-BFGS from ``start`` (D, r).

    Shapes as for `curvature_factor_loss`, in whichever form costs less a call (``"gram"`` while
    ``D <= 0.75 p r``). The fit is invariant to U's rotations (only ``U U^T``
    enters), so U is unique only up to one; ``U U^T`` is the curvature's low-rank part."""
    d, r = start.shape
    p = steps.shape[2]
    # A call costs about D^2 in the Gram form and p D r in the rows' (n = 900, p = 11, r = 6, one
    # thread: even at D = 50, the Gram form 7 times faster at D = 12, twice as slow at D = 72).
    form = "gram" if d <= 0.75 * p * r else "rows"
    loss = curvature_factor_loss(steps, sums, iteration, form=form)

    def objective(flat: Array) -> tuple[float, Array]:
        value, gradient, _ = loss(flat.reshape(d, r))
        return value, gradient.ravel()

    result = minimize(
        objective,
        start.ravel(),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": MAX_ITERATIONS, "ftol": TOLERANCE, "gtol": TOLERANCE},
    )
    u = result.x.reshape(d, r)
    value, _, slope = loss(u)
    return u, slope, value


@dataclass
class FactorCurvature:
    """The pairs of the last `WINDOW` iterations, the factors fitted to them and the evidence that
    their flat moment is flatter on the next iteration's pairs.

    Attributes
    ----------
    rank
        r, the number of factors
    steps, sums, iteration
        (n, D, p), (n,) and (n,): the remembered pairs' steps in the features' metric and their
        sums, both divided by the iteration's mean ``tr(Y_j Y_j^T)`` so that iterations at any
        scale weigh alike, and the count of the iteration each is from
    u
        (D, r) the fitted U, or None before the first fit
    constant
        the fitted a (in the units of the scaled sums)
    count
        the iterations with pairs so far
    evidence
        the `CurvatureEvidence` of the `flat_moment` against the pairs drawn after it, whose
        `CurvatureEvidence.share` sets the flat moment's share of the memory
    """

    rank: int
    steps: Array
    sums: Array = field(default_factory=lambda: np.zeros(0))
    iteration: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    u: Array | None = None
    constant: float = 0.0
    count: int = 0
    evidence: CurvatureEvidence = field(default_factory=lambda: CurvatureEvidence(FLAT_EVIDENCE_RATE))

    @classmethod
    def empty(cls, rank: int, action_dim: int, n_features: int) -> FactorCurvature:
        """No pairs yet, r = ``rank`` factors over D = ``action_dim`` joints and p = ``n_features``."""
        return cls(rank, np.zeros((0, action_dim, n_features)))

    def observe(self, pair_sums: Array, steps: Array, metric: Array) -> None:
        """One iteration's pairs: ``pair_sums`` (J,) of the cost, their steps (J, D, p) as drawn
        (at the search's scale) and the features' metric C (p, p). First the evidence on the flat
        moment as it stood, then the pairs remembered and the factors refitted."""
        previous = self.flat_moment()
        if previous is not None:
            self.evidence.observe(pair_regression(pair_sums, steps, metric, previous))
        if pair_sums.shape[0] < MINIMUM_PAIRS:
            return
        in_metric = steps @ np.linalg.cholesky(metric)
        scale = float(np.mean(np.einsum("jdp,jdp->j", in_metric, in_metric)))
        self.count += 1
        kept = self.iteration > self.count - WINDOW
        self.steps = np.concatenate([self.steps[kept], in_metric / np.sqrt(scale)])
        self.sums = np.concatenate([self.sums[kept], pair_sums / scale])
        self.iteration = np.concatenate([self.iteration[kept], np.full(pair_sums.shape[0], self.count)])
        labels = np.unique(self.iteration, return_inverse=True)[1]
        unit = abs(
            curvature_factor_loss(self.steps, self.sums, labels)(np.zeros((self.steps.shape[1], 1)))[2]
        )
        if not (np.isfinite(unit) and unit > 0.0):
            return
        # Fitted in units of the constant curvature the sums show without U, so that the fit, its
        # start and its tolerances are the same in any units of the controllers.
        if self.u is None:
            d = self.steps.shape[1]
            start = np.random.default_rng(0).standard_normal((d, self.rank)) * START_SCALE / np.sqrt(d)
        else:
            start = self.u / np.sqrt(unit)
        u, constant, _ = fit_curvature_factors(self.steps, self.sums / unit, labels, start)
        self.u, self.constant = u * np.sqrt(unit), constant * unit

    def flat_moment(self) -> Array | None:
        """(D, D) positive semi-definite, trace 1: ``sum_i g_i v_i v_i^T / sum_i g_i`` over the
        directions v_i of span(U), whose curvature is ``lambda_i = a - s_i^2`` (s_i U's singular
        values), ``g_i = max(mean / lambda_i - 1, 0)`` (lambda_i below ``mean / FLAT_RATIO_CAP``
        counted as that), ``mean`` the curvature's mean over the D directions
        (`flat_moment_along`, as `PairCurvature.flat_moment` with the estimate ``a I - U U^T``).
        None before a fit, or when the mean is not positive or U is zero."""
        if self.u is None:
            return None
        # Where no direction is flatter (a bowl) U = 0 is the fit's optimum and the U it stops at
        # is set by rounding; its directions carry nothing.
        if np.linalg.norm(self.u, 2) ** 2 < NEGLIGIBLE * abs(self.constant):
            return None
        basis, triangle = np.linalg.qr(self.u)
        squares, rotation = np.linalg.eigh(triangle @ triangle.T)
        mean = self.constant - float(squares.sum()) / self.u.shape[0]
        return flat_moment_along(self.constant - squares, basis @ rotation, mean)

    STATE_KEY: ClassVar[str] = "factor_curvature"
    """The key of `state` in a search's checkpoint."""

    def state(self) -> dict[str, Any]:
        """The remembered pairs, the factors and the evidence, for a checkpoint."""
        return {
            "steps": self.steps,
            "sums": self.sums,
            "iteration": self.iteration,
            "u": self.u,
            "constant": self.constant,
            "count": self.count,
            **self.evidence.state(),
        }

    def restore(self, state: StateReader) -> None:
        """Read back what `state` wrote; ``ValueError`` naming what is damaged."""
        _, d, p = self.steps.shape
        self.count = state.integer("count", minimum=0)
        self.steps = state.array("steps", (None, d, p))
        n = self.steps.shape[0]
        self.sums = state.array("sums", (n,))
        self.iteration = state.array(
            "iteration", (n,), kind="i", minimum=self.count - WINDOW + 1, maximum=self.count
        ).astype(np.intp)
        self.u = None if state.is_none("u") else state.array("u", (d, self.rank))
        self.constant = state.number("constant")
        self.evidence.restore(state)
