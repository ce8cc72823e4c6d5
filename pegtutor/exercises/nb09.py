"""Checkers for the exercises of ``09_constrained_costs.ipynb``."""

from __future__ import annotations

import numpy as np
from scipy.stats import norm

from pegtutor.costs import figure_3_3_cost
from pegtutor.exercises import exercise

#: the setting of exercise 09.3 (key 09.optimum-moves): Fig 3-3's cost with the right penalty moved in and doubled
OPTIMUM_SETTING = {"penalties": (-2.0, 0.8), "iota": 2.0}


def _argmin_3_3(**kwargs) -> float:
    xs = np.linspace(-4, 4, 8001)
    return float(xs[np.argmin(figure_3_3_cost(**kwargs)(xs[:, None]))])


@exercise(
    "09.optimum-moves",
    hint="evaluate figure_3_3_cost(penalties=(-2.0, 0.8), iota=2.0) on "
    "np.linspace(-4, 4, 8001)[:, None] and take the argmin.",
    kind="compute",
)
def _optimum(answer: object) -> tuple[bool, str]:
    right = _argmin_3_3(**OPTIMUM_SETTING)
    value = float(answer)
    if abs(value - right) <= 0.02:
        return True, (
            f"The optimum sits at {right:.2f}: moved closer and heavier, the penalty pushes it "
            "further from the goal's 0 than in Fig 3-3 (-0.23)."
        )
    if abs(value - _argmin_3_3()) <= 0.02:
        return False, "that is the minimum of Fig 3-3 as drawn; move the penalty to 0.8, iota 2."
    return False, f"{value:.2f} is not where this cost is lowest."


@exercise(
    "09.collision-probability",
    hint="the block touches the wall when its centre is within 0.05 m of x = 0.45 and below "
    "y = 0.645; x and y are independent here, so multiply two normal probabilities.",
    kind="compute",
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


# -- build it: the expected constrained cost (Eq 3-20) -------------------------------------------
def expected_constrained_reference(m, S, goals, penalties) -> float:
    """``E[c(x)]`` of Eq 3-20 for ``x ~ N(m, S)``, by :class:`pegtutor.costs.ConstrainedCost`.

    ``goals`` is a list of ``(z, Sigma)`` and ``penalties`` a list of ``(z, Sigma, iota)``:
    centres ``z`` (D,), width matrices ``Sigma`` (D, D) (the bump's ``W`` is ``Sigma^-1``)
    and weights ``iota >= 0``.  The reference of exercise 09.expected-constrained; taught in
    ``09_constrained_costs.ipynb``.
    """
    from pegtutor.costs import Bump, ConstrainedCost

    cost = ConstrainedCost(
        [Bump(tuple(np.ravel(z)), np.asarray(W, dtype=float)) for z, W in goals],
        [Bump(tuple(np.ravel(z)), np.asarray(W, dtype=float), weight=i) for z, W, i in penalties],
    )
    return float(cost.expected(np.asarray(m, dtype=float), np.asarray(S, dtype=float)).mean)


# State dimensions: Fig 3-3's 1-D cost, the obstacle scene's D = 2, and D = 3.
CONSTRAINED_SIZES = (1, 2, 3, 2)


def _constrained_case(rng: np.random.Generator, D: int):
    from pegtutor.exercises._mistakes import spd

    goals = [(rng.uniform(-0.5, 0.5, size=D), spd(rng, D, 0.2)) for _ in range(rng.integers(1, 3))]
    penalties = [
        (rng.uniform(-0.8, 0.8, size=D), spd(rng, D, 0.05), float(rng.uniform(0.5, 4.0)))
        for _ in range(rng.integers(2, 4))
    ]
    m = rng.uniform(-0.5, 0.5, size=D)
    S = spd(rng, D, float(rng.uniform(0.01, 0.1)))
    return (
        f"a state of D = {D}, {len(goals)} goal(s), {len(penalties)} penalties",
        m,
        S,
        goals,
        penalties,
    )


def _bump_expectation(m, S, z, Sigma, det=True):
    W = np.linalg.inv(Sigma)
    IS = np.eye(len(m)) + S @ W
    d = m - z
    e = np.exp(-0.5 * d @ W @ np.linalg.solve(IS, d))
    return e / np.sqrt(np.linalg.det(IS)) if det else e


@exercise(
    "09.expected-constrained",
    hint="each bump b(x) = exp(-1/2 (x - z)^T Sigma^-1 (x - z)) has E[b] = |I + S W|^-1/2 "
    "exp(-1/2 (m - z)^T W (I + S W)^-1 (m - z)), W = Sigma^-1; then E[c] = -sum_k E[b_k] "
    "+ sum_j iota_j E[b_j].",
    kind="implement",
    reference="pegtutor.exercises.nb09.expected_constrained_reference",
    refuses=(
        "pegtutor.exercises.nb09.expected_constrained_reference",
        "pegtutor.costs.ConstrainedCost.expected",
        "pegtutor.costs.ConstrainedCost.cost",
        "pegtutor.costs.Bump.__call__",
        "pegtutor.costs.expected_bump",
        "pegtutor.costs.expected_bump_unchecked",
        "pegtutor.costs.expected_bump_product",
    ),
)
def _expected_constrained(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function expected_constrained itself (no brackets)")
    cases = []
    for D in CONSTRAINED_SIZES:
        text, m, S, goals, penalties = _constrained_case(rng, D)
        want = expected_constrained_reference(m, S, goals, penalties)
        g = [_bump_expectation(m, S, z, W) for z, W in goals]
        p = [_bump_expectation(m, S, z, W) for z, W, _ in penalties]
        iota = np.array([i for *_, i in penalties])
        g0 = [_bump_expectation(m, S, z, W, det=False) for z, W in goals]
        p0 = [_bump_expectation(m, S, z, W, det=False) for z, W, _ in penalties]
        at_mean = (
            [_bump_expectation(m, 0 * S, z, W) for z, W in goals],
            [_bump_expectation(m, 0 * S, z, W) for z, W, _ in penalties],
        )
        mistakes = {
            "the penalties have the wrong sign: subtracting iota_j c-_j with c-_j = -b_j "
            "ADDS iota_j E[b_j].": -sum(g) - iota @ p,
            "the weights iota_j are missing from the penalties.": -sum(g) + sum(p),
            "the goals have the wrong sign: c+_k = -b_k is a well, so each goal contributes "
            "-E[b_k].": sum(g) + iota @ p,
            "the determinant factor |I + S W|^-1/2 of each bump's expectation is missing.": -sum(g0)
            + iota @ p0,
            "that is the cost at the mean, c(m): the state's covariance S must enter.": -sum(
                at_mean[0]
            )
            + iota @ at_mean[1],
        }
        cases.append((text, (m, S, goals, penalties), want, mistakes))
    return judge(fn, cases, "expected_constrained", rtol=1e-6, atol=1e-10)


def penalty_tradeoff(
    expected_cost=None,
    width: float = 0.1,
    iota: float = 2.0,
    spread: float = 0.15,
) -> tuple[float, float]:
    """The 1-D trade-off of notebook 09: ``(best mean, P(x > 0.25) there)``.

    A goal at 0 (width 0.5), a wall occupying ``x >= 0.25`` and one penalty bump on it at
    0.35 with ``width`` and weight ``iota``; the state is ``N(mu, spread^2)``.  ``mu`` minimises
    the expected cost (computed by ``expected_cost(m, S, goals, penalties)``, the package's by
    default) over ``[-1, 0.35]``; the second number is the predicted probability of being
    inside the wall, ``P(x > 0.25)``.  Taught in ``09_constrained_costs.ipynb``.
    """
    from scipy.optimize import minimize_scalar
    from scipy.stats import norm

    if expected_cost is None:
        expected_cost = expected_constrained_reference
    goals = [(np.array([0.0]), np.array([[0.5**2]]))]
    penalties = [(np.array([0.35]), np.array([[width**2]]), iota)]
    S = np.array([[spread**2]])
    res = minimize_scalar(
        lambda mu: expected_cost(np.array([mu]), S, goals, penalties),
        bounds=(-1.0, 0.35),
        method="bounded",
        options={"xatol": 1e-6},
    )
    mu = float(res.x)
    return mu, float(norm.sf((0.25 - mu) / spread))


@exercise(
    "09.penalty-tradeoff",
    hint="use penalty_tradeoff(width=0.1, iota=2.0) from pegtutor.exercises.nb09, or minimise "
    "your expected_constrained over mu yourself; P = norm.sf((0.25 - mu) / 0.15).",
    kind="compute",
    points=2,
)
def _penalty_tradeoff(answer: object) -> tuple[bool, str]:
    mu, p = penalty_tradeoff(width=0.1, iota=2.0)
    value = float(answer)
    if not 0 <= value <= 1:
        raise ValueError("a probability lies between 0 and 1")
    if abs(value - p) <= 0.0005:
        return True, (
            f"P = {p:.4f} at mu = {mu:.3f}: between the narrow penalty (which barely moves the "
            "plan) and the wide one (which keeps it far from the goal as well as the wall)."
        )
    return False, f"{value:.4f} is not P(x > 0.25) at the best mean for width 0.1, iota 2."
