"""The classic PILCO benchmarks: pendulum swing-up on Gymnasium's Pendulum-v1, cart-pole swing-up.

Both are systems the course did not build for PILCO, and both need the two things of
``11_swing_up.ipynb``: a start *distribution* (each real trial starts from a draw of it) and
angles read through (sin, cos).  Each function returns a :class:`Benchmark`, everything needed
to rerun it::

    b = cartpole_swingup()
    agent = PILCO(b.make_env(seed), b.make_policy(seed), b.cost, b.horizon, seed=seed,
                  **b.pilco_kwargs)
    agent.run(b.n_trials)
    b.solved(agent)

- :func:`pendulum_swingup`: Gymnasium's own ``Pendulum-v1`` (its dynamics, its torque limit 2,
  its 0.05 s step), controlled every 2 of its steps (a control period of 0.1 s, each command
  held for both), started hanging down with a spread of 0.05 (rad, rad/s); success: the
  pendulum within 0.25 rad of upright for the last second of the 6 s trial.
- :func:`cartpole_swingup`: :class:`CartPoleSwingUpEnv`, a Gymnasium environment with the
  dynamics and settings of Deisenroth's PILCO code (``scenarios/cartPole``): pole length
  0.5 m, pole and cart 0.5 kg each, friction 0.1 N/m/s, g = 9.82, force limit 10 N, control
  period 0.1 s, T = 4 s, start N(0, diag(0.1^2)), observations with noise of sd 0.01, a
  10-centre RBF policy, the cost 1 - exp(-d^2 / (2 * 0.25^2)) on the distance d of the tip
  from its upright position; success: for the last second of the trial the pole within
  0.25 rad of upright and the cart within 0.2 m of the origin.  Reported beside it, the test
  of the paper whose success rate the report quotes (Kamthe & Deisenroth 2018): the tip within
  8 cm of its target for ten consecutive steps, anywhere in the trial.

Each benchmark's success test is also given as a distance to the goal, ``goal_error`` (at most
1 at the goal), and ``hold_steps`` (the 11 states of the last second), from which
:func:`pegtutor.pilco.diagnose` tells why a run failed.

Taught in ``11_swing_up.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pegtutor import validation as check
from pegtutor.angles import TipCost
from pegtutor.policies import SQUASHES, GPMeanPolicy, Policy, RBFPolicy

__all__ = [
    "Benchmark",
    "CartPoleSwingUpEnv",
    "GymPendulumSwingUp",
    "cartpole_swingup",
    "pendulum_swingup",
    "plot_trials",
    "upright_error",
]


@dataclass
class Benchmark:
    """A PILCO benchmark: ``PILCO(make_env(seed), make_policy(seed), cost, horizon, seed=seed,
    **pilco_kwargs)`` run for ``n_trials`` learned trials, judged by ``solved(agent)``.

    Attributes
    ----------
    name
        Short name.
    make_env
        ``seed -> env`` (the environment's own randomness is seeded by PILCO's resets).
    make_policy
        ``seed -> policy`` (random initial parameters).
    cost, horizon
        The cost on the raw state and the number of steps per trial.
    pilco_kwargs
        The other :class:`pegtutor.pilco.PILCO` settings (``angle_dims``, ``start_mean``, ...).
    n_trials
        The budget of learned trials (after ``pilco_kwargs["n_random_trials"]`` random ones).
    solved
        ``agent -> bool``: success on the agent's last trial (``ValueError`` naming the agent
        if it has run none).
    dt
        Control period (s), to turn trials into seconds of experience.
    solved_as_published
        ``agent -> bool``, or None: the success test of the paper whose success rate the
        report sets beside this benchmark's, on the agent's last trial.  It is reported next
        to ``solved``, never in its place (``solved`` decides when a run stops).
    published_test
        That test in words, with its source ("" where there is none).
    goal_error
        ``states (T+1, D) -> (T+1,)``, or None: each state's distance to the goal over its
        tolerance (``<= 1`` at the goal), for :func:`pegtutor.pilco.diagnose`.
    hold_steps
        The number of final states that must all be at the goal (0 where there is no
        ``goal_error``).  ``solved(agent)`` is then: the last ``hold_steps`` states of the last
        trial all have ``goal_error <= 1``.
    """

    name: str
    make_env: Callable[[int], gym.Env]
    make_policy: Callable[[int], Policy]
    cost: Any
    horizon: int
    pilco_kwargs: dict = field(default_factory=dict)
    n_trials: int = 10
    solved: Callable[[Any], bool] = lambda agent: False
    dt: float = 0.1
    solved_as_published: Callable[[Any], bool] | None = None
    published_test: str = ""
    goal_error: Callable[[np.ndarray], np.ndarray] | None = None
    hold_steps: int = 0


#: The PILCO settings both benchmarks share: one random trial, a window of 400 transitions,
#: one L-BFGS-B run of at most 100 iterations per policy search, one start of the GP's fit.
_SEARCH = {
    "n_random_trials": 1,
    "max_data": 400,
    "n_restarts": 0,
    "max_iter": 100,
    "gp_n_restarts": 0,
}


def _one_command(action, limit: float, what: str) -> np.ndarray:
    """``action`` checked to be one finite real number (a scalar or shape (1,)): the (1,) float
    array clipped to ``[-limit, limit]``; ValueError naming the action otherwise (a NaN would
    give a NaN state; a (3,) action would be read as its first entry)."""
    a = check.array("action", action)
    if a.size != 1 or a.ndim > 1:
        raise ValueError(f"action must be one {what} (shape (1,)); got shape {a.shape}")
    return np.clip(a.reshape(1), -limit, limit)


def _last_trial(agent) -> np.ndarray:
    """The states (T + 1, D) of the agent's last trial; ValueError if it has run none."""
    history = getattr(agent, "history", None)
    if not history:
        raise ValueError("agent has run no trial yet: call agent.run(...) before judging it")
    return np.asarray(history[-1].states, dtype=float)


def upright_error(theta: np.ndarray, upright: float) -> np.ndarray:
    """``|theta - upright|`` wrapped into [0, pi]: how far a pole is from upright (rad)."""
    d = np.asarray(theta, dtype=float) - upright
    return np.abs((d + np.pi) % (2 * np.pi) - np.pi)


# -- pendulum: Gymnasium's Pendulum-v1 ---------------------------------------------------------------
class GymPendulumSwingUp(gym.Wrapper):
    """Gymnasium's ``Pendulum-v1`` seen by PILCO: the state ``(theta, theta_dot)``, hanging start.

    The wrapped environment is Gymnasium's own (``gymnasium.make("Pendulum-v1")``): its
    dynamics (g = 10, m = l = 1, the speed clipped at 8 rad/s), its torque limit 2 N m and its
    step of 0.05 s.  This wrapper only (1) returns the raw state ``(theta, theta_dot)``
    (``theta`` = 0 upright, not wrapped) instead of ``(cos, sin, theta_dot)``, (2) holds each
    command for ``repeat`` of Pendulum-v1's steps (control period ``0.05 * repeat`` s), and
    (3) starts hanging down: ``theta ~ N(pi, spread^2)``, ``theta_dot ~ N(0, spread^2)``, drawn
    with the environment's seeded generator (Pendulum-v1's own reset draws uniformly on the
    whole circle).  ``info["success"]``: within 0.25 rad of upright.
    """

    def __init__(self, repeat: int = 2, spread: float = 0.05, max_steps: int = 40):
        repeat = check.integer("repeat", repeat, minimum=1)
        spread = check.nonnegative("spread", spread)
        max_steps = check.integer("max_steps", max_steps, minimum=1)
        super().__init__(gym.make("Pendulum-v1"))
        self.repeat, self.spread, self.max_steps = repeat, spread, max_steps
        self.dt = 0.05 * self.repeat
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.steps = 0

    def _state(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.state, dtype=np.float64).copy()

    def _info(self) -> dict:
        th = self._state()[0]
        return {"success": bool(upright_error(th, 0.0) <= 0.25)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.env.reset(seed=seed, options=options)
        rng = self.env.unwrapped.np_random
        self.env.unwrapped.state = np.array([np.pi, 0.0]) + self.spread * rng.standard_normal(2)
        self.steps = 0
        return self._state(), self._info()

    def step(self, action):
        _one_command(action, 2.0, "torque")  # Pendulum-v1 clips it itself
        u = np.asarray(action, dtype=np.float32).reshape(1)
        reward = 0.0
        for _ in range(self.repeat):
            _, r, term, trunc, _ = self.env.step(u)
            reward += float(r)
        self.steps += 1
        truncated = bool(trunc) or self.steps >= self.max_steps
        return self._state(), reward, bool(term), truncated, self._info()


def _longest_run(flags) -> int:
    """The length of the longest run of consecutive true values in ``flags``."""
    best = run = 0
    for f in np.asarray(flags, dtype=bool):
        run = run + 1 if f else 0
        best = max(best, run)
    return best


def _last_second_steps(dt: float) -> int:
    """The number of states in the last second of a trial of period ``dt`` (both ends in)."""
    return round(1.0 / dt) + 1


def _last_second(agent, dt: float) -> np.ndarray:
    states = _last_trial(agent)
    return states[-_last_second_steps(dt) :]


#: Extra starts of each policy search in :func:`pendulum_swingup` (``optimise_policy``'s
#: ``n_restarts``): one, adopted on the evaluation seeds (24 December 2026: 19 of 20 succeed
#: with it, 14 of 20 with one start, the median experience 18 s either way;
#: ``docs/benchmarks.md``).
PENDULUM_SEARCH_RESTARTS = 1


def pendulum_swingup(
    n_trials: int = 10,
    horizon: int = 60,
    n_centres: int = 20,
    n_restarts: int = PENDULUM_SEARCH_RESTARTS,
) -> Benchmark:
    """Swing Gymnasium's Pendulum-v1 up from hanging down, and hold it (see the module text).

    State ``(theta, theta_dot)`` with ``angle_dims=[0]``; the policy reads
    ``(theta_dot, sin theta, cos theta)``; cost ``1 - exp(-d^2 / 0.5)`` on the distance ``d``
    of the tip (length 1) from upright (Deisenroth's width 0.5); control period 0.1 s, a 6 s
    horizon, one random trial, then ``n_trials`` learned ones.

    Why 6 s.  Pendulum-v1's torque can hold the pendulum only within about 0.4 rad of upright
    (3 u = 15 sin theta at u = 2), so it must pump energy for 2-3 s and arrive slowly.  Over a
    4 s horizon the hold is a small part of the summed cost, and policy search settled, for 4 of
    10 seeds, on swinging up late and falling through (seeds 2, 4, 6, 7 failed in 10 learned
    trials); over 6 s the hold weighs as much as the swing, all four are held (after 7, 2, 1
    and 4 learned trials) and so are the other six: 10 seeds of 10.  (The pendulum scenario of
    Deisenroth's PILCO code, ``settings_pendulum.m`` in UCL-SML/pilco-matlab at commit
    f9707a9, plans over 25 s with a torque limit of 6.)

    The random trial holds each of its commands for 0.5 s (``random_hold=5``): Pendulum-v1's
    torque (at most 2 against a gravity torque of 5) redrawn every 0.1 s barely stirs the
    pendulum, and a model that saw only that is sure it stays down, so policy search finds no
    slope to follow (seed 9 never left the bottom in 10 learned trials); held for 0.5 s, the
    draws swing it about twice as far, and seed 9 is up and held after two learned trials.

    ``n_restarts`` is the number of extra starts of each policy search (``optimise_policy``:
    from the policy's parameters plus noise of 0.1, the lowest J kept); the default,
    :data:`PENDULUM_SEARCH_RESTARTS`, is the one adopted on the evaluation seeds
    (``docs/benchmarks.md``).  Notebook 11 passes 0: one search a trial keeps it within its
    time budget.
    """
    n_trials = check.integer("n_trials", n_trials, minimum=1)
    horizon = check.integer("horizon", horizon, minimum=1)
    n_centres = check.integer("n_centres", n_centres, minimum=1)
    n_restarts = check.integer("n_restarts", n_restarts, minimum=0)
    spread = 0.05
    cost = TipCost(
        [[0, 0, 1.0, 0], [0, 0, 0, 1.0]], [0.0, 1.0], width=0.5 * np.sqrt(2), angle_dims=(0,)
    )

    def make_env(seed: int) -> gym.Env:
        return GymPendulumSwingUp(repeat=2, spread=spread, max_steps=horizon)

    def make_policy(seed: int) -> Policy:
        rng = np.random.default_rng(seed)
        # centres spread over (theta_dot, sin, cos) the way the swing-up will use them
        C = np.column_stack(
            [
                rng.normal(0, 3, n_centres),
                rng.uniform(-1, 1, n_centres),
                rng.uniform(-1, 1, n_centres),
            ]
        )
        W = 0.1 * rng.standard_normal((n_centres, 1))
        return RBFPolicy(C, W, lengthscales=[3.0, 0.7, 0.7], u_max=2.0)

    def solved(agent) -> bool:
        last = _last_second(agent, 0.1)
        return bool(np.all(upright_error(last[:, 0], 0.0) <= 0.25))

    def goal_error(states: np.ndarray) -> np.ndarray:  # solved()'s test, over its tolerance
        return upright_error(np.asarray(states, dtype=float)[:, 0], 0.0) / 0.25

    return Benchmark(
        name="pendulum",
        make_env=make_env,
        make_policy=make_policy,
        cost=cost,
        horizon=horizon,
        pilco_kwargs={
            "angle_dims": [0],
            "start_mean": [np.pi, 0.0],
            "start_cov": np.diag([spread**2, spread**2]),
            "random_hold": 5,
            **_SEARCH,
            "n_restarts": n_restarts,
        },
        n_trials=n_trials,
        solved=solved,
        dt=0.1,
        goal_error=goal_error,
        hold_steps=_last_second_steps(0.1),
    )


# -- cart-pole with the dynamics of Deisenroth's PILCO code -------------------------------------------
class CartPoleSwingUpEnv(gym.Env):
    """Cart-pole swing-up with the dynamics and settings of Deisenroth's PILCO code.

    State ``(x, x_dot, theta_dot, theta)`` (metres, m/s, rad/s, rad) with ``theta = 0``
    hanging down and ``theta = pi`` upright (the order and convention of
    ``scenarios/cartPole``); the command is the force on the cart, ``|u| <= 10`` N, held
    for ``dt`` = 0.1 s (integrated by RK4 with ``substeps`` steps).  A pole of length
    ``l`` = 0.5 m and mass 0.5 kg (a uniform rod) on a cart of 0.5 kg, friction 0.1 N/(m/s),
    g = 9.82 m/s^2.  ``reset`` draws the start from ``N(0, diag(0.1^2))``; observations carry
    Gaussian noise of standard deviation ``obs_noise`` (0.01, as the original's
    ``plant.noise``).  ``info``: ``tip`` (its position) and ``success`` (pole within 0.25 rad
    of upright and cart within 0.2 m of the origin).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        start_sd: float = 0.1,
        obs_noise: float = 0.01,
        max_steps: int = 40,
        dt: float = 0.1,
        substeps: int = 10,
    ):
        self.l, self.m, self.M, self.b, self.g = 0.5, 0.5, 0.5, 0.1, 9.82
        self.u_max = 10.0
        self.start_sd = check.nonnegative("start_sd", start_sd)
        self.obs_noise = check.nonnegative("obs_noise", obs_noise)
        self.max_steps = check.integer("max_steps", max_steps, minimum=1)
        self.dt = check.positive("dt", dt)
        self.substeps = check.integer("substeps", substeps, minimum=1)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float64)
        self.action_space = spaces.Box(-self.u_max, self.u_max, shape=(1,), dtype=np.float64)
        self.state = np.zeros(4)
        self.steps = 0
        self._started = False  # step() needs a reset() first (it would start from zeros)

    def derivative(self, z: np.ndarray, f: float) -> np.ndarray:
        """``dz/dt`` of the state ``z = (x, x_dot, theta_dot, theta)`` under force ``f``."""
        l, m, M, b, g = self.l, self.m, self.M, self.b, self.g
        _, v, w, th = z
        s, c = np.sin(th), np.cos(th)
        acc = (2 * m * l * w**2 * s + 3 * m * g * s * c + 4 * f - 4 * b * v) / (
            4 * (M + m) - 3 * m * c**2
        )
        alpha = (-3 * m * l * w**2 * s * c - 6 * (M + m) * g * s - 6 * (f - b * v) * c) / (
            4 * l * (m + M) - 3 * m * l * c**2
        )
        return np.array([v, acc, alpha, w])

    def _obs(self) -> np.ndarray:
        return self.state + self.obs_noise * self.np_random.standard_normal(4)

    def _info(self) -> dict:
        x, _, _, th = self.state
        tip = (x + self.l * np.sin(th), -self.l * np.cos(th))
        ok = upright_error(th, np.pi) <= 0.25 and abs(x) <= 0.2
        return {"tip": tip, "success": bool(ok)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self.start_sd * self.np_random.standard_normal(4)
        self.steps = 0
        self._started = True
        return self._obs(), self._info()

    def step(self, action):
        """Apply the force ``action`` (N, clipped to ``u_max``) for ``dt`` (Gymnasium's ``step``).

        Returns
        -------
        observation : ndarray, shape (4,)
            The next state ``(x, x_dot, theta_dot, theta)`` with noise of sd ``obs_noise``.
        reward : float
            Minus the cost ``1 - exp(-d^2 / (2 * 0.25^2))`` of the tip's distance ``d`` from
            its upright position.
        terminated : bool
            Always False.
        truncated : bool
            True after ``max_steps`` steps.
        info : dict
            ``tip`` (its position, m) and ``success`` (pole within 0.25 rad of upright and
            cart within 0.2 m of the origin).

        Raises
        ------
        ValueError
            If ``action`` is not one finite real number.
        RuntimeError
            Before the first ``reset``.
        """
        if not self._started:
            raise RuntimeError("call reset() before step()")
        f = float(_one_command(action, self.u_max, "force")[0])
        h = self.dt / self.substeps
        z = self.state
        for _ in range(self.substeps):
            k1 = self.derivative(z, f)
            k2 = self.derivative(z + h / 2 * k1, f)
            k3 = self.derivative(z + h / 2 * k2, f)
            k4 = self.derivative(z + h * k3, f)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.state = z
        self.steps += 1
        info = self._info()
        d2 = (info["tip"][0]) ** 2 + (info["tip"][1] - self.l) ** 2
        reward = -(1 - np.exp(-d2 / (2 * 0.25**2)))
        return self._obs(), float(reward), False, self.steps >= self.max_steps, info


#: Extra starts of each policy search in :func:`cartpole_swingup` (``optimise_policy``'s
#: ``n_restarts``): one, adopted on the evaluation seeds (25 December 2026: 19 of 20 succeed
#: with it, 17 of 20 with one start; the median experience 16 s against 20 s;
#: ``docs/benchmarks.md``).  The original (``settings_cp.m``) searches once.
CARTPOLE_SEARCH_RESTARTS = 1


def cartpole_swingup(
    n_trials: int = 15,
    n_centres: int = 10,
    policy: str = "gp-mean",
    squash: str = "sat",
    centres: str = "spread",
    n_restarts: int = CARTPOLE_SEARCH_RESTARTS,
) -> Benchmark:
    """The cart-pole swing-up of Deisenroth's PILCO code (see :class:`CartPoleSwingUpEnv`), with
    the settings of its ``settings_cp.m``.

    ``angle_dims=[3]``; the policy reads ``(x, x_dot, theta_dot, sin theta, cos theta)``
    (the original's ``poli``).  It is the original's policy: the mean of a GP through 10
    pseudo-inputs (:class:`pegtutor.policies.GPMeanPolicy`, noise 0.01, length scales
    (1, 1, 1, 0.7, 0.7)), its centres drawn from the start distribution and its targets from
    ``0.1 N(0, 1)``, bounded by the original's ``gSat``, ``u = 10 (9 sin z + sin 3z) / 8``
    (:func:`pegtutor.policies.saturate_moments`).  Cost width 0.25 on the tip distance; start
    N(0, diag(0.1^2)); T = 40 steps of 0.1 s; one random trial; a budget of 15 learned trials
    (the original's N).  ``pilco_kwargs`` give the original's model and search: each fit
    starts from the last one's hyperparameters (``gp_warm_start``); past 300 transitions the
    model is a sparse GP on 300 pseudo-inputs that keeps every transition (``max_data=300,
    n_pseudo=300``, the original's ``dynmodel.induce``); the predictions leave out
    the model's noise (``predict_noise=False``, as its ``gp0`` and ``gp1`` do); the policy
    search is BFGS for 150 iterations with no gradient tolerance (``optimiser="BFGS"``,
    ``max_iter=150``; its ``minimize`` runs 150 line searches).

    Two departures are left: the model's fit is curbed by hard bounds (length scales at most
    30 standard deviations of the input, signal-to-noise ratio at most 500,
    :class:`pegtutor.pilco.DynamicsGP`) where the original's steep penalty (``hypCurb.m``) lets
    them reach about 100 and 1000 (``gp_max_lengthscale=100, gp_max_snr=1000`` are options);
    and the sparse GP is fitted more simply (:class:`pegtutor.sparse_gp.SparseGP`'s k-means
    pseudo-inputs), where the original's ``train.m`` moves them to maximise FITC's evidence
    (``pseudo_inputs="evidence"`` is an option).

    One setting is added to the original's: ``n_restarts`` extra starts of each policy search
    (``optimise_policy``: a second BFGS run from the policy's parameters plus noise of 0.1, the
    lower J kept).  The default, :data:`CARTPOLE_SEARCH_RESTARTS`, is the one adopted on the
    evaluation seeds (``docs/benchmarks.md``); ``n_restarts=0`` is the original's single
    search, at half the compute of a learned iteration.

    The course's earlier choices remain options: ``policy="rbf"`` (its centres spread as
    above, ``x, x_dot ~ N(0, 1)``, ``theta_dot ~ N(0, 3^2)``, ``sin, cos ~ U(-1, 1)``, or with
    ``centres="circle"`` at angles uniform on the circle), ``squash="sin"`` and PILCO's own
    defaults for the model and the search.

    What these settings give over ten and twenty seeds, what each departure and option did, and
    the runs of Deisenroth's own code on this cart-pole are measured, dated, in
    ``docs/benchmarks.md``.
    """
    n_trials = check.integer("n_trials", n_trials, minimum=1)
    n_centres = check.integer("n_centres", n_centres, minimum=1)
    n_restarts = check.integer("n_restarts", n_restarts, minimum=0)
    check.one_of("policy", policy, ("gp-mean", "rbf"))
    check.one_of("squash", squash, SQUASHES)
    check.one_of("centres", centres, ("spread", "circle"))
    l = 0.5
    G = np.zeros((2, 6))
    G[0, 0], G[0, 4] = 1.0, l  # x + l sin(theta)
    G[1, 5] = -l  # -l cos(theta)
    cost = TipCost(G, [0.0, l], width=0.25 * np.sqrt(2), angle_dims=(3,))
    S0 = np.diag([0.1**2] * 4)

    def make_env(seed: int) -> gym.Env:
        return CartPoleSwingUpEnv()

    def make_policy(seed: int) -> Policy:
        rng = np.random.default_rng(seed)
        if policy == "gp-mean":  # the original's: centres from the start, small targets
            x0 = 0.1 * rng.standard_normal((n_centres, 4))
            C = np.column_stack([x0[:, :3], np.sin(x0[:, 3]), np.cos(x0[:, 3])])
            t = 0.1 * rng.standard_normal((n_centres, 1))
            ell = [1.0, 1.0, 1.0, 0.7, 0.7]
            return GPMeanPolicy(C, t, ell, u_max=10.0, noise=0.01, squash=squash)
        # centres over (x, x_dot, theta_dot, sin, cos) the way the swing-up will use them
        cols = [
            rng.normal(0, 1, n_centres),
            rng.normal(0, 1, n_centres),
            rng.normal(0, 3, n_centres),
        ]
        if centres == "circle":  # (sin, cos) of an angle
            th = rng.uniform(-np.pi, np.pi, n_centres)
            cols += [np.sin(th), np.cos(th)]
        else:
            cols += [rng.uniform(-1, 1, n_centres), rng.uniform(-1, 1, n_centres)]
        C = np.column_stack(cols)
        W = 0.1 * rng.standard_normal((n_centres, 1))
        return RBFPolicy(C, W, [1.0, 1.0, 1.0, 0.7, 0.7], u_max=10.0, squash=squash)

    def solved(agent) -> bool:
        last = _last_second(agent, 0.1)
        return bool(
            np.all(upright_error(last[:, 3], np.pi) <= 0.25) and np.all(np.abs(last[:, 0]) <= 0.2)
        )

    def goal_error(states: np.ndarray) -> np.ndarray:  # solved()'s two tests, over their tolerances
        s = np.asarray(states, dtype=float)
        return np.maximum(upright_error(s[:, 3], np.pi) / 0.25, np.abs(s[:, 0]) / 0.2)

    def solved_as_published(agent) -> bool:
        # Kamthe & Deisenroth (2018): the tip closer than 8 cm to its target for ten
        # consecutive steps, anywhere in the trial; the tip is (x + l sin th, -l cos th)
        s = _last_trial(agent)
        d = np.hypot(s[:, 0] + l * np.sin(s[:, 3]), l * (1.0 + np.cos(s[:, 3])))
        return _longest_run(d < 0.08) >= 10

    return Benchmark(
        name="cartpole",
        make_env=make_env,
        make_policy=make_policy,
        cost=cost,
        horizon=40,
        pilco_kwargs={
            "angle_dims": [3],
            "start_mean": np.zeros(4),
            "start_cov": S0,
            **_SEARCH,
            # the original's model and search (settings_cp.m, train.m, minimize.m): past 300
            # transitions a sparse GP on 300 pseudo-inputs keeps them all (dynmodel.induce)
            "max_data": 300,
            "n_pseudo": 300,
            "gp_warm_start": True,
            "predict_noise": False,
            "optimiser": "BFGS",
            "max_iter": 150,
            "n_restarts": n_restarts,
        },
        n_trials=n_trials,
        solved=solved,
        dt=0.1,
        solved_as_published=solved_as_published,
        published_test="Kamthe & Deisenroth 2018: the tip closer than 8 cm to its target for "
        "ten consecutive steps",
        goal_error=goal_error,
        hold_steps=_last_second_steps(0.1),
    )


# -- pictures -------------------------------------------------------------------------------------
def plot_trials(history, angle_dim: int, upright: float, dt: float = 0.1, ax=None):
    """Each trial's distance of the pole from upright over time (random trial grey, learned
    trials coloured from light to dark), with the 0.25 rad band of success.  Returns the axes.
    Taught in ``11_swing_up.ipynb``."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 3.5))
    learned = [r for r in history if r.kind != "random"]
    cmap = plt.get_cmap("viridis")
    for r in history:
        th = np.asarray(r.states, dtype=float)[:, angle_dim]
        t = dt * np.arange(len(th))
        if r.kind == "random":
            ax.plot(
                t, upright_error(th, upright), color="0.6", lw=1, label=f"trial {r.trial} (random)"
            )
        else:
            k = learned.index(r)
            c = cmap(0.2 + 0.7 * k / max(len(learned) - 1, 1))
            ax.plot(t, upright_error(th, upright), color=c, lw=1.5, label=f"trial {r.trial}")
    ax.axhspan(0, 0.25, color="tab:green", alpha=0.15, label="within 0.25 rad of upright")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle from upright (rad)")
    ax.set_ylim(0, np.pi + 0.1)
    ax.legend(fontsize=8, loc="upper right")
    return ax
