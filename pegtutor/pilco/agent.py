"""The PILCO loop: random trial(s), then {fit the GP, optimise the policy on it, run it}.

:meth:`PILCO.run` is the algorithm: each learned trial fits the dynamics model
(:class:`DynamicsGP`, or :class:`pegtutor.sparse_gp.SparseGP` beyond ``max_data``) on the
transitions, optimises the policy on the model (:func:`pegtutor.pilco.search.optimise_policy`),
predicts its trajectory (:func:`pegtutor.pilco.propagation.rollout`) and runs it on the real
environment, saving everything after each trial (:mod:`pegtutor.pilco.checkpoint`).

Taught in ``08_pilco.ipynb`` (and used in ``09_constrained_costs.ipynb``).
"""

from __future__ import annotations

import difflib
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pegtutor import validation as check
from pegtutor.angles import check_angle_dims
from pegtutor.gp import GaussianProcess
from pegtutor.pilco.checkpoint import MANIFEST, Checkpoint
from pegtutor.pilco.propagation import Prediction, policy_input, rollout
from pegtutor.pilco.search import OPTIMISERS, optimise_policy
from pegtutor.pilco.trial import TrialRecord
from pegtutor.policies import Policy
from pegtutor.sparse_gp import PSEUDO_INPUTS, SparseGP
from pegtutor.storage import DamagedFileError

# -- the dynamics model ---------------------------------------------------------------------------
#: PILCO's curbs on the model's fit (see :class:`DynamicsGP`): length scales in input standard
#: deviations, and the signal-to-noise ratio sigma_f / sigma_n.
MAX_LENGTHSCALE, MAX_SNR = 30.0, 500.0


class DynamicsGP(GaussianProcess):
    """The GP of :mod:`pegtutor.gp` with two curbs on its hyperparameters, as PILCO uses.

    A smooth, almost linear system (the puck, the arm's velocity loop) lets evidence
    maximisation run the length scales off towards infinity while the signal variance grows
    to match: the predictions stay right, but the moment-matching variance (Eq 3-17) becomes
    the difference of huge numbers and loses its digits -- predicted covariances stop being
    positive definite.  So, as Deisenroth's PILCO code does, two curbs:

    - length scales are bounded above by ``max_lengthscale`` times the input's standard
      deviation (a function that varies that slowly is already linear across the data):
      30 here, against :class:`GaussianProcess`'s general-purpose 1000;
    - the signal-to-noise ratio ``sigma_f / sigma_n`` is at most ``max_snr`` (500).

    Here they are hard bounds of the evidence maximisation.  The original adds a steep
    penalty to the evidence instead (``hypCurb.m``, power 30), which starts to bite near 100
    standard deviations and a ratio of 1000 (the values its ``train.m`` passes); ``PILCO``
    takes other values as ``gp_max_lengthscale`` and ``gp_max_snr``.  Both are options of
    :class:`GaussianProcess`; this class only sets PILCO's values.  They only matter for
    fitting; a saved model reloads as a plain ``GaussianProcess``.
    """

    def __init__(
        self, *args, max_lengthscale: float = MAX_LENGTHSCALE, max_snr: float = MAX_SNR, **kwargs
    ):
        super().__init__(*args, max_lengthscale=max_lengthscale, max_snr=max_snr, **kwargs)


# -- the loop -------------------------------------------------------------------------------------
class StartOutsideWarning(UserWarning):
    """A trial started far outside the start distribution PILCO planned from."""


def _count_collisions(infos: list[dict]) -> int:
    n = 0
    for info in infos:
        c = info.get("collisions", info.get("collision", 0))
        if isinstance(c, (list, tuple, set, dict)):
            n += int(len(c) > 0)
        else:
            n += int(bool(c))
    return n


def _success(infos: list[dict]) -> bool:
    """The default success rule: the environment's own ``info["success"]`` at the last step."""
    return bool(infos) and bool(infos[-1].get("success", False))


def _spaces(env) -> dict:
    """The environment's state size and action limits, as a checkpoint stores them."""
    box = env.action_space
    return {
        "state_dim": int(env.observation_space.shape[0]),
        "action_low": np.asarray(box.low, dtype=float).tolist(),
        "action_high": np.asarray(box.high, dtype=float).tolist(),
    }


class PILCO:
    """The PILCO loop on any Gymnasium environment with ``Box`` spaces and a start distribution.

    Parameters
    ----------
    env
        The real system.  Its ``reset`` may put the start anywhere (a fixed start, or a draw
        from a start distribution, as Gymnasium's control environments do); real trials start
        wherever ``reset`` puts them.
    policy
        The policy to learn (its current parameters are the first search start).
    cost
        A cost with ``cost(x)`` and ``expected(m, S, grad, var)`` (:mod:`pegtutor.costs`).
    horizon
        Steps per trial and prediction horizon T.
    start_mean, start_cov
        The start distribution ``x_0 ~ N(mu_0, S_0)`` that policy search plans from (as in
        Deisenroth's PILCO code).  ``start_mean`` (D,); ``start_cov`` a scalar (times the
        identity) or (D, D).  Either may be left None: it is then estimated from the starts
        observed so far (the first state of every trial), the mean by their average and the
        covariance by their sample covariance whose eigenvalues are floored at
        ``start_cov_floor`` (so a fixed start plans from ``start_cov_floor`` times the identity).
        A trial whose start lies outside the 99.9 % ellipsoid of the planned distribution gets
        a :class:`StartOutsideWarning`.
    start_cov_floor
        Smallest variance of the estimated ``S_0`` along any direction (default 1e-4: a spread
        of 1 cm in metres).  A little spread makes the policy robust near the start.
    n_random_trials
        Trials with uniformly random commands before the first policy.
    random_hold
        Each random command is held for this many steps (default 1: a new draw every step).
        Draws switched every step have little power at a slow system's own period: a
        pendulum hanging under Pendulum-v1's weak torque swings a median 0.6 rad under
        commands redrawn every 0.1 s and 1.2 rad under commands held for 0.5 s (20 seeds), and
        a model that has seen only the small swings is sure nothing else can happen.
    max_data
        Cap on the GP's training set.  When there are more transitions, the most recent
        ``max_data`` are used (a sliding window: older data are kept on disk, not in the
        model), so an iteration's cost stays bounded (the GP's work grows like n^2 to n^3).
        With ``n_pseudo`` set, nothing is forgotten instead.
    n_pseudo
        None (default): the sliding window above.  A whole number M with 10 <= M <= max_data:
        once the data outgrow ``max_data``, the model is a sparse GP
        (:class:`pegtutor.sparse_gp.SparseGP`, FITC) on *all* transitions with M
        pseudo-inputs (Deisenroth's PILCO code: 300), whose moment matching costs what a full
        GP on M points costs.
    pseudo_inputs
        How the sparse model is fitted (:class:`pegtutor.sparse_gp.SparseGP`): ``"kmeans"``
        (default; hyperparameters of a full GP on a random subset of M transitions,
        pseudo-inputs the k-means centres of all of them), ``"subset"`` (the subset itself) or
        ``"evidence"``, Deisenroth's ``train.m``: hyperparameters of a full GP on all
        transitions, then pseudo-inputs moved to maximise FITC's evidence; with
        ``gp_warm_start`` both start from the last trial's model, as there.
    n_restarts, max_iter
        Policy search: extra starts and the iteration limit of each.
    optimiser
        The policy search's method (:data:`OPTIMISERS`, see :func:`optimise_policy`):
        ``"L-BFGS-B"`` (default) or ``"BFGS"``, the search of Deisenroth's PILCO code, which
        does not stop on a small gradient.
    gp_n_restarts
        Extra starts of the GP's evidence maximisation.
    gp_max_lengthscale, gp_max_snr
        The curbs of the model's fit (:class:`DynamicsGP`): length scales at most
        ``gp_max_lengthscale`` times the input's standard deviation (default 30), signal-to-noise
        ratio at most ``gp_max_snr`` (default 500); both must exceed 1.  Deisenroth's PILCO code
        curbs the same two with a steep penalty near 100 and 1000 (its ``train.m``).
    gp_warm_start
        False (default): each trial's model fit starts from the data-scaled default.  True:
        from the hyperparameters of the last trial's fit, as Deisenroth's PILCO code does
        (``GaussianProcess(warm_start=True)``; the full GP, and the sparse one with
        ``pseudo_inputs="evidence"``).
    predict_noise
        True (default): every predicted step adds the model's noise variance (see
        :func:`propagate`); False: the prediction carries the model's uncertainty about the
        latent dynamics only, as Deisenroth's PILCO code does.
    seed
        Seeds the random trials, the environment's noise, the GP and the restarts.
    save_dir
        If given, the run is checkpointed there after every trial (:meth:`save`; resume with
        :meth:`load`).
    success, collisions
        ``fn(infos) -> bool / int`` from the list of ``info`` dicts of a trial; by default
        ``info["success"]`` of the last step (False if the environment does not say), and the
        number of steps whose ``info["collisions"]`` (or ``"collision"``) is non-empty / true.
        A task's own rules are passed here (the peg task's: :mod:`pegtutor.peg_task`).
    progress
        Print one line per trial.
    angle_dims
        State coordinates that are angles (e.g. ``[1]`` for a pendulum's theta).  The policy
        and the GP then read ``(x without its angles, sin x_A, cos x_A)``
        (:func:`policy_input`), so the policy's ``state_dim`` is D + k; the GP predicts the
        change of the raw state and the cost gets the raw state (a :class:`pegtutor.angles.TipCost`
        reads the angles through sin and cos itself).

    Taught in ``08_pilco.ipynb`` (angles and start distributions in ``11_swing_up.ipynb``).
    """

    def __init__(
        self,
        env,
        policy: Policy,
        cost,
        horizon: int,
        *,
        start_mean: np.ndarray | None = None,
        start_cov: float | np.ndarray | None = None,
        start_cov_floor: float = 1e-4,
        n_random_trials: int = 1,
        random_hold: int = 1,
        max_data: int = 300,
        n_pseudo: int | None = None,
        pseudo_inputs: str = "kmeans",
        n_restarts: int = 1,
        max_iter: int = 100,
        optimiser: str = "L-BFGS-B",
        gp_n_restarts: int = 1,
        gp_max_lengthscale: float = MAX_LENGTHSCALE,
        gp_max_snr: float = MAX_SNR,
        gp_warm_start: bool = False,
        predict_noise: bool = True,
        seed: int = 0,
        save_dir: str | Path | None = None,
        success: Callable[[list[dict]], bool] | None = None,
        collisions: Callable[[list[dict]], int] | None = None,
        progress: bool = True,
        angle_dims: list[int] | tuple[int, ...] | None = None,
    ):
        from gymnasium import spaces

        if not callable(policy) or not hasattr(policy, "moments"):
            raise ValueError(f"policy must be a pegtutor Policy; got {type(policy).__name__}")
        if env is not None:
            if not isinstance(env.observation_space, spaces.Box) or not isinstance(
                env.action_space, spaces.Box
            ):
                raise TypeError("PILCO needs an environment with Box observation and action spaces")
            D = env.observation_space.shape[0]
            F = env.action_space.shape[0]
            k = 0 if angle_dims is None else len(np.atleast_1d(angle_dims))
            if (policy.state_dim, policy.action_dim) != (D + k, F):
                raise ValueError(
                    f"the policy maps R^{policy.state_dim} -> R^{policy.action_dim} but the "
                    f"environment has D={D}, F={F}"
                    + (f" and {k} angles (the policy reads D + k = {D + k} inputs)" if k else "")
                )
            u_max = getattr(policy, "u_max", None)
            if u_max is not None:
                low, high = (
                    np.asarray(b, dtype=float)
                    for b in (env.action_space.low, env.action_space.high)
                )
                slack = 4 * np.finfo(env.action_space.dtype).eps  # a float32 box rounds u_max
                if np.any(u_max > high + slack * np.abs(high)) or np.any(
                    -u_max < low - slack * np.abs(low)
                ):
                    raise ValueError(
                        f"policy: its u_max = {check.show(u_max)} exceeds the environment's "
                        f"action limits (env.action_space.low = {check.show(low)}, high = "
                        f"{check.show(high)}); the commands it plans with would be clipped"
                    )
        if save_dir is not None and Path(save_dir).exists() and not Path(save_dir).is_dir():
            raise ValueError(f"save_dir must be a folder; {str(save_dir)!r} is a file")
        self.horizon = check.integer("horizon", horizon, minimum=1)
        if not (callable(getattr(cost, "expected", None)) and callable(cost)):
            raise ValueError(
                "cost must have cost(x) and expected(m, S) (a pegtutor.costs cost); got "
                f"{type(cost).__name__}"
            )
        for name, fn in (("success", success), ("collisions", collisions)):
            if fn is not None and not callable(fn):
                raise ValueError(f"{name} must be a function of the trial's infos; got {fn!r}")
        self.env, self.policy, self.cost = env, policy, cost
        k = 0 if angle_dims is None else len(np.atleast_1d(angle_dims))
        D = policy.state_dim - k
        self.state_dim = D
        self.angle_dims = check_angle_dims(angle_dims, D)
        self.start_cov_floor = check.positive("start_cov_floor", start_cov_floor)
        self._given_mean = None
        if start_mean is not None:
            self._given_mean = check.array("start_mean", start_mean, shape=(D,))
        self._given_cov = None
        if start_cov is not None:
            sc = check.array("start_cov", start_cov)
            self._given_cov = check.covariance(
                "start_cov", sc * np.eye(D) if sc.ndim == 0 else sc, D
            )
        # the planning distribution N(m0, start_cov), updated from the observed starts
        self.m0: np.ndarray | None = self._given_mean
        self.start_cov = (
            self._given_cov if self._given_cov is not None else self.start_cov_floor * np.eye(D)
        )
        self.n_random_trials = check.integer("n_random_trials", n_random_trials, minimum=1)
        self.random_hold = check.integer("random_hold", random_hold, minimum=1)
        self.max_data = check.integer("max_data", max_data, minimum=10)
        self.n_pseudo = None
        if n_pseudo is not None:
            self.n_pseudo = check.integer("n_pseudo", n_pseudo, minimum=10)
            if self.n_pseudo > self.max_data:
                raise ValueError(
                    f"n_pseudo must be None or a whole number from 10 to max_data = {max_data}, "
                    f"got {n_pseudo!r}"
                )
        self.pseudo_inputs = check.one_of("pseudo_inputs", pseudo_inputs, PSEUDO_INPUTS)
        self.n_restarts = check.integer("n_restarts", n_restarts, minimum=0)
        self.max_iter = check.integer("max_iter", max_iter, minimum=1)
        self.optimiser = check.one_of("optimiser", optimiser, OPTIMISERS)
        self.gp_n_restarts = check.integer("gp_n_restarts", gp_n_restarts, minimum=0)
        for name, value in (("gp_max_lengthscale", gp_max_lengthscale), ("gp_max_snr", gp_max_snr)):
            if not check.finite(name, value) > 1:
                raise ValueError(f"{name} must be a finite number above 1; got {value!r}")
        self.gp_max_lengthscale, self.gp_max_snr = float(gp_max_lengthscale), float(gp_max_snr)
        self.gp_warm_start = check.flag("gp_warm_start", gp_warm_start)
        self.predict_noise = check.flag("predict_noise", predict_noise)
        self.seed = check.integer("seed", seed, minimum=0)
        self.save_dir = None if save_dir is None else Path(save_dir)
        self._success = success or _success
        self._collisions = collisions or _count_collisions
        self._custom_success, self._custom_collisions = success is not None, collisions is not None
        self.progress = progress
        self.X = np.zeros((0, policy.state_dim + policy.action_dim))  # inputs (x, u)
        self.Y = np.zeros((0, D))  # targets Delta = x' - x
        self.trial_of = np.zeros(0, dtype=int)
        self.history: list[TrialRecord] = []
        self.gp: GaussianProcess | None = None
        self.prediction: Prediction | None = None
        self._checkpoint = Checkpoint()  # what was saved where (a save writes only new trials)
        self._ready = True

    def __setattr__(self, name: str, value) -> None:
        """Set an attribute the agent has; a new public one (a misspelt setting such as
        ``agent.maxiter = 1``, which nothing would read) raises ``AttributeError``."""
        if not name.startswith("_") and "_ready" in vars(self) and not hasattr(self, name):
            public = [n for n in dir(self) if not n.startswith("_")]
            close = difflib.get_close_matches(name, public, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise AttributeError(
                f"PILCO has no attribute {name!r}{hint} (a new one would be read by nothing)"
            )
        object.__setattr__(self, name, value)

    def run(self, n_trials: int) -> list[TrialRecord]:
        """Random trials first (if no data yet), then ``n_trials`` learned-policy trials.

        Each learned trial: fit the GP on the training set, optimise the policy on it, predict
        its trajectory, run it on the real environment.  Returns the whole history.
        """
        while sum(r.kind == "random" for r in self.history) < self.n_random_trials:
            t0 = time.perf_counter()
            states, _, infos = self.run_trial(random=True)
            self.record_trial("random", states, infos, None, 0, time.perf_counter() - t0)
        if self.history:  # the planning distribution is known as soon as a start was seen
            self.start_distribution()
        for _ in range(int(n_trials)):
            t0 = time.perf_counter()
            self.start_distribution()
            self.fit_model()
            n_data = len(self.training_set()[0])
            self.improve_policy()
            pred = self.predict()
            self.prediction = pred
            states, _, infos = self.run_trial()
            self.record_trial("policy", states, infos, pred, n_data, time.perf_counter() - t0)
        return self.history

    # -- the start distribution ----------------------------------------------------------------
    def observed_starts(self) -> np.ndarray:
        """The first state of every trial so far, (n_trials, D) (from the history)."""
        starts = [r.states[0] for r in self.history if r.states]
        return np.array(starts, dtype=float).reshape(len(starts), self.state_dim)

    def start_distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """``(mu_0, S_0)`` to plan from: the given ``start_mean``/``start_cov``, or else their
        estimates from :meth:`observed_starts` (the covariance's eigenvalues floored at
        ``start_cov_floor``).  Sets ``self.m0`` and ``self.start_cov``; returns them."""
        starts = self.observed_starts()
        D = self.state_dim
        if self._given_mean is not None:
            m0 = self._given_mean
        elif len(starts):  # the mean as an offset from the first start: exact for equal starts
            m0 = starts[0] + (starts - starts[0]).mean(axis=0)
        elif self.m0 is not None:  # resumed from a checkpoint without data
            m0 = self.m0
        else:
            raise ValueError("no start observed yet and no start_mean given: run a trial first")
        if self._given_cov is not None:
            S0 = self._given_cov
        else:
            C = np.cov(starts.T, ddof=1).reshape(D, D) if len(starts) > 1 else np.zeros((D, D))
            lam, V = np.linalg.eigh((C + C.T) / 2)
            S0 = (V * np.maximum(lam, self.start_cov_floor)) @ V.T
            S0 = (S0 + S0.T) / 2
        self.m0, self.start_cov = np.array(m0, dtype=float), np.array(S0, dtype=float)
        return self.m0, self.start_cov

    def _check_start(self, obs: np.ndarray) -> None:
        """Warn if ``obs`` lies outside the 99.9 % ellipsoid of the planned start distribution."""
        from scipy.stats import chi2

        if self.m0 is None:
            return
        d = obs - self.m0
        r2 = float(d @ np.linalg.solve(self.start_cov, d))
        limit = float(chi2.ppf(0.999, len(d)))
        if r2 > limit:
            warnings.warn(
                f"trial {len(self.history)} starts at squared Mahalanobis distance {r2:.3g} from "
                f"the planned start distribution (99.9 % limit {limit:.3g}): the policy was not "
                "optimised for a start this far out",
                StartOutsideWarning,
                stacklevel=3,
            )

    # -- the pieces of one iteration ---------------------------------------------------------
    def training_set(self) -> tuple[np.ndarray, np.ndarray]:
        """The GP's training set: the most recent ``max_data`` transitions, or all of them
        with ``n_pseudo`` set."""
        if self.n_pseudo is not None:
            return self.X, self.Y
        return self.X[-self.max_data :], self.Y[-self.max_data :]

    def fit_model(self) -> GaussianProcess:
        """Fit the GP dynamics model on the training set (evidence maximisation, with the
        curbs of :class:`DynamicsGP`); with ``gp_warm_start`` the last model is refitted in
        place, starting from its hyperparameters (also when it was loaded from a checkpoint)."""
        X, Y = self.training_set()
        seed = self.seed * 1000 + len(self.history)
        if self.n_pseudo is not None and len(X) > self.max_data:
            # the curbs of DynamicsGP for the hyperparameters, FITC on all the data
            evidence = self.pseudo_inputs == "evidence"
            self.gp = SparseGP(
                self.n_pseudo,
                seed=seed,
                pseudo_inputs=self.pseudo_inputs,
                n_restarts=self.gp_n_restarts,
                max_lengthscale=self.gp_max_lengthscale,
                max_snr=self.gp_max_snr,
            ).fit(X, Y, init=self.gp if evidence and self.gp_warm_start else None)
            return self.gp
        if self.gp_warm_start and isinstance(self.gp, GaussianProcess):  # from the last optimum
            self.gp.seed, self.gp.n_restarts, self.gp.warm_start = seed, self.gp_n_restarts, True
            return self.gp.fit(X, Y)
        self.gp = DynamicsGP(
            n_restarts=self.gp_n_restarts,
            seed=seed,
            warm_start=self.gp_warm_start,
            max_lengthscale=self.gp_max_lengthscale,
            max_snr=self.gp_max_snr,
        ).fit(X, Y)
        return self.gp

    def predict(self, grad: bool = False) -> Prediction:
        """The model's prediction of the current policy from the start (with cost variances)."""
        if self.gp is None or self.m0 is None:
            raise ValueError("no model yet: run at least one trial first")
        return rollout(
            self.gp,
            self.policy,
            self.cost,
            self.m0,
            self.start_cov,
            self.horizon,
            grad,
            var=True,
            angle_dims=self.angle_dims,
            noise=self.predict_noise,
        )

    def improve_policy(self) -> dict:
        """Policy search on the current model (see :func:`optimise_policy`)."""
        seed = self.seed * 1000 + 500 + len(self.history)
        return optimise_policy(
            self.gp,
            self.policy,
            self.cost,
            self.m0,
            self.start_cov,
            self.horizon,
            n_restarts=self.n_restarts,
            max_iter=self.max_iter,
            seed=seed,
            angle_dims=self.angle_dims,
            noise=self.predict_noise,
            optimiser=self.optimiser,
        )

    def run_trial(self, random: bool = False) -> tuple[np.ndarray, np.ndarray, list[dict]]:
        """Run one episode on the real environment; add its transitions to the data.

        Returns the states (T'+1, D), the commands (T', F) and the infos.
        """
        if self.env is None:
            raise ValueError("this PILCO has no environment (load it with env=...)")
        trial = len(self.history)
        rng = np.random.default_rng(self.seed * 1000 + 900 + trial)
        obs, _ = self.env.reset(seed=self.seed * 1000 + trial)
        obs = np.asarray(obs, dtype=float)
        if not random:
            self._check_start(obs)
        low, high = self.env.action_space.low, self.env.action_space.high
        states, actions, infos = [obs], [], []
        for t in range(self.horizon):
            if random:
                if t % self.random_hold == 0:
                    u = rng.uniform(low, high)
            else:
                u = np.clip(self.policy(policy_input(obs, self.angle_dims)), low, high)
            obs, _, terminated, truncated, info = self.env.step(u)
            obs = np.asarray(obs, dtype=float)
            states.append(obs)
            actions.append(u)
            infos.append(info)
            if terminated or truncated:
                break
        states, actions = np.array(states), np.array(actions)
        inputs = policy_input(states[:-1], self.angle_dims)
        self.X = np.vstack([self.X, np.hstack([inputs, actions.reshape(len(inputs), -1)])])
        self.Y = np.vstack([self.Y, states[1:] - states[:-1]])
        self.trial_of = np.concatenate([self.trial_of, np.full(len(actions), trial)])
        return states, actions, infos

    def record_trial(
        self,
        kind: str,
        states: np.ndarray,
        infos: list[dict],
        pred: object | None,
        n_data: int,
        seconds: float,
    ) -> TrialRecord:
        """Append one trial to ``history`` and return its :class:`TrialRecord`.

        ``kind`` is ``"random"`` or ``"policy"``; ``states`` (T+1, D) and ``infos`` are what the
        trial visited; ``pred`` is the rollout that predicted it (None for a random trial) and
        ``n_data`` the number of transitions the model had when it did.  The real cost counts a
        trial that ended early at its last state for the remaining steps.  :meth:`run` calls it
        after each trial; a loop of the learner's own (notebook 11) calls it the same way.
        """
        rec = TrialRecord(
            trial=len(self.history),
            kind=kind,
            real_cost=float(
                np.sum(self.cost(states)) + (self.horizon + 1 - len(states)) * self.cost(states[-1])
            ),
            predicted_cost=None if pred is None else pred.J,
            predicted_sd=None if pred is None else pred.J_sd_bound,
            success=self._success(infos),
            collisions=int(self._collisions(infos)),
            n_data=int(n_data),
            seconds=float(seconds),
            states=states.tolist(),
            predicted_means=[] if pred is None else pred.means.tolist(),
            predicted_covs=[] if pred is None else pred.covs.tolist(),
        )
        self.history.append(rec)
        if self.progress:
            p = (
                ""
                if pred is None
                else f", predicted {rec.predicted_cost:6.2f} (spread <= {rec.predicted_sd:.2f})"
            )
            print(
                f"trial {rec.trial:2d} ({kind:6s}): real cost {rec.real_cost:6.2f}{p}, "
                f"success {'yes' if rec.success else 'no '}, collisions {rec.collisions}, "
                f"data {n_data}, {seconds:.1f} s",
                flush=True,
            )
        if self.save_dir is not None:
            self.save(self.save_dir)
        return rec

    # -- saving and resuming -----------------------------------------------------------------
    #: The settings a checkpoint stores (keyword arguments of ``__init__``, plus ``horizon``).
    _SETTINGS = (
        "horizon",
        "start_mean",
        "start_cov",
        "start_cov_floor",
        "angle_dims",
        "n_random_trials",
        "random_hold",
        "max_data",
        "n_pseudo",
        "pseudo_inputs",
        "n_restarts",
        "max_iter",
        "optimiser",
        "gp_n_restarts",
        "gp_max_lengthscale",
        "gp_max_snr",
        "gp_warm_start",
        "predict_noise",
        "seed",
    )

    def _settings(self) -> dict:
        """The run's settings as JSON-ready values: the one list a checkpoint saves and checks.

        The start distribution is saved as it was given (``None`` where it is estimated from
        the observed starts), so a resumed run goes on estimating it.
        """
        values = {name: getattr(self, name, None) for name in self._SETTINGS}
        values["start_mean"], values["start_cov"] = self._given_mean, self._given_cov
        return {k: None if v is None else np.asarray(v).tolist() for k, v in values.items()}

    def state(self) -> dict:
        """The run as a checkpoint saves it (:mod:`pegtutor.pilco.checkpoint`).

        Keys: ``settings`` (JSON-ready, the start distribution as it was given), ``custom``
        (whether ``success`` / ``collisions`` are custom functions, which cannot be saved),
        ``state_dim``, ``policy``, ``cost``, the data ``X``, ``Y`` and ``trial_of`` (the trial
        of each transition), the ``history``, the model ``gp`` and the start mean ``m0``
        (estimated from the trials run so far if it is not set yet).  The arrays and objects
        are the agent's own, not copies.
        """
        m0 = self.m0
        if m0 is None and self.history:  # trials run one by one: the start estimated from them
            m0 = self.start_distribution()[0]
        return {
            "settings": self._settings(),
            "custom": {"success": self._custom_success, "collisions": self._custom_collisions},
            "state_dim": self.state_dim,
            "policy": self.policy,
            "cost": self.cost,
            "X": self.X,
            "Y": self.Y,
            "trial_of": self.trial_of,
            "history": self.history,
            "gp": self.gp,
            "m0": m0,
            "env": None if self.env is None else _spaces(self.env),
        }

    def restore(self, state: dict) -> PILCO:
        """Put back the data, history, model and start mean of a :meth:`state` (``m0`` None
        leaves the start as the settings give it).  Returns self.

        The policy, cost and settings are the agent's own (:meth:`load` builds the agent from
        the saved ones first).
        """
        self.X, self.Y, self.trial_of = state["X"], state["Y"], state["trial_of"]
        self.history = list(state["history"])
        self.gp = state["gp"]
        if state["m0"] is not None:
            self.m0 = np.array(state["m0"], dtype=float)
        return self

    def save(self, path: str | Path) -> Path:
        """Checkpoint the run into the folder ``path`` (crash-safe; see
        :mod:`pegtutor.pilco.checkpoint`).

        Only the trials added since the last save are written, then a manifest that commits
        them: a kill at any instant leaves the previous save or this one, never a mix.
        """
        return self._checkpoint.save(self.state(), path)

    def close(self) -> None:
        """Release the checkpoint folder: the first save takes a lock on it, so that no
        other agent (of this process or another) writes to it meanwhile; it is released here,
        when the agent is garbage-collected, or when the process ends."""
        self._checkpoint.close()

    @classmethod
    def load(
        cls,
        path: str | Path,
        env=None,
        *,
        success: Callable[[list[dict]], bool] | None = None,
        collisions: Callable[[list[dict]], int] | None = None,
        **overrides,
    ) -> PILCO:
        """Resume from a folder written by :meth:`save` (``env`` is needed to run more trials).

        Custom ``success`` / ``collisions`` functions cannot be saved: pass them again (a
        warning says when the saved run used custom ones and none are given).  ``overrides``
        replace saved settings (e.g. ``progress=False``, ``save_dir=...``).  Everything read
        is checked; a damaged or inconsistent folder raises
        :class:`pegtutor.storage.DamagedFileError` naming the file.
        """
        checkpoint, state = Checkpoint.read(path, cls._SETTINGS)
        for name, given in (("success", success), ("collisions", collisions)):
            if state["custom"].get(name) and given is None:
                warnings.warn(
                    f"the saved run counted {name} with a custom function, which cannot be "
                    f"saved; pass {name}=... to PILCO.load, or later trials use the default",
                    UserWarning,
                    stacklevel=2,
                )
        settings = {**state["settings"], **overrides}
        settings.setdefault("save_dir", checkpoint.folder)
        horizon = settings.pop("horizon")
        try:
            agent = cls(
                env,
                state["policy"],
                state["cost"],
                horizon,
                success=success,
                collisions=collisions,
                **settings,
            )
        except (TypeError, ValueError) as err:
            raise DamagedFileError(
                checkpoint.folder / MANIFEST, f"the saved settings are not valid ({err})"
            ) from None
        saved_env = state.get("env")
        if env is not None and saved_env is not None and _spaces(env) != saved_env:
            raise ValueError(
                f"env: its spaces {_spaces(env)} differ from those of the saved run "
                f"{saved_env} (its data, model and policy were made for those)"
            )
        agent.restore(state)
        agent._checkpoint = checkpoint  # the next save writes only the trials after these
        return agent
