"""Finite Markov decision processes: the value of a policy, Bellman optimality, value iteration.

A finite MDP has states ``s = 0..S-1`` and actions ``a = 0..A-1``.  Taking action ``a`` in
state ``s`` earns the expected reward ``R[s, a]`` and moves to ``s'`` with probability
``P[s, a, s']`` (Eq 3-1 of the source: the next state depends only on the current state
and action).  Rewards are discounted by ``gamma`` per step.

The equations of the notebook, in matrix form:

- the value of a fixed policy pi (Eq 3-2): ``V_pi = R_pi + gamma P_pi V_pi``, a linear
  system solved exactly by :func:`policy_evaluation`;
- the value of an action (Eq 3-4): ``Q_pi[s, a] = R[s, a] + gamma sum_s' P[s, a, s']
  V_pi[s']`` -- the source writes ``P_xy[pi(x)]`` here; the transition belongs to the action
  ``a`` taken first, ``P[s, a, :]`` (:func:`bellman_backup`);
- Bellman optimality (Eq 3-3): ``V*(s) = max_a ( R[s, a] + gamma sum_s' P[s, a, s'] V*(s') )``
  -- the source writes ``R_x(pi(a))`` and ``P_xy[pi(a)]`` inside the max; they are
  ``R[s, a]`` and ``P[s, a, :]`` of the action ``a`` being maximised over;
- value iteration applies the right-hand side of Eq 3-3 until it stops changing
  (:func:`value_iteration`).

Greedy policies break ties *tolerantly*: actions whose values are within ``tol = 1e-9`` of
the best count as equally good (:func:`greedy_actions`).  Exact float comparison would make
the choice depend on rounding, which breaks equivalences the course relies on (notebook 04).

Taught in ``01_mdps_and_bellman.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pegtutor import validation as check

__all__ = [
    "TIE_TOL",
    "FiniteMDP",
    "bellman_backup",
    "bellman_residual",
    "bellman_sweep",
    "greedy_actions",
    "greedy_policy",
    "policy_evaluation",
    "random_mdp",
    "value_iteration",
    "value_iteration_history",
]

#: Values within this distance of the best are ties (greedy policies, epsilon-greedy).
TIE_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite MDP ``(P, R, gamma)``.

    Parameters
    ----------
    P
        Transition probabilities, shape (S, A, S): ``P[s, a, s']`` (Eq 3-1).  Every
        ``P[s, a, :]`` must be a probability distribution (non-negative, summing to 1
        within 1e-8).
    R
        Expected immediate reward of taking ``a`` in ``s``, shape (S, A).
    gamma
        Discount factor, ``0 <= gamma < 1`` (with ``gamma = 1`` values need not exist).

    Bad input raises ``ValueError`` saying what is wrong.  The arrays are copied and made
    read-only, so an MDP cannot change under a result computed from it.

    Taught in ``01_mdps_and_bellman.ipynb``.
    """

    P: np.ndarray
    R: np.ndarray
    gamma: float

    def __post_init__(self) -> None:
        P = np.array(self.P, dtype=float)
        R = np.array(self.R, dtype=float)
        if P.ndim != 3 or P.shape[0] != P.shape[2] or P.shape[0] == 0 or P.shape[1] == 0:
            raise ValueError(f"P must have shape (S, A, S) with S, A >= 1, got shape {P.shape}")
        S, A, _ = P.shape
        if R.shape != (S, A):
            raise ValueError(f"R must have shape (S, A) = ({S}, {A}) to match P, got {R.shape}")
        if not np.all(np.isfinite(P)) or not np.all(np.isfinite(R)):
            raise ValueError("P and R must be finite (no NaN or infinity)")
        if P.min() < 0:
            s, a, s2 = np.unravel_index(np.argmin(P), P.shape)
            raise ValueError(f"P must be non-negative, got P[{s}, {a}, {s2}] = {P[s, a, s2]:.3g}")
        sums = P.sum(axis=2)
        bad = np.abs(sums - 1.0) > 1e-8
        if bad.any():
            s, a = np.argwhere(bad)[0]
            raise ValueError(
                f"each P[s, a, :] must sum to 1, got sum {sums[s, a]:.6g} at s={s}, a={a}"
            )
        gamma = float(self.gamma)
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma must satisfy 0 <= gamma < 1, got {self.gamma}")
        P.setflags(write=False)
        R.setflags(write=False)
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "gamma", gamma)

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        """Number of actions A."""
        return self.P.shape[1]

    def with_gamma(self, gamma: float) -> FiniteMDP:
        """The same dynamics and rewards with another discount factor."""
        return FiniteMDP(self.P, self.R, gamma)


def _check_values(mdp: FiniteMDP, V: np.ndarray, name: str = "V") -> np.ndarray:
    V = np.asarray(V, dtype=float)
    if V.shape != (mdp.n_states,):
        raise ValueError(f"{name} must have shape (S,) = ({mdp.n_states},), got {V.shape}")
    return V


def _check_value_scale(mdp: FiniteMDP, V0: np.ndarray | None = None) -> None:
    """Refuse an MDP whose values float64 cannot hold: every value and every iterate lies
    within ``max|R| / (1 - gamma) + max|V0|``, and half the largest float is kept for the
    changes between iterates (rewards of 1e308 would overflow to inf - inf = NaN)."""
    if V0 is not None and not np.all(np.isfinite(V0)):
        raise ValueError(f"V0 must be finite (no NaN or inf); got {check.show(V0)}")
    r = float(np.abs(mdp.R).max())
    v0 = 0.0 if V0 is None or V0.size == 0 else float(np.abs(V0).max())
    with np.errstate(over="ignore"):
        bound = r / (1.0 - mdp.gamma) + v0
    if not bound < np.finfo(float).max / 2:
        raise ValueError(
            f"R is too large for float64 values: rewards up to {r:.3g} with gamma = "
            f"{mdp.gamma:g} give values up to max|R| / (1 - gamma) = {bound:.3g}; rescale R"
        )


def bellman_backup(mdp: FiniteMDP, V: np.ndarray) -> np.ndarray:
    """One-step look-ahead ``Q[s, a] = R[s, a] + gamma sum_s' P[s, a, s'] V[s']``.

    ``V`` has shape (S,); the result has shape (S, A).  With ``V = V_pi`` this is
    ``Q_pi`` (Eq 3-4, corrected: ``P[s, a, :]``, not ``P[s, pi(s), :]``); its maximum over
    ``a`` is the right-hand side of the Bellman optimality equation (Eq 3-3, corrected:
    ``R[s, a]`` and ``P[s, a, :]`` inside the max).
    """
    V = _check_values(mdp, V)
    return mdp.R + mdp.gamma * (mdp.P @ V)


def bellman_sweep(P: np.ndarray, R: np.ndarray, gamma: float, V: np.ndarray) -> np.ndarray:
    """One sweep of value iteration on plain arrays: ``V_new[s] = max_a Q[s, a]`` (Eq 3-3).

    ``Q[s, a] = R[s, a] + gamma sum_s' P[s, a, s'] V[s']`` is the look-ahead of
    :func:`bellman_backup`; every state is updated from the *old* ``V`` (a synchronous
    sweep).  Shapes: ``P`` (S, A, S), ``R`` (S, A), ``V`` (S,); returns (S,).  The reference
    for the build-it exercise of ``01_mdps_and_bellman.ipynb``; pass a sweep of the same
    signature to :func:`value_iteration_history` to iterate your own.
    """
    P, R, V = np.asarray(P, dtype=float), np.asarray(R, dtype=float), np.asarray(V, dtype=float)
    if P.ndim != 3 or P.shape[0] != P.shape[2] or R.shape != P.shape[:2]:
        raise ValueError(f"P must be (S, A, S) and R (S, A), got {P.shape} and {R.shape}")
    if V.shape != (P.shape[0],):
        raise ValueError(f"V must have shape (S,) = ({P.shape[0]},), got {V.shape}")
    return (R + gamma * (P @ V)).max(axis=1)


def bellman_residual(mdp: FiniteMDP, V: np.ndarray) -> float:
    """``max_s |max_a bellman_backup(V)[s, a] - V[s]|``: zero exactly at ``V = V*``."""
    V = _check_values(mdp, V)
    return float(np.max(np.abs(bellman_backup(mdp, V).max(axis=1) - V)))


def _policy_matrix(mdp: FiniteMDP, policy: np.ndarray) -> np.ndarray:
    """A policy as probabilities ``pi[s, a]`` of shape (S, A)."""
    pol = np.asarray(policy)
    S, A = mdp.n_states, mdp.n_actions
    if pol.shape == (S,):
        if not np.issubdtype(pol.dtype, np.integer):
            if not np.all(np.equal(np.mod(pol, 1), 0)):
                raise ValueError("a deterministic policy must hold integer actions")
            pol = pol.astype(int)
        if pol.min() < 0 or pol.max() >= A:
            raise ValueError(f"policy actions must lie in 0..{A - 1}, got {pol.min()}..{pol.max()}")
        return np.eye(A)[pol]
    if pol.shape == (S, A):
        pol = pol.astype(float)
        if pol.min() < 0 or np.any(np.abs(pol.sum(axis=1) - 1) > 1e-8):
            raise ValueError("a stochastic policy pi[s, a] must have rows that are distributions")
        return pol
    raise ValueError(
        f"policy must be actions of shape (S,) = ({S},) or probabilities of shape "
        f"(S, A) = ({S}, {A}), got shape {pol.shape}"
    )


def policy_evaluation(mdp: FiniteMDP, policy: np.ndarray) -> np.ndarray:
    """Exact value ``V_pi`` of a policy, shape (S,), by solving ``(I - gamma P_pi) V = R_pi``.

    ``policy`` is either an action per state, shape (S,) of ints, or probabilities
    ``pi[s, a]`` of shape (S, A).  This solves Eq 3-2 exactly: the expected discounted
    return when actions are drawn from ``pi``.  The matrix is invertible because
    ``gamma < 1``.

    Taught in ``01_mdps_and_bellman.ipynb``.
    """
    policy = check.array("policy", policy)
    _check_value_scale(mdp)
    pi = _policy_matrix(mdp, policy)
    P_pi = np.einsum("sa,sat->st", pi, mdp.P)
    R_pi = np.einsum("sa,sa->s", pi, mdp.R)
    return np.linalg.solve(np.eye(mdp.n_states) - mdp.gamma * P_pi, R_pi)


def value_iteration(
    mdp: FiniteMDP,
    tol: float = 1e-10,
    max_iter: int = 100_000,
    V0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal values by value iteration: ``V <- max_a bellman_backup(V)`` until converged.

    Stops when ``gamma / (1 - gamma) * max|V_new - V| < tol``, which guarantees
    ``max|V - V*| < tol`` (the backup is a gamma-contraction).  Returns ``(V, Q)`` with
    ``V`` of shape (S,) and ``Q = bellman_backup(mdp, V)`` of shape (S, A), so
    ``V = Q.max(axis=1)`` up to the last step.

    Taught in ``01_mdps_and_bellman.ipynb``.
    """
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    max_iter = check.integer("max_iter", max_iter, minimum=1)
    if int(max_iter) < 1:
        raise ValueError(f"max_iter must be at least 1, got {max_iter}")
    V = np.zeros(mdp.n_states) if V0 is None else _check_values(mdp, V0, "V0").copy()
    _check_value_scale(mdp, V)
    g = mdp.gamma
    for _ in range(int(max_iter)):
        V_new = bellman_backup(mdp, V).max(axis=1)
        change = float(np.max(np.abs(V_new - V)))
        V = V_new
        if g * change < tol * (1 - g) or change == 0.0:
            break
    else:
        raise ValueError(
            f"value iteration did not reach tol={tol} in {max_iter} iterations "
            f"(last change {change:.3g}); raise max_iter or tol"
        )
    return V, bellman_backup(mdp, V)


def value_iteration_history(
    mdp: FiniteMDP,
    n_iter: int,
    V0: np.ndarray | None = None,
    sweep: Callable[[np.ndarray, np.ndarray, float, np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """The first ``n_iter`` iterates of value iteration, ``V_0, ..., V_n``, shape (n_iter + 1, S).

    ``V_0`` is zero unless given.  ``sweep(P, R, gamma, V) -> V_new`` replaces
    :func:`bellman_sweep` (notebook 01 runs the learner's own sweep through it).  Used to
    step through value iteration in notebook 01.
    """
    if int(n_iter) != n_iter or n_iter < 0:
        raise ValueError(f"n_iter must be a non-negative integer, got {n_iter}")
    if sweep is not None and not callable(sweep):
        raise ValueError(f"sweep must be a function (P, R, gamma, V) -> V, got {sweep!r}")
    V = np.zeros(mdp.n_states) if V0 is None else _check_values(mdp, V0, "V0").copy()
    _check_value_scale(mdp, V)
    out = [V]
    for _ in range(int(n_iter)):
        if sweep is None:
            V = bellman_backup(mdp, V).max(axis=1)
        else:
            V = _check_values(mdp, sweep(mdp.P, mdp.R, mdp.gamma, V.copy()), "sweep(...)")
        out.append(V)
    return np.stack(out)


def greedy_actions(Q: np.ndarray, tol: float = TIE_TOL) -> np.ndarray:
    """Which actions are greedy: ``mask[s, a]`` is True where ``Q[s, a] >= max_a Q[s] - tol``.

    ``Q`` has shape (S, A); so has the boolean result.  Every row has at least one True.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2:
        raise ValueError(f"Q must have shape (S, A), got {Q.shape}")
    return Q >= Q.max(axis=1, keepdims=True) - tol


def greedy_policy(Q: np.ndarray, tol: float = TIE_TOL, stochastic: bool = False) -> np.ndarray:
    """A greedy policy for ``Q`` (S, A).

    With ``stochastic=False`` (default): one action per state, shape (S,), the lowest-index
    action among the ties (values within ``tol`` of the best).  With ``stochastic=True``:
    probabilities ``pi[s, a]`` of shape (S, A), uniform over the ties.
    """
    mask = greedy_actions(Q, tol)
    if stochastic:
        return mask / mask.sum(axis=1, keepdims=True)
    return np.argmax(mask, axis=1)


def random_mdp(
    n_states: int,
    n_actions: int,
    gamma: float = 0.9,
    seed: int | None = None,
    n_successors: int | None = None,
) -> FiniteMDP:
    """A random MDP for tests and exercises: rewards ~ N(0, 1), sparse random transitions.

    Each ``P[s, a, :]`` puts Dirichlet(1) weights on ``n_successors`` states (all states if
    None) drawn at random.
    """
    rng = np.random.default_rng(seed)
    S, A = int(n_states), int(n_actions)
    k = S if n_successors is None else int(n_successors)
    if not 1 <= k <= S:
        raise ValueError(f"n_successors must be in 1..{S}, got {n_successors}")
    P = np.zeros((S, A, S))
    for s in range(S):
        for a in range(A):
            succ = rng.choice(S, size=k, replace=False)
            P[s, a, succ] = rng.dirichlet(np.ones(k))
    R = rng.normal(size=(S, A))
    return FiniteMDP(P, R, gamma)
