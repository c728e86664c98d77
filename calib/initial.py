"""The initial value: OpenCV's calibration on ellipse centres (what everyone does).

Each hole's edge points are fitted with an ellipse (the numerically stable
direct least-squares fit of Halir & Flusser 1998, after Fitzgibbon et al. 1999:
``estimate.fit_algebraic``)
and its centre is handed to ``cv2.calibrateCamera`` (Zhang 2000's closed form
then Levenberg-Marquardt) as the image of the hole's centre. That is biased: the
centre of a circle's image ellipse is not the image of the circle's centre
(Heikkila 2000, Sec. 3; Datta et al. 2009; OpenCV issue #7030 "circle grid
centres are biased under perspective"), and for a thick plate the visible
aperture is not even an ellipse. The result is the starting point of the
conic bundle adjustment (``bundle.py``) and the baseline it is compared with.

For a single pose of the plate moved by a translation stage (the paper's
non-coplanar set-up; Tsai 1987) there is only one orientation, which Zhang's
method cannot use; the initial value is then the direct linear transform of the
non-coplanar point set (Hartley & Zisserman 2003, Sec. 7.1), decomposed into
K [R | t] by ``cv2.decomposeProjectionMatrix``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

import estimate

from .errors import DegenerateViewsError, InvalidCalibInputError, TooFewViewsError
from .model import DistortionModel
from .views import ViewData

#: A view whose depth varies across the plate by less than this fraction (the
#: perspective part of its plate-to-image homography) counts as face-on: about
#: a 2 degree tilt of a 225 mm plate at 800 mm. Zhang's method needs views
#: that are not all face-on (his Sec. 3.3 degenerate configurations).
FACE_ON_DEPTH_VARIATION = 0.005


def ellipse_centre(points: np.ndarray) -> np.ndarray:
    """Centre (2,) of the direct least-squares ellipse through points (N, 2),
    pixels (``estimate.fit_algebraic``: Halir & Flusser 1998 on normalised
    points)."""
    try:
        return np.asarray(estimate.fit_algebraic(points).to_ellipse()[:2])
    except estimate.EstimateError as exc:
        raise InvalidCalibInputError(f"a hole's {len(points)} edge points fit no ellipse: {exc}") from exc


def ellipse_centres(data: ViewData) -> np.ndarray:
    """Centre (H, 2) of the ellipse fitted to each hole's edge points (distorted px)."""
    return np.array([ellipse_centre(data.points[s]) for s in data.hole_slices])


def depth_variation(plate_xy: np.ndarray, image_uv: np.ndarray) -> float:
    """Largest relative depth change across the plate, from the perspective row
    of the plate-to-image homography (independent of K)."""
    H, _ = cv2.findHomography(plate_xy.astype(np.float64), image_uv.astype(np.float64), 0)
    if H is None:
        raise DegenerateViewsError("no plate-to-image homography: the holes are collinear or coincident")
    H = H / H[2, 2]
    xy = plate_xy - plate_xy.mean(axis=0)
    base = 1 + H[2, :2] @ plate_xy.mean(axis=0)
    return float(np.max(np.abs(xy @ H[2, :2])) / abs(base))


@dataclass
class InitialCalibration:
    """The initial value: K, dist (5,), per-group (rvec, tvec), and OpenCV's own
    report where it ran (RMS reprojection px, per-view RMS, std of intrinsics)."""

    K: np.ndarray
    dist: np.ndarray
    rvecs: np.ndarray  # (G, 3)
    tvecs: np.ndarray  # (G, 3)
    method: str
    rms_px: float
    per_view_rms_px: np.ndarray
    opencv_std: np.ndarray | None
    view_rvecs: np.ndarray  # (V, 3), poses of the views themselves
    view_tvecs: np.ndarray


def _check_views(data: ViewData, model: DistortionModel, centres: np.ndarray) -> None:
    if data.n_groups == 1:
        xyz = data.hole_plate_xyz - data.hole_plate_xyz.mean(axis=0)
        sv = np.linalg.svd(xyz, compute_uv=False)
        if sv[-1] < 1e-3 * sv[0]:
            raise TooFewViewsError(
                "one pose of a plane does not determine the intrinsics: give at least 2 views of the plate in "
                "different orientations, or stage offsets out of the plate plane (the non-coplanar set-up)"
            )
        return
    if model.skew and data.n_views < 3:
        raise TooFewViewsError(f"a model with skew needs at least 3 views, got {data.n_views}")
    dv = [depth_variation(data.hole_plate_xyz[data.hole_view == v, :2], centres[data.hole_view == v]) for v in range(data.n_views)]
    if max(dv) < FACE_ON_DEPTH_VARIATION:
        raise DegenerateViewsError(
            f"every view is face-on (largest depth variation across the plate {max(dv):.2e} < "
            f"{FACE_ON_DEPTH_VARIATION}): the focal length is not determined; tilt the plate in some views"
        )


def opencv_calibration(data: ViewData, model: DistortionModel, centres: np.ndarray) -> InitialCalibration:
    """``cv2.calibrateCamera`` on the image points ``centres`` (H, 2, distorted
    px) of the holes of ``data``, with the per-group poses of its views."""
    obj, img = [], []
    for v in range(data.n_views):
        sel = data.hole_view == v
        xyz = data.hole_plate_xyz[sel] - data.offsets[v]  # the plate's own plane, z = 0
        obj.append(xyz.astype(np.float32).reshape(-1, 1, 3))
        img.append(centres[sel].astype(np.float32).reshape(-1, 1, 2))
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    rms, K, dist, rv, tv, std_i, _, per_view = cv2.calibrateCameraExtended(
        obj, img, data.image_size, None, None, flags=model.opencv_flags, criteria=crit
    )
    rv = np.array([r.ravel() for r in rv])
    tv = np.array([t.ravel() for t in tv])
    grv, gtv = np.zeros((data.n_groups, 3)), np.zeros((data.n_groups, 3))
    for g in range(data.n_groups):
        v = int(np.flatnonzero(data.view_group == g)[0])
        R, _ = cv2.Rodrigues(rv[v])
        grv[g], gtv[g] = rv[v], tv[v] - R @ data.offsets[v]
    d5 = np.zeros(5)
    d5[:] = dist.ravel()[:5]
    return InitialCalibration(K, d5, grv, gtv, "opencv", float(rms), per_view.ravel(), std_i.ravel()[:9], rv, tv)


def _dlt(xyz: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Projection matrix (3, 4) of non-coplanar points by the normalised DLT."""
    mx, mu = xyz.mean(0), uv.mean(0)
    sx = np.sqrt(3) / np.sqrt(np.mean(np.sum((xyz - mx) ** 2, 1)))
    su = np.sqrt(2) / np.sqrt(np.mean(np.sum((uv - mu) ** 2, 1)))
    Tx = np.diag([sx, sx, sx, 1.0])
    Tx[:3, 3] = -sx * mx
    Tu = np.diag([su, su, 1.0])
    Tu[:2, 2] = -su * mu
    X = np.column_stack([xyz, np.ones(len(xyz))]) @ Tx.T
    u = np.column_stack([uv, np.ones(len(uv))]) @ Tu.T
    z = np.zeros_like(X)
    A = np.vstack([np.hstack([X, z, -u[:, :1] * X]), np.hstack([z, X, -u[:, 1:2] * X])])
    P = np.linalg.svd(A)[2][-1].reshape(3, 4)
    return np.linalg.inv(Tu) @ P @ Tx


def _from_dlt(data: ViewData, centres: np.ndarray) -> InitialCalibration:
    P = _dlt(data.hole_plate_xyz, centres)
    K, R, C = cv2.decomposeProjectionMatrix(P)[:3]
    K = K / K[2, 2]
    S = np.diag(np.sign(np.diag(K)))
    K, R = K @ S, S @ R
    if np.linalg.det(R) < 0:
        R = -R
    C = C[:3, 0] / C[3, 0]
    t = -R @ C
    rv = cv2.Rodrigues(R)[0].ravel()
    K[0, 1] = 0.0
    view_t = np.array([t + R @ o for o in data.offsets])
    return InitialCalibration(K, np.zeros(5), rv[None], t[None], "dlt", float("nan"), np.full(data.n_views, np.nan), None, np.tile(rv, (data.n_views, 1)), view_t)


def initial_from_calibration(data: ViewData, start) -> InitialCalibration:
    """The initial value taken from an earlier calibration ``start``
    (:class:`calib.Calibration`) of the same views (the rim passes of
    ``calib/images.py``: each pass starts where the last one ended): its K,
    distortion and each pose group's pose (from the group's first view).

    Raises :class:`InvalidCalibInputError` where ``start`` has another number of views.
    """
    if len(start.rvecs) != data.n_views:
        raise InvalidCalibInputError(f"the start calibration has {len(start.rvecs)} views, the data {data.n_views}")
    rv, tv = np.asarray(start.rvecs, float), np.asarray(start.tvecs, float)
    grv, gtv = np.zeros((data.n_groups, 3)), np.zeros((data.n_groups, 3))
    for g in range(data.n_groups):
        v = int(np.flatnonzero(data.view_group == g)[0])
        R, _ = cv2.Rodrigues(rv[v])
        grv[g], gtv[g] = rv[v], tv[v] - R @ data.offsets[v]
    return InitialCalibration(np.asarray(start.K, float).copy(), np.asarray(start.dist_coeffs, float).copy(), grv, gtv,
                              "previous calibration", float(start.rms_px), np.asarray(start.per_view_rms_px, float),
                              None, rv, tv)


def initial_calibration(data: ViewData, model: DistortionModel) -> InitialCalibration:
    """Check that the views determine the camera, then compute the initial value:
    ``cv2.calibrateCamera`` on ellipse centres when there are two or more pose
    groups, the DLT of the non-coplanar points for a single stage-moved pose.

    Raises :class:`TooFewViewsError` or :class:`DegenerateViewsError` with the reason.
    """
    centres = ellipse_centres(data)
    _check_views(data, model, centres)
    if data.n_groups == 1:
        return _from_dlt(data, centres)
    return opencv_calibration(data, model, centres)
