"""Gaussian-process regression with squared-exponential ARD kernels (Eq 3-8 to 3-10).

PILCO models the dynamics f: (x, u) -> Delta x with one Gaussian process per output
dimension.  All E processes share the training inputs X (n, D); each has its own
hyperparameters: length scales l_e (D,), signal variance sigma_f,e^2 and noise variance
sigma_n,e^2 (the symbols of ``notebooks/notation.md``).  The prior mean is zero.

The pieces, in the order of the notebook:

* :func:`se_ard_kernel` -- the kernel k(x, x') = sigma_f^2 exp(-1/2 (x-x')^T Lambda^-1 (x-x')),
  Lambda = diag(l^2) (Eq 3-8);
* :func:`log_evidence` -- the log marginal likelihood of one output and its gradient with
  respect to the log-hyperparameters (what ``fit`` maximises);
* :class:`GaussianProcess` -- fit / predict (Eq 3-9, 3-10) / save / load, with the cached
  quantities ``beta_``, ``L_`` and ``Kinv_`` that moment matching
  (:mod:`pegtutor.moment_matching`) needs.

Linear algebra goes through Cholesky factors (solves and log-determinants); when a factor
fails, jitter is added to the diagonal with a warning.

The kernel, the Cholesky factor and the evidence are functions of arrays and live in
:mod:`pegtutor.gp_kernel`; the search over hyperparameters that ``fit`` runs for each output in
:mod:`pegtutor.gp_fit`; the interface both GPs implement, :class:`GPModel`, in
:mod:`pegtutor.gp_interface`.  This module re-exports their public names, so
``from pegtutor.gp import se_ard_kernel`` keeps working; it holds the model and its figures.

Taught in ``06_gaussian_processes.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
from scipy.linalg import cho_solve, solve_triangular

from pegtutor.gp_fit import evidence_bounds, maximise_evidence
from pegtutor.gp_interface import GPModel
from pegtutor.gp_kernel import (
    LOG_2PI,
    JitterWarning,
    as_finite_2d,
    as_positive,
    cholesky_with_jitter,
    inverse_from_cholesky,
    log_evidence,
    one_blas_thread,
    sample_gaussian,
    sample_prior,
    se_ard_kernel,
    single_threaded_blas,
)

__all__ = [
    "GPModel",
    "GaussianProcess",
    "JitterWarning",
    "cholesky_with_jitter",
    "evidence_over_lengthscale",
    "log_evidence",
    "plot_evidence_landscape",
    "plot_gp_1d",
    "plot_held_out",
    "plot_relevance",
    "sample_prior",
    "se_ard_kernel",
    "single_threaded_blas",
]


# --------------------------------------------------------------------------- the model
class GaussianProcess(GPModel):
    """E independent zero-mean GPs with SE-ARD kernels on shared inputs (Eq 3-8 to 3-10).

    Parameters
    ----------
    n_restarts
        Extra optimiser starts in ``fit`` (random perturbations of the data-scaled start);
        the best evidence is kept.
    seed
        Seed of the restarts.
    max_iter
        Iteration limit of each L-BFGS-B run.
    max_snr
        ``fit`` keeps the signal-to-noise ratio alpha_a / sigma_a at most this (PILCO's
        default 500).  A nearly noise-free, nearly linear system otherwise drives the noise
        to nothing and the signal variance and length scales up without end: predictions
        stay fine, but K + sigma^2 I becomes so ill-conditioned that moment matching
        (Eq 3-17, a difference of large numbers) loses all its digits.
    max_lengthscale
        ``fit`` keeps every length scale within this many standard deviations of its input
        (1000 switches an input off just as well as infinity does).
    warm_start
        False (default): every ``fit`` starts from the data-scaled default.  True: a ``fit``
        after the first starts from the hyperparameters the last one found (scikit-learn's
        ``warm_start``), as Deisenroth's PILCO code does when it retrains its model after
        each trial; data with other dimensions start from the default again.

    Attributes
    ----------
    X_, Y_
        Training inputs (n, D) and targets (n, E).
    lengthscales, signal_var, noise_var
        Hyperparameters (E, D), (E,), (E,): readable and settable; setting them refreshes
        the cached factors below.  The returned arrays are read-only (assign a new array).
    L_
        (E, n, n) lower Cholesky factors of K_a + sigma_a^2 I.
    beta_
        (E, n) = (K_a + sigma_a^2 I)^-1 y_a (Eq 3-9).
    Kinv_
        (E, n, n) = (K_a + sigma_a^2 I)^-1, computed from ``L_`` (used by moment matching).

    Examples
    --------
    >>> gp = GaussianProcess(seed=0).fit(X, Y)          # doctest: +SKIP
    >>> mean, var = gp.predict(Xs)                     # noisy-y variance  # doctest: +SKIP
    >>> mean, var_f = gp.predict(Xs, noise=False)      # latent-f variance # doctest: +SKIP

    Taught in ``06_gaussian_processes.ipynb``.
    """

    def __init__(
        self,
        n_restarts: int = 2,
        seed: int | None = None,
        max_iter: int = 200,
        max_snr: float = 500.0,
        max_lengthscale: float = 1000.0,
        warm_start: bool = False,
    ):
        n_restarts = check.integer("n_restarts", n_restarts, minimum=0)
        max_iter = check.integer("max_iter", max_iter, minimum=1)
        seed = check.seed("seed", seed)
        max_snr = check.finite("max_snr", max_snr)
        max_lengthscale = check.finite("max_lengthscale", max_lengthscale)
        if not (max_snr > 1 and max_lengthscale > 1):
            raise ValueError(
                f"max_snr and max_lengthscale must exceed 1; got {max_snr} and {max_lengthscale}"
            )
        self.max_snr = float(max_snr)
        self.max_lengthscale = float(max_lengthscale)
        self.n_restarts = int(n_restarts)
        self.warm_start = check.flag("warm_start", warm_start)
        self.seed = seed
        self.max_iter = int(max_iter)
        self.X_: np.ndarray | None = None
        self.Y_: np.ndarray | None = None
        self._lengthscales: np.ndarray | None = None
        self._signal_var: np.ndarray | None = None
        self._noise_var: np.ndarray | None = None
        self._cache: dict[str, np.ndarray] = {}

    _NO_DATA = "the GP has no data yet: call fit(X, Y) or set_data(X, Y) first"

    # ------------------------------------------------------------- data and hyperparameters
    @property
    def weight_inputs_(self) -> np.ndarray:
        """The training inputs ``X_``: a full GP's weights sit on every data point."""
        self._require_data()
        return self.X_

    def set_data(self, X: np.ndarray, Y: np.ndarray) -> GaussianProcess:
        """Store training data without optimising; hyperparameters get data-scaled defaults.

        The defaults (length scales = input standard deviations, signal variance = mean
        square of the targets, noise variance = 1/100 of that) are what ``fit`` starts from.
        Existing hyperparameters of matching shape are kept.  Returns self.
        """
        X = as_finite_2d("X", X)
        Y = as_finite_2d("Y", Y)
        if X.shape[0] != Y.shape[0]:
            raise ValueError(
                f"X and Y must have the same number of rows; got {X.shape[0]} and {Y.shape[0]}"
            )
        if X.shape[0] < 1:
            raise ValueError("need at least one training point")
        for name, A in (("X", X), ("Y", Y)):
            if A.shape[1] < 1:
                raise ValueError(f"{name} must have at least one column; got shape {A.shape}")
        E, D = Y.shape[1], X.shape[1]
        self.X_, self.Y_ = X.copy(), Y.copy()
        self.X_.setflags(write=False)
        self.Y_.setflags(write=False)
        ell0, sf0, sn0 = self._initial_hyperparameters()
        if self._lengthscales is None or self._lengthscales.shape != (E, D):
            self._lengthscales = as_positive("lengthscales", ell0, (E, D))
        if self._signal_var is None or self._signal_var.shape != (E,):
            self._signal_var = as_positive("signal_var", sf0, (E,))
        if self._noise_var is None or self._noise_var.shape != (E,):
            self._noise_var = as_positive("noise_var", sn0, (E,))
        self._cache = {}
        return self

    def _input_scale(self) -> np.ndarray:
        s = self.X_.std(0)
        return np.where(s > 0, s, 1.0)

    def _target_scale(self) -> np.ndarray:
        v = (self.Y_**2).mean(0)
        return np.where(v > 0, v, 1.0)

    def _initial_hyperparameters(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        E = self.Y_.shape[1]
        ell = np.tile(self._input_scale(), (E, 1))
        v = self._target_scale()
        return ell, v, v / 100.0

    def _bounds(self, a: int) -> list[tuple[float, float]]:
        """The box the search of output ``a`` stays in (:func:`pegtutor.gp_fit.evidence_bounds`)."""
        return evidence_bounds(
            self._input_scale(), self._target_scale()[a], self.max_lengthscale, self.max_snr
        )

    @property
    def lengthscales(self) -> np.ndarray:
        """(E, D) length scales l_{a,d} (Lambda_a = diag(l_a^2))."""
        self._require_data()
        return self._lengthscales

    @lengthscales.setter
    def lengthscales(self, value: np.ndarray) -> None:
        self._require_data()
        self._lengthscales = as_positive("lengthscales", value, (self.n_outputs, self.n_inputs))
        self._cache = {}

    @property
    def signal_var(self) -> np.ndarray:
        """(E,) signal variances sigma_f,e^2."""
        self._require_data()
        return self._signal_var

    @signal_var.setter
    def signal_var(self, value: np.ndarray) -> None:
        self._require_data()
        self._signal_var = as_positive("signal_var", value, (self.n_outputs,))
        self._cache = {}

    @property
    def noise_var(self) -> np.ndarray:
        """(E,) noise variances sigma_a^2."""
        self._require_data()
        return self._noise_var

    @noise_var.setter
    def noise_var(self, value: np.ndarray) -> None:
        self._require_data()
        self._noise_var = as_positive("noise_var", value, (self.n_outputs,))
        self._cache = {}

    # ------------------------------------------------------------- cached factors
    def _factors(self) -> dict[str, np.ndarray]:
        # the cached factors come back without the thread-pool switch (it costs ~0.5 ms, paid
        # three times per step of long-term prediction otherwise)
        return self._cache if "L" in self._cache else self._compute_factors()

    @one_blas_thread
    def _compute_factors(self) -> dict[str, np.ndarray]:
        if "L" not in self._cache:
            self._require_data()
            n, E = self.Y_.shape
            L = np.empty((E, n, n))
            beta = np.empty((E, n))
            for a in range(E):
                K = se_ard_kernel(self.X_, self.X_, self._lengthscales[a], self._signal_var[a])
                K[np.diag_indices(n)] += self._noise_var[a]
                L[a] = cholesky_with_jitter(K, what=f"kernel matrix of output {a}")
                beta[a] = cho_solve((L[a], True), self.Y_[:, a])
            for arr in (L, beta):
                arr.setflags(write=False)
            self._cache = {"L": L, "beta": beta}
        return self._cache

    @property
    def L_(self) -> np.ndarray:
        """(E, n, n) lower Cholesky factors of K_a + sigma_a^2 I."""
        return self._factors()["L"]

    @property
    def beta_(self) -> np.ndarray:
        """(E, n) weights beta_a = (K_a + sigma_a^2 I)^-1 y_a (Eq 3-9)."""
        return self._factors()["beta"]

    @property
    def Kinv_(self) -> np.ndarray:
        """(E, n, n) inverses (K_a + sigma_a^2 I)^-1, from the Cholesky factors (cached)."""
        cache = self._factors()
        if "Kinv" not in cache:
            Kinv = np.stack([inverse_from_cholesky(La) for La in cache["L"]])
            Kinv.setflags(write=False)
            cache["Kinv"] = Kinv
        return cache["Kinv"]

    # ------------------------------------------------------------- evidence and fitting
    def log_marginal_likelihood(self, per_output: bool = False) -> float | np.ndarray:
        """Log evidence of the training data at the current hyperparameters.

        Returns the sum over the E outputs (float), or the (E,) values if ``per_output``.
        """
        L, beta = self.L_, self.beta_
        n = L.shape[1]
        lml = (
            -0.5 * np.einsum("en,en->e", self.Y_.T, beta)
            - np.log(np.diagonal(L, axis1=1, axis2=2)).sum(1)
            - 0.5 * n * LOG_2PI
        )
        return lml if per_output else float(lml.sum())

    @one_blas_thread
    def fit(self, X: np.ndarray, Y: np.ndarray, optimize: bool = True) -> GaussianProcess:
        """Set the data and maximise the evidence of each output over its hyperparameters.

        L-BFGS-B on (log l, log alpha^2, log(alpha^2 / sigma^2)) with the analytic gradient
        of :func:`log_evidence`, within the bounds of ``_bounds``.  The first start is the
        data-scaled default of :meth:`set_data`; the next two are a smooth and a wiggly
        explanation of the data (length scales 30 times longer and 0.3 times shorter, noise
        1/100 of the signal; with ``warm_start``, the first start is instead the last fit's
        hyperparameters, kept within the new data's bounds); any further ones are drawn
        log-uniformly around the default (length scales 0.3 to 100 times, signal variance
        within a factor 10, noise variance 1e-4 to 0.1 of the signal's; seeded by ``seed``).  ``n_restarts`` counts the starts
        after the first.  The best evidence wins.  ``optimize=False`` only stores the data
        (like ``set_data``).
        Returns self.
        """
        X = as_finite_2d("X", X)
        Y = as_finite_2d("Y", Y)
        if optimize and X.shape[0] < 2:
            raise ValueError(
                f"need at least 2 training points to fit hyperparameters; got {X.shape[0]}"
            )
        last = None  # the last fit's hyperparameters, if this one starts from them
        if self.warm_start and self._lengthscales is not None:
            if self._lengthscales.shape == (Y.shape[1], X.shape[1]):
                last = (self._lengthscales, self._signal_var, self._noise_var)
        self._lengthscales = self._signal_var = self._noise_var = None
        self.set_data(X, Y)
        if not optimize:
            return self
        rng = np.random.default_rng(self.seed)
        E, D = self.n_outputs, self.n_inputs
        ell, sf, sn = (np.array(v) for v in self._initial_hyperparameters())
        for a in range(E):
            prior = None if last is None else (last[0][a], last[1][a], last[2][a])
            best_theta = maximise_evidence(
                self.X_,
                self.Y_[:, a],
                ell[a],
                sf[a],
                self._bounds(a),
                prior,
                self.n_restarts,
                self.max_iter,
                rng,
            )
            ell[a] = np.exp(best_theta[:D])
            sf[a] = np.exp(best_theta[D])
            sn[a] = np.exp(best_theta[D] - best_theta[D + 1])
        self._lengthscales = as_positive("lengthscales", ell, (E, D))
        self._signal_var = as_positive("signal_var", sf, (E,))
        self._noise_var = as_positive("noise_var", sn, (E,))
        self._cache = {}
        return self

    # ------------------------------------------------------------- prediction
    @one_blas_thread
    def predict(self, Xs: np.ndarray, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and variance at test inputs (Eq 3-9, 3-10).

        mean_a(x*) = k_a(X, x*)^T beta_a;
        var_e(x*)  = sigma_f,e^2 - k_e^T (K_e + sigma_n,e^2 I)^-1 k_e  (+ sigma_n,e^2 if ``noise``).

        Parameters
        ----------
        Xs
            (m, D) test inputs (a single (D,) input is accepted).
        noise
            True (default): the variance of a new noisy observation y*, as in Eq 3-10;
            False: the variance of the latent function value f*.

        Returns
        -------
        mean, var
            Each of shape (m, E).
        """
        self._require_data()
        Xs = np.asarray(Xs, dtype=float)
        if Xs.ndim == 1 and Xs.size == self.n_inputs:
            Xs = Xs[None, :]
        Xs = as_finite_2d("Xs", Xs, n_cols=self.n_inputs)
        L, beta = self.L_, self.beta_
        m, E = Xs.shape[0], self.n_outputs
        mean = np.empty((m, E))
        var = np.empty((m, E))
        for a in range(E):
            Ks = se_ard_kernel(self.X_, Xs, self._lengthscales[a], self._signal_var[a])
            mean[:, a] = Ks.T @ beta[a]
            v = solve_triangular(L[a], Ks, lower=True)
            var[:, a] = np.maximum(self._signal_var[a] - (v * v).sum(0), 0.0)
            if noise:
                var[:, a] += self._noise_var[a]
        return mean, var

    def sample_posterior(
        self, Xs: np.ndarray, n_samples: int = 1, output: int = 0, seed: int | None = None
    ) -> np.ndarray:
        """Draw latent functions f_output at ``Xs`` (m, D) from the posterior: (n_samples, m)."""
        self._require_data()
        Xs = as_finite_2d("Xs", Xs, n_cols=self.n_inputs)
        a = int(output)
        ell, sf = self._lengthscales[a], self._signal_var[a]
        Ks = se_ard_kernel(self.X_, Xs, ell, sf)
        mean = Ks.T @ self.beta_[a]
        v = solve_triangular(self.L_[a], Ks, lower=True)
        cov = se_ard_kernel(Xs, Xs, ell, sf) - v.T @ v
        return sample_gaussian(mean, cov, n_samples, seed)

    # ------------------------------------------------------------- persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Data, hyperparameters and settings (what :meth:`save` writes)."""
        self._require_data()
        return {
            "limits": np.array([self.max_snr, self.max_lengthscale]),
            "X": self.X_,
            "Y": self.Y_,
            "lengthscales": self._lengthscales,
            "signal_var": self._signal_var,
            "noise_var": self._noise_var,
            "settings": np.array(
                [
                    self.n_restarts,
                    self.max_iter,
                    -1 if self.seed is None else self.seed,
                    int(self.warm_start),
                ]
            ),
        }

    @classmethod
    def from_arrays(cls, f: dict[str, np.ndarray]) -> GaussianProcess:
        """The GP :meth:`to_arrays` described (its factors recomputed)."""
        n_restarts, max_iter, seed, *warm = (int(v) for v in f["settings"])  # warm: newer
        limits = f["limits"] if "limits" in f else (500.0, 1000.0)
        gp = cls(
            n_restarts=n_restarts,
            seed=None if seed < 0 else seed,
            max_iter=max_iter,
            max_snr=float(limits[0]),
            max_lengthscale=float(limits[1]),
            warm_start=bool(warm and warm[0]),
        )
        gp.set_data(f["X"], f["Y"])
        gp.lengthscales = f["lengthscales"]
        gp.signal_var = f["signal_var"]
        gp.noise_var = f["noise_var"]
        return gp

    def __repr__(self) -> str:
        if self.X_ is None:
            return "GaussianProcess(no data)"
        n, D = self.X_.shape
        return f"GaussianProcess(n={n}, D={D}, E={self.n_outputs})"


# --------------------------------------------------------------------------- pictures
def plot_gp_1d(
    gp: GaussianProcess,
    xs: np.ndarray | None = None,
    ax: Axes | None = None,
    output: int = 0,
    n_samples: int = 0,
    seed: int | None = None,
    noise: bool = False,
    truth: Callable[[np.ndarray], np.ndarray] | None = None,
    title: str | None = None,
) -> Axes:
    """Draw a GP with one input: data, posterior mean, a 2-sd band and optional samples.

    Parameters
    ----------
    gp
        A GP with D = 1.
    xs
        (m,) where to draw; default the data range widened by a third on each side.
    output
        Which output to draw.
    n_samples
        Posterior functions to draw on top (seeded by ``seed``).
    noise
        Draw the band of y (True) or of the latent f (False, default).
    truth
        Optional function x -> f(x) drawn dashed, for comparison.

    Returns the Axes.  Taught in ``06_gaussian_processes.ipynb``.
    """
    import matplotlib.pyplot as plt

    if gp.n_inputs != 1:
        raise ValueError(f"plot_gp_1d needs a GP with one input; this one has {gp.n_inputs}")
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    x = gp.X_[:, 0]
    if xs is None:
        lo, hi = x.min(), x.max()
        pad = (hi - lo) / 3 if hi > lo else 1.0
        xs = np.linspace(lo - pad, hi + pad, 300)
    xs = np.asarray(xs, dtype=float)
    mean, var = gp.predict(xs[:, None], noise=noise)
    mu, sd = mean[:, output], np.sqrt(var[:, output])
    ax.fill_between(xs, mu - 2 * sd, mu + 2 * sd, color="#9ecae1", alpha=0.6, label="mean ± 2 sd")
    if n_samples:
        draws = gp.sample_posterior(xs[:, None], n_samples=n_samples, output=output, seed=seed)
        ax.plot(xs, draws.T, color="#3182bd", lw=0.8, alpha=0.6)
    if truth is not None:
        ax.plot(xs, truth(xs), "k--", lw=1, label="true function")
    ax.plot(xs, mu, color="#08519c", lw=2, label="posterior mean")
    ax.plot(x, gp.Y_[:, output], "o", color="#d95f02", ms=4, label="data")
    ax.set_xlabel("x")
    ax.set_ylabel("f(x)" if not noise else "y")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return ax


def evidence_over_lengthscale(
    X: np.ndarray, y: np.ndarray, lengthscales: np.ndarray, signal_var: float, noise_var: float
) -> np.ndarray:
    """Log evidence of a one-input GP for each length scale in ``lengthscales``: (k,).

    Taught in ``06_gaussian_processes.ipynb`` (the evidence landscape).
    """
    return np.array(
        [log_evidence(X, y, [ell], signal_var, noise_var) for ell in np.asarray(lengthscales)]
    )


def plot_held_out(
    gp: GaussianProcess,
    X_test: np.ndarray,
    Y_test: np.ndarray,
    names: list[str] | None = None,
    axes: np.ndarray | None = None,
) -> np.ndarray:
    """Predicted against true outputs on held-out data, one panel per output, 2-sd bars.

    A perfect model puts every point on the diagonal; the bars (of y, noise included) should
    cross it for about 95 % of the points.  Returns the array of Axes.
    Taught in ``06_gaussian_processes.ipynb``.
    """
    import matplotlib.pyplot as plt

    Y_test = as_finite_2d("Y_test", Y_test)
    mean, var = gp.predict(X_test)
    E = mean.shape[1]
    names = names or [f"output {a}" for a in range(E)]
    if axes is None:
        # at most three panels a row, so the figure stays legible ~850 px wide
        ncols = E if E <= 3 else 2 if E == 4 else 3
        nrows = -(-E // ncols)
        _, grid = plt.subplots(nrows, ncols, figsize=(3.3 * ncols, 3.3 * nrows), squeeze=False)
        for extra in grid.flat[E:]:
            extra.set_visible(False)
        axes = grid.flat[:E]
    axes = np.atleast_1d(axes)
    for a, ax in enumerate(axes):
        t, mu, sd = Y_test[:, a], mean[:, a], np.sqrt(var[:, a])
        ax.errorbar(t, mu, yerr=2 * sd, fmt="o", ms=2.5, lw=0.6, color="#3182bd", alpha=0.7)
        lo, hi = min(t.min(), mu.min()), max(t.max(), mu.max())
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        inside = np.mean(np.abs(mu - t) <= 2 * sd)
        ax.set_title(f"{names[a]}\n{100 * inside:.0f}% within 2 sd", fontsize=9)
        ax.set_xlabel("true")
        ax.set_ylabel("predicted")
    return axes


def plot_relevance(
    gp: GaussianProcess,
    input_names: list[str] | None = None,
    output_names: list[str] | None = None,
    ax: Axes | None = None,
    vmax: float = 3.0,
) -> Axes:
    """ARD at a glance: each length scale in units of its input's spread, as a heat map.

    Cell ``(a, d)`` shows ``l_ad / std(X[:, d])`` for output ``a`` and input ``d`` (colour on a
    log10 scale from 0 to ``vmax``, the value written in the cell).  Large means the output
    ignores that input: the function is flat along it across all the data.  ``gp`` must hold
    data (``fit`` or ``set_data``).  Returns the Axes.

    Taught in ``06_gaussian_processes.ipynb`` (ARD on the puck).
    """
    import matplotlib.pyplot as plt

    gp._require_data()
    relative = gp.lengthscales / gp.X_.std(axis=0)  # (E, D)
    E, D = relative.shape
    input_names = input_names or [f"x{d}" for d in range(D)]
    output_names = output_names or [f"output {a}" for a in range(E)]
    if len(input_names) != D or len(output_names) != E:
        raise ValueError(
            f"need {D} input and {E} output names, got {len(input_names)} and {len(output_names)}"
        )
    if ax is None:
        _, ax = plt.subplots(figsize=(1.1 * D + 1.5, 0.6 * E + 1.2))
    im = ax.imshow(np.log10(relative), cmap="viridis", vmin=0, vmax=vmax)
    ax.set_xticks(range(D), input_names)
    ax.set_yticks(range(E), output_names)
    light = 10 ** (0.7 * vmax)
    for (a, d), v in np.ndenumerate(relative):
        ax.text(
            d, a, f"{v:.0f}", ha="center", va="center", fontsize=8, color="w" if v < light else "k"
        )
    ax.figure.colorbar(im, ax=ax, label="log10(ℓ / std of input)")
    ax.set_title("length scales, relative to each input's spread")
    return ax


def plot_evidence_landscape(
    gp: GaussianProcess,
    lengthscales: np.ndarray,
    examples: tuple[float | None, ...] = (),
    xs: np.ndarray | None = None,
    truth: Callable[[np.ndarray], np.ndarray] | None = None,
    fig: Figure | None = None,
) -> Figure:
    """The log evidence of a fitted one-input GP over its length scale, and what it means.

    Top: ``log p(y | X, l)`` for each ``l`` in ``lengthscales`` (the signal and noise
    variances held at ``gp``'s values), with ``gp``'s own length scale dashed.  Below, one
    panel per entry of ``examples``: the posterior with that length scale (``None`` means
    ``gp``'s), titled with its log evidence.  ``xs`` and ``truth`` are passed to
    :func:`plot_gp_1d`.  ``gp`` must have one input and one output.  Returns the Figure.

    Taught in ``06_gaussian_processes.ipynb`` (evidence maximisation).
    """
    import matplotlib.pyplot as plt

    gp._require_data()
    if gp.n_inputs != 1 or gp.n_outputs != 1:
        raise ValueError(
            f"plot_evidence_landscape needs one input and one output, got D = {gp.n_inputs}, "
            f"E = {gp.n_outputs}"
        )
    ell_fit, a2, s2 = gp.lengthscales[0, 0], gp.signal_var[0], gp.noise_var[0]
    ells = np.asarray(lengthscales, dtype=float)
    curve = evidence_over_lengthscale(gp.X_, gp.Y_[:, 0], ells, a2, s2)
    if fig is None:
        fig = plt.figure(figsize=(10.5, 6.2) if examples else (10.5, 3.2))
    rows = 2 if examples else 1
    top = fig.add_subplot(rows, 1, 1)
    top.semilogx(ells, curve, color="#08519c")
    top.axvline(ell_fit, color="#d95f02", ls="--", label=f"fitted ℓ = {ell_fit:.2f}")
    top.set_ylim(curve.max() - 60, curve.max() + 5)
    top.set_xlabel("length scale ℓ")
    top.set_ylabel("log evidence")
    top.legend()
    for i, ell in enumerate(examples):
        ell = ell_fit if ell is None else float(ell)
        ax = fig.add_subplot(2, len(examples), len(examples) + 1 + i)
        g = GaussianProcess().set_data(gp.X_, gp.Y_)
        g.lengthscales, g.signal_var, g.noise_var = ell, a2, s2
        title = f"ℓ = {ell:.2f}: log evidence {g.log_marginal_likelihood():.1f}"
        plot_gp_1d(g, xs=xs, ax=ax, truth=truth, title=title)
        ax.legend().remove()
    fig.tight_layout()
    return fig
