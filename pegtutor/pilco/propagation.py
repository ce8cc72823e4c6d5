"""Long-term prediction through the GP model: one step, the horizon, and Monte Carlo beside it.

1. :func:`propagate` -- one step ``p(x_t) -> p(u_t) -> p(x_t, u_t) -> p(Delta_t) -> p(x_{t+1})``.
   The policy gives ``E[u]``, ``Cov[u]`` and ``Cov[x, u]`` (Eq 3-11 for a linear policy), which
   make the joint Gaussian ``p(x~)`` of ``x~ = (x, u)``; moment matching through the GP gives
   the mean, covariance and input-output covariance ``Cov[x~, Delta]`` of the change
   ``Delta``; then (Eq 3-13, 3-14)

       mu_{t+1} = mu_t + mu_Delta,
       Sigma_{t+1} = Sigma_t + Sigma_Delta + Cov[x_t, Delta] + Cov[Delta, x_t].

   ``Cov[x_t, Delta]`` is the first D rows of ``Cov[x~, Delta]``: exact, for any policy.
   The source's Eq 3-15, ``Cov[x, u] Sigma_u^-1 Cov[u, Delta]``, is not used.  It is not a
   special case of the exact covariance: for ``u = A x + b`` it is a rank-limited projection
   of it (rank at most F, onto what the command sees of x), exact only if Delta depends on x
   through u alone, and ``Sigma_u`` may be singular.
2. :func:`rollout` -- the horizon: ``p(x_0), ..., p(x_T)``, the expected costs
   ``E_t = E[c(x_t)]`` (Eq 3-18) and ``J = sum_t E_t`` (Eq 3-7).  With ``grad=True`` it
   carries ``d mu_t / d psi`` and ``d Sigma_t / d psi`` forward through every step by the chain
   rule and returns ``dJ/dpsi = sum_t dE_t/dmu_t dmu_t/dpsi + dE_t/dSigma_t dSigma_t/dpsi``
   (Eq 3-19, with ``psi`` for the source's theta and ``Sigma_t`` in its second term).
3. :func:`simulate_gp` -- the Monte Carlo answer that moment matching approximates.

Derivatives with respect to covariances follow the convention of :mod:`pegtutor.costs`
(symmetric, ``dF = sum_ij dF/dS_ij dS_ij``).

Taught in ``08_pilco.ipynb`` (angles in ``11_swing_up.ipynb``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dpotrf

from pegtutor import validation as check
from pegtutor.angles import (
    augment,
    check_angle_dims,
    input_dims,
    trig_moments_unchecked,
)
from pegtutor.gp import GaussianProcess, GPModel, JitterWarning, single_threaded_blas
from pegtutor.moment_matching import SYMMETRY_TOL, moment_match, moment_match_unchecked
from pegtutor.numerics import compiled_kernels
from pegtutor.policies import Policy


# -- one step -------------------------------------------------------------------------------------
def propagate(
    gp: GaussianProcess,
    policy: Policy,
    m: np.ndarray,
    S: np.ndarray,
    dm: np.ndarray | None = None,
    dS: np.ndarray | None = None,
    angle_dims: tuple[int, ...] = (),
    noise: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, tuple]:
    """One step of long-term prediction, ``N(m, S) -> N(m', S')`` (Eq 3-11, 3-13, 3-14).

    Parameters
    ----------
    gp
        The dynamics model: inputs ``(x, u)`` (D + F), outputs ``Delta = x' - x`` (D).
    policy
        The policy (its moments give ``p(u)`` and ``Cov[x, u]``).
    m, S
        Mean (D,) and covariance (D, D) of ``x_t``.
    dm, dS
        If given, ``d m / d psi`` (D, P) and ``d S / d psi`` (D, D, P); the derivatives of
        ``m'`` and ``S'`` are then returned too.
    angle_dims
        Coordinates of the state that are angles.  The policy and the GP then read
        ``(x without its angles, sin x_A, cos x_A)`` (D + k inputs, see
        :mod:`pegtutor.angles`); the GP still predicts the change of the raw state.
    noise
        True (default): the change ``Delta`` carries the GP's noise variance ``sigma_eps^2``
        on top of the model's uncertainty about the latent function (the spread of a new
        *observation*, ``moment_match(noise=True)``).  False: the latent function's only, as
        in Deisenroth's PILCO code, whose ``gp0``/``gp1`` leave the noise out: there it is
        the sensors' noise in the data, not a random force on the system.

    Returns
    -------
    m1, S1, dm1, dS1, (mean_u, cov_u)
        The next state's moments, their derivatives (None without ``dm``), and the moments
        of the command at this step.

    Notes
    -----
    The joint covariance of ``(x, u)`` and ``S1`` are exactly symmetrised; if rounding leaves
    either with a smallest eigenvalue below ``-1e-8 x max|S|`` it is lifted to zero with a
    :class:`RoundingJitterWarning` (the lift is treated as a constant in the derivatives),
    and beyond ``-ROUNDING_TOL x max|S|`` :class:`IndefiniteCovarianceError` is raised.
    Bad input (shapes, NaN, an indefinite ``S``, angles out of range) raises ValueError
    naming the argument, as in :func:`rollout`; a rollout's own steps go through
    :func:`propagate_unchecked`.
    """
    angle_dims = tuple(angle_dims)
    n_in = getattr(policy, "state_dim", None)  # what the policy reads: D + k
    m, S = check.gaussian(m, S, None if n_in is None else n_in - len(angle_dims), "m", "S")
    D = m.shape[0]
    angle_dims = check_angle_dims(angle_dims, D)
    if (dm is None) != (dS is None):
        raise ValueError("dm and dS must be given together (or neither)")
    if dm is not None:
        P = getattr(policy, "n_params", None)
        dm = check.array("dm", dm, (D, P))
        dS = check.array("dS", dS, (D, D, P))
    return propagate_unchecked(gp, policy, m, S, dm, dS, angle_dims, noise)


def propagate_unchecked(
    gp, policy, m, S, dm=None, dS=None, angle_dims=(), noise=True
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, tuple]:
    """:func:`propagate` without its input checks (called at every step of a rollout)."""
    if len(angle_dims):
        return _propagate_angles(gp, policy, m, S, dm, dS, tuple(angle_dims), noise)
    grad = dm is not None
    if grad and compiled_kernels():  # the step in four compiled calls, where it applies
        from pegtutor.pilco.fused_step import plain_step

        fused = plain_step(gp, policy, m, S, dm, dS, noise)
        if fused is not None:
            return fused
    D = m.shape[0]
    pm = _policy_moments(policy, m, S, grad)
    F = pm.mean.shape[0]
    mm = _gp_step(gp, m, S, pm, D, grad, "x", noise=noise)
    Cxd = mm.cross_cov[:D]
    m1 = m + mm.mean
    S1 = _lift_rounding(S + mm.cov + Cxd + Cxd.T, "next state's covariance")
    u_moments = (pm.mean, pm.cov)
    if not grad:
        return m1, S1, None, None, u_moments
    if compiled_kernels():  # the same chain rule as one compiled call
        from pegtutor.pilco.chain_kernels import plain_chain

        dm1, dS1 = plain_chain(*_contiguous(
            dm, dS, pm.dmean_dm, pm.dmean_dS, pm.dmean_dp, pm.dcov_dm, pm.dcov_dS, pm.dcov_dp,
            pm.dcross_dm, pm.dcross_dS, pm.dcross_dp,
            mm.dmean_dm, mm.dmean_dS, mm.dcov_dm, mm.dcov_dS, mm.dcross_dm, mm.dcross_dS,
        ))  # fmt: skip
        return m1, S1, dm1, dS1, u_moments
    # chain rule: first the command's moments as functions of psi ...
    dmu_u = _td(pm.dmean_dm, dm, 1) + _td(pm.dmean_dS, dS, 2) + pm.dmean_dp
    dSu = _td(pm.dcov_dm, dm, 1) + _td(pm.dcov_dS, dS, 2) + pm.dcov_dp
    dC = _td(pm.dcross_dm, dm, 1) + _td(pm.dcross_dS, dS, 2) + pm.dcross_dp
    P = dm.shape[1]
    dmt = np.concatenate([dm, dmu_u], axis=0)
    dSt = np.zeros((D + F, D + F, P))
    dSt[:D, :D] = dS
    dSt[:D, D:] = dC
    dSt[D:, :D] = dC.transpose(1, 0, 2)
    dSt[D:, D:] = dSu
    # ... then through moment matching ...
    dmuD = _td(mm.dmean_dm, dmt, 1) + _td(mm.dmean_dS, dSt, 2)
    dSD = _td(mm.dcov_dm, dmt, 1) + _td(mm.dcov_dS, dSt, 2)
    dCr = _td(mm.dcross_dm, dmt, 1) + _td(mm.dcross_dS, dSt, 2)
    dCxd = dCr[:D]
    # ... and through Eq 3-13, 3-14
    dm1 = dm + dmuD
    dS1 = dS + dSD + dCxd + dCxd.transpose(1, 0, 2)
    dS1 = (dS1 + dS1.transpose(1, 0, 2)) / 2
    return m1, S1, dm1, dS1, u_moments


def _propagate_angles(gp, policy, m, S, dm, dS, angle_dims, noise=True):
    """:func:`propagate` when some coordinates are angles (as Deisenroth's ``propagate``).

    1. ``z = (x, sin x_A, cos x_A)`` gets its exact mean and covariance
       (:func:`pegtutor.angles.trig_moments`) and is treated as Gaussian;
    2. the policy reads ``z_p = z[input_dims]`` and gives ``p(u)`` and ``Cov[z_p, u]``; the
       raw angles, which it does not read, covary with ``u`` through ``z_p``:
       ``Cov[z, u] = Cov[z, z_p] Cov[z_p]^-1 Cov[z_p, u]`` (exact for a Gaussian ``z``);
    3. the GP reads ``x~ = (z_p, u)``; moment matching gives ``p(Delta)`` and
       ``Cov[x, Delta] = Cov[x, x~] K`` with ``K = Cov[x~]^-1 Cov[x~, Delta]`` from
       :func:`pegtutor.angles.gp_gain` (no inverse: ``K`` is the derivative of the mean);
    4. Eq 3-13, 3-14 as without angles.

    The derivatives follow the same chain by the product rule.
    """
    grad = dm is not None
    if grad and compiled_kernels():  # the whole step as one compiled call, where it applies
        from pegtutor.pilco.fused_step import angles_step

        fused = angles_step(gp, policy, m, S, dm, dS, angle_dims, noise)
        if fused is not None:
            return fused
    D = m.shape[0]
    # a tip cost at (m, S) has just asked for the same moments: they are not computed twice
    tm = trig_moments_unchecked(m, S, angle_dims, grad=grad)
    ip = input_dims(D, angle_dims)
    mz, Sz = tm.mean, tm.cov
    mp, Sp = mz[ip], Sz[np.ix_(ip, ip)]
    pm = _policy_moments(policy, mp, Sp, grad)
    F = pm.mean.shape[0]
    Dp = ip.size
    # Cov[z_p]^-1 Cov[z_p, u]: a tiny ridge keeps the solve finite when sin/cos are nearly
    # linearly dependent (a very narrow angle distribution); it is held constant in derivatives
    ridge = 1e-12 * float(np.max(np.diag(Sp)))
    Spr = Sp + ridge * np.eye(Dp)
    Kp = np.linalg.solve(Spr, pm.cross_cov)  # (Dp, F)
    Cxu = Sz[:D, ip] @ Kp  # Cov[x, u] (D, F)
    mm = _gp_step(gp, mp, Sp, pm, D, grad, "x~", gain=True, noise=noise)
    K, dK_dm, dK_dS = mm.gain, mm.dgain_dm, mm.dgain_dS  # (Dp + F, D), with the moments
    Cx_in = np.concatenate([Sz[:D, ip], Cxu], axis=1)  # Cov[x, (z_p, u)] (D, Dp + F)
    Cxd = Cx_in @ K
    m1 = m + mm.mean
    S1 = _lift_rounding(S + mm.cov + Cxd + Cxd.T, "next state's covariance")
    u_moments = (pm.mean, pm.cov)
    if not grad:
        return m1, S1, None, None, u_moments
    if compiled_kernels():  # the same chain rule as one compiled call
        from pegtutor.pilco.chain_kernels import angles_chain

        dm1, dS1 = angles_chain(*_contiguous(
            dm, dS, tm.dmean_dm, tm.dmean_dS, tm.dcov_dm, tm.dcov_dS, ip,
            pm.dmean_dm, pm.dmean_dS, pm.dmean_dp, pm.dcov_dm, pm.dcov_dS, pm.dcov_dp,
            pm.dcross_dm, pm.dcross_dS, pm.dcross_dp, Spr, Kp, Sz[:D, ip],
            mm.dmean_dm, mm.dmean_dS, mm.dcov_dm, mm.dcov_dS, K, dK_dm, dK_dS, Cx_in,
        ))  # fmt: skip
        return m1, S1, dm1, dS1, u_moments
    P = dm.shape[1]
    dmz = _td(tm.dmean_dm, dm, 1) + _td(tm.dmean_dS, dS, 2)  # (Dz, P)
    dSz = _td(tm.dcov_dm, dm, 1) + _td(tm.dcov_dS, dS, 2)  # (Dz, Dz, P)
    dmp, dSp = dmz[ip], dSz[np.ix_(ip, ip)]
    dmu_u = _td(pm.dmean_dm, dmp, 1) + _td(pm.dmean_dS, dSp, 2) + pm.dmean_dp
    dSu = _td(pm.dcov_dm, dmp, 1) + _td(pm.dcov_dS, dSp, 2) + pm.dcov_dp
    dC = _td(pm.dcross_dm, dmp, 1) + _td(pm.dcross_dS, dSp, 2) + pm.dcross_dp  # (Dp, F, P)
    dKp = np.linalg.solve(Spr, (dC - np.einsum("ijp,jf->ifp", dSp, Kp)).reshape(Dp, -1))
    dKp = dKp.reshape(Dp, F, P)
    dSzx = dSz[:D][:, ip]  # d Cov[x, z_p] (D, Dp, P)
    dCxu = np.einsum("ijp,jf->ifp", dSzx, Kp) + np.einsum("ij,jfp->ifp", Sz[:D, ip], dKp)
    dm_in = np.concatenate([dmp, dmu_u], axis=0)
    dS_in = np.zeros((Dp + F, Dp + F, P))
    dS_in[:Dp, :Dp] = dSp
    dS_in[:Dp, Dp:] = dC
    dS_in[Dp:, :Dp] = dC.transpose(1, 0, 2)
    dS_in[Dp:, Dp:] = dSu
    dmuD = _td(mm.dmean_dm, dm_in, 1) + _td(mm.dmean_dS, dS_in, 2)
    dSD = _td(mm.dcov_dm, dm_in, 1) + _td(mm.dcov_dS, dS_in, 2)
    dK = _td(dK_dm, dm_in, 1) + _td(dK_dS, dS_in, 2)  # (Dp + F, D, P)
    dCx_in = np.concatenate([dSzx, dCxu], axis=1)
    dCxd = np.einsum("ijp,je->iep", dCx_in, K) + np.einsum("ij,jep->iep", Cx_in, dK)
    dm1 = dm + dmuD
    dS1 = dS + dSD + dCxd + dCxd.transpose(1, 0, 2)
    dS1 = (dS1 + dS1.transpose(1, 0, 2)) / 2
    return m1, S1, dm1, dS1, u_moments


# -- the horizon ----------------------------------------------------------------------------------
@dataclass
class Prediction:
    """A predicted trajectory ``p(x_0), ..., p(x_T)`` and its expected costs.

    Attributes
    ----------
    means (T+1, D), covs (T+1, D, D)
        The Gaussian state predictions.
    cost_means (T+1,), cost_vars (T+1,)
        ``E_t = E[c(x_t)]`` and ``Var[c(x_t)]``.
    action_means (T, F), action_covs (T, F, F)
        Moments of the commands.
    J
        ``sum_t E_t`` (Eq 3-7).
    dJ
        ``dJ/dpsi`` (P,) when asked for (Eq 3-19).
    """

    means: np.ndarray
    covs: np.ndarray
    cost_means: np.ndarray
    cost_vars: np.ndarray
    action_means: np.ndarray
    action_covs: np.ndarray
    J: float
    dJ: np.ndarray | None = None

    @property
    def J_sd_bound(self) -> float:
        """An upper bound on the standard deviation of ``sum_t c(x_t)``: ``sum_t sd_t``.

        (The costs at different times are correlated and their joint law is not predicted;
        the sum of standard deviations bounds the spread whatever the correlations.)
        """
        return float(np.sum(np.sqrt(np.maximum(self.cost_vars, 0.0))))


def rollout(
    gp: GaussianProcess,
    policy: Policy,
    cost,
    m0: np.ndarray,
    S0: np.ndarray,
    horizon: int,
    grad: bool = False,
    var: bool = False,
    angle_dims: tuple[int, ...] = (),
    noise: bool = True,
) -> Prediction:
    """Predict ``horizon`` steps from ``N(m0, S0)`` and sum the expected costs (Eq 3-7, 3-18, 3-19).

    ``grad`` adds ``dJ/dpsi`` with respect to ``policy.params``; ``var`` the cost variances
    (NaN otherwise); ``angle_dims`` declares angle coordinates and ``noise`` whether each
    step adds the GP's noise variance (see :func:`propagate`).  ``cost`` needs
    ``expected(m, S, grad=, var=)`` returning an :class:`pegtutor.costs.ExpectedCost`; one of
    pegtutor's costs is called through its ``expected_unchecked``, the same computation
    without re-checking moments that the rollout itself computed.
    """
    angle_dims = tuple(angle_dims)
    m, S = check.gaussian(m0, S0, policy.state_dim - len(angle_dims), "m0", "S0")
    horizon = check.integer("horizon", horizon, minimum=1)
    with single_threaded_blas():  # small matrices: threads only cost (see pegtutor.gp)
        return _rollout(gp, policy, cost, m, S, horizon, grad, var, angle_dims, bool(noise))


def _rollout(gp, policy, cost, m, S, horizon, grad, var, angle_dims, noise) -> Prediction:
    D = m.shape[0]
    P = policy.n_params
    dm = np.zeros((D, P)) if grad else None
    dS = np.zeros((D, D, P)) if grad else None
    means, covs, cms, cvs, ums, ucs = [m], [S], [], [], [], []
    dJ = np.zeros(P) if grad else None
    # the moments below are checked (m0, S0) or computed here: pegtutor's costs skip their checks
    expected = getattr(cost, "expected_unchecked", None) or cost.expected
    compiled = grad and compiled_kernels()
    if compiled:  # the cost's chain rule as the compiled rollout makes it (the same numbers)
        from pegtutor.pilco.chain_kernels import cost_chain
        from pegtutor.pilco.fused_step import rollout_whole_for

    def add_cost(m, S, dm, dS):
        e = expected(m, S, grad=grad, var=var)
        cms.append(e.mean)
        cvs.append(e.var)
        if compiled:
            return cost_chain(*_contiguous(e.dm, e.dS, dm, dS))
        if grad:
            return _td(e.dm, dm, 1) + _td(e.dS, dS, 2)
        return None

    whole = None
    if compiled and not var:  # the whole rollout in one compiled call, where it applies
        whole = rollout_whole_for(gp, policy, cost, m, S, dm, dS, horizon, angle_dims, noise)
    if whole is None:
        done = 0
        g = add_cost(m, S, dm, dS)
        if grad:
            dJ += g
    else:  # up to the step it declined, if any; this loop takes the rest
        done, means_a, covs_a, cms_a, ums_a, ucs_a, dJ, m, S, dm, dS = whole
        means, covs = list(means_a[: done + 1]), list(covs_a[: done + 1])
        cms, cvs = [float(c) for c in cms_a[: done + 1]], [float("nan")] * (done + 1)
        ums, ucs = list(ums_a[:done]), list(ucs_a[:done])
    for _ in range(done, int(horizon)):
        m, S, dm, dS, (mu_u, Su) = propagate_unchecked(gp, policy, m, S, dm, dS, angle_dims, noise)
        means.append(m)
        covs.append(S)
        ums.append(mu_u)
        ucs.append(Su)
        g = add_cost(m, S, dm, dS)
        if grad:
            dJ += g
    return Prediction(
        means=np.array(means),
        covs=np.array(covs),
        cost_means=np.array(cms),
        cost_vars=np.array(cvs),
        action_means=np.array(ums),
        action_covs=np.array(ucs),
        J=float(np.sum(cms)),
        dJ=dJ,
    )


def simulate_gp(
    gp: GaussianProcess,
    policy: Policy,
    m0: np.ndarray,
    S0: np.ndarray,
    horizon: int,
    n_particles: int = 1000,
    seed: int | None = None,
    angle_dims: tuple[int, ...] = (),
    noise: bool = True,
) -> np.ndarray:
    """Monte Carlo through the GP: particles ``x_0 ~ N(m0, S0)``, ``u = pi(x)``,
    ``Delta ~ N(mean(x, u), var(x, u) + noise)`` drawn independently at every step (without
    the GP's noise variance if not ``noise``).

    This is what moment matching approximates (:func:`rollout` with the same ``noise``);
    returns the particles, (T+1, n, D).  With ``angle_dims`` the policy and the GP read
    ``policy_input(x, angle_dims)``.
    """
    m0, S0 = check.gaussian(m0, S0, policy.state_dim - len(angle_dims), "m0", "S0")
    horizon = check.integer("horizon", horizon, minimum=1)
    n_particles = check.integer("n_particles", n_particles, minimum=1)
    rng = np.random.default_rng(check.seed("seed", seed))
    x = rng.multivariate_normal(m0, S0, size=n_particles)
    out = [x]
    for _ in range(int(horizon)):
        xi = policy_input(x, angle_dims)
        mean, v = gp.predict(np.hstack([xi, policy(xi)]), noise=bool(noise))
        x = x + mean + np.sqrt(v) * rng.standard_normal(mean.shape)
        out.append(x)
    return np.array(out)


def policy_input(x: np.ndarray, angle_dims: tuple[int, ...] = ()) -> np.ndarray:
    """What the policy and the GP read of states ``x`` (..., D): ``x`` itself, or with angles
    ``(x without its angles, sin x_A, cos x_A)`` (..., D + k)."""
    if not len(angle_dims):
        return np.asarray(x, dtype=float)
    x = np.asarray(x, dtype=float)
    return augment(x, angle_dims)[..., input_dims(x.shape[-1], angle_dims)]


# -- what one step is built from ------------------------------------------------------------------
def _gp_step(
    gp, m_in, S_in, pm, D: int, grad: bool, name: str, gain: bool = False, noise: bool = True
):
    """The GP's moment-matched change Delta at the joint Gaussian of (input, u), built from the
    input's moments and the policy's ``pm`` (with the gain's derivatives instead of the
    cross-covariance's if ``gain``; with the GP's noise variance if ``noise``); checks that
    the GP predicts D outputs."""
    mt = np.concatenate([m_in, pm.mean])
    Dp = m_in.shape[0]
    St = np.empty((mt.size, mt.size))  # [[S_in, C], [C^T, Sigma_u]]
    St[:Dp, :Dp], St[:Dp, Dp:], St[Dp:, :Dp], St[Dp:, Dp:] = (
        S_in, pm.cross_cov, pm.cross_cov.T, pm.cov
    )  # fmt: skip
    St = _lift_rounding(St, f"joint covariance of ({name}, u)")
    mm = _moment_match(gp, mt, St, grad, gain, noise)
    if mm.mean.shape != (D,):
        raise ValueError(
            f"the GP predicts {mm.mean.shape[0]} outputs but the state has {D}: it must model "
            "Delta = x_next - x"
        )
    return mm


def _policy_moments(policy, m, S, grad):
    """The policy's moments at a Gaussian that long-term prediction has checked itself
    (its unchecked path; a stand-in policy without one is asked through ``moments``)."""
    inner = getattr(policy, "moments_unchecked", None)
    return policy.moments(m, S, grad=grad) if inner is None else inner(m, S, grad)


def _moment_match(gp, m, S, grad, gain=False, noise=True):
    """Moment matching inside long-term prediction.

    The inputs here were already made exactly symmetric and checked positive semi-definite by
    :func:`_lift_rounding`, and policy search holds BLAS to one thread for the whole search
    (:func:`optimise_policy`), so this calls the core of
    :func:`pegtutor.moment_matching.moment_match` directly: without the per-call validation
    (an eigen-decomposition) and the per-call thread-pool switch (:func:`rollout` switches
    once for the whole horizon); see ``tests/benchmarks/bench_swing_up.py`` for the saving.
    """
    if not isinstance(gp, GPModel):  # not a GP: moment_match says what is wrong
        return moment_match(gp, m, S, noise=noise, grad=grad)
    gp._require_data()
    if m.shape != (gp.X_.shape[1],) or S.shape != (m.size, m.size):
        raise ValueError(
            f"the GP reads {gp.X_.shape[1]} inputs but the joint Gaussian of (x, u) has "
            f"{m.size}: the policy's and the GP's dimensions disagree"
        )
    # with the gain's derivatives (angles) the cross-covariance's are not needed
    X = gp.weight_inputs_  # a sparse GP (FITC): the same core on its pseudo-inputs
    return moment_match_unchecked(gp, X, m, S, noise, grad, gain, cross=not gain)


# A covariance built from exact moments is positive semi-definite in exact arithmetic; rounding
# can leave a smallest eigenvalue a little below zero when the matrix is nearly singular (a
# command that is almost a function of the state).  Down to -ROUNDING_TOL x max|S| that is
# treated as rounding and lifted, with a warning; anything more negative is a real error.
ROUNDING_TOL = 1e-6


class RoundingJitterWarning(JitterWarning):
    """A propagated covariance was lifted back to positive semi-definite (see ``ROUNDING_TOL``)."""


class IndefiniteCovarianceError(ValueError):
    """A propagated covariance is further from positive semi-definite than rounding explains."""


def _lift_rounding(S: np.ndarray, what: str) -> np.ndarray:
    """``S`` made exactly symmetric, and lifted by ``-lambda_min`` on the diagonal (with a
    :class:`RoundingJitterWarning`) if rounding left it outside the tolerance of
    :func:`pegtutor.moment_matching.validate_gaussian`; :class:`IndefiniteCovarianceError` if
    it is far from PSD."""
    S = (S + S.T) / 2
    scale = float(np.abs(S).max())
    # positive definite (LAPACK's Cholesky factorisation succeeds: a tenth of eigvalsh's time)
    if math.isfinite(scale) and dpotrf(S)[1] == 0:
        return S
    lam = float(np.linalg.eigvalsh(S)[0])
    if lam >= -SYMMETRY_TOL * scale:
        return S
    if lam < -ROUNDING_TOL * scale:
        raise IndefiniteCovarianceError(
            f"the {what} is not positive semi-definite: smallest eigenvalue {lam:.3g} with "
            f"max|S| = {scale:.3g}, more than rounding can explain"
        )
    warnings.warn(
        f"rounding left the {what} with eigenvalue {lam:.3g} (max|S| = {scale:.3g}); "
        f"added jitter {-lam:.2e} to its diagonal",
        RoundingJitterWarning,
        stacklevel=3,
    )
    return S - lam * np.eye(S.shape[0])


def _contiguous(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The arrays in C order and writable, copied only if they are not: the one array type the
    compiled chain rule is compiled for (the angles' moments are read-only, see
    :func:`pegtutor.angles.trig_moments_unchecked`, and would compile it a second time)."""
    return tuple(
        a if a.flags.c_contiguous and a.flags.writeable else np.array(a, order="C")
        for a in map(np.asarray, arrays)
    )


def _td(J: np.ndarray, d: np.ndarray, k: int) -> np.ndarray:
    """Contract the last ``k`` axes of a Jacobian with the first ``k`` axes of a derivative.

    The one matrix product ``np.tensordot(J, d, axes=k)`` computes (bit for bit the same
    numbers), without its argument handling, which cost four times the product itself on
    these small arrays (18 calls per step of a gradient rollout).
    """
    out, rest = J.shape[: J.ndim - k], d.shape[k:]
    flat = np.dot(J.reshape(math.prod(out), -1), d.reshape(-1, math.prod(rest)))
    return flat.reshape(out + rest)
