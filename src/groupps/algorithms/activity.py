"""Which factors of W are in use: the activity rule of the ARD precisions.

The ARD prior gives the weights of factor k in group m the standard deviation
``scale[m, k] = E[alpha_mk] ** -0.5``. Factor k is *active* in group m when
``scale[m, k] >= threshold * scale.max()``; the effective latent dimension is the number of factors
active in at least one group.

Why the default threshold is 0.3: a factor whose posterior mean weights are exactly zero in a group
does not reach scale 0, because E[alpha] also sees the posterior variance of W. On the bimanual runs
of the default profile such factors sit at 0.12 to 0.18 of the largest scale, so a threshold must be
well above that to call them off; at 0.3, factors with weights under about a quarter of the strongest
factor's are called off too. (With the rotation step, pruned factors sit at about 0.01.)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_THRESHOLD = 0.3


def factor_activity(alpha: ArrayLike, threshold: float = DEFAULT_THRESHOLD) -> NDArray[np.bool_]:
    """Which factors are active in which groups, shape (G, K), from E[alpha] (G, K)."""
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim != 2 or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"alpha must be a (G, K) array of finite positive values, got shape {a.shape}")
    if not 0 < threshold <= 1:
        raise ValueError(f"threshold must be in (0, 1], got {threshold}")
    scale = a**-0.5
    return scale >= threshold * scale.max()


def effective_latent_dim(alpha: ArrayLike, threshold: float = DEFAULT_THRESHOLD) -> int:
    """The number of factors active in at least one group."""
    return int(factor_activity(alpha, threshold).any(axis=0).sum())
