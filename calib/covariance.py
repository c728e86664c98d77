"""The parameter covariance of a least-squares calibration.

First-order (Gauss-Newton) covariance at the optimum: ``Sigma = s^2 (J^T J)^-1``
with J the Jacobian of the weighted residuals and ``s^2 = |r|^2 / (m - n)`` the
residual variance (m residuals, n parameters), i.e. the per-point sigmas are
trusted up to one common scale estimated from the fit (Hartley & Zisserman
2003, Sec. 5.2; Zhang 2000, Sec. 3.4 for its use in calibration). Subpixel
edge points are not independent: a moment window spans several neighbouring
points, so with ``k`` points per independent one each point carries ``1/k`` of
the information a lone point would: ``Sigma = s^2 (J^T diag(1/k) J)^-1``
(``s^2`` still from the residuals, which estimate the per-point variance
either way; the sandwich form for correlation of ``k`` neighbours, to first
order). It leaves out: correlated or non-Gaussian edge noise, errors of the plate's geometry
(pitch, radius, thickness), and model error (e.g. distortion terms not in the
model); ``bench/bench_calib.py`` checks it against repeated noise draws.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse

from ._errors import DegenerateViewsError

#: The normalised normal matrix is rank-deficient (the data do not determine
#: the parameters) when its reciprocal condition number is below this.
RCOND_MIN = 1e-14


def parameter_covariance(
    jacobian: "scipy.sparse.spmatrix | np.ndarray",
    residuals: np.ndarray,
    names: list[str],
    points_per_independent: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """``(Sigma, s2)``: the covariance (n, n) of the parameters and the residual
    variance; ``points_per_independent`` (m,) the correlation factor k of each
    residual (module docstring; default 1). Raises :class:`DegenerateViewsError`
    naming the worst-determined parameter when ``J^T J`` is (numerically) singular."""
    J = jacobian
    if points_per_independent is not None:
        w = 1.0 / np.sqrt(np.asarray(points_per_independent, dtype=np.float64))
        Jw = J.multiply(w[:, None]).tocsr() if scipy.sparse.issparse(J) else J * w[:, None]
    else:
        Jw = J
    JTJ = (Jw.T @ Jw).toarray() if scipy.sparse.issparse(J) else Jw.T @ Jw
    m, n = J.shape
    if m <= n:
        raise DegenerateViewsError(f"{m} residuals for {n} parameters: the calibration is not determined")
    s2 = float(residuals @ residuals) / (m - n)
    dscale = np.sqrt(np.diag(JTJ))
    if np.any(dscale == 0):
        raise DegenerateViewsError(f"parameter {names[int(np.argmin(dscale))]} does not affect the residuals")
    N = JTJ / np.outer(dscale, dscale)
    w, V = np.linalg.eigh(N)
    if w[0] < RCOND_MIN * w[-1]:
        worst = names[int(np.argmax(np.abs(V[:, 0])))]
        raise DegenerateViewsError(f"the views do not determine the parameters (rcond {w[0] / w[-1]:.1e}); worst: {worst}")
    Ninv = (V / w) @ V.T
    return s2 * Ninv / np.outer(dscale, dscale), s2
