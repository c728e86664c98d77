"""One reported pose's measured edge points and the fit that turns them into
the pose: the part of the measuring chain that the calibration and the edge
offset terms of the uncertainty run again (:mod:`.budget`).

The chain (:func:`estimate.measure`) ends, for every hole, in the edge
points its pose fit used (distorted pixels, ``Measurement.used``), their
undistortion with the camera (the paper's order), and the two-rim pose fit
(:func:`estimate.fit_two_rim_pose`; thickness 0 on a thin plate, which is
the single ellipse's maximum-likelihood pose) started from the reported
pose. Moving the camera or the points and refitting from the same start
gives the pose's sensitivities; the edges themselves are not detected
again (on a thick plate the rim passes take the detector's geometry from
the pose, a second-order effect).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import estimate

#: Arc numbers of :func:`experiments.section_vb.arcs.shift_outward` (front, back).
FRONT_ARC, BACK_ARC = 0, 1


@dataclass(frozen=True, eq=False)
class HolePoints:
    """``points_px`` (N, 2) distorted edge points, ``arcs`` (N,) each one's
    arc (0 front rim, 1 back rim), the hole's ``radius_mm``, the plate's
    ``thickness_mm``, the ``start`` pose (camera frame) and the edge noise
    ``sigma_px`` (None: the fit's residual)."""

    points_px: np.ndarray
    arcs: np.ndarray
    radius_mm: float
    thickness_mm: float
    start: estimate.Circle
    sigma_px: float | None

    def fit(self, K: np.ndarray, dist: np.ndarray, points_px: np.ndarray | None = None) -> estimate.TwoRimFit:
        """The pose fit of the (given, else the hole's own) points through the
        camera ``K, dist``, from :attr:`start`."""
        pts = self.points_px if points_px is None else points_px
        und = estimate.undistort_pixels(pts, K, dist) if np.any(dist != 0) else np.array(pts, dtype=np.float64)
        return estimate.fit_two_rim_pose(und, K, self.radius_mm, self.thickness_mm, self.start,
                                         sigma_px=self.sigma_px)

    def pose(self, K: np.ndarray, dist: np.ndarray, points_px: np.ndarray | None = None) -> np.ndarray:
        """(centre (3, mm), unit normal (3,)) of :meth:`fit`, as one vector (6,)."""
        f = self.fit(K, dist, points_px)
        return np.concatenate([f.front.center, f.front.normal])

    @classmethod
    def of_measurement(cls, m: estimate.Measurement, thickness_mm: float, start: estimate.Circle,
                       K: np.ndarray, dist: np.ndarray) -> tuple["HolePoints", estimate.TwoRimFit]:
        """A hole's points from its :class:`estimate.Measurement` and the pose
        ``start`` (its selected pose, or a branch), with the fit at the camera
        ``K, dist`` (the chain's own two-rim fit where that is the pose's)."""
        pts = np.asarray(m.edges.xy, dtype=np.float64)[m.used]
        sigma = float(m.sigma_px) if np.isfinite(m.sigma_px) else None
        hp = cls(pts, np.full(len(pts), FRONT_ARC), float(start.radius), float(thickness_mm), start, sigma)
        two = m.two_rim if m.two_rim is not None and start is m.selected else hp.fit(K, dist)
        arcs = np.where(two.labels == estimate.BACK_RIM, BACK_ARC, FRONT_ARC) if len(two.labels) == len(pts) \
            else hp.arcs
        return cls(pts, arcs, hp.radius_mm, hp.thickness_mm, start, sigma), two


__all__ = ["HolePoints", "FRONT_ARC", "BACK_ARC"]
