"""Policies ``u = pi(x)`` and the moments of ``u`` when the state is Gaussian (Eq 3-11).

While PILCO plans, the state is a Gaussian ``x ~ N(mu_t, Sigma_t)`` (``m``, ``S`` in code;
symbols as in ``notebooks/notation.md``) and the policy turns it into a
command ``u = pi(x)``.  Long-term prediction needs three numbers from the policy: the mean
``E[u]``, the covariance ``Cov[u]`` and the cross-covariance ``Cov[x, u]`` (with them the joint
``p(x, u)`` is approximated by a Gaussian, exactly so for a linear policy), and policy search
needs their derivatives with respect to ``m``, ``S`` and the policy's parameters ``psi``.

- :class:`LinearPolicy` is the source's ``u = A x + b`` (Eq 3-11): ``E[u] = A m + b``,
  ``Cov[u] = A S A^T``, ``Cov[x, u] = S A^T``, all exact.
- :class:`RBFPolicy` (beyond the source) is a radial-basis-function network
  ``pi~(x) = sum_i w_i exp(-1/2 (x - xbar_i)^T Lambda_pi^{-1} (x - xbar_i))`` (centres
  ``xbar_i``, ``c_i`` in code) -- the mean of a GP, so its
  moments at a Gaussian input are those of moment matching with no model uncertainty.

Either can be *squashed* with ``u = u_max sin(pi~(x))``, ``pi~`` the unsquashed output, so
that ``|u| <= u_max`` always holds
(the sine's moments under a Gaussian are closed-form, as in PILCO's ``gSin``; see
:func:`squash_moments`).  ``squash="sat"`` gives Deisenroth's ``gSat`` instead,
``u = u_max (9 sin z + sin 3z) / 8``: the same bound, but flat to fourth order at the bound
(a saturated command stays saturated while ``z`` moves) and 1.5 times steeper at zero
(:func:`saturate_moments`).

:class:`PolicyMoments` and the two squashes' moments are in :mod:`pegtutor.policy_moments`
(re-exported here); this module holds the policies.

Parameters are one flat vector ``policy.params`` (get and set) for the optimiser; each class
documents its layout.  Derivatives with respect to a covariance ``S`` follow the convention of
:mod:`pegtutor.costs`: symmetric in the last two axes, ``dF = sum_ij dF/dS_ij dS_ij``.

For RBF and GP-mean policies :meth:`Policy.moments_unchecked` can instead take one compiled
call for the moments and the squash together (:mod:`pegtutor.policy_kernels`, numba; with
``PEGTUTOR_KERNELS=compiled`` or ``compiled=True``); the NumPy code here is the default, the
one the notebook reads, and the oracle the compiled kernel is tested against.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

import numpy as np

from pegtutor import validation as check
from pegtutor.costs import expected_bump_unchecked
from pegtutor.numerics import compiled_kernels
from pegtutor.policy_moments import (
    PolicyMoments,
    saturate_moments,
    squash_moments,
    symmetrise,
)

__all__ = [
    "GPMeanPolicy",
    "LinearPolicy",
    "Policy",
    "PolicyMoments",
    "RBFPolicy",
    "plot_policy_field",
    "saturate_moments",
    "squash_moments",
]

SQUASHES = ("sin", "sat")


class Policy:
    """Common interface: ``policy(x)``, ``policy.moments(m, S, grad)``, ``policy.params``.

    Subclasses implement ``_raw(x)`` (the unsquashed output z, for x of shape (N, D)),
    ``_raw_moments(m, S, grad)`` and the ``params`` property.
    """

    state_dim: int
    action_dim: int
    u_max: np.ndarray | None
    squash: str = "sin"

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The command for a state (D,) -> (F,), or a batch (N, D) -> (N, F)."""
        x = check.array("x", x)
        if x.ndim not in (1, 2) or x.shape[-1] != self.state_dim:
            raise ValueError(
                f"x must have shape ({self.state_dim},) or (N, {self.state_dim}), got {x.shape}"
            )
        z = self._raw(np.atleast_2d(x))
        if self.u_max is None:
            u = z
        elif self.squash == "sat":
            u = self.u_max * (9.0 * np.sin(z) + np.sin(3.0 * z)) / 8.0
        else:
            u = self.u_max * np.sin(z)
        return u[0] if x.ndim == 1 else u

    def moments(self, m: np.ndarray, S: np.ndarray, grad: bool = False) -> PolicyMoments:
        """Mean (F,), covariance (F, F) and ``Cov[x, u]`` (D, F) of ``u`` for ``x ~ N(m, S)``.

        With ``grad`` the result also holds their derivatives with respect to ``m``, ``S``
        (symmetric convention) and ``params`` (see :class:`PolicyMoments`).
        """
        m, S = check.gaussian(m, S, self.state_dim)
        return self.moments_unchecked(m, S, grad)

    def moments_unchecked(
        self, m: np.ndarray, S: np.ndarray, grad: bool, compiled: bool | None = None
    ) -> PolicyMoments:
        """:meth:`moments` on a Gaussian already checked (long-term prediction calls it at
        every step of every objective evaluation, on covariances it has checked itself).

        ``compiled``: take the compiled kernel (:mod:`pegtutor.policy_kernels`, one numba call
        for the moments and the squash, equal to rounding) where the policy has one (RBF and
        GP-mean policies; others always take the NumPy path below, the one ``08_pilco.ipynb``
        teaches).  None: :func:`pegtutor.numerics.compiled_kernels` (``PEGTUTOR_KERNELS``).
        """
        if compiled is None:
            compiled = compiled_kernels()
        if compiled:
            out = self._compiled_moments(m, S, grad)
            if out is not None:
                return out
        inner = self._raw_moments(m, S, grad)
        if self.u_max is None:
            return inner
        squash = saturate_moments if self.squash == "sat" else squash_moments
        return squash(inner, self.u_max)

    def _compiled_moments(self, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments | None:
        """The squashed moments from a compiled kernel, or None if the policy has none."""
        return None

    def _kernel_args(self, grad: bool) -> tuple | None:
        """The policy as :func:`pegtutor.policy_kernels.policy_moments` takes it (its first six
        arguments), or None if the policy has no kernel."""
        return None

    @property
    def n_params(self) -> int:
        """Length of the flat parameter vector."""
        return self.params.size

    @staticmethod
    def from_dict(d: dict) -> Policy:
        """Rebuild a policy from its ``to_dict()`` (the ``kind`` picks the class)."""
        squash = d.get("squash", "sin")  # files saved before the choice existed are "sin"
        if d.get("kind") == "linear":
            return LinearPolicy(d["A"], d["b"], d["u_max"], squash)
        if d.get("kind") == "rbf":
            return RBFPolicy(d["centres"], d["weights"], d["lengthscales"], d["u_max"], squash)
        if d.get("kind") == "gp-mean":
            return GPMeanPolicy(
                d["centres"], d["targets"], d["lengthscales"], d["u_max"], d["noise"], squash
            )
        raise ValueError(f"unknown policy kind {d.get('kind')!r}")

    def _set_u_max(self, u_max, squash: str = "sin") -> None:
        self.squash = check.one_of("squash", squash, SQUASHES)
        if u_max is None:
            self.u_max = None
            return
        u = np.broadcast_to(np.asarray(u_max, dtype=float), (self.action_dim,)).copy()
        if np.any(u <= 0) or not np.all(np.isfinite(u)):
            raise ValueError(f"u_max must be positive and finite; got {check.show(u_max)}")
        self.u_max = u


class LinearPolicy(Policy):
    """The source's linear policy ``u = A x + b`` (Eq 3-11), optionally squashed.

    Parameters
    ----------
    A
        Gain matrix, shape (F, D).
    b
        Offset, shape (F,).
    u_max
        If given (a scalar or (F,)), the command is ``u_max * sin(A x + b)`` so ``|u| <= u_max``.
    squash
        ``"sin"`` (the default, as above) or ``"sat"``: ``u_max (9 sin z + sin 3z) / 8``
        (:func:`saturate_moments`).

    Notes
    -----
    ``params`` is ``[A.ravel() (row-major), b]``, of length F*D + F.  Unsquashed, the moments are
    exact and the joint ``p(x, u)`` is exactly Gaussian (Eq 3-11).

    Taught in ``08_pilco.ipynb``.
    """

    def __init__(
        self,
        A: np.ndarray,
        b: np.ndarray,
        u_max: float | np.ndarray | None = None,
        squash: str = "sin",
    ):
        A = np.array(A, dtype=float, ndmin=2)
        b = np.array(b, dtype=float, ndmin=1)
        if A.ndim != 2 or b.shape != (A.shape[0],):
            raise ValueError(f"A must be (F, D) and b (F,), got {A.shape} and {b.shape}")
        check.array("A", A)
        check.array("b", b)
        self.A, self.b = A, b
        self.action_dim, self.state_dim = A.shape
        self._set_u_max(u_max, squash)

    @classmethod
    def zeros(cls, state_dim: int, action_dim: int, u_max=None) -> LinearPolicy:
        """The policy that always commands zero (or a random-free start for policy search)."""
        state_dim = check.integer("state_dim", state_dim, minimum=1)
        action_dim = check.integer("action_dim", action_dim, minimum=1)
        return cls(np.zeros((action_dim, state_dim)), np.zeros(action_dim), u_max)

    @property
    def params(self) -> np.ndarray:
        return np.concatenate([self.A.ravel(), self.b])

    @params.setter
    def params(self, p: np.ndarray) -> None:
        # NaN would give NaN commands silently; +-inf is left to policy search, which meets
        # it from finite steps (a length scale exp(800)) and rejects it (optimise_policy)
        p = check.real("params", p)
        if np.any(np.isnan(p)):
            raise ValueError(f"params must not hold NaN; got {check.show(p)}")
        F, D = self.A.shape
        if p.shape != (F * D + F,):
            raise ValueError(f"LinearPolicy needs {F * D + F} parameters, got shape {p.shape}")
        self.A = p[: F * D].reshape(F, D).copy()
        self.b = p[F * D :].copy()

    def _raw(self, x: np.ndarray) -> np.ndarray:
        return x @ self.A.T + self.b

    def _raw_moments(self, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments:
        A, b = self.A, self.b
        F, D = A.shape
        out = PolicyMoments(A @ m + b, A @ S @ A.T, S @ A.T)
        if not grad:
            return out
        eF, eD = np.eye(F), np.eye(D)
        out.dmean_dm = A.copy()
        out.dmean_dS = np.zeros((F, D, D))
        out.dcov_dm = np.zeros((F, F, D))
        out.dcov_dS = symmetrise(np.einsum("fi,gj->fgij", A, A))
        out.dcross_dm = np.zeros((D, F, D))
        out.dcross_dS = symmetrise(np.einsum("ki,fj->kfij", eD, A))
        # parameters: A (F, D) flattened, then b (F,)
        dmean_dA = np.einsum("fh,i->fhi", eF, m)
        AS = A @ S
        dcov_dA = np.einsum("fh,gi->fghi", eF, AS) + np.einsum("gh,fi->fghi", eF, AS)
        dcross_dA = np.einsum("fh,ki->kfhi", eF, S)
        out.dmean_dp = np.concatenate([dmean_dA.reshape(F, -1), eF], axis=1)
        out.dcov_dp = np.concatenate([dcov_dA.reshape(F, F, -1), np.zeros((F, F, F))], axis=2)
        out.dcross_dp = np.concatenate([dcross_dA.reshape(D, F, -1), np.zeros((D, F, F))], axis=2)
        return out

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`Policy.from_dict` rebuilds the policy)."""
        return {
            "kind": "linear",
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "u_max": None if self.u_max is None else self.u_max.tolist(),
            "squash": self.squash,
        }


class RBFPolicy(Policy):
    """A radial-basis-function network, squashed by ``u_max sin(.)`` (beyond the source).

    ``z_f(x) = sum_i W_if exp(-1/2 (x - c_i)^T Lambda^{-1} (x - c_i))``, ``Lambda = diag(l^2)``
    shared by all outputs, and ``u = u_max sin(z)``.  It is the mean function of a GP with
    "pseudo training inputs" ``c_i``, so its moments at a Gaussian input are moment matching
    without the model-uncertainty term: with ``q_i = E[k_i(x)]`` and ``Q_ij = E[k_i(x) k_j(x)]``,
    ``E[z] = W^T q``, ``E[z z^T] = W^T Q W`` and ``Cov[x, z] = S T sum_i (c_i - m) q_i W_i``
    with ``T = Lambda^{-1} (I + S Lambda^{-1})^{-1}``.  ``k_i k_j`` is itself a bump
    (centre ``(c_i + c_j)/2``, matrix ``2 Lambda^{-1}``), so both come from
    :func:`pegtutor.costs.expected_bump`.

    Parameters
    ----------
    centres
        Basis centres ``c_i``, shape (n, D).
    weights
        Output weights ``W``, shape (n, F).
    lengthscales
        ``l``, shape (D,), positive.
    u_max
        Command bound, a scalar or (F,); None gives an unsquashed network.
    squash
        ``"sin"`` (``u_max sin z``, the default) or ``"sat"`` (``u_max (9 sin z + sin 3z) / 8``,
        Deisenroth's ``gSat``; see :func:`saturate_moments`).

    Notes
    -----
    ``params`` is ``[centres.ravel(), weights.ravel(), log(lengthscales)]`` (row-major), of
    length n*D + n*F + D.

    Taught in ``08_pilco.ipynb``.
    """

    def __init__(
        self,
        centres,
        weights,
        lengthscales,
        u_max: float | np.ndarray | None = 1.0,
        squash: str = "sin",
    ):
        C = np.array(check.array("centres", centres), ndmin=2)
        Wt = np.array(check.array("weights", weights), ndmin=2)
        ell = np.array(check.array("lengthscales", lengthscales), ndmin=1)
        if Wt.shape[0] != C.shape[0] or ell.shape != (C.shape[1],):
            raise ValueError(
                f"centres (n, D), weights (n, F) and lengthscales (D,) disagree: "
                f"{C.shape}, {Wt.shape}, {ell.shape}"
            )
        if np.any(ell <= 0):
            raise ValueError(f"lengthscales must be positive, got {ell}")
        self.centres, self.weights, self.lengthscales = C, Wt, ell
        self.state_dim = C.shape[1]
        self.action_dim = Wt.shape[1]
        self._set_u_max(u_max, squash)

    @classmethod
    def random(
        cls,
        mean: np.ndarray,
        spread: np.ndarray,
        action_dim: int,
        n_basis: int = 10,
        u_max: float | np.ndarray = 1.0,
        weight_scale: float = 0.1,
        seed: int | None = None,
    ) -> RBFPolicy:
        """Centres drawn around ``mean`` (D,) with standard deviations ``spread`` (D,), small
        random weights, and length scales equal to ``spread``."""
        rng = np.random.default_rng(check.seed("seed", seed))
        mean = check.array("mean", mean, (None,))
        spread = np.broadcast_to(check.positive("spread", spread), mean.shape)
        action_dim = check.integer("action_dim", action_dim, minimum=1)
        n_basis = check.integer("n_basis", n_basis, minimum=1)
        weight_scale = check.nonnegative("weight_scale", weight_scale)
        C = mean + spread * rng.standard_normal((n_basis, mean.size))
        Wt = weight_scale * rng.standard_normal((n_basis, action_dim))
        return cls(C, Wt, spread.copy(), u_max)

    @property
    def params(self) -> np.ndarray:
        return np.concatenate(
            [self.centres.ravel(), self.weights.ravel(), np.log(self.lengthscales)]
        )

    @params.setter
    def params(self, p: np.ndarray) -> None:
        # NaN would give NaN commands silently; +-inf is left to policy search, which meets
        # it from finite steps (a length scale exp(800)) and rejects it (optimise_policy)
        p = check.real("params", p)
        if np.any(np.isnan(p)):
            raise ValueError(f"params must not hold NaN; got {check.show(p)}")
        n, D = self.centres.shape
        F = self.action_dim
        if p.shape != (n * D + n * F + D,):
            raise ValueError(f"RBFPolicy needs {n * D + n * F + D} parameters, got {p.shape}")
        self.centres = p[: n * D].reshape(n, D).copy()
        self.weights = p[n * D : n * D + n * F].reshape(n, F).copy()
        self.lengthscales = np.exp(p[n * D + n * F :])

    def _features(self, x: np.ndarray) -> np.ndarray:
        """The basis functions ``k_i(x)`` at the rows of ``x`` (N, D): shape (N, n)."""
        d = (x[:, None, :] - self.centres[None]) / self.lengthscales
        return np.exp(-0.5 * np.sum(d**2, axis=2))

    def _raw(self, x: np.ndarray) -> np.ndarray:
        return self._features(x) @ self.weights

    def _raw_moments(self, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments:
        C, Y, ell = self.centres, self.weights, self.lengthscales
        n, D = C.shape
        F = Y.shape[1]
        iL = 1.0 / ell**2
        Wl = np.diag(iL)
        # first moments: q_i = E[k_i(x)]
        eq = expected_bump_unchecked(m, S, C, Wl, grad, dW="diag")
        q = eq["value"]
        mu = Y.T @ q
        # second moments: Q_ij = a_ij E[bump at (c_i + c_j)/2 with matrix 2 Lambda^{-1}]
        delta = C[:, None, :] - C[None, :, :]  # (n, n, D)
        a = np.exp(-0.25 * np.sum(delta**2 * iL, axis=2))
        cbar = 0.5 * (C[:, None, :] + C[None, :, :]).reshape(n * n, D)
        eg = expected_bump_unchecked(m, S, cbar, 2 * Wl, grad, dW="diag")
        g = eg["value"].reshape(n, n)
        Q = a * g
        Sig = Y.T @ Q @ Y - np.outer(mu, mu)
        Sig = (Sig + Sig.T) / 2
        # cross-covariance: Cov[x, z] = S T r, r = sum_i (c_i - m) q_i W_i
        B = np.linalg.inv(np.eye(D) + S @ Wl)
        T = Wl @ B
        T = (T + T.T) / 2
        nu = C - m  # (n, D)
        r = nu.T @ (q[:, None] * Y)  # (D, F)
        Pm = S @ T
        Cxz = Pm @ r
        out = PolicyMoments(mu, Sig, Cxz)
        if not grad:
            return out

        nP = n * D + n * F + D
        iC, iY, iL_ = slice(0, n * D), slice(n * D, n * D + n * F), slice(n * D + n * F, nP)
        dq_dm, dq_dS, dq_dz = eq["dm"], eq["dS"], eq["dz"]
        dq_dlog = eq["dW_diag"] * (-2 * iL)  # (n, D)
        # mean
        out.dmean_dm = Y.T @ dq_dm
        out.dmean_dS = np.einsum("kf,kij->fij", Y, dq_dS)
        dmean_dp = np.zeros((F, nP))
        dmean_dp[:, iC] = np.einsum("kf,kd->fkd", Y, dq_dz).reshape(F, -1)
        dmean_dp[:, iY] = np.einsum("fg,k->fkg", np.eye(F), q).reshape(F, -1)
        dmean_dp[:, iL_] = Y.T @ dq_dlog
        out.dmean_dp = dmean_dp

        # second moment M2 = Y^T Q Y and Sig = M2 - mu mu^T
        gm = eg["dm"].reshape(n, n, D)
        gS = eg["dS"].reshape(n, n, D, D)
        gz = eg["dz"].reshape(n, n, D)
        gW = eg["dW_diag"].reshape(n, n, D)
        dQ_dm = a[:, :, None] * gm
        dQ_dS = a[:, :, None, None] * gS
        da_di = -0.5 * a[:, :, None] * delta * iL  # d a_ij / d c_i; d/dc_j is its negative
        partI = 0.5 * a[:, :, None] * gz + g[:, :, None] * da_di
        partJ = 0.5 * a[:, :, None] * gz - g[:, :, None] * da_di
        dQ_dlog = g[:, :, None] * a[:, :, None] * 0.5 * delta**2 * iL + a[:, :, None] * gW * (
            -4 * iL
        )

        def outer_mu(dmu):  # d(mu mu^T) from d mu of shape (F, *X)
            mu_e = mu.reshape(F, *([1] * (dmu.ndim - 1)))
            return dmu[:, None] * mu_e[None] + mu_e[:, None] * dmu[None]

        out.dcov_dm = np.einsum("if,jg,ijd->fgd", Y, Y, dQ_dm) - outer_mu(out.dmean_dm)
        out.dcov_dS = np.einsum("if,jg,ijab->fgab", Y, Y, dQ_dS) - outer_mu(out.dmean_dS)
        dM2_dC = np.einsum("kf,jg,kjd->fgkd", Y, Y, partI) + np.einsum(
            "if,kg,ikd->fgkd", Y, Y, partJ
        )
        QY = Q @ Y  # (n, F)
        eF = np.eye(F)
        dM2_dY = np.einsum("fh,kg->fgkh", eF, QY) + np.einsum("gh,kf->fgkh", eF, QY)
        dM2_dlog = np.einsum("if,jg,ijd->fgd", Y, Y, dQ_dlog)
        dM2_dp = np.concatenate(
            [dM2_dC.reshape(F, F, -1), dM2_dY.reshape(F, F, -1), dM2_dlog], axis=2
        )
        out.dcov_dp = dM2_dp - outer_mu(dmean_dp)

        # cross-covariance Cxz = Pm r with Pm = S T
        qY = q[:, None] * Y  # (n, F)
        sum_qY = qY.sum(axis=0)  # (F,)
        # d r_ef / d m_d = -delta_ed sum_k q_k Y_kf + sum_k nu_ke Y_kf dq_k/dm_d
        dr_dm = -np.einsum("ed,f->efd", np.eye(D), sum_qY) + np.einsum(
            "ke,kf,kd->efd", nu, Y, dq_dm
        )
        out.dcross_dm = np.einsum("ae,efd->afd", Pm, dr_dm)
        Tr = T @ r  # (D, F)
        raw = np.einsum("ai,jf->afij", np.eye(D), Tr) - np.einsum("ai,jf->afij", Pm, Tr)
        dr_dS = np.einsum("ke,kf,kij->efij", nu, Y, dq_dS)
        out.dcross_dS = symmetrise(raw) + np.einsum("ae,efij->afij", Pm, dr_dS)
        dr_dC = np.einsum("ed,kf->efkd", np.eye(D), qY) + np.einsum("ke,kf,kd->efkd", nu, Y, dq_dz)
        dr_dY = np.einsum("ke,k,fh->efkh", nu, q, eF)
        dr_dlog = np.einsum("ke,kf,kd->efd", nu, Y, dq_dlog)
        # T depends on the length scales: dT = B^T dW B with dW_dd = -2 / l_d^2 d(log l_d)
        dPm_dlog = np.einsum("ad,db->abd", S @ B.T, B) * (-2 * iL)[None, None, :]
        dcross_dlog = np.einsum("abd,bf->afd", dPm_dlog, r) + np.einsum("ae,efd->afd", Pm, dr_dlog)
        out.dcross_dp = np.concatenate(
            [
                np.einsum("ae,efkd->afkd", Pm, dr_dC).reshape(D, F, -1),
                np.einsum("ae,efkh->afkh", Pm, dr_dY).reshape(D, F, -1),
                dcross_dlog,
            ],
            axis=2,
        )
        return out

    def _compiled_moments(self, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments | None:
        args = self._kernel_args(grad)
        if args is None:
            return None
        from pegtutor.policy_kernels import moments_from_args

        return moments_from_args(args, m, S, grad)

    def _kernel_args(self, grad: bool) -> tuple | None:
        # only where the moments are this class's or GPMeanPolicy's (a subclass's own
        # _raw_moments has no kernel)
        own = type(self)._raw_moments
        if own is RBFPolicy._raw_moments:
            jac = None
        elif own is GPMeanPolicy._raw_moments:
            jac = self._weight_jacobian() if grad else None
        else:
            return None
        from pegtutor.policy_kernels import kernel_args  # numba, imported on first use

        squash = None if self.u_max is None else self.squash
        return kernel_args(self.centres, self.weights, self.lengthscales, self.u_max, squash, jac)

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`Policy.from_dict` rebuilds the policy)."""
        return {
            "kind": "rbf",
            "centres": self.centres.tolist(),
            "weights": self.weights.tolist(),
            "lengthscales": self.lengthscales.tolist(),
            "u_max": None if self.u_max is None else self.u_max.tolist(),
            "squash": self.squash,
        }


class GPMeanPolicy(RBFPolicy):
    """Deisenroth's policy: the mean of a GP through pseudo-training points (beyond the source).

    The same function as :class:`RBFPolicy`, ``z(x) = sum_i beta_i k_i(x)``, but its weights
    are those of a GP's posterior mean through the pseudo-inputs ``c_i`` with pseudo-targets
    ``t_i``: ``beta = (K + noise^2 I)^-1 t`` with ``K_ij = k(c_i, c_j)`` (unit signal
    variance), and the parameters are ``(centres, targets, log lengthscales)``.  Deisenroth's
    PILCO code (``congp``) uses this form with noise 0.01.

    Why another coordinate system for the same functions?  With centres close together ``K``
    is nearly singular and ``beta`` large, so a small step in ``t`` is a large, smooth change
    of the function: policy search sees a differently shaped landscape than in the weights.
    The moments are those of the RBF network with ``W = beta``; their derivatives with
    respect to ``(C, t, log l)`` follow by the chain rule through ``beta``:
    ``d beta = (K + noise^2 I)^-1 (dt - dK beta)``.

    Parameters
    ----------
    centres
        Pseudo-inputs ``c_i``, shape (n, D).
    targets
        Pseudo-targets ``t_i``, shape (n, F).
    lengthscales
        ``l``, shape (D,), positive.
    u_max
        Command bound, a scalar or (F,); None gives an unsquashed network.
    noise
        The pseudo-training noise standard deviation, positive.
    squash
        As for :class:`RBFPolicy`.

    Notes
    -----
    ``params`` is ``[centres.ravel(), targets.ravel(), log(lengthscales)]``.  It is here to
    compare with Deisenroth's code; the notebooks use :class:`RBFPolicy`.
    """

    def __init__(
        self,
        centres,
        targets,
        lengthscales,
        u_max: float | np.ndarray | None = 1.0,
        noise: float = 0.01,
        squash: str = "sin",
    ):
        targets = check.array("targets", targets)  # named here, not as the parent's weights
        super().__init__(centres, targets, lengthscales, u_max, squash)
        self.noise = check.positive("noise", noise)
        self.targets = self.weights
        self._update_weights()

    def _gram(self) -> tuple[np.ndarray, np.ndarray]:
        """``K`` (n, n) and ``(K + noise^2 I)^-1`` of the centres."""
        K = self._features(self.centres)
        return K, np.linalg.inv(K + self.noise**2 * np.eye(len(K)))

    def _update_weights(self) -> None:
        self.weights = self._gram()[1] @ self.targets

    @property
    def params(self) -> np.ndarray:
        return np.concatenate(
            [self.centres.ravel(), self.targets.ravel(), np.log(self.lengthscales)]
        )

    @params.setter
    def params(self, p: np.ndarray) -> None:
        RBFPolicy.params.fset(self, p)  # centres, "weights" (the targets here), length scales
        self.targets = self.weights
        self._update_weights()

    def _weight_jacobian(self) -> np.ndarray:
        """``d (C, beta, log l) / d (C, t, log l)``, shape (P, P), read-only.

        It depends on the parameters alone, so long-term prediction, which asks for it at
        every step of a horizon, gets it computed once: it is kept with the values it was
        computed from and recomputed when any of them changes."""
        key = (self.centres, self.weights, self.lengthscales, self.noise)
        kept = getattr(self, "_jacobian_kept", None)
        if kept is not None and all(
            np.array_equal(u, v) for u, v in zip(kept[0], key, strict=True)
        ):
            return kept[1]
        jac = self._compute_weight_jacobian()
        jac.flags.writeable = False
        self._jacobian_kept = (tuple(np.copy(v) for v in key), jac)
        return jac

    def _compute_weight_jacobian(self) -> np.ndarray:
        C, B, ell = self.centres, self.weights, self.lengthscales
        n, D = C.shape
        F = B.shape[1]
        K, Ainv = self._gram()
        jac = np.eye(n * D + n * F + D)
        rows = slice(n * D, n * D + n * F)
        jac[rows, rows] = np.kron(Ainv, np.eye(F))
        diff = C[None, :, :] - C[:, None, :]  # diff[r, i] = c_i - c_r
        for d in range(D):
            G = -K * diff[:, :, d] / ell[d] ** 2  # G[r, i] = d K_ri / d c_id (r != i)
            # d(K beta)/d c_id: row i gets sum_j G[j, i] beta_j, row r gets G[r, i] beta_i
            V = G[:, :, None] * B[None, :, :]  # (r, i, f)
            V[np.arange(n), np.arange(n)] += G.T @ B
            dB = -np.einsum("kr,rif->kfi", Ainv, V)  # d beta_kf / d c_id
            jac[rows, d : n * D : D] = dB.reshape(n * F, n)
            H = K * diff[:, :, d] ** 2 / ell[d] ** 2  # d K / d log l_d
            jac[rows, n * D + n * F + d] = (-Ainv @ H @ B).ravel()
        return jac

    def _raw_moments(self, m: np.ndarray, S: np.ndarray, grad: bool) -> PolicyMoments:
        out = super()._raw_moments(m, S, grad)
        if grad:
            jac = self._weight_jacobian()
            out.dmean_dp = out.dmean_dp @ jac
            out.dcov_dp = out.dcov_dp @ jac
            out.dcross_dp = out.dcross_dp @ jac
        return out

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`Policy.from_dict` rebuilds the policy)."""
        return {
            "kind": "gp-mean",
            "centres": self.centres.tolist(),
            "targets": self.targets.tolist(),
            "lengthscales": self.lengthscales.tolist(),
            "u_max": None if self.u_max is None else self.u_max.tolist(),
            "squash": self.squash,
            "noise": self.noise,
        }


def plot_policy_field(
    policy: Policy,
    ax=None,
    scene=None,
    velocity: tuple[float, float] = (0.0, 0.0),
    n: int = 15,
    extent: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0),
):
    """Arrows of the command ``u = pi(x)`` over positions, at a fixed ``velocity``.

    For a policy on the state ``(x_c, y_c, xdot_c, ydot_c)``; draws the ``scene`` underneath if
    given.  Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    if scene is not None:
        from pegtutor.scene import draw_scene

        draw_scene(scene, ax=ax)
    gx, gy = np.meshgrid(np.linspace(extent[0], extent[1], n), np.linspace(extent[2], extent[3], n))
    states = np.column_stack(
        [gx.ravel(), gy.ravel(), np.full(gx.size, velocity[0]), np.full(gx.size, velocity[1])]
    )
    u = policy(states)
    ax.quiver(gx.ravel(), gy.ravel(), u[:, 0], u[:, 1], color="tab:purple", zorder=5, alpha=0.8)
    ax.set_title("the policy's command u = pi(x) at rest", fontsize=9)
    return ax
