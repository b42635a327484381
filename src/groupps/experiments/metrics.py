"""What the metrics runs record mean: their axis labels with units, and which way is better."""

METRIC_LABELS = {
    "summed_distance": "summed tip-to-goal distance (length units, arm reach 6)",
    "relative_error": "relative error E (0 at the optimum, 1 at the start)",
    "regret": "regret 5 - R (points of the 5-point return)",
    "negative_return": "negative episode return (reward units)",
    "policy_return": "return of the mean policy (reward units)",
    "mean_return": "mean training return of the rollouts (reward units)",
    "exploration_rms": "RMS exploration of the controllers (controller units)",
    "head_height_min": "lowest head height (m)",
    "left_foot_lift_max": "highest lift of the left sole (m)",
    "right_foot_lift_max": "highest lift of the right sole (m)",
    "left_foot_lift_end": "left sole's lift at the end (m)",
    "support_offset_end": "centre of mass from the right sole at the end (m)",
}
"""Axis labels, with units, of the metrics runs record (the mean policy's unless named otherwise)."""


def metric_label(metric: str) -> str:
    """The axis label of a recorded metric (its name, spaced, for one not in `METRIC_LABELS`)."""
    return METRIC_LABELS.get(metric, metric.replace("_", " "))


HIGHER_IS_BETTER = frozenset(
    {"policy_return", "mean_return", "head_height_min", "left_foot_lift_max", "left_foot_lift_end"}
)
"""The recorded metrics where higher is better; lower is better for every other (each task's own
metric among them)."""


def better(metric: str) -> str:
    """``"lower"`` or ``"higher"``: which way ``metric`` is better."""
    return "higher" if metric in HIGHER_IS_BETTER else "lower"
