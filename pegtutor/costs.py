"""Costs for PILCO and their exact expectations under a Gaussian state (Eq 3-18, 3-20).

PILCO never evaluates a cost at a single state while it plans: it predicts a Gaussian
``p(x_t) = N(m, S)`` for every time step and needs the *expected* cost
``E[c(x_t)] = \\int c(x) N(x | m, S) dx`` (Eq 3-18), plus its derivatives with respect to ``m``
and ``S`` for the policy gradient (Eq 3-19).  Every cost in this module is built from one
shape, the unnormalised squared-exponential *bump*::

    b(x) = exp(-1/2 (x - z)^T W (x - z)),

whose expectation under a Gaussian is closed-form (:func:`expected_bump`)::

    E[b(x)] = |I + S W|^{-1/2} exp(-1/2 (m - z)^T T (m - z)),   T = W (I + S W)^{-1}.

``W`` may be singular: a bump on the position coordinates only has zeros for the velocities.

- :class:`SaturatingCost` is the source's ``c = 1 - exp(-d^2 / sigma_c^2)`` (one bump with
  ``W = 2 / sigma_c^2`` on the chosen coordinates).  Other references (Deisenroth's PILCO
  code and papers) write ``exp(-d^2 / (2 sigma_c^2))``; we keep the source's form, so our
  ``width`` is ``sqrt(2)`` times their ``sigma_c``.  Several widths give the average of the
  single-width costs (one bump each; a wide one to find the target, a narrow one for
  precision).
- :class:`ConstrainedCost` is Eq 3-20: ``c(x) = sum_k c+_k(x) - sum_j iota_j c-_j(x)`` with
  ``c+_k = -b_k`` (goals) and ``c-_j = -b_j`` (regions to avoid), so subtracting ``iota_j c-_j``
  *adds* a penalty bump on each obstacle.

Derivatives with respect to a covariance ``S`` follow one convention across pegtutor: they are
symmetric in their last two axes and ``dF = sum_ij dF/dS_ij dS_ij`` for a symmetric ``dS``.

Taught in ``08_pilco.ipynb`` (saturating cost) and ``09_constrained_costs.ipynb`` (Eq 3-20).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pegtutor import validation as check
from pegtutor.numerics import compiled_kernels
from pegtutor.validation import gaussian

__all__ = [
    "Bump",
    "ConstrainedCost",
    "ExpectedCost",
    "SaturatingCost",
    "draw_cost_map",
    "expected_bump",
    "expected_bump_product",
    "figure_3_3_cost",
    "plot_cost_1d",
    "plot_expected_saturating",
]


#: A bump's matrix W must be positive semi-definite (or the "bump" exceeds 1 somewhere); a
#: smallest eigenvalue down to -W_TOL x max|W| is accepted as a perturbation of a singular W.
W_TOL = 1e-6


# -- the one shape: an unnormalised Gaussian bump -------------------------------------------------
def _check_gaussian(m: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return gaussian(m, S, m_name="the mean m", S_name="the covariance S")


def expected_bump(
    m: np.ndarray, S: np.ndarray, centres: np.ndarray, W: np.ndarray, grad: bool = False
) -> dict[str, np.ndarray]:
    """E[b_i(x)] for bumps ``b_i(x) = exp(-1/2 (x - z_i)^T W (x - z_i))`` and ``x ~ N(m, S)``.

    Parameters
    ----------
    m, S
        Mean (D,) and covariance (D, D) of the Gaussian state.
    centres
        Bump centres ``z_i``, shape (n, D) (or (D,) for one bump).
    W
        Shared precision-like matrix (D, D), symmetric positive semi-definite.
    grad
        Also return the derivatives.

    Returns
    -------
    dict
        ``"value"`` (n,); with ``grad``: ``"dm"`` (n, D), ``"dS"`` (n, D, D) (symmetric
        convention), ``"dz"`` (n, D) with respect to the centres, and ``"dW"`` (n, D, D), the
        derivative with respect to the entries of ``W`` (symmetric in its last two axes).
    """
    m, S = _check_gaussian(m, S)
    D = m.shape[0]
    Z = check.array("centres", np.atleast_2d(np.asarray(centres, dtype=float)), (None, D))
    W = check.covariance("W", W, D, tol=W_TOL)
    return expected_bump_unchecked(m, S, Z, W, grad)


def expected_bump_unchecked(
    m: np.ndarray, S: np.ndarray, Z: np.ndarray, W: np.ndarray, grad: bool, dW: str | None = "full"
) -> dict[str, np.ndarray]:
    """:func:`expected_bump` on arguments already checked: ``Z`` (n, D), ``W`` symmetric PSD.

    Policy search evaluates it a few hundred times per objective call (the policy's and the
    cost's moments at every step), always on arguments checked where they entered (the
    rollout's start, a cost's or a policy's constructor), so it skips the checks.  With
    ``grad``, ``dW`` says how much of the derivative with respect to ``W`` to compute:
    ``"full"`` (n, D, D), ``"diag"`` only its diagonal, as ``"dW_diag"`` (n, D) (all an RBF
    policy's length scales need), or None (a cost's fixed W needs none).
    """
    D = m.shape[0]
    I = np.eye(D)
    A = I + S @ W
    B = np.linalg.inv(A)  # (I + S W)^{-1}; D is at most a handful
    T = W @ B
    T = (T + T.T) / 2
    _, logdet = np.linalg.slogdet(A)
    nu = m[None, :] - Z  # (n, D)
    Tnu = nu @ T  # (n, D)
    value = np.exp(-0.5 * logdet - 0.5 * np.sum(nu * Tnu, axis=1))
    out = {"value": value}
    if grad:
        out["dm"] = -value[:, None] * Tnu
        out["dz"] = value[:, None] * Tnu
        out["dS"] = 0.5 * value[:, None, None] * (Tnu[:, :, None] * Tnu[:, None, :] - T[None])
        if dW is None:
            return out
        Bnu = nu @ B.T  # rows are B nu_i
        SBt = S @ B.T
        SBt = (SBt + SBt.T) / 2
        if dW == "diag":
            out["dW_diag"] = -0.5 * value[:, None] * (np.diag(SBt)[None] + Bnu**2)
        else:
            out["dW"] = (
                -0.5 * value[:, None, None] * (SBt[None] + Bnu[:, :, None] * Bnu[:, None, :])
            )
    return out


def expected_bump_product(
    m: np.ndarray,
    S: np.ndarray,
    z1: np.ndarray,
    W1: np.ndarray,
    z2: np.ndarray,
    W2: np.ndarray,
) -> float:
    """E[b_1(x) b_2(x)] for two bumps (centres ``z1, z2`` (D,), matrices ``W1, W2`` (D, D)).

    Needed for the variance of a cost.  With ``y = x - m`` the product is
    ``exp(-1/2 y^T W y + h^T y - kappa)``, ``W = W1 + W2``, ``h = -(W1 nu1 + W2 nu2)``,
    whose Gaussian expectation is ``|I + S W|^{-1/2} exp(1/2 h^T (I + S W)^{-1} S h - kappa)``.
    """
    m, S = _check_gaussian(m, S)
    D = m.shape[0]
    z1, z2 = check.array("z1", z1, (D,)), check.array("z2", z2, (D,))
    W1, W2 = check.covariance("W1", W1, D, W_TOL), check.covariance("W2", W2, D, W_TOL)
    nu1, nu2 = m - z1, m - z2
    W = W1 + W2
    A = np.eye(m.shape[0]) + S @ W
    h = -(W1 @ nu1 + W2 @ nu2)
    kappa = 0.5 * (nu1 @ W1 @ nu1 + nu2 @ W2 @ nu2)
    _, logdet = np.linalg.slogdet(A)
    return float(np.exp(-0.5 * logdet + 0.5 * h @ np.linalg.solve(A, S @ h) - kappa))


# -- the result of an expected cost ---------------------------------------------------------------
@dataclass
class ExpectedCost:
    """``E[c(x)]`` under ``N(m, S)`` (Eq 3-18) and, when asked for, its derivatives.

    Attributes
    ----------
    mean : float
        The expected cost.
    var : float
        Its variance ``Var[c(x)]`` (for error bars; NaN unless ``var=True`` was asked).
    dm : ndarray (D,) or None
        d mean / d m.
    dS : ndarray (D, D) or None
        d mean / d S, symmetric convention.
    """

    mean: float
    var: float = float("nan")
    dm: np.ndarray | None = None
    dS: np.ndarray | None = None


# -- bumps with widths: goals and regions to avoid ------------------------------------------------
def _width_matrix(width, d: int) -> np.ndarray:
    """A (d, d) width matrix (a covariance-like 'Sigma') from a scalar, a (d,) vector or a matrix."""
    w = check.array("width", width)
    if w.ndim == 0:
        w = np.full(d, float(w))
    if w.ndim == 1:
        if w.shape != (d,) or np.any(w <= 0):
            raise ValueError(f"width must be {d} positive numbers; got {check.show(width)}")
        return np.diag(w**2)
    w = check.positive_definite("width", w, d)
    return w


@dataclass(frozen=True)
class Bump:
    """One squared-exponential term of Eq 3-20 on the state coordinates ``dims``.

    ``b(x) = exp(-1/2 (x_d - centre)^T width^{-1} (x_d - centre))`` with ``x_d = x[dims]``.

    Parameters
    ----------
    centre
        Centre ``z`` on the chosen coordinates, shape (d,).
    width
        Standard deviations: a scalar (round bump), a (d,) vector (axis-aligned ellipse), or a
        (d, d) covariance-like matrix ``Sigma`` (any ellipse); the bump's matrix is ``Sigma^{-1}``.
    weight
        ``iota_j >= 0`` for a region to avoid; ignored for goals.
    dims
        Which state coordinates the bump looks at (default: the first d).
    """

    centre: tuple[float, ...]
    width: object = 0.1
    weight: float = 1.0
    dims: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        centre = check.array("centre", np.atleast_1d(np.asarray(self.centre, dtype=float)))
        if centre.ndim != 1:
            raise ValueError(f"centre must be a vector (d,); got shape {centre.shape}")
        centre = tuple(float(v) for v in centre)
        object.__setattr__(self, "centre", centre)
        dims = tuple(range(len(centre))) if self.dims is None else tuple(int(d) for d in self.dims)
        if len(dims) != len(centre) or len(set(dims)) != len(dims) or min(dims) < 0:
            raise ValueError(f"dims {self.dims} must be {len(centre)} distinct indices >= 0")
        object.__setattr__(self, "dims", dims)
        _width_matrix(self.width, len(centre))  # validate early
        check.nonnegative("weight (a penalty weight iota)", self.weight)

    def full(self, D: int) -> tuple[np.ndarray, np.ndarray]:
        """Centre (D,) and matrix W (D, D) on the full state (zeros outside ``dims``).

        Computed once per D (the bump is frozen; policy search asks at every step) and
        returned read-only."""
        cache = self.__dict__.setdefault("_full", {})
        if D not in cache:
            if max(self.dims) >= D:
                raise ValueError(
                    f"the bump looks at coordinates {self.dims} but the state has D={D}"
                )
            idx = np.array(self.dims)
            z = np.zeros(D)
            z[idx] = self.centre
            W = np.zeros((D, D))
            W[np.ix_(idx, idx)] = np.linalg.inv(_width_matrix(self.width, len(idx)))
            z.flags.writeable = W.flags.writeable = False
            cache[D] = (z, W)
        return cache[D]

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`from_dict` rebuilds the bump)."""
        return {
            "centre": list(self.centre),
            "width": np.asarray(self.width, dtype=float).tolist(),
            "weight": self.weight,
            "dims": list(self.dims),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Bump:
        """The bump :meth:`to_dict` described."""
        return cls(tuple(d["centre"]), d["width"], d["weight"], tuple(d["dims"]))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """b(x) for states ``x`` of shape (..., D)."""
        x = np.asarray(x, dtype=float)
        z, W = self.full(x.shape[-1])
        d = x - z
        return np.exp(-0.5 * np.einsum("...i,ij,...j->...", d, W, d))


class _BumpSum:
    """``c(x) = offset + sum_i a_i b_i(x)``: the common form of every cost here."""

    def _terms(self) -> list[tuple[float, Bump]]:  # pragma: no cover - implemented below
        raise NotImplementedError

    offset = 0.0

    def cost(self, x: np.ndarray) -> np.ndarray:
        """The cost at states ``x`` of shape (..., D); returns shape (...,).  ``ValueError``
        if ``x`` holds NaN or inf (a NaN state has no cost; it would come back as NaN)."""
        x = check.array("x", x)
        if x.ndim == 0:
            raise ValueError("x must be a state vector (D,) or a batch (..., D)")
        total = np.full(x.shape[:-1], float(self.offset))
        for a, bump in self._terms():
            total = total + a * bump(x)
        return total

    __call__ = cost

    def expected(
        self, m: np.ndarray, S: np.ndarray, grad: bool = False, var: bool = False
    ) -> ExpectedCost:
        """Exact ``E[c(x)]`` for ``x ~ N(m, S)`` (Eq 3-18).

        Parameters
        ----------
        m, S
            Mean (D,) and covariance (D, D) of the state.
        grad
            Also return ``dm`` (D,) and ``dS`` (D, D) (symmetric convention).
        var
            Also return the variance ``Var[c(x)]`` (a double sum over pairs of bumps).
        """
        m, S = _check_gaussian(m, S)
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
        ``compiled``: computed by :mod:`pegtutor.step_kernels` (True) or by the NumPy code
        below (False); None: :func:`pegtutor.numerics.compiled_kernels`."""
        if compiled is None:
            compiled = compiled_kernels()
        if compiled:  # the same numbers by one compiled call (pegtutor.step_kernels)
            return _bump_sum_expected_compiled(self, m, S, grad, var)
        D = m.shape[0]
        terms = [(a, *bump.full(D)) for a, bump in self._terms()]
        mean = float(self.offset)
        dm = np.zeros(D) if grad else None
        dS = np.zeros((D, D)) if grad else None
        values = []
        for a, z, W in terms:  # z, W were checked when the bump was made
            e = expected_bump_unchecked(m, S, z[None], W, grad, dW=None)
            values.append(float(e["value"][0]))
            mean += a * values[-1]
            if grad:
                dm += a * e["dm"][0]
                dS += a * e["dS"][0]
        variance = float("nan")
        if var:
            second = 0.0
            for ai, zi, Wi in terms:
                for aj, zj, Wj in terms:
                    second += ai * aj * expected_bump_product(m, S, zi, Wi, zj, Wj)
            first = sum(a * v for (a, _, _), v in zip(terms, values, strict=True))
            variance = max(second - first**2, 0.0)
        return ExpectedCost(mean=mean, var=variance, dm=dm, dS=dS)


#: A bump sum's terms stacked for the compiled path, by the terms' ``(a, id(z), id(W))``: the
#: entry holds the arrays z and W, so their ids are not reused while it is kept.
_STACKED: dict = {}


def _stacked_terms(cost: _BumpSum, D: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(a (n,), Z (n, D), W (n, D, D))`` of ``cost``'s terms on a state of dimension D."""
    terms = [(a, *bump.full(D)) for a, bump in cost._terms()]
    key = tuple((float(a), id(z), id(W)) for a, z, W in terms)
    hit = _STACKED.get(key)
    if hit is None:
        if len(_STACKED) >= 64:
            _STACKED.clear()
        a = np.array([t[0] for t in terms], dtype=np.float64)
        Z = np.stack([np.asarray(t[1], dtype=np.float64) for t in terms])
        Ws = np.stack([np.asarray(t[2], dtype=np.float64) for t in terms])
        hit = (terms, a, Z, Ws)
        _STACKED[key] = hit
    return hit[1], hit[2], hit[3]


def _bump_sum_expected_compiled(cost: _BumpSum, m, S, grad: bool, var: bool) -> ExpectedCost:
    """:meth:`_BumpSum.expected_unchecked` by :func:`pegtutor.step_kernels.bump_sum`."""
    from pegtutor import step_kernels as sk

    grad, var = bool(grad), bool(var)
    m, S = sk.as_kernel_array(m), sk.as_kernel_array(S)
    a, Z, Ws = _stacked_terms(cost, m.shape[0])
    mean, variance, dm, dS = sk.bump_sum(m, S, a, Z, Ws, float(cost.offset), grad, var)
    if not grad:
        return ExpectedCost(mean=float(mean), var=float(variance))
    return ExpectedCost(mean=float(mean), var=float(variance), dm=dm, dS=dS)


class SaturatingCost(_BumpSum):
    """The source's saturating cost ``c(x) = 1 - exp(-d^2 / sigma_c^2)`` (Eq 3-7's c).

    ``d`` is the Euclidean distance between the chosen coordinates ``x[dims]`` and
    ``target``.  Note the source's form: no factor 1/2 in the exponent (PILCO's own
    references write ``d^2 / (2 sigma_c^2)``).

    Several widths (beyond the source) give the average of their saturating costs,

        c(x) = 1 - (1/K) sum_k exp(-d^2 / sigma_k^2),

    as in the scenarios of Deisenroth's PILCO code: a wide term that still has a slope far
    away (so the search finds the target) plus a narrow one that keeps a slope in the last
    centimetres (so the policy is precise).  Its expectation is the same average of the
    single-width expectations, so it stays exact (Eq 3-18).

    Parameters
    ----------
    target
        Target of the chosen coordinates, shape (d,).
    width
        ``sigma_c`` in the state's units (metres for positions), or a sequence of widths
        ``(sigma_1, ..., sigma_K)``.  With one width the cost is about 0.63 at one width from
        the target and saturates at 1 far away.
    dims
        Which state coordinates are compared with ``target`` (default: the first d).

    Taught in ``08_pilco.ipynb``.
    """

    offset = 1.0

    def __init__(
        self,
        target: Sequence[float],
        width: float | Sequence[float],
        dims: Sequence[int] | None = None,
    ):
        target = np.atleast_1d(np.asarray(target, dtype=float))
        if target.ndim != 1 or not np.all(np.isfinite(target)):
            raise ValueError(f"target must be a finite vector, got {target}")
        widths = np.atleast_1d(np.asarray(width, dtype=float))
        if widths.ndim != 1 or widths.size == 0 or not np.all(np.isfinite(widths) & (widths > 0)):
            raise ValueError(f"the width sigma_c must be positive (one or several), got {width}")
        self.target = target
        self.widths = tuple(float(w) for w in widths)
        self.width = self.widths[0] if len(self.widths) == 1 else self.widths
        # exp(-d^2/sigma^2) = exp(-1/2 d^2 / (sigma^2/2)): a bump of standard deviation sigma/sqrt(2)
        self.bumps = [Bump(tuple(target), w / np.sqrt(2.0), dims=dims) for w in self.widths]
        self.bump = self.bumps[0]
        self.dims = self.bump.dims

    def _terms(self) -> list[tuple[float, Bump]]:
        a = -1.0 / len(self.bumps)
        return [(a, b) for b in self.bumps]

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`from_dict` rebuilds the cost)."""
        return {
            "kind": "saturating",
            "target": self.target.tolist(),
            "width": list(self.widths) if len(self.widths) > 1 else self.width,
            "dims": list(self.dims),
        }

    @classmethod
    def from_dict(cls, d: dict) -> SaturatingCost:
        """The cost :meth:`to_dict` described."""
        return cls(d["target"], d["width"], d["dims"])

    def __repr__(self) -> str:
        return (
            f"SaturatingCost(target={self.target.tolist()}, width={self.width}, dims={self.dims})"
        )


class ConstrainedCost(_BumpSum):
    """Eq 3-20: ``c(x) = sum_k c+_k(x) - sum_j iota_j c-_j(x)`` with ``c+- = -bump``.

    Goals pull the cost down to ``-1`` at their centres; each region to avoid adds a bump of
    height ``iota_j`` (its ``weight``).  Where a goal and a penalty overlap the minimum of
    ``c`` moves away from the goal (Fig 3-3).

    Parameters
    ----------
    goals
        The desirable regions, as :class:`Bump` objects (their ``weight`` is ignored).
    obstacles
        The undesirable regions, as :class:`Bump` objects with weights ``iota_j >= 0``.

    Taught in ``09_constrained_costs.ipynb``.
    """

    def __init__(self, goals: Sequence[Bump], obstacles: Sequence[Bump] = ()):
        goals, obstacles = list(goals), list(obstacles)
        for b in (*goals, *obstacles):
            if not isinstance(b, Bump):
                raise TypeError(f"goals and obstacles must be Bump objects, got {b!r}")
        if not goals:
            raise ValueError("a constrained cost needs at least one goal")
        self.goals = goals
        self.obstacles = obstacles

    def _terms(self) -> list[tuple[float, Bump]]:
        return [(-1.0, g) for g in self.goals] + [(b.weight, b) for b in self.obstacles]

    @classmethod
    def from_scene(
        cls,
        scene,
        goal_width: float = 0.1,
        weight: float = 1.0,
        margin: float = 0.0,
        softness: float = 0.6,
        dims: tuple[int, int] = (0, 1),
    ) -> ConstrainedCost:
        """A goal at ``scene.target`` and penalties on the scene's walls and obstacles.

        Each rectangle (grown by the block's half-size plus ``margin``, since the block's centre
        must stay that far away) becomes a row of round-ish bumps along its long side, one per
        square piece, each with standard deviations ``softness`` times the piece's half-sizes.
        The table and the workspace's sides are left to the dynamics.

        Parameters
        ----------
        scene
            A :class:`pegtutor.scene.Scene`.
        goal_width
            Standard deviation of the goal bump (m) on the position coordinates ``dims``.
        weight
            ``iota_j`` of every penalty.
        margin
            Extra clearance (m) added around each rectangle.
        softness
            Bump standard deviation as a fraction of the (grown) rectangle's half-size.
        dims
            The state coordinates holding the block's ``(x, y)``.
        """
        goal = Bump(tuple(scene.target), goal_width, dims=dims)
        penalties = []
        grow = scene.block_size / 2 + margin
        for rect in (*scene.walls, *scene.obstacles):
            x0, y0, x1, y1 = rect.x0 - grow, rect.y0 - grow, rect.x1 + grow, rect.y1 + grow
            w, h = x1 - x0, y1 - y0
            n = max(1, int(np.ceil(max(w, h) / min(w, h) - 1e-9)))
            if w >= h:
                xs = x0 + (np.arange(n) + 0.5) * w / n
                centres = [(x, (y0 + y1) / 2) for x in xs]
                half = (w / n / 2, h / 2)
            else:
                ys = y0 + (np.arange(n) + 0.5) * h / n
                centres = [((x0 + x1) / 2, y) for y in ys]
                half = (w / 2, h / n / 2)
            sd = (softness * half[0], softness * half[1])
            penalties += [Bump(c, sd, weight=weight, dims=dims) for c in centres]
        return cls([goal], penalties)

    def to_dict(self) -> dict:
        """JSON-ready description (:meth:`from_dict` rebuilds the cost)."""
        return {
            "kind": "constrained",
            "goals": [b.to_dict() for b in self.goals],
            "obstacles": [b.to_dict() for b in self.obstacles],
        }

    @classmethod
    def from_dict(cls, d: dict) -> ConstrainedCost:
        """The cost :meth:`to_dict` described."""
        return cls(
            [Bump.from_dict(b) for b in d["goals"]], [Bump.from_dict(b) for b in d["obstacles"]]
        )

    def __repr__(self) -> str:
        return f"ConstrainedCost({len(self.goals)} goals, {len(self.obstacles)} penalties)"


# -- pictures ---------------------------------------------------------------------------------
def figure_3_3_cost(
    goal: float = 0.0,
    goal_width: float = 1.0,
    penalties: Sequence[float] = (-2.0, 1.0),
    penalty_width: float = 0.5,
    iota: float = 1.0,
) -> ConstrainedCost:
    """The one-dimensional cost of the source's Fig 3-3: one goal and two penalties (Eq 3-20)."""
    return ConstrainedCost(
        [Bump((goal,), goal_width)],
        [Bump((float(p),), penalty_width, weight=iota) for p in penalties],
    )


def plot_cost_1d(cost: ConstrainedCost, xs: np.ndarray | None = None, ax=None):
    """Draw a 1-D constrained cost: each term ``c+_k`` and ``-iota_j c-_j`` dashed, the sum solid.

    Marks the goal's centre and the minimiser of the total cost (they differ when a penalty
    is close to the goal).  Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    xs = np.linspace(-4, 4, 801) if xs is None else np.asarray(xs, dtype=float)
    X = xs[:, None]
    for k, g in enumerate(cost.goals):
        ax.plot(xs, -g(X), "--", color="tab:green", label="$c^+_k$ (goal)" if k == 0 else None)
    for j, b in enumerate(cost.obstacles):
        ax.plot(
            xs,
            b.weight * b(X),
            "--",
            color="tab:red",
            label=r"$-\iota_j c^-_j$ (penalty)" if j == 0 else None,
        )
    total = cost(X)
    ax.plot(xs, total, "k", lw=2, label="$c$ (Eq 3-20)")
    best = xs[np.argmin(total)]
    ax.axvline(cost.goals[0].centre[0], color="tab:green", lw=0.8, alpha=0.6)
    ax.plot([best], [total.min()], "o", color="k", ms=6, label=f"argmin c = {best:.2f}")
    ax.set_xlabel("state x")
    ax.set_ylabel("cost")
    ax.legend(fontsize=8, loc="upper right")
    return ax


def draw_cost_map(cost, scene, ax=None, resolution: int = 120, velocity=(0.0, 0.0)):
    """The cost over the scene's workspace (block at rest unless ``velocity`` is given)."""
    import matplotlib.pyplot as plt

    from pegtutor.scene import draw_scene

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    draw_scene(scene, ax=ax, show_start_target=True)
    gx = np.linspace(0, scene.width, resolution)
    gy = np.linspace(0, scene.height, resolution)
    XX, YY = np.meshgrid(gx, gy)
    states = np.stack(
        [XX, YY, np.full_like(XX, velocity[0]), np.full_like(XX, velocity[1])], axis=-1
    )
    im = ax.imshow(
        cost(states),
        origin="lower",
        extent=(0, scene.width, 0, scene.height),
        cmap="viridis",
        alpha=0.55,
        zorder=2,
    )
    plt.colorbar(im, ax=ax, shrink=0.8, label="cost")
    return ax


def plot_expected_saturating(
    width: float = 0.25,
    spreads: Sequence[float] = (0.01, 0.1, 0.2, 0.4),
    max_distance: float = 1.0,
    ax=None,
):
    """The expected saturating cost of a 1-D state ``N(d, s^2)`` against the distance ``d`` of
    its mean from the target, one curve per spread ``s``: far from the target a wider
    distribution is *cheaper* (it may reach the target), near it a narrower one is."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    cost = SaturatingCost([0.0], width)
    ds = np.linspace(0, max_distance, 201)
    for s in spreads:
        vals = [cost.expected(np.array([d]), np.array([[s**2]])).mean for d in ds]
        ax.plot(ds, vals, label=f"spread s = {s:g}")
    ax.set_xlabel("distance of the mean from the target (m)")
    ax.set_ylabel("E[c(x)]  (Eq 3-18)")
    ax.set_title(f"saturating cost, width {width} m", fontsize=9)
    ax.legend(fontsize=8)
    return ax
