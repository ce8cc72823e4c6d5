"""Exact moments of a GP prediction at a Gaussian input (Eq 3-12, 3-16, 3-17).

If the input of a GP is uncertain, x ~ N(m, S), the prediction y = f(x) + eps has the
distribution of Eq 3-12, an integral over x that has no closed form (it is generally not
Gaussian).  Its first two moments, though, *are* closed-form for the SE-ARD kernel, and
moment matching replaces p(y) by the Gaussian with exactly those moments.  PILCO chains
these Gaussians to predict a whole trajectory.

For the E independent GPs of :class:`pegtutor.gp.GaussianProcess`, with the symbols of
``notebooks/notation.md`` (the input x ~ N(mu~, Sigma~) is ``m``, ``S`` in code; inputs X (n, D);
weights beta_e = (K_e + sigma_n,e^2 I)^-1 y_e; Lambda_e = diag(l_e^2);
varsigma_i = x_i - mu~, ``nu`` in code)::

    * mean (Eq 3-16):  mu_e = beta_e^T q_e,
      q_ei = sigma_f,e^2 |Sigma~ Lambda_e^-1 + I|^-1/2
             exp(-1/2 varsigma_i^T (Sigma~ + Lambda_e)^-1 varsigma_i);
    * covariance (Eq 3-17, for every pair of outputs e, e'):
      Sigma_ee' = beta_e^T Omega^ee' beta_e' - mu_e mu_e'
                  + delta_ee' (sigma_f,e^2 - tr((K_e + sigma_n,e^2 I)^-1 Omega^ee)
                               + sigma_n,e^2 [noise]),
      Omega^ee'_ij = k_e(x_i, mu~) k_e'(x_j, mu~) |Gamma|^-1/2
                     exp(1/2 zeta_ij^T Gamma^-1 Sigma~ zeta_ij),
      Gamma = Sigma~ (Lambda_e^-1 + Lambda_e'^-1) + I,
      zeta_ij = Lambda_e^-1 varsigma_i + Lambda_e'^-1 varsigma_j;
    * input-output covariance:
      Cov[x, y_e] = Sigma~ (Sigma~ + Lambda_e)^-1 sum_i beta_ei q_ei varsigma_i.

(The source writes alpha^2 for sigma_f^2, Q_ij for Omega_ij and z_ij for zeta_ij.)

Corrections to the source (see the notebook): in Q_ij (Omega_ij) the exponent holds Gamma^-1
(the source drops the inverse); with E > 1 the covariance is a full E x E matrix whose
off-diagonal entries mix the two outputs' length scales, and only the diagonal carries the
trace term and the noise; and the input-output covariance is computed exactly, for any
input Gaussian.  The source's Eq 3-15, Cov[x, u] Sigma_u^-1 Cov[u, Delta], is not a
special case of it: for a linear policy u = A x + b it is a rank-limited projection of the
exact Cov[x, Delta] onto the directions the command sees, exact only if Delta depends on x
through u alone (see :mod:`pegtutor.pilco`, which uses the exact one).

Derivatives (``grad=True``) with respect to m and S are analytic.  **Convention for the
derivatives with respect to S**: every ``d*_dS`` array is symmetric in its last two axes,
and for any *symmetric* perturbation dS the change of the quantity F is
dF = sum_ij dF/dS[..., i, j] dS_ij (so an off-diagonal pair S_ij = S_ji moved together by
epsilon changes F by 2 epsilon dF/dS[..., i, j]).  This is the convention the chain rule of
PILCO's long-term prediction needs.

The E (E + 1) / 2 output pairs of the covariance are independent.  They are computed in
batches, each a few stacked (k, n, n) numpy calls; for a GP of at least ``THREADS_FROM_N``
points each thread takes a batch (:func:`pegtutor.parallel.thread_map`), with the same
numbers, bit for bit, as one batch of all of them.

Two paths compute it: the NumPy code below, the one ``07_moment_matching.ipynb`` reads and the
default, and compiled loops, :mod:`pegtutor.mm_kernels` (numba: the steps before and after
the pair sums as loops too, no n x n array stored, half of a diagonal pair's matrix
computed), chosen with the environment variable ``PEGTUTOR_KERNELS=compiled`` (with the
policies', angles', costs' and chain rule's kernels, :func:`pegtutor.numerics.compiled_kernels`).
They agree to rounding (``tests/test_mm_kernels.py``), not bit for bit, so the compiled path
stays opt-in until the course's seed tables are measured on it.

The check against Monte Carlo draws (sample moments, z-scores) is in
:mod:`pegtutor.mm_monte_carlo`, re-exported here.

Taught in ``07_moment_matching.ipynb``.
"""

from __future__ import annotations

import functools
import threading
import warnings
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

from pegtutor.gp import GaussianProcess, GPModel, single_threaded_blas
from pegtutor.mm_monte_carlo import monte_carlo_moments, plot_z_scores, z_scores
from pegtutor.parallel import current_threads, thread_map
from pegtutor.validation import SYMMETRY_TOL, gaussian, integer

__all__ = [
    "SYMMETRY_TOL",
    "VARIANCE_TOL",
    "MomentMatch",
    "NegativeVarianceWarning",
    "moment_match",
    "monte_carlo_moments",
    "plot_figure_3_2",
    "plot_z_scores",
    "sample_outputs",
    "time_moment_match",
    "validate_gaussian",
    "z_scores",
]


@dataclass(frozen=True)
class MomentMatch:
    """Moments of y = f(x) + eps for x ~ N(m, S), and (optionally) their derivatives.

    Attributes
    ----------
    mean
        (E,) E[y].
    cov
        (E, E) Cov[y] (Cov[f] if computed with ``noise=False``).
    cross_cov
        (D, E) Cov[x, y].
    dmean_dm, dmean_dS
        (E, D) and (E, D, D).
    dcov_dm, dcov_dS
        (E, E, D) and (E, E, D, D).
    dcross_dm, dcross_dS
        (D, E, D) and (D, E, D, D).
    gain, dgain_dm, dgain_dS
        (D, E) ``K = S^-1 Cov[x, y]`` (column a is ``(S + Lambda_a)^-1 sum_i beta_ai q_ai nu_i``,
        the transposed ``dmean_dm``), and its derivatives (D, E, D) and (D, E, D, D) when
        asked for (see :func:`pegtutor.angles.gp_gain`, which uses them).

    The derivatives are None unless requested; those with respect to S follow the
    symmetric convention of the module docstring.
    """

    mean: np.ndarray
    cov: np.ndarray
    cross_cov: np.ndarray
    dmean_dm: np.ndarray | None = None
    dmean_dS: np.ndarray | None = None
    dcov_dm: np.ndarray | None = None
    dcov_dS: np.ndarray | None = None
    dcross_dm: np.ndarray | None = None
    dcross_dS: np.ndarray | None = None
    gain: np.ndarray | None = None
    dgain_dm: np.ndarray | None = None
    dgain_dS: np.ndarray | None = None


#: How far below zero rounding may leave a moment-matched latent variance, relative to the
#: output's signal variance alpha_a^2 (see "Precision" in :func:`moment_match`: about 1e-6 at
#: alpha / sigma = 500 and n = 240).  Within it the variance is lifted to zero with a
#: :class:`NegativeVarianceWarning`; beyond it :func:`moment_match` raises.
VARIANCE_TOL = 1e-6


class NegativeVarianceWarning(RuntimeWarning):
    """Rounding left a moment-matched variance below zero; it was lifted to zero."""


def _check_variances(gp, mm: MomentMatch, noise: bool) -> MomentMatch:
    """``mm`` if every latent variance ``cov_aa - sigma_a^2 [noise]`` is >= 0; lifted to 0 with
    a warning if it is negative within ``VARIANCE_TOL``; ``ValueError`` if further below."""
    noise_var = np.asarray(gp.noise_var, dtype=float) if noise else 0.0
    latent = np.diag(mm.cov) - noise_var
    if np.all(latent >= 0):
        return mm
    sf = np.asarray(gp.signal_var, dtype=float)
    snr = np.sqrt(sf / np.asarray(gp.noise_var, dtype=float))
    bad = ~np.isfinite(latent) | (latent < -VARIANCE_TOL * sf)
    if np.any(bad):
        a = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"gp: moment matching gives output {a} the variance {mm.cov[a, a]:.3g}, negative "
            f"beyond rounding (-{VARIANCE_TOL:g} alpha^2 = {-VARIANCE_TOL * sf[a]:.3g}): its "
            f"signal-to-noise ratio alpha / sigma = {snr[a]:.3g} leaves K + sigma^2 I too "
            "ill-conditioned for these moments; fit the GP with a bound on the ratio "
            "(GaussianProcess(max_snr=...), 500 by default) or give it a larger noise_var"
        )
    low = latent < 0
    cov = mm.cov.copy()
    cov[low, low] -= latent[low]
    warnings.warn(
        f"rounding left the moment-matched variance of output(s) {np.flatnonzero(low).tolist()} "
        f"below zero (latent {latent[low].min():.3g}, within -{VARIANCE_TOL:g} alpha^2; "
        f"signal-to-noise ratio alpha / sigma up to {snr[low].max():.3g}); lifted to zero",
        NegativeVarianceWarning,
        stacklevel=3,
    )
    return replace(mm, cov=cov)


def validate_gaussian(m: np.ndarray, S: np.ndarray, D: int) -> tuple[np.ndarray, np.ndarray]:
    """Check that (m, S) describe a D-dimensional Gaussian; return them as float arrays.

    m must have shape (D,), S shape (D, D); both finite; S symmetric and positive
    semi-definite within ``SYMMETRY_TOL`` (relative to its largest entry).  The returned S
    is exactly symmetric.  Raises ``ValueError`` otherwise.  (The shared check
    :func:`pegtutor.validation.gaussian`, under its historical name.)
    """
    return gaussian(m, S, D)


def moment_match(
    gp: GaussianProcess,
    m: np.ndarray,
    S: np.ndarray,
    noise: bool = True,
    grad: bool = False,
) -> MomentMatch:
    """Exact mean, covariance and input-output covariance of a GP at x ~ N(m, S).

    Parameters
    ----------
    gp
        A :class:`~pegtutor.gp.GaussianProcess` with data (fitted or with hyperparameters
        set); D inputs, E outputs.  Or a :class:`~pegtutor.sparse_gp.SparseGP` (FITC): the
        same formulas with its pseudo-inputs, weights ``beta_`` and ``Kinv_``.
    m
        (D,) input mean.
    S
        (D, D) input covariance, symmetric positive semi-definite (within
        ``SYMMETRY_TOL``; S = 0 gives back ``gp.predict``).
    noise
        True: moments of the noisy y = f(x) + eps (each output's noise variance is added
        to the diagonal of ``cov``); False: of the latent f (as the original PILCO ``gp0``).
    grad
        Also return the derivatives with respect to m and S (see :class:`MomentMatch` and
        the module docstring for the convention on S).

    Returns
    -------
    MomentMatch
        ``.mean`` (E,), ``.cov`` (E, E), ``.cross_cov`` (D, E) = Cov[x, y].

    Notes
    -----
    Implements Eq 3-16 and the corrected Eq 3-17.  The D x D algebra of all E (E + 1) / 2
    output pairs is batched; each pair's n x n matrix Q^ab is one matrix product of
    (n, D + 2) factors and one exp, and the derivatives need only products of Q with
    (n, D + 1) matrices, never A = W o Q itself.  Cost O(E^2 n^2 D).

    Precision: the diagonal of ``cov`` is a difference of terms as large as alpha_a^2 and
    uses (K_a + sigma_a^2 I)^-1, so its relative rounding error grows with the condition
    number of K_a + sigma_a^2 I, i.e. with the signal-to-noise ratio.  At the fit's limit
    alpha / sigma = 500 and n = 240 (the arm model of notebook 07) it is about 1e-6.  A
    latent variance below zero is therefore checked: down to ``-VARIANCE_TOL`` alpha_a^2 it is
    rounding and is lifted to zero with a :class:`NegativeVarianceWarning`; further below
    (a hand-set ratio of 1e7 gave -1e10 where Monte Carlo gives 0.009) the moments mean
    nothing and ``ValueError`` names the ratio.

    Taught in ``07_moment_matching.ipynb``.
    """
    if not isinstance(gp, GPModel):
        raise TypeError(
            f"gp must be a pegtutor.gp.GaussianProcess or a pegtutor.sparse_gp.SparseGP; "
            f"got {type(gp).__name__}"
        )
    gp._require_data()
    # a sparse GP's weights sit on its pseudo-inputs (same formulas, module pegtutor.sparse_gp)
    X = gp.weight_inputs_
    m, S = validate_gaussian(m, S, X.shape[1])
    with single_threaded_blas():
        mm = moment_match_unchecked(gp, X, m, S, noise, grad)
    return _check_variances(gp, mm, noise)


# A pair of outputs costs an n x n exp and a few n x n products; from this n on the pairs are
# shared among threads (below it the hand-over costs more than it saves: on 2 cores 0.85x at
# n = 80, 1.06x at 100, 2.0x at 400; tests/benchmarks/bench_threads.py).  The numbers do not
# depend on the number of threads.
THREADS_FROM_N = 100
_LOCAL = threading.local()


@functools.cache
def _pairs(E: int) -> tuple[np.ndarray, np.ndarray]:
    """The output pairs a <= b, ``np.triu_indices(E)`` (read-only, made once per E)."""
    ia, ib = np.triu_indices(E)
    ia.flags.writeable = ib.flags.writeable = False
    return ia, ib


KEEP_WORK_ARRAYS_UP_TO = 1_000_000  # entries: 16 MB a thread at most stays allocated


def _work_arrays(k: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Two (k, n, n) arrays of this thread's own, kept from call to call up to
    ``KEEP_WORK_ARRAYS_UP_TO`` entries each (a fresh array of a megabyte costs as much in page
    faults as the products that fill it); larger ones are made afresh and let go."""
    arrays = getattr(_LOCAL, "arrays", None)
    if arrays is None or arrays[0].shape != (k, n, n):
        arrays = (np.empty((k, n, n)), np.empty((k, n, n)))
        _LOCAL.arrays = arrays if k * n * n <= KEEP_WORK_ARRAYS_UP_TO else None
    return arrays


def _pair_derivative_sums(ps, r, c, ZaAZb, za, zb, sum_A, Az, Mzz) -> None:
    """sum(A), sum_ij A_ij z_ij and sum_ij A_ij z_ij z_ij^T of the pairs ``ps`` (into their
    rows of ``sum_A``, ``Az``, ``Mzz``) from A's row sums ``r``, column sums ``c`` and
    ``ZaAZb`` = Za^T A Zb, with z_ij = za_i + zb_j."""
    sum_A[ps] = r.sum(1)
    zaT, zbT = za.transpose(0, 2, 1), zb.transpose(0, 2, 1)
    Az[ps] = (zaT @ r[:, :, None])[:, :, 0] + (zbT @ c[:, :, None])[:, :, 0]
    Mzz[ps] = (
        (zaT * r[:, None, :]) @ za + (zbT * c[:, None, :]) @ zb + ZaAZb + ZaAZb.transpose(0, 2, 1)
    )


def compiled_default() -> bool:
    """Whether moment matching takes the compiled path (:mod:`pegtutor.mm_kernels`):
    :func:`pegtutor.numerics.compiled_kernels` (``PEGTUTOR_KERNELS=compiled``).  The NumPy path
    below, the one the course reads, is the default: the compiled sums agree with it to
    rounding, not bit for bit, and the course's stored seed tables were measured on it."""
    from pegtutor.numerics import compiled_kernels

    return compiled_kernels()


def moment_match_unchecked(
    gp: GaussianProcess,
    X: np.ndarray,
    m: np.ndarray,
    S: np.ndarray,
    noise: bool,
    grad: bool,
    gain: bool = False,
    cross: bool = True,
    compiled: bool | None = None,
) -> MomentMatch:
    """The computation of :func:`moment_match` on checked arguments (``X`` the GP's inputs,
    or a sparse GP's pseudo-inputs).  ``gain`` with ``grad``: also the derivatives of the
    gain ``K`` (they share every intermediate with those of the cross-covariance); ``cross``
    False: not those of the cross-covariance (``dcross_*`` None: long-term prediction with
    angles carries the gain's instead, :func:`pegtutor.pilco.propagate`).  ``compiled``: the
    output pairs' n x n sums by :mod:`pegtutor.mm_kernels` (True) or by NumPy (False); None:
    :func:`compiled_default`."""
    if compiled is None:
        compiled = compiled_default()
    if compiled:  # the same computation by compiled loops (pegtutor.mm_kernels)
        from pegtutor import mm_kernels

        t = current_threads() if X.shape[0] >= THREADS_FROM_N else 1
        return MomentMatch(**mm_kernels.moment_match(gp, X, m, S, noise, grad, gain, cross, t))
    n, D = X.shape
    beta = gp.beta_  # (E, n)
    E = beta.shape[0]
    ell2 = gp.lengthscales**2  # (E, D)
    sf = gp.signal_var  # (E,)
    eye = np.eye(D)
    nu = X - m  # (n, D)

    # ---- mean and input-output covariance (Eq 3-16) -----------------------------------
    P = np.linalg.inv(S[None] + ell2[:, None, :] * eye)  # (E, D, D) = (S + Lambda_a)^-1
    P = 0.5 * (P + P.transpose(0, 2, 1))
    logdet_B = -np.linalg.slogdet(P)[1] - np.log(ell2).sum(1)  # log|S Lambda^-1 + I|
    nuP = nu[None] @ P  # (E, n, D) rows (S + Lambda_a)^-1 nu_i
    q = (sf * np.exp(-0.5 * logdet_B))[:, None] * np.exp(-0.5 * np.sum(nuP * nu, -1))
    w = beta * q  # (E, n)
    mean = w.sum(1)
    g = w @ nu  # (E, D) = sum_i w_ai nu_i
    Pg = np.einsum("ekl,el->ek", P, g)  # (E, D) = d mean / d m
    cross_cov = S @ Pg.T  # (D, E)

    # ---- covariance (Eq 3-17), output pairs a <= b ------------------------------------
    ia, ib = _pairs(E)
    diag = ia == ib
    Lab = 1.0 / ell2[ia] + 1.0 / ell2[ib]  # (pairs, D) diagonal of Lambda_a^-1 + Lambda_b^-1
    R = S[None] * Lab[:, None, :] + eye  # S (Lambda_a^-1 + Lambda_b^-1) + I
    Rinv = np.linalg.inv(R)
    T = Rinv @ S  # R^-1 S, symmetric
    T = 0.5 * (T + T.transpose(0, 2, 1))
    logdet_R = np.linalg.slogdet(R)[1]
    Z = nu[None] / ell2[:, None, :]  # (E, n, D) rows Lambda_a^-1 nu_i
    logk = np.log(sf)[:, None] - 0.5 * np.sum(Z * nu, -1)  # (E, n) log k_a(x_i, m)
    Za, Zb = Z[ia], Z[ib]
    ZaT = Za @ T
    row = logk[ia] + 0.5 * np.sum(ZaT * Za, -1) - 0.5 * logdet_R[:, None]
    col = logk[ib] + 0.5 * np.sum((Zb @ T) * Zb, -1)
    # log Q_ij = row_i + col_j + (T a_i)^T b_j: one matrix product of augmented factors
    ones = np.ones((len(ia), n, 1))
    left = np.concatenate([ZaT, row[:, :, None], ones], axis=2)  # (pairs, n, D + 2)
    right = np.concatenate([Zb, ones, col[:, :, None]], axis=2)
    Kinv = gp.Kinv_
    if grad:
        beta_Z = np.concatenate([beta[:, :, None], beta[:, :, None] * Z], axis=2)  # (E, n, D+1)
        Az = np.empty((len(ia), D))  # sum_ij A_ij z_ij
        Mzz = np.empty((len(ia), D, D))  # sum_ij A_ij z_ij z_ij^T
    sum_A = np.empty(len(ia))  # sum_ij W_ij Q_ij, W = beta_a beta_b^T - delta_ab Kinv_a

    def pairs(ps: np.ndarray) -> None:  # the sums of the output pairs ps, into their rows
        a, b = ia[ps], ib[ps]
        Q, H = _work_arrays(len(a), n)  # (k, n, n) each
        np.matmul(left[ps], right[ps].transpose(0, 2, 1), out=Q)
        np.exp(Q, out=Q)
        own = np.flatnonzero(diag[ps])  # pairs (a, a): W has the -Kinv_a term
        if not grad:
            Qb = (Q @ beta[b][:, :, None])[:, :, 0]
            for k, u in enumerate(a):
                sum_A[ps[k]] = beta[u] @ Qb[k]
            for k in own:
                sum_A[ps[k]] -= np.vdot(Kinv[a[k]], Q[k])
            return
        # A = W o Q is never formed: its row/column sums and A Z_b come from Q and beta.
        QbZ = Q @ beta_Z[b]  # (k, n, D + 1): Q beta_b and Q (beta_b o Z_b)
        r = beta[a] * QbZ[:, :, 0]  # A 1
        c = beta[b] * (beta[a][:, None, :] @ Q)[:, 0]  # A^T 1
        za, zb = Za[ps], Zb[ps]  # (k, n, D)
        ZaAZb = (beta[a][:, :, None] * za).transpose(0, 2, 1) @ QbZ[:, :, 1:]
        for k in own:
            np.multiply(Kinv[a[k]], Q[k], out=H[k])  # symmetric
            h = H[k].sum(1)
            r[k] -= h
            c[k] -= h
            ZaAZb[k] -= za[k].T @ (H[k] @ za[k])
        _pair_derivative_sums(ps, r, c, ZaAZb, za, zb, sum_A, Az, Mzz)

    # the pairs are independent: each thread takes a batch of them (every t-th), or one batch
    # takes all when they are too small to share (pegtutor.parallel.thread_map)
    t = min(current_threads(), len(ia)) if n >= THREADS_FROM_N else 1
    thread_map(pairs, [np.arange(k, len(ia), t) for k in range(t)])
    second = sum_A.copy()  # E[f_a f_b] + delta_ab E[var_a]
    second[diag] += sf
    cov = np.empty((E, E))
    cov[ia, ib] = second
    cov[ib, ia] = second
    cov -= np.outer(mean, mean)
    if noise:
        cov[np.diag_indices(E)] += gp.noise_var
    if not grad:
        return MomentMatch(mean=mean, cov=cov, cross_cov=cross_cov, gain=Pg.T)

    # ---- derivatives -------------------------------------------------------------------
    def sym(F: np.ndarray) -> np.ndarray:
        return 0.5 * (F + np.swapaxes(F, -1, -2))

    # mean: d mu/dm = P g;  d mu/dS = 1/2 (P G P - mu P),  G = sum_i w_i nu_i nu_i^T
    G = (nu.T[None] * w[:, None, :]) @ nu  # (E, D, D)
    dmean_dm = Pg
    dmean_dS = 0.5 * (P @ G @ P - mean[:, None, None] * P)

    # cross-covariance C_a = S P_a g_a
    outer = (nuP[:, :, :, None] * nuP[:, :, None, :]).reshape(E, n, D * D)
    third = 0.5 * ((nuP * w[:, :, None]).transpose(0, 2, 1) @ outer)  # 1/2 sum_i w_i (P nu_i)^3
    dcross_dm = dcross_dS = None
    if cross:
        SP = S[None] @ P  # (E, D, D)
        dcross_dm = (SP @ (G @ P - mean[:, None, None] * eye)).transpose(1, 0, 2)  # (D, E, D)
        LP = ell2[:, :, None] * P  # Lambda_a P_a
        term1 = 0.5 * (
            LP[:, :, :, None] * Pg[:, None, None, :] + LP[:, :, None, :] * Pg[:, None, :, None]
        )
        term2 = (S @ third).reshape(E, D, D, D)
        term3 = -0.5 * cross_cov.T[:, :, None, None] * P[:, None, :, :]
        dcross_dS = sym((term1 + term2 + term3).transpose(1, 0, 2, 3))  # (D, E, D, D)

    # covariance: d E_ab/dm = R^-T sum_ij A_ij z_ij;
    # d E_ab/dS = 1/2 R^-T (sum_ij A_ij z_ij z_ij^T) R^-1 - 1/2 sum(A) Lab R^-1
    dE_dm = np.einsum("pkl,pk->pl", Rinv, Az)  # R^-T Az
    dE_dS = 0.5 * Rinv.transpose(0, 2, 1) @ Mzz @ Rinv
    dE_dS -= 0.5 * sum_A[:, None, None] * (Lab[:, :, None] * Rinv)
    dcov_dm = np.empty((E, E, D))
    dcov_dS = np.empty((E, E, D, D))
    dcov_dm[ia, ib] = dE_dm
    dcov_dm[ib, ia] = dE_dm
    dcov_dS[ia, ib] = dE_dS
    dcov_dS[ib, ia] = dE_dS
    # minus d(mu_a mu_b)
    dcov_dm -= mean[:, None, None] * dmean_dm[None] + mean[None, :, None] * dmean_dm[:, None]
    dcov_dS -= (
        mean[:, None, None, None] * dmean_dS[None] + mean[None, :, None, None] * dmean_dS[:, None]
    )

    dgain_dm = dgain_dS = None
    if gain:  # K_a = P_a g_a: dK/dm = P G P - mu P; dK/dS = the three terms of gp_gain
        dgain_dm = (2.0 * dmean_dS).transpose(1, 0, 2)
        PPg = P[:, :, :, None] * Pg[:, None, None, :]
        dgain_dS = (
            -0.5 * (PPg + PPg.transpose(0, 1, 3, 2))
            + third.reshape(E, D, D, D)
            - 0.5 * Pg[:, :, None, None] * P[:, None, :, :]
        ).transpose(1, 0, 2, 3)
    return MomentMatch(
        mean=mean,
        cov=cov,
        cross_cov=cross_cov,
        gain=Pg.T,
        dgain_dm=dgain_dm,
        dgain_dS=dgain_dS,
        dmean_dm=dmean_dm,
        dmean_dS=sym(dmean_dS),
        dcov_dm=dcov_dm,
        dcov_dS=sym(dcov_dS),
        dcross_dm=dcross_dm,
        dcross_dS=dcross_dS,
    )


def time_moment_match(
    gp: GaussianProcess, m: np.ndarray, S: np.ndarray, repeats: int = 30, **kwargs
) -> float:
    """How long one :func:`moment_match` call takes, in seconds: the median of warm calls.

    One call is made first and not counted (it pays one-off costs: imports, caches, memory
    for the arrays), then ``repeats`` calls are timed one by one and the median is returned.
    ``kwargs`` go to :func:`moment_match` (e.g. ``grad=True``).  The one definition of the
    speed figure that ``07_moment_matching.ipynb`` prints and the ``gp-dynamics`` report gives.
    """
    import time

    if not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be a positive integer, got {repeats!r}")
    moment_match(gp, m, S, **kwargs)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        moment_match(gp, m, S, **kwargs)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


# --------------------------------------------------------------------------- pictures
def sample_outputs(
    gp: GaussianProcess, m: np.ndarray, S: np.ndarray, n_samples: int, seed: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Monte Carlo of Eq 3-12: x ~ N(m, S), then y | x ~ N(m_f(x), var_f(x) + sigma^2).

    Returns the inputs (n_samples, D) and outputs (n_samples, E).  The output draws are
    independent per output given x, as the E GPs are.  Taught in ``07_moment_matching.ipynb``.
    """
    m, S = validate_gaussian(m, S, gp.n_inputs)
    n_samples = integer("n_samples", n_samples, minimum=0)
    rng = np.random.default_rng(seed)
    w, V = np.linalg.eigh(S)
    x = m + rng.standard_normal((n_samples, m.size)) @ (V * np.sqrt(np.maximum(w, 0))).T
    mean, var = gp.predict(x, noise=True)
    return x, mean + np.sqrt(var) * rng.standard_normal(mean.shape)


def plot_figure_3_2(
    gp: GaussianProcess,
    m: float,
    s2: float,
    n_samples: int = 20000,
    seed: int | None = 0,
    xlim: tuple[float, float] | None = None,
    fig: Figure | None = None,
    moments: tuple[float, float] | None = None,
) -> Figure:
    """The source's Fig 3-2 for a GP with one input and one output.

    ``moments`` = ``(mean, variance)`` of the output, if given, is the Gaussian drawn over the
    histogram (a learner's own Eq 3-16 and 3-17, say); by default :func:`moment_match`'s.

    Bottom right: the input density N(m, s2).  Top right: the GP posterior (mean, 2-sd band
    of y) with the input's 2-sd range shaded.  Top left: the distribution of the output,
    p(Delta) of Eq 3-12, as a histogram of ``n_samples`` Monte Carlo draws, with the
    moment-matched Gaussian (exact mean and variance, Eq 3-16 and 3-17).  Bottom left: the
    numbers.  Returns the Figure.  Taught in ``07_moment_matching.ipynb``.
    """
    import matplotlib.pyplot as plt

    if gp.n_inputs != 1 or gp.n_outputs != 1:
        raise ValueError("plot_figure_3_2 needs a GP with one input and one output")
    if not (np.isfinite(s2) and s2 > 0):
        raise ValueError(f"the input variance must be positive; got {s2}")
    if fig is None:
        fig = plt.figure(figsize=(9, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 2.2), height_ratios=(2.2, 1))
    ax_out = fig.add_subplot(grid[0, 0])
    ax_gp = fig.add_subplot(grid[0, 1], sharey=ax_out)
    ax_in = fig.add_subplot(grid[1, 1], sharex=ax_gp)
    ax_txt = fig.add_subplot(grid[1, 0])

    sd = np.sqrt(s2)
    x_data = gp.X_[:, 0]
    if xlim is None:
        xlim = (min(x_data.min(), m - 3 * sd) - 0.3, max(x_data.max(), m + 3 * sd) + 0.3)
    xs = np.linspace(*xlim, 400)
    mean, var = gp.predict(xs[:, None])
    mu, band = mean[:, 0], 2 * np.sqrt(var[:, 0])
    ax_gp.fill_between(
        xs, mu - band, mu + band, color="#9ecae1", alpha=0.6, label="GP: mean ± 2 sd"
    )
    ax_gp.plot(xs, mu, color="#08519c", lw=2)
    ax_gp.plot(x_data, gp.Y_[:, 0], "o", color="#d95f02", ms=3, label="data")
    ax_gp.axvspan(m - 2 * sd, m + 2 * sd, color="#fdd0a2", alpha=0.5, label="input ± 2 sd")
    ax_gp.legend(loc="upper left", fontsize=8)
    ax_gp.set_title("GP model of f")
    plt.setp(ax_gp.get_yticklabels(), visible=False)

    dens = np.exp(-0.5 * (xs - m) ** 2 / s2) / np.sqrt(2 * np.pi * s2)
    ax_in.fill_between(xs, dens, color="#fdae6b", alpha=0.7)
    ax_in.set_xlabel("input x")
    ax_in.set_ylabel("p(x)")
    ax_in.set_xlim(*xlim)
    ax_in.set_title("input distribution N(m, s²)", fontsize=10)

    if moments is None:
        mm = moment_match(gp, [m], [[s2]])
        mu_y, var_y = float(mm.mean[0]), float(mm.cov[0, 0])
    else:
        mu_y, var_y = (float(v) for v in np.ravel(np.asarray(moments, dtype=float))[:2])
        if not (np.isfinite(mu_y) and np.isfinite(var_y) and var_y > 0):
            raise ValueError(
                f"moments must be a finite mean and a positive variance; got {moments}"
            )
    _, y = sample_outputs(gp, [m], [[s2]], n_samples, seed)
    y = y[:, 0]
    sd_y = np.sqrt(var_y)
    ax_out.hist(
        y, bins=80, density=True, orientation="horizontal", color="#bcbddc", label="Monte Carlo"
    )
    lim = (min(y.min(), (mu - band).min()), max(y.max(), (mu + band).max()))
    ys = np.linspace(*lim, 400)
    ax_out.plot(
        np.exp(-0.5 * (ys - mu_y) ** 2 / sd_y**2) / np.sqrt(2 * np.pi * sd_y**2),
        ys,
        color="#54278f",
        lw=2,
        label="moment matched",
    )
    ax_out.invert_xaxis()
    ax_out.set_ylim(*lim)
    ax_out.set_ylabel("output Δ")
    ax_out.set_xlabel("p(Δ)")
    ax_out.legend(loc="lower left", fontsize=8)
    ax_out.set_title("output distribution")

    ax_txt.axis("off")
    se = y.std() / np.sqrt(y.size)
    ax_txt.text(
        0.0,
        0.9,
        "moment matching (exact):\n"
        f"  mean {mu_y:+.4f}\n  var   {var_y:.4f}\n\n"
        f"Monte Carlo ({y.size} draws):\n"
        f"  mean {y.mean():+.4f} ± {se:.4f}\n  var   {y.var():.4f}",
        va="top",
        family="monospace",
        fontsize=9,
        transform=ax_txt.transAxes,
    )
    fig.tight_layout()
    return fig
