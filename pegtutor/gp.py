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

Taught in ``06_gaussian_processes.ipynb``.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
from scipy.linalg import cho_solve, lapack, solve_triangular
from scipy.optimize import minimize

from pegtutor.storage import DamagedFileError, read_npz, write_npz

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

_LOG_2PI = float(np.log(2.0 * np.pi))


# --------------------------------------------------------------------------- BLAS threads
@functools.cache
def _blas_controller():
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return None
    return ThreadpoolController()


def single_threaded_blas() -> contextlib.AbstractContextManager:
    """A context in which BLAS/LAPACK use one thread.

    The matrices of a GP (a few hundred rows) are too small to gain from threads, and on a
    busy 2-core machine OpenBLAS's spinning threads make ``fit`` 10-25 times slower.
    """
    controller = _blas_controller()
    if controller is None:  # pragma: no cover
        return contextlib.nullcontext()
    return controller.limit(limits=1, user_api="blas")


def _one_blas_thread(fn: Callable) -> Callable:
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with single_threaded_blas():
            return fn(*args, **kwargs)

    return wrapper


# --------------------------------------------------------------------------- the kernel
def _sq_dist(A: np.ndarray, B: np.ndarray, lengthscales: np.ndarray) -> np.ndarray:
    """Squared scaled distances (A_i - B_j)^T Lambda^-1 (A_i - B_j), shape (len(A), len(B))."""
    a = A / lengthscales
    b = B / lengthscales
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.maximum(d2, 0.0)


def se_ard_kernel(
    A: np.ndarray, B: np.ndarray, lengthscales: np.ndarray, signal_var: float
) -> np.ndarray:
    """The squared-exponential ARD kernel matrix (Eq 3-8).

    k(a, b) = sigma_f^2 exp(-1/2 (a - b)^T Lambda^-1 (a - b)),  Lambda = diag(l_1^2, ..., l_D^2).

    Parameters
    ----------
    A, B
        Inputs of shapes (n, D) and (m, D).
    lengthscales
        (D,) characteristic length scales l_d > 0.
    signal_var
        sigma_f^2 > 0, the prior variance of the latent function.

    Returns
    -------
    ndarray (n, m)

    Taught in ``06_gaussian_processes.ipynb``.
    """
    A = np.atleast_2d(check.array("A", A))
    B = np.atleast_2d(check.array("B", B))
    if A.ndim != 2 or B.ndim != 2 or A.shape[1] != B.shape[1]:
        raise ValueError(f"A and B must be (n, D) and (m, D); got shapes {A.shape} and {B.shape}")
    ell = check.positive("lengthscales", np.atleast_1d(lengthscales))
    if ell.shape not in ((1,), (A.shape[1],)):
        raise ValueError(f"lengthscales must have shape ({A.shape[1]},); got shape {ell.shape}")
    signal_var = check.positive("signal_var", signal_var)
    return signal_var * np.exp(-0.5 * _sq_dist(A, B, ell))


class JitterWarning(RuntimeWarning):
    """Jitter was added to a matrix's diagonal to keep it positive (semi-)definite."""


def cholesky_with_jitter(K: np.ndarray, what: str = "kernel matrix") -> np.ndarray:
    """Lower Cholesky factor of ``K``; if it fails, add growing jitter and warn.

    The jitter starts at 1e-10 times the mean diagonal and grows tenfold up to 1e-2 times
    it; a :class:`JitterWarning` (a ``RuntimeWarning``) says how much was added.  Raises
    ``np.linalg.LinAlgError`` if even that fails (the matrix is then far from positive
    definite), and ``ValueError`` if ``K`` is not symmetric within
    :data:`pegtutor.validation.SYMMETRY_TOL` (numpy's factorisation would silently read
    its lower triangle alone).
    """
    K = check.symmetric("K", check.array("K", K, ndim=2))  # numpy would read one triangle
    try:
        return np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        pass
    scale = float(np.mean(np.diag(K)))
    scale = scale if np.isfinite(scale) and scale > 0 else 1.0
    n = K.shape[0]
    for exponent in range(-10, -1):
        jitter = scale * 10.0**exponent
        try:
            L = np.linalg.cholesky(K + jitter * np.eye(n))
        except np.linalg.LinAlgError:
            continue
        warnings.warn(
            f"Cholesky factorisation of the {what} failed; added jitter {jitter:.2e} "
            "to its diagonal (the noise variance may be too small for these data).",
            JitterWarning,
            stacklevel=3,
        )
        return L
    raise np.linalg.LinAlgError(f"the {what} is not positive definite, even with jitter")


def _inverse_from_cholesky(L: np.ndarray) -> np.ndarray:
    """(L L^T)^-1 from the lower Cholesky factor L (LAPACK potri), symmetric."""
    inv, info = lapack.dpotri(L, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potri failed with info={info}")
    inv = np.tril(inv)
    return inv + np.tril(inv, -1).T


# --------------------------------------------------------------------------- the evidence
@_one_blas_thread
def log_evidence(
    X: np.ndarray,
    y: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: float,
    noise_var: float,
    grad: bool = False,
) -> float | tuple[float, np.ndarray]:
    """Log marginal likelihood log p(y | X, theta) of one output, optionally with gradient.

    log p(y | X) = -1/2 y^T (K + sigma_n^2 I)^-1 y - 1/2 log|K + sigma_n^2 I| - n/2 log 2 pi,
    with K the SE-ARD kernel matrix (Eq 3-8) of the training inputs.

    Parameters
    ----------
    X
        (n, D) training inputs.
    y
        (n,) training targets of this output.
    lengthscales, signal_var, noise_var
        The hyperparameters l (D,), sigma_f^2 and sigma_n^2.
    grad
        Also return the gradient with respect to theta = (log l_1, ..., log l_D,
        log sigma_f^2, log sigma_n^2), shape (D + 2,).

    Notes
    -----
    With beta = (K + sigma_n^2 I)^-1 y and W = beta beta^T - (K + sigma_n^2 I)^-1, the gradient
    is d/d theta_j = 1/2 sum(W * dK/d theta_j), where dK/d log l_d = K * (x_id - x_jd)^2 / l_d^2,
    dK/d log sigma_f^2 = K and dK/d log sigma_n^2 = sigma_n^2 I.

    Taught in ``06_gaussian_processes.ipynb``.
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    ell = np.asarray(lengthscales, dtype=float)
    n = X.shape[0]
    K = se_ard_kernel(X, X, ell, signal_var)
    Ky = K + noise_var * np.eye(n)
    L = cholesky_with_jitter(Ky)
    beta = cho_solve((L, True), y)
    lml = -0.5 * y @ beta - np.log(np.diag(L)).sum() - 0.5 * n * _LOG_2PI
    if not grad:
        return float(lml)
    Kinv = _inverse_from_cholesky(L)
    W = np.outer(beta, beta) - Kinv
    A = W * K  # symmetric
    # sum_ij A_ij (x_id - x_jd)^2 = 2 sum_i x_id^2 (A 1)_i - 2 x_d^T A x_d
    r = A.sum(1)
    g_ell = (2.0 * (X * X).T @ r - 2.0 * ((A @ X) * X).sum(0)) / ell**2
    g = np.empty(ell.size + 2)
    g[:-2] = 0.5 * g_ell
    g[-2] = 0.5 * A.sum()
    g[-1] = 0.5 * noise_var * np.trace(W)
    return float(lml), g


# --------------------------------------------------------------------------- validation
def as_finite_2d(name: str, A: object, n_cols: int | None = None) -> np.ndarray:
    """``A`` as a finite float array (n, n_cols) -- a 1-D ``Y...`` as one column -- or a
    ValueError naming ``name``: the check both GPs make of their data (also used by
    :mod:`pegtutor.sparse_gp`)."""
    arr = check.real(name, A)
    if arr.ndim == 1 and name.startswith("Y"):
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(
            f"{name} must be a 2-D array (n, {'D' if n_cols is None else n_cols}); got shape {arr.shape}"
        )
    if n_cols is not None and arr.shape[1] != n_cols:
        raise ValueError(
            f"{name} must have {n_cols} columns (the GP's input dimension); got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    with np.errstate(over="ignore", invalid="ignore"):
        spread = np.std(arr, axis=0) + np.mean(arr**2, axis=0) if arr.size else 0.0
    if not np.all(np.isfinite(spread)):
        raise ValueError(
            f"{name} holds values too large to standardise (their squares overflow; largest "
            f"|value| {np.abs(arr).max():.3g}): rescale the data"
        )
    return arr


def _positive(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        arr = np.broadcast_to(arr, shape).copy()
    except ValueError:
        raise ValueError(
            f"{name} must have shape {shape} (or broadcast to it); got shape {arr.shape}"
        ) from None
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and strictly positive; got {arr}")
    arr.setflags(write=False)
    return arr


# --------------------------------------------------------------------------- the interface
class GPModel:
    """What both GPs of the package offer, full (:class:`GaussianProcess`) and sparse
    (:class:`pegtutor.sparse_gp.SparseGP`): the interface moment matching
    (:mod:`pegtutor.moment_matching`), :func:`pegtutor.angles.gp_gain` and PILCO read.

    A subclass sets the training data ``X_`` (n, D), ``Y_`` (n, E) when it is fitted and
    provides ``weight_inputs_``, ``beta_`` (E, n_w), ``Kinv_`` (E, n_w, n_w), the
    hyperparameters ``lengthscales`` (E, D), ``signal_var`` (E,), ``noise_var`` (E,),
    ``predict`` and the pair :meth:`to_arrays` / :meth:`from_arrays`; saving and loading
    go through them.
    """

    #: Said by :meth:`_require_data` before the model is fitted.
    _NO_DATA = "the GP has no data yet: call fit(X, Y) first"
    #: What a file of this model is called in the error of :meth:`load`.
    _SAVED = "saved GP"

    X_: np.ndarray | None = None
    Y_: np.ndarray | None = None

    @property
    def weight_inputs_(self) -> np.ndarray:
        """(n_w, D) the inputs the weights ``beta_`` and ``Kinv_`` sit on: the training inputs
        of a full GP, the pseudo-inputs of a sparse one (what moment matching sums over)."""
        raise NotImplementedError

    @property
    def n_inputs(self) -> int:
        """D, the input dimension."""
        self._require_data()
        return self.X_.shape[1]

    @property
    def n_outputs(self) -> int:
        """E, the number of outputs (independent GPs)."""
        self._require_data()
        return self.Y_.shape[1]

    def _require_data(self) -> None:
        if self.X_ is None:
            raise ValueError(self._NO_DATA)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays that describe the fitted model (what :meth:`save` writes)."""
        raise NotImplementedError

    @classmethod
    def from_arrays(cls, f: dict[str, np.ndarray]) -> GPModel:
        """The model :meth:`to_arrays` described."""
        raise NotImplementedError

    def save(self, path: str | Path) -> None:
        """Write the model's :meth:`to_arrays` to an ``.npz`` file (no pickle; atomic, through
        :mod:`pegtutor.storage`)."""
        write_npz(path, **self.to_arrays())

    @classmethod
    def load(cls, path: str | Path) -> GPModel:
        """Read a model written by :meth:`save` (a damaged file raises
        :class:`pegtutor.storage.DamagedFileError`, naming it)."""
        f = read_npz(path)
        try:
            return cls.from_arrays(f)
        except (KeyError, ValueError) as err:
            raise DamagedFileError(path, f"not a {cls._SAVED} ({err})") from None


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
            self._lengthscales = _positive("lengthscales", ell0, (E, D))
        if self._signal_var is None or self._signal_var.shape != (E,):
            self._signal_var = _positive("signal_var", sf0, (E,))
        if self._noise_var is None or self._noise_var.shape != (E,):
            self._noise_var = _positive("noise_var", sn0, (E,))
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
        """Bounds on the optimiser's variables (log l, log alpha^2, log(alpha^2/sigma^2)).

        For output a, relative to the data: l_d in [1e-3, max_lengthscale] x std(x_d);
        alpha^2 in [1e-6, 1e6] x mean(y^2); the ratio alpha^2 / sigma^2 in
        [1e-2, max_snr^2].  So the noise cannot collapse to zero relative to the signal, and
        length scales can neither run off to infinity nor shrink far below the spread of
        the data.  (The noise variance is optimised through the ratio so that the
        signal-to-noise bound is a box constraint.)
        """
        s = self._input_scale()
        v = self._target_scale()[a]
        b = [(np.log(1e-3 * sd), np.log(self.max_lengthscale * sd)) for sd in s]
        b.append((np.log(1e-6 * v), np.log(1e6 * v)))
        b.append((np.log(1e-2), 2.0 * np.log(self.max_snr)))
        return b

    @property
    def lengthscales(self) -> np.ndarray:
        """(E, D) length scales l_{a,d} (Lambda_a = diag(l_a^2))."""
        self._require_data()
        return self._lengthscales

    @lengthscales.setter
    def lengthscales(self, value: np.ndarray) -> None:
        self._require_data()
        self._lengthscales = _positive("lengthscales", value, (self.n_outputs, self.n_inputs))
        self._cache = {}

    @property
    def signal_var(self) -> np.ndarray:
        """(E,) signal variances sigma_f,e^2."""
        self._require_data()
        return self._signal_var

    @signal_var.setter
    def signal_var(self, value: np.ndarray) -> None:
        self._require_data()
        self._signal_var = _positive("signal_var", value, (self.n_outputs,))
        self._cache = {}

    @property
    def noise_var(self) -> np.ndarray:
        """(E,) noise variances sigma_a^2."""
        self._require_data()
        return self._noise_var

    @noise_var.setter
    def noise_var(self, value: np.ndarray) -> None:
        self._require_data()
        self._noise_var = _positive("noise_var", value, (self.n_outputs,))
        self._cache = {}

    # ------------------------------------------------------------- cached factors
    def _factors(self) -> dict[str, np.ndarray]:
        # the cached factors come back without the thread-pool switch (it costs ~0.5 ms, paid
        # three times per step of long-term prediction otherwise)
        return self._cache if "L" in self._cache else self._compute_factors()

    @_one_blas_thread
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
            Kinv = np.stack([_inverse_from_cholesky(La) for La in cache["L"]])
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
            - 0.5 * n * _LOG_2PI
        )
        return lml if per_output else float(lml.sum())

    @_one_blas_thread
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
            bounds = self._bounds(a)
            lo, hi = np.array(bounds).T
            # variables: log l (D), log alpha^2, log r with r = alpha^2 / sigma^2
            theta0 = np.concatenate([np.log(ell[a]), [np.log(sf[a]), np.log(100.0)]])
            if last is not None:
                l_ell, l_sf, l_sn = last
                theta0 = np.r_[np.log(l_ell[a]), np.log(l_sf[a]), np.log(l_sf[a] / l_sn[a])]
            box_lo = np.maximum(np.r_[np.log(0.3 * ell[a]), np.log(0.1 * sf[a]), np.log(10.0)], lo)
            box_hi = np.minimum(np.r_[np.log(100 * ell[a]), np.log(10 * sf[a]), np.log(1e4)], hi)
            shapes = [  # a smooth and a wiggly explanation of the data, then random ones
                np.concatenate([np.log(f * ell[a]), [np.log(sf[a]), np.log(100.0)]])
                for f in (30.0, 0.3)
            ]
            randoms = [rng.uniform(box_lo, box_hi) for _ in range(self.n_restarts)]
            starts = [np.clip(theta0, lo, hi), *(np.clip(t, lo, hi) for t in shapes), *randoms]
            starts = starts[: self.n_restarts + 1]
            best_theta, best_value = starts[0], np.inf
            y = self.Y_[:, a]

            def objective(theta: np.ndarray, y: np.ndarray = y) -> tuple[float, np.ndarray]:
                # overflow or jitter at a trial point of the search is not reported: the
                # fitted model's own factorisation (cholesky_with_jitter) warns if it needs it
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    try:
                        value, g = log_evidence(
                            self.X_,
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
                    options={"maxiter": self.max_iter, "ftol": 1e-13, "gtol": 1e-9},
                )
                if res.fun < best_value:
                    best_theta, best_value = res.x, res.fun
            ell[a] = np.exp(best_theta[:D])
            sf[a] = np.exp(best_theta[D])
            sn[a] = np.exp(best_theta[D] - best_theta[D + 1])
        self._lengthscales = _positive("lengthscales", ell, (E, D))
        self._signal_var = _positive("signal_var", sf, (E,))
        self._noise_var = _positive("noise_var", sn, (E,))
        self._cache = {}
        return self

    # ------------------------------------------------------------- prediction
    @_one_blas_thread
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
        return _sample_gaussian(mean, cov, n_samples, seed)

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


# --------------------------------------------------------------------------- sampling
def _sample_gaussian(
    mean: np.ndarray, cov: np.ndarray, n_samples: int, seed: int | None
) -> np.ndarray:
    n_samples = check.integer("n_samples", n_samples, minimum=1)
    rng = np.random.default_rng(check.seed("seed", seed))
    m = mean.size
    cov = 0.5 * (cov + cov.T)
    jitter = 1e-10 * max(float(np.mean(np.diag(cov))), 1e-300)
    # eigen-decomposition tolerates the tiny negative eigenvalues of a near-singular covariance
    w, V = np.linalg.eigh(cov + jitter * np.eye(m))
    root = V * np.sqrt(np.maximum(w, 0.0))
    return mean + rng.standard_normal((n_samples, m)) @ root.T


def sample_prior(
    Xs: np.ndarray,
    lengthscales: np.ndarray,
    signal_var: float,
    n_samples: int = 1,
    seed: int | None = None,
) -> np.ndarray:
    """Draw functions from the zero-mean GP prior with an SE-ARD kernel at ``Xs``: (n_samples, m).

    Taught in ``06_gaussian_processes.ipynb``.
    """
    Xs = as_finite_2d("Xs", Xs)
    K = se_ard_kernel(Xs, Xs, lengthscales, signal_var)
    return _sample_gaussian(np.zeros(Xs.shape[0]), K, n_samples, seed)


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
