"""Compiled kernel for an RBF policy's moments at a Gaussian state (numba).

Long-term prediction asks the policy, at every step of every objective evaluation, for the
moments of its command ``u = pi(x)`` when ``x ~ N(m, S)``: ``E[u]``, ``Cov[u]``, ``Cov[x, u]``
and, for policy search, their derivatives with respect to ``m``, ``S`` and the parameters.
For :class:`pegtutor.policies.RBFPolicy` (centres ``C`` (n, D), weights ``Y`` (n, F), length
scales ``l`` (D,)) the NumPy path is :meth:`RBFPolicy._raw_moments
<pegtutor.policies.RBFPolicy>` (two :func:`pegtutor.costs.expected_bump_unchecked` calls and a
few dozen ``einsum``) followed by a squash of :mod:`pegtutor.policy_moments`
(:func:`~pegtutor.policy_moments.squash_moments`, ``u = u_max sin z``, or
:func:`~pegtutor.policy_moments.saturate_moments`, ``u = u_max (9 sin z + sin 3z) / 8``).  At
the course's sizes (n = 10-20 centres, D = 4-6, F = 1-2) the arrays are tiny and that path's
time is almost all Python and NumPy call overhead.  Here the same quantities come from one
compiled call (:func:`rbf_moments`), written as explicit loops:

- the first moments ``q_i = E[k_i(x)]`` and ``E[z] = Y^T q``;
- the second moments ``Q_ij = a_ij E[bump at (c_i + c_j)/2 with matrix 2 Lambda^-1]`` and
  ``Cov[z] = Y^T Q Y - E[z] E[z]^T``, each unordered pair's terms added into the
  derivatives at once (``Q`` is symmetric; no (n, n, D, D) array);
- ``Cov[x, z] = S T r``, ``T = Lambda^-1 (I + S Lambda^-1)^-1``, ``r = sum_i (c_i - m) q_i Y_i``;
- for :class:`~pegtutor.policies.GPMeanPolicy`, the parameter derivatives times its weight
  Jacobian (passed in, as the NumPy path does it);
- the squash, as the NumPy one composes it: ``sin`` of a linear map of ``z`` and a linear map
  of that (``sat``: ``(z, 3z)`` and ``[9/8 diag(u_max), 1/8 diag(u_max)]``).

The derivatives are carried with respect to one stacked variable ``X = (m, S.ravel(), p)``
(D + D^2 + P columns), so each chain rule is written once; they are split into the twelve
fields of :class:`~pegtutor.policy_moments.PolicyMoments` at the end (S derivatives symmetric
in their last two axes, the pegtutor convention).

The oracle.  The NumPy path of :mod:`pegtutor.policies` and :mod:`pegtutor.policy_moments` is
the one ``08_pilco.ipynb`` teaches and the one the stored notebook outputs were computed
with; this kernel is tested against it (``tests/test_policy_kernels.py``: every field, every
size the course uses, to 1e-12 of the field's size, times the weights' size squared for a
GP-mean policy, whose close centres give weights ~1e3 and so cancellation in ``Cov[z]``) and
against finite differences of its own values.  Compiled without ``fastmath`` (every operation
an IEEE float64 one, sums in the order the loops write; the two D x D inverses and
log-determinants by a small LU with partial pivoting, not LAPACK), it agrees with the NumPy
path to rounding, not bit for bit (``einsum`` and BLAS add in other orders).

The path is chosen by :meth:`Policy.moments_unchecked <pegtutor.policies.Policy>` (its
``compiled`` keyword; by default :func:`pegtutor.numerics.compiled_kernels`, i.e. this kernel
only with ``PEGTUTOR_KERNELS=compiled``, the NumPy path otherwise), for RBF and GP-mean
policies; a linear policy always takes NumPy.  Compiling takes about 20 s (18-37 s measured on
a shared two-core machine), paid once by each process that takes the compiled path; it is not cached on disk (numba's cache is pickle-based,
and the course saves nothing with pickle, as :mod:`pegtutor.mm_kernels`).  Not taught in a
notebook.
"""

from __future__ import annotations

import numba
import numpy as np

from pegtutor.policy_moments import PolicyMoments

__all__ = ["SQUASH_CODES", "kernel_args", "moments_from_args", "rbf_moments"]

_jit = numba.njit(nogil=True, fastmath=False, error_model="numpy")

#: The kernel's code for each squash (None: unsquashed).
SQUASH_CODES = {None: 0, "sin": 1, "sat": 2}

_NO_JACOBIAN = np.zeros((0, 0))
_NO_JACOBIAN.flags.writeable = False  # the same (read-only) type as a GP-mean policy's


@_jit
def _mm(A, B):
    """``A @ B`` for small matrices (a loop: no BLAS call, no copy of a transposed operand)."""
    n, k = A.shape
    p = B.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for t in range(k):
            a = A[i, t]
            for j in range(p):
                out[i, j] += a * B[t, j]
    return out


@_jit
def _mm_bt(A, B):
    """``A @ B.T`` for small matrices."""
    n, k = A.shape
    p = B.shape[0]
    out = np.empty((n, p))
    for i in range(n):
        for j in range(p):
            s = 0.0
            for t in range(k):
                s += A[i, t] * B[j, t]
            out[i, j] = s
    return out


@_jit
def _inv_logdet(A):
    """``A^-1`` and ``log |det A|`` of a small matrix: LU with partial pivoting (as LAPACK's
    getrf), then the inverse column by column."""
    D = A.shape[0]
    LU = A.copy()
    piv = np.arange(D)
    logdet = 0.0
    for c in range(D):
        r = c
        big = abs(LU[c, c])
        for i in range(c + 1, D):
            if abs(LU[i, c]) > big:
                big, r = abs(LU[i, c]), i
        if r != c:
            for j in range(D):
                LU[c, j], LU[r, j] = LU[r, j], LU[c, j]
            piv[c], piv[r] = piv[r], piv[c]
        d = LU[c, c]
        logdet += np.log(abs(d))
        for i in range(c + 1, D):
            f = LU[i, c] / d
            LU[i, c] = f
            for j in range(c + 1, D):
                LU[i, j] -= f * LU[c, j]
    inv = np.empty((D, D))
    x = np.empty(D)
    for col in range(D):
        for i in range(D):  # forward: L y = P e_col
            s = 1.0 if piv[i] == col else 0.0
            for j in range(i):
                s -= LU[i, j] * x[j]
            x[i] = s
        for i in range(D - 1, -1, -1):  # back: U x = y
            s = x[i]
            for j in range(i + 1, D):
                s -= LU[i, j] * x[j]
            x[i] = s / LU[i, i]
        for i in range(D):
            inv[i, col] = x[i]
    return inv, logdet


@_jit
def _bump_setup(S, w):
    """For the bump matrix ``W = diag(w)``: ``B = (I + S W)^-1``, ``T = sym(W B)``,
    ``log |I + S W|`` and the diagonal of ``sym(S B^T)`` (as expected_bump_unchecked)."""
    D = S.shape[0]
    A = np.empty((D, D))
    for i in range(D):
        for j in range(D):
            A[i, j] = S[i, j] * w[j] + (1.0 if i == j else 0.0)
    B, logdet = _inv_logdet(A)
    T = np.empty((D, D))
    for i in range(D):
        for j in range(D):
            T[i, j] = 0.5 * (w[i] * B[i, j] + w[j] * B[j, i])
    SBt = _mm_bt(S, B)
    diag = np.empty(D)
    for i in range(D):
        diag[i] = SBt[i, i]
    return B, T, logdet, diag, SBt


@_jit
def _rbf_raw(C, Y, ell, jac, m, S, grad):
    """Moments of the unsquashed network z and (with grad) their derivatives w.r.t. X."""
    n, D = C.shape
    F = Y.shape[1]
    P = n * D + n * F + D
    NX = D + D * D + P
    oS, oC = D, D + D * D  # column offsets in X: m at 0, S, then p = (C, Y, log l)
    oY, oL = oC + n * D, oC + n * D + n * F
    iL = np.empty(D)
    iL2 = np.empty(D)
    for d in range(D):
        iL[d] = 1.0 / ell[d] ** 2
        iL2[d] = 2.0 * iL[d]

    # first moments: q_k = E[k_k(x)], bump nu = m - c_k
    B1, T1, ld1, dg1, SB1t = _bump_setup(S, iL)
    nu1 = np.empty((n, D))
    for k in range(n):
        for d in range(D):
            nu1[k, d] = m[d] - C[k, d]
    Tnu1 = _mm(nu1, T1)
    q = np.empty(n)
    for k in range(n):
        s = 0.0
        for d in range(D):
            s += nu1[k, d] * Tnu1[k, d]
        q[k] = np.exp(-0.5 * ld1 - 0.5 * s)
    mu = np.zeros(F)
    for f in range(F):
        s = 0.0
        for k in range(n):
            s += Y[k, f] * q[k]
        mu[f] = s

    # second moments Q_ij = a_ij g_ij
    B2, T2, ld2, dg2, _ = _bump_setup(S, iL2)
    Aq = np.empty((n, n))  # a_ij
    Gq = np.empty((n, n))  # g_ij
    Q = np.empty((n, n))
    nu2 = np.empty(D)
    T2nu = np.empty((n, n, D))
    for i in range(n):
        for j in range(n):
            sa = 0.0
            for d in range(D):
                dl = C[i, d] - C[j, d]
                sa += dl * dl * iL[d]
                nu2[d] = m[d] - 0.5 * (C[i, d] + C[j, d])
            sg = 0.0
            for d in range(D):
                t = 0.0
                for e in range(D):
                    t += nu2[e] * T2[e, d]
                T2nu[i, j, d] = t
                sg += nu2[d] * t
            Aq[i, j] = np.exp(-0.25 * sa)
            Gq[i, j] = np.exp(-0.5 * ld2 - 0.5 * sg)
            Q[i, j] = Aq[i, j] * Gq[i, j]
    QY = _mm(Q, Y)  # (n, F)
    Sig = np.empty((F, F))
    for f in range(F):
        for g in range(F):
            s = 0.0
            for k in range(n):
                s += Y[k, f] * QY[k, g]
            Sig[f, g] = s - mu[f] * mu[g]
    for f in range(F):
        for g in range(f + 1, F):
            v = 0.5 * (Sig[f, g] + Sig[g, f])
            Sig[f, g] = v
            Sig[g, f] = v

    # cross-covariance Cov[x, z] = Pm r, Pm = S T1, r = sum_k (c_k - m) q_k Y_k
    Pm = _mm(S, T1)
    r = np.zeros((D, F))
    for k in range(n):
        for e in range(D):
            for f in range(F):
                r[e, f] -= nu1[k, e] * (q[k] * Y[k, f])
    Cx = _mm(Pm, r)

    if not grad:
        return mu, Sig, Cx, np.zeros((F, 0)), np.zeros((F, F, 0)), np.zeros((D, F, 0))

    # -- mean: derivatives of q
    dmu = np.zeros((F, NX))
    Bnu1 = _mm_bt(nu1, B1)
    dq_dlog = np.empty((n, D))
    for k in range(n):
        for d in range(D):
            dq_dlog[k, d] = (-0.5 * q[k] * (dg1[d] + Bnu1[k, d] ** 2)) * (-2.0 * iL[d])
    for f in range(F):
        for k in range(n):
            for d in range(D):
                dmu[f, d] += Y[k, f] * (-q[k] * Tnu1[k, d])
                dmu[f, oC + k * D + d] = Y[k, f] * (q[k] * Tnu1[k, d])
                dmu[f, oL + d] += Y[k, f] * dq_dlog[k, d]
            for a in range(D):
                for b in range(D):
                    dqS = 0.5 * q[k] * (Tnu1[k, a] * Tnu1[k, b] - T1[a, b])
                    dmu[f, oS + a * D + b] += Y[k, f] * dqS
            dmu[f, oY + k * F + f] = q[k]

    # -- covariance: derivatives of M2 = Y^T Q Y, then minus those of mu mu^T
    dcov = np.zeros((F, F, NX))
    dQm = np.empty(D)
    dQS = np.empty((D, D))
    partI = np.empty(D)
    partJ = np.empty(D)
    dQl = np.empty(D)
    B2nu = np.empty(D)
    # the pair (j, i) has the same a, g and bump as (i, j), and its partI, partJ are (i, j)'s
    # partJ, partI: each unordered pair once, with the weights Y_if Y_jh + Y_jf Y_ih; and
    # dQ/dS is symmetric: its upper triangle only, mirrored below
    for i in range(n):
        for j in range(i, n):
            a, g = Aq[i, j], Gq[i, j]
            for d in range(D):
                nu2[d] = m[d] - 0.5 * (C[i, d] + C[j, d])
            for d in range(D):
                t = 0.0
                for e in range(D):
                    t += nu2[e] * B2[d, e]
                B2nu[d] = t
            for d in range(D):
                dl = C[i, d] - C[j, d]
                gz = g * T2nu[i, j, d]
                dQm[d] = a * (-gz)
                da = -0.5 * a * dl * iL[d]
                partI[d] = 0.5 * a * gz + g * da
                partJ[d] = 0.5 * a * gz - g * da
                gW = -0.5 * g * (dg2[d] + B2nu[d] ** 2)
                dQl[d] = g * a * 0.5 * dl * dl * iL[d] + a * gW * (-4.0 * iL[d])
            for d in range(D):
                for e in range(d, D):
                    dQS[d, e] = a * (0.5 * g * (T2nu[i, j, d] * T2nu[i, j, e] - T2[d, e]))
            for f in range(F):
                for h in range(F):
                    w = Y[i, f] * Y[j, h]
                    if j > i:
                        w += Y[j, f] * Y[i, h]
                    row = dcov[f, h]
                    for d in range(D):
                        row[d] += w * dQm[d]
                        row[oC + i * D + d] += w * partI[d]
                        row[oC + j * D + d] += w * partJ[d]
                        row[oL + d] += w * dQl[d]
                    for d in range(D):
                        for e in range(d, D):
                            row[oS + d * D + e] += w * dQS[d, e]
    for f in range(F):
        for h in range(F):
            for d in range(D):
                for e in range(d + 1, D):
                    dcov[f, h, oS + e * D + d] = dcov[f, h, oS + d * D + e]
    for f in range(F):
        for h in range(F):
            for k in range(n):
                dcov[f, h, oY + k * F + f] += QY[k, h]
                dcov[f, h, oY + k * F + h] += QY[k, f]
    for f in range(F):
        for h in range(F):
            for x in range(NX):
                dcov[f, h, x] -= dmu[f, x] * mu[h] + mu[f] * dmu[h, x]

    # -- cross-covariance Cx = Pm r
    dcr = np.zeros((D, F, NX))
    sum_qY = np.zeros(F)
    for k in range(n):
        for f in range(F):
            sum_qY[f] += q[k] * Y[k, f]
    # d r / d m, d r / d S (symmetric), d r / d log l: r_ef = -sum_k nu1_ke q_k Y_kf
    dr_m = np.zeros((D, F, D))
    dr_S = np.zeros((D, F, D, D))
    dr_l = np.zeros((D, F, D))
    for e in range(D):
        for f in range(F):
            dr_m[e, f, e] -= sum_qY[f]
    for k in range(n):
        for e in range(D):
            for f in range(F):
                c = -nu1[k, e] * Y[k, f]  # nu_ke Y_kf with nu = C - m
                for d in range(D):
                    dr_m[e, f, d] += c * (-q[k] * Tnu1[k, d])
                    dr_l[e, f, d] += c * dq_dlog[k, d]
                for a in range(D):
                    for b in range(D):
                        dr_S[e, f, a, b] += c * (0.5 * q[k] * (Tnu1[k, a] * Tnu1[k, b] - T1[a, b]))
    Tr = _mm(T1, r)
    for a in range(D):
        for f in range(F):
            for d in range(D):
                s = 0.0
                for e in range(D):
                    s += Pm[a, e] * dr_m[e, f, d]
                dcr[a, f, d] = s
            for i in range(D):
                for j in range(D):
                    raw_ij = ((1.0 if a == i else 0.0) - Pm[a, i]) * Tr[j, f]
                    raw_ji = ((1.0 if a == j else 0.0) - Pm[a, j]) * Tr[i, f]
                    s = 0.0
                    for e in range(D):
                        s += Pm[a, e] * dr_S[e, f, i, j]
                    dcr[a, f, oS + i * D + j] = 0.5 * (raw_ij + raw_ji) + s
            # log length scales: dPm = (S B1^T)_ad B1_db (-2 / l_d^2), then Pm dr_l
            for d in range(D):
                s = 0.0
                for b in range(D):
                    s += SB1t[a, d] * B1[d, b] * (-2.0 * iL[d]) * r[b, f]
                t = 0.0
                for e in range(D):
                    t += Pm[a, e] * dr_l[e, f, d]
                dcr[a, f, oL + d] = s + t
    # centres and weights: Pm nu_k (nu = C - m) and q Y
    for k in range(n):
        for a in range(D):
            pn = 0.0
            for e in range(D):
                pn -= Pm[a, e] * nu1[k, e]
            for f in range(F):
                for d in range(D):
                    dcr[a, f, oC + k * D + d] = Pm[a, d] * (q[k] * Y[k, f]) + pn * Y[k, f] * (
                        q[k] * Tnu1[k, d]
                    )
                dcr[a, f, oY + k * F + f] = pn * q[k]

    if jac.shape[0] > 0:  # GP-mean policy: d/d(C, beta, log l) times d(C, beta, log l)/d p
        _times_jacobian(dmu.reshape(F, NX), oC, jac)
        _times_jacobian(dcov.reshape(F * F, NX), oC, jac)
        _times_jacobian(dcr.reshape(D * F, NX), oC, jac)
    return mu, Sig, Cx, dmu, dcov, dcr


@_jit
def _times_jacobian(G, o, jac):
    """``G[:, o:] = G[:, o:] @ jac`` in place (rows of G are independent)."""
    R = G.shape[0]
    P = jac.shape[0]
    row = np.empty(P)
    for k in range(R):
        Gk = G[k, o:]
        row[:] = 0.0
        for t in range(P):  # row += G_kt jac_t (in t's order, as a dot product would add)
            gt = Gk[t]
            jt = jac[t]
            for p in range(P):
                row[p] += gt * jt[p]
        for p in range(P):
            Gk[p] = row[p]


@_jit
def _linear(L, mu, Sig, Cx, dmu, dcov, dcr, grad):
    """Moments of ``y = L z`` (L of shape (H, G)) and their derivatives (exact)."""
    H, G = L.shape
    D = Cx.shape[0]
    NX = dmu.shape[1]
    my = _mm(L, mu.reshape(G, 1))
    Sy = _mm_bt(_mm(L, Sig), L)
    Cy = _mm_bt(Cx, L)
    dmy = np.zeros((H, NX))
    dSy = np.zeros((H, H, NX))
    dCy = np.zeros((D, H, NX))
    if grad:
        dmy = _mm(L, dmu)
        for i in range(H):
            for j in range(H):
                for f in range(G):
                    for g in range(G):
                        w = L[i, f] * L[j, g]
                        if w != 0.0:
                            for x in range(NX):
                                dSy[i, j, x] += w * dcov[f, g, x]
        for d in range(D):
            for j in range(H):
                for f in range(G):
                    w = L[j, f]
                    if w != 0.0:
                        for x in range(NX):
                            dCy[d, j, x] += w * dcr[d, f, x]
    return my.reshape(H), Sy, Cy, dmy, dSy, dCy


@_jit
def _sine(amp, mu, Sig, Cx, dmu, dcov, dcr, grad):
    """Moments of ``u = amp * sin(z)`` for Gaussian z (gSin) and their derivatives."""
    G = mu.shape[0]
    D = Cx.shape[0]
    NX = dmu.shape[1]
    s = np.empty(G)
    e = np.empty(G)
    M = np.empty(G)
    gg = np.empty(G)
    for i in range(G):
        s[i] = Sig[i, i]
        e[i] = np.exp(-s[i] / 2)
        M[i] = amp[i] * e[i] * np.sin(mu[i])
        gg[i] = amp[i] * e[i] * np.cos(mu[i])
    Em = np.empty((G, G))
    Ep = np.empty((G, G))
    Pv = np.empty((G, G))
    V = np.empty((G, G))
    for i in range(G):
        for j in range(G):
            half = -(s[i] + s[j]) / 2
            Em[i, j] = np.exp(half + Sig[i, j])
            Ep[i, j] = np.exp(half - Sig[i, j])
            aa = amp[i] * amp[j] / 2
            Pv[i, j] = aa * (Em[i, j] * np.cos(mu[i] - mu[j]) - Ep[i, j] * np.cos(mu[i] + mu[j]))
            V[i, j] = Pv[i, j] - M[i] * M[j]
    for i in range(G):
        for j in range(i + 1, G):
            v = 0.5 * (V[i, j] + V[j, i])
            V[i, j] = v
            V[j, i] = v
    Cu = np.empty((D, G))
    for d in range(D):
        for i in range(G):
            Cu[d, i] = Cx[d, i] * gg[i]
    dM = np.zeros((G, NX))
    dV = np.zeros((G, G, NX))
    dCu = np.zeros((D, G, NX))
    if not grad:
        return M, V, Cu, dM, dV, dCu
    for i in range(G):
        for x in range(NX):
            dM[i, x] = gg[i] * dmu[i, x] + (-0.5 * M[i]) * dcov[i, i, x]
    for i in range(G):
        for j in range(G):
            aa = amp[i] * amp[j] / 2
            cm, cp = np.cos(mu[i] - mu[j]), np.cos(mu[i] + mu[j])
            sm, sp = np.sin(mu[i] - mu[j]), np.sin(mu[i] + mu[j])
            kd = aa * (-(Em[i, j] * sm))  # times (d mu_i - d mu_j)
            ka = aa * (Ep[i, j] * sp)  # times (d mu_i + d mu_j)
            base = -0.5 * aa * (Em[i, j] * cm - Ep[i, j] * cp)  # times (d S_ii + d S_jj)
            cc = aa * (Em[i, j] * cm + Ep[i, j] * cp)  # times d S_ij (symmetrised)
            for x in range(NX):
                dP = (
                    kd * (dmu[i, x] - dmu[j, x])
                    + ka * (dmu[i, x] + dmu[j, x])
                    + base * (dcov[i, i, x] + dcov[j, j, x])
                    + cc * (0.5 * (dcov[i, j, x] + dcov[j, i, x]))
                )
                dV[i, j, x] = dP - dM[i, x] * M[j] - M[i] * dM[j, x]
    for i in range(G):
        dg_mu = -amp[i] * e[i] * np.sin(mu[i])
        dg_S = -0.5 * gg[i]
        for d in range(D):
            for x in range(NX):
                dg = dg_mu * dmu[i, x] + dg_S * dcov[i, i, x]
                dCu[d, i, x] = dcr[d, i, x] * gg[i] + Cx[d, i] * dg
    return M, V, Cu, dM, dV, dCu


@_jit
def _split(G, D):
    """The m (R, D), S (R, D, D) and p (R, P) columns of a derivative G (R, D + D^2 + P)."""
    R, NX = G.shape
    P = NX - D - D * D
    dm = np.empty((R, D))
    dS = np.empty((R, D, D))
    dp = np.empty((R, P))
    for k in range(R):
        Gk = G[k]
        for d in range(D):
            dm[k, d] = Gk[d]
        for i in range(D):
            for j in range(D):
                dS[k, i, j] = Gk[D + i * D + j]
        for t in range(P):
            dp[k, t] = Gk[D + D * D + t]
    return dm, dS, dp


@_jit
def policy_moments(C, Y, ell, jac, u_max, squash, m, S, grad):
    """The twelve arrays of :class:`PolicyMoments` for an RBF network (see the module).

    ``squash``: 0 none, 1 ``u_max sin z``, 2 ``u_max (9 sin z + sin 3z) / 8``; ``jac``: the
    GP-mean weight Jacobian (P, P), or (0, 0) for none.  Without ``grad`` the nine derivative
    arrays are empty (size 0)."""
    D = C.shape[1]
    F = Y.shape[1]
    mu, Sig, Cx, dmu, dcov, dcr = _rbf_raw(C, Y, ell, jac, m, S, grad)
    if squash == 1:
        mu, Sig, Cx, dmu, dcov, dcr = _sine(u_max, mu, Sig, Cx, dmu, dcov, dcr, grad)
    elif squash == 2:
        L = np.zeros((2 * F, F))
        R = np.zeros((F, 2 * F))
        for f in range(F):
            L[f, f] = 1.0
            L[F + f, f] = 3.0
            R[f, f] = 9.0 * u_max[f] / 8.0
            R[f, F + f] = u_max[f] / 8.0
        mu, Sig, Cx, dmu, dcov, dcr = _linear(L, mu, Sig, Cx, dmu, dcov, dcr, grad)
        mu, Sig, Cx, dmu, dcov, dcr = _sine(np.ones(2 * F), mu, Sig, Cx, dmu, dcov, dcr, grad)
        mu, Sig, Cx, dmu, dcov, dcr = _linear(R, mu, Sig, Cx, dmu, dcov, dcr, grad)
    if not grad:
        z2, z3, z4 = np.zeros((0, 0)), np.zeros((0, 0, 0)), np.zeros((0, 0, 0, 0))
        return mu, Sig, Cx, z2, z3, z2, z3, z4, z3, z3, z4, z3
    P = dmu.shape[1] - D - D * D
    dmean_dm, dmean_dS, dmean_dp = _split(dmu, D)
    dcov_dm, dcov_dS, dcov_dp = _split(dcov.reshape(F * F, dcov.shape[2]), D)
    dcross_dm, dcross_dS, dcross_dp = _split(dcr.reshape(D * F, dcr.shape[2]), D)
    return (
        mu,
        Sig,
        Cx,
        dmean_dm,
        dmean_dS,
        dmean_dp,
        dcov_dm.reshape(F, F, D),
        dcov_dS.reshape(F, F, D, D),
        dcov_dp.reshape(F, F, P),
        dcross_dm.reshape(D, F, D),
        dcross_dS.reshape(D, F, D, D),
        dcross_dp.reshape(D, F, P),
    )


def kernel_args(
    C: np.ndarray,
    Y: np.ndarray,
    ell: np.ndarray,
    u_max: np.ndarray | None,
    squash: str | None,
    jacobian: np.ndarray | None = None,
) -> tuple:
    """The policy's first six arguments of :func:`policy_moments`, ``(C, Y, ell, jac, amp,
    code)``, in the array types it is compiled for (C-contiguous float64; ``jac`` read-only);
    the arguments as :func:`rbf_moments` takes them."""
    C = np.ascontiguousarray(C, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    F = Y.shape[1]
    if u_max is None or squash is None:
        code, amp = 0, np.ones(F)
    else:
        code = SQUASH_CODES[squash]
        amp = u_max
        if not (isinstance(amp, np.ndarray) and amp.shape == (F,) and amp.dtype == float):
            amp = np.ascontiguousarray(np.broadcast_to(np.asarray(u_max, dtype=float), (F,)))
    if jacobian is None:
        jac = _NO_JACOBIAN
    else:
        jac = np.ascontiguousarray(jacobian, dtype=float)
        if jac.flags.writeable:  # one compiled signature: read-only, as the policy keeps it
            jac = jac.view()
            jac.flags.writeable = False
    return C, Y, np.ascontiguousarray(ell, dtype=float), jac, amp, code


def rbf_moments(
    C: np.ndarray,
    Y: np.ndarray,
    ell: np.ndarray,
    u_max: np.ndarray | None,
    squash: str | None,
    m: np.ndarray,
    S: np.ndarray,
    grad: bool,
    jacobian: np.ndarray | None = None,
) -> PolicyMoments:
    """The moments of an RBF policy's command at ``x ~ N(m, S)``, in one compiled call.

    Parameters
    ----------
    C, Y, ell
        Centres (n, D), weights (n, F), length scales (D,).
    u_max, squash
        The bound (F,) and ``"sin"`` or ``"sat"``; ``u_max`` None (or ``squash`` None): the
        unsquashed network.
    m, S
        The Gaussian state (D,), (D, D), already checked.
    grad
        Also the derivatives (else those fields are None).
    jacobian
        A GP-mean policy's ``d (C, beta, log l) / d (C, t, log l)`` (P, P): the parameter
        derivatives are taken through it (:meth:`GPMeanPolicy._weight_jacobian
        <pegtutor.policies.GPMeanPolicy>`); None for an RBF policy.

    Returns
    -------
    PolicyMoments
        As :meth:`pegtutor.policies.Policy.moments_unchecked` on the NumPy path, to rounding.
    """
    return moments_from_args(kernel_args(C, Y, ell, u_max, squash, jacobian), m, S, grad)


def moments_from_args(args: tuple, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments:
    """:func:`rbf_moments` of a policy given as :func:`kernel_args` gives it."""
    m, S = np.ascontiguousarray(m, dtype=float), np.ascontiguousarray(S, dtype=float)
    fields = policy_moments(*args, m, S, bool(grad))
    if not grad:
        return PolicyMoments(*fields[:3])
    return PolicyMoments(*fields)
