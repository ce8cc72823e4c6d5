"""Compiled kernels for a rollout step's trigonometric moments and expected costs (numba).

At every step of a PILCO rollout (40 steps, a few hundred rollouts per policy search) two small
computations run on arrays of a handful of entries, where NumPy's per-call overhead is most of
the time:

- the exact moments of ``z = (x, sin x_A, cos x_A)`` for ``x ~ N(m, S)``, with their
  derivatives with respect to ``m`` and ``S`` (:func:`pegtutor.angles.trig_moments`);
- the expected cost and its derivatives: a sum of bumps ``offset + sum_i a_i b_i(x)``,
  ``b_i(x) = exp(-1/2 (x - z_i)^T W_i (x - z_i))``, whose expectation is
  ``|I + S W_i|^{-1/2} exp(-1/2 nu_i^T W_i (I + S W_i)^{-1} nu_i)``, ``nu_i = m - z_i``
  (:class:`pegtutor.costs.SaturatingCost` with one or several widths,
  :class:`pegtutor.costs.ConstrainedCost`), and :class:`pegtutor.angles.TipCost`, one minus a
  bump on the augmented state ``z`` taken under the Gaussian with ``z``'s exact moments, its
  derivatives carried back to ``(m, S)`` by the chain rule.  With ``var`` also the variance,
  from the expectations of the products of two bumps
  (:func:`pegtutor.costs.expected_bump_product`).

Here each is one compiled call of explicit loops (float64 throughout; the tip cost's one call
includes its trigonometric moments) that returns plain arrays; small wrappers beside the NumPy
code (in :mod:`pegtutor.angles` and :mod:`pegtutor.costs`, so that this module imports nothing
of the package) build the course's :class:`pegtutor.angles.TrigMoments` and
:class:`pegtutor.costs.ExpectedCost` from them.  The matrices ``I + S W`` (a few rows; eigenvalues at least 1, since ``S`` and
``W`` are positive semi-definite) are factorised by Gaussian elimination with partial pivoting,
written out here, for the inverse, the solves and the log-determinant.

The oracle.  The NumPy code of :mod:`pegtutor.angles` and :mod:`pegtutor.costs` is the one the
course teaches (``08_pilco.ipynb``, ``11_swing_up.ipynb``) and the one stored outputs were
computed with; these kernels compute the same quantities in the same way, term by term, and
agree with it to rounding (sums are taken in another order; ``tests/test_step_kernels.py``
checks every output to 1e-12 relative, and the derivatives against finite differences), not
bit for bit.

The path is chosen where the NumPy code is entered: :func:`pegtutor.angles.trig_moments_unchecked`,
:meth:`pegtutor.angles.TipCost.expected_unchecked` and
:meth:`pegtutor.costs.SaturatingCost.expected_unchecked` (any ``_BumpSum`` cost) take this one
when their ``compiled`` argument is True, or, when it is None (the default, and what a rollout
passes), when :func:`pegtutor.numerics.compiled_kernels` says so (``PEGTUTOR_KERNELS=compiled``);
the NumPy path otherwise.  The checked entry points (:func:`pegtutor.angles.trig_moments`,
``cost.expected``) call the unchecked ones, so they follow the same choice.  A tip cost's
moments are kept as :func:`pegtutor.angles.trig_moments_unchecked` keeps its own, so the
propagation step from the same Gaussian does not compute them again.

Compiled without ``fastmath`` (every operation an IEEE float64 one, in the order written) and
not cached on disk (numba's cache is pickle-based, and the course saves nothing with pickle):
compiling takes seconds, once in each process that takes the compiled path (on a loaded
2-core machine: 16 s for the tip cost's kernels, its moments included, 8 s for the bump sum's
alone, 2 s more once the tip cost's are compiled).  Not taught in a notebook.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["as_kernel_array", "bump_sum", "tip_cost", "tip_cost_from_moments", "trig_moments"]

_jit = numba.njit(nogil=True, fastmath=False, error_model="numpy")


def as_kernel_array(x) -> np.ndarray:
    """``x`` as a C-contiguous, writable float64 array (a copy only if it is not one): the one
    array type the kernels are compiled for (a read-only array would compile them again)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return x if x.flags.writeable else x.copy()


# -- small dense linear algebra -------------------------------------------------------------------
@_jit
def _matmul(X, Y):
    n, p = X.shape
    q = Y.shape[1]
    out = np.zeros((n, q))
    for i in range(n):
        for j in range(q):
            s = 0.0
            for k in range(p):
                s += X[i, k] * Y[k, j]
            out[i, j] = s
    return out


@_jit
def _lu(A):
    """LU factors of A (n, n) with partial pivoting (row i of the factors is row perm[i] of
    A), and log|det A|."""
    n = A.shape[0]
    LU = A.copy()
    perm = np.arange(n)
    logdet = 0.0
    for j in range(n):
        p = j
        big = abs(LU[j, j])
        for i in range(j + 1, n):
            if abs(LU[i, j]) > big:
                big = abs(LU[i, j])
                p = i
        if p != j:
            for c in range(n):
                t = LU[j, c]
                LU[j, c] = LU[p, c]
                LU[p, c] = t
            t2 = perm[j]
            perm[j] = perm[p]
            perm[p] = t2
        piv = LU[j, j]
        logdet += np.log(abs(piv))
        for i in range(j + 1, n):
            f = LU[i, j] / piv
            LU[i, j] = f
            for c in range(j + 1, n):
                LU[i, c] -= f * LU[j, c]
    return LU, perm, logdet


@_jit
def _lu_solve(LU, perm, b):
    """x with A x = b from the factors of :func:`_lu`."""
    n = LU.shape[0]
    x = np.empty(n)
    for i in range(n):
        s = b[perm[i]]
        for c in range(i):
            s -= LU[i, c] * x[c]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for c in range(i + 1, n):
            s -= LU[i, c] * x[c]
        x[i] = s / LU[i, i]
    return x


@_jit
def _lu_inverse(LU, perm):
    n = LU.shape[0]
    inv = np.empty((n, n))
    e = np.zeros(n)
    for j in range(n):
        e[j] = 1.0
        col = _lu_solve(LU, perm, e)
        e[j] = 0.0
        for i in range(n):
            inv[i, j] = col[i]
    return inv


# -- trigonometric moments ------------------------------------------------------------------------
@_jit
def _block(cm, cp, sm, sp, out):
    """``[[sin sin, sin_i cos_j], [cos_i sin_j, cos cos]]`` (2k, 2k, L) from the pair
    expectations (k, k, L) of cos and sin of ``x_i - x_j`` (cm, sm) and ``x_i + x_j`` (cp, sp)."""
    k = cm.shape[0]
    L = cm.shape[2]
    for a in range(k):
        for b in range(k):
            for t in range(L):
                out[a, b, t] = 0.5 * (cm[a, b, t] - cp[a, b, t])
                out[a, k + b, t] = 0.5 * (sp[a, b, t] + sm[a, b, t])
                out[k + b, a, t] = 0.5 * (sp[a, b, t] + sm[a, b, t])
                out[k + a, k + b, t] = 0.5 * (cm[a, b, t] + cp[a, b, t])


@_jit
def trig_moments(m, S, A, grad):
    """Mean (Dz,), covariance (Dz, Dz) of ``z = (x, sin x_A, cos x_A)``, ``Dz = D + 2k``, for
    ``x ~ N(m, S)`` and the sorted distinct angle coordinates ``A`` (k,) (int64), and with
    ``grad`` their derivatives ``dmean_dm`` (Dz, D), ``dmean_dS`` (Dz, D, D), ``dcov_dm``
    (Dz, Dz, D), ``dcov_dS`` (Dz, Dz, D, D) (symmetric convention); without, those four have
    zero-length axes.  :func:`pegtutor.angles._trig_moments`, loop by loop."""
    D = m.shape[0]
    k = A.shape[0]
    K2 = 2 * k
    Dz = D + K2
    ip = np.empty(K2, dtype=np.int64)  # the angle of each of the 2k features
    for p in range(K2):
        ip[p] = A[p % k]
    ms = np.empty(k)
    mc = np.empty(k)
    for a in range(k):
        i = A[a]
        damp = np.exp(-0.5 * S[i, i])
        ms[a] = damp * np.sin(m[i])
        mc[a] = damp * np.cos(m[i])
    f1 = np.empty(K2)
    coef = np.empty(K2)  # d E[f_p] / d m_i
    for a in range(k):
        f1[a] = ms[a]
        f1[k + a] = mc[a]
        coef[a] = mc[a]
        coef[k + a] = -ms[a]
    # E[cos] and E[sin] of the forms e_i - e_j (cm, sm) and e_i + e_j (cp, sp)
    L = D * D if grad else 1
    Lm = D if grad else 1
    cm, sm, cp, sp = (
        np.empty((k, k, 1)),
        np.empty((k, k, 1)),
        np.empty((k, k, 1)),
        np.empty((k, k, 1)),
    )
    cm_m, sm_m = np.zeros((k, k, Lm)), np.zeros((k, k, Lm))
    cp_m, sp_m = np.zeros((k, k, Lm)), np.zeros((k, k, Lm))
    cm_S, sm_S = np.zeros((k, k, L)), np.zeros((k, k, L))
    cp_S, sp_S = np.zeros((k, k, L)), np.zeros((k, k, L))
    form = np.zeros(D)
    for sign in (-1.0, 1.0):
        for a in range(k):
            for b in range(k):
                for d in range(D):
                    form[d] = 0.0
                form[A[a]] += 1.0
                form[A[b]] += sign
                aSa = 0.0
                ph = 0.0
                for r in range(D):
                    ph += form[r] * m[r]
                    for c in range(D):
                        aSa += form[r] * S[r, c] * form[c]
                damp = np.exp(-0.5 * aSa)
                c_ = damp * np.cos(ph)
                s_ = damp * np.sin(ph)
                if sign < 0:
                    cm[a, b, 0], sm[a, b, 0] = c_, s_
                    cmm, smm, cmS, smS = cm_m, sm_m, cm_S, sm_S
                else:
                    cp[a, b, 0], sp[a, b, 0] = c_, s_
                    cmm, smm, cmS, smS = cp_m, sp_m, cp_S, sp_S
                if grad:
                    for d in range(D):
                        cmm[a, b, d] = -s_ * form[d]
                        smm[a, b, d] = c_ * form[d]
                    hc = -0.5 * c_
                    hs = -0.5 * s_
                    for l in range(D):
                        for n in range(D):
                            aa = form[l] * form[n]
                            cmS[a, b, l * D + n] = hc * aa
                            smS[a, b, l * D + n] = hs * aa
    second = np.empty((K2, K2, 1))
    _block(cm, cp, sm, sp, second)
    mean = np.empty(Dz)
    cov = np.zeros((Dz, Dz))
    for r in range(D):
        mean[r] = m[r]
        for c in range(D):
            cov[r, c] = S[r, c]
    for p in range(K2):
        mean[D + p] = f1[p]
        for r in range(D):
            cr = S[r, ip[p]] * coef[p]
            cov[r, D + p] = cr
            cov[D + p, r] = cr
        for q in range(K2):
            cov[D + p, D + q] = second[p, q, 0] - f1[p] * f1[q]
    Dg = Dz if grad else 0
    Dd = D if grad else 0
    dmean_dm = np.zeros((Dg, Dd))
    dmean_dS = np.zeros((Dg, Dd, Dd))
    dcov_dm = np.zeros((Dg, Dg, Dd))
    dcov_dS = np.zeros((Dg, Dg, Dd, Dd))
    if not grad:
        return mean, cov, dmean_dm, dmean_dS, dcov_dm, dcov_dS
    for r in range(D):
        dmean_dm[r, r] = 1.0
    for p in range(K2):
        i = ip[p]
        dmean_dm[D + p, i] = coef[p]
        dmean_dS[D + p, i, i] = -0.5 * f1[p]
    for r in range(D):  # d S / d S, symmetric: 1/2 (d_rl d_cn + d_rn d_cl)
        for c in range(D):
            dcov_dS[r, c, r, c] += 0.5
            dcov_dS[r, c, c, r] += 0.5
    # Cov[x_r, f_p] = S[r, i_p] coef_p
    for p in range(K2):
        i = ip[p]
        for r in range(D):
            v = S[r, i] * -f1[p]
            dcov_dm[r, D + p, i] = v
            dcov_dm[D + p, r, i] = v
            for l in range(D):
                for n in range(D):
                    e = 0.0
                    if r == l and i == n:
                        e += 0.5
                    if r == n and i == l:
                        e += 0.5
                    v = e * coef[p]
                    if l == i and n == i:
                        v += S[r, i] * (-0.5 * coef[p])
                    dcov_dS[r, D + p, l, n] = v
                    dcov_dS[D + p, r, l, n] = v
    d2_dm = np.empty((K2, K2, D))
    _block(cm_m, cp_m, sm_m, sp_m, d2_dm)
    d2_dS = np.empty((K2, K2, D * D))
    _block(cm_S, cp_S, sm_S, sp_S, d2_dS)
    for p in range(K2):
        for q in range(K2):
            for d in range(D):
                dcov_dm[D + p, D + q, d] = (
                    d2_dm[p, q, d] - dmean_dm[D + p, d] * f1[q] - f1[p] * dmean_dm[D + q, d]
                )
            for l in range(D):
                for n in range(D):
                    dcov_dS[D + p, D + q, l, n] = (
                        d2_dS[p, q, l * D + n]
                        - dmean_dS[D + p, l, n] * f1[q]
                        - f1[p] * dmean_dS[D + q, l, n]
                    )
    return mean, cov, dmean_dm, dmean_dS, dcov_dm, dcov_dS


# -- bumps ----------------------------------------------------------------------------------------
@_jit
def _bump(m, S, z, W):
    """E[b(x)] for ``b(x) = exp(-1/2 (x - z)^T W (x - z))``, ``x ~ N(m, S)``, with
    ``T nu`` and ``T = W (I + S W)^{-1}`` (symmetrised) for its derivatives
    (:func:`pegtutor.costs.expected_bump_unchecked`)."""
    D = m.shape[0]
    A = _matmul(S, W)
    for i in range(D):
        A[i, i] += 1.0
    LU, perm, logdet = _lu(A)
    T0 = _matmul(W, _lu_inverse(LU, perm))
    T = np.empty((D, D))
    for i in range(D):
        for j in range(D):
            T[i, j] = (T0[i, j] + T0[j, i]) / 2
    Tnu = np.zeros(D)
    for i in range(D):
        nui = m[i] - z[i]
        for j in range(D):
            Tnu[j] += nui * T[i, j]
    quad = 0.0
    for i in range(D):
        quad += (m[i] - z[i]) * Tnu[i]
    return np.exp(-0.5 * logdet - 0.5 * quad), Tnu, T


@_jit
def _bump_product(m, S, z1, W1, z2, W2):
    """E[b_1(x) b_2(x)] (:func:`pegtutor.costs.expected_bump_product`)."""
    D = m.shape[0]
    nu1 = m - z1
    nu2 = m - z2
    A = _matmul(S, W1 + W2)
    for i in range(D):
        A[i, i] += 1.0
    h = np.empty(D)
    for i in range(D):
        s1 = 0.0
        s2 = 0.0
        for j in range(D):
            s1 += W1[i, j] * nu1[j]
            s2 += W2[i, j] * nu2[j]
        h[i] = -(s1 + s2)
    q1 = 0.0
    q2 = 0.0
    for j in range(D):
        t1 = 0.0
        t2 = 0.0
        for i in range(D):
            t1 += nu1[i] * W1[i, j]
            t2 += nu2[i] * W2[i, j]
        q1 += t1 * nu1[j]
        q2 += t2 * nu2[j]
    kappa = 0.5 * (q1 + q2)
    Sh = np.zeros(D)
    for i in range(D):
        for j in range(D):
            Sh[i] += S[i, j] * h[j]
    LU, perm, logdet = _lu(A)
    x = _lu_solve(LU, perm, Sh)
    hx = 0.0
    for i in range(D):
        hx += h[i] * x[i]
    return np.exp(-0.5 * logdet + 0.5 * hx - kappa)


@_jit
def bump_sum(m, S, a, Z, Ws, offset, grad, var):
    """``E[c(x)]`` of ``c(x) = offset + sum_i a_i b_i(x)`` (bumps of centres ``Z`` (n, D) and
    matrices ``Ws`` (n, D, D)) for ``x ~ N(m, S)``: ``(mean, var, dm, dS)``, ``var`` NaN
    unless asked for, ``dm`` (D,) and ``dS`` (D, D) of zero length without ``grad``
    (:meth:`pegtutor.costs.SaturatingCost.expected_unchecked`)."""
    D = m.shape[0]
    n = a.shape[0]
    Dd = D if grad else 0
    dm = np.zeros(Dd)
    dS = np.zeros((Dd, Dd))
    mean = offset
    values = np.empty(n)
    for t in range(n):
        v, Tnu, T = _bump(m, S, Z[t], Ws[t])
        values[t] = v
        mean += a[t] * v
        if grad:
            for i in range(D):
                dm[i] += a[t] * (-v * Tnu[i])
            hv = 0.5 * v
            for i in range(D):
                for j in range(D):
                    dS[i, j] += a[t] * (hv * (Tnu[i] * Tnu[j] - T[i, j]))
    variance = np.nan
    if var:
        second = 0.0
        for i in range(n):
            for j in range(n):
                second += a[i] * a[j] * _bump_product(m, S, Z[i], Ws[i], Z[j], Ws[j])
        first = 0.0
        for t in range(n):
            first += a[t] * values[t]
        variance = max(second - first**2, 0.0)
    return mean, variance, dm, dS


@_jit
def tip_cost_from_moments(mz, Sz, dmean_dm, dmean_dS, dcov_dm, dcov_dS, centre, W, grad, var):
    """``E[1 - b(z)]`` for the bump of centre ``centre`` and matrix ``W`` on the augmented
    state with moments ``(mz, Sz)`` and their derivatives (:func:`trig_moments`), carried back
    to the state's ``(m, S)``: ``(mean, var, dm, dS)`` as :func:`bump_sum` gives them
    (:meth:`pegtutor.angles.TipCost.expected_unchecked`)."""
    Dz = mz.shape[0]
    D = dmean_dm.shape[1] if grad else 0
    b, Tnu, T = _bump(mz, Sz, centre, W)
    variance = np.nan
    if var:
        b2 = _bump_product(mz, Sz, centre, W, centre, W)
        variance = max(b2 - b**2, 0.0)
    dm = np.zeros(D)
    dS0 = np.zeros((D, D))
    dS = np.zeros((D, D))
    if not grad:
        return 1.0 - b, variance, dm, dS
    gz = np.empty(Dz)  # derivatives of 1 - b with respect to (mz, Sz)
    gS = np.empty((Dz, Dz))
    hb = 0.5 * b
    for i in range(Dz):
        gz[i] = -(-b * Tnu[i])
        for j in range(Dz):
            gS[i, j] = -(hb * (Tnu[i] * Tnu[j] - T[i, j]))
    for i in range(Dz):
        gi = gz[i]
        for d in range(D):
            dm[d] += gi * dmean_dm[i, d]
            for l in range(D):
                dS0[d, l] += gi * dmean_dS[i, d, l]
    for i in range(Dz):
        for j in range(Dz):
            g = gS[i, j]
            for d in range(D):
                dm[d] += g * dcov_dm[i, j, d]
                for l in range(D):
                    dS0[d, l] += g * dcov_dS[i, j, d, l]
    for d in range(D):
        for l in range(D):
            dS[d, l] = 0.5 * (dS0[d, l] + dS0[l, d])
    return 1.0 - b, variance, dm, dS


@_jit
def tip_cost(m, S, A, centre, W, grad, var):
    """:func:`trig_moments` and :func:`tip_cost_from_moments` in one call: ``(mean, var, dm,
    dS)`` of the cost, then the six arrays of the moments."""
    mz, Sz, dmean_dm, dmean_dS, dcov_dm, dcov_dS = trig_moments(m, S, A, grad)
    mean, variance, dm, dS = tip_cost_from_moments(
        mz, Sz, dmean_dm, dmean_dS, dcov_dm, dcov_dS, centre, W, grad, var
    )
    return mean, variance, dm, dS, mz, Sz, dmean_dm, dmean_dS, dcov_dm, dcov_dS
