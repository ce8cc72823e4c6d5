"""Checkers for the exercises of ``09_constrained_costs.ipynb``."""

from __future__ import annotations

import numpy as np
from scipy.stats import norm

from pegtutor.costs import figure_3_3_cost
from pegtutor.exercises import exercise


@exercise(
    "09.optimum-moves",
    hint="evaluate figure_3_3_cost() on np.linspace(-4, 4, 8001)[:, None] and take the argmin.",
)
def _optimum(answer: object) -> tuple[bool, str]:
    xs = np.linspace(-4, 4, 8001)
    cost = figure_3_3_cost()
    right = float(xs[np.argmin(cost(xs[:, None]))])
    value = float(answer)
    if abs(value - right) <= 0.02:
        return True, (
            f"The optimum sits at {right:.2f}, not at the goal's 0: the penalty at +1 pushes "
            "it away (the source's remark on Fig 3-3)."
        )
    return False, f"{value:.2f} is not where the solid curve is lowest."


@exercise(
    "09.collision-probability",
    hint="the block touches the wall when its centre is within 0.05 m of x = 0.45 and below "
    "y = 0.645; x and y are independent here, so multiply two normal probabilities.",
)
def _collision(answer: object) -> tuple[bool, str]:
    sd = 0.03
    p_y = norm.cdf((0.645 - 0.7) / sd)
    p_x = norm.cdf(0.05 / sd) - norm.cdf(-0.05 / sd)
    right = float(p_x * p_y)
    value = float(answer)
    if not 0 <= value <= 1:
        raise ValueError("a probability lies between 0 and 1")
    if abs(value - right) <= 0.005:
        return True, f"P = {right:.3f}: small, but not zero -- the source's closing remark."
    return False, f"{value:.3f} is not the probability that the block overlaps the wall."
