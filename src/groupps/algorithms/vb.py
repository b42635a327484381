"""Weighted group factor analysis by Variational Bayes: the math of GrouPS as pure functions.

The model (derived in ``docs/model.md``), for rollout h, step t and
group m of the action dimensions::

    a_ht^(m) = W^(m) z_ht + M^(m) phi_ht + eps,   eps ~ N(0, (s_ht / tau_m) I),  s_ht = phi_ht . phi_ht
    z_ht ~ N(0, s_ht I),   W^(m)_dk ~ N(0, 1 / alpha_mk),   alpha_mk ~ Gamma(a_alpha, b_alpha)
    tau_m ~ Gamma(a_tau, b_tau),   row j of M ~ N(row j of M_prior, sigma2 I)

Every likelihood term of rollout h (and the prior of its latent z_h) is multiplied by its weight
omega_h. The mean-field posterior is q(M) q(W) q(Z) q(alpha) q(tau); each ``update_*`` function
returns the coordinate-wise optimum of `elbo` for its factor, the others held fixed.

Gamma distributions are in the (shape, rate) parameterisation throughout.

Shapes: N rollouts, T steps, D action dimensions, p features, K latent dimensions, G groups.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field, replace
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import digamma, gammaln

from groupps.algorithms import vb_kernel
from groupps.checks import check_integer, check_positive
from groupps.features import check_features
from groupps.grouping import Grouping, as_grouping

Array = NDArray[np.float64]


class ConvergenceWarning(UserWarning):
    """A VB fit stopped at its sweep limit before the ELBO converged."""


class Hyperparameters(TypedDict):
    """The prior's scalars (see `Priors`)."""

    sigma2: float
    a_alpha: float
    b_alpha: float
    a_tau: float
    b_tau: float


PAPER_PRIORS = Hyperparameters(sigma2=100.0, a_alpha=1.0, b_alpha=1.0, a_tau=1000.0, b_tau=1000.0)
"""The paper's hyperparameters (GrouPS's ``paper`` profile). The ``default`` profile and
`fit_group_factor_analysis` set their own, each in one place."""


@dataclass(frozen=True)
class Priors:
    """Fixed hyperparameters of the model.

    Attributes
    ----------
    m_prior
        (D, p) mean of the prior on M (GrouPS: the previous policy's M)
    sigma2
        variance of the prior on every entry of M
    a_alpha, b_alpha
        shape and rate of the Gamma prior on each alpha_mk
    a_tau, b_tau
        shape and rate of the Gamma prior on each tau_m
    ard_rank
        None for the Gamma ARD; r for the log-linear ARD of the paper's Eq. 11,
        log alpha = U V^T + offsets with U (G, r) and V (K, r) point estimates (`LowRankARD`)
    ard_strength
        lambda of the Gaussian prior N(0, 1/lambda) on U's and V's entries
    """

    m_prior: Array
    _: KW_ONLY
    sigma2: float
    a_alpha: float
    b_alpha: float
    a_tau: float
    b_tau: float
    ard_rank: int | None = None
    ard_strength: float = 0.1

    def __post_init__(self) -> None:
        for name in ("sigma2", "a_alpha", "b_alpha", "a_tau", "b_tau", "ard_strength"):
            check_positive(name, getattr(self, name))
        if self.ard_rank is not None and (int(self.ard_rank) != self.ard_rank or self.ard_rank < 1):
            raise ValueError(f"ard_rank must be None or an integer >= 1, got {self.ard_rank}")


def _finite_3d(values: ArrayLike, name: str, shape: str) -> Array:
    """``values`` as a float array of three dimensions (``shape`` names them), all finite;
    ``ValueError`` naming ``name`` otherwise."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 3:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contain non-finite values")
    return array


def _checked_controllers(
    controllers: ArrayLike,
    features: ArrayLike,
    weights: ArrayLike,
    groups: Grouping | Sequence[Sequence[int]],
) -> tuple[Array, Array, Grouping, Array]:
    """The arguments of `GFAData.from_controllers`, checked: controllers (N, D, p) finite, features
    (T, p) or (N, T, p), the grouping of the D dimensions and the weights (N,)."""
    k = _finite_3d(controllers, "controllers", "(N, D, p)")
    n, d, p = k.shape
    phi = check_features(features, p, n)
    grouping = as_grouping(groups)
    grouping.check_action_dim(d)
    return k, phi, grouping, _check_weights(weights, n)


def _check_weights(weights: ArrayLike, n: int) -> Array:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n,):
        raise ValueError(f"weights must have shape ({n},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise ValueError("weights must be finite, non-negative and not all zero")
    return w


@dataclass(frozen=True)
class GFAData:
    """Weighted observations and the statistics every update reuses.

    Build it with `GFAData.build`.

    Attributes
    ----------
    actions
        (N, T, D)
    features
        (N, T, p) (a broadcast view when the features are shared by all rollouts)
    weights
        (N,) omega_h
    grouping
        the partition of the D action dimensions
    step_weight
        (N, T) omega_h / s_ht
    weighted_steps
        T * sum_h omega_h, the weighted count of time steps
    feature_gram
        (p, p) sum_h omega_h sum_t phi_ht phi_ht^T / s_ht
    gram_eigenvalues
        (p,)
    gram_eigenvectors
        (p, p) of feature_gram: every group's q(M)
        precision I / sigma2 + tau_m feature_gram shares these eigenvectors
    log_2pi_s
        sum_h omega_h sum_t log(2 pi s_ht)
    flat_actions
        (N T, D)
    flat_features
        (N T, p)
    flat_step_weight
        (N T,): rollouts and steps
        flattened into one axis, so that the sums over them are matrix products
    group_order
        (D,) the action dimensions sorted by group
    group_starts
        (G,) where each group
        begins in that order (for `group_sum`)
    virtual_steps
        (p, p) the features of the virtual steps of data built by
        `from_controllers` (its controllers' actions are ``virtual_steps @ K_h^T``), else None
    """

    actions: Array
    features: Array
    weights: Array
    grouping: Grouping
    step_weight: Array
    weighted_steps: float
    feature_gram: Array
    gram_eigenvalues: Array
    gram_eigenvectors: Array
    log_2pi_s: float
    flat_actions: Array
    flat_features: Array
    flat_step_weight: Array
    group_order: NDArray[np.intp]
    group_starts: NDArray[np.intp]
    virtual_steps: Array | None = None

    @classmethod
    def build(
        cls,
        actions: ArrayLike,
        features: ArrayLike,
        weights: ArrayLike,
        groups: Grouping | Sequence[Sequence[int]],
    ) -> GFAData:
        """Validate and precompute.

        Parameters
        ----------
        actions
            (N, T, D)
        features
            (T, p) shared by all rollouts, or (N, T, p)
        weights
            (N,) non-negative, finite, not all zero
        groups
            a [`Grouping`][groupps.grouping.Grouping] or lists of action indices
        """
        a = _finite_3d(actions, "actions", "(N, T, D)")
        n, t, d = a.shape
        grouping = as_grouping(groups)
        grouping.check_action_dim(d)
        phi = np.asarray(features)
        if phi.ndim not in (2, 3):
            raise ValueError(f"features must have shape (T, p) or (N, T, p), got {phi.shape}")
        phi = check_features(phi, phi.shape[-1], n)
        if phi.shape[-2] != t:
            raise ValueError(f"features have {phi.shape[-2]} steps, actions have {t}")
        phi = np.broadcast_to(phi, (n, t, phi.shape[-1]))
        w = _check_weights(weights, n)
        s = np.einsum("ntp,ntp->nt", phi, phi)
        return cls._assemble(
            a,
            phi,
            w,
            grouping,
            step_weight=w[:, None] / s,
            weighted_steps=float(t * w.sum()),
            log_2pi_s=float(np.sum(w[:, None] * np.log(2 * np.pi * s))),
        )

    @classmethod
    def from_controllers(
        cls,
        controllers: ArrayLike,
        features: ArrayLike,
        weights: ArrayLike,
        groups: Grouping | Sequence[Sequence[int]],
    ) -> GFAData:
        """The data of rollouts that ran linear controllers, at a cost independent of the number of
        steps: the fit in controller space.

        With features shared by all rollouts (time features), it is equivalent, for every update and
        for the ELBO, to ``build`` with the actions ``a_ht = K_h phi_t``: each sum over steps in them
        is a sum of products of linear functions of phi_t weighted by 1/s_t, that is a bilinear form
        in C = sum_t phi_t phi_t^T / s_t. Writing C = L L^T, the T steps are replaced by p virtual
        steps with features the columns of L, actions K_h L and weight omega_h; only the step count
        (in ``weighted_steps``) and sum_t log(2 pi s_t) still come from the real steps. The
        posterior's ``z_mean`` then has one row per virtual step.

        With features of each rollout's own states (N, T, p), every rollout has its own C_h, and
        ``build`` on the actions weighs rollout h's controller in the metric C_h: its M is a
        matrix-weighted average of the K_h, which leaves their span where the C_h are
        ill-conditioned and differ. Here every controller is weighed in the same metric instead,
        the weighted mean C = sum_h omega_h C_h / sum_h omega_h of the directions the kept rollouts
        excited, as if each had seen the average features; M is then, in every eigendirection of C,
        a convex combination of the previous M and the weighted mean of the K_h (less the latent
        part). See ``docs/model.md``.

        Parameters
        ----------
        controllers
            (N, D, p)
        features
            (T, p) shared by all rollouts, or (N, T, p) per rollout
        weights
            (N,)
        groups
            as for `build`
        """
        # over 60 lines for its docstring, which derives the virtual steps; the body is 25
        k, phi, grouping, w = _checked_controllers(controllers, features, weights, groups)
        n, _, p = k.shape
        s = np.einsum("...tp,...tp->...t", phi, phi)
        if phi.ndim == 2:
            gram = (phi / s[:, None]).T @ phi
            log_2pi_s = float(w.sum() * np.sum(np.log(2 * np.pi * s)))
        else:
            gram = np.einsum("n,ntp,ntq->pq", w / w.sum(), phi / s[..., None], phi)
            log_2pi_s = float(np.sum(w[:, None] * np.log(2 * np.pi * s)))
        eigenvalues, eigenvectors = np.linalg.eigh(gram)
        eigenvalues = np.clip(eigenvalues, 0.0, None)
        virtual = (eigenvectors * np.sqrt(eigenvalues)).T  # (p virtual steps, p)
        return cls._assemble(
            virtual @ k.transpose(0, 2, 1),
            np.broadcast_to(virtual, (n, p, p)),
            w,
            grouping,
            step_weight=np.broadcast_to(w[:, None], (n, p)),
            weighted_steps=float(phi.shape[-2] * w.sum()),
            log_2pi_s=log_2pi_s,
            gram_eigen=(w.sum() * eigenvalues, eigenvectors),  # the Gram matrix is sum(w) C
            virtual_steps=virtual,
        )

    def with_controllers(self, controllers: ArrayLike) -> GFAData:
        """The data of other controllers (N, D, p) of the same rollouts: what `from_controllers`
        gives for them with this data's features and weights, to the last bit, without computing
        the features' statistics again (the latent search fits the kept rollouts and then their
        steps around the fitted mean). Only for data built by `from_controllers`."""
        if self.virtual_steps is None:
            raise ValueError("only data built by GFAData.from_controllers takes other controllers")
        k = np.asarray(controllers, dtype=np.float64)
        n, p, _ = self.features.shape
        if k.shape != (n, self.actions.shape[2], p):
            raise ValueError(f"controllers must have shape {(n, self.actions.shape[2], p)}, got {k.shape}")
        actions = self.virtual_steps @ k.transpose(0, 2, 1)
        return replace(self, actions=actions, flat_actions=actions.reshape(n * p, -1))

    @classmethod
    def from_moment(
        cls,
        moment: ArrayLike,
        weighted_steps: float,
        log_2pi_s: float,
        groups: Grouping | Sequence[Sequence[int]],
        n_features: int,
    ) -> GFAData:
        """Data with no features, for a fit with M fixed at its prior mean: given only the second
        moment of the steps, ``moment = sum_r s_r a_r a_r^T`` (D, D) over the (virtual) steps r with
        step weights s_r (`step_moment`), their weighted count and sum of log(2 pi s).

        With the features zero, q(M) stays at its prior, and every update of q(Z), q(W), q(tau),
        q(alpha) and the ELBO is then a sum over steps of quadratic forms in a_r: it sees the steps
        only through ``moment``. The D virtual steps are its eigenvectors scaled by the square roots
        of its eigenvalues, with step weight 1, in one virtual rollout.
        """
        s = np.asarray(moment, dtype=np.float64)
        grouping = as_grouping(groups)
        d = grouping.action_dim
        if s.shape != (d, d) or not np.all(np.isfinite(s)) or not np.allclose(s, s.T):
            raise ValueError(f"moment must be a finite symmetric ({d}, {d}) matrix, got shape {s.shape}")
        check_positive("weighted_steps", weighted_steps)
        if not np.isfinite(log_2pi_s):
            raise ValueError(f"log_2pi_s must be finite, got {log_2pi_s}")
        check_integer("n_features", n_features)
        eigenvalues, eigenvectors = np.linalg.eigh(s)
        steps = (eigenvectors * np.sqrt(np.clip(eigenvalues, 0.0, None))).T  # (D virtual steps, D)
        return cls._assemble(
            steps[None],
            np.broadcast_to(np.zeros((d, int(n_features))), (1, d, int(n_features))),
            np.ones(1),
            grouping,
            step_weight=np.ones((1, d)),
            weighted_steps=float(weighted_steps),
            log_2pi_s=float(log_2pi_s),
        )

    @classmethod
    def _assemble(
        cls,
        actions: Array,
        phi: Array,
        weights: Array,
        grouping: Grouping,
        *,
        step_weight: Array,
        weighted_steps: float,
        log_2pi_s: float,
        gram_eigen: tuple[Array, Array] | None = None,
        virtual_steps: Array | None = None,
    ) -> GFAData:
        """``gram_eigen``: the feature Gram matrix's eigenvalues and eigenvectors, when known;
        ``virtual_steps``: see the attribute."""
        n, t, d = actions.shape
        flat_features = phi.reshape(n * t, -1)
        flat_step_weight = np.ascontiguousarray(step_weight).reshape(-1)
        if gram_eigen is None:
            feature_gram = (flat_features * flat_step_weight[:, None]).T @ flat_features
            eigenvalues, eigenvectors = np.linalg.eigh(feature_gram)
        else:
            eigenvalues, eigenvectors = gram_eigen
            feature_gram = (eigenvectors * eigenvalues) @ eigenvectors.T
        return cls(
            actions=actions,
            features=phi,
            weights=weights,
            grouping=grouping,
            step_weight=step_weight,
            weighted_steps=weighted_steps,
            feature_gram=feature_gram,
            gram_eigenvalues=np.clip(eigenvalues, 0.0, None),
            gram_eigenvectors=eigenvectors,
            log_2pi_s=log_2pi_s,
            flat_actions=actions.reshape(n * t, d),
            flat_features=flat_features,
            flat_step_weight=flat_step_weight,
            group_order=np.argsort(grouping.group_of, kind="stable"),
            group_starts=np.concatenate([[0], np.cumsum(grouping.sizes)[:-1]]).astype(np.intp),
            virtual_steps=virtual_steps,
        )

    def group_sum(self, x: Array) -> Array:
        """Sums of ``x`` (D, ...) over the action dimensions of every group, shape (G, ...)."""
        return np.add.reduceat(x[self.group_order], self.group_starts, axis=0)

    def step_moment(self) -> Array:
        """sum over rollouts h and steps t of omega_h / s_ht a_ht a_ht^T, shape (D, D): with the
        step count and ``log_2pi_s``, all that a fit with M at 0 sees of the data
        (`from_moment`)."""
        return (self.flat_actions * self.flat_step_weight[:, None]).T @ self.flat_actions


@dataclass(frozen=True)
class LowRankARD:
    """Point estimates of the log-linear ARD (the paper's Eq. 11, as in Klami et al.'s GFA)::

        log alpha_mk = (U V^T)_mk + group_offset_m + factor_offset_k

    Attributes
    ----------
    u
        (G, r)
    v
        (K, r)
    group_offset
        (G,)
    factor_offset
        (K,)
    """

    u: Array
    v: Array
    group_offset: Array
    factor_offset: Array

    @property
    def log_alpha(self) -> Array:
        """log alpha, shape (G, K)."""
        return self.u @ self.v.T + self.group_offset[:, None] + self.factor_offset

    def penalty(self, strength: float) -> float:
        """Minus the log prior of U and V (up to a constant): strength (|U|^2 + |V|^2) / 2."""
        return strength / 2.0 * float(np.sum(self.u**2) + np.sum(self.v**2))


@dataclass(frozen=True)
class GFAPosterior:
    """The variational posterior.

    Attributes
    ----------
    m_mean
        (D, p) means of the rows of M
    m_cov
        (G, p, p) covariance of a row of M in group m (shared by the group's rows)
    w_mean
        (D, K) means of the rows of W
    w_cov
        (G, K, K) covariance of a row of W in group m
    z_mean
        (N, T, K) means of the latent variables
    z_scale
        (K, K) S, with Cov[z_ht] = s_ht S
    alpha_shape
        (G,)
    alpha_rate
        (G, K) q(alpha_mk) = Gamma(shape_m, rate_mk)
    tau_shape
        (G,)
    tau_rate
        (G,) q(tau_m) = Gamma(shape_m, rate_m)
    elbo
        the evidence lower bound after each sweep of the fit that produced this posterior
    converged
        whether that fit stopped because the ELBO's rise fell to its tolerance
    ard
        with the log-linear ARD (``Priors.ard_rank``), its point estimates, which then define
        alpha in place of q(alpha)
    """

    m_mean: Array
    m_cov: Array
    w_mean: Array
    w_cov: Array
    z_mean: Array
    z_scale: Array
    alpha_shape: Array
    alpha_rate: Array
    tau_shape: Array
    tau_rate: Array
    elbo: tuple[float, ...] = field(default=())
    converged: bool = False
    ard: LowRankARD | None = None

    @property
    def alpha_mean(self) -> Array:
        """E[alpha], shape (G, K) (alpha itself with the log-linear ARD)."""
        if self.ard is not None:
            return np.exp(self.ard.log_alpha)
        return self.alpha_shape[:, None] / self.alpha_rate

    @property
    def tau_mean(self) -> Array:
        """E[tau], shape (G,)."""
        return self.tau_shape / self.tau_rate

    @property
    def sweeps(self) -> int:
        """The number of sweeps of the fit that produced this posterior."""
        return len(self.elbo)

    @property
    def latent_dim(self) -> int:
        """K."""
        return self.w_mean.shape[1]


def gamma_shapes(priors: Priors, data: GFAData) -> tuple[Array, Array]:
    """The shapes of q(alpha_m.) and q(tau_m), (G,) each: a_alpha + D_m / 2 and
    a_tau + D_m N_w / 2. They depend on the data and priors only, so every update keeps them."""
    sizes = data.grouping.sizes.astype(np.float64)
    return priors.a_alpha + sizes / 2.0, priors.a_tau + sizes * data.weighted_steps / 2.0


def _spd_inverse(precision: Array) -> Array:
    """Covariances from a stack of symmetric positive definite precisions, shape (..., n, n)."""
    chol = np.linalg.cholesky(precision)
    eye = np.broadcast_to(np.eye(precision.shape[-1]), precision.shape)
    chol_inv = np.linalg.solve(chol, eye)
    return np.swapaxes(chol_inv, -1, -2) @ chol_inv


def _logdet(cov: Array) -> Array:
    sign, logdet = np.linalg.slogdet(cov)
    if np.any(sign <= 0):
        raise np.linalg.LinAlgError("a covariance is not positive definite")
    return logdet


def _flat_z(post: GFAPosterior) -> Array:
    """E[z], rollouts and steps flattened, shape (N T, K)."""
    return post.z_mean.reshape(-1, post.latent_dim)


def _residual_of_mean(post: GFAPosterior, data: GFAData) -> Array:
    """a_ht - E[M] phi_ht, flattened, shape (N T, D)."""
    return data.flat_actions - data.flat_features @ post.m_mean.T


def latent_gram(post: GFAPosterior, data: GFAData) -> Array:
    """sum_h omega_h sum_t E[z_ht z_ht^T] / s_ht, shape (K, K)."""
    z = _flat_z(post)
    return (z * data.flat_step_weight[:, None]).T @ z + data.weighted_steps * post.z_scale


def _group_outer(w: Array, data: GFAData) -> Array:
    """E[W^(m)]^T E[W^(m)] for every group, shape (G, K, K), from w (D, K)."""
    return data.group_sum(w[:, :, None] * w[:, None, :])


def _expected_wtw(post: GFAPosterior, data: GFAData) -> Array:
    """E[W^(m)T W^(m)] for every group, shape (G, K, K)."""
    return _group_outer(post.w_mean, data) + data.grouping.sizes[:, None, None] * post.w_cov


def _expected_w_sq(post: GFAPosterior, data: GFAData) -> Array:
    """sum over group m's rows of E[W_jk^2], shape (G, K)."""
    return data.group_sum(post.w_mean**2) + data.grouping.sizes[:, None] * np.diagonal(post.w_cov, 0, 1, 2)


def initial_posterior(
    data: GFAData,
    m: ArrayLike,
    w: ArrayLike,
    tau: ArrayLike,
    alpha: ArrayLike,
    priors: Priors,
) -> GFAPosterior:
    """A posterior at a point: q(M), q(W) concentrated on ``m`` and ``w``, q(tau), q(alpha) with the
    given means, and q(Z) from its update.

    Parameters
    ----------
    m
        (D, p)
    w
        (D, K) (must not be all zero: W = 0 is a fixed point of the updates),
    tau
        (G,) positive
    alpha
        (G, K) positive
    """
    grouping = data.grouping
    d, p = data.actions.shape[2], data.features.shape[2]
    g = grouping.n_groups
    m = np.asarray(m, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64)
    alpha = np.asarray(alpha, dtype=np.float64)
    if m.shape != (d, p):
        raise ValueError(f"M must have shape ({d}, {p}), got {m.shape}")
    if w.ndim != 2 or w.shape[0] != d or w.shape[1] < 1:
        raise ValueError(f"W must have shape ({d}, K) with K >= 1, got {w.shape}")
    k = w.shape[1]
    if tau.shape != (g,) or not np.all(tau > 0):
        raise ValueError(f"tau must have shape ({g},) and be > 0, got {tau!r}")
    if alpha.shape != (g, k) or not np.all(alpha > 0):
        raise ValueError(f"alpha must have shape ({g}, {k}) and be > 0")
    alpha_shape, tau_shape = gamma_shapes(priors, data)
    n, t = data.actions.shape[:2]
    m, w = np.ascontiguousarray(m), np.ascontiguousarray(w)
    z_mean, z_scale, w_cov = np.empty((n * t, k)), np.empty((k, k)), np.zeros((g, k, k))
    # update_z's arithmetic, compiled (this runs at every GrouPS update)
    vb_kernel.initial_latents(_kernel_data(data), m, w, w_cov, tau, z_mean, z_scale)
    return GFAPosterior(
        m_mean=m,
        m_cov=np.zeros((g, p, p)),
        w_mean=w,
        w_cov=w_cov,
        z_mean=z_mean.reshape(n, t, k),
        z_scale=z_scale,
        alpha_shape=alpha_shape,
        alpha_rate=alpha_shape[:, None] / alpha,
        tau_shape=tau_shape,
        tau_rate=tau_shape / tau,
    )


def _kernel_data(data: GFAData) -> vb_kernel.Data:
    """The data as [`vb_kernel`][groupps.algorithms.vb_kernel] takes it (see its ``Data``): the
    feature basis is one rollout's features when all rollouts share them, else all R rows."""
    shared = data.features.strides[0] == 0  # a broadcast view: every rollout has the same features
    return vb_kernel.Data(
        actions=np.ascontiguousarray(data.flat_actions),
        basis=np.ascontiguousarray(data.features[0] if shared else data.flat_features),
        step_weight=np.ascontiguousarray(data.flat_step_weight),
        group_of=data.grouping.group_of.astype(np.int64),
        sizes=data.grouping.sizes.astype(np.float64),
        gram_vectors=np.ascontiguousarray(data.gram_eigenvectors),
        gram_values=data.gram_eigenvalues,
        weighted_steps=float(data.weighted_steps),
        log_2pi_s=float(data.log_2pi_s),
    )


def _kernel_prior(priors: Priors, data: GFAData) -> vb_kernel.Prior:
    """The priors as the kernel takes them, with the posterior shapes of alpha and tau: after the
    first sweep they are constants, and so are their digamma and gammaln."""
    shapes = np.stack(gamma_shapes(priors, data))
    return vb_kernel.Prior(
        m_prior=np.ascontiguousarray(priors.m_prior, dtype=np.float64),
        sigma2=float(priors.sigma2),
        a_alpha=float(priors.a_alpha),
        b_alpha=float(priors.b_alpha),
        a_tau=float(priors.a_tau),
        b_tau=float(priors.b_tau),
        shape_stats=np.stack([shapes, digamma(shapes), gammaln(shapes)], axis=1),
    )


def update_m(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """q(M): rows of group m ~ N(mu_j, Sigma_m) (paper Eqs. 16-18).

    Sigma_m^-1 = I / sigma2 + tau_m C with the same C for every group, so one eigendecomposition
    C = U diag(lambda) U^T (done once per data set) gives Sigma_m = U diag(1 / (1/sigma2 +
    tau_m lambda)) U^T, and every row's mean costs two products with U.
    """
    tau = post.tau_mean
    u, lam = data.gram_eigenvectors, data.gram_eigenvalues
    spectrum = 1.0 / (1.0 / priors.sigma2 + tau[:, None] * lam)  # (G, p): eigenvalues of Sigma_m
    cov = (u * spectrum[:, None, :]) @ u.T
    residual = data.flat_actions - _flat_z(post) @ post.w_mean.T
    moment = (residual * data.flat_step_weight[:, None]).T @ data.flat_features
    group_of = data.grouping.group_of
    rhs = priors.m_prior / priors.sigma2 + tau[group_of, None] * moment
    mean = ((rhs @ u) * spectrum[group_of]) @ u.T
    return replace(post, m_mean=mean, m_cov=cov)


def update_w(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """q(W): rows of group m ~ N(mu_j, Sigma_m) (paper Eqs. 19-21)."""
    tau = post.tau_mean
    k = post.latent_dim
    alpha_diag = post.alpha_mean[:, :, None] * np.eye(k)
    precision = alpha_diag + tau[:, None, None] * latent_gram(post, data)
    cov = _spd_inverse(precision)
    residual = _residual_of_mean(post, data)
    moment = (residual * data.flat_step_weight[:, None]).T @ _flat_z(post)
    group_of = data.grouping.group_of
    mean = np.einsum("dkl,dl->dk", cov[group_of], tau[group_of, None] * moment)
    return replace(post, w_mean=mean, w_cov=cov)


def update_z(post: GFAPosterior, data: GFAData, priors: Priors | None) -> GFAPosterior:
    """q(z_ht) = N(mu_ht, s_ht S); the rollout weights cancel (paper Eqs. 22-24). The priors do not
    enter (``None`` is accepted, as PePPEr's EM passes)."""
    tau = post.tau_mean
    k = post.latent_dim
    scale = _spd_inverse(np.eye(k) + np.einsum("g,gkl->kl", tau, _expected_wtw(post, data)))
    tau_dim = tau[data.grouping.group_of]
    mean = (_residual_of_mean(post, data) * tau_dim) @ post.w_mean @ scale
    return replace(post, z_mean=mean.reshape(post.z_mean.shape), z_scale=scale)


def update_alpha(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """q(alpha_mk) = Gamma(a_alpha + D_m / 2, b_alpha + E[w_k^(m)T w_k^(m)] / 2) (Eqs. 12-14), or
    with ``priors.ard_rank`` the log-linear ARD's point estimates (`update_low_rank_ard`)."""
    if priors.ard_rank is not None:
        return update_low_rank_ard(post, data, priors)
    return replace(
        post,
        alpha_shape=gamma_shapes(priors, data)[0],
        alpha_rate=priors.b_alpha + _expected_w_sq(post, data) / 2.0,
    )


def low_rank_ard_objective(log_alpha: Array, w_sq: Array, sizes: Array) -> tuple[float, Array]:
    """The ELBO's terms in alpha with alpha a point estimate, and their gradient in log alpha::

        sum_mk D_m log(alpha_mk) / 2 - alpha_mk E|w_k^(m)|^2 / 2

    log_alpha, w_sq : (G, K); sizes : (G,) D_m. Returns (value, gradient (G, K)).
    """
    alpha_w = np.exp(log_alpha) * w_sq
    value = float(np.sum(sizes[:, None] * log_alpha - alpha_w) / 2.0)
    return value, (sizes[:, None] - alpha_w) / 2.0


def _low_rank_start(w_sq: Array, sizes: Array, rank: int) -> LowRankARD:
    """The free optimum log(D_m / E|w_k^(m)|^2), double-centred into offsets, its residual truncated
    to rank r by the SVD: a start for `update_low_rank_ard` that is not the saddle U = V = 0."""
    free = np.log(sizes[:, None] / w_sq)
    grand = free.mean()
    group_offset = free.mean(axis=1) - grand / 2.0
    factor_offset = free.mean(axis=0) - grand / 2.0
    left, singular, right = np.linalg.svd(free - group_offset[:, None] - factor_offset)
    root = np.sqrt(singular[:rank])
    return LowRankARD(left[:, :rank] * root, right[:rank].T * root, group_offset, factor_offset)


def update_low_rank_ard(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """The log-linear ARD's U, V and offsets (`LowRankARD`) maximising
    `low_rank_ard_objective` minus the penalty ``ard_strength (|U|^2 + |V|^2) / 2``, by
    L-BFGS from the previous estimates (or `_low_rank_start`), as Klami et al.'s GFA does."""
    w_sq = _expected_w_sq(post, data)
    sizes = data.grouping.sizes.astype(np.float64)
    g, k = w_sq.shape
    if priors.ard_rank is None:
        raise ValueError("update_low_rank_ard needs priors.ard_rank")
    rank = min(int(priors.ard_rank), g, k)
    start = post.ard if post.ard is not None and post.ard.u.shape == (g, rank) else None
    start = start or _low_rank_start(w_sq, sizes, rank)
    cuts = np.cumsum([g * rank, k * rank, g])

    def unpack(flat: Array) -> LowRankARD:
        u, v, mu, nu = np.split(flat, cuts)
        return LowRankARD(u.reshape(g, rank), v.reshape(k, rank), mu, nu)

    def negative(flat: Array) -> tuple[float, Array]:
        ard = unpack(flat)
        value, grad = low_rank_ard_objective(ard.log_alpha, w_sq, sizes)
        gradient = np.concatenate(
            [
                (grad @ ard.v - priors.ard_strength * ard.u).ravel(),
                (grad.T @ ard.u - priors.ard_strength * ard.v).ravel(),
                grad.sum(axis=1),
                grad.sum(axis=0),
            ]
        )
        return -(value - ard.penalty(priors.ard_strength)), -gradient

    from scipy.optimize import minimize  # here: importing it costs every command 0.3 s at start-up

    flat = np.concatenate([start.u.ravel(), start.v.ravel(), start.group_offset, start.factor_offset])
    result = minimize(negative, flat, jac=True, method="L-BFGS-B", options={"maxiter": 500})
    return replace(post, ard=unpack(result.x))


def expected_squared_residual(post: GFAPosterior, data: GFAData) -> Array:
    """b'_m = sum_h omega_h sum_t E|| a^(m) - W^(m) z - M^(m) phi ||^2 / s_ht under q, shape (G,).

    With r = a - E[M] phi, the paper's expansion (Eq. 26) ``||r||^2 - 2 r^T E[W] E[z]
    + tr(E[W^T W] E[z z^T]) + D_m phi^T Sigma^M_m phi`` is regrouped into non-negative terms::

        ||r - E[W] E[z]||^2 + tr(E[W]^T E[W] Cov[z]) + D_m tr(Sigma^W_m E[z z^T]) + D_m phi^T Sigma^M_m phi

    which is the same number but does not cancel catastrophically when W is large.
    """
    misfit = _residual_of_mean(post, data) - _flat_z(post) @ post.w_mean.T
    per_dim = data.flat_step_weight @ misfit**2
    latent_cov = data.weighted_steps * np.einsum("gkl,kl->g", _group_outer(post.w_mean, data), post.z_scale)
    w_cov = np.einsum("gkl,kl->g", post.w_cov, latent_gram(post, data))
    m_cov = np.einsum("gpq,pq->g", post.m_cov, data.feature_gram)
    return data.group_sum(per_dim) + latent_cov + data.grouping.sizes * (w_cov + m_cov)


def update_tau(
    post: GFAPosterior, data: GFAData, priors: Priors, squared_residual: Array | None = None
) -> GFAPosterior:
    """q(tau_m) = Gamma(a_tau + D_m T sum(omega) / 2, b_tau + b'_m / 2) (paper Eq. 25).

    ``squared_residual`` is b'_m if already computed for ``post`` (see `fit_posterior`).
    """
    if squared_residual is None:
        squared_residual = expected_squared_residual(post, data)
    return replace(
        post,
        tau_shape=gamma_shapes(priors, data)[1],
        tau_rate=priors.b_tau + squared_residual / 2.0,
    )


def gamma_kl(shape: ArrayLike, rate: ArrayLike, prior_shape: float, prior_rate: float) -> Array:
    """KL( Gamma(shape, rate) || Gamma(prior_shape, prior_rate) ), elementwise."""
    a, b = np.asarray(shape, dtype=np.float64), np.asarray(rate, dtype=np.float64)
    return (
        (a - prior_shape) * digamma(a)
        - gammaln(a)
        + gammaln(prior_shape)
        + prior_shape * (np.log(b) - np.log(prior_rate))
        + a * (prior_rate - b) / b
    )


def elbo(post: GFAPosterior, data: GFAData, priors: Priors, squared_residual: Array | None = None) -> float:
    """The evidence lower bound of the weighted model under ``post``.

    Every factor must be a proper distribution (covariances positive definite), which holds after
    one sweep of updates from `initial_posterior`. ``squared_residual`` is b'_m if already
    computed for ``post``'s q(M), q(W) and q(Z). With the log-linear ARD (``post.ard``), alpha's
    terms are those of its point estimates and the KL of q(alpha) is replaced by minus the log prior
    of U and V: the penalised bound that those estimates maximise.
    """
    if squared_residual is None:
        squared_residual = expected_squared_residual(post, data)
    sizes = data.grouping.sizes
    k = post.latent_dim
    p = data.features.shape[2]
    tau_mean = post.tau_mean
    log_tau = digamma(post.tau_shape) - np.log(post.tau_rate)
    likelihood = np.sum(
        -sizes / 2.0 * data.log_2pi_s
        + sizes / 2.0 * data.weighted_steps * log_tau
        - tau_mean / 2.0 * squared_residual
    )
    z_sq = data.flat_step_weight @ np.sum(_flat_z(post) ** 2, axis=1)
    latent = (
        data.weighted_steps * (k / 2.0 - np.trace(post.z_scale) / 2.0 + _logdet(post.z_scale) / 2.0)
        - z_sq / 2.0
    )
    m_dev = np.sum((post.m_mean - priors.m_prior) ** 2)
    m_kl = 0.5 * np.sum(
        sizes
        * (
            np.trace(post.m_cov, axis1=1, axis2=2) / priors.sigma2
            - p
            + p * np.log(priors.sigma2)
            - _logdet(post.m_cov)
        )
    ) + m_dev / (2 * priors.sigma2)
    alpha_mean = post.alpha_mean
    if post.ard is None:
        log_alpha = digamma(post.alpha_shape)[:, None] - np.log(post.alpha_rate)
        alpha_cost = float(
            np.sum(gamma_kl(post.alpha_shape[:, None], post.alpha_rate, priors.a_alpha, priors.b_alpha))
        )
    else:  # point estimates: E[log alpha] = log alpha, and the prior of U and V in place of a KL
        log_alpha = post.ard.log_alpha
        alpha_cost = post.ard.penalty(priors.ard_strength)
    w_sq = _expected_w_sq(post, data)
    w_term = np.sum(
        sizes / 2.0 * log_alpha.sum(axis=1)
        - sizes * k / 2.0 * np.log(2 * np.pi)
        - 0.5 * np.sum(alpha_mean * w_sq, axis=1)
        + sizes * (k / 2.0 * np.log(2 * np.pi * np.e) + _logdet(post.w_cov) / 2.0)
    )
    tau_kl = np.sum(gamma_kl(post.tau_shape, post.tau_rate, priors.a_tau, priors.b_tau))
    return float(likelihood + latent - m_kl + w_term - alpha_cost - tau_kl)


UPDATES = (update_m, update_w, update_z, update_alpha, update_tau)
"""One sweep, in the order of the paper's Algorithm 1."""


def rotation_bound(
    rotation: Array,
    latent_gram: Array,
    weighted_steps: float,
    expected_wtw: Array,
    sizes: Array,
    a_alpha: float,
    b_alpha: float,
    alpha: Array | None = None,
) -> tuple[float, Array]:
    """The ELBO's dependence on R under W <- W R, z <- R^-1 z, with q(alpha) at its optimum, and its
    gradient (derivation: ``docs/model.md``, "The rotation step"). With ``alpha`` (G, K) given (the
    log-linear ARD's point estimates, held fixed), the last sum is
    ``- sum_mk alpha_mk (R^T A_m R)_kk / 2`` instead.

    Up to a constant that does not depend on R::

        f(R) = -tr(R^-1 L R^-T) / 2 + (D - N_w) log|det R|
               - sum_mk (a_alpha + D_m / 2) log(b_alpha + (R^T A_m R)_kk / 2)

    with L = ``latent_gram`` (sum_h omega_h sum_t E[z z^T] / s), N_w = ``weighted_steps`` and
    A_m = ``expected_wtw[m]`` (E[W^(m)T W^(m)]). The likelihood term is unchanged by any R.

    Parameters
    ----------
    rotation
        (K, K) R, invertible
    latent_gram
        (K, K)
    expected_wtw
        (G, K, K)
    sizes
        (G,) D_m

    Returns
    -------
    (f(R), df/dR (K, K))
    """
    inverse = np.linalg.inv(rotation)
    _, logdet = np.linalg.slogdet(rotation)
    rotated_gram = inverse @ latent_gram @ inverse.T
    scale = np.einsum("ik,gij,jk->gk", rotation, expected_wtw, rotation)  # (G, K): (R^T A_m R)_kk
    dims = float(np.sum(sizes))
    value = -np.trace(rotated_gram) / 2.0 + (dims - weighted_steps) * logdet
    if alpha is None:
        shape = a_alpha + sizes[:, None] / 2.0
        value -= np.sum(shape * np.log(b_alpha + scale / 2.0))
        weight = shape / (b_alpha + scale / 2.0)  # d/d scale_mk of the alpha terms, times -2
    else:
        value -= np.sum(alpha * scale) / 2.0
        weight = alpha
    gradient = (
        inverse.T @ rotated_gram
        + (dims - weighted_steps) * inverse.T
        - np.einsum("gij,jk,gk->ik", expected_wtw, rotation, weight)
    )
    return float(value), gradient


def optimal_rotation(
    post: GFAPosterior, data: GFAData, priors: Priors, max_steps: int = vb_kernel.ROTATION_MAX_STEPS
) -> Array:
    """The R (K, K) that maximises `rotation_bound` for ``post`` (with alpha held fixed under
    the log-linear ARD), searched from R = I by the
    compiled BFGS of `groupps.algorithms.vb_kernel.optimal_rotation` with at most
    ``max_steps`` steps (CCAGFA uses L-BFGS from R = I too; the tests check this one against
    scipy's)."""
    problem = (
        latent_gram(post, data),
        float(data.weighted_steps),
        _expected_wtw(post, data),
        data.grouping.sizes.astype(np.float64),
        float(priors.a_alpha),
        float(priors.b_alpha),
        np.empty((0, 0)) if priors.ard_rank is None else post.alpha_mean,
    )
    return vb_kernel.optimal_rotation(problem, int(max_steps))


def apply_rotation(post: GFAPosterior, rotation: Array) -> GFAPosterior:
    """W <- W R and z <- R^-1 z for R = ``rotation`` (K, K): the means and covariances of q(W) and
    q(z) transformed accordingly (q(alpha) is left to `update_alpha`)."""
    inverse = np.linalg.inv(rotation)
    return replace(
        post,
        w_mean=post.w_mean @ rotation,
        w_cov=rotation.T @ post.w_cov @ rotation,
        z_mean=post.z_mean @ inverse.T,
        z_scale=inverse @ post.z_scale @ inverse.T,
    )


def rotate(post: GFAPosterior, data: GFAData, priors: Priors) -> GFAPosterior:
    """The rotation step (Luttinen & Ilin 2010; Virtanen et al. 2012): `apply_rotation` with
    the R of `optimal_rotation`. Followed by `update_alpha` it never lowers the ELBO, and
    it leaves ``E[W] E[z]`` and the expected squared residual unchanged."""
    return apply_rotation(post, optimal_rotation(post, data, priors))


def sweep(post: GFAPosterior, data: GFAData, priors: Priors, *, rotation: bool = False) -> GFAPosterior:
    """Update every factor once, in the order of `UPDATES`; with ``rotation``, `rotate`
    runs after `update_z` (so that `update_alpha` follows it)."""
    for update in UPDATES:
        if rotation and update is update_alpha:
            post = rotate(post, data, priors)
        post = update(post, data, priors)
    return post


def fit_posterior(
    post: GFAPosterior,
    data: GFAData,
    priors: Priors,
    *,
    max_sweeps: int = 20,
    tol: float | None = 1e-6,
    rotation: bool = False,
) -> GFAPosterior:
    """Sweep until ``max_sweeps`` or until the ELBO rises by at most ``tol * max(1, |ELBO|)``.

    With ``tol=None`` exactly ``max_sweeps`` sweeps run and the ELBO is still recorded. The sweeps
    are `sweep` (with the rotation step if ``rotation``) followed by `elbo`, run compiled
    (`groupps.algorithms.vb_kernel`), except with the log-linear ARD (``priors.ard_rank``),
    which runs the NumPy sweeps. The result's ``converged`` says whether the stop fired.
    """
    if max_sweeps < 1:
        raise ValueError(f"max_sweeps must be >= 1, got {max_sweeps}")
    if tol is not None and not tol >= 0:
        raise ValueError(f"tol must be >= 0 or None, got {tol}")
    if priors.ard_rank is not None:
        return _fit_numpy(post, data, priors, max_sweeps=max_sweeps, tol=tol, rotation=rotation)
    return _fit_compiled(post, data, priors, max_sweeps=max_sweeps, tol=tol, rotation=rotation)


def _fit_compiled(
    post: GFAPosterior, data: GFAData, priors: Priors, *, max_sweeps: int, tol: float | None, rotation: bool
) -> GFAPosterior:
    """`fit_posterior` by the compiled sweeps, on copies of the posterior's arrays."""
    kernel_post = vb_kernel.Posterior(
        **{
            name: np.array(value, dtype=np.float64, order="C")
            for name, value in (
                ("m_mean", post.m_mean),
                ("m_cov", post.m_cov),
                ("w_mean", post.w_mean),
                ("w_cov", post.w_cov),
                ("z_mean", _flat_z(post)),
                ("z_scale", post.z_scale),
                ("alpha_rate", post.alpha_rate),
                ("tau_rate", post.tau_rate),
            )
        }
    )
    prior = _kernel_prior(priors, data)
    history = np.empty(max_sweeps)
    n_sweeps, converged = vb_kernel.sweeps(
        _kernel_data(data), prior, kernel_post, bool(rotation), int(max_sweeps), _kernel_tol(tol), history
    )
    return replace(
        post,
        **{**kernel_post._asdict(), "z_mean": kernel_post.z_mean.reshape(post.z_mean.shape)},
        alpha_shape=prior.shape_stats[0, 0].copy(),
        tau_shape=prior.shape_stats[1, 0].copy(),
        elbo=tuple(float(e) for e in history[:n_sweeps]),
        converged=bool(converged),
    )


def _kernel_tol(tol: float | None) -> float:
    """``tol`` as the compiled stopping rule takes it: a negative number for never."""
    return -1.0 if tol is None else float(tol)


def _converged(history: Sequence[float], tol: float | None) -> bool:
    """The stopping rule of `fit_posterior` after the sweeps whose ELBOs are ``history`` (the
    compiled sweeps' own, `vb_kernel.elbo_converged`)."""
    return len(history) > 1 and vb_kernel.elbo_converged(history[-2], history[-1], _kernel_tol(tol))


def _fit_numpy(
    post: GFAPosterior, data: GFAData, priors: Priors, *, max_sweeps: int, tol: float | None, rotation: bool
) -> GFAPosterior:
    """`fit_posterior` by the NumPy sweeps."""
    history: list[float] = []
    while len(history) < max_sweeps and not _converged(history, tol):
        post = sweep(post, data, priors, rotation=rotation)
        history.append(elbo(post, data, priors))
    return replace(post, elbo=tuple(history), converged=_converged(history, tol))


def fit_group_factor_analysis(
    actions: ArrayLike,
    features: ArrayLike,
    weights: ArrayLike,
    groups: Grouping | Sequence[Sequence[int]],
    *,
    latent_dim: int = 6,
    sigma2: float = 100.0,
    a_alpha: float = 1.0,
    b_alpha: float = 1.0,
    a_tau: float = 1.0,
    b_tau: float = 1.0,
    m_prior: ArrayLike | None = None,
    max_sweeps: int = 200,
    tol: float | None = 1e-6,
    rotation: bool = True,
    ard_rank: int | None = None,
    ard_strength: float = 0.1,
    seed: int | np.random.Generator | None = 0,
) -> GFAPosterior:
    """Weighted group factor analysis of actions on features.

    Fits ``a_ht^(m) = W^(m) z_ht + M^(m) phi_ht + noise`` by Variational Bayes, where rollout h's
    terms count with weight ``weights[h]``. This is the inner loop of GrouPS on its own, for use on
    your own data. Note that the prior on tau is weak by default here (shape = rate = 1), unlike the
    paper's GrouPS setting.

    Parameters
    ----------
    actions
        (N, T, D)
    features
        (T, p) or (N, T, p)
    weights
        (N,) non-negative; use ones to count every rollout as a full observation
    groups
        a partition of the D action dimensions
    latent_dim
        K >= 1
    sigma2, a_alpha, b_alpha, a_tau, b_tau
        prior hyperparameters (see `Priors`)
    m_prior
        (D, p) prior mean of M, zeros by default
    max_sweeps, tol
        stopping rule (see `fit_posterior`); a `ConvergenceWarning` says
        when ``max_sweeps`` ran out before the ELBO's rise fell to ``tol``
    rotation
        run the rotation step after every sweep (`rotate`), which lets the ARD prune
        surplus factors and separate group-specific ones within tens of sweeps instead of thousands
    ard_rank, ard_strength
        the log-linear ARD of the paper's Eq. 11 (see `Priors`); with
        a rank, the NumPy sweeps run (slower than the compiled ones)
    seed
        seeds the random initial W (entries N(0, 1/K))

    Returns
    -------
    GFAPosterior
        ``m_mean`` (D, p), ``w_mean`` (D, K), ``alpha_mean`` (G, K), ``tau_mean`` (G,), ``elbo``...
    """
    # over 60 lines for its docstring, every argument described; the body is 25
    check_integer("latent_dim", latent_dim)
    data = GFAData.build(actions, features, weights, groups)
    d, p = data.actions.shape[2], data.features.shape[2]
    m0 = np.zeros((d, p)) if m_prior is None else np.asarray(m_prior, dtype=np.float64)
    if m0.shape != (d, p):
        raise ValueError(f"m_prior must have shape ({d}, {p}), got {m0.shape}")
    priors = Priors(
        m0, sigma2=sigma2, a_alpha=a_alpha, b_alpha=b_alpha, a_tau=a_tau, b_tau=b_tau,
        ard_rank=ard_rank, ard_strength=ard_strength,
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    w0 = rng.standard_normal((d, int(latent_dim))) / np.sqrt(latent_dim)
    g = data.grouping.n_groups
    post = initial_posterior(data, m0, w0, np.ones(g), np.ones((g, int(latent_dim))), priors)
    post = fit_posterior(post, data, priors, max_sweeps=max_sweeps, tol=tol, rotation=rotation)
    if tol is not None and not post.converged:
        _warn_unconverged(post, max_sweeps, tol)
    return post


def _warn_unconverged(post: GFAPosterior, max_sweeps: int, tol: float) -> None:
    rise = post.elbo[-1] - post.elbo[-2] if post.sweeps > 1 else float("nan")
    warnings.warn(
        f"the VB fit did not converge in max_sweeps={max_sweeps} sweeps (the ELBO still rose by "
        f"{rise:.3g} in the last one, tol={tol}); raise max_sweeps",
        ConvergenceWarning,
        stacklevel=3,  # the caller of fit_group_factor_analysis
    )
