"""Shared input checks: every public entry point of the package validates what it is given here.

Each check takes the *name* of the argument as the user wrote it, so the ``ValueError`` it
raises says which argument is wrong, what is wrong and what was given, e.g.

    ValueError: S must be positive semi-definite; its smallest eigenvalue is -1

Checks return the value converted (float arrays, Python ints), so a caller writes
``S = covariance("S", S, D)`` and then uses ``S``.  They run at the entry points only; the
algorithms inside trust their inputs.

Used by every module (costs, policies, GP, moment matching, PILCO, the environments, the
video readers); taught nowhere on its own.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = [
    "SYMMETRY_TOL",
    "array",
    "covariance",
    "finite",
    "gaussian",
    "integer",
    "nonnegative",
    "positive",
    "positive_definite",
    "probability",
    "real",
    "seed",
    "show",
    "symmetric",
]

#: Relative tolerance for accepting a covariance S: max|S - S^T| and -min eig(S) may be at
#: most SYMMETRY_TOL times max|S_ij| (S is then symmetrised and used as it is).
SYMMETRY_TOL = 1e-8


def show(value: object, limit: int = 60) -> str:
    """A short description of ``value`` for an error message (arrays by shape if long)."""
    if isinstance(value, np.ndarray) and value.size > 6:
        return f"an array of shape {value.shape}"
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def real(name: str, value: object) -> np.ndarray:
    """``value`` as a float array (not checked for NaN or shape); complex numbers are refused,
    not cut to their real parts (numpy's own conversion would only warn)."""
    try:
        kind = value.dtype.kind if isinstance(value, np.ndarray) else np.asarray(value).dtype.kind
        a = None if kind == "c" else np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric; got {show(value)}") from None
    if a is None:
        raise ValueError(f"{name} must be real; got complex values {show(value)}")
    return a


def array(
    name: str,
    value: object,
    shape: tuple[int | None, ...] | None = None,
    ndim: int | None = None,
    allow_nan: bool = False,
) -> np.ndarray:
    """``value`` as a finite float array; ``shape`` may hold None for "any length".

    Raises ``ValueError`` naming ``name`` if it is not numeric, has the wrong shape or holds
    NaN or inf (NaN is allowed with ``allow_nan``, inf never).
    """
    a = real(name, value)
    if shape is not None:
        ok = a.ndim == len(shape) and all(
            s is None or s == n for s, n in zip(shape, a.shape, strict=False)
        )
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            want = want.replace(",)", ")") if len(shape) != 1 else want.replace(")", ",)")
            raise ValueError(f"{name} must have shape {want}; got shape {a.shape}")
    elif ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s); got shape {a.shape}")
    bad = np.isinf(a) if allow_nan else ~np.isfinite(a)
    if np.any(bad):
        raise ValueError(f"{name} must be finite (no NaN or inf); got {show(value)}")
    return a


def finite(name: str, value: object) -> float:
    """``value`` as a finite float scalar."""
    a = array(name, value)
    if a.ndim != 0:
        raise ValueError(f"{name} must be a number; got shape {a.shape}")
    return float(a)


def positive(name: str, value: object, shape: tuple[int | None, ...] | None = None):
    """Finite and > 0 (a width, length scale, variance, time step): a float or an array."""
    a = array(name, value, shape)
    if np.any(a <= 0):
        raise ValueError(f"{name} must be positive; got {show(value)}")
    return float(a) if a.ndim == 0 else a


def nonnegative(name: str, value: object, shape: tuple[int | None, ...] | None = None):
    """Finite and >= 0 (a noise level, a penalty weight): a float or an array."""
    a = array(name, value, shape)
    if np.any(a < 0):
        raise ValueError(f"{name} must be >= 0; got {show(value)}")
    return float(a) if a.ndim == 0 else a


def probability(name: str, value: object) -> float:
    """A number in [0, 1]."""
    p = finite(name, value)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1]; got {show(value)}")
    return p


def integer(name: str, value: object, minimum: int | None = None) -> int:
    """A whole number (an int, or a float with no fraction; not a bool), at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a whole number; got {show(value)}")
    if not np.isfinite(float(value)) or int(value) != value:
        raise ValueError(f"{name} must be a whole number; got {show(value)}")
    n = int(value)
    if minimum is not None and n < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}; got {n}")
    return n


def flag(name: str, value: object) -> bool:
    """True or False (a Python or numpy bool; not 0 or 1, which are more often a slip)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {show(value)}")
    return bool(value)


def one_of(name: str, value: object, choices: tuple) -> object:
    """One of ``choices`` (of the same type and equal), returned unchanged."""
    if not any(type(value) is type(c) and value == c for c in choices):
        raise ValueError(f"{name} must be one of {choices}, got {show(value)}")
    return value


def seed(name: str, value: object):
    """A random seed: None, a whole number >= 0, or a numpy ``Generator`` / ``SeedSequence``
    (what ``numpy.random.default_rng`` takes), returned unchanged except ints."""
    if value is None or isinstance(value, (np.random.Generator, np.random.SeedSequence)):
        return value
    return integer(name, value, minimum=0)


def covariance(name: str, S: object, D: int, tol: float = SYMMETRY_TOL) -> np.ndarray:
    """A (D, D) covariance: finite, symmetric and positive semi-definite within ``tol``
    (relative to its largest entry).

    Returns it exactly symmetrised.
    """
    S = array(name, S, (D, D))
    if S.size == 0:
        return S
    scale = float(np.abs(S).max())
    asym = float(np.abs(S - S.T).max())
    if asym > tol * scale:
        raise ValueError(f"{name} must be symmetric; max|{name} - {name}^T| = {asym:.3g}")
    S = 0.5 * (S + S.T)
    low = float(np.linalg.eigvalsh(S)[0])
    if low < -tol * scale:
        raise ValueError(
            f"{name} must be positive semi-definite; its smallest eigenvalue is {low:.3g}"
        )
    return S


def symmetric(name: str, A: np.ndarray, tol: float = SYMMETRY_TOL) -> np.ndarray:
    """A square matrix that is symmetric within ``tol`` (relative to its largest entry),
    returned unchanged (not symmetrised: a caller that reads one triangle gets what it was given)."""
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be a square matrix; got shape {A.shape}")
    if A.size:
        asym = float(np.abs(A - A.T).max())
        if asym > tol * float(np.abs(A).max()):
            raise ValueError(f"{name} must be symmetric; max|{name} - {name}^T| = {asym:.3g}")
    return A


def positive_definite(name: str, S: object, D: int) -> np.ndarray:
    """A (D, D) symmetric positive definite matrix (a width matrix, a precision)."""
    S = covariance(name, S, D)
    if S.size and float(np.linalg.eigvalsh(S)[0]) <= 0:
        raise ValueError(f"{name} must be positive definite; it is singular")
    return S


def gaussian(
    m: object, S: object, D: int | None = None, m_name: str = "m", S_name: str = "S"
) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and covariance (D, D) of a Gaussian; D is taken from ``m`` if not given."""
    m = array(m_name, m, (None,) if D is None else (D,))
    return m, covariance(S_name, S, m.shape[0])
