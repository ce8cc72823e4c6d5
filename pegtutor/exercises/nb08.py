"""Checkers for the exercises of ``08_pilco.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.costs import SaturatingCost
from pegtutor.exercises import exercise

A = np.array([[-1.0, 0.0, -0.5, 0.0], [0.0, -1.0, 0.0, -0.5]])
S = np.diag([0.01, 0.02, 0.03, 0.04])


@exercise(
    "08.command-covariance",
    hint="for u = A x + b and x ~ N(m, S), Cov[u] = A S A^T (Eq 3-11); b does not matter.",
    kind="compute",
)
def _command_covariance(answer: object) -> tuple[bool, str]:
    a = np.asarray(answer, dtype=float)
    right = A @ S @ A.T
    if a.shape != (2, 2):
        raise ValueError(f"Cov[u] is a 2 x 2 matrix, got shape {a.shape}")
    if np.allclose(a, right, atol=1e-9):
        return True, "Cov[u] = A S A^T: the command is as uncertain as the state it reads."
    if np.allclose(a, A @ A.T, atol=1e-9):
        return False, "that is A A^T: the state's covariance S is missing."
    return False, "not A S A^T."


def _crossover(width: float) -> float:
    """The distance beyond which spread 0.3 has a lower E[c] than spread 0.01 (1-D)."""
    from scipy.optimize import brentq

    cost = SaturatingCost([0.0], width)

    def gap(d: float) -> float:
        wide = cost.expected(np.array([d]), np.array([[0.3**2]])).mean
        sharp = cost.expected(np.array([d]), np.array([[0.01**2]])).mean
        return wide - sharp

    return float(brentq(gap, 0.01, 4 * width))


@exercise(
    "08.spread-that-explores",
    hint="with c = SaturatingCost([0.0], 0.4), find where c.expected([d], [[0.3**2]]).mean "
    "equals c.expected([d], [[0.01**2]]).mean (scipy.optimize.brentq, or a fine grid of d).",
    kind="compute",
)
def _spread(answer: object) -> tuple[bool, str]:
    value = float(answer)
    right = _crossover(0.4)
    if abs(value - right) <= 0.01:
        return True, (
            f"d = {right:.3f} m: beyond it the spread-out prediction is cheaper, because some "
            "of its mass reaches the target; nearer, certainty pays. A wider cost moves the "
            "crossover out."
        )
    if abs(value - _crossover(0.25)) <= 0.01:
        return False, "that is the crossover for the width 0.25 m of the figure; use 0.4 m."
    return False, f"at d = {value} the two expected costs are not equal."


# (D state dimensions, P policy parameters): the puck's D = 4 and two others.
GRADIENT_SIZES = ((4, 3), (2, 5), (6, 1))


@exercise(
    "08.gradient-rule",
    hint="dE/dpsi = dE/dm dm/dpsi + sum_ij dE/dS_ij dS_ij/dpsi: a dot product plus a double sum.",
    kind="implement",
    points=1,
    refuses=("pegtutor.pilco._td",),
    may_call=("numpy.einsum", "numpy.tensordot"),
)
def _gradient_rule(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(answer):
        raise TypeError("give a function chain(dE_dm, dE_dS, dm, dS) returning dE/dpsi")
    cases = []
    for D, P in GRADIENT_SIZES:
        dE_dm, dm = rng.normal(size=D), rng.normal(size=(D, P))
        G = rng.normal(size=(D, D))
        dE_dS = (G + G.T) / 2
        dS = rng.normal(size=(D, D, P))
        dS = (dS + dS.transpose(1, 0, 2)) / 2
        mean_term = dE_dm @ dm
        cov_term = np.einsum("ij,ijp->p", dE_dS, dS)
        mistakes = {
            "the covariance's term sum_ij dE/dS_ij dS_ij/dpsi is missing.": mean_term,
            "the mean's term dE/dm dm/dpsi is missing.": cov_term,
            "the covariance's term counts only the diagonal S_ii; the sum runs over all "
            "entries i, j.": mean_term + np.einsum("ii,iip->p", dE_dS, dS),
            "the covariance's term is doubled; with symmetric derivatives no factor 2 is "
            "needed.": mean_term + 2 * cov_term,
        }
        cases.append(
            (f"D = {D}, P = {P} parameters", (dE_dm, dE_dS, dm, dS), mean_term + cov_term, mistakes)
        )
    ok, message = judge(answer, cases, "dE/dpsi", rtol=1e-8, atol=1e-10)
    if ok:
        message = "That is Eq 3-19, the sum over t of which is dJ/dpsi."
    return ok, message


def _pit_reach() -> float:
    """The first x > 0 where the pit's potential rise equals u_max x (a position-only policy
    can never get past it from rest at the bottom)."""
    from scipy.optimize import brentq

    from pegtutor.puck import PitEnv

    env = PitEnv()

    def gap(x):
        return float(env.potential(x) - env.potential(0.0)) - env.u_max * x

    return float(brentq(gap, 0.01, env.pit_width))


@exercise(
    "08.pit-reach",
    hint="with env = PitEnv(), find the first x > 0 where env.potential(x) - env.potential(0) "
    "equals env.u_max * x (scipy.optimize.brentq between 0.01 and 0.15, or a fine grid).",
    kind="compute",
)
def _pit(answer: object) -> tuple[bool, str]:
    value = float(answer)
    right = _pit_reach()
    if abs(value - right) <= 0.01:
        return True, (
            f"x = {right:.3f} m: beyond it the wall rises faster than any position-only push can "
            "pay for, so the puck must bring momentum (a velocity feedback) to get out."
        )
    if abs(value - 0.444) <= 0.01:
        return False, "that is where the potential falls back below the line: the first crossing."
    return False, f"at x = {value} the potential rise and u_max x do not meet."


# -- build it: the expected saturating cost (Eq 3-18) and one propagation step -----------------
def expected_saturating_reference(m, S, target, width) -> float:
    """``E[1 - exp(-|x - z|^2 / sigma_c^2)]`` for ``x ~ N(m, S)`` (Eq 3-18), by pegtutor.

    ``m`` (D,), ``S`` (D, D), ``target`` z (D,), ``width`` sigma_c > 0.  The reference of
    exercise 08.expected-saturating; taught in ``08_pilco.ipynb``.
    """
    return float(SaturatingCost(target, width).expected(m, S).mean)


# State dimensions: the notebook's 1-D table, the puck's D = 4, and two others.
SATURATING_SIZES = (1, 4, 2, 3)


def _saturating_case(rng: np.random.Generator, D: int):
    from pegtutor.exercises._mistakes import spd

    width = float(rng.uniform(0.2, 0.6))
    target = rng.uniform(-0.5, 0.5, size=D)
    m = target + rng.normal(scale=0.4, size=D)
    S = spd(rng, D, float(rng.uniform(0.005, 0.08)))
    return f"a state of D = {D}, width {width:.2f}", m, S, target, width


@exercise(
    "08.expected-saturating",
    hint="exp(-d^2/sigma_c^2) is a bump with W = (2/sigma_c^2) I; E = 1 - |I + S W|^-1/2 "
    "exp(-1/2 (m - z)^T W (I + S W)^-1 (m - z)).",
    kind="implement",
    reference="pegtutor.exercises.nb08.expected_saturating_reference",
    refuses=(
        "pegtutor.exercises.nb08.expected_saturating_reference",
        "pegtutor.costs.SaturatingCost.expected",
        "pegtutor.costs.SaturatingCost.cost",
        "pegtutor.costs.expected_bump",
        "pegtutor.costs._expected_bump",
        "pegtutor.costs.expected_bump_product",
    ),
)
def _expected_saturating(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function expected_saturating itself (no brackets)")
    cases = []
    for D in SATURATING_SIZES:
        text, m, S, target, width = _saturating_case(rng, D)
        want = expected_saturating_reference(m, S, target, width)
        d = m - target
        eye = np.eye(len(m))

        def bump(W, det=True, S=S, d=d, eye=eye):
            IS = eye + S @ W
            e = np.exp(-0.5 * d @ W @ np.linalg.solve(IS, d))
            return e / np.sqrt(np.linalg.det(IS)) if det else e

        W = 2 / width**2 * eye
        mistakes = {
            "that is the cost at the mean, c(m): the state's covariance S must enter.": 1
            - np.exp(-d @ d / width**2),
            "the determinant factor |I + S W|^-1/2 is missing.": 1 - bump(W, det=False),
            "that is PILCO's papers' cost exp(-d^2 / (2 sigma_c^2)); the source (and pegtutor) "
            "writes exp(-d^2 / sigma_c^2), so W = 2 / sigma_c^2.": 1 - bump(eye / width**2),
            "that is E[exp(-d^2/sigma_c^2)]; the cost is 1 minus it.": bump(W),
        }
        cases.append((text, (m, S, target, width), want, mistakes))
    return judge(fn, cases, "expected_saturating", rtol=1e-6, atol=1e-10)


def propagate_reference(gp, A, b, m, S) -> tuple[np.ndarray, np.ndarray]:
    """One step ``N(m, S) -> N(m', S')`` for the policy ``u = A x + b`` (Eq 3-11, 3-13, 3-14).

    By :func:`pegtutor.pilco.propagate` with an unsquashed :class:`LinearPolicy`.  ``gp`` models
    ``Delta = x' - x`` from ``(x, u)``; ``A`` (F, D), ``b`` (F,), ``m`` (D,), ``S`` (D, D).
    The reference of exercise 08.propagate; taught in ``08_pilco.ipynb``.
    """
    from pegtutor.pilco import propagate
    from pegtutor.policies import LinearPolicy

    m1, S1, *_ = propagate(gp, LinearPolicy(A, b), np.asarray(m, float), np.asarray(S, float))
    return m1, S1


# (D state dimensions, F commands, n transitions): the notebook's puck (D = 4, F = 2) and two
# other shapes, so that a step hard-coded to one of them fails on the others.
PROPAGATE_SIZES = ((4, 2, 20), (2, 1, 12), (3, 1, 15))


def _propagate_case(rng: np.random.Generator, D: int, F: int, n: int):
    from pegtutor.exercises._mistakes import spd
    from pegtutor.gp import GaussianProcess

    Xu = rng.uniform(-1, 1, size=(n, D + F))
    M = rng.normal(scale=0.3, size=(D + F, D))
    Y = np.sin(Xu @ M) + 0.02 * rng.normal(size=(n, D))
    gp = GaussianProcess().set_data(Xu, Y)
    gp.lengthscales = rng.uniform(0.8, 2.0, size=(D, D + F))
    gp.signal_var = rng.uniform(0.1, 0.5, size=D)
    gp.noise_var = rng.uniform(1e-3, 1e-2, size=D)
    A = rng.normal(scale=0.5, size=(F, D))
    b = rng.normal(scale=0.2, size=F)
    m = rng.uniform(-0.5, 0.5, size=D)
    S = spd(rng, D, 0.05)
    return f"a GP on n = {n} transitions, D = {D}, F = {F}", gp, A, b, m, S


@exercise(
    "08.propagate",
    hint="joint mean [m, A m + b], joint covariance [[S, S A^T], [A S, A S A^T]]; "
    "mm = moment_match(gp, joint mean, joint covariance); then m + mm.mean and "
    "S + mm.cov + C + C^T with C = mm.cross_cov[:D].",
    kind="implement",
    reference="pegtutor.exercises.nb08.propagate_reference",
    refuses=(
        "pegtutor.exercises.nb08.propagate_reference",
        "pegtutor.pilco.propagate",
        "pegtutor.pilco.rollout",
        "pegtutor.pilco._gp_step",
        "pegtutor.pilco._propagate_angles",
        "pegtutor.pilco.simulate_gp",
    ),
    may_call=("pegtutor.moment_matching.moment_match",),
)
def _propagate(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge
    from pegtutor.moment_matching import moment_match

    if not callable(fn):
        raise TypeError("give your function propagate_step itself (no brackets)")
    cases = []
    for D, F, n in PROPAGATE_SIZES:
        text, gp, A_, b_, m, S_ = _propagate_case(rng, D, F, n)
        D = len(m)
        m1, S1 = propagate_reference(gp, A_, b_, m, S_)
        mt = np.concatenate([m, A_ @ m + b_])
        St = np.block([[S_, S_ @ A_.T], [A_ @ S_, A_ @ S_ @ A_.T]])
        mm = moment_match(gp, mt, St)
        C = mm.cross_cov[:D]
        St0 = St.copy()
        St0[:D, D:] = 0
        St0[D:, :D] = 0
        mm0 = moment_match(gp, mt, St0)
        C0 = mm0.cross_cov[:D]
        # Eq 3-15 as the source writes it: Cov[x, u] Sigma_u^-1 Cov[u, Delta]
        C15 = S_ @ A_.T @ np.linalg.solve(A_ @ S_ @ A_.T, mm.cross_cov[D:])
        mistakes = {
            "the covariance lacks Cov[x_t, Delta] + Cov[Delta, x_t] (Eq 3-14): x_t and its "
            "change are correlated.": (m1, S_ + mm.cov),
            "the covariance lacks Sigma_t itself: x_t+1 = x_t + Delta, so Sigma_t + Sigma_Delta "
            "+ ...": (m1, mm.cov + C + C.T),
            "the joint Gaussian of (x, u) treats u as independent of x: its off-diagonal "
            "blocks are Cov[x, u] = S A^T (Eq 3-11).": (m + mm0.mean, S_ + mm0.cov + C0 + C0.T),
            "that uses Eq 3-15, Cov[x, u] Sigma_u^-1 Cov[u, Delta], which keeps only the "
            "dependence through u; use the first D rows of mm.cross_cov.": (
                m1,
                S_ + mm.cov + C15 + C15.T,
            ),
            "the mean is the change alone: mu_t+1 = mu_t + mu_Delta (Eq 3-13).": (mm.mean, S1),
        }
        cases.append((text, (gp, A_, b_, m, S_), (m1, S1), mistakes))
    return judge(
        fn, cases, "propagate_step", unpack=("the next mean", "the next covariance"), rtol=1e-6
    )
