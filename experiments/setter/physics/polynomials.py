"""Real roots of the small polynomials of the ball world (impact planning, swept contact)."""

from __future__ import annotations

import numpy as np

#: Imaginary part (relative) below which a root of the polynomial is taken as real.
IMAGINARY_TOLERANCE = 1e-7


def real_roots(coefficients: np.ndarray, newton_steps: int = 3) -> list[float]:
    """Real roots, ascending, of the polynomial (highest power first).

    ``numpy.roots`` (companion-matrix eigenvalues) then a few Newton steps on each real root,
    which restores the digits the eigenvalue solver loses. An all-zero polynomial has none.
    """
    scale = float(np.max(np.abs(coefficients)))
    if scale == 0.0:
        return []
    polynomial = np.asarray(coefficients, dtype=float) / scale
    derivative = np.polyder(polynomial)
    roots = []
    for root in np.roots(polynomial):
        if abs(root.imag) > IMAGINARY_TOLERANCE * max(1.0, abs(root.real)):
            continue
        x = float(root.real)
        for _ in range(newton_steps):
            slope = float(np.polyval(derivative, x))
            if slope == 0.0:
                break
            x -= float(np.polyval(polynomial, x)) / slope
        roots.append(x)
    return sorted(roots)
