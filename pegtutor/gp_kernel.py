"""The maths a Gaussian process stands on: the SE-ARD kernel, Cholesky factors, the evidence.

The pieces of :mod:`pegtutor.gp` (and :mod:`pegtutor.sparse_gp`) that are functions of arrays,
in the order of the notebook:

* :func:`se_ard_kernel` -- the kernel k(x, x') = sigma_f^2 exp(-1/2 (x-x')^T Lambda^-1 (x-x')),
  Lambda = diag(l^2) (Eq 3-8), and :func:`sample_prior`, functions drawn from the prior;
* :func:`cholesky_with_jitter` -- the factor every solve and log-determinant goes through;
  when it fails, jitter is added to the diagonal with a :class:`JitterWarning`;
* :func:`log_evidence` -- the log marginal likelihood of one output and its gradient with
  respect to the log-hyperparameters (what :meth:`GaussianProcess.fit
  <pegtutor.gp.GaussianProcess.fit>` maximises);
* :func:`as_finite_2d`, :func:`as_positive` -- the checks both GPs make of their data and
  hyperparameters;
* :func:`single_threaded_blas` -- BLAS on one thread (the matrices are too small to gain from
  more).

:func:`inverse_from_cholesky`, :func:`sample_gaussian` and :func:`one_blas_thread` are the
internal, unchecked helpers the models use.  Everything public here is re-exported by
:mod:`pegtutor.gp`.

Taught in ``06_gaussian_processes.ipynb``.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Callable

import numpy as np
from scipy.linalg import cho_solve, lapack

from pegtutor import validation as check

__all__ = [
    "LOG_2PI",
    "JitterWarning",
    "as_finite_2d",
    "as_positive",
    "cholesky_with_jitter",
    "inverse_from_cholesky",
    "log_evidence",
    "one_blas_thread",
    "sample_gaussian",
    "sample_prior",
    "se_ard_kernel",
    "single_threaded_blas",
]


LOG_2PI = float(np.log(2.0 * np.pi))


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


def one_blas_thread(fn: Callable) -> Callable:
    """``fn`` wrapped so that each call runs inside :func:`single_threaded_blas`."""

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


def inverse_from_cholesky(L: np.ndarray) -> np.ndarray:
    """(L L^T)^-1 from the lower Cholesky factor L (LAPACK potri), symmetric."""
    inv, info = lapack.dpotri(L, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potri failed with info={info}")
    inv = np.tril(inv)
    return inv + np.tril(inv, -1).T


# --------------------------------------------------------------------------- the evidence
@one_blas_thread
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
    lml = -0.5 * y @ beta - np.log(np.diag(L)).sum() - 0.5 * n * LOG_2PI
    if not grad:
        return float(lml)
    Kinv = inverse_from_cholesky(L)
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


def as_positive(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` broadcast to ``shape`` as a read-only array of finite, strictly positive
    floats (a hyperparameter of either GP), or a ValueError naming ``name``."""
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


# --------------------------------------------------------------------------- sampling
def sample_gaussian(
    mean: np.ndarray, cov: np.ndarray, n_samples: int, seed: int | None
) -> np.ndarray:
    """``n_samples`` draws (n_samples, m) from N(``mean`` (m,), ``cov`` (m, m)), seeded by
    ``seed``: through the eigen-decomposition of the symmetrised ``cov`` plus a relative jitter
    of 1e-10, which tolerates a near-singular covariance (a posterior's, say)."""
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
    return sample_gaussian(np.zeros(Xs.shape[0]), K, n_samples, seed)
