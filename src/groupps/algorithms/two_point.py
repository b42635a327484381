"""Two-point step-size adaptation (TPA) for the latent-space search: sigma grown when a rollout one
step further along the mean's last shift ranks better than one a step back, shrunk otherwise.

Hansen, "CMA-ES with two-point step-size adaptation" (INRIA RR-6527, 2008), in the form pycma uses
by default for 300 or more parameters (``cma.sigma_adaptation.CMAAdaptSigmaTPA``; its peers of this
library run with it on every task of that size). Two of the H controllers are the pair
``M +- sigma l u``, u the mean's last shift scaled to Mahalanobis length 1 in the search covariance
and l a draw of ``|N(0, I_n)|``, so that the pair looks like any other draw. With their ranks among
the H returns,

    z = (#{better than M - sigma l u} - #{better than M + sigma l u}) / (H - 1)    in [-1, 1]
    s <- (1 - c) s + c sign(z) |z|^(1/2)
    sigma <- sigma exp(s / d),   c = 0.3,   d = 0.7 + 2 ln n + 2 ln max(1, H - n)

(pycma's constants). Unlike CSA, whose path needs about n / mu_eff iterations to tell a consistent
direction from noise, TPA reads the sign from one comparison an iteration; where the search moves
along a few of many directions (a valley in a large space), CSA barely moves sigma and TPA does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groupps.checks import check_integer
from groupps.state import StateReader

Array = NDArray[np.float64]

AVERAGING = 0.3
"""c, the rate of the smoothed rank difference s (pycma's ``sp.c``)."""
RANK_EXPONENT = 0.5
"""The exponent on |z| (pycma's ``z_exponent``): small rank differences count more than linearly."""


def rank_difference(returns: Array, plus: int, minus: int) -> float:
    """z in [-1, 1]: how many of the H returns (H,) beat the return of rollout ``minus`` (the pair's
    point a step back), less how many beat rollout ``plus`` (a step further along the last shift),
    over H - 1. Positive when going further along the shift is better."""
    r = np.asarray(returns, dtype=np.float64)
    return float(np.sum(r > r[minus]) - np.sum(r > r[plus])) / (r.size - 1)


def find_pair(steps: Array, direction: Array) -> tuple[int, int] | None:
    """The rows (plus, minus) of the steps (H, D, p) around the mean that drew them that are the
    two-point pair along ``direction`` (D, p): one positively colinear with it and its mirror image,
    to rounding; None when the told steps hold no such pair (controllers `ask` did not give)."""
    flat = steps.reshape(len(steps), -1)
    u = direction.ravel() / np.linalg.norm(direction)
    norms = np.linalg.norm(flat, axis=1)
    cosine = (flat @ u) / np.where(norms > 0, norms, np.inf)
    plus, minus = np.flatnonzero(cosine > 1 - 1e-9), np.flatnonzero(cosine < -1 + 1e-9)
    if plus.size != 1 or minus.size != 1:
        return None
    i, j = int(plus[0]), int(minus[0])
    return (i, j) if np.linalg.norm(flat[i] + flat[j]) <= 1e-9 * norms[i] else None


@dataclass
class TwoPointStepSize:
    """The state of TPA for ``dimension`` (n) parameters and ``population_size`` (H) rollouts an
    iteration.

    Attributes
    ----------
    dimension : n
    population_size : H
    shape : (D, p), the shape of a controller
    sigma
        the current global scale (1 at the start)
    smoothed
        s, the smoothed rank difference, in [-1, 1]
    direction
        (D, p) the mean's last shift, along which the next pair is placed; zero until the first
        update
    """

    dimension: int
    population_size: int
    shape: tuple[int, int]
    sigma: float = 1.0
    smoothed: float = 0.0
    direction: Array = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        check_integer("dimension", self.dimension)
        check_integer("population_size", self.population_size)
        if self.direction.size == 0:
            self.direction = np.zeros(self.shape)

    @property
    def damping(self) -> float:
        """d = 0.7 + 2 ln n + 2 ln max(1, H - n) (pycma's)."""
        n, h = self.dimension, self.population_size
        return float(0.7 + 2 * np.log(n) + 2 * np.log(max(1, h - n)))

    def pair_step(self, covariance: Array, length: float) -> Array | None:
        """The pair's step from the mean at unit sigma, ``l u`` (D, p), for the search covariance of
        a controller column (D, D) and a length l; None before the first shift."""
        if not np.any(self.direction):
            return None
        values, vectors = np.linalg.eigh(covariance)
        whitened = (vectors / np.sqrt(values)).T @ self.direction
        return length * self.direction / np.linalg.norm(whitened)

    def update(self, z: float | None, shift: Array) -> float:
        """Take an iteration's rank difference z (None: the pair was not told, sigma stays) and the
        mean's shift (D, p), the next pair's direction; returns the new sigma."""
        if z is not None:
            c = AVERAGING
            self.smoothed = (1 - c) * self.smoothed + c * float(np.sign(z)) * abs(z) ** RANK_EXPONENT
            self.sigma *= float(np.exp(self.smoothed / self.damping))
        self.direction = np.array(shift, dtype=np.float64)
        return self.sigma

    def state(self) -> dict[str, Any]:
        return {"sigma": self.sigma, "smoothed": self.smoothed, "direction": self.direction}

    def restore(self, state: StateReader) -> None:
        """Set sigma, s and the direction from ``state`` (as `state` writes it), checked."""
        self.sigma = state.number("sigma", positive=True)
        smoothed = state.number("smoothed")
        if not -1.0 <= smoothed <= 1.0:
            raise state.error("smoothed", f"must be in [-1, 1], got {smoothed}")
        self.smoothed = smoothed
        self.direction = state.array("direction", self.shape)
