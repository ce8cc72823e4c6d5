"""A sparse Gaussian process with pseudo-inputs (FITC), for PILCO beyond ``max_data``.

A full GP on n transitions costs O(n^3) to fit and O(E^2 n^2 D) per moment-matching step, so
PILCO caps its training set.  A sliding window of the newest transitions keeps the cost
bounded but *forgets*: once later trials pile up, the data near the start are dropped and
the model can lose the very region every prediction begins in.  The sparse GP keeps every
transition and summarises them through M pseudo-inputs Xu (M, D) (Snelson & Ghahramani
2006, "FITC"; Deisenroth's PILCO code uses it with M = 300).

For one output with kernel k (SE-ARD, Eq 3-8), K_uu = k(Xu, Xu), K_uf = k(Xu, X) and
Q_ff = K_fu K_uu^-1 K_uf, FITC replaces the prior covariance of the training values by
Q_ff + diag(K_ff - Q_ff): exact on the diagonal, low rank off it.  With

    Xi = diag(K_ff - Q_ff) + sigma_n^2 I           (n x n, diagonal)
    Sigma  = K_uu + K_uf Xi^-1 K_fu               (M x M)

(the diagonal matrix is Xi rather than the Lambda of Snelson & Ghahramani, because the course's
Lambda is the length-scale matrix; sigma_f^2 and sigma_n^2 are the signal and noise variances,
as in docs/notation.md), the predictive distribution of f at x* is

    mean(x*) = k_u(x*)^T beta,          beta = Sigma^-1 K_uf Xi^-1 y        (M,)
    var(x*)  = sigma_f^2 - k_u(x*)^T (K_uu^-1 - Sigma^-1) k_u(x*)                  (+ sigma_n^2).

These have exactly the form of the full GP's Eq 3-9 and 3-10 with the training inputs
replaced by the pseudo-inputs, beta by the sparse beta and (K + sigma_n^2 I)^-1 by
K_uu^-1 - Sigma^-1.  So the exact moments at a Gaussian input (Eq 3-16, 3-17) and all their
derivatives are those of :mod:`pegtutor.moment_matching` with these substitutions: the
class exposes ``beta_`` and ``Kinv_`` under the same names and
:func:`pegtutor.moment_matching.moment_match` accepts it.  When Xu = X, Q_ff = K_ff, Xi =
sigma_n^2 I and FITC is the full GP again.

**How ``fit`` chooses.**  By default (``pseudo_inputs="kmeans"``) the hyperparameters come
from a full GP (:class:`pegtutor.gp.GaussianProcess`, evidence maximisation) on a seeded random
subset of M training points, and the pseudo-inputs are *chosen*, not optimised: the M k-means
centres of all training inputs (each input scaled by its standard deviation, Lloyd's iterations
started from the subset), or the random subset itself (``"subset"``); FITC then conditions on
*all* n points.  A fit then costs that of a full GP on M points plus O(n M^2).  k-means spreads
the pseudo-inputs over the whole visited region, the start region included; on the arm data of
``tests/benchmarks/bench_sparse_gp.py`` it brings the error on the oldest data down to about
0.6 times that of the random subset.

``pseudo_inputs="evidence"`` is what Deisenroth's code does (its ``train.m``): the
hyperparameters of a full GP on all n points, then the pseudo-inputs moved from the random
subset to minimise FITC's negative log evidence (:func:`fitc_evidence`, with its gradient
with respect to the M x D pseudo-inputs; :func:`optimise_pseudo_inputs`), 1500 L-BFGS-B
iterations the first time and 500 after, each refit starting from the last model
(``fit(X, Y, init=last)``).  It costs an O(n^3) fit and about 2000 evaluations of O(E n M^2).

Numerics: K_uu gets a ridge of ``ridge`` times the signal variance on its diagonal (pseudo-
inputs taken from the data can nearly coincide), and every factorisation goes through
:func:`pegtutor.gp.cholesky_with_jitter`.

Used by :class:`pegtutor.pilco.PILCO` with ``n_pseudo=...`` (``11_swing_up.ipynb``).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
from scipy.linalg import cho_solve, solve_triangular

from pegtutor import validation as check
from pegtutor.gp import (
    GaussianProcess,
    GPModel,
    as_finite_2d,
    cholesky_with_jitter,
    se_ard_kernel,
    single_threaded_blas,
)
from pegtutor.gp_kernel import as_positive

PSEUDO_INPUTS = ("kmeans", "subset", "evidence")

__all__ = ["SparseGP", "fitc_evidence", "fitc_factors", "optimise_pseudo_inputs"]


def _plain(value):
    """A numpy scalar as the Python number JSON can write."""
    return value.item()


def _fitc_core(X, Xu, lengthscales, signal_var, noise_var, ridge):
    """The factors both FITC functions start from: K_uu without its ridge, L = chol(K_uu +
    ridge sigma_f^2 I), K_uf, V = L^-1 K_uf, the gap sigma_f^2 - diag(Q_ff), lambda (the diagonal
    of Xi, its gap floored at 0), V Xi^-1 and LA = chol(I + V Xi^-1 V^T)."""
    M = Xu.shape[0]
    Kuu0 = se_ard_kernel(Xu, Xu, lengthscales, signal_var)
    Kuu = Kuu0.copy()
    Kuu[np.diag_indices(M)] += ridge * signal_var
    L = cholesky_with_jitter(Kuu, what="pseudo-input kernel matrix K_uu")
    Kuf = se_ard_kernel(Xu, X, lengthscales, signal_var)
    V = solve_triangular(L, Kuf, lower=True)
    gap = signal_var - (V * V).sum(0)
    lam = np.maximum(gap, 0.0) + noise_var  # diag of Xi, (n,)
    Vl = V / lam
    A = Vl @ V.T
    A[np.diag_indices(M)] += 1.0
    LA = cholesky_with_jitter(A, what="FITC matrix I + V Xi^-1 V^T")
    return Kuu0, L, Kuf, V, gap, lam, Vl, LA


def fitc_factors(
    X: np.ndarray,
    y: np.ndarray,
    Xu: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: float,
    noise_var: float,
    ridge: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
    """FITC weights of one output: ``beta`` (M,) and ``Kinv`` (M, M) = K_uu^-1 - Sigma^-1.

    Parameters
    ----------
    X, y
        (n, D) training inputs and (n,) targets.
    Xu
        (M, D) pseudo-inputs.
    lengthscales, signal_var, noise_var
        SE-ARD hyperparameters l (D,), sigma_f^2, sigma_n^2.
    ridge
        K_uu + ridge * sigma_f^2 I is factorised.

    Notes
    -----
    With K_uu = L L^T, V = L^-1 K_uf and A = I + V Xi^-1 V^T = L^-1 Sigma L^-T, the
    weights are beta = L^-T A^-1 V Xi^-1 y and K_uu^-1 - Sigma^-1 = L^-T (I - A^-1) L^-1:
    only M x M matrices are factorised and nothing of size n x n is formed.
    """
    M = Xu.shape[0]
    _, L, *_, Vl, LA = _fitc_core(X, Xu, lengthscales, signal_var, noise_var, ridge)
    beta = solve_triangular(L.T, cho_solve((LA, True), Vl @ y), lower=False)
    Linv = solve_triangular(L, np.eye(M), lower=True)
    B = solve_triangular(LA, Linv, lower=True)  # LA^-1 L^-1
    Kinv = Linv.T @ Linv - B.T @ B
    return beta, 0.5 * (Kinv + Kinv.T)


def fitc_evidence(
    X: np.ndarray,
    y: np.ndarray,
    Xu: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: float,
    noise_var: float,
    ridge: float = 1e-6,
    grad: bool = True,
) -> tuple[float, np.ndarray | None]:
    """FITC's negative log evidence of one output and its gradient with respect to ``Xu``.

    -log p(y) = 1/2 log det C + 1/2 y^T C^-1 y + n/2 log 2 pi,  C = Q_ff + Xi (module
    docstring): the objective the pseudo-inputs are moved on by ``pseudo_inputs="evidence"``
    (Snelson & Ghahramani 2006; Deisenroth's ``train.m``).  The arguments are not checked
    here: this is the inner loop of :func:`optimise_pseudo_inputs`, which checks them.

    Parameters
    ----------
    X, y, Xu, lengthscales, signal_var, noise_var, ridge
        As in :func:`fitc_factors`: (n, D), (n,), (M, D), (D,), scalars.
    grad
        Also return d(-log p)/dXu (M, D); else None in its place.

    Notes
    -----
    With V = L^-1 K_uf and A = I + V Xi^-1 V^T = LA LA^T (:func:`fitc_factors`),
    log det C = log det A + sum log lambda_i and y^T C^-1 y = y^T Xi^-1 y - b^T b with
    b = LA^-1 V Xi^-1 y.  A change dQ of Q_ff moves C by dQ - diag(dQ) (the diagonal of
    Xi absorbs it), so with H = C^-1 - a a^T (a = C^-1 y) and G its
    off-diagonal part, d(-log p) = 1/2 tr(G dQ); with B = K_uu^-1 K_uf and dQ = dK_uf^T B +
    B^T dK_uf - B^T dK_uu B this is tr((B G) dK_uf^T) - 1/2 tr((B G B^T) dK_uu).  Each product
    is O(n M^2); nothing n x n is formed.  Where the floor of ``lambda`` holds (K_ff - Q_ff
    rounded below 0) Xi does not move and G keeps that diagonal entry.
    """
    n = X.shape[0]
    Kuu0, L, Kuf, V, gap, lam, Vl, LA = _fitc_core(
        X, Xu, lengthscales, signal_var, noise_var, ridge
    )
    b = solve_triangular(LA, Vl @ y, lower=True)  # LA^-1 V Xi^-1 y
    nlml = 0.5 * (
        np.log(lam).sum()
        + 2.0 * np.log(np.diag(LA)).sum()
        + y @ (y / lam)
        - b @ b
        + n * np.log(2.0 * np.pi)
    )
    if not grad:
        return float(nlml), None
    # C^-1 = Xi^-1 - Xi^-1 V^T A^-1 V Xi^-1
    alpha = y / lam - Vl.T @ solve_triangular(LA.T, b, lower=False)  # C^-1 y, (n,)
    U = solve_triangular(LA, Vl, lower=True)  # LA^-1 V Xi^-1, (M, n)
    d = 1.0 / lam - (U * U).sum(0) - alpha**2  # diag of H
    d[gap <= 0.0] = 0.0
    B = solve_triangular(L.T, V, lower=False)  # K_uu^-1 K_uf, (M, n)
    BCinv = B / lam - (B @ U.T) @ U  # B C^-1, (M, n)
    Ba = B @ alpha
    Guf = BCinv - np.outer(Ba, alpha) - B * d  # B G
    Guu = -0.5 * (Guf @ B.T)  # -1/2 B G B^T
    Guu = 0.5 * (Guu + Guu.T)
    # dk(u_j, x)/du_j = k (x - u_j) / l^2, and K_uu's entry (j, l) moves with u_j and u_l
    Wf = Guf * Kuf
    Wu = 2.0 * Guu * Kuu0
    dXu = Wf @ X - Wf.sum(1)[:, None] * Xu + Wu @ Xu - Wu.sum(1)[:, None] * Xu
    return float(nlml), dXu / lengthscales**2


def optimise_pseudo_inputs(
    X: np.ndarray,
    Y: np.ndarray,
    Xu: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: np.ndarray,
    noise_var: np.ndarray,
    ridge: float = 1e-6,
    max_iter: int = 500,
) -> np.ndarray:
    """Pseudo-inputs (M, D) that minimise FITC's negative log evidence summed over the E
    outputs (:func:`fitc_evidence`), found by L-BFGS-B from ``Xu`` within ``max_iter``
    iterations, the hyperparameters held fixed (Deisenroth's ``train.m`` and ``fitc.m``: all
    outputs share the pseudo-inputs).  ``X`` (n, D), ``Y`` (n, E); hyperparameters (E, D),
    (E,), (E,).  Taught in ``11_swing_up.ipynb``."""
    from scipy.optimize import minimize

    X = as_finite_2d("X", X)
    Y = as_finite_2d("Y", Y)
    if X.shape[0] != Y.shape[0]:
        raise ValueError(f"X and Y must have the same rows; got {X.shape[0]} and {Y.shape[0]}")
    Xu = as_finite_2d("Xu", Xu, n_cols=X.shape[1])
    M, D = Xu.shape
    E = Y.shape[1]
    lengthscales = as_positive("lengthscales", lengthscales, (E, D))
    signal_var = as_positive("signal_var", signal_var, (E,))
    noise_var = as_positive("noise_var", noise_var, (E,))
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be a whole number >= 1; got {max_iter!r}")

    def objective(flat: np.ndarray) -> tuple[float, np.ndarray]:
        U = flat.reshape(M, D)
        total, g = 0.0, np.zeros((M, D))
        # jitter or a failed factorisation at a trial point of the search is not reported:
        # the model's own factorisation (fitc_factors) warns if it needs it
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                for a in range(E):
                    v, d = fitc_evidence(
                        X, Y[:, a], U, lengthscales[a], signal_var[a], noise_var[a], ridge
                    )
                    total, g = total + v, g + d
            except np.linalg.LinAlgError:
                return 1e300, np.zeros(M * D)
        return total, g.ravel()

    with single_threaded_blas():
        res = minimize(
            objective, Xu.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": max_iter}
        )
    return res.x.reshape(M, D)


class SparseGP(GPModel):
    """E independent FITC GPs with SE-ARD kernels on shared pseudo-inputs (module docstring).

    Parameters
    ----------
    n_pseudo
        M, the number of pseudo-inputs (Deisenroth's PILCO code: 300).  With n <= M training
        points, ``fit`` uses all of them as pseudo-inputs (FITC is then the full GP).
    seed
        Seeds the subset (and the restarts of the hyperparameter fit).
    pseudo_inputs
        ``"kmeans"`` (default), ``"subset"`` or ``"evidence"``: how ``fit`` chooses them and
        on which data it fits the hyperparameters (module docstring, :meth:`fit`).
    pseudo_max_iter
        With ``"evidence"``: the L-BFGS-B iterations of a refit (three times as many when it
        does not start from a sparse model's pseudo-inputs); the original's 500.
    ridge
        Relative ridge on K_uu (see :func:`fitc_factors`).
    **gp_kwargs
        Passed to the :class:`~pegtutor.gp.GaussianProcess` that fits the hyperparameters
        (``n_restarts``, ``max_iter``, ``max_snr``, ``max_lengthscale``).

    Attributes
    ----------
    X_, Y_
        All training data (n, D), (n, E).
    Xu_
        (M, D) pseudo-inputs.
    lengthscales, signal_var, noise_var
        (E, D), (E,), (E,) hyperparameters (read-only arrays).
    beta_, Kinv_
        (E, M) FITC weights and (E, M, M) K_uu^-1 - Sigma^-1: what moment matching needs,
        in place of the full GP's (K + sigma_n^2 I)^-1 y and (K + sigma_n^2 I)^-1.

    Examples
    --------
    >>> sgp = SparseGP(n_pseudo=300, seed=0).fit(X, Y)          # doctest: +SKIP
    >>> mean, var = sgp.predict(Xs)                              # doctest: +SKIP
    >>> moment_match(sgp, m, S, grad=True)                       # doctest: +SKIP
    """

    def __init__(
        self,
        n_pseudo: int = 300,
        seed: int | None = None,
        ridge: float = 1e-6,
        pseudo_inputs: str = "kmeans",
        pseudo_max_iter: int = 500,
        **gp_kwargs,
    ):
        n_pseudo = check.integer("n_pseudo", n_pseudo, minimum=1)  # not True (= 1)
        if not (np.isfinite(ridge) and ridge >= 0):
            raise ValueError(f"ridge must be a finite number >= 0; got {ridge!r}")
        if pseudo_inputs not in PSEUDO_INPUTS:
            raise ValueError(
                f"pseudo_inputs must be one of {', '.join(map(repr, PSEUDO_INPUTS))}; "
                f"got {pseudo_inputs!r}"
            )
        pseudo_max_iter = check.integer("pseudo_max_iter", pseudo_max_iter, minimum=1)
        self.n_pseudo, self.seed, self.ridge = int(n_pseudo), seed, float(ridge)
        self.pseudo_inputs, self.pseudo_max_iter = pseudo_inputs, int(pseudo_max_iter)
        self.gp_kwargs = dict(gp_kwargs)
        GaussianProcess(**self.gp_kwargs)  # checks the keyword arguments now
        self.X_: np.ndarray | None = None
        self.Y_: np.ndarray | None = None
        self.Xu_: np.ndarray | None = None

    # ------------------------------------------------------------------ building
    def fit(
        self, X: np.ndarray, Y: np.ndarray, init: GaussianProcess | SparseGP | None = None
    ) -> SparseGP:
        """Fit the hyperparameters and choose the pseudo-inputs (module docstring), then FITC
        on all the data.  Returns self.

        ``pseudo_inputs="kmeans"`` or ``"subset"``: the hyperparameters of a full GP on a random
        subset of M points; the pseudo-inputs are k-means centres started from that subset, or
        the subset itself.  ``"evidence"``, as Deisenroth's ``train.m``: the hyperparameters of
        a full GP on *all* n points, then the pseudo-inputs moved from the random subset to
        minimise FITC's negative log evidence (:func:`optimise_pseudo_inputs`, ``3 *
        pseudo_max_iter`` iterations the first time, as there).

        ``init``: a fitted model (the last trial's) to start from, as ``train.m`` retrains its
        model: its hyperparameters start the full GP's fit, and with ``"evidence"`` a sparse
        model's M pseudo-inputs start their search (for ``pseudo_max_iter`` iterations).
        """
        X = as_finite_2d("X", X)
        Y = as_finite_2d("Y", Y)
        if X.shape[0] != Y.shape[0]:
            raise ValueError(
                f"X and Y must have the same number of rows; got {X.shape[0]} and {Y.shape[0]}"
            )
        if init is not None and not isinstance(init, GaussianProcess | SparseGP):
            raise ValueError(
                f"init must be a fitted GaussianProcess or SparseGP, or None; got {init!r}"
            )
        n, D = X.shape
        M = self.n_pseudo
        rng = np.random.default_rng(self.seed)
        idx = np.sort(rng.choice(n, M, replace=False)) if n > M else None
        Xs, Ys = (X, Y) if idx is None else (X[idx], Y[idx])
        # the hyperparameters' data: all of it with "evidence", else the subset
        Xh, Yh = (X, Y) if self.pseudo_inputs == "evidence" else (Xs, Ys)
        gp = GaussianProcess(seed=self.seed, warm_start=init is not None, **self.gp_kwargs)
        if init is not None and init.lengthscales.shape == (Y.shape[1], D):
            gp.set_data(Xh, Yh)  # the last model's hyperparameters start the fit
            gp.lengthscales = init.lengthscales
            gp.signal_var, gp.noise_var = init.signal_var, init.noise_var
        gp.fit(Xh, Yh)
        Xu = Xs
        if idx is not None and self.pseudo_inputs == "kmeans":
            from scipy.cluster.vq import kmeans2

            sd = X.std(0)
            sd = np.where(sd > 0, sd, 1.0)
            with warnings.catch_warnings():  # a centre left without points stays where it is
                warnings.simplefilter("ignore", UserWarning)
                centres, _ = kmeans2(X / sd, Xs / sd, iter=20, minit="matrix")
            Xu = centres * sd
        elif idx is not None and self.pseudo_inputs == "evidence":
            warm = isinstance(init, SparseGP) and init.Xu_.shape == (M, D) and len(init.X_) > M
            Xu = optimise_pseudo_inputs(
                X,
                Y,
                init.Xu_ if warm else Xs,
                gp.lengthscales,
                gp.signal_var,
                gp.noise_var,
                self.ridge,
                self.pseudo_max_iter if warm else 3 * self.pseudo_max_iter,
            )
        return self.condition(X, Y, Xu, gp.lengthscales, gp.signal_var, gp.noise_var)

    def condition(
        self,
        X: np.ndarray,
        Y: np.ndarray,
        Xu: np.ndarray,
        lengthscales: np.ndarray,
        signal_var: np.ndarray,
        noise_var: np.ndarray,
    ) -> SparseGP:
        """Set data, pseudo-inputs and hyperparameters (no optimisation); compute the FITC
        weights.  ``X`` (n, D), ``Y`` (n, E), ``Xu`` (M, D); hyperparameters of shapes
        (E, D), (E,), (E,) (or broadcasting to them).  Returns self."""
        X = as_finite_2d("X", X)
        Y = as_finite_2d("Y", Y)
        if X.shape[0] != Y.shape[0] or X.shape[0] < 1:
            raise ValueError(
                f"X and Y must have the same, positive number of rows; got {X.shape[0]} "
                f"and {Y.shape[0]}"
            )
        D, E = X.shape[1], Y.shape[1]
        Xu = as_finite_2d("Xu", Xu, n_cols=D)
        ell = as_positive("lengthscales", lengthscales, (E, D))
        sf = as_positive("signal_var", signal_var, (E,))
        sn = as_positive("noise_var", noise_var, (E,))
        X, Y, Xu = X.copy(), Y.copy(), Xu.copy()
        M = Xu.shape[0]
        beta, Kinv = np.empty((E, M)), np.empty((E, M, M))
        with single_threaded_blas():
            for a in range(E):
                beta[a], Kinv[a] = fitc_factors(X, Y[:, a], Xu, ell[a], sf[a], sn[a], self.ridge)
        for arr in (X, Y, Xu, beta, Kinv):
            arr.setflags(write=False)
        self.X_, self.Y_, self.Xu_ = X, Y, Xu
        self.lengthscales, self.signal_var, self.noise_var = ell, sf, sn
        self.beta_, self.Kinv_ = beta, Kinv
        return self

    # ------------------------------------------------------------------ the model
    _NO_DATA = "the sparse GP has no data yet: call fit(X, Y) or condition(...)"
    _SAVED = "saved sparse GP"

    @property
    def weight_inputs_(self) -> np.ndarray:
        """The pseudo-inputs ``Xu_``: FITC's weights sit on them."""
        self._require_data()
        return self.Xu_

    def predict(self, Xs: np.ndarray, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """FITC predictive mean and variance at ``Xs`` (m, D): each (m, E).

        mean_a = k_u(x*)^T beta_a; var_a = sigma_f,a^2 - k_u^T Kinv_a k_u (+ sigma_n,a^2 if
        ``noise``), as in the module docstring.
        """
        self._require_data()
        Xs = np.asarray(Xs, dtype=float)
        if Xs.ndim == 1 and Xs.size == self.n_inputs:
            Xs = Xs[None, :]
        Xs = as_finite_2d("Xs", Xs, n_cols=self.n_inputs)
        m, E = Xs.shape[0], self.n_outputs
        mean, var = np.empty((m, E)), np.empty((m, E))
        with single_threaded_blas():
            for a in range(E):
                Ks = se_ard_kernel(self.Xu_, Xs, self.lengthscales[a], self.signal_var[a])
                mean[:, a] = Ks.T @ self.beta_[a]
                quad = np.sum(Ks * (self.Kinv_[a] @ Ks), 0)
                var[:, a] = np.maximum(self.signal_var[a] - quad, 0.0)
                if noise:
                    var[:, a] += self.noise_var[a]
        return mean, var

    # ------------------------------------------------------------------ persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays that describe the model (data, pseudo-inputs, hyperparameters); the
        key ``"Xu"`` tells a sparse model's file from a full GP's."""
        self._require_data()
        return {
            "X": self.X_,
            "Y": self.Y_,
            "Xu": self.Xu_,
            "lengthscales": self.lengthscales,
            "signal_var": self.signal_var,
            "noise_var": self.noise_var,
            "settings": np.array([self.n_pseudo, -1 if self.seed is None else self.seed]),
            "ridge": np.array(self.ridge),
            "pseudo_inputs": np.array(self.pseudo_inputs),
            "pseudo_max_iter": np.array(self.pseudo_max_iter),
            # the wrapped GP's settings (max_snr, max_lengthscale, ...), as they were given
            "gp_kwargs": np.array(json.dumps(self.gp_kwargs, sort_keys=True, default=_plain)),
        }

    @classmethod
    def from_arrays(cls, f) -> SparseGP:
        """The sparse GP :meth:`to_arrays` described (the FITC weights recomputed)."""
        n_pseudo, seed = (int(v) for v in f["settings"])
        newer = {}  # files written before these were saved get the defaults
        if "pseudo_inputs" in f:
            newer["pseudo_inputs"] = str(f["pseudo_inputs"])
        if "pseudo_max_iter" in f:
            newer["pseudo_max_iter"] = int(f["pseudo_max_iter"])
        if "gp_kwargs" in f:
            gp_kwargs = json.loads(str(f["gp_kwargs"]))
            if not isinstance(gp_kwargs, dict):
                raise ValueError("gp_kwargs is not a dictionary of settings")
            newer.update(gp_kwargs)
        try:
            sgp = cls(
                n_pseudo=n_pseudo, seed=None if seed < 0 else seed, ridge=float(f["ridge"]), **newer
            )
        except TypeError as err:  # an unknown setting
            raise ValueError(f"the saved settings are not valid ({err})") from None
        return sgp.condition(
            f["X"], f["Y"], f["Xu"], f["lengthscales"], f["signal_var"], f["noise_var"]
        )

    def __repr__(self) -> str:
        if self.Xu_ is None:
            return f"SparseGP(n_pseudo={self.n_pseudo}, no data)"
        n, D = self.X_.shape
        return f"SparseGP(n={n}, M={self.Xu_.shape[0]}, D={D}, E={self.n_outputs})"
