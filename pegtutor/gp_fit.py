"""Fitting a GP's hyperparameters: maximise the log evidence of one output, from several starts.

Type-II maximum likelihood, as :meth:`GaussianProcess.fit <pegtutor.gp.GaussianProcess.fit>`
does it for each of its outputs: L-BFGS-B on the variables

    theta = (log l_1, ..., log l_D, log alpha^2, log r),   r = alpha^2 / sigma^2,

with the analytic gradient of :func:`pegtutor.gp_kernel.log_evidence` (chained from its
``log sigma^2`` to ``log r``), inside the box of :func:`evidence_bounds`.  Optimising the
signal-to-noise ratio ``r`` instead of the noise variance makes its bound a box constraint.
:func:`maximise_evidence` runs the search from every start and keeps the best evidence.

These are the internal, unchecked API of ``fit``, which checks the data first.

Taught in ``06_gaussian_processes.ipynb`` (evidence maximisation).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import minimize

from pegtutor.gp_kernel import log_evidence

__all__ = ["evidence_bounds", "maximise_evidence"]


def evidence_bounds(
    input_scale: np.ndarray, target_scale: float, max_lengthscale: float, max_snr: float
) -> list[tuple[float, float]]:
    """Bounds on the optimiser's variables (log l, log alpha^2, log(alpha^2/sigma^2)).

    For one output, relative to the data (``input_scale`` (D,) the inputs' standard
    deviations, ``target_scale`` the mean square of the output's targets): l_d in
    [1e-3, max_lengthscale] x std(x_d); alpha^2 in [1e-6, 1e6] x mean(y^2); the ratio
    alpha^2 / sigma^2 in [1e-2, max_snr^2].  So the noise cannot collapse to zero relative to
    the signal, and length scales can neither run off to infinity nor shrink far below the
    spread of the data.  (The noise variance is optimised through the ratio so that the
    signal-to-noise bound is a box constraint.)  Returns D + 2 pairs ``(low, high)``.
    """
    s = input_scale
    v = target_scale
    b = [(np.log(1e-3 * sd), np.log(max_lengthscale * sd)) for sd in s]
    b.append((np.log(1e-6 * v), np.log(1e6 * v)))
    b.append((np.log(1e-2), 2.0 * np.log(max_snr)))
    return b


def maximise_evidence(
    X: np.ndarray,
    y: np.ndarray,
    ell: np.ndarray,
    sf: float,
    bounds: list[tuple[float, float]],
    last: tuple[np.ndarray, float, float] | None,
    n_restarts: int,
    max_iter: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """The variables theta (D + 2,) of the best evidence of one output over its starts.

    The first start is the data-scaled default (length scales ``ell`` (D,), signal variance
    ``sf``, noise 1/100 of it) or, with ``last = (lengthscales, signal_var, noise_var)`` of
    the previous fit, those, kept within ``bounds``; the next two are a smooth and a wiggly
    explanation of the data (length scales 30 times longer and 0.3 times shorter); any
    further ones are drawn log-uniformly around the default (``n_restarts`` draws from
    ``rng``, whether they are used or not, so the stream is the same for every output).
    ``n_restarts`` counts the starts after the first.  Each L-BFGS-B run stops after
    ``max_iter`` iterations.  ``X`` (n, D), ``y`` (n,).
    """
    D = X.shape[1]
    lo, hi = np.array(bounds).T
    # variables: log l (D), log alpha^2, log r with r = alpha^2 / sigma^2
    theta0 = np.concatenate([np.log(ell), [np.log(sf), np.log(100.0)]])
    if last is not None:
        l_ell, l_sf, l_sn = last
        theta0 = np.r_[np.log(l_ell), np.log(l_sf), np.log(l_sf / l_sn)]
    box_lo = np.maximum(np.r_[np.log(0.3 * ell), np.log(0.1 * sf), np.log(10.0)], lo)
    box_hi = np.minimum(np.r_[np.log(100 * ell), np.log(10 * sf), np.log(1e4)], hi)
    shapes = [  # a smooth and a wiggly explanation of the data, then random ones
        np.concatenate([np.log(f * ell), [np.log(sf), np.log(100.0)]]) for f in (30.0, 0.3)
    ]
    randoms = [rng.uniform(box_lo, box_hi) for _ in range(n_restarts)]
    starts = [np.clip(theta0, lo, hi), *(np.clip(t, lo, hi) for t in shapes), *randoms]
    starts = starts[: n_restarts + 1]
    best_theta, best_value = starts[0], np.inf

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        # overflow or jitter at a trial point of the search is not reported: the
        # fitted model's own factorisation (cholesky_with_jitter) warns if it needs it
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                value, g = log_evidence(
                    X,
                    y,
                    np.exp(theta[:D]),
                    np.exp(theta[D]),
                    np.exp(theta[D] - theta[D + 1]),
                    grad=True,
                )
            except np.linalg.LinAlgError:
                return 1e300, np.zeros_like(theta)
        # chain rule: log sigma^2 = log alpha^2 - log r
        g = np.r_[g[:D], g[D] + g[D + 1], -g[D + 1]]
        return -value, -g

    for start in starts:
        res = minimize(
            objective,
            start,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"maxiter": max_iter, "ftol": 1e-13, "gtol": 1e-9},
        )
        if res.fun < best_value:
            best_theta, best_value = res.x, res.fun
    return best_theta
