"""Subpixel edge points of one boundary, as every detector returns them.

Pixels follow ``docs/conventions.md``: ``(u, v) = (column, row)``, integer
coordinates at pixel centres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InsufficientDataError

#: Fewest edge points :func:`estimate.subpixel_edges` returns without raising:
#: an ellipse has 5 degrees of freedom.
MIN_EDGE_POINTS = 5


@dataclass(frozen=True, eq=False)
class EdgePoints:
    """Subpixel edge points of one boundary.

    Attributes
    ----------
    xy : (N, 2) float array
        Edge positions ``(u, v)`` in pixels (``docs/conventions.md``), in the
        image as given (distorted, if the lens distorts).
    normals : (N, 2) float array
        Unit normals pointing out of the blob (from its inside grey level
        towards its outside one).
    sigma_px : (N,) float array
        First-order standard deviation of each point along its normal from
        the image noise (pixels); neighbouring points share pixels, so their
        errors are correlated (see the detector's docstring).
    method : str
        ``"moment"`` or ``"gradient"``.
    levels : (float, float)
        Inside and outside grey levels used.
    bias_correction_px : (N,) float array
        Outward shift already applied to each point to remove the detector's
        curvature bias (zeros where the detector has none).
    n_rejected : int
        Candidates the detector discarded: windows (moment) or gradient
        maxima near the boundary model (gradient) with no edge, an
        ambiguous one, or one outside the model's range.
    profile_sigma_px : float
        Median width (sd, pixels) of the edge profile where the detector
        measures it (``"gradient"``), else NaN.
    points_per_independent : float
        How many neighbouring points share one point's worth of independent
        information (their windows or filters overlap): the factor by which a
        fit that treats the points as independent underestimates its
        variances. 1 for independent points.
    common_gain_px : (N, k) float array or None
        Shift of each point along its normal (px) per unit error of each of
        the k grey levels the detector estimated once for the whole boundary
        (moment: the inside level, the blob-wide outside level, the wall
        level): noise common to all points, which ``sigma_px`` leaves out.
        None where the detector has none (gradient).
    common_sigma : (k,) float array or None
        Standard deviations of those k level estimates.
    """

    xy: np.ndarray
    normals: np.ndarray
    sigma_px: np.ndarray
    method: str
    levels: tuple[float, float] = (np.nan, np.nan)
    bias_correction_px: np.ndarray | None = None
    n_rejected: int = 0
    profile_sigma_px: float = float("nan")
    points_per_independent: float = 1.0
    common_gain_px: np.ndarray | None = None
    common_sigma: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.xy)


def check_count(points: EdgePoints) -> EdgePoints:
    """Raise :class:`InsufficientDataError` unless ``points`` has at least
    :data:`MIN_EDGE_POINTS` points."""
    if len(points) < MIN_EDGE_POINTS:
        raise InsufficientDataError(
            f"{points.method} detector found {len(points)} edge points, fewer than the {MIN_EDGE_POINTS} "
            f"an ellipse needs ({points.n_rejected} candidate windows rejected)"
        )
    return points


__all__ = ["EdgePoints", "MIN_EDGE_POINTS", "check_count"]
