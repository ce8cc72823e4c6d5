"""Checkers for the exercises of ``06_gaussian_processes.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise


@exercise(
    "06.kernel-value",
    hint="k = alpha^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2): here each dimension "
    "contributes (difference / length scale)^2.",
)
def _kernel_value(answer: object) -> tuple[bool, str]:
    # alpha^2 = 2, l = (1, 2), x = (0, 0), x' = (1, 2): 2 exp(-(1 + 1) / 2) = 2 / e
    right = 2.0 * np.exp(-0.5 * ((1 / 1) ** 2 + (2 / 2) ** 2))
    value = float(answer)
    if abs(value - right) < 1e-4:
        return True, f"k = 2/e = {right:.4f}: one length scale away in every direction."
    return False, f"{value:.4f} is not k(x, x') for these hyperparameters."


@exercise(
    "06.far-variance",
    hint="Far from the data k_* is zero, so Eq 3-10 keeps only k_** and the noise term.",
)
def _far_variance(answer: object) -> tuple[bool, str]:
    # alpha^2 = 1.5, sigma^2 = 0.1: far from the data var[y*] = 1.5 + 0.1
    value = float(answer)
    if abs(value - 1.6) < 1e-6:
        return True, "Far from the data the GP falls back to its prior: alpha^2 + sigma^2."
    if abs(value - 1.5) < 1e-6:
        return False, "That is the variance of the latent f; the question asks about y."
    return False, f"{value} is not the variance of y far from all data."


@exercise(
    "06.irrelevant-inputs",
    hint="Write the puck's velocity update: the change of the x-velocity depends on the "
    "x-velocity and the x-force only.",
)
def _irrelevant_inputs(answer: object) -> tuple[bool, str]:
    # Inputs (x_c, y_c, xdot_c, ydot_c, u_x, u_y); output Delta xdot_c depends on xdot_c, u_x.
    right = {0, 1, 3, 5}
    if isinstance(answer, str):
        raise TypeError("give a list of input indices, e.g. [0, 2], not a string")
    try:
        values = [float(i) for i in answer]
    except TypeError:
        raise TypeError("give a list of input indices, e.g. [0, 2]") from None
    if not all(v == int(v) for v in values):
        raise ValueError("input indices are whole numbers 0..5")
    given = {int(v) for v in values}
    if given == right:
        return True, "Positions, the other velocity and the other force: all switched off."
    missing, extra = sorted(right - given), sorted(given - right)
    return False, f"missing {missing}, wrongly included {extra}."
