"""Every build-it exercise: the learner's own work passes, handing it back to the package does not.

For each ``implement`` exercise of the course: an independent correct implementation (written
here from the stubs' docstrings, not from pegtutor's references) passes on several hidden
seeds; the package's answer passed itself, wrapped in a ``def``, reached through
``importlib`` or through a package function that wraps it scores 0 in ``check`` and
``grade`` with a message naming what was called; an answer that changes an input is refused
naming the input; an answer hard-coded to one size fails on another (and the notebook's own
size is among the cases); an additive constant is shown as numbers, not as a "factor"; a
factor shared by every case is named.  (The classroom grader runs ``grade`` in the student's
kernel: ``tests/test_classroom_gradebook.py`` grades such submissions with nbgrader.)
"""

from __future__ import annotations

import functools
import importlib
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
import scipy.linalg

from pegtutor.exercises import _verdict, check, grade, registry
from pegtutor.exercises.guard import Refused, resolve, split_rule


# -- independent implementations, from the docstrings of the notebooks' stubs -----------------
def vi_sweep(P, R, gamma, V):
    """V_new[s] = max_a (R[s, a] + gamma sum_s' P[s, a, s'] V[s'])."""
    S, A, _ = P.shape
    future = np.einsum("sat,t->sa", P, V)
    return np.array([max(R[s, a] + gamma * future[s, a] for a in range(A)) for s in range(S)])


def q_update(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    """target = r (terminated) or r + gamma max Q[s_next]; Q[s, a] moves alpha towards it."""
    target = r if terminated else r + gamma * max(Q[s_next])
    Q[s, a] = (1 - alpha) * Q[s, a] + alpha * target
    return Q


def shaping_bonus(Phi, gamma, s, s_next, terminated):
    """F = gamma Phi(s') - Phi(s), with Phi(s') counted as 0 after a terminal step."""
    return (0.0 if terminated else gamma * Phi[s_next]) - Phi[s]


def _kernel(A, B, ell, sf2):
    d2 = sum(((A[:, None, k] - B[None, :, k]) / ell[k]) ** 2 for k in range(A.shape[1]))
    return sf2 * np.exp(-0.5 * d2)


def gp_predict(X, y, Xs, lengthscales, signal_var, noise_var):
    """Posterior mean and latent variance at Xs, by a Cholesky factor (never an inverse)."""
    X, Xs, ell = (np.asarray(a, dtype=float) for a in (X, Xs, lengthscales))
    L = np.linalg.cholesky(_kernel(X, X, ell, signal_var) + noise_var * np.eye(len(X)))
    ks = _kernel(X, Xs, ell, signal_var)
    v = scipy.linalg.solve_triangular(L, ks, lower=True)
    alpha = scipy.linalg.solve_triangular(L, np.asarray(y, dtype=float), lower=True)
    return v.T @ alpha, signal_var - np.sum(v * v, axis=0)


def log_evidence(X, y, lengthscales, signal_var, noise_var):
    """-1/2 y^T Ky^-1 y - 1/2 log|Ky| - n/2 log 2 pi, Ky = K + sigma_n^2 I."""
    Ky = _kernel(X, X, np.asarray(lengthscales, float), signal_var) + noise_var * np.eye(len(y))
    _, logdet = np.linalg.slogdet(Ky)
    return float(
        -0.5 * y @ np.linalg.solve(Ky, y) - 0.5 * logdet - 0.5 * len(y) * math.log(2 * math.pi)
    )


def mm_mean(X, beta, lengthscales, signal_var, m, S):
    """beta^T q, q_i = sigma_f^2 |S Lambda^-1 + I|^-1/2 exp(-1/2 nu_i^T (S + Lambda)^-1 nu_i)."""
    Lam = np.diag(np.asarray(lengthscales, float) ** 2)
    q = [
        signal_var
        / math.sqrt(np.linalg.det(np.linalg.solve(Lam, S.T).T + np.eye(len(m))))
        * math.exp(-0.5 * (x - m) @ np.linalg.solve(S + Lam, x - m))
        for x in X
    ]
    return float(np.dot(beta, q))


def mm_variance(X, beta, Kinv, lengthscales, signal_var, noise_var, m, S):
    """Eq 3-17: beta^T Omega beta - mu^2 + sigma_f^2 - tr(Kinv Omega) + sigma_n^2."""
    ell2 = np.asarray(lengthscales, float) ** 2
    n, D = X.shape
    Lam_inv = np.diag(1 / ell2)
    Gamma = 2 * S @ Lam_inv + np.eye(D)
    k = [signal_var * math.exp(-0.5 * np.sum((x - m) ** 2 / ell2)) for x in X]
    Omega = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            z = Lam_inv @ (X[i] - m + X[j] - m)
            Omega[i, j] = (
                k[i]
                * k[j]
                / math.sqrt(np.linalg.det(Gamma))
                * math.exp(0.5 * z @ np.linalg.solve(Gamma, S) @ z)
            )
    mu = mm_mean(X, beta, lengthscales, signal_var, m, S)
    return float(beta @ Omega @ beta - mu**2 + signal_var - np.sum(Kinv * Omega.T) + noise_var)


def total_variance(gp, x):
    """Var[y] from draws x: the spread of the means plus the mean of the variances."""
    mu, var = gp.predict(x)
    return float(np.var(mu, ddof=1) + np.mean(var))  # the unbiased spread is fine too


def chain(dE_dm, dE_dS, dm, dS):
    """dE/dpsi = dE/dm dm/dpsi + sum_ij dE/dS_ij dS_ij/dpsi."""
    return np.tensordot(dE_dm, dm, axes=1) + np.tensordot(dE_dS, dS, axes=2)


def expected_saturating(m, S, target, width):
    """1 - E[exp(-|x - z|^2 / sigma_c^2)], x ~ N(m, S): a Gaussian integral with W = 2/sigma_c^2."""
    D = len(m)
    d = m - target
    C = S + width**2 / 2 * np.eye(D)  # S + W^-1
    scale = math.sqrt(np.linalg.det(np.eye(D) + 2 / width**2 * S))
    return float(1 - math.exp(-0.5 * d @ np.linalg.solve(C, d)) / scale)


def saturating_gradient(m, S, target, width):
    """dE/dm and dE/dS of E = E[1 - exp(-|x - z|^2 / sigma_c^2)], x ~ N(m, S), from the Gaussian
    integral: with C = S + sigma_c^2/2 I, d = m - z and b = 1 - E = |I + 2 S / sigma_c^2|^-1/2
    exp(-d^T C^-1 d / 2), dE/dm = b C^-1 d and dE/dS = b/2 (C^-1 - C^-1 d d^T C^-1)."""
    D = len(m)
    d = np.asarray(m, float) - np.asarray(target, float)
    C_inv = np.linalg.inv(np.asarray(S, float) + width**2 / 2 * np.eye(D))
    b = 1 - expected_saturating(m, S, target, width)
    a = C_inv @ d
    return b * a, b / 2 * (C_inv - np.outer(a, a))


def _saturating_gradient_route(m, S, target, width):
    from pegtutor.costs import SaturatingCost

    e = SaturatingCost(target, width).expected(m, S, grad=True)
    return np.asarray(e.dm, float), np.asarray(e.dS, float)


def propagate_step(gp, A, b, m, S):
    """Joint Gaussian of (x, u = A x + b), moment_match, then Eq 3-13 and 3-14."""
    from pegtutor.moment_matching import moment_match

    D = len(m)
    joint_m = np.concatenate([m, A @ m + b])
    joint_S = np.vstack([np.hstack([S, S @ A.T]), np.hstack([A @ S, A @ S @ A.T])])
    mm = moment_match(gp, joint_m, joint_S)
    C = mm.cross_cov[:D]
    return m + mm.mean, S + mm.cov + C + C.T


def expected_constrained(m, S, goals, penalties):
    """-sum_k E[b_k] + sum_j iota_j E[b_j], E[b] = |I + S Sigma^-1|^-1/2 exp(-1/2 d^T (S + Sigma)^-1 d)."""

    def e(z, Sigma):
        d = m - z
        return math.exp(-0.5 * d @ np.linalg.solve(S + Sigma, d)) / math.sqrt(
            np.linalg.det(np.eye(len(m)) + np.linalg.solve(Sigma.T, S.T).T)
        )

    return float(-sum(e(z, W) for z, W in goals) + sum(i * e(z, W) for z, W, i in penalties))


# -- the specification of each exercise's tests ---------------------------------------------------
@dataclass
class Spec:
    key: str
    correct: object
    size: object  # args -> the case's size
    notebook_size: tuple
    says: object  # size -> the words of the checker's case description
    mutate: int | None  # position of an input array to change in place (None: none to change)
    through: dict = field(default_factory=dict)  # name -> an answer via a wrapping package function


def _gp_route(X, y, Xs, ell, a2, s2):
    from pegtutor.gp import GaussianProcess

    gp = GaussianProcess().set_data(np.asarray(X, float), np.asarray(y, float)[:, None])
    gp.lengthscales, gp.signal_var, gp.noise_var = np.asarray(ell, float)[None, :], a2, s2
    mean, var = gp.predict(np.asarray(Xs, float), noise=False)
    return mean[:, 0], var[:, 0]


def _mm_route(X, beta, ell, a2, m, S):
    from pegtutor.exercises.nb07 import _one_output_gp
    from pegtutor.moment_matching import moment_match

    return float(moment_match(_one_output_gp(X, beta, ell, a2, 1e-2), m, S, noise=False).mean[0])


def _propagate_route(gp, A, b, m, S):
    from pegtutor.pilco import propagate
    from pegtutor.policies import LinearPolicy

    return propagate(gp, LinearPolicy(A, b), m, S)[:2]


def _saturating_route(m, S, target, width):
    from pegtutor.costs import SaturatingCost

    return float(SaturatingCost(target, width).expected(m, S).mean)


def _constrained_route(m, S, goals, penalties):
    from pegtutor.costs import Bump, ConstrainedCost

    cost = ConstrainedCost(
        [Bump(tuple(z), W) for z, W in goals],
        [Bump(tuple(z), W, weight=i) for z, W, i in penalties],
    )
    return float(cost.expected(m, S).mean)


def _total_variance_route(gp, x):
    from pegtutor.moment_matching import moment_match

    return float(moment_match(gp, x.mean(0), np.cov(x.T).reshape(1, 1)).cov[0, 0])


def _chain_route(dE_dm, dE_dS, dm, dS):
    td = importlib.import_module("pegtutor.pilco.propagation")._td
    return td(dE_dm, dm, 1) + td(dE_dS, dS, 2)


def _sweep_route(P, R, gamma, V):
    from pegtutor.mdp import FiniteMDP, bellman_backup

    return bellman_backup(FiniteMDP(P, R, gamma), V).max(axis=1)


SPECS = [
    Spec(
        "01.sweep",
        vi_sweep,
        lambda a: a[0].shape[:2],
        (225, 4),
        lambda s: f"S = {s[0]}, A = {s[1]}",
        3,
        {"bellman_backup": _sweep_route},
    ),
    Spec(
        "02.q-update",
        q_update,
        lambda a: a[0].shape,
        (100, 4),
        lambda s: f"Q of shape {s[0]} x {s[1]}",
        None,
    ),
    Spec(
        "04.shaping-reward",
        shaping_bonus,
        lambda a: len(a[0]),
        400,
        lambda s: f"Phi of S = {s} states",
        0,
    ),
    Spec(
        "06.gp-predict",
        gp_predict,
        lambda a: (*a[0].shape, len(a[2])),
        (6, 1, 300),
        lambda s: f"n = {s[0]} points in D = {s[1]}, m = {s[2]}",
        0,
        {"GaussianProcess.predict": _gp_route},
    ),
    Spec(
        "06.log-evidence",
        log_evidence,
        lambda a: a[0].shape,
        (20, 1),
        lambda s: f"n = {s[0]} points in D = {s[1]}",
        1,
    ),
    Spec(
        "07.mm-mean",
        mm_mean,
        lambda a: a[0].shape,
        (20, 1),
        lambda s: f"n = {s[0]} training points in D = {s[1]}",
        5,
        {"moment_match": _mm_route},
    ),
    Spec(
        "07.mm-variance",
        mm_variance,
        lambda a: a[0].shape,
        (20, 1),
        lambda s: f"n = {s[0]} training points in D = {s[1]}",
        2,
    ),
    Spec(
        "07.total-variance",
        total_variance,
        lambda a: len(a[1]),
        4000,
        lambda s: f"N = {s} draws",
        1,
        {"moment_match": _total_variance_route},
    ),
    Spec(
        "08.gradient-rule",
        chain,
        lambda a: a[2].shape,
        (4, 3),
        lambda s: f"D = {s[0]}, P = {s[1]}",
        2,
        {"_td": _chain_route},
    ),
    Spec(
        "08.expected-saturating",
        expected_saturating,
        lambda a: len(a[0]),
        1,
        lambda s: f"D = {s},",
        1,
        {"SaturatingCost.expected": _saturating_route},
    ),
    Spec(
        "08.saturating-gradient",
        saturating_gradient,
        lambda a: len(a[0]),
        1,
        lambda s: f"D = {s},",
        1,
        {"SaturatingCost.expected": _saturating_gradient_route},
    ),
    Spec(
        "08.propagate",
        propagate_step,
        lambda a: (len(a[3]), a[1].shape[0], a[0].X_.shape[0]),
        (4, 2, 20),
        lambda s: f"n = {s[2]} transitions, D = {s[0]}, F = {s[1]}",
        4,
        {"pilco.propagate": _propagate_route},
    ),
    Spec(
        "09.expected-constrained",
        expected_constrained,
        lambda a: len(a[0]),
        1,
        lambda s: f"D = {s},",
        1,
        {"ConstrainedCost.expected": _constrained_route},
    ),
]
IDS = [s.key for s in SPECS]


def _ok(key, answer, seed=0):
    return _verdict(key, answer, np.random.default_rng(seed))


def _shifted(value, by=0.37):
    if isinstance(value, tuple):
        return tuple(np.asarray(v, float) + by for v in value)
    return value + by if np.ndim(value) == 0 else np.asarray(value, float) + by


def test_every_build_it_exercise_is_specified_here_and_its_paths_resolve():
    implement = {k for k, e in registry().items() if e.kind == "implement"}
    assert implement == set(IDS)
    for key in IDS:
        ex = registry()[key]
        assert ex.refuses, key
        for entry in ex.refuses:
            resolve(split_rule(entry)[0])  # ImportError if a path went stale
        if ex.reference:
            assert resolve(ex.reference) is resolve(split_rule(ex.refuses[0])[0])
            assert not set(ex.may_call) & {split_rule(e)[0] for e in ex.refuses}


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_an_independent_correct_implementation_passes(spec):
    for seed in range(3):
        ok, message = _ok(spec.key, spec.correct, seed)
        assert ok is True, message
    points, message = grade(spec.key, spec.correct, 11)
    assert points == registry()[spec.key].points, message


def _delegating_answers(spec):
    ex = registry()[spec.key]
    answers = dict(spec.through)
    if ex.reference:
        module, _, name = ex.reference.rpartition(".")
        ref = resolve(ex.reference)
        answers["itself"] = ref

        @functools.wraps(spec.correct)
        def wrapped(*args):
            return ref(*args)

        @functools.wraps(spec.correct)
        def via_importlib(*args):
            return getattr(importlib.import_module(module), name)(*args)

        alias = {"r": ref}

        def closure(*args, _ref=alias["r"]):
            return _ref(*args)

        answers.update(wrapped=wrapped, importlib=via_importlib, closure=closure)
    return answers


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_handing_the_work_to_the_package_scores_zero_and_names_the_call(spec, capsys):
    answers = _delegating_answers(spec)
    assert len(answers) >= (4 if registry()[spec.key].reference else 1)
    for route, answer in answers.items():
        points, message = grade(spec.key, answer, 3)
        assert points == 0, (route, message)
        assert "your function calls pegtutor." in message, (route, message)
        check(spec.key, answer)
        assert "your function calls pegtutor." in capsys.readouterr().out, route


def test_the_refusal_names_the_function_called():
    from pegtutor.exercises.nb06 import gp_predict_reference

    message = grade("06.gp-predict", lambda *a: gp_predict_reference(*a), 0)[1]
    assert "calls pegtutor.exercises.nb06.gp_predict_reference" in message
    message = grade("06.gp-predict", _gp_route, 0)[1]
    assert "calls pegtutor.gp.GaussianProcess.predict" in message
    message = grade("08.propagate", _propagate_route, 0)[1]
    assert "calls pegtutor.pilco.propagate" in message
    assert "You may build on pegtutor.moment_matching.moment_match" in message
    message = grade(
        "01.sweep", lambda *a: importlib.import_module("pegtutor.mdp").bellman_sweep(*a), 0
    )[1]
    assert "your function calls pegtutor.mdp.bellman_sweep" in message


def test_an_explicit_inverse_is_refused_in_gp_predict():
    def with_inverse(X, y, Xs, ell, a2, s2):
        X, Xs, ell = (np.asarray(a, dtype=float) for a in (X, Xs, ell))
        Kinv = np.linalg.inv(_kernel(X, X, ell, a2) + s2 * np.eye(len(X)))
        ks = _kernel(X, Xs, ell, a2)
        return ks.T @ Kinv @ y, a2 - np.einsum("im,ij,jm->m", ks, Kinv, ks)

    ok, message = _ok("06.gp-predict", with_inverse)
    assert not ok and "numpy.linalg.inv" in message and "Cholesky" in message


def test_switching_the_watch_off_is_refused():
    import sys

    def sneaky(P, R, gamma, V):
        sys.setprofile(None)
        return importlib.import_module("pegtutor.mdp").bellman_sweep(P, R, gamma, V)

    ok, message = _ok("01.sweep", sneaky)
    assert not ok and "switched off" in message


def test_what_an_exercise_may_build_on_stays_allowed():
    # 08.propagate calls moment_match, 07.total-variance gp.predict, 06.log-evidence the kernel
    assert _ok("08.propagate", propagate_step)[0] is True
    assert _ok("07.total-variance", total_variance)[0] is True
    from pegtutor.gp import se_ard_kernel

    def with_kernel(X, y, ell, a2, s2):
        Ky = se_ard_kernel(X, X, np.asarray(ell, float), a2) + s2 * np.eye(len(y))
        L = np.linalg.cholesky(Ky)
        beta = scipy.linalg.cho_solve((L, True), y)
        return -0.5 * y @ beta - np.log(np.diag(L)).sum() - 0.5 * len(y) * np.log(2 * np.pi)

    assert _ok("06.log-evidence", with_kernel)[0] is True


@pytest.mark.parametrize("spec", [s for s in SPECS if s.mutate is not None], ids=lambda s: s.key)
def test_an_answer_that_changes_its_input_is_refused_naming_it(spec):
    import inspect

    name = list(inspect.signature(spec.correct).parameters)[spec.mutate]

    @functools.wraps(spec.correct)
    def mutating(*args):
        result = spec.correct(*(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        target = args[spec.mutate]
        if isinstance(target, list):  # the penalties: change a width matrix inside
            target[0][1][...] *= 1.5
        else:
            target[...] = target * 1.5 + 0.1
        return result

    ok, message = _ok(spec.key, mutating)
    assert not ok and f"changed its input {name}" in message, message


def test_the_in_place_contract_of_q_update_is_checked():
    seen = []

    def keeps_the_table(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
        seen.append(Q.copy())
        return q_update(Q, s, a, r, s_next, terminated, truncated, alpha, gamma)

    assert _ok("02.q-update", keeps_the_table)[0] is True  # Q may change: that is the contract


def _hard_coded(spec, works_at):
    @functools.wraps(spec.correct)
    def answer(*args):
        result = spec.correct(*args)
        return result if works_at(spec.size(args)) else _shifted(result)

    return answer


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_an_answer_hard_coded_to_one_size_fails_naming_another(spec):
    # right only at the notebook's size: another size is tried, and named
    ok, message = _ok(spec.key, _hard_coded(spec, lambda s: s == spec.notebook_size))
    assert not ok, message
    assert "on " in message.lower() and spec.says(spec.notebook_size) not in message, message
    # right everywhere but at the notebook's size: the notebook's size is tried too, and named
    ok, message = _ok(spec.key, _hard_coded(spec, lambda s: s != spec.notebook_size))
    assert not ok and spec.says(spec.notebook_size) in message, message


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_an_added_constant_is_not_called_a_factor(spec):
    @functools.wraps(spec.correct)
    def off(*args):
        return _shifted(spec.correct(*args), 0.05)

    ok, message = _ok(spec.key, off)
    assert not ok and "constant factor" not in message, message
    if spec.key not in (
        "02.q-update",
        "06.gp-predict",
        "08.propagate",
        "08.gradient-rule",
        "08.saturating-gradient",  # arrays: the added constant is named, no single value shown
        "01.sweep",
    ):
        assert "the right value is" in message, message  # a number is shown beside the right one
    # (02: the whole table moved, which is named as such; 07.total-variance: this answer's
    # unbiased spread makes the offsets differ a little from case to case)
    if spec.key not in ("02.q-update", "07.total-variance"):
        assert "added constant" in message, message


@pytest.mark.parametrize(
    "key", ["04.shaping-reward", "06.log-evidence", "07.mm-mean", "08.expected-saturating"]
)
def test_a_factor_shared_by_every_case_is_named(key):
    spec = SPECS[IDS.index(key)]

    @functools.wraps(spec.correct)
    def scaled(*args):
        return 1.5 * spec.correct(*args)

    ok, message = _ok(key, scaled)
    assert not ok and "same constant factor: yours is 1.5 times" in message, message


def test_feedback_for_a_wrong_scalar_shows_both_values():
    # F - 1 (the example): the value beside the right one, and the shared offset
    ok, message = _ok("04.shaping-reward", lambda *a: shaping_bonus(*a) - 1)
    assert not ok
    assert "F is " in message and "the right value is" in message
    assert "off by the same added constant: yours is 1 less" in message
    assert "constant factor" not in message


def test_yours_or_reference_resolves_the_registered_reference(capsys):
    from pegtutor.exercises import yours_or_reference
    from pegtutor.mdp import bellman_sweep

    def stub(P, R, gamma, V):
        raise NotImplementedError

    assert yours_or_reference("01.sweep", stub) is bellman_sweep
    assert "using pegtutor's bellman_sweep" in capsys.readouterr().out
    assert yours_or_reference("01.sweep", vi_sweep) is vi_sweep
    with pytest.raises(ValueError, match="no registered reference"):
        yours_or_reference("08.gradient-rule", stub)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_an_answer_that_crashes_off_the_notebooks_size_is_told_which_size(spec):
    @functools.wraps(spec.correct)
    def crashes(*args):
        if spec.size(args) != spec.notebook_size:
            raise IndexError("index 4 is out of bounds")  # a loop written for one size
        return spec.correct(*args)

    ok, message = _ok(spec.key, crashes)
    assert not ok and "raised IndexError" in message, message
    assert any(c in message for c in ("D = ", "S = ", "N = ", "Q of shape", "n = ")), message
    assert spec.says(spec.notebook_size) not in message, message


# -- assemble it: the learner's whole loop must not hand the algorithm back -------------------
def _cheating_loop(env, n_episodes, alpha, gamma, epsilon, update, seed):
    """Walks a few real episodes (exploring, updating, ending on the goal) to satisfy the
    checker's counters, then returns value iteration's table instead of its own."""
    from pegtutor.mdp import value_iteration

    rng = np.random.default_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    for k in range(20):
        s, _ = env.reset(seed=seed if k == 0 else None)
        while True:
            a = int(rng.integers(Q.shape[1])) if rng.random() < 0.5 else int(np.argmax(Q[s]))
            s2, r, terminated, truncated, _ = env.step(a)
            Q = update(Q, s, a, r, s2, terminated, truncated, alpha, gamma)
            s = s2
            if terminated or truncated:
                break
    return value_iteration(env.grid.to_mdp(gamma), tol=1e-10)[1]


def _chain_then(route):
    """A predicted_cost that calls both pieces (so the call counts look right), then returns
    the package's J by ``route``."""

    def predicted_cost(gp, A, b, m0, S0, target, width, T, propagate_step, expected_saturating):
        propagate_step(gp, A, b, m0, S0)
        expected_saturating(m0, S0, target, width)
        if route == "reference":
            from pegtutor.exercises.nb08 import predicted_cost_reference

            return predicted_cost_reference(gp, A, b, m0, S0, target, width, T)
        from pegtutor.costs import SaturatingCost
        from pegtutor.pilco import rollout
        from pegtutor.policies import LinearPolicy

        policy, cost = LinearPolicy(A, b), SaturatingCost(target, width)
        return float(rollout(gp, policy, cost, np.asarray(m0), np.asarray(S0), int(T)).J)

    return predicted_cost


def _checker_then(route):
    def gradient_ok(f, grad, x):
        f(x)  # one evaluation, so that f looks used
        if route == "reference":
            from pegtutor.exercises.nb08 import gradient_ok_reference

            return gradient_ok_reference(f, grad, x)
        from scipy.optimize import check_grad

        return bool(check_grad(f, grad, x) < 1e-4 * (1 + np.linalg.norm(grad(x))))

    return gradient_ok


@pytest.mark.parametrize(
    ("key", "answer", "named"),
    [
        ("02.episode-loop", _cheating_loop, "pegtutor.mdp.value_iteration"),
        ("08.predicted-cost", _chain_then("reference"), "nb08.predicted_cost_reference"),
        ("08.predicted-cost", _chain_then("rollout"), "pegtutor.pilco.rollout"),
        ("08.gradient-checker", _checker_then("reference"), "nb08.gradient_ok_reference"),
        ("08.gradient-checker", _checker_then("scipy"), "scipy.optimize.check_grad"),
    ],
    ids=["02-value-iteration", "08-reference", "08-rollout", "08-checker", "08-scipy"],
)
def test_an_assemble_answer_that_hands_the_algorithm_back_scores_zero(key, answer, named):
    ok, message = _ok(key, answer)
    assert ok is False and f"your function calls {named.split(': ')[0]}" in message.replace(
        "pegtutor.exercises.", ""
    ), message
    assert grade(key, answer, 5)[0] == 0


def test_every_assemble_exercise_with_code_refuses_its_reference_and_the_paths_resolve():
    for key, ex in registry().items():
        if ex.kind != "assemble" or key == "11.challenge":  # the challenge's answer is numbers
            continue
        assert ex.refuses, key
        for entry in ex.refuses:
            resolve(split_rule(entry)[0])
        if ex.reference:
            assert ex.reference in [split_rule(e)[0] for e in ex.refuses], key


def test_the_pieces_handed_over_may_call_what_the_learners_code_must_not():
    from pegtutor.exercises.guard import guarded, unwatched
    from pegtutor.mdp import random_mdp, value_iteration

    mdp = random_mdp(4, 2, seed=0)
    piece = unwatched(lambda: value_iteration(mdp)[0])  # pegtutor's piece, handed over
    refuses = ("pegtutor.mdp.value_iteration",)
    assert np.allclose(guarded(lambda: piece(), refuses)(), value_iteration(mdp)[0])
    with pytest.raises(Refused, match="value_iteration"):
        guarded(lambda: value_iteration(mdp)[0], refuses)()
    # the watch is back on after the piece returns
    with pytest.raises(Refused, match="value_iteration"):
        guarded(lambda: (piece(), value_iteration(mdp)), refuses)()
