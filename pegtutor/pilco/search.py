"""Policy search: a quasi-Newton method on the predicted cost ``J(psi)`` and its analytic gradient.

:func:`optimise_policy` runs L-BFGS-B (or BFGS) on :func:`pegtutor.pilco.propagation.rollout`'s
``J`` and ``dJ/dpsi`` (Eq 3-19); restarts from perturbed parameters, the best ``J`` is kept.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

import contextlib
import copy
import threading
import warnings
from collections.abc import Iterator

import numpy as np
from scipy.optimize import minimize

from pegtutor import validation as check
from pegtutor.gp import GaussianProcess, JitterWarning
from pegtutor.numerics import compiled_kernels
from pegtutor.parallel import thread_map
from pegtutor.pilco.propagation import IndefiniteCovarianceError, rollout
from pegtutor.policies import Policy

#: The policy searches :func:`optimise_policy` (and ``PILCO(optimiser=...)``) can run.
OPTIMISERS = ("L-BFGS-B", "BFGS")


def optimise_policy(
    gp: GaussianProcess,
    policy: Policy,
    cost,
    m0: np.ndarray,
    S0: np.ndarray,
    horizon: int,
    n_restarts: int = 0,
    max_iter: int = 100,
    restart_scale: float = 0.1,
    seed: int | None = None,
    angle_dims: tuple[int, ...] = (),
    noise: bool = True,
    optimiser: str = "L-BFGS-B",
    parallel: bool | None = None,
) -> dict:
    """Minimise ``J(psi)`` with a quasi-Newton method and the analytic gradient; set the best
    ``psi``.

    The first run starts from the current ``policy.params``; each of the ``n_restarts`` extra
    runs starts from them plus Gaussian noise of standard deviation ``restart_scale``
    (seeded).  The lowest ``J`` found wins and is written into ``policy.params``.
    ``angle_dims`` and ``noise`` are passed on to :func:`rollout`.

    ``optimiser`` is one of :data:`OPTIMISERS`:

    - ``"L-BFGS-B"`` (default): scipy's limited-memory BFGS, at most ``max_iter`` iterations,
      with its usual stopping rules (a small projected gradient or relative decrease);
    - ``"BFGS"``: scipy's full-memory BFGS with a Wolfe line search for ``max_iter``
      iterations and no gradient tolerance, so it stops early only when a line search
      fails.  That is how Deisenroth's PILCO code searches (its ``minimize``: BFGS, 150 line
      searches).  With the original's other settings it solved the cart-pole swing-up
      where L-BFGS-B stalled (the figures are in ``docs/benchmarks.md``).

    ``parallel``: the starts are independent, so they can share the cores
    (:func:`pegtutor.parallel.thread_map` runs them on
    :func:`pegtutor.parallel.current_threads` threads, each with its own copy of the policy,
    each moment matching inside on its own thread); otherwise they run in turn, and each
    moment matching shares its output pairs among the threads.  The numbers are the same
    either way, on any number of threads.  None (default): side by side on the compiled
    kernels (:func:`pegtutor.numerics.compiled_kernels`), whose calls release the GIL for
    most of a rollout; in turn on NumPy, where two searches side by side wait on each
    other's Python (``tests/benchmarks/bench_search_starts.py`` measures both).

    A trial step whose parameters overflow (an infinite length scale), whose prediction fails
    (a matrix that is not positive definite even with jitter, a covariance that lost its
    precision: :class:`IndefiniteCovarianceError`) or is not finite gets ``J = 1e10``, so the
    line search backs off from it.  Warnings raised inside the search (overflow at extreme
    trial steps, :class:`pegtutor.gp.JitterWarning`) are not printed per call; the calls that
    needed jitter are counted, and if there were any, one summary ``JitterWarning`` says so.

    Returns
    -------
    dict
        ``J`` (the best value), ``runs`` (J of each run), ``evaluations`` (objective calls),
        ``rejected`` (calls given 1e10), ``jitter`` (calls in which a covariance or kernel
        matrix needed jitter).
    """
    m0, S0 = check.gaussian(m0, S0, policy.state_dim - len(angle_dims), "m0", "S0")
    horizon = check.integer("horizon", horizon, minimum=1)
    n_restarts = check.integer("n_restarts", n_restarts, minimum=0)
    max_iter = check.integer("max_iter", max_iter, minimum=1)
    restart_scale = check.nonnegative("restart_scale", restart_scale)
    rng = np.random.default_rng(check.seed("seed", seed))
    optimiser = check.one_of("optimiser", optimiser, OPTIMISERS)
    options = {"maxiter": int(max_iter)}
    if optimiser == "BFGS":
        options["gtol"] = 1e-12  # no gradient test: only max_iter or a failed line search stop it
    p0 = policy.params.copy()
    if np.any(np.isnan(p0)):  # (an infinite one, e.g. overflowed length scales, is rejected)
        raise ValueError(
            "policy: its parameters hold NaN; the search needs a start it can evaluate "
            f"(policy.params = {check.show(p0)})"
        )
    problem = (gp, cost, m0, S0, horizon, tuple(angle_dims), noise)
    starts = [p0] + [p0 + restart_scale * rng.standard_normal(p0.size) for _ in range(n_restarts)]
    with _warnings_recorded():
        first = _Objective(policy, *problem)
        best_p, best_J = p0, first(p0)[0]  # (this also fills the GP's caches, before any thread)

        def search(start: np.ndarray) -> tuple[object, _Objective]:
            objective = _Objective(copy.deepcopy(policy), *problem)  # its own policy to set
            return minimize(
                objective, start, jac=True, method=optimiser, options=options
            ), objective

        # the best is chosen in the order of the starts, wherever they ran
        if compiled_kernels() if parallel is None else parallel:
            found = thread_map(search, starts)
        else:
            found = [search(start) for start in starts]
    runs = []
    counts = dict(first.counts)
    for res, objective in found:
        runs.append(float(res.fun))
        counts = {k: counts[k] + objective.counts[k] for k in counts}
        if res.fun < best_J:
            best_p, best_J = res.x.copy(), float(res.fun)
    policy.params = best_p
    if counts["jitter"]:
        warnings.warn(
            f"policy search: {counts['jitter']} of {counts['evaluations']} evaluations needed "
            "jitter on a nearly singular covariance or kernel matrix (rounding; see "
            "pegtutor.pilco.ROUNDING_TOL)",
            JitterWarning,
            stacklevel=2,
        )
    return {"J": float(best_J), "runs": runs, **counts}


class _Objective:
    """``p -> (J, dJ/dp)`` of one search, through its own ``policy`` (whose parameters it sets),
    with its own ``counts`` of evaluations, rejected steps and jittered ones (see
    :func:`optimise_policy`)."""

    def __init__(self, policy, gp, cost, m0, S0, horizon, angle_dims, noise):
        self.policy, self.gp, self.cost = policy, gp, cost
        self.m0, self.S0, self.horizon, self.angle_dims, self.noise = (
            m0, S0, horizon, angle_dims, noise
        )  # fmt: skip
        self.counts = {"evaluations": 0, "rejected": 0, "jitter": 0}

    def __call__(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        self.counts["evaluations"] += 1
        log = _RECORDED.log = []
        try:
            pred = self._predict(p)
        finally:
            _RECORDED.log = None
        self.counts["jitter"] += any(issubclass(w.category, JitterWarning) for w in log)
        if pred is None or not (np.isfinite(pred.J) and np.all(np.isfinite(pred.dJ))):
            self.counts["rejected"] += 1
            return 1e10, np.zeros_like(p)
        return pred.J, pred.dJ

    def _predict(self, p: np.ndarray):
        """The prediction with parameters ``p``, or None where they or it cannot be had."""
        self.policy.params = p
        if not np.all(np.isfinite(self.policy.params)):
            return None
        try:
            return rollout(
                self.gp,
                self.policy,
                self.cost,
                self.m0,
                self.S0,
                self.horizon,
                grad=True,
                angle_dims=self.angle_dims,
                noise=self.noise,
            )
        except (np.linalg.LinAlgError, IndefiniteCovarianceError):
            return None


# the warnings of the evaluation a thread is making (None between evaluations)
_RECORDED = threading.local()


@contextlib.contextmanager
def _warnings_recorded() -> Iterator[None]:
    """Inside, a warning raised during an evaluation of an :class:`_Objective` is recorded in
    that thread's own list and not shown, every time it is raised; any other warning is shown
    once for each place that raises it (the default filter's rule).

    (``warnings.catch_warnings(record=True)`` keeps one list for every thread, and entered
    from several threads at once it can leave the process's filters changed.)
    """
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        show, shown = warnings.showwarning, set()

        def record(message, category, filename, lineno, file=None, line=None):
            log = getattr(_RECORDED, "log", None)
            if log is None:
                key = (category, str(message), filename, lineno)
                if key not in shown:
                    shown.add(key)
                    show(message, category, filename, lineno, file, line)
                return
            log.append(warnings.WarningMessage(message, category, filename, lineno, file, line))

        warnings.showwarning = record
        yield
