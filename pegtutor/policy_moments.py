"""The moments of a squashed command: :class:`PolicyMoments` and the sine squashes (gSin, gSat).

Every policy of :mod:`pegtutor.policies` computes the moments of its unsquashed output
``z = pi~(x)`` for a Gaussian state ``x ~ N(m, S)``, and then hands them to one of the two
squashes here, whose moments under a Gaussian are closed-form:

- :func:`squash_moments`: ``u = u_max sin(z)`` (PILCO's ``gSin``), exact for Gaussian ``z``;
- :func:`saturate_moments`: ``u = u_max (9 sin z + sin 3z) / 8`` (Deisenroth's ``gSat``),
  the sine moments of ``(z, 3z)`` followed by a linear map.

Both carry the derivatives with respect to ``m``, ``S`` and the policy's parameters through
the chain rule.  Derivatives with respect to a covariance follow the convention of
:mod:`pegtutor.costs` (symmetric in the last two axes, :func:`symmetrise`).  Everything public
here is re-exported by :mod:`pegtutor.policies`.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PolicyMoments", "saturate_moments", "squash_moments", "symmetrise"]


@dataclass
class PolicyMoments:
    """Moments of ``u = pi(x)`` for ``x ~ N(m, S)``; unpacks as ``mean, cov, cross_cov``.

    Shapes use D for the state, F for the command and P for the parameters.  The derivative
    fields are None unless ``grad=True`` was asked.

    Attributes
    ----------
    mean (F,), cov (F, F), cross_cov (D, F)
        ``E[u]``, ``Cov[u]`` and ``Cov[x, u]``.
    dmean_dm (F, D), dmean_dS (F, D, D), dmean_dp (F, P)
    dcov_dm (F, F, D), dcov_dS (F, F, D, D), dcov_dp (F, F, P)
    dcross_dm (D, F, D), dcross_dS (D, F, D, D), dcross_dp (D, F, P)
    """

    mean: np.ndarray
    cov: np.ndarray
    cross_cov: np.ndarray
    dmean_dm: np.ndarray | None = None
    dmean_dS: np.ndarray | None = None
    dmean_dp: np.ndarray | None = None
    dcov_dm: np.ndarray | None = None
    dcov_dS: np.ndarray | None = None
    dcov_dp: np.ndarray | None = None
    dcross_dm: np.ndarray | None = None
    dcross_dS: np.ndarray | None = None
    dcross_dp: np.ndarray | None = None

    def __iter__(self):
        return iter((self.mean, self.cov, self.cross_cov))


def symmetrise(G: np.ndarray) -> np.ndarray:
    """Symmetrise a raw derivative in its last two axes (the pegtutor convention)."""
    return 0.5 * (G + np.swapaxes(G, -1, -2))


def _chain(pairs: list[tuple[np.ndarray, np.ndarray]], out_shape: tuple, x_shape: tuple):
    """Sum of ``J @ dI`` over (Jacobian of out w.r.t. an input, derivative of that input w.r.t. X).

    ``J`` has shape ``out_shape + in_shape`` and ``dI`` has ``in_shape + x_shape``.
    """
    n_out, n_x = math.prod(out_shape), math.prod(x_shape)
    total = np.zeros((n_out, n_x))
    for J, dI in pairs:
        total += J.reshape(n_out, -1) @ dI.reshape(-1, n_x)
    return total.reshape(*out_shape, *x_shape)


def squash_moments(inner: PolicyMoments, u_max: np.ndarray) -> PolicyMoments:
    """Moments of ``u = u_max * sin(z)`` from those of ``z`` (exact for Gaussian ``z``).

    With ``z ~ N(mu, Sigma)`` and ``s_i = Sigma_ii``:

    - ``E[sin z_i] = exp(-s_i/2) sin mu_i``;
    - ``E[sin z_i sin z_j] = 1/2 [exp(-(s_i+s_j)/2 + Sigma_ij) cos(mu_i - mu_j)
      - exp(-(s_i+s_j)/2 - Sigma_ij) cos(mu_i + mu_j)]``;
    - ``Cov[x, sin z_i] = Cov[x, z_i] exp(-s_i/2) cos mu_i`` (Stein's lemma, exact when ``x`` and
      ``z`` are jointly Gaussian, a Gaussian approximation otherwise).

    Derivatives of ``inner`` (if present) are carried through by the chain rule.
    """
    mu, Sig, C = inner.mean, inner.cov, inner.cross_cov
    a = np.asarray(u_max, dtype=float)
    F = mu.shape[0]
    s = np.diag(Sig)
    e = np.exp(-s / 2)
    M = a * e * np.sin(mu)
    half = -(s[:, None] + s[None, :]) / 2
    Em, Ep = np.exp(half + Sig), np.exp(half - Sig)
    cm = np.cos(mu[:, None] - mu[None, :])
    cp = np.cos(mu[:, None] + mu[None, :])
    aa = np.outer(a, a) / 2
    P = aa * (Em * cm - Ep * cp)
    V = P - np.outer(M, M)
    V = (V + V.T) / 2
    g = a * e * np.cos(mu)
    Cu = C * g[None, :]
    out = PolicyMoments(M, V, Cu)
    if inner.dmean_dm is None:
        return out

    eye = np.eye(F)
    D = C.shape[0]
    # local Jacobians of (M, V, Cu) with respect to (mu, Sig, C)
    dM_dmu = np.diag(g)
    dM_dSig = np.zeros((F, F, F))
    dM_dSig[np.arange(F), np.arange(F), np.arange(F)] = -0.5 * M
    sm = np.sin(mu[:, None] - mu[None, :])
    sp = np.sin(mu[:, None] + mu[None, :])
    dif = eye[:, None, :] - eye[None, :, :]  # [i, j, k] = d_ik - d_jk
    add = eye[:, None, :] + eye[None, :, :]
    dP_dmu = aa[:, :, None] * (-(Em * sm)[:, :, None] * dif + (Ep * sp)[:, :, None] * add)
    dP_dSig = np.zeros((F, F, F, F))
    base = -0.5 * aa * (Em * cm - Ep * cp)
    for i in range(F):
        for j in range(F):
            dP_dSig[i, j, i, i] += base[i, j]
            dP_dSig[i, j, j, j] += base[i, j]
            dP_dSig[i, j, i, j] += aa[i, j] * (Em[i, j] * cm[i, j] + Ep[i, j] * cp[i, j])
    dP_dSig = symmetrise(dP_dSig)
    dV_dmu = dP_dmu - dM_dmu[:, None, :] * M[None, :, None] - M[:, None, None] * dM_dmu[None]
    dV_dSig = dP_dSig - dM_dSig[:, None] * M[None, :, None, None] - M[:, None, None, None] * dM_dSig
    dg_dmu = -a * e * np.sin(mu)
    dCu_dmu = np.zeros((D, F, F))
    dCu_dSig = np.zeros((D, F, F, F))
    for f in range(F):
        dCu_dmu[:, f, f] = C[:, f] * dg_dmu[f]
        dCu_dSig[:, f, f, f] = C[:, f] * (-0.5 * g[f])
    dCu_dC = np.einsum("ab,fg,g->afbg", np.eye(D), eye, g)

    for wrt, xshape in (("m", (D,)), ("S", (D, D)), ("p", inner.dmean_dp.shape[1:])):
        dmu = getattr(inner, f"dmean_d{wrt}")
        dSig = getattr(inner, f"dcov_d{wrt}")
        dC = getattr(inner, f"dcross_d{wrt}")
        setattr(out, f"dmean_d{wrt}", _chain([(dM_dmu, dmu), (dM_dSig, dSig)], (F,), xshape))
        setattr(out, f"dcov_d{wrt}", _chain([(dV_dmu, dmu), (dV_dSig, dSig)], (F, F), xshape))
        setattr(
            out,
            f"dcross_d{wrt}",
            _chain([(dCu_dmu, dmu), (dCu_dSig, dSig), (dCu_dC, dC)], (D, F), xshape),
        )
    return out


def _linear_moments(pm: PolicyMoments, L: np.ndarray) -> PolicyMoments:
    """Moments of ``y = L z`` (L of shape (G, F)) from those of ``z``, derivatives included:
    ``E[y] = L E[z]``, ``Cov[y] = L Cov[z] L^T``, ``Cov[x, y] = Cov[x, z] L^T`` (exact)."""
    out = PolicyMoments(L @ pm.mean, L @ pm.cov @ L.T, pm.cross_cov @ L.T)
    if pm.dmean_dm is None:
        return out
    for wrt in ("m", "S", "p"):
        dmu = getattr(pm, f"dmean_d{wrt}")  # L contracted with its first axis (as tensordot)
        setattr(out, f"dmean_d{wrt}", (L @ dmu.reshape(len(dmu), -1)).reshape(-1, *dmu.shape[1:]))
        dcov = getattr(pm, f"dcov_d{wrt}")
        setattr(out, f"dcov_d{wrt}", np.einsum("if,fg...,jg->ij...", L, dcov, L))
        dC = getattr(pm, f"dcross_d{wrt}")
        setattr(out, f"dcross_d{wrt}", np.einsum("df...,jf->dj...", dC, L))
    return out


def saturate_moments(inner: PolicyMoments, u_max: np.ndarray) -> PolicyMoments:
    """Moments of ``u = u_max (9 sin z + sin 3z) / 8`` (Deisenroth's ``gSat``) from those of z.

    ``y = (z, 3z)`` is Gaussian when z is, so the sine moments of :func:`squash_moments` on y
    are exact, and u is a linear function of ``sin y``; both linear steps carry the
    derivatives.  ``|u| <= u_max``, with ``u = u_max`` exactly where ``u_max sin z`` has it
    (``z = pi/2``), but the top is flat to fourth order there.
    """
    F = inner.mean.shape[0]
    a = np.broadcast_to(np.asarray(u_max, dtype=float), (F,))
    eye = np.eye(F)
    y = _linear_moments(inner, np.vstack([eye, 3.0 * eye]))
    sin_y = squash_moments(y, np.ones(2 * F))
    return _linear_moments(sin_y, np.hstack([np.diag(9.0 * a / 8.0), np.diag(a / 8.0)]))
