"""Cumulative step-size adaptation (CSA) for the latent-space search: a global scale sigma on the
exploration, grown when successive mean shifts point the same way and shrunk when they cancel.

Hansen & Ostermeier, "Completely derandomized self-adaptation in evolution strategies" (Evolutionary
Computation, 2001), in the form of Hansen's tutorial ("The CMA Evolution Strategy: A Tutorial", 2016,
Eqs. 43 and 44): with n the number of controller parameters, mu_eff the variance-effective number of
kept rollouts and y the mean shift whitened by the search covariance that drew the rollouts,

    p <- (1 - c) p + sqrt(c (2 - c) mu_eff) y
    sigma <- sigma exp((c / d) (|p| / E|N(0, I_n)| - 1))

Under random selection y ~ N(0, I / mu_eff), so |p| stays near E|N(0, I)| and sigma does not move;
on a slope the shifts line up and sigma grows, near an optimum they cancel and it shrinks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.checks import check_integer
from groupps.state import StateReader

Array = NDArray[np.float64]


MAX_LOG_CHANGE = 1.0
"""The largest change of log sigma in one update (pycma's ``max_delta_log_sigma``)."""


def effective_sample_size(weights: Array) -> float:
    """mu_eff = (sum w)^2 / sum w^2 of recombination weights (any positive scale)."""
    w = np.asarray(weights, dtype=np.float64)
    return float(w.sum() ** 2 / np.sum(w**2))


def asked_mirror_pairs(steps: Array) -> bool:
    """Whether the steps (H, ...) around the mean that drew them are in the order of a mirrored
    ``ask``: step ``i + ceil(H / 2)`` the mirror image of step i for every i < H // 2, to rounding
    (the pair cancels to 1e-9 of its length), and none of them zero."""
    flat = np.asarray(steps, dtype=np.float64).reshape(len(steps), -1)
    h, half = len(flat), (len(flat) + 1) // 2
    norms = np.linalg.norm(flat[: h - half], axis=1)
    mirrors = np.linalg.norm(flat[: h - half] + flat[half:], axis=1) <= 1e-9 * norms
    return bool(np.all(mirrors & (norms > 0)))


def mirrored_sample_size(steps: Array, weights: Array) -> float:
    """mu_eff of the mean's shift when some told steps are mirror images of others: the steps
    (H, ...) around the mean that drew them and the weights (H,) of the shift, 0 for rollouts not
    kept. Under random selection a pair of mirrors (s, -s) with weights w_a and w_b adds
    (w_a - w_b) s to the shift, so its variance is ``sum over pairs (w_a - w_b)^2 + sum over the
    unpaired w^2`` (times the steps' covariance) instead of ``sum w^2``, and CSA, which expects
    ``1 / mu_eff``, would otherwise see short paths and shrink sigma when nothing is selected.
    Returns ``(sum w)^2`` over that variance; with no mirrors, `effective_sample_size`. When
    the variance is 0 (every kept mirror's pair kept with the same weight) the shift is exactly 0
    whatever mu_eff is, and it returns `effective_sample_size`, so that CSA's constants stay
    finite."""
    flat = np.asarray(steps, dtype=np.float64).reshape(len(steps), -1)
    w = np.asarray(weights, dtype=np.float64)
    h, half = len(flat), (len(flat) + 1) // 2
    if asked_mirror_pairs(flat):  # the terms in the order of the search
        first, second = np.arange(h - half), np.arange(half, h)
        terms = [*((w[first] - w[second]) ** 2), *(w[h - half : half] ** 2)]
    else:
        terms = _searched_mirror_terms(flat, w, np.linalg.norm(flat, axis=1))
    variance = sum(terms, 0.0)
    return float(w.sum() ** 2 / variance) if variance > 0 else effective_sample_size(w)


def _searched_mirror_terms(flat: Array, w: Array, norms: Array) -> list[float]:
    """The variance terms of `mirrored_sample_size` for steps (H, n) in any order (reused or
    foreign ones): ``(w_a - w_b)^2`` for each pair, ``w^2`` for each unpaired step, in the order of
    each pair's first step. Candidates come from the cosine (one matrix product), each checked
    directly."""
    scale = np.outer(norms, norms)
    cosine = (flat @ flat.T) / np.where(scale > 0, scale, np.inf)
    unpaired, terms = set(range(len(flat))), []
    for a in range(len(flat)):
        if a not in unpaired:
            continue
        unpaired.discard(a)
        partner = next(
            (
                b
                for b in np.flatnonzero(cosine[a] < -1 + 1e-6)
                if b in unpaired and np.linalg.norm(flat[a] + flat[b]) <= 1e-9 * norms[a]
            ),
            None,
        )
        if partner is None:
            terms.append(w[a] ** 2)
        else:
            unpaired.discard(partner)
            terms.append((w[a] - w[partner]) ** 2)
    return terms


def whiten(shift: Array, w: Array, noise_variance: Array) -> Array:
    """C^-1/2 applied to every column of ``shift`` (D, p), for the covariance of a controller column
    ``C = W W^T + diag(noise_variance)``; W (D, K), noise_variance (D,). Returns (D, p)."""
    covariance = w @ w.T + np.diag(noise_variance)
    values, vectors = np.linalg.eigh(covariance)
    return (vectors / np.sqrt(values)) @ (vectors.T @ shift)


@dataclass
class CumulativeStepSize:
    """The state of CSA for ``dimension`` (n) parameters: the evolution path and sigma.

    Attributes
    ----------
    dimension : n
    sigma
        the current global scale (1 at the start)
    path
        (n,) the evolution path p
    """

    dimension: int
    sigma: float = 1.0
    path: Array = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        check_integer("dimension", self.dimension)
        if self.path.size == 0:
            self.path = np.zeros(self.dimension)

    @property
    def expected_norm(self) -> float:
        """E|N(0, I_n)|, by the usual approximation."""
        n = self.dimension
        return float(np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2)))

    def constants(self, mu_eff: float) -> tuple[float, float]:
        """(c, d): the path's learning rate and the damping (tutorial Eq. 55)."""
        n = self.dimension
        c = (mu_eff + 2) / (n + mu_eff + 5)
        d = 1 + 2 * max(0.0, np.sqrt((mu_eff - 1) / (n + 1)) - 1) + c
        return c, d

    def update(self, whitened_shift: Array, mu_eff: float) -> float:
        """Move the path by the whitened mean shift (any shape with n entries, in units of sigma) and
        return the new sigma."""
        y = np.asarray(whitened_shift, dtype=np.float64).ravel()
        if y.shape != (self.dimension,):
            raise ValueError(f"the shift must have {self.dimension} entries, got {y.size}")
        c, d = self.constants(mu_eff)
        self.path = (1 - c) * self.path + np.sqrt(c * (2 - c) * mu_eff) * y
        log_change = float((c / d) * (np.linalg.norm(self.path) / self.expected_norm - 1))
        # at most a factor e per update, as pycma clips it (CMAAdaptSigmaCSA.max_delta_log_sigma):
        # a shift far outside the search distribution (told controllers it did not draw) would
        # otherwise overflow sigma
        self.sigma *= float(np.exp(min(log_change, MAX_LOG_CHANGE)))
        return self.sigma

    def state(self) -> dict[str, Any]:
        return {"sigma": self.sigma, "path": self.path}

    def restore(self, state: StateReader) -> None:
        """Set sigma and the path from ``state`` (as `state` writes it), checked."""
        self.sigma = state.number("sigma", positive=True)
        self.path = state.array("path", (self.dimension,))
