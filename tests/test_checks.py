"""Checks of scalar settings: integers, positive and finite numbers, NumPy's included, and the error
that names the setting."""

import numpy as np
import pytest

from groupps.checks import check_choice, check_finite, check_integer, check_positive


def test_integers_of_python_and_numpy_pass_and_others_are_named():
    for value in (3, 3.0, np.int64(3), np.float64(3.0)):
        check_integer("rollouts", value)
    check_integer("seed", 0, minimum=0)
    for value in (0, 2.5, True, np.nan, np.inf, "3", None):
        with pytest.raises(ValueError, match="rollouts must be an integer >= 1, got"):
            check_integer("rollouts", value)


def test_positive_numbers_pass_and_others_are_named():
    for value in (0.1, 2, np.float64(1e-300), np.int64(4)):
        check_positive("variance", value)
    for value in (0.0, -1.0, np.nan, np.inf, True, "1"):
        with pytest.raises(ValueError, match="variance must be finite and > 0, got"):
            check_positive("variance", value)


def test_finite_numbers_pass_and_others_are_named():
    for value in (0, -2.5, np.float64(-1e300), np.int64(-4)):
        check_finite("shift", value)
    for value in (np.nan, np.inf, -np.inf, True, "1", None):
        with pytest.raises(ValueError, match="shift must be a finite number, got"):
            check_finite("shift", value)


def test_a_choice_names_the_choices():
    check_choice("weights", "rank", ("returns", "rank"))
    with pytest.raises(ValueError, match="weights must be 'returns' or 'rank', got 'softmax'"):
        check_choice("weights", "softmax", ("returns", "rank"))
