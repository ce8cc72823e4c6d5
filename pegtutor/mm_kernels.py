"""Moment matching by compiled loops (numba): the per-pair n x n sums, and the steps around them.

:func:`pegtutor.moment_matching.moment_match` spends its time, at the sizes PILCO uses
(n = 200-400 points, E = 4 outputs, ten output pairs), in one n x n matrix per pair of outputs
(a, b)::

    Q_ij = exp(row_i + col_j + (T Lambda_a^-1 nu_i)^T Lambda_b^-1 nu_j),
    A_ij = W_ij Q_ij,  W = beta_a beta_b^T - delta_ab (K_a + sigma_a^2 I)^-1,

of which it needs only sums: sum(A), and with the derivatives the row sums r = A 1, the
column sums c = A^T 1 and the D x D matrix Za^T A Zb.  The NumPy path of
:mod:`pegtutor.moment_matching` (the one ``07_moment_matching.ipynb`` teaches) forms Q in
memory, takes its exp and multiplies; here one compiled loop makes each row of A and adds it
into the sums at once, Q never stored.  Two things make it fast:

- ``exp`` is written out (``exp1``: Cody-Waite reduction by ln 2, a degree-11 polynomial, the
  power of two put into the exponent bits) so that the compiler turns a row of
  them into AVX2 vector code, about twice as fast as the C library's ``exp`` that numpy calls
  for float64 on AVX2 one value at a time (the largest part of the time).  It agrees with it
  within 1 ulp (``tests/test_mm_kernels.py``).
- every loop over a row runs over a view that starts at 0 (a loop from a runtime start keeps
  numba's negative-index checks in it, and the vectoriser out: twice the time).
- a diagonal pair (a, a) has a symmetric Q (and A): only its upper triangle is computed, half
  the exponentials of that pair (four of the ten pairs for E = 4).
- rows are made two at a time, so that each load and store of the factors, the column sums and
  the Za sums serves two rows (the loops are bound by the loads and stores as much as by the
  arithmetic: 1.15x on the pair sums, with the shorter exponential, 25 December 2026).

Reproducibility.  Compiled with one of ``fastmath``'s licences only, ``contract``: a product
and the sum that takes it may be one fused multiply-add (rounded once), but no sum is
reassociated, so each is taken in the order the loops write; the exponential is the polynomial
above, not the C library's.  The numbers are therefore the same on every x86-64 CPU with FMA
(every one with AVX2: AVX2 or AVX-512 vector widths change how many lanes run at once, not
what each computes; a CPU without FMA rounds the products apart and may differ in the last
bits), and the same for any number of threads (each pair's sums are made by one thread, in
one order).  They differ from the NumPy path's by rounding (a few 1e-16 relative in each term;
``tests/test_mm_kernels.py`` bounds it).

The rest of moment matching (the mean, the input-output covariance, the factors of every
pair's log Q, and after the sums every derivative) is compiled too (:func:`front`,
:func:`back`; :func:`moment_match` calls the three), so that a call costs three compiled
calls and no small numpy ones.

Compiling takes 15-20 s (more on a loaded machine), paid once by each process that takes the
compiled path.  The kernels are not cached on disk: numba's cache is pickle-based, and the
course saves nothing with pickle (:func:`pegtutor.qlearning_loops.compiled_kernel` makes the
same choice).  The path is chosen by :func:`pegtutor.moment_matching.moment_match`: the NumPy
one by default, this one with ``PEGTUTOR_KERNELS=compiled``.  Not taught in a notebook:
``07_moment_matching.ipynb`` reads the NumPy path.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from pegtutor.parallel import thread_map
from pegtutor.step_kernels import as_kernel_array

__all__ = ["exp", "moment_match", "pair_sums"]

# exp(x) = 2^k exp(r), x = k ln 2 + r, |r| <= ln 2 / 2 (fdlibm's split of ln 2: k ln2_hi exact)
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_SHIFT = 6755399441055744.0  # 1.5 * 2^52: x / ln 2 + _SHIFT holds round(x / ln 2) in its low bits
_SHIFT_BITS = 0x4338000000000000  # the bits of _SHIFT
_LOW, _HIGH = -708.0, 709.0  # below: 0 (exp < 3.4e-308); above: clamped (exp > 8e307)
# exp(r) = 1 + r + r^2 g(r) on |r| <= ln 2 / 2, g of degree 9: its Chebyshev interpolant
# (near-minimax; tools/exp_polynomial.py computes it with mpmath at 60 digits), within 1.7e-17
# of exp(r) relative in exact arithmetic, where the degree-13 Taylor polynomial this replaced
# needed two more terms for the same (25 December 2026: the exponentials 20 % faster)
_G = (
    2.5100375832561234e-08,
    2.7620075879983367e-07,
    2.7557268480310024e-06,
    2.4801521322368692e-05,
    0.00019841269863040545,
    0.0013888888917196719,
    0.008333333333330065,
    0.041666666666624164,
    0.16666666666666669,
    0.5000000000000001,
)


@intrinsic
def as_bits(typingctx, x):
    """The int64 with the bits of the float64 x."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def from_bits(typingctx, k):
    """The float64 with the bits of the int64 k."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


g9, g8, g7, g6, g5, g4, g3, g2, g1, g0 = _G  # highest power first (Horner's scheme)
# "contract" only: a multiply and the add that takes its product may be fused into one FMA
# instruction (one rounding instead of two; 20 % less time in the pair sums); no reassociation
_jit = numba.njit(nogil=True, fastmath={"contract"}, error_model="numpy")


@_jit
def exp1(x):
    y = min(max(x, _LOW), _HIGH)
    t = y * _LOG2E + _SHIFT
    k = as_bits(t) - _SHIFT_BITS  # round(y / ln 2)
    kf = t - _SHIFT
    r = (y - kf * _LN2_HI) - kf * _LN2_LO
    p = g9
    p = p * r + g8
    p = p * r + g7
    p = p * r + g6
    p = p * r + g5
    p = p * r + g4
    p = p * r + g3
    p = p * r + g2
    p = p * r + g1
    p = p * r + g0
    p = (p * r) * r + r + 1.0
    e = p * from_bits((k + 1023) << 52)
    return 0.0 if x < _LOW else e


@_jit
def exp_array(x, out):
    for j in range(x.size):
        out[j] = exp1(x[j])


@_jit
def row_sum(v):  # sum of v, four partial sums in a fixed order
    n = v.size
    s0 = s1 = s2 = s3 = 0.0
    for j in range(n // 4):
        s0 += v[4 * j]
        s1 += v[4 * j + 1]
        s2 += v[4 * j + 2]
        s3 += v[4 * j + 3]
    for j in range(4 * (n // 4), n):
        s0 += v[j]
    return (s0 + s1) + (s2 + s3)


@_jit
def one_pair(p, a, b, left, rightT, beta, Kinv, Z, grad, sum_A, r, c, ZaAZb):
    n, m = left.shape[1], left.shape[2]
    D = Z.shape[2]
    own = a == b
    row0, row1 = np.empty(n), np.empty(n)
    cs = np.zeros(n)  # column sums (of the upper triangle, diagonal included, for a diagonal pair)
    rs = np.zeros(n)  # row sums (of the strict upper triangle, for a diagonal pair)
    Sz = np.zeros((D, n))  # sum_i A_ij Za_i (the upper triangle, diagonal included)
    M = np.zeros((D, D))  # sum_i A_ii Za_i Za_i^T (diagonal pair)
    Lp, RT, ba, bb, Ka, za, zb = left[p], rightT[p], beta[a], beta[b], Kinv[a], Z[a], Z[b]
    for i in range(0, n, 2):
        # rows i and k = i + 1 of A together (k = i again past the last row, then dropped), so
        # that each load of rightT, the column sums and Sz serves two rows; from column j0 on
        # (a diagonal pair: the upper triangle of row i; row k's entry in column i, below the
        # diagonal, is set to 0), in views that start at 0, so that the loops are vectorised
        k = min(i + 1, n - 1)
        j0 = i if own else 0
        L = n - j0
        v, w, bbv, csv = row0[j0:], row1[j0:], bb[j0:], cs[j0:]
        # log Q_ij = left_i . rightT[:, j], whose last two terms are left_iD * 1 + 1 * rightT_D+1,j
        lastv, RT0 = RT[m - 1, j0:], RT[0, j0:]
        ci, ck, li, lk = Lp[i, m - 2], Lp[k, m - 2], Lp[i, 0], Lp[k, 0]
        for t in range(L):
            v[t] = (ci + lastv[t]) + li * RT0[t]
            w[t] = (ck + lastv[t]) + lk * RT0[t]
        for d in range(1, m - 2):
            li, lk, RTd = Lp[i, d], Lp[k, d], RT[d, j0:]
            for t in range(L):
                v[t] += li * RTd[t]
                w[t] += lk * RTd[t]
        bi, bk = ba[i], ba[k]
        if own:
            Kvi, Kvk = Ka[i, j0:], Ka[k, j0:]
            for t in range(L):
                v[t] = (bi * bbv[t] - Kvi[t]) * exp1(v[t])
                w[t] = (bk * bbv[t] - Kvk[t]) * exp1(w[t])
            w[0] = 0.0  # A_ki, below the diagonal
        else:
            for t in range(L):
                v[t] = (bi * bbv[t]) * exp1(v[t])
                w[t] = (bk * bbv[t]) * exp1(w[t])
        if k == i:  # past the last row
            for t in range(L):
                w[t] = 0.0
        for t in range(L):  # rows of A: into the sums
            csv[t] += v[t] + w[t]
        if own:  # A_ii once; the strict upper triangle stands for both halves
            rs[i] = row_sum(v[1:])
            if k != i:
                rs[k] = row_sum(w[2:])
        else:
            rs[i] = row_sum(v)
            if k != i:
                rs[k] = row_sum(w)
        if grad:
            if own:
                Aii, Akk = v[0], (w[1] if k != i else 0.0)
                for e in range(D):
                    for f in range(D):
                        M[e, f] += Aii * (za[i, e] * za[i, f]) + Akk * (za[k, e] * za[k, f])
            for e in range(D):
                zie, zke, Sze = za[i, e], za[k, e], Sz[e, j0:]
                for t in range(L):
                    Sze[t] += zie * v[t] + zke * w[t]
    if own:  # full row sums = column sums of the upper part + strict row sums
        for i in range(n):
            rs[i] += cs[i]
            cs[i] = rs[i]
    sum_A[p] = row_sum(rs)
    if not grad:
        return
    r[p] = rs
    c[p] = cs
    # Za^T A Zb = sum_j (sum_i A_ij Za_i) Zb_j^T   (diagonal pair: U + U^T - M, U the upper part)
    U = np.zeros((D, D))
    for e in range(D):
        for f in range(D):
            s = 0.0
            for j in range(n):
                s += Sz[e, j] * zb[j, f]
            U[e, f] = s
    if own:
        for e in range(D):
            for f in range(D):
                ZaAZb[p, e, f] = (U[e, f] + U[f, e]) - M[e, f]
    else:
        ZaAZb[p] = U


@_jit
def pairs(ps, ia, ib, left, rightT, beta, Kinv, Z, grad, sum_A, r, c, ZaAZb):
    """The sums of the output pairs ``ps`` (a thread's share) into their rows of the outputs.

    ``ia, ib`` (P,) the pairs' outputs a <= b; ``left`` (P, n, D + 2) and ``rightT``
    (P, D + 2, n) the factors of log Q_ij = left_i . rightT[:, j] (:func:`front`); ``beta``
    (E, n), ``Kinv`` (E, n, n), ``Z`` (E, n, D) rows Lambda_a^-1 nu_i.  Row p of ``sum_A``
    (P,), ``r``, ``c`` (P, n) and ``ZaAZb`` (P, D, D) gets sum(A), A 1, A^T 1 and Za^T A Zb of
    pair p (the last three only with ``grad``).
    """
    for k in range(ps.size):
        p = ps[k]
        one_pair(p, ia[p], ib[p], left, rightT, beta, Kinv, Z, grad, sum_A, r, c, ZaAZb)


def exp(x: np.ndarray) -> np.ndarray:
    """The kernels' exponential of a float64 array (within 2 ulp of ``numpy.exp``; 0 below
    -708).  Exposed for its test."""
    x = np.ascontiguousarray(x, dtype=float)
    out = np.empty_like(x)
    exp_array(x.reshape(-1), out.reshape(-1))
    return out


# -- the whole of moment matching, around the pair sums ------------------------------------------
# The NumPy path spends, at the sizes PILCO uses, as much time in its small steps (inverses of
# D x D matrices, the (E, n, D) products, the derivatives' D^3 tensors: about a hundred numpy
# calls, each a few microseconds) as in the pair sums.  Here the steps before the pair sums
# (``front``) and after them (``back``) are compiled loops too, in the order of the NumPy code
# in :func:`pegtutor.moment_matching.moment_match_unchecked`, whose comments name the equations.


@_jit
def inv_logdet(A):
    """The inverse of a small square matrix and log|det A| (Gauss-Jordan elimination with
    partial pivoting; loops, not LAPACK, which would take seconds more to compile)."""
    D = A.shape[0]
    M = A.copy()
    inv = np.eye(D)
    logdet = 0.0
    for k in range(D):
        piv = k
        for i in range(k + 1, D):
            if abs(M[i, k]) > abs(M[piv, k]):
                piv = i
        if piv != k:
            for j in range(D):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
                inv[k, j], inv[piv, j] = inv[piv, j], inv[k, j]
        d = M[k, k]
        logdet += np.log(abs(d))
        for j in range(D):
            M[k, j] /= d
            inv[k, j] /= d
        for i in range(D):
            if i != k:
                f = M[i, k]
                if f != 0.0:
                    for j in range(D):
                        M[i, j] -= f * M[k, j]
                        inv[i, j] -= f * inv[k, j]
    return inv, logdet


@_jit
def mat(A, B):  # A @ B for small matrices (loops: no BLAS call to compile)
    out = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


@_jit
def front(X, m, S, beta, ell2, sf, ia, ib):
    n, D = X.shape
    E, Pn = beta.shape[0], ia.size
    nu = np.empty((n, D))
    for i in range(n):
        for k in range(D):
            nu[i, k] = X[i, k] - m[k]
    P = np.empty((E, D, D))
    nuP = np.empty((E, n, D))
    w = np.empty((E, n))
    mean, Pg = np.zeros(E), np.zeros((E, D))
    for a in range(E):  # mean and input-output covariance (Eq 3-16)
        A = S.copy()
        logl = 0.0
        for k in range(D):
            A[k, k] += ell2[a, k]
            logl += np.log(ell2[a, k])
        Pa, logdet_A = inv_logdet(A)
        Pa = 0.5 * (Pa + Pa.T)
        P[a] = Pa
        logdet_B = logdet_A - logl  # log|S Lambda^-1 + I|
        scale = sf[a] * np.exp(-0.5 * logdet_B)
        for i in range(n):
            quad = 0.0
            for k in range(D):
                s = 0.0
                for l in range(D):
                    s += nu[i, l] * Pa[l, k]
                nuP[a, i, k] = s
                quad += s * nu[i, k]
            w[a, i] = beta[a, i] * (scale * np.exp(-0.5 * quad))
            mean[a] += w[a, i]
        g = np.zeros(D)
        for i in range(n):
            for k in range(D):
                g[k] += w[a, i] * nu[i, k]
        for k in range(D):
            s = 0.0
            for l in range(D):
                s += Pa[k, l] * g[l]
            Pg[a, k] = s
    cross_cov = mat(S, Pg.T)  # (D, E)
    # covariance (Eq 3-17): the factors of log Q_ij of every output pair a <= b
    Z = np.empty((E, n, D))
    logk = np.empty((E, n))
    for a in range(E):
        for i in range(n):
            s = 0.0
            for k in range(D):
                z = nu[i, k] / ell2[a, k]
                Z[a, i, k] = z
                s += z * nu[i, k]
            logk[a, i] = np.log(sf[a]) - 0.5 * s
    Lab = np.empty((Pn, D))
    Rinv = np.empty((Pn, D, D))
    left = np.empty((Pn, n, D + 2))
    rightT = np.empty((Pn, D + 2, n))
    for p in range(Pn):
        a, b = ia[p], ib[p]
        R = np.empty((D, D))
        for k in range(D):
            Lab[p, k] = 1.0 / ell2[a, k] + 1.0 / ell2[b, k]
        for k in range(D):
            for l in range(D):
                R[k, l] = S[k, l] * Lab[p, l] + (1.0 if k == l else 0.0)
        Ri, logdet_R = inv_logdet(R)
        Rinv[p] = Ri
        T = mat(Ri, S)
        T = 0.5 * (T + T.T)  # R^-1 S, symmetric
        half_logdet_R = 0.5 * logdet_R
        for i in range(n):
            qa = qb = 0.0
            for k in range(D):
                ta = tb = 0.0
                for l in range(D):
                    ta += Z[a, i, l] * T[l, k]
                    tb += Z[b, i, l] * T[l, k]
                left[p, i, k] = ta
                qa += ta * Z[a, i, k]
                qb += tb * Z[b, i, k]
                rightT[p, k, i] = Z[b, i, k]
            left[p, i, D] = logk[a, i] + 0.5 * qa - half_logdet_R
            left[p, i, D + 1] = 1.0
            rightT[p, D, i] = 1.0
            rightT[p, D + 1, i] = logk[b, i] + 0.5 * qb
    return nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, left, rightT


@_jit
def back(
    nu,
    S,
    P,
    nuP,
    w,
    mean,
    Pg,
    cross_cov,
    Z,
    Lab,
    Rinv,
    ia,
    ib,
    sum_A,
    r,
    c,
    ZaAZb,
    ell2,
    gain,
    cross,
):
    """The derivatives of the moments (the NumPy path's ``# ---- derivatives`` section)."""
    n, D = nu.shape
    E, Pn = mean.size, ia.size
    # mean: d mu/dm = P g;  d mu/dS = 1/2 (P G P - mu P),  G = sum_i w_i nu_i nu_i^T
    G = np.zeros((E, D, D))
    third = np.zeros((E, D, D, D))  # 1/2 sum_i w_i (P nu_i)^(x3)
    for a in range(E):  # both symmetric: made for k <= l <= q, then copied
        for i in range(n):
            wi = w[a, i]
            for k in range(D):
                wk = wi * nu[i, k]
                hk = 0.5 * wi * nuP[a, i, k]
                for l in range(k, D):
                    G[a, k, l] += wk * nu[i, l]
                    hkl = hk * nuP[a, i, l]
                    for q in range(l, D):
                        third[a, k, l, q] += hkl * nuP[a, i, q]
        for k in range(D):
            for l in range(k, D):
                G[a, l, k] = G[a, k, l]
                for q in range(l, D):
                    t = third[a, k, l, q]
                    third[a, k, q, l] = t
                    third[a, l, k, q] = t
                    third[a, l, q, k] = t
                    third[a, q, k, l] = t
                    third[a, q, l, k] = t
    dmean_dS = np.empty((E, D, D))
    for a in range(E):
        PGP = mat(mat(P[a], G[a]), P[a])
        for k in range(D):
            for l in range(D):
                dmean_dS[a, k, l] = 0.5 * (PGP[k, l] - mean[a] * P[a, k, l])
    dcross_dS = np.empty((0, 0, 0, 0))
    dcross_dm3 = np.empty((0, 0, 0))
    if cross:  # cross-covariance C_a = S P_a g_a
        dcross_dm3 = np.empty((D, E, D))
        dcross_dS = np.empty((D, E, D, D))
        for a in range(E):
            GP = mat(G[a], P[a])
            for k in range(D):
                GP[k, k] -= mean[a]
            SPG = mat(mat(S, P[a]), GP)
            for k in range(D):
                for l in range(D):
                    dcross_dm3[k, a, l] = SPG[k, l]
            for k in range(D):
                for l in range(D):
                    for q in range(D):
                        t2 = 0.0
                        for j in range(D):
                            t2 += S[k, j] * third[a, j, l, q]
                        dcross_dS[k, a, l, q] = t2 - 0.5 * cross_cov[k, a] * P[a, l, q]
            for k in range(D):  # term1, then symmetrised in the last two axes
                for l in range(D):
                    for q in range(D):
                        t1 = 0.5 * (
                            ell2[a, k] * P[a, k, l] * Pg[a, q] + ell2[a, k] * P[a, k, q] * Pg[a, l]
                        )
                        dcross_dS[k, a, l, q] += t1
            for k in range(D):
                for l in range(D):
                    for q in range(l, D):
                        s = 0.5 * (dcross_dS[k, a, l, q] + dcross_dS[k, a, q, l])
                        dcross_dS[k, a, l, q] = s
                        dcross_dS[k, a, q, l] = s
    # covariance: d E_ab/dm = R^-T sum_ij A_ij z_ij;
    # d E_ab/dS = 1/2 R^-T (sum_ij A_ij z_ij z_ij^T) R^-1 - 1/2 sum(A) Lab R^-1
    dcov_dm = np.empty((E, E, D))
    dcov_dS = np.empty((E, E, D, D))
    for p in range(Pn):
        a, b = ia[p], ib[p]
        Az = np.zeros(D)
        Mzz = np.zeros((D, D))  # sum_i r_i za_i za_i^T + c_i zb_i zb_i^T: symmetric, k <= l
        for i in range(n):
            ri, ci = r[p, i], c[p, i]
            for k in range(D):
                zak, zbk = Z[a, i, k] * ri, Z[b, i, k] * ci
                Az[k] += zak + zbk
                for l in range(k, D):
                    Mzz[k, l] += zak * Z[a, i, l] + zbk * Z[b, i, l]
        for k in range(D):
            for l in range(k, D):
                Mzz[l, k] = Mzz[k, l]
        Mzz += ZaAZb[p] + ZaAZb[p].T
        Ri = Rinv[p]
        dS = 0.5 * mat(mat(Ri.T, Mzz), Ri)
        for k in range(D):
            s = 0.0
            for l in range(D):
                s += Ri[l, k] * Az[l]
                dS[k, l] -= 0.5 * sum_A[p] * (Lab[p, k] * Ri[k, l])
            dcov_dm[a, b, k] = s
            dcov_dm[b, a, k] = s
        dcov_dS[a, b] = dS
        dcov_dS[b, a] = dS
    for a in range(E):  # minus d(mu_a mu_b); then symmetrised
        for b in range(E):
            for k in range(D):
                dcov_dm[a, b, k] -= mean[a] * Pg[b, k] + mean[b] * Pg[a, k]
                for l in range(D):
                    dcov_dS[a, b, k, l] -= mean[a] * dmean_dS[b, k, l] + mean[b] * dmean_dS[a, k, l]
            for k in range(D):
                for l in range(k, D):
                    s = 0.5 * (dcov_dS[a, b, k, l] + dcov_dS[a, b, l, k])
                    dcov_dS[a, b, k, l] = s
                    dcov_dS[a, b, l, k] = s
    dgain_dm = np.empty((0, 0, 0))
    dgain_dS = np.empty((0, 0, 0, 0))
    if gain:  # K_a = P_a g_a: dK/dm = P G P - mu P; dK/dS = the three terms of gp_gain
        dgain_dm = np.empty((D, E, D))
        dgain_dS = np.empty((D, E, D, D))
        for a in range(E):
            for k in range(D):
                for l in range(D):
                    dgain_dm[k, a, l] = 2.0 * dmean_dS[a, k, l]
                    for q in range(D):
                        dgain_dS[k, a, l, q] = (
                            -0.5 * (P[a, k, l] * Pg[a, q] + P[a, k, q] * Pg[a, l])
                            + third[a, k, l, q]
                            - 0.5 * Pg[a, k] * P[a, l, q]
                        )
    for a in range(E):  # d mu/dS, symmetrised
        for k in range(D):
            for l in range(k, D):
                s = 0.5 * (dmean_dS[a, k, l] + dmean_dS[a, l, k])
                dmean_dS[a, k, l] = s
                dmean_dS[a, l, k] = s
    return dmean_dS, dcov_dm, dcov_dS, dcross_dm3, dcross_dS, dgain_dm, dgain_dS


def pair_sums(ia, ib, left, rightT, beta, Kinv, Z, grad: bool, threads: int = 1) -> tuple:
    """``(sum_A, r, c, ZaAZb)`` of every output pair (:func:`pairs`' outputs, its arguments'
    shapes), the pairs shared among ``threads`` threads (every t-th pair a thread; each pair's
    sums made by one thread in one order, so the numbers do not depend on ``threads``)."""
    Pn, n, D = ia.size, left.shape[1], Z.shape[2]
    sum_A = np.empty(Pn)
    r, c = np.empty((Pn, n)), np.empty((Pn, n))
    ZaAZb = np.empty((Pn, D, D))
    t = max(1, min(int(threads), Pn))
    shares = [np.arange(k, Pn, t, dtype=np.int64) for k in range(t)]  # one share: this thread
    thread_map(
        lambda ps: pairs(ps, ia, ib, left, rightT, beta, Kinv, Z, grad, sum_A, r, c, ZaAZb),
        shares,
    )
    return sum_A, r, c, ZaAZb


def moment_match(gp, X, m, S, noise, grad, gain=False, cross=True, threads=1) -> dict:
    """:func:`pegtutor.moment_matching.moment_match_unchecked` by compiled loops: the same
    arguments; the fields of its :class:`pegtutor.moment_matching.MomentMatch` (to rounding),
    as a dict.

    Three compiled calls: :func:`front` (the mean, the input-output covariance and the factors
    of every pair's log Q), the pair sums (:func:`pairs`, the pairs shared among ``threads``
    threads, each pair's sums made by one thread in one order) and :func:`back` (the
    covariance's derivatives and the rest).
    """
    beta, Kinv = np.ascontiguousarray(gp.beta_), np.ascontiguousarray(gp.Kinv_)
    E = beta.shape[0]
    ell2 = np.ascontiguousarray(gp.lengthscales**2, dtype=float).reshape(E, -1)
    sf = np.ascontiguousarray(gp.signal_var, dtype=float).reshape(E)
    ia, ib = (np.ascontiguousarray(v, dtype=np.int64) for v in np.triu_indices(E))
    X = np.ascontiguousarray(X)  # read-only, as a GP keeps it (and as the fused step passes it)
    m, S = as_kernel_array(m), as_kernel_array(S)  # writable: a read-only one compiles again
    nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, left, rightT = front(
        X, m, S, beta, ell2, sf, ia, ib
    )
    grad = bool(grad)
    sum_A, r, c, ZaAZb = pair_sums(ia, ib, left, rightT, beta, Kinv, Z, grad, threads)
    cov = np.empty((E, E))
    second = sum_A + np.where(ia == ib, sf[ia], 0.0)  # E[f_a f_b] + delta_ab E[var_a]
    cov[ia, ib] = second
    cov[ib, ia] = second
    cov -= np.outer(mean, mean)
    if noise:
        cov[np.diag_indices(E)] += gp.noise_var
    out = {"mean": mean, "cov": cov, "cross_cov": cross_cov, "gain": Pg.T}
    if not grad:
        return out
    dmean_dS, dcov_dm, dcov_dS, dcross_dm, dcross_dS, dgain_dm, dgain_dS = back(
        nu, S, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2,
        bool(gain), bool(cross),
    )  # fmt: skip
    out.update(dmean_dm=Pg, dmean_dS=dmean_dS, dcov_dm=dcov_dm, dcov_dS=dcov_dS)
    if gain:
        out.update(dgain_dm=dgain_dm, dgain_dS=dgain_dS)
    if cross:
        out.update(dcross_dm=dcross_dm, dcross_dS=dcross_dS)
    return out
