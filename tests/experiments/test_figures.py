"""Learning curves: one line and band per method."""

import numpy as np
import pytest

from groupps.experiments.figures import PALETTE, learning_curves, synergy_figure
from groupps.experiments.metrics import METRIC_LABELS

from .rows import rows_for


def test_learning_curves_draw_one_line_and_band_per_method():
    rows = rows_for({("x", "g"): [1.0, 2.0], ("y", "none"): [3.0, 5.0]})
    fig = learning_curves(
        rows, "m", [(("x", "g"), "X"), (("y", "none"), "Y")], title="T", ylabel="m", rollouts_per_iteration=30
    )
    (ax,) = fig.axes
    assert [line.get_label() for line in ax.get_lines()] == ["X (2 seeds)", "Y (2 seeds)"]
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), [24.0, 14.0, 4.0])
    assert len(ax.collections) == 2  # the std bands
    assert ax.get_xlabel() == "iteration (30 rollouts each)" and ax.get_title() == "T"
    with pytest.raises(ValueError, match="no results for z"):
        learning_curves(rows, "m", [(("z", "g"), "Z")], title="T", ylabel="m", rollouts_per_iteration=30)


def test_synergy_figure_orders_rows_by_group_and_draws_boundaries():
    w = np.arange(10.0).reshape(5, 2)
    fig = synergy_figure(w, [1, 0, 1, 0, 2], ["a", "b", "c", "d", "e"], title="W")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["b", "d", "a", "c", "e"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2"]
    np.testing.assert_array_equal(ax.images[0].get_array(), np.abs(w[[1, 3, 0, 2, 4]]))
    boundaries = sorted(line.get_ydata()[0] for line in ax.get_lines())
    assert boundaries == [1.5, 3.5]
    assert ax.get_xlabel() == "factor" and fig.axes[1].get_ylabel() == "|W|"


def test_lines_take_the_colour_blind_safe_palette_then_change_style_and_the_legend_is_outside():
    methods = [((f"a{i}", "g"), f"A{i}") for i in range(10)]
    rows = rows_for({key: [1.0, 2.0] for key, _ in methods})
    fig = learning_curves(rows, "m", methods, title="T", ylabel="m (units)", rollouts_per_iteration=30)
    (ax,) = fig.axes
    lines = ax.get_lines()
    assert [line.get_color() for line in lines[:8]] == list(PALETTE)
    assert lines[8].get_color() == PALETTE[0] and lines[8].get_linestyle() == "--"
    assert ax.get_legend() is None and len(fig.legends) == 1  # one legend, outside the axes
    assert fig.legends[0].get_texts()[0].get_text() == "A0 (2 seeds)"


def test_every_recorded_metric_has_an_axis_label_with_its_unit():
    from groupps.experiments.runner import columns
    from groupps.tasks import make_task

    recorded = {name for task in ("bimanual", "synergy", "valley-36") for name in columns(make_task(task))}
    for metric in recorded - {"task", "algorithm", "grouping", "profile", "seed", "iteration", "rollouts"}:
        assert metric in METRIC_LABELS and METRIC_LABELS[metric].endswith(")"), metric
