"""Checking moment matching against Monte Carlo: sample moments, their errors, z-scores.

``07_moment_matching.ipynb`` checks the exact moments of
:func:`pegtutor.moment_matching.moment_match` against draws: push samples of the input Gaussian through the GP
(:func:`pegtutor.moment_matching.sample_outputs`), take their sample moments with standard
errors (:func:`monte_carlo_moments`), and measure how far the exact moments are from them in
standard errors (:func:`z_scores`, plotted by :func:`plot_z_scores`).  If the moments are
exact, the z-scores behave like draws from a standard normal.  Everything here is re-exported
by :mod:`pegtutor.moment_matching`.

Taught in ``07_moment_matching.ipynb``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pegtutor.moment_matching import MomentMatch

__all__ = ["monte_carlo_moments", "plot_z_scores", "z_scores"]


def monte_carlo_moments(x: np.ndarray, y: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Sample moments of Monte Carlo draws and their standard errors.

    Parameters
    ----------
    x, y
        (N, D) inputs and (N, E) outputs, e.g. from :func:`sample_outputs`.

    Returns
    -------
    dict
        ``"mean"``: (E,) sample mean of y and its standard error; ``"cov"``: (E, E) sample
        covariance and standard errors; ``"cross_cov"``: (D, E) sample Cov[x, y] and
        standard errors.  A standard error is the standard deviation of the averaged terms
        over sqrt(N).  Taught in ``07_moment_matching.ipynb``.
    """
    N = x.shape[0]
    dx, dy = x - x.mean(0), y - y.mean(0)
    yy = dy[:, :, None] * dy[:, None, :]
    xy = dx[:, :, None] * dy[:, None, :]
    root = np.sqrt(N)
    return {
        "mean": (y.mean(0), y.std(0) / root),
        "cov": (yy.mean(0), yy.std(0) / root),
        "cross_cov": (xy.mean(0), xy.std(0) / root),
    }


_MOMENTS = ("mean", "cov", "cross_cov")


def z_scores(
    mm: MomentMatch, mc: dict[str, tuple[np.ndarray, np.ndarray]]
) -> dict[str, np.ndarray]:
    """How far the exact moments are from Monte Carlo, in Monte Carlo standard errors.

    ``mm`` is a :class:`MomentMatch`, ``mc`` the output of :func:`monte_carlo_moments` for
    draws of the same input Gaussian.  Returns ``{"mean": (E,), "cov": (E, E),
    "cross_cov": (D, E)}`` of ``(exact - sample) / standard error``.  If the moments are
    exact, the entries behave like draws from a standard normal: about 95 % within +-2.

    Taught in ``07_moment_matching.ipynb``.
    """
    out = {}
    for key in _MOMENTS:
        value, se = mc[key]
        exact = np.asarray(getattr(mm, key))
        if exact.shape != np.shape(value):
            raise ValueError(
                f"{key}: moment matching has shape {exact.shape}, Monte Carlo {np.shape(value)}"
            )
        out[key] = (exact - value) / se
    return out


def plot_z_scores(z: dict[str, np.ndarray], axes: np.ndarray | None = None) -> np.ndarray:
    """Bar charts of the z-scores of :func:`z_scores`, one panel per moment, +-2 shaded.

    Returns the array of three Axes.  Taught in ``07_moment_matching.ipynb``.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(10.5, 3.4), layout="constrained")
    names = {"mean": "mean", "cov": "covariance", "cross_cov": "Cov[x, Δ]"}
    for ax, key in zip(axes, _MOMENTS, strict=True):
        values = np.asarray(z[key])
        shape = " × ".join(str(n) for n in values.shape)
        ax.bar(range(values.size), values.ravel(), color="#3182bd")
        ax.axhspan(-2, 2, color="#dddddd", zorder=0)
        top = max(4.5, 1.1 * float(np.abs(values).max()))
        ax.set_ylim(-top, top)
        ax.set_title(f"{names[key]} ({shape}): z-scores")
        ax.set_xlabel("entry")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # entries are whole numbers
    axes[0].set_ylabel("(exact − Monte Carlo) / std error")
    return axes
