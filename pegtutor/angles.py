"""Angles: a state coordinate that wraps, seen through (sin, cos) with exact Gaussian moments.

A pendulum's angle theta and theta + 2 pi are the same pose, but a GP, a policy or a cost that
reads theta itself treats them as far apart.  So PILCO (as Deisenroth's code does with its
``gTrig``) lets the model, the policy and the cost read ``sin(theta)`` and ``cos(theta)``
instead.  While planning, the state is a Gaussian ``x ~ N(m, S)``; the augmented vector

    z = (x, sin x_A, cos x_A)          (x_A: the k declared angle coordinates)

is not Gaussian, but its mean and covariance are closed-form, because every entry is the
expectation of the sine or cosine of a linear form ``a^T x``:

    E[cos(a^T x)] = exp(-1/2 a^T S a) cos(a^T m),   E[sin(a^T x)] = exp(-1/2 a^T S a) sin(a^T m),

with ``a = e_i`` for the means, ``a = e_i +- e_j`` for the products (``sin_i sin_j =
1/2 (cos(theta_i - theta_j) - cos(theta_i + theta_j))`` and so on), and Stein's lemma
``Cov[x, f(x)] = S E[grad f]`` for the covariance of x with the new entries:
``Cov[x, sin x_i] = S e_i E[cos x_i]``, ``Cov[x, cos x_i] = -S e_i E[sin x_i]``.  Moment
matching then treats ``z`` as Gaussian with exactly these moments.

The derivatives of all of them with respect to ``m`` and ``S`` are analytic (``d/dm`` of
``E[cos(a^T x)]`` is ``-a`` times the expectation of the sine, ``d/dS`` is ``-1/2 a a^T`` times
the expectation itself) and follow :mod:`pegtutor.costs`' convention for covariances
(symmetric, ``dF = sum_ij dF/dS_ij dS_ij``).

Also here: :class:`TipCost`, the saturating cost on a point that is a linear function of the
augmented state (a pendulum's tip), with its expectation as in Deisenroth's ``loss_cp``.

Taught in ``11_swing_up.ipynb``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pegtutor import validation as check
from pegtutor.costs import ExpectedCost, expected_bump_product, expected_bump_unchecked
from pegtutor.moment_matching import moment_match_unchecked
from pegtutor.numerics import compiled_kernels

__all__ = [
    "TipCost",
    "TrigMoments",
    "augment",
    "check_angle_dims",
    "gp_gain",
    "input_dims",
    "plot_trig_gaussian",
    "trig_moments",
    "trig_moments_unchecked",
]


def check_angle_dims(angle_dims: Sequence[int] | None, D: int) -> tuple[int, ...]:
    """``angle_dims`` as a sorted tuple of distinct indices in ``[0, D)``; ValueError otherwise."""
    if angle_dims is None:
        return ()
    dims = tuple(check.integer("angle_dims", i) for i in np.atleast_1d(angle_dims))
    if len(set(dims)) != len(dims) or any(i < 0 or i >= D for i in dims):
        raise ValueError(f"angle_dims must be distinct indices in [0, {D}), got {angle_dims}")
    return tuple(sorted(dims))


def augment(x: np.ndarray, angle_dims: Sequence[int]) -> np.ndarray:
    """``z = (x, sin x_A, cos x_A)`` for states ``x`` of shape (..., D); returns (..., D + 2k)."""
    x = np.asarray(x, dtype=float)
    a = list(angle_dims)
    return np.concatenate([x, np.sin(x[..., a]), np.cos(x[..., a])], axis=-1)


def input_dims(D: int, angle_dims: Sequence[int]) -> np.ndarray:
    """Indices into ``z`` of what the policy and the GP read: the coordinates of ``x`` that are
    not angles, then the sines and cosines (D + k of them)."""
    a = set(angle_dims)
    k = len(a)
    return np.array([i for i in range(D) if i not in a] + list(range(D, D + 2 * k)), dtype=int)


@dataclass
class TrigMoments:
    """Mean (Dz,) and covariance (Dz, Dz) of ``z = (x, sin x_A, cos x_A)``, ``Dz = D + 2k``,
    and (optionally) their derivatives: ``dmean_dm`` (Dz, D), ``dmean_dS`` (Dz, D, D),
    ``dcov_dm`` (Dz, Dz, D), ``dcov_dS`` (Dz, Dz, D, D) (symmetric convention)."""

    mean: np.ndarray
    cov: np.ndarray
    dmean_dm: np.ndarray | None = None
    dmean_dS: np.ndarray | None = None
    dcov_dm: np.ndarray | None = None
    dcov_dS: np.ndarray | None = None


def _trig_pairs(a: np.ndarray, m: np.ndarray, S: np.ndarray, grad: bool):
    """E[cos(a^T x)] and E[sin(a^T x)] for forms ``a`` (..., D), with d/dm (..., D) and d/dS
    (..., D, D) of both."""
    damp = np.exp(-0.5 * np.einsum("...i,ij,...j->...", a, S, a))
    ph = a @ m
    c, s = damp * np.cos(ph), damp * np.sin(ph)
    if not grad:
        return c, s, None, None, None, None
    aa = a[..., :, None] * a[..., None, :]
    return (
        c,
        s,
        -s[..., None] * a,
        c[..., None] * a,
        -0.5 * c[..., None, None] * aa,
        (-0.5 * s[..., None, None] * aa),
    )


def trig_moments(
    m: np.ndarray, S: np.ndarray, angle_dims: Sequence[int], grad: bool = False
) -> TrigMoments:
    """Exact mean and covariance of ``z = (x, sin x_A, cos x_A)`` for ``x ~ N(m, S)``.

    Parameters
    ----------
    m, S
        Mean (D,) and covariance (D, D) of the state.
    angle_dims
        The k angle coordinates (see :func:`check_angle_dims`).
    grad
        Also return the derivatives with respect to ``m`` and ``S``.

    Returns
    -------
    TrigMoments
        The first D entries of the mean are ``m`` and the top-left block of the covariance is
        ``S``; the rest is given in the module docstring.  Its arrays are read-only (they
        may be handed to the next call at the same Gaussian, see
        :func:`trig_moments_unchecked`): copy one to change it.

    Raises
    ------
    ValueError
        If ``m`` is not a finite (D,) vector or ``S`` not a (D, D) covariance (symmetric,
        positive semi-definite: :func:`pegtutor.validation.gaussian`).
    """
    m = check.gaussian(m, S)[0]  # an indefinite S would give |E[sin]| > 1
    S = np.asarray(S, dtype=float)  # checked, and used as given (not re-symmetrised)
    return trig_moments_unchecked(m, S, angle_dims, grad)


#: The last moments computed, ``(key, TrigMoments)``: a rollout asks for the moments at each
#: Gaussian twice, once for the cost of ``x_t`` and once for the step from it, so the second
#: call is answered from here (the same arrays, made read-only, not the same numbers again).
_LAST: tuple = (None, None)


def _moments_key(m, S, angle_dims, grad, compiled) -> tuple:
    """What makes two calls of :func:`trig_moments_unchecked` the same."""
    key = (m.shape, m.tobytes(), S.shape, S.tobytes(), tuple(angle_dims), bool(grad))
    return (*key, bool(compiled))


def _remember(key: tuple, tm: TrigMoments) -> None:
    """Keep ``tm`` (made read-only) as the moments of the call ``key``."""
    global _LAST
    for a in vars(tm).values():
        if a is not None:
            a.setflags(write=False)
    _LAST = (key, tm)  # one assignment: a thread sees the old pair or the new one


def trig_moments_unchecked(
    m: np.ndarray,
    S: np.ndarray,
    angle_dims: Sequence[int],
    grad: bool = False,
    compiled: bool | None = None,
) -> TrigMoments:
    """:func:`trig_moments` without the checks of ``m`` and ``S``: the internal API that
    propagation and :class:`TipCost` call at every step of a rollout, on moments already
    checked.  A call with the same ``m``, ``S`` (bit for bit), angles, ``grad`` and path as
    the one before it returns that call's moments, whose arrays are read-only.  ``compiled``:
    the moments by :mod:`pegtutor.step_kernels` (True) or by the NumPy code below (False);
    None: :func:`pegtutor.numerics.compiled_kernels`."""
    if compiled is None:
        compiled = compiled_kernels()
    key = _moments_key(m, S, angle_dims, grad, compiled)
    last_key, last = _LAST
    if key == last_key:
        return last
    if compiled:  # the same moments by compiled loops
        tm = _trig_moments_compiled(m, S, angle_dims, grad)
    else:
        tm = _trig_moments(m, S, angle_dims, grad)
    _remember(key, tm)
    return tm


def _trig_moments(m: np.ndarray, S: np.ndarray, angle_dims: Sequence[int], grad: bool):
    D = m.shape[0]
    A = list(check_angle_dims(angle_dims, D))
    k = len(A)
    Dz = D + 2 * k
    eye = np.eye(D)
    Ek = eye[A]  # (k, D) rows e_i
    E2 = np.concatenate([Ek, Ek])  # the angle of each of the 2k features
    # means: E[sin x_i] = exp(-S_ii / 2) sin m_i, E[cos x_i] = exp(-S_ii / 2) cos m_i
    damp = np.exp(-0.5 * S[A, A])
    ms, mc = damp * np.sin(m[A]), damp * np.cos(m[A])
    f1 = np.concatenate([ms, mc])
    coef = np.concatenate([mc, -ms])  # d E[f_p] / d m_i (Stein: Cov[x, f_p] = S e_i coef_p)
    # second moments: E[f_p f_q] from E[trig((e_i -+ e_j)^T x)] over all angle pairs
    am = Ek[:, None, :] - Ek[None, :, :]  # (k, k, D)
    ap = Ek[:, None, :] + Ek[None, :, :]
    cm, sm, cm_m, sm_m, cm_S, sm_S = _trig_pairs(am, m, S, grad)
    cp, sp, cp_m, sp_m, cp_S, sp_S = _trig_pairs(ap, m, S, grad)

    def block(cm, cp, sm, sp):  # [[sin sin, sin_i cos_j], [cos_i sin_j, cos cos]]
        ss, cc, sc = 0.5 * (cm - cp), 0.5 * (cm + cp), 0.5 * (sp + sm)
        cs = np.swapaxes(sc, 0, 1)
        return np.concatenate(
            [np.concatenate([ss, sc], axis=1), np.concatenate([cs, cc], axis=1)], axis=0
        )

    second = block(cm, cp, sm, sp)  # (2k, 2k)
    mean = np.concatenate([m, f1])
    cov = np.zeros((Dz, Dz))
    cov[:D, :D] = S
    cross = S @ (coef[:, None] * E2).T  # (D, 2k)
    cov[:D, D:] = cross
    cov[D:, :D] = cross.T
    cov[D:, D:] = second - np.outer(f1, f1)
    if not grad:
        return TrigMoments(mean, cov)
    dmean_dm = np.zeros((Dz, D))
    dmean_dS = np.zeros((Dz, D, D))
    dcov_dm = np.zeros((Dz, Dz, D))
    dcov_dS = np.zeros((Dz, Dz, D, D))
    dmean_dm[:D] = eye
    e2e2 = E2[:, :, None] * E2[:, None, :]  # (2k, D, D)
    dmean_dm[D:] = coef[:, None] * E2
    dmean_dS[D:] = -0.5 * f1[:, None, None] * e2e2
    sym_eye = 0.5 * (np.einsum("rl,cm->rclm", eye, eye) + np.einsum("rm,cl->rclm", eye, eye))
    dcov_dS[:D, :D] = sym_eye
    # Cov[x, f_p] = S[:, i_p] coef_p;  d coef/dm = -f1_p e_i, d coef/dS = -1/2 coef_p e_i e_i^T
    Si = S @ E2.T  # (D, 2k) columns S[:, i_p]
    dcross_dm = Si[:, :, None] * (-f1[:, None] * E2)[None]
    dcross_dS = np.einsum("rclm,pc,p->rplm", sym_eye, E2, coef)
    dcross_dS += Si[:, :, None, None] * (-0.5 * coef[:, None, None] * e2e2)[None]
    dcov_dm[:D, D:] = dcross_dm
    dcov_dm[D:, :D] = dcross_dm.transpose(1, 0, 2)
    dcov_dS[:D, D:] = dcross_dS
    dcov_dS[D:, :D] = dcross_dS.transpose(1, 0, 2, 3)
    d2_dm = block(cm_m, cp_m, sm_m, sp_m)  # (2k, 2k, D)
    d2_dS = block(cm_S, cp_S, sm_S, sp_S)  # (2k, 2k, D, D)
    f1_m, f1_S = dmean_dm[D:], dmean_dS[D:]
    dcov_dm[D:, D:] = d2_dm - f1_m[:, None] * f1[None, :, None] - f1[:, None, None] * f1_m[None]
    dcov_dS[D:, D:] = (
        d2_dS - f1_S[:, None] * f1[None, :, None, None] - f1[:, None, None, None] * f1_S[None]
    )
    return TrigMoments(mean, cov, dmean_dm, dmean_dS, dcov_dm, dcov_dS)


# -- the compiled path (pegtutor.step_kernels): the same numbers, the NumPy code above the oracle
@lru_cache(maxsize=64)
def _angle_array(angle_dims: tuple, D: int) -> np.ndarray:
    """The checked angle coordinates as the kernels take them (sorted, int64, read-only)."""
    A = np.array(check_angle_dims(angle_dims, D), dtype=np.int64)
    A.setflags(write=False)
    return A


def _trig_moments_compiled(m, S, angle_dims, grad: bool) -> TrigMoments:
    """:func:`_trig_moments` by :func:`pegtutor.step_kernels.trig_moments`."""
    from pegtutor import step_kernels as sk

    m, S = sk.as_kernel_array(m), sk.as_kernel_array(S)
    out = sk.trig_moments(m, S, _angle_array(tuple(angle_dims), m.shape[0]), bool(grad))
    return TrigMoments(*out) if grad else TrigMoments(*out[:2])


def _expected_cost(mean, variance, dm, dS, grad: bool) -> ExpectedCost:
    """An :class:`ExpectedCost` from a kernel's four outputs."""
    if not grad:
        return ExpectedCost(mean=float(mean), var=float(variance))
    return ExpectedCost(mean=float(mean), var=float(variance), dm=dm, dS=dS)


def _tip_expected_compiled(cost, m, S, grad: bool, var: bool) -> ExpectedCost:
    """:meth:`TipCost.expected_unchecked` by :func:`pegtutor.step_kernels.tip_cost`, moments
    included; they are kept, as :func:`trig_moments_unchecked` keeps its own, for the
    propagation step from the same Gaussian (or taken from there, if that came first)."""
    from pegtutor import step_kernels as sk

    grad, var = bool(grad), bool(var)
    m, S = sk.as_kernel_array(m), sk.as_kernel_array(S)
    centre, W = sk.as_kernel_array(cost.centre), sk.as_kernel_array(cost.W)
    key = _moments_key(m, S, cost.angle_dims, grad, True)
    last_key, last = _LAST
    if key == last_key:  # kept read-only: writable copies, the arrays the kernels compile for
        if grad:
            kept = (last.mean, last.cov, last.dmean_dm, last.dmean_dS, last.dcov_dm, last.dcov_dS)
        else:  # zero-length derivatives, as the kernels return them
            kept = (last.mean, last.cov, *(np.zeros((0,) * n) for n in (2, 3, 3, 4)))
        kept = tuple(sk.as_kernel_array(a) for a in kept)
        return _expected_cost(*sk.tip_cost_from_moments(*kept, centre, W, grad, var), grad)
    A = _angle_array(cost.angle_dims, m.shape[0])
    out = sk.tip_cost(m, S, A, centre, W, grad, var)
    _remember(key, TrigMoments(*out[4:]) if grad else TrigMoments(*out[4:6]))
    return _expected_cost(*out[:4], grad)


def gp_gain(gp, m: np.ndarray, S: np.ndarray, grad: bool = False):
    """``K = S^-1 Cov[x, f(x)]`` (D, E) of a GP at ``x ~ N(m, S)``, and its derivatives.

    By Stein's lemma ``Cov[x, f(x)] = S E[grad f]`` and ``E[grad f] = d E[f] / d m``, so
    ``K`` is the transposed derivative of the moment-matched mean (Eq 3-16):
    ``K_a = P_a g_a``, ``P_a = (S + Lambda_a)^-1``, ``g_a = sum_i beta_ai q_ai nu_i`` (the notation of
    :mod:`pegtutor.moment_matching`).  It is what carries the model's input-output covariance
    over to coordinates the GP does not read (a raw angle): ``Cov[theta, Delta] = Cov[theta, x~] K``
    when ``(theta, x~)`` is Gaussian (Deisenroth's ``gp0`` returns the same ``K``).  No inverse
    of ``S`` is needed, so it works for a singular input covariance too.

    Returns
    -------
    K (D, E), and with ``grad`` also ``dK_dm`` (D, E, D) and ``dK_dS`` (D, E, D, D) (symmetric
    convention): ``dK_a/dm = P G P - mu_a P`` with ``G = sum_i w_i nu_i nu_i^T``, and
    ``dK_a/dS = -sym(P (x) P g) + 1/2 sum_i w_i (P nu_i)^(x)3 - 1/2 (P g) (x) P``.
    """
    X = gp.weight_inputs_  # a sparse GP's weights sit on its pseudo-inputs
    m, S = check.gaussian(m, S, X.shape[1])
    mm = moment_match_unchecked(gp, X, m, S, True, grad, gain=grad)  # the same intermediates
    return mm.gain, mm.dgain_dm, mm.dgain_dS


class TipCost:
    """Saturating cost on a point that is linear in the augmented state (a pendulum's tip).

    ``c(x) = 1 - exp(-|G z - target|^2 / width^2)`` with ``z = (x, sin x_A, cos x_A)``: for a
    pendulum of length l on a cart at position x_c with angle theta, the tip is
    ``(x_c + l sin theta, -l cos theta)``, linear in ``z``.  The width follows the source's
    form (no factor 1/2, see :class:`pegtutor.costs.SaturatingCost`): Deisenroth's cart-pole
    width 0.25 in ``exp(-d^2 / (2 * 0.25^2))`` is ``width = 0.25 * sqrt(2)`` here.

    Its expectation: the cost is one minus a bump ``exp(-1/2 (z - z*)^T W (z - z*))`` with
    ``W = 2 G^T G / width^2`` (rank 2) and ``z*`` any ``z`` with ``G z* = target``; the bump's
    expectation is taken, in closed form, under the Gaussian with the exact moments of ``z``
    (:func:`trig_moments`), as Deisenroth's ``loss_cp`` does.  That is one more moment-matching
    approximation (``z`` itself is not Gaussian): close for a narrow state distribution (the
    tests check it against Monte Carlo), rougher for a wide one; its derivatives are exact.

    Parameters
    ----------
    G
        (d, D + 2k) map from the augmented state to the point.
    target
        (d,) where the point should be.
    width
        Cost width (same units as the point).
    angle_dims
        The angle coordinates of the state (D is ``G.shape[1] - 2k``).

    Taught in ``11_swing_up.ipynb``.
    """

    def __init__(self, G, target, width: float, angle_dims: Sequence[int]):
        G = np.array(G, dtype=float, ndmin=2)
        target = np.array(target, dtype=float, ndmin=1)
        k = len(tuple(angle_dims))
        D = G.shape[1] - 2 * k
        if target.shape != (G.shape[0],) or D < 1:
            raise ValueError(f"G (d, D + 2k) and target (d,) disagree: {G.shape}, {target.shape}")
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"width must be positive, got {width}")
        self.angle_dims = check_angle_dims(angle_dims, D)
        self.G, self.target, self.width, self.state_dim = G, target, float(width), D
        self.W = 2.0 * G.T @ G / self.width**2
        self.centre = np.linalg.lstsq(G, target, rcond=None)[0]
        if not np.allclose(G @ self.centre, target):
            raise ValueError("no augmented state puts the point on the target (G z = target)")

    def point(self, x: np.ndarray) -> np.ndarray:
        """The point ``G z(x)`` for states of shape (..., D)."""
        return augment(x, self.angle_dims) @ self.G.T

    def cost(self, x: np.ndarray) -> np.ndarray:
        """The cost at states ``x`` of shape (..., D); returns shape (...,).  ``ValueError``
        if ``x`` holds NaN or inf."""
        x = check.array("x", x)
        if x.ndim == 0 or x.shape[-1] != self.state_dim:
            raise ValueError(f"x must have shape (..., {self.state_dim}); got shape {x.shape}")
        d = self.point(x) - self.target
        return 1.0 - np.exp(-np.sum(d**2, axis=-1) / self.width**2)

    __call__ = cost

    def expected(
        self,
        m: np.ndarray,
        S: np.ndarray,
        grad: bool = False,
        var: bool = False,
    ) -> ExpectedCost:
        """``E[c(x)]`` for ``x ~ N(m, S)`` (Eq 3-18 on the moment-matched augmented state), with ``dm`` (D,)
        and ``dS`` (D, D) if ``grad``, and ``Var[c(x)]`` if ``var``.

        The trigonometric moments at ``(m, S)`` are those the next propagation step from
        ``(m, S)`` uses: computed once for both (see :func:`trig_moments_unchecked`).
        """
        m, S = check.gaussian(m, S, self.state_dim)
        return self.expected_unchecked(m, S, grad, var)

    def expected_unchecked(
        self,
        m: np.ndarray,
        S: np.ndarray,
        grad: bool = False,
        var: bool = False,
        compiled: bool | None = None,
    ) -> ExpectedCost:
        """:meth:`expected` without the checks of ``m`` and ``S``: what
        :func:`pegtutor.pilco.rollout` calls at every step, on moments it has computed.
        ``compiled``: computed by :mod:`pegtutor.step_kernels` (True, moments included) or by
        the NumPy code below (False); None: :func:`pegtutor.numerics.compiled_kernels`."""
        if compiled is None:
            compiled = compiled_kernels()
        if compiled:  # the same numbers by one compiled call (pegtutor.step_kernels)
            return _tip_expected_compiled(self, m, S, grad, var)
        tm = trig_moments_unchecked(m, S, self.angle_dims, grad=grad, compiled=False)
        # the augmented moments are exact and W = 2 G^T G / width^2 was made PSD in __init__
        e = expected_bump_unchecked(tm.mean, tm.cov, self.centre[None], self.W, grad, dW=None)
        b = float(e["value"][0])
        variance = float("nan")
        if var:
            b2 = expected_bump_product(tm.mean, tm.cov, self.centre, self.W, self.centre, self.W)
            variance = max(b2 - b**2, 0.0)
        if not grad:
            return ExpectedCost(mean=1.0 - b, var=variance)
        gz, gS = -e["dm"][0], -e["dS"][0]  # derivatives of 1 - b with respect to (mz, Sz)
        dm = gz @ tm.dmean_dm + np.einsum("ij,ijd->d", gS, tm.dcov_dm)
        dS = np.einsum("i,ikl->kl", gz, tm.dmean_dS) + np.einsum("ij,ijkl->kl", gS, tm.dcov_dS)
        return ExpectedCost(mean=1.0 - b, var=variance, dm=dm, dS=0.5 * (dS + dS.T))

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`from_dict` rebuilds the cost)."""
        return {
            "kind": "tip",
            "G": self.G.tolist(),
            "target": self.target.tolist(),
            "width": self.width,
            "angle_dims": list(self.angle_dims),
        }

    @classmethod
    def from_dict(cls, d: dict) -> TipCost:
        """The cost :meth:`to_dict` described."""
        return cls(d["G"], d["target"], d["width"], d["angle_dims"])


def plot_trig_gaussian(mean: float, sd: float, ax=None, n: int = 2000, seed: int = 0):
    """An angle ``theta ~ N(mean, sd^2)`` seen through ``(sin theta, cos theta)``: samples on
    the unit circle, their exact mean (inside the circle, pulled in by ``exp(-sd^2 / 2)``) and
    the 2-sd ellipse of the Gaussian with the exact covariance (what PILCO passes on).
    Returns the axes.  Taught in ``11_swing_up.ipynb``."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    if not (np.isfinite(sd) and sd >= 0):
        raise ValueError(f"sd must be >= 0, got {sd}")
    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4.5))
    th = np.random.default_rng(seed).normal(mean, sd, n)
    ax.plot(np.sin(th), np.cos(th), ".", ms=2, color="0.5", alpha=0.4, label="samples")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.sin(t), np.cos(t), color="0.8", lw=0.8)
    tm = trig_moments(np.array([mean]), np.array([[sd**2]]), (0,))
    mu, C = tm.mean[1:], tm.cov[1:, 1:]
    vals, vecs = np.linalg.eigh(C)
    vals = np.maximum(vals, 0.0)
    angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    ax.add_patch(
        Ellipse(mu, *(4 * np.sqrt(vals[::-1])), angle=angle, fill=False, color="tab:purple")
    )
    ax.plot(*mu, "o", color="tab:purple", label="exact mean (moment matching)")
    ax.plot(np.sin(mean), np.cos(mean), "x", color="tab:orange", label="(sin, cos) of the mean")
    ax.set_xlabel("sin theta")
    ax.set_ylabel("cos theta")
    ax.set_aspect("equal")
    ax.set_xlim(-1.3, 1.3)
    ax.set_ylim(-1.3, 1.3)
    ax.legend(fontsize=8, loc="lower left")
    return ax
