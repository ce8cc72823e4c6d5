"""The checkers of notebook 06, each with right and wrong answers."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.gp import se_ard_kernel


def test_kernel_value():
    right = se_ard_kernel(np.zeros((1, 2)), np.array([[1.0, 2.0]]), [1.0, 2.0], 2.0)[0, 0]
    assert is_correct("06.kernel-value", right)
    assert is_correct("06.kernel-value", 2 / np.e)
    assert not is_correct("06.kernel-value", 2 * np.exp(-2.5))  # forgot the length scales
    assert not is_correct("06.kernel-value", "big")


def test_far_variance():
    assert is_correct("06.far-variance", 1.6)
    assert not is_correct("06.far-variance", 1.5)
    assert not is_correct("06.far-variance", 0.1)


def test_irrelevant_inputs():
    assert is_correct("06.irrelevant-inputs", [0, 1, 3, 5])
    assert is_correct("06.irrelevant-inputs", (5, 3, 1, 0))
    assert not is_correct("06.irrelevant-inputs", [0, 1])
    assert not is_correct("06.irrelevant-inputs", [0, 1, 2, 3, 5])
    assert not is_correct("06.irrelevant-inputs", 3)
    assert not is_correct("06.irrelevant-inputs", "0135")  # a string is not a list of indices
    assert not is_correct("06.irrelevant-inputs", [0.5, 1, 3, 5])
