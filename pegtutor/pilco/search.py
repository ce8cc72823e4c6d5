"""Policy search: a quasi-Newton method on the predicted cost ``J(psi)`` and its analytic gradient.

:func:`optimise_policy` runs L-BFGS-B (or BFGS) on :func:`pegtutor.pilco.propagation.rollout`'s
``J`` and ``dJ/dpsi`` (Eq 3-19); restarts from perturbed parameters, the best ``J`` is kept.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import minimize

from pegtutor import validation as check
from pegtutor.gp import GaussianProcess, JitterWarning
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
    counts = {"evaluations": 0, "rejected": 0, "jitter": 0}

    def objective(p: np.ndarray) -> tuple[float, np.ndarray]:
        counts["evaluations"] += 1
        pred = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            policy.params = p
            if np.all(np.isfinite(policy.params)):
                try:
                    pred = rollout(
                        gp,
                        policy,
                        cost,
                        m0,
                        S0,
                        horizon,
                        grad=True,
                        angle_dims=angle_dims,
                        noise=noise,
                    )
                except (np.linalg.LinAlgError, IndefiniteCovarianceError):
                    pass
        counts["jitter"] += any(issubclass(w.category, JitterWarning) for w in caught)
        if pred is None or not (np.isfinite(pred.J) and np.all(np.isfinite(pred.dJ))):
            counts["rejected"] += 1
            return 1e10, np.zeros_like(p)
        return pred.J, pred.dJ

    best_p, best_J, runs = p0, objective(p0)[0], []
    starts = [p0] + [p0 + restart_scale * rng.standard_normal(p0.size) for _ in range(n_restarts)]
    for start in starts:
        res = minimize(objective, start, jac=True, method=optimiser, options=options)
        runs.append(float(res.fun))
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
