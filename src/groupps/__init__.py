"""groupps: sample-efficient policy search in sparse latent spaces (GrouPS and baselines)."""

from groupps.algorithms.base import Optimizer
from groupps.algorithms.groups import GrouPS
from groupps.algorithms.vb import GFAPosterior, fit_group_factor_analysis
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping
from groupps.tasks import BimanualReaching, SynergyTask, make_task

__version__ = "0.2.0"

__all__ = [
    "BimanualReaching",
    "GFAPosterior",
    "GrouPS",
    "Grouping",
    "Optimizer",
    "SynergyTask",
    "fit_group_factor_analysis",
    "gaussian_time_features",
    "make_task",
]
