"""Checkers for the exercises of ``08_pilco.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.costs import SaturatingCost
from pegtutor.exercises import exercise
from pegtutor.exercises.guard import unwatched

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
    refuses=("pegtutor.pilco.propagation._td",),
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
        "pegtutor.costs.expected_bump_unchecked",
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
        "pegtutor.pilco.propagation._gp_step",
        "pegtutor.pilco.propagation._propagate_angles",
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


# -- assemble it: J(psi) from the learner's own step and expected cost ---------------------------
class _Watched:
    """A reference function that counts how often the learner's code calls it."""

    def __init__(self, fn, limit: int = 10_000):
        self.fn, self.calls, self.limit = fn, 0, limit

    def __call__(self, *args):
        self.calls += 1
        if self.calls > self.limit:
            raise RuntimeError(f"called more than {self.limit} times")
        return unwatched(self.fn)(*args)  # the piece handed over is pegtutor's, not refused


def predicted_cost_reference(
    gp, A, b, m0, S0, target, width, T, propagate_step=None, expected_saturating=None
) -> float:
    """``J = sum_{t=0}^{T} E[c(x_t)]`` (Eq 3-7) for ``u = A x + b`` by :func:`pegtutor.pilco.rollout`.

    The reference of exercise 08.predicted-cost (the two functions are accepted for the
    exercise's signature and not used); taught in ``08_pilco.ipynb``.
    """
    from pegtutor.pilco import rollout
    from pegtutor.policies import LinearPolicy

    cost = SaturatingCost(target, width)
    m0, S0 = np.asarray(m0, float), np.asarray(S0, float)
    return float(rollout(gp, LinearPolicy(A, b), cost, m0, S0, int(T)).J)


def _cost_chain(gp, A, b, m0, S0, target, width, T):
    """Means, covariances and expected costs of t = 0..T by the references (for the mistakes)."""
    ms, Ss = [m0], [S0]
    for _ in range(T):
        m1, S1 = propagate_reference(gp, A, b, ms[-1], Ss[-1])
        ms.append(m1)
        Ss.append(S1)
    E = [expected_saturating_reference(m, S, target, width) for m, S in zip(ms, Ss, strict=True)]
    return ms, Ss, np.array(E)


@exercise(
    "08.predicted-cost",
    hint="m, S = m0, S0; J = expected_saturating(m, S, target, width) (t = 0 counts); then T "
    "times: m, S = propagate_step(gp, A, b, m, S); J += expected_saturating(m, S, target, width).",
    kind="assemble",
    reference="pegtutor.exercises.nb08.predicted_cost_reference",
    may_call=("the propagate_step and expected_saturating you are given",),
    refuses=(
        "pegtutor.exercises.nb08.predicted_cost_reference",
        "pegtutor.pilco.rollout",
        "pegtutor.pilco.propagate: chain the propagate_step you are given",
        "pegtutor.pilco.propagation.propagate_unchecked: chain the propagate_step you are given",
        "pegtutor.exercises.nb08.propagate_reference: chain the propagate_step you are given",
        "pegtutor.exercises.nb08.expected_saturating_reference: use the expected_saturating "
        "you are given",
        "pegtutor.costs.SaturatingCost.expected: use the expected_saturating you are given",
    ),
)
def _predicted_cost(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function predicted_cost itself (no brackets)")
    cases, watched = [], []
    for D, F, n in PROPAGATE_SIZES:  # the notebook's D = 4, F = 2 first, then others
        text, gp, A_, b_, m0, S0 = _propagate_case(rng, D, F, n)
        T = int(rng.integers(3, 9))
        target = rng.uniform(-0.5, 0.5, size=len(m0))
        width = float(rng.uniform(0.3, 0.8))
        want = predicted_cost_reference(gp, A_, b_, m0, S0, target, width, T)
        ms, _, E = _cost_chain(gp, A_, b_, m0, S0, target, width, T)
        at_mean = [1 - np.exp(-np.sum((m - target) ** 2) / width**2) for m in ms]
        m1, S1 = propagate_reference(gp, A_, b_, m0, S0)
        E1 = expected_saturating_reference(m1, S1, target, width)
        mistakes = {
            "J leaves out E_0: the sum of Eq 3-7 runs over t = 0, ..., T, the start included.": (
                E[1:].sum()
            ),
            "J stops one step short: T steps give the T + 1 states x_0, ..., x_T.": E[:-1].sum(),
            "that is the average of the E_t; J is their sum (Eq 3-7).": E.mean(),
            "that sums the cost at the mean, c(mu_t); J sums the expected cost E[c(x_t)] of the "
            "Gaussian N(mu_t, Sigma_t) (Eq 3-18).": float(np.sum(at_mean)),
            "after the start that sums the cost at the mean, c(mu_t); J sums the expected cost "
            "E[c(x_t)] at every step (Eq 3-18).": float(E[0] + np.sum(at_mean[1:])),
            "every step starts again from (m0, S0): feed each step's (mu, Sigma) into the next.": (
                E[0] + T * E1
            ),
        }
        step, expect = _Watched(propagate_reference), _Watched(expected_saturating_reference)
        watched.append((step, expect, T))
        where = f"{text}, T = {T} steps, width {width:.2f}"
        cases.append((where, (gp, A_, b_, m0, S0, target, width, T, step, expect), want, mistakes))
    ok, message = judge(fn, cases, "predicted_cost", rtol=1e-6, atol=1e-9)
    step, expect, T = watched[0]
    if step.calls == 0 or expect.calls == 0:
        return False, (
            "your predicted_cost must chain the propagate_step and expected_saturating it is "
            "given (it called them "
            f"{step.calls} and {expect.calls} times); J is built from those two pieces."
        )
    if ok:
        return True, (
            "It matches pegtutor.pilco.rollout's J on three random models and policies it had "
            "never shown you: T steps of your own propagation and T + 1 expected costs."
        )
    return ok, message


# -- derive a gradient, then check it ------------------------------------------------------------
def saturating_gradient_reference(m, S, target, width) -> tuple[np.ndarray, np.ndarray]:
    """``(dE/dm (D,), dE/dS (D, D))`` of ``E = E[1 - exp(-|x - z|^2 / sigma_c^2)]``, ``x ~ N(m, S)``.

    By :class:`pegtutor.costs.SaturatingCost` (symmetric convention for ``dE/dS``); the
    reference of exercise 08.saturating-gradient, taught in ``08_pilco.ipynb``.
    """
    e = SaturatingCost(target, width).expected(
        np.asarray(m, float), np.asarray(S, float), grad=True
    )
    return np.asarray(e.dm, dtype=float), np.asarray(e.dS, dtype=float)


def _gradient_parts(m, S, target, width):
    """The pieces of the closed form: g = E[bump], S_c^-1 d, S_c^-1 (S_c = S + sigma_c^2/2 I)."""
    D = len(m)
    Sc_inv = np.linalg.inv(S + width**2 / 2 * np.eye(D))
    d = m - target
    g = 1 - expected_saturating_reference(m, S, target, width)
    return g, Sc_inv @ d, Sc_inv


@exercise(
    "08.saturating-gradient",
    hint="with S_c = S + (sigma_c^2 / 2) I and g = 1 - E (the expected bump): dE/dm = "
    "g S_c^-1 (m - z), dE/dS = (g / 2) (S_c^-1 - S_c^-1 (m - z)(m - z)^T S_c^-1).",
    kind="implement",
    reference="pegtutor.exercises.nb08.saturating_gradient_reference",
    refuses=(
        "pegtutor.exercises.nb08.saturating_gradient_reference",
        "pegtutor.exercises.nb08._gradient_parts",
        "pegtutor.costs.SaturatingCost.expected",
        "pegtutor.costs.expected_bump",
        "pegtutor.costs.expected_bump_unchecked",
    ),
    may_call=("numpy", "your own expected_saturating"),
)
def _saturating_gradient(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    from pegtutor.exercises._mistakes import judge

    if not callable(fn):
        raise TypeError("give your function saturating_gradient itself (no brackets)")
    cases = []
    for D in SATURATING_SIZES:  # the notebook's D = 1 first, then others
        text, m, S, target, width = _saturating_case(rng, D)
        want = saturating_gradient_reference(m, S, target, width)
        g, Qd, _ = _gradient_parts(m, S, target, width)
        dm, dS = want
        mistakes = {
            "the sign of dE/dm is flipped: that is the slope of the bump, E = 1 - bump.": (-dm, dS),
            "the sign of dE/dS is flipped: more spread lowers E far away and raises it near.": (
                dm,
                -dS,
            ),
            "dE/dS lacks the factor 1/2 of d|S_c|^-1/2 and of the quadratic form.": (dm, 2 * dS),
            "dE/dS lacks the term of the determinant, (g / 2) S_c^-1.": (
                dm,
                -g / 2 * np.outer(Qd, Qd),
            ),
            "that dE/dm is the slope of the cost at the mean, c(m); the expectation's slope has "
            "S_c^-1 = (S + sigma_c^2/2 I)^-1 in place of 2 / sigma_c^2.": (
                2 / width**2 * np.exp(-np.sum((m - target) ** 2) / width**2) * (m - target),
                dS,
            ),
        }
        cases.append((text, (m, S, target, width), want, mistakes))
    return judge(fn, cases, "saturating_gradient", rtol=1e-6, atol=1e-10, unpack=("dE/dm", "dE/dS"))


def _checker_cases(rng: np.random.Generator):
    """(description, f, grad, x, right) cases for a gradient checker: right and wrong gradients."""
    from pegtutor.exercises._mistakes import spd

    D = int(rng.integers(2, 5))
    width = float(rng.uniform(0.3, 0.6))
    target = rng.uniform(-0.3, 0.3, size=D)
    S = spd(rng, D, 0.02)
    m = target + rng.normal(scale=0.3, size=D)

    def f_cost(x):
        return expected_saturating_reference(x, S, target, width)

    def g_cost(x):
        return saturating_gradient_reference(x, S, target, width)[0]

    B = rng.normal(size=(D, D))  # not symmetric: the gradient of x B x is (B + B^T) x
    a = rng.uniform(0.5, 2.0, size=D)

    def f_poly(x):
        return float(np.sum(np.sin(a * x)) + x @ B @ x)

    def g_poly(x):
        return a * np.cos(a * x) + (B + B.T) @ x

    k = int(rng.integers(D))
    perm = np.roll(np.arange(D), 1)
    one = np.eye(D)[k]
    x_poly = rng.normal(size=D)
    wrong = [
        ("dE/dm with its sign flipped", f_cost, lambda x: -g_cost(x), m),
        ("dE/dm twice too large", f_cost, lambda x: 2 * g_cost(x), m),
        (f"dE/dm with component {k} set to zero", f_cost, lambda x: g_cost(x) * (1 - one), m),
        ("dE/dm with its components in the wrong order", f_cost, lambda x: g_cost(x)[perm], m),
        (
            f"dE/dm 5 % too large in component {k}",
            f_cost,
            lambda x: g_cost(x) * (1 + 0.05 * one),
            m,
        ),
        (
            "the gradient of x B x taken as 2 B x",
            f_poly,
            lambda x: a * np.cos(a * x) + 2 * B @ x,
            x_poly,
        ),
    ]
    right = [
        ("dE/dm of the saturating cost", f_cost, g_cost, m),
        (
            "dE/dm far from the target",
            f_cost,
            g_cost,
            target + 1.5 * width * np.ones(D) / np.sqrt(D),
        ),
        ("the gradient of sum sin(a x) + x B x", f_poly, g_poly, x_poly),
    ]
    return [(*c, True) for c in right] + [(*c, False) for c in wrong]


@exercise(
    "08.gradient-checker",
    hint="central differences: for each i, (f(x + h e_i) - f(x - h e_i)) / (2 h) with h about "
    "1e-5; the gradient is right when |fd - grad| <= 1e-4 (|fd| + |grad| + 1e-8) in every "
    "component, and the verdict is a bool.",
    kind="assemble",
    reference="pegtutor.exercises.nb08.gradient_ok_reference",
    may_call=("numpy",),
    refuses=(
        "pegtutor.exercises.nb08.gradient_ok_reference",
        "scipy.optimize.check_grad: write the central differences yourself",
        "scipy.optimize.approx_fprime: write the central differences yourself",
    ),
)
def _gradient_checker(fn: object, rng: np.random.Generator) -> tuple[bool, str]:
    if not callable(fn):
        raise TypeError("give your function gradient_ok itself (no brackets)")
    cases = _checker_cases(rng)
    order = rng.permutation(len(cases))
    for i in order:
        what, f, grad, x, right = cases[i]
        watched = _Watched(f, limit=2000)
        verdict = fn(watched, grad, x.copy())
        if not isinstance(verdict, (bool, np.bool_)):
            return False, f"gradient_ok must return True or False, got {verdict!r}."
        if watched.calls == 0:
            return False, "your gradient_ok never evaluates f: it must compare with differences."
        if bool(verdict) != right:
            if right:
                return False, (
                    f"your checker rejected a right gradient ({what}): differences too one-sided "
                    "or a step too large or too small? Central differences with h ~ 1e-5 and a "
                    "relative tolerance of about 1e-4 pass it."
                )
            return False, (
                f"your checker accepted a wrong gradient ({what}): compare every component, "
                "with a relative tolerance."
            )
    n_right = sum(c[-1] for c in cases)
    return True, (
        f"It passed the {n_right} right gradients and caught all {len(cases) - n_right} wrong "
        "ones it was handed (a flipped sign, a factor 2, a missing or misplaced component, a "
        "5 % error in one component, a missing transpose)."
    )


def gradient_ok_reference(f, grad, x, h: float = 1e-5, tol: float = 1e-4) -> bool:
    """Whether ``grad(x)`` is the gradient of the scalar ``f`` at ``x`` (D,), by central differences.

    ``(f(x + h e_i) - f(x - h e_i)) / (2 h)`` against ``grad(x)[i]`` in every component, with
    ``|fd - grad| <= tol (|fd| + |grad|) + 1e-8``.  The reference of exercise
    08.gradient-checker, taught in ``08_pilco.ipynb``.
    """
    x = np.asarray(x, dtype=float)
    g = np.asarray(grad(x), dtype=float)
    fd = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        fd[i] = (f(x + e) - f(x - e)) / (2 * h)
    return bool(
        g.shape == x.shape and np.all(np.abs(fd - g) <= tol * (np.abs(fd) + np.abs(g)) + 1e-8)
    )


# -- debug it: a PILCO that does not learn -----------------------------------------------------
#: The broken set-up of exercise 08.debug-width: the puck of section 5 with a cost far too narrow.
DEBUG_WIDTH = 0.02
DEBUG_CAUSES = ("width", "horizon", "saturation")


def debug_agent(width: float, seed: int):
    """The puck agent of exercise 08.debug-width (section 5's settings) with cost ``width``."""
    from pegtutor.pilco import PILCO
    from pegtutor.policies import LinearPolicy
    from pegtutor.puck import PuckEnv

    puck = PuckEnv()
    return PILCO(
        puck,
        LinearPolicy.zeros(4, 2, u_max=1.0),
        SaturatingCost(puck.target, width=width),
        horizon=30,
        seed=seed,
        n_restarts=0,
        max_iter=50,
        gp_n_restarts=0,
        progress=False,
    )


@exercise(
    "08.debug-width",
    hint="look at the model's prediction of the broken run: agent.prediction.cost_means is 1 "
    "at every step, so J(psi) is flat and its gradient zero. Which setting makes E[c(x_t)] = 1 "
    "wherever the predicted puck is? Give {'cause': one of 'width', 'horizon', 'saturation', "
    "'width': the cost width you would use}.",
    kind="concept",
    points=3,
    time_limit=120.0,  # it re-runs the puck with the learner's width
)
def _debug_width(answer: object, rng: np.random.Generator) -> tuple[bool, str]:
    import warnings

    if not isinstance(answer, dict) or set(answer) != {"cause", "width"}:
        raise TypeError("give a dict {'cause': ..., 'width': ...}")
    cause = str(answer["cause"]).strip().lower()
    if cause not in DEBUG_CAUSES:
        raise ValueError(f"the cause must be one of {DEBUG_CAUSES}, got {answer['cause']!r}")
    if cause == "horizon":
        return False, (
            "30 steps (3 s) is time enough: the fixed run reaches the target within them. The "
            "prediction's cost is 1 at every step, even where the predicted puck is near the "
            "target: that is the cost's shape, not the horizon."
        )
    if cause == "saturation":
        return False, (
            "the policy never saturates: its parameters stay at zero (there is no gradient to "
            "move them). The predicted cost is 1 at every step: look at the cost's width."
        )
    width = float(answer["width"])
    if not 0.05 <= width <= 2.0:
        return (
            False,
            f"a width of {width} m is {'still too narrow' if width < 0.05 else 'wider than the table'}.",
        )
    seed = int(rng.integers(3))
    agent = debug_agent(width, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        history = agent.run(1)
    final = np.asarray(history[-1].states, dtype=float)[-1]
    d = float(np.linalg.norm(final[:2] - agent.env.target))
    if not history[-1].success:
        return False, (
            f"right cause, but with width {width:g} m the learned trial (seed {seed}) ends "
            f"{d:.2f} m from the target: a width of a few tenths of a metre gives the search "
            "a slope from the start."
        )
    return True, (
        f"A width of {DEBUG_WIDTH} m makes every predicted state's expected cost 1: J is flat, "
        f"its gradient zero, and the policy never leaves psi = 0. With {width:g} m the learned "
        f"trial (seed {seed}) stops the puck {d:.3f} m from the target."
    )
