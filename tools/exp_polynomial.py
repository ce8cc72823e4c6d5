"""The polynomial of the compiled exponential (``pegtutor.mm_kernels._G``), recomputed.

    python tools/exp_polynomial.py

``exp(r) = 1 + r + r^2 g(r)`` on ``|r| <= ln 2 / 2`` (what is left after the reduction by
ln 2); ``g`` is taken as its Chebyshev interpolant of degree 9, computed with mpmath at 60
digits (near the minimax polynomial), and printed highest power first, with the largest
relative error of ``1 + r + r^2 g(r)`` in exact arithmetic on 20,001 points.  A developer's
tool: mpmath (a dependency of sympy) is not needed by the package.
"""

from __future__ import annotations

import mpmath as mp


def main() -> None:
    mp.mp.dps = 60
    h = mp.log(2) / 2

    def g(r):
        return mp.mpf(1) / 2 if abs(r) < mp.mpf(10) ** -30 else (mp.exp(r) - 1 - r) / r**2

    coeffs = mp.chebyfit(g, [-h, h], 10)
    worst = mp.mpf(0)
    for k in range(20_001):
        r = -h + 2 * h * k / 20_000
        p = mp.mpf(0)
        for c in coeffs:
            p = p * r + mp.mpf(float(c))  # the float64 coefficients, exact arithmetic
        worst = max(worst, abs(1 + r + p * r * r - mp.exp(r)) / mp.exp(r))
    for c in coeffs:
        print(repr(float(c)))
    print(f"largest relative error (exact arithmetic): {mp.nstr(worst, 3)}")


if __name__ == "__main__":
    main()
