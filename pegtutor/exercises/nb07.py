"""Checkers for the exercises of ``07_moment_matching.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.exercises import exercise


@exercise(
    "07.q-value",
    hint="q_i = alpha^2 / sqrt(s^2 / l^2 + 1) exp(-1/2 (x_i - m)^2 / (s^2 + l^2)) in one "
    "dimension (Eq 3-16).",
)
def _q_value(answer: object) -> tuple[bool, str]:
    # alpha^2 = 1, l^2 = 1, s^2 = 3, x_i - m = 2: 1/2 exp(-1/2)
    right = 1.0 / np.sqrt(3.0 / 1.0 + 1.0) * np.exp(-0.5 * 4.0 / (3.0 + 1.0))
    value = float(answer)
    if abs(value - right) < 1e-4:
        return True, f"q = {right:.4f}: the input's spread widens the kernel to s^2 + l^2."
    if abs(value - np.exp(-0.5 * 4.0)) < 1e-4:
        return False, "That is k(x_i, m): the uncertain input changes both factors."
    return False, f"{value:.4f} is not q_i for these numbers."


@exercise(
    "07.correlation",
    hint="corr = Cov[x, y] / sqrt(Var[x] Var[y]): use mm.cross_cov, s^2 and mm.cov.",
)
def _correlation(answer: object) -> tuple[bool, str]:
    from pegtutor.moment_matching import moment_match
    from pegtutor.widgets.moment_matching import fig_3_2_gp

    mm = moment_match(fig_3_2_gp(), [0.6], [[0.35**2]])
    right = mm.cross_cov[0, 0] / np.sqrt(0.35**2 * mm.cov[0, 0])
    value = float(answer)
    if abs(value - right) < 1e-3:
        return True, f"corr = {right:.3f}: a Gaussian over (x, y) needs this number too."
    return False, f"{value:.3f} is not the correlation of x and y."


@exercise(
    "07.total-variance",
    hint="Var[y] = Var_x[m_f(x)] + E_x[var(x)]: the spread of the means plus the mean of "
    "the variances.",
)
def _total_variance(answer: object) -> tuple[bool, str]:
    from pegtutor.moment_matching import moment_match
    from pegtutor.widgets.moment_matching import fig_3_2_gp

    right = float(moment_match(fig_3_2_gp(), [0.6], [[0.35**2]]).cov[0, 0])
    value = float(answer)
    if abs(value - right) < 0.03 * right:
        return True, f"Monte Carlo {value:.4f} against the exact {right:.4f}."
    return False, f"{value:.4f} is too far from Var[y]: did you add both parts?"
