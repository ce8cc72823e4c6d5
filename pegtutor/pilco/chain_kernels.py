"""The chain rule of one step of long-term prediction, compiled (numba).

:func:`pegtutor.pilco.propagation.propagate` carries ``d mu_t / d psi`` (D, P) and
``d Sigma_t / d psi`` (D, D, P) through a step by the chain rule: the angles' moments, then
the policy's, then moment matching's, then Eq 3-13 and 3-14.  The NumPy code there (the one
``08_pilco.ipynb`` and ``11_swing_up.ipynb`` teach) writes it as about twenty contractions of
small arrays, each a numpy call of a few microseconds; at every step of every rollout of a
policy search that is a large part of the time.  :func:`angles_chain` and :func:`plain_chain`
compute the same contractions as one compiled call each, in loops (numba's calls of BLAS and
LAPACK took half a minute to compile; these products are a few tens of thousands of
multiply-adds), so the numbers agree with the NumPy code's to rounding
(``tests/test_chain_kernels.py``).

The path is chosen with the other compiled kernels: ``PEGTUTOR_KERNELS=compiled``
(:func:`pegtutor.numerics.compiled_kernels`); the NumPy code is the default.  Compiling takes a
few seconds, once per process; nothing is cached on disk (numba's cache is pickle-based).
"""

from __future__ import annotations

import numba
import numpy as np

from pegtutor.mm_kernels import inv_logdet

__all__ = ["angles_chain", "cost_chain", "plain_chain"]

_jit = numba.njit(nogil=True, fastmath=False, error_model="numpy")


@_jit
def gemm(A, B):  # A (a, K) @ B (K, P) by loops (the inner one along P, vectorised)
    a, K = A.shape
    P = B.shape[1]
    out = np.zeros((a, P))
    for i in range(a):
        for k in range(K):
            x = A[i, k]
            for j in range(P):
                out[i, j] += x * B[k, j]
    return out


@_jit
def td2(J, d):  # contract the last axis of J (a, k) with the first of d (k, P)
    return gemm(J, d)


@_jit
def td3(J, d):  # J (a, b, k) with d (k, P) -> (a, b, P)
    a, b, k = J.shape
    return gemm(J.reshape(a * b, k), d).reshape(a, b, d.shape[1])


@_jit
def td_S2(J, d):  # J (a, k, l) with d (k, l, P) -> (a, P)
    a, k, l = J.shape
    return gemm(J.reshape(a, k * l), d.reshape(k * l, d.shape[2]))


@_jit
def td_S3(J, d):  # J (a, b, k, l) with d (k, l, P) -> (a, b, P)
    a, b, k, l = J.shape
    P = d.shape[2]
    return gemm(J.reshape(a * b, k * l), d.reshape(k * l, P)).reshape(a, b, P)


@_jit
def cost_chain(e_dm, e_dS, dm, dS):
    """``d E[c(x_t)] / d psi`` (P,) from the expected cost's derivatives ``e_dm`` (D,) and
    ``e_dS`` (D, D) and the state's ``dm`` (D, P) and ``dS`` (D, D, P): the term of Eq 3-19
    a rollout adds to dJ at each step."""
    D = e_dm.shape[0]
    return (td2(e_dm.reshape(1, D), dm) + td_S2(e_dS.reshape(1, D, D), dS))[0]


@_jit
def stack(a, b):  # rows of a, then rows of b
    out = np.empty((a.shape[0] + b.shape[0], a.shape[1]))
    out[: a.shape[0]] = a
    out[a.shape[0] :] = b
    return out


@_jit
def joint(dS_in, dC, dSu):  # the derivative of [[S, C], [C^T, Su]] from those of its blocks
    n, F, P = dC.shape
    out = np.zeros((n + F, n + F, P))
    out[:n, :n] = dS_in
    out[:n, n:] = dC
    for i in range(n):
        for f in range(F):
            out[n + f, i] = dC[i, f]
    out[n:, n:] = dSu
    return out


@_jit
def symmetrised(dS1):  # (dS1 + dS1^T) / 2 over the first two axes
    D = dS1.shape[0]
    out = np.empty_like(dS1)
    for i in range(D):
        for j in range(D):
            out[i, j] = (dS1[i, j] + dS1[j, i]) / 2
    return out


@_jit
def step_end(dm, dS, dmuD, dSD, dCxd):  # Eq 3-13, 3-14 differentiated: dm1, dS1 (symmetrised)
    dS1 = dS + dSD + dCxd + dCxd.transpose(1, 0, 2)
    return dm + dmuD, symmetrised(dS1)


@_jit
def policy_chain(pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p, dmp, dSp):
    dmu_u = td2(pdm_m, dmp) + td_S2(pdm_S, dSp) + pdm_p
    dSu = td3(pdc_m, dmp) + td_S3(pdc_S, dSp) + pdc_p
    dC = td3(pdx_m, dmp) + td_S3(pdx_S, dSp) + pdx_p
    return dmu_u, dSu, dC


@_jit
def plain_chain(
    dm,
    dS,
    pdm_m,
    pdm_S,
    pdm_p,
    pdc_m,
    pdc_S,
    pdc_p,
    pdx_m,
    pdx_S,
    pdx_p,
    mdm_m,
    mdm_S,
    mdc_m,
    mdc_S,
    mdx_m,
    mdx_S,
):
    """``dm1, dS1`` of :func:`pegtutor.pilco.propagation.propagate` without angles: the
    policy's Jacobians (``pd*``: mean, cov, cross; each d/dm, d/dS, d/dpsi) and moment
    matching's (``md*``: mean, cov, cross-covariance; each d/dm, d/dS)."""
    D = dm.shape[0]
    dmu_u, dSu, dC = policy_chain(
        pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p, dm, dS
    )
    dmt = stack(dm, dmu_u)
    dSt = joint(dS, dC, dSu)
    dmuD = td2(mdm_m, dmt) + td_S2(mdm_S, dSt)
    dSD = td3(mdc_m, dmt) + td_S3(mdc_S, dSt)
    dCr = td3(mdx_m, dmt) + td_S3(mdx_S, dSt)
    dCxd = dCr[:D]
    return step_end(dm, dS, dmuD, dSD, dCxd)


@_jit
def angles_chain(
    dm,
    dS,
    tdm_m,
    tdm_S,
    tdc_m,
    tdc_S,
    ip,
    pdm_m,
    pdm_S,
    pdm_p,
    pdc_m,
    pdc_S,
    pdc_p,
    pdx_m,
    pdx_S,
    pdx_p,
    Spr,
    Kp,
    Szx,
    mdm_m,
    mdm_S,
    mdc_m,
    mdc_S,
    K,
    dK_m,
    dK_S,
    Cx_in,
):
    """``dm1, dS1`` of :func:`pegtutor.pilco.propagation.propagate` with angles: the trig
    moments' Jacobians (``td*``), the policy's (``pd*``) at the inputs ``ip`` it reads, the
    ridged ``Spr = Cov[z_p]``, ``Kp = Spr^-1 Cov[z_p, u]``, ``Szx = Cov[x, z_p]``, moment
    matching's Jacobians of mean and covariance (``md*``), its gain ``K`` and the gain's
    Jacobians, and ``Cx_in = Cov[x, (z_p, u)]``."""
    D = dm.shape[0]
    Dp = ip.size
    F = Kp.shape[1]
    P = dm.shape[1]
    dmz = td2(tdm_m, dm) + td_S2(tdm_S, dS)  # (Dz, P)
    dSz = td3(tdc_m, dm) + td_S3(tdc_S, dS)  # (Dz, Dz, P)
    dmp = np.empty((Dp, P))
    dSp = np.empty((Dp, Dp, P))
    dSzx = np.empty((D, Dp, P))
    for u in range(Dp):
        dmp[u] = dmz[ip[u]]
        for v in range(Dp):
            dSp[u, v] = dSz[ip[u], ip[v]]
        for i in range(D):
            dSzx[i, u] = dSz[i, ip[u]]
    dmu_u, dSu, dC = policy_chain(
        pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p, dmp, dSp
    )
    # d Kp = Spr^-1 (dC - dSp Kp)
    rhs = np.empty((Dp, F, P))
    for u in range(Dp):
        for f in range(F):
            for p in range(P):
                s = 0.0
                for v in range(Dp):
                    s += dSp[u, v, p] * Kp[v, f]
                rhs[u, f, p] = dC[u, f, p] - s
    dKp = gemm(inv_logdet(Spr)[0], rhs.reshape(Dp, F * P)).reshape(Dp, F, P)
    dCxu = np.zeros((D, F, P))
    for i in range(D):
        for f in range(F):
            for p in range(P):
                s = 0.0
                for u in range(Dp):
                    s += dSzx[i, u, p] * Kp[u, f] + Szx[i, u] * dKp[u, f, p]
                dCxu[i, f, p] = s
    dm_in = stack(dmp, dmu_u)
    dS_in = joint(dSp, dC, dSu)
    dmuD = td2(mdm_m, dm_in) + td_S2(mdm_S, dS_in)
    dSD = td3(mdc_m, dm_in) + td_S3(mdc_S, dS_in)
    dK = td3(dK_m, dm_in) + td_S3(dK_S, dS_in)  # (Dp + F, D, P)
    dCx_in = np.empty((D, Dp + F, P))  # (d Cov[x, z_p], d Cov[x, u])
    dCx_in[:, :Dp] = dSzx
    dCx_in[:, Dp:] = dCxu
    Dt = Dp + F
    dCxd = np.zeros((D, D, P))
    for i in range(D):
        for e in range(D):
            for p in range(P):
                s = 0.0
                for j in range(Dt):
                    s += dCx_in[i, j, p] * K[j, e] + Cx_in[i, j] * dK[j, e, p]
                dCxd[i, e, p] = s
    return step_end(dm, dS, dmuD, dSD, dCxd)
