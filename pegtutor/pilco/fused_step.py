"""One step of long-term prediction, with its derivatives, in a few compiled calls.

:func:`pegtutor.pilco.propagation.propagate` makes, on the compiled kernels, six compiled
calls a step with angles (the swing-ups': the angles' moments, the policy's, the three of
moment matching and the chain rule; four without angles, the arm's).  Between them sit about
forty small numpy calls and the arguments' checks at each call's entry: at the course's sizes
(n = 40 to 200 points) as much time as the kernels themselves, and all of it holding the GIL,
so that two policy searches side by side (:func:`pegtutor.pilco.optimise_policy`) waited on
each other.  :func:`angles_step` and :func:`plain_step` make the same step with the same
kernels, called from compiled code, in the order of
:func:`pegtutor.pilco.propagation._propagate_angles` and
:func:`pegtutor.pilco.propagation.propagate_unchecked`, whose comments name the equations; the
few products between them (``Cov[z_p]^-1 Cov[z_p, u]`` and the covariances built from it) are
loops, so the numbers agree with the six-call step to rounding (``tests/test_fused_step.py``).
Where a step's pair sums stay on one thread (below
:data:`pegtutor.moment_matching.THREADS_FROM_N` points, on one thread, or inside one of several
searches side by side, :func:`pegtutor.parallel.current_threads`), the step is one compiled
call (:func:`angles_whole`, :func:`plain_whole`): no Python, and so no GIL, between its
kernels.  Otherwise it is three compiled calls around the pair sums, which
:func:`pegtutor.mm_kernels.pair_sums` shares among the threads as moment matching does: up to
the joint Gaussian of (input, u), moment matching's front, then the rest (moment matching's
back, Eq 3-13, 3-14 and the chain rule).  Both ways call the same kernels in the same order,
and each pair is summed by one thread in one order, so the numbers are the same, bit for bit,
on any number of threads.

Where every step of a rollout would be one compiled call and its cost has a kernel (a tip cost
or a sum of bumps), :func:`rollout_whole_for` makes the whole rollout, costs and Eq 3-19's sum
included, one compiled call as well, with the same kernels in the order of the rollout's own
loop (:func:`pegtutor.pilco.propagation.rollout`), so the same numbers, bit for bit.

The step is taken where it can be: a GP model (full or sparse), a policy with a compiled kernel
(:class:`pegtutor.policies.RBFPolicy`, :class:`pegtutor.policies.GPMeanPolicy`), a gradient
asked for, and joint and next covariances that the six-call step would take as they are
(positive semi-definite within ``SYMMETRY_TOL``, tested by a Cholesky factorisation of the
covariance plus ``SYMMETRY_TOL max|S| I``).  Anything else (a covariance that rounding left a
little indefinite, which the six-call step lifts with a warning, or a dimension that does not
match, which it names) returns None, and the caller takes the six-call step.  Chosen with the
other compiled kernels, ``PEGTUTOR_KERNELS=compiled``
(:func:`pegtutor.numerics.compiled_kernels`).
"""

from __future__ import annotations

import numba
import numpy as np

from pegtutor.angles import _angle_array, input_dims
from pegtutor.gp import GPModel
from pegtutor.mm_kernels import back, front, inv_logdet, pair_sums, pairs
from pegtutor.moment_matching import THREADS_FROM_N
from pegtutor.parallel import current_threads
from pegtutor.pilco.chain_kernels import angles_chain, cost_chain, gemm, plain_chain
from pegtutor.policy_kernels import policy_moments
from pegtutor.step_kernels import as_kernel_array, bump_sum, tip_cost, trig_moments
from pegtutor.validation import SYMMETRY_TOL

__all__ = ["angles_step", "plain_step", "rollout_whole_for"]

_jit = numba.njit(nogil=True, fastmath=False, error_model="numpy")
# the flags the kernels below pass on: numpy bools, not the literals True and False, because numba
# compiles a kernel called from compiled code with a literal once more for that literal (and
# again for the plain bool a call from Python passes), which doubled the time to compile
YES, NO = np.bool_(True), np.bool_(False)


@_jit
def semidefinite(A):
    """True if the symmetric ``A``'s smallest eigenvalue is at least ``-SYMMETRY_TOL max|A|``
    (the test of :func:`pegtutor.pilco.propagation._lift_rounding`, which takes such an ``A``
    as it is): the Cholesky factorisation of ``A + SYMMETRY_TOL max|A| I`` succeeds (all its
    pivots are positive)."""
    n = A.shape[0]
    lift = 0.0
    for i in range(n):
        for j in range(n):
            lift = max(lift, abs(A[i, j]))
    lift *= SYMMETRY_TOL
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j] + lift
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # (NaN too)
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@_jit
def symmetrised(A):  # (A + A^T) / 2, as numpy computes it
    n = A.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = (A[i, j] + A[j, i]) / 2
    return out


@_jit
def ia_ib(E):  # the output pairs a <= b, row by row (numpy's triu_indices(E))
    Pn = E * (E + 1) // 2
    ia = np.empty(Pn, dtype=np.int64)
    ib = np.empty(Pn, dtype=np.int64)
    p = 0
    for a in range(E):
        for b in range(a, E):
            ia[p], ib[p] = a, b
            p += 1
    return ia, ib


@_jit
def angles_joint(m, S, A, ip, C, Y, ell, jac, amp, code):
    """Steps 1 and 2 of the step with angles, and the joint Gaussian of x~ = (z_p, u):
    ``(trig, pol, Spr, Kp, Szx, Cxu, mt, St)``, ``trig`` the four Jacobians of the angles'
    moments, ``pol`` the policy's moments and its nine Jacobians."""
    D = m.shape[0]
    Dp = ip.size
    # 1. z = (x, sin x_A, cos x_A) and the part z_p the policy and the GP read
    mz, Sz, tdm_m, tdm_S, tdc_m, tdc_S = trig_moments(m, S, A, YES)
    mp = np.empty(Dp)
    Sp = np.empty((Dp, Dp))
    Szx = np.empty((D, Dp))  # Cov[x, z_p]
    for u in range(Dp):
        mp[u] = mz[ip[u]]
        for v in range(Dp):
            Sp[u, v] = Sz[ip[u], ip[v]]
        for i in range(D):
            Szx[i, u] = Sz[i, ip[u]]
    # 2. the policy's moments, and Cov[x, u] = Cov[x, z_p] Cov[z_p]^-1 Cov[z_p, u] (ridged)
    pol = policy_moments(C, Y, ell, jac, amp, code, mp, Sp, YES)
    top = Sp[0, 0]
    for u in range(1, Dp):
        top = max(top, Sp[u, u])
    Spr = Sp.copy()
    for u in range(Dp):
        Spr[u, u] = Sp[u, u] + 1e-12 * top
    Kp = gemm(inv_logdet(Spr)[0], pol[2])  # (Dp, F)
    Cxu = gemm(Szx, Kp)  # (D, F)
    # 3. the joint Gaussian of x~ = (z_p, u), moment matched through the GP
    mt, St = joint_gaussian(mp, Sp, pol[0], pol[1], pol[2])
    return (tdm_m, tdm_S, tdc_m, tdc_S), pol, Spr, Kp, Szx, Cxu, mt, St


@_jit
def angles_end(
    m, S, dm, dS, trig, pol, Spr, Kp, Szx, Cxu, nu, St, P, nuP, w, mean, Pg, cross_cov, Z, Lab,
    Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2, sf, noise_var, noise, ip,
):  # fmt: skip
    """``(ok, m1, S1, dm1, dS1)`` after the pair sums: Delta's covariance, the derivatives of
    moment matching with the gain's (``back``), step 4 and the chain rule; ``ok`` False where
    the next covariance is not :func:`semidefinite`."""
    D, E, Dp = m.shape[0], mean.shape[0], ip.size
    cov = delta_cov(mean, ia, ib, sum_A, sf, noise_var, noise)
    dmean_dS, dcov_dm, dcov_dS, _, _, dK_m, dK_S = back(
        nu, St, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2,
        YES, NO,
    )  # fmt: skip
    # 4. Cov[x, Delta] = Cov[x, x~] K, and Eq 3-13, 3-14
    Dt = St.shape[0]
    K = np.empty((Dt, E))  # the gain, Pg^T
    for j in range(Dt):
        for e in range(E):
            K[j, e] = Pg[e, j]
    Cx_in = np.empty((D, Dt))  # Cov[x, (z_p, u)]
    Cx_in[:, :Dp] = Szx
    Cx_in[:, Dp:] = Cxu
    Cxd = gemm(Cx_in, K)
    m1 = m + mean
    S1 = symmetrised(S + cov + Cxd + Cxd.T)
    if not semidefinite(S1):
        return False, m, S, dm, dS
    tdm_m, tdm_S, tdc_m, tdc_S = trig
    _, _, _, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p = pol
    dm1, dS1 = angles_chain(
        dm, dS, tdm_m, tdm_S, tdc_m, tdc_S, ip, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p,
        pdx_m, pdx_S, pdx_p, Spr, Kp, Szx, Pg, dmean_dS, dcov_dm, dcov_dS, K, dK_m, dK_S, Cx_in,
    )  # fmt: skip
    return True, m1, S1, dm1, dS1


@_jit
def delta_cov(mean, ia, ib, sum_A, sf, noise_var, noise):
    """Cov[Delta] (E, E) from the pair sums: E[f_a f_b] (+ E[var_a] on the diagonal) minus the
    means' product, plus the noise variance if ``noise``."""
    E = mean.shape[0]
    cov = np.empty((E, E))
    for p in range(ia.size):
        second = sum_A[p] + (sf[ia[p]] if ia[p] == ib[p] else 0.0)
        cov[ia[p], ib[p]] = second
        cov[ib[p], ia[p]] = second
    for a in range(E):
        for b in range(E):
            cov[a, b] -= mean[a] * mean[b]
        if noise:
            cov[a, a] += noise_var[a]
    return cov


def _model(gp, policy):
    """``(policy kernel arguments, X, beta, Kinv, ell2, sf, noise_var)`` of a GP model and a
    policy with a compiled kernel; None for anything else."""
    of_policy = getattr(policy, "_kernel_args", None)
    if not isinstance(gp, GPModel) or of_policy is None:
        return None
    args = of_policy(True)  # (C, Y, ell, jac, amp, code), or None: no kernel for this policy
    if args is None:
        return None
    gp._require_data()
    X = np.ascontiguousarray(gp.weight_inputs_)  # a sparse GP's weights sit on its pseudo-inputs
    beta, Kinv = np.ascontiguousarray(gp.beta_), np.ascontiguousarray(gp.Kinv_)
    E = beta.shape[0]
    ell2 = np.ascontiguousarray(gp.lengthscales**2, dtype=float).reshape(E, -1)
    sf = np.ascontiguousarray(gp.signal_var, dtype=float).reshape(E)
    noise_var = np.ascontiguousarray(np.broadcast_to(np.asarray(gp.noise_var, float), (E,)))
    return args, X, beta, Kinv, ell2, sf, noise_var


def _moment_match_front(X, beta, Kinv, ell2, sf, mt, St):
    """Moment matching's front at the joint Gaussian and the pair sums (shared among the
    threads from THREADS_FROM_N points): ``(front's outputs but left, rightT), ia, ib, sums``."""
    ia, ib = ia_ib(beta.shape[0])
    nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, left, rightT = front(
        X, mt, St, beta, ell2, sf, ia, ib
    )
    sums = pair_sums(ia, ib, left, rightT, beta, Kinv, Z, True, _pair_threads(X))
    return (nu, St, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv), ia, ib, sums


def _pair_threads(X) -> int:
    """The threads a step's pair sums are shared among (1: the step is one compiled call)."""
    return current_threads() if X.shape[0] >= THREADS_FROM_N else 1


@_jit
def front_and_pairs(X, beta, Kinv, ell2, sf, mt, St):
    """:func:`_moment_match_front` on this thread, inside a compiled call."""
    ia, ib = ia_ib(beta.shape[0])
    nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, left, rightT = front(
        X, mt, St, beta, ell2, sf, ia, ib
    )
    Pn, n, Dt = ia.size, X.shape[0], X.shape[1]
    sum_A = np.empty(Pn)
    r = np.empty((Pn, n))
    c = np.empty((Pn, n))
    ZaAZb = np.empty((Pn, Dt, Dt))
    pairs(np.arange(Pn), ia, ib, left, rightT, beta, Kinv, Z, YES, sum_A, r, c, ZaAZb)
    return nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb


@_jit
def angles_whole(
    m, S, dm, dS, A, ip, C, Y, ell, jac, amp, code, X, beta, Kinv, ell2, sf, noise_var, noise
):
    """The step with angles as one compiled call, its pair sums on this thread:
    ``(ok, m1, S1, dm1, dS1, mean_u, cov_u)``."""
    trig, pol, Spr, Kp, Szx, Cxu, mt, St = angles_joint(m, S, A, ip, C, Y, ell, jac, amp, code)
    if not semidefinite(St):
        return False, m, S, dm, dS, pol[0], pol[1]
    nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb = front_and_pairs(
        X, beta, Kinv, ell2, sf, mt, St
    )
    ok, m1, S1, dm1, dS1 = angles_end(
        m, S, dm, dS, trig, pol, Spr, Kp, Szx, Cxu, nu, St, P, nuP, w, mean, Pg, cross_cov, Z,
        Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2, sf, noise_var, noise, ip,
    )  # fmt: skip
    return ok, m1, S1, dm1, dS1, pol[0], pol[1]


def angles_step(gp, policy, m, S, dm, dS, angle_dims, noise):
    """``(m1, S1, dm1, dS1, (mean_u, cov_u))`` of
    :func:`pegtutor.pilco.propagation.propagate_unchecked` with ``angle_dims``, to rounding:
    one compiled call (:func:`angles_whole`) where the pair sums stay on one thread, three
    around the shared pair sums otherwise; None where it does not apply (see the module), for
    the six-call step.

    ``m`` (D,), ``S`` (D, D), ``dm`` (D, P), ``dS`` (D, D, P) as the rollout holds them.
    """
    model = _model(gp, policy)
    if model is None:
        return None
    args, X, beta, Kinv, ell2, sf, noise_var = model
    D = m.shape[0]
    ip = input_dims(D, angle_dims)
    if beta.shape[0] != D or X.shape[1] != ip.size + args[1].shape[1]:
        return None  # the six-call step names what does not match
    m, S = np.ascontiguousarray(m), np.ascontiguousarray(S)
    dm, dS, A = (
        np.ascontiguousarray(dm),
        np.ascontiguousarray(dS),
        _angle_array(tuple(angle_dims), D),
    )
    if _pair_threads(X) == 1:  # one call: no Python (and no GIL) between the kernels
        ok, m1, S1, dm1, dS1, mu, Su = angles_whole(
            m, S, dm, dS, A, ip, *args, X, beta, Kinv, ell2, sf, noise_var, bool(noise)
        )
        return (m1, S1, dm1, dS1, (mu, Su)) if ok else None
    trig, pol, Spr, Kp, Szx, Cxu, mt, St = angles_joint(m, S, A, ip, *args)
    if not semidefinite(St):
        return None
    mm, ia, ib, sums = _moment_match_front(X, beta, Kinv, ell2, sf, mt, St)
    ok, m1, S1, dm1, dS1 = angles_end(
        m, S, dm, dS, trig, pol, Spr, Kp, Szx, Cxu, *mm, ia, ib, *sums, ell2, sf, noise_var,
        bool(noise), ip,
    )  # fmt: skip
    return (m1, S1, dm1, dS1, (pol[0], pol[1])) if ok else None


# -- the step without angles (the arm's) ----------------------------------------------------------
# Its pair sums are shared among the threads (from THREADS_FROM_N points, as moment matching
# shares them), so the step is four compiled calls around them: the policy's moments, the joint
# Gaussian of (x, u), moment matching's front, and the rest (:func:`plain_end`), with none of the
# six-call step's numpy glue between them.


@_jit
def joint_gaussian(m, S, mu, Su, Cpu):
    """The mean (D + F,) and covariance of (x, u), ``[[S, C], [C^T, Su]]``, symmetrised."""
    D, F = m.shape[0], mu.shape[0]
    mt = np.empty(D + F)
    St0 = np.empty((D + F, D + F))
    mt[:D] = m
    mt[D:] = mu
    for u in range(D + F):
        for v in range(D + F):
            if u < D and v < D:
                St0[u, v] = S[u, v]
            elif u < D:
                St0[u, v] = Cpu[u, v - D]
            elif v < D:
                St0[u, v] = Cpu[v, u - D]
            else:
                St0[u, v] = Su[u - D, v - D]
    return mt, symmetrised(St0)


@_jit
def plain_end(
    m, S, dm, dS, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p, nu, St, P, nuP,
    w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2, sf, noise_var, noise,
):  # fmt: skip
    """``(ok, m1, S1, dm1, dS1)`` after the pair sums: the covariance of Delta, its derivatives
    (``back``), Eq 3-13, 3-14 and the chain rule; ``ok`` False where the next covariance is not
    :func:`semidefinite`."""
    D = m.shape[0]
    cov = delta_cov(mean, ia, ib, sum_A, sf, noise_var, noise)
    dmean_dS, dcov_dm, dcov_dS, dcross_dm, dcross_dS, _, _ = back(
        nu, St, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2,
        NO, YES,
    )  # fmt: skip
    m1 = m + mean
    S1 = np.empty((D, D))  # S + Cov[Delta] + Cov[x, Delta] + Cov[x, Delta]^T
    for i in range(D):
        for j in range(D):
            S1[i, j] = ((S[i, j] + cov[i, j]) + cross_cov[i, j]) + cross_cov[j, i]
    S1 = symmetrised(S1)
    if not semidefinite(S1):
        return False, m, S, dm, dS
    dm1, dS1 = plain_chain(
        dm, dS, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p,
        Pg, dmean_dS, dcov_dm, dcov_dS, dcross_dm, dcross_dS,
    )  # fmt: skip
    return True, m1, S1, dm1, dS1


@_jit
def plain_whole(m, S, dm, dS, C, Y, ell, jac, amp, code, X, beta, Kinv, ell2, sf, noise_var, noise):
    """The step without angles as one compiled call, its pair sums on this thread:
    ``(ok, m1, S1, dm1, dS1, mean_u, cov_u)``."""
    pol = policy_moments(C, Y, ell, jac, amp, code, m, S, YES)
    mt, St = joint_gaussian(m, S, pol[0], pol[1], pol[2])
    if not semidefinite(St):
        return False, m, S, dm, dS, pol[0], pol[1]
    nu, P, nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb = front_and_pairs(
        X, beta, Kinv, ell2, sf, mt, St
    )
    _, _, _, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p = pol
    ok, m1, S1, dm1, dS1 = plain_end(
        m, S, dm, dS, pdm_m, pdm_S, pdm_p, pdc_m, pdc_S, pdc_p, pdx_m, pdx_S, pdx_p, nu, St, P,
        nuP, w, mean, Pg, cross_cov, Z, Lab, Rinv, ia, ib, sum_A, r, c, ZaAZb, ell2, sf,
        noise_var, noise,
    )  # fmt: skip
    return ok, m1, S1, dm1, dS1, pol[0], pol[1]


def plain_step(gp, policy, m, S, dm, dS, noise):
    """``(m1, S1, dm1, dS1, (mean_u, cov_u))`` of
    :func:`pegtutor.pilco.propagation.propagate_unchecked` without angles, to rounding: one
    compiled call (:func:`plain_whole`) where the pair sums stay on one thread, three around
    the shared pair sums otherwise; None where it does not apply (see the module), for the
    six-call step.

    ``m`` (D,), ``S`` (D, D), ``dm`` (D, P), ``dS`` (D, D, P) as the rollout holds them.
    """
    model = _model(gp, policy)
    if model is None:
        return None
    args, X, beta, Kinv, ell2, sf, noise_var = model
    D = m.shape[0]
    if beta.shape[0] != D or X.shape[1] != D + args[1].shape[1]:
        return None  # the six-call step names what does not match
    m, S = np.ascontiguousarray(m), np.ascontiguousarray(S)
    dm, dS = np.ascontiguousarray(dm), np.ascontiguousarray(dS)
    if _pair_threads(X) == 1:  # one call: no Python (and no GIL) between the kernels
        ok, m1, S1, dm1, dS1, mu, Su = plain_whole(
            m, S, dm, dS, *args, X, beta, Kinv, ell2, sf, noise_var, bool(noise)
        )
        return (m1, S1, dm1, dS1, (mu, Su)) if ok else None
    pol = policy_moments(*args, m, S, True)  # (mu, Su, Cov[x, u], then the nine Jacobians)
    mt, St = joint_gaussian(m, S, pol[0], pol[1], pol[2])
    if not semidefinite(St):
        return None
    mm, ia, ib, sums = _moment_match_front(X, beta, Kinv, ell2, sf, mt, St)
    ok, m1, S1, dm1, dS1 = plain_end(
        m, S, dm, dS, *pol[3:], *mm, ia, ib, *sums, ell2, sf, noise_var, bool(noise)
    )
    return (m1, S1, dm1, dS1, (pol[0], pol[1])) if ok else None


# -- the whole rollout ----------------------------------------------------------------------------
# A policy search evaluates J and dJ a few hundred times, each a rollout of 40 steps.  Between
# the steps, the rollout's Python (the cost's call and its chain rule, the step's arguments, the
# lists) took 45-120 us a step, a quarter of a step at 40 points, and held the GIL, which two
# searches side by side share (at 40 points two searches on two threads did 1.38 times the work
# of one, at 120 points 1.84 times).  Where every step would be one compiled call, the rollout
# is one compiled call too (:func:`rollout_whole`): the same kernels in the same order as the
# rollout's own loop (:func:`pegtutor.pilco.propagation._rollout`), so the same numbers, bit
# for bit.  A step it declines ends the call; the rollout's loop takes the rest.

TIP_COST, BUMP_SUM = 0, 1  # the costs with a kernel


@_jit
def expected_cost(kind, m, S, A_cost, centre, W, a, Z, Ws, offset):
    """``(E[c(x)], dE/dm, dE/dS)`` of the rollout's cost at ``x ~ N(m, S)``: a tip cost
    (``kind`` TIP_COST; :func:`pegtutor.step_kernels.tip_cost`) or a sum of bumps (BUMP_SUM;
    :func:`pegtutor.step_kernels.bump_sum`)."""
    if kind == TIP_COST:
        out = tip_cost(m, S, A_cost, centre, W, YES, NO)
        return out[0], out[2], out[3]
    mean, _, dm, dS = bump_sum(m, S, a, Z, Ws, offset, YES, NO)
    return mean, dm, dS


@_jit
def rollout_whole(
    m, S, dm, dS, horizon, F, angles, A, ip, C, Y, ell, jac, amp, code, X, beta, Kinv, ell2, sf,
    noise_var, noise, kind, A_cost, centre, W, a, Z, Ws, offset,
):  # fmt: skip
    """The rollout's loop (Eq 3-7, 3-19) in one compiled call, each step :func:`angles_whole`
    (``angles``) or :func:`plain_whole`: ``(t, means, covs, cost_means, action_means,
    action_covs, dJ, m, S, dm, dS)``, ``t`` the steps taken (``horizon``, or fewer where a step
    was declined; the arrays are filled up to it, and ``m`` .. ``dS`` are the state at ``t``,
    its cost already in ``dJ``)."""
    D, P = dm.shape
    means = np.empty((horizon + 1, D))
    covs = np.empty((horizon + 1, D, D))
    cms = np.empty(horizon + 1)
    ums = np.empty((horizon, F))
    ucs = np.empty((horizon, F, F))
    dJ = np.zeros(P)
    means[0] = m
    covs[0] = S
    t = 0
    while True:
        cms[t], e_dm, e_dS = expected_cost(kind, m, S, A_cost, centre, W, a, Z, Ws, offset)
        g = cost_chain(e_dm, e_dS, dm, dS)
        for p in range(P):
            dJ[p] += g[p]
        if t == horizon:
            break
        if angles:
            ok, m1, S1, dm1, dS1, mu, Su = angles_whole(
                m, S, dm, dS, A, ip, C, Y, ell, jac, amp, code, X, beta, Kinv, ell2, sf,
                noise_var, noise,
            )  # fmt: skip
        else:
            ok, m1, S1, dm1, dS1, mu, Su = plain_whole(
                m, S, dm, dS, C, Y, ell, jac, amp, code, X, beta, Kinv, ell2, sf, noise_var, noise
            )
        if not ok:
            break
        m, S, dm, dS = m1, S1, dm1, dS1
        t += 1
        means[t] = m
        covs[t] = S
        ums[t - 1] = mu
        ucs[t - 1] = Su
    return t, means, covs, cms, ums, ucs, dJ, m, S, dm, dS


def _cost(cost, D: int) -> tuple | None:
    """``(kind, A_cost, centre, W, a, Z, Ws, offset)`` of a cost whose compiled
    ``expected_unchecked`` is one of :func:`expected_cost`'s kernels, the other kind's arrays
    empty; None for any other cost."""
    from pegtutor.angles import TipCost
    from pegtutor.costs import _BumpSum, _stacked_terms

    if isinstance(cost, TipCost) and type(cost).expected_unchecked is TipCost.expected_unchecked:
        A = _angle_array(tuple(cost.angle_dims), D)
        no_terms = (np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0, 0)), 0.0)  # a, Z, Ws, offset
        return TIP_COST, A, as_kernel_array(cost.centre), as_kernel_array(cost.W), *no_terms
    if isinstance(cost, _BumpSum) and type(cost).expected_unchecked is _BumpSum.expected_unchecked:
        no_tip = (_angle_array((), D), np.zeros(0), np.zeros((0, 0)))  # A_cost, centre, W
        return BUMP_SUM, *no_tip, *_stacked_terms(cost, D), float(cost.offset)
    return None


def rollout_whole_for(
    gp, policy, cost, m, S, dm, dS, horizon: int, angle_dims, noise
) -> tuple | None:
    """:func:`rollout_whole` of a rollout whose every step would be one compiled call (a model
    and a policy :func:`angles_step` or :func:`plain_step` takes, pair sums on one thread) and
    whose cost has a kernel (:func:`_cost`); None otherwise (the rollout's own loop).

    ``m`` (D,), ``S`` (D, D), ``dm`` (D, P) and ``dS`` (D, D, P) the start, checked.
    """
    model = _model(gp, policy)
    if model is None:
        return None
    args, X, beta, Kinv, ell2, sf, noise_var = model
    D = m.shape[0]
    ip = input_dims(D, angle_dims) if len(angle_dims) else np.zeros(0, dtype=np.int64)
    n_in = (ip.size if len(angle_dims) else D) + args[1].shape[1]
    costs = _cost(cost, D)
    if costs is None or _pair_threads(X) != 1 or beta.shape[0] != D or X.shape[1] != n_in:
        return None
    A = _angle_array(tuple(angle_dims), D)
    m, S, dm, dS = (as_kernel_array(v) for v in (m, S, dm, dS))
    return rollout_whole(
        m, S, dm, dS, int(horizon), args[1].shape[1], bool(len(angle_dims)), A, ip, *args, X,
        beta, Kinv, ell2, sf, noise_var, bool(noise), *costs,
    )  # fmt: skip
