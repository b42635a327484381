"""The search shell shared by GrouPS and PePPEr: controllers drawn from a latent factor model, and an
update that fits the model to the best rollouts. The two differ only in the fit (VB with priors, or
EM with point estimates), which each implements."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from groupps.algorithms import vb
from groupps.algorithms.base import PAPER_VARIANCE, Config, Optimizer
from groupps.algorithms.curvature_factors import FactorCurvature
from groupps.algorithms.memory import StepMemory
from groupps.algorithms.pair_curvature import PairCurvature, path_concentration, path_gate
from groupps.algorithms.progress_path import ProgressPath, pair_regression
from groupps.algorithms.step_size import (
    CumulativeStepSize,
    asked_mirror_pairs,
    effective_sample_size,
    mirrored_sample_size,
    whiten,
)
from groupps.algorithms.two_point import TwoPointStepSize, find_pair, rank_difference
from groupps.checks import check_choice, check_integer, check_positive
from groupps.features import check_features
from groupps.state import StateReader
from groupps.weighting import KEEP, WeightScheme, WeightTotal, best_rollouts, check_keep

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class LatentSearchConfig(Config):
    """The settings GrouPS and PePPEr share: the search distribution and the exploration levers.

    Attributes
    ----------
    latent_dim
        K, the number of factors
    keep
        rollouts used for the update, the best by return
    initial_variance
        variance of every entry of E at the start (1/tau); W starts with
        N(0, initial_variance / K) entries, so the latent part has the same variance
    resize
        c in W <- c E[W], tau <- E[tau] / c after every update
    inner_iterations
        sweeps (VB) or iterations (EM) per update
    weight_total
        ``"one"``: weights of the kept rollouts sum to 1 (paper Eq. 27);
        ``"kept"``: each kept rollout counts as a full observation
    weights
        ``"rank"``: CMA-ES's weights by rank (`rank_weights`),
        invariant to any monotone transform of the returns; ``"returns"``: kept rollouts weighted
        by their returns (the paper's)
    step_size
        ``"csa"``: a global scale sigma on W Z + E, adapted by cumulative
        step-size adaptation on the path of mean shifts (`groupps.algorithms.step_size`);
        ``"tpa"``: the same scale adapted by two-point step-size adaptation, one pair of the
        controllers placed along the mean's last shift (`groupps.algorithms.two_point`; pycma's
        choice from 300 parameters up). The fit then sees the rollouts at unit scale,
        ``M + (K - M) / sigma``, and the mean moves by sigma times the fitted shift; or ``"none"``
        (the paper's)
    memory
        None (the paper's), or the rate c in (0, 1] of a memory of the exploration: W and tau (and alpha)
        are then fitted, with M pinned at 0, to the kept rollouts' steps around the fitted M of this
        iteration and of earlier ones, an earlier iteration's weight decayed by (1 - c) per
        iteration (``docs/exploration.md``; the steps are remembered by their second moment,
        `groupps.algorithms.memory`); M still comes from this iteration's fit
    memory_shrinkage
        with a memory, fit W, tau and alpha to its moment shrunk towards each group's
        mean variance by the OAS weight of the memory's effective number of samples
        (`shrunk_moment`), so that with more dimensions
        than the remembered steps can pin down the factors do not fit sampling noise; without a
        memory it has nothing to shrink and changes nothing
    mirrored
        draw half of every population and mirror it: the controllers are
        ``M + sigma (W Z + E)`` and ``M - sigma (W Z + E)`` for the same ``Z`` and ``E`` (with an odd
        population one draw is not mirrored). Mirrored sampling (Brockhoff, Auger, Hansen, Arnold &
        Hohm, PPSN 2010; with weighted recombination Auger, Brockhoff & Hansen, GECCO 2011; the
        symmetric sampling of PGPE, Sehnke et al., Neural Networks 2010) lowers the noise that the
        draws' own spread puts into the mean's shift. With ``step_size="csa"`` the path counts how
        the pairs cancel (`mirrored_sample_size`). False (the
        paper's) draws every controller afresh
    mean_start
        where the fit's M starts: ``"previous"`` (the paper's), at the current M, or
        ``"kept"``, at the weighted mean of the kept controllers. The mean-field fit updates M and
        the latents in turn, and along a factor whose variance is lambda times the noise's each
        sweep moves M by only about 1 / (1 + lambda) of the way: started at the previous M, M lags
        behind the kept rollouts along the strong factors, where the search makes its progress
        (``docs/valley.md``). Both starts reach the same fixed point
    memory_centre
        with a memory, the centre of the steps it remembers: ``"fitted"``, this
        iteration's fitted M (selection has shrunk the spread along the step the mean just took),
        or ``"previous"``, the M that drew them (as CMA-ES's rank-mu update), so that the direction
        the search moves in enters W
    path_weight
        with a memory, the share beta in [0, 1) of an iteration's remembered moment that
        comes from the evolution path of the mean's shifts instead of from the steps: the moment
        added is ``(1 - beta) S_steps + beta sum(w) P C P^T`` (``C`` the features' metric), so
        that the consistent direction of progress, which no single iteration's noisy shift shows,
        enters W; 0 keeps no path
    path_rate
        c_c in (0, 1], the path's rate: ``P <- (1 - c_c) P + sqrt(c_c (2 - c_c) mu_eff)
        shift``, so that under random selection P is distributed as one draw of the exploration
        (Hansen's rank-one update)
    path_share
        how much of ``path_weight`` the path takes: ``"fixed"``, all of it, or ``"curvature"``,
        ``path_weight`` times the smoothed evidence that the cost curves less over the path's
        joints than elsewhere, measured on the mirrored pairs
        (`groupps.algorithms.progress_path`): on a bowl that curves alike everywhere the path
        takes none. Without mirrored pairs among the told controllers, or with
        ``state_fit="actions"``, the evidence is not updated
    flat_share
        with a memory, the share in [0, 1) of an iteration's remembered moment that comes from the
        directions the mirrored pairs measure the cost to curve least along (read as
        ``flat_estimate`` says; the moment at the steps' trace), so that the
        exploration widens along a valley before the search has moved along it; it adds to
        ``path_weight`` (their sum below 1) and is earned as the path's is under
        ``path_share="curvature"``: by how much less the next iteration's pairs curve over the
        moment's directions than elsewhere. 0 measures nothing. Without mirrored
        pairs among the told controllers, or with ``state_fit="actions"``, nothing is measured;
        with state features the pairs are read in the kept rollouts' mean metric of the features.
        Until a direction is measured flatter than average the steps keep the share
    flat_estimate
        how the flat directions are read from the pairs: ``"moment"``, every entry of the
        curvature over the joints from the sums' covariance with the pairs' spread
        (`groupps.algorithms.pair_curvature`), or ``"factors"``, the curvature as a constant less
        ``latent_dim`` factors, ``a I - U U^T``, fitted to the last iterations' sums by least
        squares in the features' own metric ``phi^T phi`` (`groupps.algorithms.curvature_factors`):
        on a valley it pins the flat directions down once the sums outnumber U's numbers
    flat_gate
        ``"none"``, or ``"path"``: from iteration ``1 / path_rate`` on (the path's memory), the
        flat share is let through only as far as the evolution path lies along the flat
        directions (`groupps.algorithms.pair_curvature.path_gate`), so that it goes to a valley's
        floor, where the search moves, and not to a null space, which is as flat but where it
        does not; ``"path-from-start"``, the same from the first iteration (for
        ``flat_estimate="factors"``, whose flat directions are sharp before the path has its
        memory's time: on a null space, such as the synergy task's idle joints, they are found
        early and would take the share until the gate acts). Needs the path (``path_weight > 0``)
        and ``flat_share > 0``
    flat_evidence
        how the flat share is earned: ``"kept"``, as the path's share is (``path_share``): whole
        until the next iterations' pairs have built up evidence, then as far as they earn it; or
        ``"earned"`` (the default), only as far as they earn it, nothing at first. Under returns
        that carry no information the factors (``flat_estimate="factors"``), fitted to the first
        iterations' few pairs, find flat directions in the noise that the path, made of the same
        shifts, lies along; kept, their share loses on the synergy family, where the return
        ignores some joints (``docs/valley.md``)
    evidence_t
        the t statistic that the curvature elsewhere must reach in the mirrored pairs' regression
        (`groupps.algorithms.progress_path.CurvatureEvidence.rest_t`) before the curvatures' ratio
        earns the path's and the flat directions' shares; 0 (the default): wherever it is
        positive. Under returns that carry no information both curvatures are noise, and a
        negative curvature over the path's joints reads as flatter than flat (``docs/valley.md``)
    state_fit
        with state features (``features`` given to `tell`):
        ``"controllers"`` fits the kept controllers in the mean metric of the features they saw
        ([`from_controllers`][groupps.algorithms.vb.GFAData.from_controllers]), so that M stays between the
        previous M and the kept controllers; ``"actions"`` fits the actions ``K_h phi_ht`` step by
        step (the regression that, on ill-conditioned features, can put M far from every kept
        controller). Time features are not affected.
    population_size
        see [`Config`][groupps.algorithms.base.Config]
    """

    exploration_setting = "initial_variance"
    latent_dim: int = 6
    keep: int = KEEP
    initial_variance: float = 1.0
    resize: float = 1.0
    inner_iterations: int = 20
    weight_total: WeightTotal = "kept"
    weights: WeightScheme = "rank"
    step_size: str = "csa"
    memory: float | None = 0.3
    memory_shrinkage: bool = True
    mirrored: bool = True
    mean_start: str = "kept"
    memory_centre: str = "fitted"
    path_weight: float = 0.2
    path_rate: float = 0.03
    path_share: str = "curvature"
    flat_share: float = 0.3
    flat_estimate: str = "factors"
    flat_gate: str = "path-from-start"
    flat_evidence: str = "earned"
    evidence_t: float = 0.0
    state_fit: str = "controllers"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_integer("latent_dim", self.latent_dim)
        check_keep(self.keep, self.population_size)
        check_positive("initial_variance", self.initial_variance)
        check_positive("resize", self.resize)
        check_integer("inner_iterations", self.inner_iterations)
        check_choice("weight_total", self.weight_total, ("one", "kept"))
        check_choice("weights", self.weights, ("returns", "rank"))
        check_choice("step_size", self.step_size, ("none", "csa", "tpa"))
        check_choice("state_fit", self.state_fit, ("controllers", "actions"))
        check_choice("mean_start", self.mean_start, ("previous", "kept"))
        check_choice("memory_centre", self.memory_centre, ("fitted", "previous"))
        check_choice("path_share", self.path_share, ("fixed", "curvature"))
        check_choice("flat_gate", self.flat_gate, ("none", "path", "path-from-start"))
        check_choice("flat_estimate", self.flat_estimate, ("moment", "factors"))
        check_choice("flat_evidence", self.flat_evidence, ("kept", "earned"))
        if not (isinstance(self.evidence_t, int | float) and 0 <= self.evidence_t < np.inf):
            raise ValueError(f"evidence_t must be a finite number >= 0, got {self.evidence_t!r}")
        if not (isinstance(self.path_weight, int | float) and 0 <= self.path_weight < 1):
            raise ValueError(f"path_weight must be in [0, 1), got {self.path_weight!r}")
        if not (isinstance(self.flat_share, int | float) and 0 <= self.flat_share < 1 - self.path_weight):
            raise ValueError(f"flat_share must be in [0, 1 - path_weight), got {self.flat_share!r}")
        if self.flat_gate != "none" and not (self.path_weight > 0 and self.flat_share > 0):
            raise ValueError(
                f"flat_gate={self.flat_gate!r} needs the evolution path and the flat share "
                f"(path_weight > 0 and flat_share > 0), got path_weight={self.path_weight!r}, "
                f"flat_share={self.flat_share!r}"
            )
        if not (isinstance(self.path_rate, int | float) and 0 < self.path_rate <= 1):
            raise ValueError(f"path_rate must be in (0, 1], got {self.path_rate!r}")
        if self.memory is not None and not (
            isinstance(self.memory, int | float) and np.isfinite(self.memory) and 0 < self.memory <= 1
        ):
            raise ValueError(f"memory must be None or a rate in (0, 1], got {self.memory!r}")
        for name in ("memory_shrinkage", "mirrored"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")


NO_PROGRESS: dict[str, Any] = {
    "mean_start": "previous",
    "path_weight": 0.0,
    "path_rate": 0.1,
    "path_share": "fixed",
    "flat_share": 0.0,
    "flat_gate": "none",
}
"""The levers that let the latent space learn the direction of progress turned off: M started at
the previous M, no evolution path and no flat directions in the memory (``docs/valley.md``). With
them the default is the ``es`` profile, the evolution-strategy levers alone (the default up to
0.4)."""

CLASSIC_EXPLORATION: dict[str, Any] = {
    "weights": "returns",
    "step_size": "none",
    "memory": None,
    "memory_shrinkage": False,
    "mirrored": False,
    "memory_centre": "fitted",
    **NO_PROGRESS,
}
"""The exploration levers turned off: the settings that make the default of a latent search's
config the paper's search (the ``classic`` profiles of GrouPS and PePPEr)."""

PROGRESS: dict[str, Any] = {"mean_start": "kept", "path_weight": 0.2}
"""Added to the ``es`` profile, the levers that let the latent space learn the direction of
progress (``docs/valley.md``): M started at the kept rollouts' mean and the evolution path in the
memory (the ``progress`` profiles of GrouPS and PePPEr). The memory around the previous M
(``memory_centre="previous"``) is not among them: with the other two it ended ``valley-72`` at
0.572 against their 0.274."""

CURVATURE: dict[str, Any] = {**PROGRESS, "path_share": "curvature"}
"""`PROGRESS` with the path's share of the memory set by the curvature the mirrored pairs measure
(``path_share="curvature"``, `groupps.algorithms.progress_path`): the path takes its weight along a
valley and none on a bowl that curves alike in every direction, where a fixed share costs (the
``curvature`` profiles of GrouPS and PePPEr). The default adds to it a slower path
(``path_rate=0.03``) and three tenths of the memory from the directions the mirrored pairs measure
flattest, read from the curvature fitted as factors (``flat_estimate="factors"``,
``flat_share=0.3``, `groupps.algorithms.curvature_factors`), let through as far as the path runs
along them from the first iteration (``flat_gate="path-from-start"``) and as far as the next
iterations' pairs earn it (``flat_evidence="earned"``)."""


FLAT_MOMENT: dict[str, Any] = {
    "flat_estimate": "moment",
    "flat_share": 0.1,
    "flat_gate": "path",
    "flat_evidence": "kept",
}
"""The default's flat directions read instead from the moment estimate of the curvature, every
entry from the sums' covariance with the pairs' spread, with a tenth of the memory, the path's
gate from the path's memory on and the share kept until evidence builds up (the ``moment``
profiles of GrouPS and PePPEr, the default before the factors; ``docs/valley.md``)."""


LatentConfigT = TypeVar("LatentConfigT", bound="LatentSearchConfig")


def search_profiles(
    default: LatentConfigT,
    *,
    classic: Mapping[str, Any],
    paper: Mapping[str, Any],
    classic_variants: Mapping[str, Mapping[str, Any]] = {},
) -> dict[str, LatentConfigT]:
    """The profiles GrouPS and PePPEr share, built from the method's ``default``:

    - ``paper``: the search as published (``classic`` with ``paper``'s changes, at
      `PAPER_VARIANCE`);
    - ``default``: rank weights, step-size control, a memory of the exploration shrunk by its
      effective sample count, mirrored sampling, and the levers that let the latent space learn
      the direction of progress (M started at the kept mean; the evolution path and the flattest
      directions of the mirrored pairs, read from the curvature fitted as factors, in the memory,
      each with the share the pairs' curvature earns it);
    - ``classic``: the paper's search (returns as weights, no step-size control, no memory, no
      mirrors, `CLASSIC_EXPLORATION`) with this library's measured variance and priors (and
      ``classic``'s changes for the method);
    - each of ``classic_variants`` (``classic`` with its changes), then ``adaptive``: ``classic`` with
      rank weights and step-size control;
    - ``es``: the evolution-strategy levers alone, the default without the levers of progress
      (`NO_PROGRESS`; the default up to 0.4);
    - ``unmirrored``: ``es`` without mirrored sampling; ``memory``: that without the shrinkage;
    - ``progress``: ``es`` with M started at the kept mean and the evolution path (`PROGRESS`);
    - ``curvature``: ``progress`` with the path's share set by the curvature along it
      (`CURVATURE`); the default is ``curvature`` with a slower path and the flat directions;
    - ``moment``: the default with the flat directions read from the moment estimate of the
      curvature instead of the factors (`FLAT_MOMENT`; the default before the factors).
    """
    classic_config = default.replace(**CLASSIC_EXPLORATION, **classic)
    es = default.replace(**NO_PROGRESS)
    unmirrored = es.replace(mirrored=False)
    variants = {**classic_variants, "adaptive": {"weights": "rank", "step_size": "csa"}}
    return {
        "paper": classic_config.replace(initial_variance=PAPER_VARIANCE, **paper),
        "default": default,
        "classic": classic_config,
        **{name: classic_config.replace(**changes) for name, changes in variants.items()},
        "es": es,
        "unmirrored": unmirrored,
        "memory": unmirrored.replace(memory_shrinkage=False),
        "progress": es.replace(**PROGRESS),
        "curvature": es.replace(**CURVATURE),
        "moment": default.replace(**FLAT_MOMENT),
    }


class LatentSearch(Optimizer):
    """Controllers ``M + sigma (W Z + E)`` (D, p), the model fitted to the best ``keep`` rollouts.

    ``Z`` (K, p) has N(0, 1) entries and group m's rows of ``E`` have N(0, 1/tau_m) entries.
    `tell` keeps the best ``keep`` rollouts, fits the model to them (`_fit`, started at
    the current parameters) and sets ``M = E[M]``, ``W = resize E[W]``, ``tau = E[tau] / resize``.
    Built as every optimiser (see [`Optimizer`][groupps.algorithms.base.Optimizer]), with the settings
    of `LatentSearchConfig`; all randomness (initial W and the exploration) comes from the
    seed.
    """

    config: LatentSearchConfig

    def _start(self) -> None:
        config, grouping = self.config, self.grouping
        self.latent_dim = int(config.latent_dim)
        """K, the columns of W (GrouPS's ``max_latent_dim`` lets it grow)."""
        n = self.action_dim * self.n_features
        self.step_size: CumulativeStepSize | TwoPointStepSize | None = {
            "none": None,
            "csa": CumulativeStepSize(n),
            "tpa": TwoPointStepSize(n, self.population_size, self.shape),
        }[config.step_size]
        self._memory = None if config.memory is None else StepMemory.empty(config.memory, self.action_dim)
        self._path: ProgressPath | None = (
            ProgressPath(np.zeros(self.shape), config.path_rate)
            if self._memory is not None and config.path_weight > 0
            else None
        )
        """The evolution path of the mean's shifts, with a path weight."""
        self._curvature: PairCurvature | FactorCurvature | None = None
        """The mirrored pairs' curvature, with a flat share."""
        if self._memory is not None and config.flat_share > 0:
            self._curvature = (
                PairCurvature.empty(self.action_dim)
                if config.flat_estimate == "moment"
                else FactorCurvature.empty(self.latent_dim, self.action_dim, self.n_features)
            )
        # M = 0; W with N(0, initial_variance / K) entries, the generator's first draw; tau, alpha
        g, k, variance = grouping.n_groups, self.latent_dim, config.initial_variance
        self.m: Array = np.zeros(self.shape)
        self.w: Array = self.rng.standard_normal((self.action_dim, k)) * np.sqrt(variance / k)
        self.tau: Array = np.full(g, 1.0 / variance)
        self.alpha: Array = np.ones((g, k))
        self.posterior: vb.GFAPosterior | None = None
        """The posterior of the last update (with time features, its ``z_mean`` is over the virtual
        steps of [`from_controllers`][groupps.algorithms.vb.GFAData.from_controllers])."""

    @property
    def mean(self) -> Array:
        """M, the noise-free policy, shape (D, p)."""
        return self.m.copy()

    @property
    def max_latent_dim(self) -> int | None:
        """K may grow up to this (GrouPS's option); None keeps it fixed."""
        return None

    @property
    def exploration_covariance(self) -> Array:
        """``W W^T + diag(1 / tau)`` (D, D): the covariance of each column of a controller's step
        at unit scale (`ask` multiplies the steps by `sigma`)."""
        return self.w @ self.w.T + np.diag(1.0 / self.tau[self.grouping.group_of])

    @property
    def sigma(self) -> float:
        """The global scale of the exploration (1 without step-size control)."""
        return 1.0 if self.step_size is None else self.step_size.sigma

    def ask(self) -> Array:
        """H controllers ``M + sigma (W Z + E)``, shape (H, D, p); ``mirrored``: draws
        ``ceil(H / 2)`` of them, and controller ``i + ceil(H / 2)`` is the mirror image of ``i``."""
        h, (d, p) = self.population_size, self.shape
        drawn = (h + 1) // 2 if self.config.mirrored else h
        z = self.rng.standard_normal((drawn, self.latent_dim, p))
        noise_sd = 1.0 / np.sqrt(self.tau[self.grouping.group_of])
        e = self.rng.standard_normal((drawn, d, p)) * noise_sd[:, None]
        if self.config.mirrored:
            z, e = np.concatenate([z, -z])[:h], np.concatenate([e, -e])[:h]
        # in this order, sigma = 1 gives exactly the numbers of W Z + M + E
        controllers = (self.w @ z) * self.sigma + self.m + e * self.sigma
        if isinstance(self.step_size, TwoPointStepSize) and h >= 2:
            self._place_two_point_pair(controllers)
        return controllers

    def _place_two_point_pair(self, controllers: Array) -> None:
        """With ``step_size="tpa"``, replace the first drawn controller and its mirror (mirrored) or
        the first two (H, D, p) by ``M +- sigma l u`` (`TwoPointStepSize.pair_step`), l drawn as
        ``|N(0, I_{D p})|``; before the first shift nothing changes."""
        assert isinstance(self.step_size, TwoPointStepSize)
        length = float(np.sqrt(self.rng.chisquare(self.step_size.dimension)))
        step = self.step_size.pair_step(self.exploration_covariance, length)
        if step is None:
            return
        h = controllers.shape[0]
        mirror = (h + 1) // 2 if self.config.mirrored else 1
        controllers[0] = self.m + self.sigma * step
        controllers[mirror] = self.m - self.sigma * step

    @property
    def minimum_told(self) -> int:
        """``keep``: the update uses the best ``keep`` rollouts."""
        return self.config.keep

    def _update(self, k: Array, r: Array, features: ArrayLike | None) -> None:
        """Fit the model to the best ``keep`` of controllers (H, D, p) with returns (H,); ``features``
        (H, T, p) override the time features for state-dependent features."""
        index, weights = best_rollouts(r, self.config.keep, self.config.weight_total, self.config.weights)
        # The fit sees the search distribution at unit scale. At sigma = 1 (always, without step-size
        # control) the rescaling is skipped, here and for the mean below: M + (K - M) is not K to
        # the last bit, and the paper and classic profiles keep their numbers exactly.
        if self.sigma != 1.0:
            k = self.m + (k - self.m) / self.sigma
        data = self._data(k, index, weights, features)
        start = (
            np.tensordot(weights / weights.sum(), k[index], axes=1)  # the kept rollouts' mean
            if self.config.mean_start == "kept"
            else self.m
        )
        post = self._fit(data, start)
        self.posterior = post
        previous, shift, sigma = self.m, post.m_mean - self.m, self.sigma  # the shift in units of sigma
        drawn_steps = k - previous  # around the M that drew them
        if isinstance(self.step_size, CumulativeStepSize) or self._path is not None:
            mu_eff = self._shift_sample_size(drawn_steps, index, weights)
        if isinstance(self.step_size, CumulativeStepSize):  # whitened by the covariance that drew them
            noise_variance = 1.0 / self.tau[self.grouping.group_of]
            self.step_size.update(whiten(shift, self.w, noise_variance), mu_eff)
        elif isinstance(self.step_size, TwoPointStepSize):
            self.step_size.update(self._two_point_rank(drawn_steps, r), shift)
        self.m = post.m_mean if sigma == 1.0 else self.m + sigma * shift
        if self._memory is not None:
            centre = previous if self.config.memory_centre == "previous" else post.m_mean
            steps = self._centred(data, k - centre, index, weights, features)
            stand_ins = []
            path_moment: Array | None = None
            if self._path is not None:
                share = self.config.path_weight
                if self.config.path_share == "curvature":  # along the path that drew these rollouts
                    path_moment = self._path_moment(self._path.vector, k, data, index, weights, features)
                    self._path.curvature.observe(self._pair_regression(drawn_steps, r, data, path_moment))
                    share = self._path.curvature.share(self.config.path_weight, min_t=self.config.evidence_t)
                self._path.advance(shift, mu_eff)
                path_moment = self._path_moment(self._path.vector, k, data, index, weights, features)
                stand_ins.append((path_moment, share))
            if self._curvature is not None:
                stand_ins += self._flat_moment(drawn_steps, r, data, steps, path_moment, sigma, features)
            post = self._fit_spread(steps, self._memory, stand_ins)
        self.w = self.config.resize * post.w_mean
        self.tau = post.tau_mean / self.config.resize
        self.alpha = post.alpha_mean
        self._after_update()

    def _two_point_rank(self, steps: Array, r: Array) -> float | None:
        """TPA's rank difference z of the pair among the told steps (H, D, p) around the M that drew
        them and their returns (H,); None when the pair is not among them."""
        assert isinstance(self.step_size, TwoPointStepSize)
        if not np.any(self.step_size.direction):
            return None
        pair = find_pair(steps, self.step_size.direction)
        return None if pair is None else rank_difference(r, *pair)

    def _centred(
        self,
        data: vb.GFAData,
        steps: Array,
        index: NDArray[np.intp],
        weights: Array,
        features: ArrayLike | None,
    ) -> vb.GFAData:
        """The fit's data for other controllers (H, D, p) of the same rollouts, such as their steps
        around a centre: ``data`` with them in place of the kept controllers."""
        if data.virtual_steps is not None:
            return data.with_controllers(steps[index])
        return self._data(steps, index, weights, features)

    def _path_moment(
        self,
        path: Array,
        k: Array,
        data: vb.GFAData,
        index: NDArray[np.intp],
        weights: Array,
        features: ArrayLike | None,
    ) -> Array:
        """The moment (D, D) of a path (D, p) in the metric of each kept rollout of the told
        controllers (H, D, p), ``sum(w) P C P^T``."""
        along = np.broadcast_to(path, k.shape)
        return self._centred(data, along, index, weights, features).step_moment()

    def _mirrored_pairs(self, steps: Array, r: Array, data: vb.GFAData) -> tuple[Array, Array, Array] | None:
        """The mirrored pairs among the told steps (H, D, p) around the M that drew them: their sums
        of the cost ``-log r`` (J,), their drawn steps (J, D, p) and the fit's features' metric
        (p, p); None without mirrored pairs (not ``mirrored``, or told controllers that are not
        the pairs `ask` gave, `asked_mirror_pairs`) or without the metric."""
        if not self.config.mirrored or data.virtual_steps is None or not asked_mirror_pairs(steps):
            return None
        h = steps.shape[0]
        half = (h + 1) // 2
        cost = -np.log(r)
        return cost[: h - half] + cost[half:], steps[: h - half], data.virtual_steps.T @ data.virtual_steps

    def _pair_regression(
        self, steps: Array, r: Array, data: vb.GFAData, path_moment: Array
    ) -> tuple[Array, Array, int] | None:
        """`pair_regression` of the `_mirrored_pairs` (None without them)."""
        pairs = self._mirrored_pairs(steps, r, data)
        return None if pairs is None else pair_regression(*pairs, path_moment)

    def _flat_moment(
        self,
        steps: Array,
        r: Array,
        data: vb.GFAData,
        kept: vb.GFAData,
        path_moment: Array | None,
        sigma: float,
        features: ArrayLike | None,
    ) -> list[tuple[Array, float]]:
        """The `PairCurvature` (or `FactorCurvature`) updated with the `_mirrored_pairs` among the
        told steps (H, D, p) around the M that drew them at unit scale (drawn at ``sigma``; TPA's
        pair, not drawn from the exploration, left out), and its flat moment at the trace of the
        ``kept`` steps' moment with the share of ``flat_share`` it earns (let through by the
        ``path_moment``, the advanced path's (D, D), under either path gate): a list of that
        one stand-in for the memory, or none yet. The moment's estimate whitens the pairs by the
        covariance that drew them, in the fit's metric; the factors read them as drawn, in the
        features' own metric (``features`` (H, T, p) as given to `tell`, or None)."""
        assert self._curvature is not None
        pairs = self._mirrored_pairs(steps, r, data)
        if pairs is not None:
            sums, drawn, metric = pairs
            if isinstance(self.step_size, TwoPointStepSize):
                sums, drawn = sums[1:], drawn[1:]
            if isinstance(self._curvature, PairCurvature):
                self._curvature.observe(sums, drawn, metric, self.exploration_covariance)
            else:
                self._curvature.observe(sums, sigma * drawn, self._features_metric(features))
        moment = self._curvature.flat_moment()
        if moment is None:
            return []
        earned_only = self.config.flat_evidence == "earned"
        share = self._curvature.evidence.share(
            self.config.flat_share, earned_only=earned_only, min_t=self.config.evidence_t
        )
        gate_from = {"none": None, "path": round(1 / self.config.path_rate), "path-from-start": 0}
        start = gate_from[self.config.flat_gate]
        if start is not None and self.iteration >= start:
            assert path_moment is not None
            moved = np.trace(path_moment) > 0.0  # a path that has not moved lies along nothing
            share *= path_gate(path_concentration(moment, path_moment)) if moved else 0.0
        return [(np.trace(kept.step_moment()) * moment, share)]

    def _features_metric(self, features: ArrayLike | None) -> Array:
        """The features' own metric ``phi^T phi / T`` (p, p): of the time features, or the mean over
        the told rollouts of their state features (H, T, p)."""
        if features is None:
            return self.features.T @ self.features / self.features.shape[0]
        phi = np.asarray(features, dtype=np.float64)
        return np.einsum("htp,htq->pq", phi, phi) / (phi.shape[0] * phi.shape[1])

    def _shift_sample_size(self, steps: Array, index: NDArray[np.intp], weights: Array) -> float:
        """mu_eff of the mean's shift for CSA, from the weights of the kept rows ``index`` of the
        told steps around the mean that drew them (H, D, p); mirrored, counting the mirrors among
        them (`mirrored_sample_size`)."""
        if not self.config.mirrored:
            return effective_sample_size(weights)
        told_weights = np.zeros(steps.shape[0])
        told_weights[index] = weights
        return mirrored_sample_size(steps, told_weights)

    def _data(
        self, k: Array, index: NDArray[np.intp], weights: Array, features: ArrayLike | None
    ) -> vb.GFAData:
        """The fit's data: the kept rows ``index`` of the controllers (H, D, p), on the time features
        or on the state features (H, T, p) their rollouts saw."""
        kept = k[index]
        if features is None:  # shared time features: the fit runs on p virtual steps, whatever T is
            return vb.GFAData.from_controllers(kept, self.features, weights, self.grouping)
        phi = check_features(features, self.n_features, k.shape[0])
        if phi.ndim != 3:
            raise ValueError(f"features given to tell must have shape (H, T, p), got {phi.shape}")
        if self.config.state_fit == "controllers":
            return vb.GFAData.from_controllers(kept, phi[index], weights, self.grouping)
        actions = np.einsum("hdp,htp->htd", kept, phi[index])
        return vb.GFAData.build(actions, phi[index], weights, self.grouping)

    @abstractmethod
    def _fit(self, data: vb.GFAData, start: Array) -> vb.GFAPosterior:
        """The model fitted to ``data`` with its prior on M around the current M, started at M =
        ``start`` (D, p) and the current W, tau and alpha."""

    @abstractmethod
    def _fit_pinned(self, data: vb.GFAData) -> vb.GFAPosterior:
        """W and tau (and alpha) fitted to centred ``data`` with M pinned at 0, for the memory."""

    def _after_update(self) -> None:
        """What a method does after its parameters are set (GrouPS may grow K)."""

    def _fit_spread(
        self, steps: vb.GFAData, memory: StepMemory, stand_ins: Sequence[tuple[Array, float]] = ()
    ) -> vb.GFAPosterior:
        """W, tau and alpha fitted, with M pinned at 0, to this iteration's ``steps`` (the kept
        rollouts around the memory's centre) remembered with the earlier iterations' at the
        memory's rate, with the ``stand_ins`` (moments (D, D) and their shares: the evolution
        path's, the flat directions'); the memory counts as one iteration's steps."""
        memory.remember(steps, stand_ins)
        data = memory.as_data(
            steps.weighted_steps, self.grouping, self.n_features, self.config.memory_shrinkage
        )
        return self._fit_pinned(data)

    def state(self) -> dict[str, Any]:
        """The base state with M, W, tau, alpha, K, the step size's state and the memory (not the
        last `posterior`, a diagnostic that the next update does not use: it is None after
        `load`)."""
        return {
            **super().state(),
            "m": self.m,
            "w": self.w,
            "tau": self.tau,
            "alpha": self.alpha,
            "latent_dim": self.latent_dim,
            "step_size": None if self.step_size is None else self.step_size.state(),
            "memory": None if self._memory is None else self._memory.state(),
            **({} if self._path is None else {"progress_path": self._path.vector}),
            **({} if self._curvature is None else {self._curvature.STATE_KEY: self._curvature.state()}),
            **(
                {"progress_curvature": self._path.curvature.state()}
                if self._path is not None and self.config.path_share == "curvature"
                else {}
            ),
        }

    def restore_state(self, state: StateReader) -> None:
        (d, p), g = self.shape, self.grouping.n_groups
        k = state.integer("latent_dim", self.latent_dim, self.max_latent_dim or self.latent_dim)
        self.m = state.array("m", (d, p))
        self.w = state.array("w", (d, k))
        self.tau = state.array("tau", (g,), positive=True)
        self.alpha = state.array("alpha", (g, k), positive=True)
        self.latent_dim = k
        if (self.step_size is None) != state.is_none("step_size"):
            raise state.error("step_size", f"must be {'null' if self.step_size is None else 'an object'}")
        if self.step_size is not None:
            self.step_size.restore(state.child("step_size"))
        self._memory = StepMemory.read_stored(state, self.config.memory, self.features, self.grouping)
        if self._path is not None:
            self._path.vector = state.array("progress_path", (d, p))
            if self.config.path_share == "curvature":
                self._path.curvature.restore(state.child("progress_curvature"))
        if self._curvature is not None:
            self._curvature.restore(state.child(self._curvature.STATE_KEY))
        self.posterior = None
        super().restore_state(state)

    def policy(self) -> dict[str, NDArray[Any]]:
        """The current parameters: M (D, p), W (D, K), tau (G,), group_of (D,), features (T, p)."""
        return {
            "M": self.m.copy(),
            "W": self.w.copy(),
            "tau": self.tau.copy(),
            "group_of": self.grouping.group_of,
            "features": self.features.copy(),
        }
