"""Compiled kernels for moment matching's per-pair n x n sums (numba).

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

- ``exp`` is written out (``exp1``: Cody-Waite reduction by ln 2, a degree-13 Taylor
  polynomial, the power of two put into the exponent bits) so that the compiler turns a row of
  them into AVX2 vector code, about twice as fast as the C library's ``exp`` that numpy calls
  for float64 on AVX2 one value at a time (the largest part of the time).  It agrees with it
  within 1 ulp (``tests/test_mm_kernels.py``).
- every loop over a row runs over a view that starts at 0 (a loop from a runtime start keeps
  numba's negative-index checks in it, and the vectoriser out: twice the time).
- a diagonal pair (a, a) has a symmetric Q (and A): only its upper triangle is computed, half
  the exponentials of that pair (four of the ten pairs for E = 4).

Reproducibility.  Compiled without ``fastmath``: no reassociation of sums and no fused
multiply-adds (the generated code has none), so each sum is taken in the order the loops
write and every operation is an IEEE float64 one; the exponential is the polynomial above, not the C library's.  The numbers
are therefore the same on any x86-64 CPU numba compiles for (AVX2 or AVX-512 vector widths
change how many lanes run at once, not what each computes), and the same for any number of
threads (each pair's sums are made by one thread, in one order).  They differ from the NumPy
path's by rounding (a few 1e-16 relative in each term; ``tests/test_mm_kernels.py`` bounds it).

Compiling takes a few seconds (45 s on a loaded machine), paid once by each process that takes
the compiled path.  The kernels are not cached on disk: numba's cache is pickle-based, and the
course saves nothing with pickle (:func:`pegtutor.qlearning_loops.compiled_kernel` makes the same
choice).  The path is chosen by :func:`pegtutor.moment_matching.moment_match`: the NumPy one by
default, this one with ``PEGTUTOR_KERNELS=compiled``.  Not taught in a notebook: ``07_moment_matching.ipynb`` reads the NumPy path.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["exp", "pair_sums"]

# exp(x) = 2^k exp(r), x = k ln 2 + r, |r| <= ln 2 / 2 (fdlibm's split of ln 2: k ln2_hi exact)
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_SHIFT = 6755399441055744.0  # 1.5 * 2^52: x / ln 2 + _SHIFT holds round(x / ln 2) in its low bits
_SHIFT_BITS = 0x4338000000000000  # the bits of _SHIFT
_LOW, _HIGH = -708.0, 709.0  # below: 0 (exp < 3.4e-308); above: clamped (exp > 8e307)
# 1 / k! for k = 13, ..., 2 (Horner's scheme, highest power first)
_TAYLOR = tuple(1.0 / float(np.prod(np.arange(1, k + 1))) for k in range(13, 1, -1))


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


c13, c12, c11, c10, c9, c8, c7, c6, c5, c4, c3, c2 = _TAYLOR
_jit = numba.njit(nogil=True, fastmath=False, error_model="numpy")


@_jit
def exp1(x):
    y = min(max(x, _LOW), _HIGH)
    t = y * _LOG2E + _SHIFT
    k = as_bits(t) - _SHIFT_BITS  # round(y / ln 2)
    kf = t - _SHIFT
    r = (y - kf * _LN2_HI) - kf * _LN2_LO
    p = c13
    p = p * r + c12
    p = p * r + c11
    p = p * r + c10
    p = p * r + c9
    p = p * r + c8
    p = p * r + c7
    p = p * r + c6
    p = p * r + c5
    p = p * r + c4
    p = p * r + c3
    p = p * r + c2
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
    row, q = np.empty(n), np.empty(n)
    cs = np.zeros(n)  # column sums (of the upper triangle, for a diagonal pair)
    rs = np.zeros(n)  # row sums (of the strict upper triangle, for a diagonal pair)
    Sz = np.zeros((D, n))  # sum_i A_ij Za_i (strict upper triangle: i < j)
    M = np.zeros((D, D))  # sum_i A_ii Za_i Za_i^T (diagonal pair)
    Lp, RT, ba, bb, Ka, za, zb = left[p], rightT[p], beta[a], beta[b], Kinv[a], Z[a], Z[b]
    for i in range(n):
        # row i of A from column j0 on (a diagonal pair: the upper triangle), in views that
        # start at 0, so that the loops below run from 0 and are vectorised
        j0 = i if own else 0
        L = n - j0
        v, qv, bbv, csv = row[j0:], q[j0:], bb[j0:], cs[j0:]
        l0, RT0 = Lp[i, 0], RT[0, j0:]
        for t in range(L):  # log Q_ij
            v[t] = l0 * RT0[t]
        for d in range(1, m):
            ld, RTd = Lp[i, d], RT[d, j0:]
            for t in range(L):
                v[t] += ld * RTd[t]
        exp_array(v, qv)
        bi = ba[i]
        if own:
            Kv = Ka[i, j0:]
            for t in range(L):
                v[t] = (bi * bbv[t] - Kv[t]) * qv[t]
        else:
            for t in range(L):
                v[t] = (bi * bbv[t]) * qv[t]
        for t in range(L):  # row of A: into the sums
            csv[t] += v[t]
        if own:  # A_ii once; the strict upper triangle stands for both halves
            strict = v[1:]
            rs[i] = row_sum(strict)
            if grad:
                Aii = v[0]
                for e in range(D):
                    for f in range(D):
                        M[e, f] += Aii * (za[i, e] * za[i, f])
                for e in range(D):
                    zie, Sze = za[i, e], Sz[e, i + 1 :]
                    for t in range(L - 1):
                        Sze[t] += zie * strict[t]
        else:
            rs[i] = row_sum(v)
            if grad:
                for e in range(D):
                    zie, Sze = za[i, e], Sz[e]
                    for t in range(n):
                        Sze[t] += zie * v[t]
    if own:  # full row sums = column sums of the upper part + strict row sums
        for i in range(n):
            rs[i] += cs[i]
            cs[i] = rs[i]
    sum_A[p] = row_sum(rs)
    if not grad:
        return
    r[p] = rs
    c[p] = cs
    # Za^T A Zb = sum_j (sum_i A_ij Za_i) Zb_j^T   (diagonal pair: M + U + U^T)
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
                ZaAZb[p, e, f] = M[e, f] + U[e, f] + U[f, e]
    else:
        ZaAZb[p] = U


@_jit
def pairs(ps, ia, ib, left, rightT, beta, Kinv, Z, grad, sum_A, r, c, ZaAZb):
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


def pair_sums(
    ps: np.ndarray,
    ia: np.ndarray,
    ib: np.ndarray,
    left: np.ndarray,
    rightT: np.ndarray,
    beta: np.ndarray,
    Kinv: np.ndarray,
    Z: np.ndarray,
    grad: bool,
    sum_A: np.ndarray,
    r: np.ndarray,
    c: np.ndarray,
    ZaAZb: np.ndarray,
) -> None:
    """The sums of the output pairs ``ps`` into their rows of the output arrays.

    Parameters
    ----------
    ps
        (k,) int64 indices of the pairs to compute (a thread's share).
    ia, ib
        (P,) the pairs' outputs a <= b (``numpy.triu_indices(E)``).
    left, rightT
        (P, n, D + 2) and (P, D + 2, n): the augmented factors of
        :func:`pegtutor.moment_matching.moment_match_unchecked` (``rightT`` transposed), log Q_ij =
        left_i . rightT[:, j].
    beta, Kinv, Z
        (E, n) weights, (E, n, n) (K_a + sigma_a^2 I)^-1, (E, n, D) rows Lambda_a^-1 nu_i.
    grad
        Also the row sums, column sums and Za^T A Zb (else only ``sum_A``).
    sum_A, r, c, ZaAZb
        Outputs (P,), (P, n), (P, n), (P, D, D): row p gets sum(A), A 1, A^T 1, Za^T A Zb of
        pair p (``r``, ``c``, ``ZaAZb`` only with ``grad``).
    """
    pairs(
        np.ascontiguousarray(ps, dtype=np.int64),
        ia.astype(np.int64),
        ib.astype(np.int64),
        np.ascontiguousarray(left),
        np.ascontiguousarray(rightT),
        np.ascontiguousarray(beta),
        np.ascontiguousarray(Kinv),
        np.ascontiguousarray(Z),
        bool(grad),
        sum_A,
        r,
        c,
        ZaAZb,
    )
