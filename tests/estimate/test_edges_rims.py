"""Subpixel edges along a thick plate's visible aperture, with the rims' own
local geometry (estimate.RimPair), on an exactly area-sampled image.

The aperture (intersection of two ellipse discs: a 6 mm plate's hole at 30
degrees, holes ~55 px across) is rasterised by 20 x 20 supersampling per
pixel: coverage quantisation of 1/400 per edge pixel averages to ~1e-3 px
over a moment window, well under the issue's 0.02 px bound.
"""

import numpy as np
import pytest

from estimate import Circle, InvalidInputError
from estimate import RimPair, project_circle, split_rims, subpixel_edges, visible_aperture
from estimate.edges.geometry import aperture_local_geometry

from tests.support.rim_images import K, lit_wall_image, rims_at

TILT = np.deg2rad(30.0)
FRONT = Circle(np.array([0.0, 0.0, 864.0]), np.array([0.0, np.sin(TILT), -np.cos(TILT)]), 12.5)
BACK = Circle(FRONT.center - 6.0 * FRONT.normal, FRONT.normal, 12.5)
RIMS = RimPair(project_circle(FRONT, K), project_circle(BACK, K))


def _aperture_image(n=120, sub=20):
    s = (np.arange(sub) + 0.5) / sub - 0.5
    v, u = np.mgrid[0:n, 0:n]
    shape = (n, n, sub, sub)
    uu = np.broadcast_to(u[..., None, None] + s[None, None, None, :], shape).ravel()
    vv = np.broadcast_to(v[..., None, None] + s[None, None, :, None], shape).ravel()
    h = np.column_stack([uu, vv, np.ones_like(uu)])
    inside = np.ones(len(uu), bool)
    for conic in RIMS:
        inside &= np.einsum("ij,jk,ik->i", h, conic.matrix, h) <= 0
    return inside.reshape(n, n, sub * sub).mean(axis=2)


@pytest.fixture(scope="module")
def image():
    return _aperture_image()


def _errors_far_from_corners(xy, corner_clearance_px):
    """Signed distance (px) of points to the aperture, for points farther than
    ``corner_clearance_px`` from both corners."""
    sp = split_rims(xy, *RIMS, corner_margin_px=0.0)
    far = np.min(np.linalg.norm(xy[:, None] - sp.corners[None], axis=2), axis=1) > corner_clearance_px
    return np.max(sp.distances, axis=1)[far], sp.labels[far]


def test_local_geometry_takes_the_attaining_rim():
    ap = visible_aperture(FRONT, 6.0, K, n=200)
    geo, d, lab = aperture_local_geometry(RIMS, ap.points)
    assert np.array_equal(lab, ap.labels)
    assert np.max(np.abs(d)) < 1e-6  # the points lie on the boundary
    assert np.max(np.linalg.norm(geo.foot - ap.points, axis=1)) < 1e-6


@pytest.mark.parametrize("detector", ["moment", "gradient"])
def test_rims_remove_the_one_ellipse_curvature_bias(image, detector):
    # Window support (moment: half-diagonal 6.4 px; gradient: 3 sigma + 1.5)
    # must clear the corners, where neither rim's model holds.
    clearance = 6.5
    coarse = project_circle(Circle(FRONT.center - 3.0 * FRONT.normal, FRONT.normal, 12.0), K)
    with_rims = subpixel_edges(image, coarse, method=detector, rims=RIMS)
    plain = subpixel_edges(image, coarse, method=detector)
    e_rims, lab = _errors_far_from_corners(with_rims.xy, clearance)
    e_plain, _ = _errors_far_from_corners(plain.xy, clearance)
    assert set(lab) == {0, 1} and len(e_rims) > 100
    # The bound for noise-free edges (moment measured 0.002 px RMS;
    # gradient 0.01, whose Gaussian-fit offsets are exact only for a straight
    # blurred step).
    assert np.sqrt(np.mean(e_rims**2)) < (0.01 if detector == "moment" else 0.02)
    assert np.max(np.abs(e_rims)) < 0.02 if detector == "moment" else True
    if detector == "moment":
        # One ellipse through the aperture is wrong in curvature by ~0.02 1/px near
        # the corners: a bias ~ h^2 / 6 * 0.02 = 0.06 px there (measured ~0.04 RMS).
        assert np.sqrt(np.mean(e_plain**2)) > 3 * np.sqrt(np.mean(e_rims**2))


def test_rims_must_be_a_rim_pair(image):
    with pytest.raises(InvalidInputError):
        subpixel_edges(image, RIMS.front, method="moment", rims=(RIMS.front, RIMS.back, 1))
    with pytest.raises(InvalidInputError):
        subpixel_edges(image, RIMS.front, method="gradient", rims="front")



def _aperture_errors(xy, rims, corner_clearance_px):
    sp = split_rims(xy, *rims, corner_margin_px=0.0)
    far = np.min(np.linalg.norm(xy[:, None] - sp.corners[None], axis=2), axis=1) > corner_clearance_px
    return np.max(sp.distances, axis=1)[far], sp.labels[far]


@pytest.mark.parametrize("tilt_deg", [10.0, 30.0, 60.0])
def test_moment_wall_model_leaves_no_back_rim_bias(tilt_deg):
    # The wall model (estimate.edges.moment.wall): face level from outside the front
    # rim, each window's own wall level from its wall pixels weighted by
    # their wall coverage, the window's area inside the front rim exact.
    # Crescents (max width) of 1.7 px at 10 deg (too few wall pixels in a
    # window: the level from a wider stretch of the crescent), 4.6 px at 30,
    # 13 px at 60 (wider than the window, whose centre then lies inside the
    # front rim's evolute: an osculating circle there moved the edge by
    # 0.4 px). Measured back-rim mean (px): 0.0021 at 10 deg, 0.0027 at 30,
    # 0.0027 at 60 (the wall is brighter next to the back rim than the wall
    # pixels that estimate its level); RMS <= 0.0036. The tolerance is the
    # depth floor's scale: 1 mm of depth is ~0.03 px of mean edge offset on
    # these holes, 0.004 px is 0.13 mm against the floor's 0.3 mm.
    front, rims = rims_at(tilt_deg)
    img = lit_wall_image(rims)
    coarse = project_circle(Circle(front.center - 3.0 * front.normal, front.normal, 12.0), K)
    e = subpixel_edges(img, coarse, method="moment", rims=rims, local_outside=True)
    err, lab = _aperture_errors(e.xy, rims, 6.5)
    back = err[lab == 1]
    assert len(back) > 20 and abs(back.mean()) < 0.004 and np.sqrt(np.mean(back**2)) < 0.006
    assert np.sqrt(np.mean(err[lab == 0] ** 2)) < 0.006
    # Without the wall model (one outside level for the whole boundary) the
    # lit crescent moves the back-rim edge outwards (0.28 px at 30 deg).
    plain = subpixel_edges(img, coarse, method="moment", rims=rims)
    err_p, lab_p = _aperture_errors(plain.xy, rims, 6.5)
    assert err_p[lab_p == 1].mean() > 0.03
