"""Blob detection and grid identification on analytic back-lit plates."""

import numpy as np
import pytest

from estimate import FeatureNotFoundError, ImageError
from estimate import detect_holes, identify_grid
from estimate.edges.moment.area import rect_disc_area


def plate_image(centres, R, shape=(200, 260), lo=0.05, hi=0.9):
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    cover = np.zeros(shape)
    for cu, cv in centres:
        cover += rect_disc_area(u - 0.5 - cu, u + 0.5 - cu, v - 0.5 - cv, v + 0.5 - cv, R)
    return lo + (hi - lo) * np.clip(cover, 0, 1)


def perspective_grid(rows, cols, H=None):
    """Grid nodes (row, col) and their image (u, v) through a mild perspective
    homography of the plate's (x, y) = (col, row): a plate seen from its front,
    +x to the right and so +y up (v = 35 + 36 (rows - 1 - row) + ...)."""
    if H is None:
        H = np.array([[38.0, -6.0, 40.0 + 6.0 * (rows - 1)], [-4.0, -36.0, 35.0 + 36.0 * (rows - 1)],
                      [0.0006, -0.004, 1.0 + 0.004 * (rows - 1)]])
    rc = np.array([(r, c) for r in range(rows) for c in range(cols)])
    p = np.column_stack([rc[:, 1], rc[:, 0], np.ones(len(rc))]) @ H.T
    return rc, p[:, :2] / p[:, 2:]


def test_detects_and_identifies_with_missing_merged_and_cut_holes():
    rc, uv = perspective_grid(4, 5)
    keep = np.ones(len(rc), bool)
    keep[7] = False  # a missing hole (row 1, col 2)
    centres = [tuple(p) for p in uv[keep]]
    centres.append((3.0, 100.0))  # a blob cut by the left border
    centres.append((230.0, 170.0))
    centres.append((244.0, 170.0))  # two overlapping: merged
    img = plate_image(centres, 7.0)
    det = detect_holes(img)
    reasons = [r.reason for r in det.rejected]
    assert len(det.blobs) == keep.sum()  # every full hole kept, nothing else
    assert sum("border" in r for r in reasons) == 1
    assert sum(("merged" in r) for r in reasons) == 1
    # Blob centroids of a thresholded disc are within ~0.1 px of the truth.
    got = np.array([b.centroid for b in det.blobs])
    d = np.linalg.norm(got[:, None] - uv[keep][None], axis=2)
    assert np.all(d.min(axis=1) < 0.15)
    ident = identify_grid(det, 4, 5)
    truth = rc[keep][np.argmin(d, axis=1)]
    np.testing.assert_array_equal(ident.ids, truth)  # exact ids despite the gap
    assert not ident.offset_ambiguous


def test_grid_orientation_follows_the_plate_frame_and_the_hint():
    rc, uv = perspective_grid(3, 4)
    # +y of the plate points up in the image: row 0 is the bottom row.
    assert uv[rc[:, 0] == 0, 1].min() > uv[rc[:, 0] == 2, 1].max()
    np.testing.assert_array_equal(identify_grid(uv, 3, 4).ids, rc)
    # The plate turned by 180 degrees in its plane (camera upside down): the
    # image alone is the same kind of grid; the hint that +x points left
    # resolves it, and the default hint gives the rotated ids, not an error.
    flipped = uv.mean(0) * 2 - uv
    np.testing.assert_array_equal(identify_grid(flipped, 3, 4, x_axis_px=(-1.0, 0.1)).ids, rc)
    np.testing.assert_array_equal(identify_grid(flipped, 3, 4).ids, (2, 3) - rc)
    # A hint half-way between the two axes is refused, not guessed.
    with pytest.raises(FeatureNotFoundError, match="x_axis_px"):
        identify_grid(uv, 3, 4, x_axis_px=(1.0, 1.0))


def test_dark_polarity_finds_a_silhouette():
    img = 0.95 - plate_image([(120.0, 90.0)], 20.0, lo=0.0, hi=0.85)
    det = detect_holes(img, polarity="dark")
    assert len(det.blobs) == 1
    e = det.blobs[0].ellipse
    assert e.cu == pytest.approx(120.0, abs=0.05) and e.a == pytest.approx(20.0, abs=0.3)


@pytest.mark.parametrize(
    "image, words",
    [
        (np.zeros((0, 10)), "empty"),
        (np.full((50, 50), 0.4), "constant"),
        (np.zeros((50, 50)), "black"),
        (np.full((50, 50), 255, np.uint8), "saturated"),
    ],
)
def test_unmeasurable_images_raise_image_error(image, words):
    with pytest.raises(ImageError, match=words):
        detect_holes(image)


def test_mostly_saturated_uint16_image_raises():
    img = np.full((40, 40), 65535, np.uint16)
    img[:10] = 100
    with pytest.raises(ImageError, match="saturated"):
        detect_holes(img)


def test_no_hole_raises_feature_not_found():
    img = plate_image([(1.0, 60.0)], 9.0)  # the only blob is cut by the border
    with pytest.raises(FeatureNotFoundError, match="border"):
        detect_holes(img)


# --------------------------------------------------------------------------- steep views, any roll
def _plate_view(tilt_deg, axis_deg, roll_deg, k1, rows=5, cols=6, pitch=37.0, distance=800.0):
    """True centres (u, v) of a rows x cols plate (plate frame of
    docs/conventions.md) seen at ``tilt_deg`` about an in-plane axis at
    ``axis_deg`` to the plate's x, the camera rolled by ``roll_deg``, 640 x
    480, fx = 1900 px, radial distortion k1; and the image direction of +x at
    the grid centre (the set-up's hint)."""
    from estimate import distort_pixels

    def rot(axis, a):
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        W = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(a) * W + (1 - np.cos(a)) * W @ W

    K = np.array([[1900.0, 0, 320], [0, 1900.0, 240], [0, 0, 1]])
    a = np.radians(axis_deg)
    R = rot([0, 0, 1], np.radians(roll_deg)) @ rot([np.cos(a), np.sin(a), 0], np.radians(tilt_deg)) @ np.diag([1.0, -1, -1])
    rc = np.array([(r, c) for r in range(rows) for c in range(cols)])
    P = np.column_stack([rc[:, 1] * pitch, rc[:, 0] * pitch, np.zeros(len(rc))])
    centre = P.mean(0)
    t = np.array([0, 0, distance]) - R @ centre
    X = (P - centre * 0) @ R.T + t
    uv = distort_pixels((X @ K.T)[:, :2] / X[:, 2:], K, (k1, 0, 0, 0, 0))
    c2 = np.array([centre, centre + [pitch, 0, 0]]) @ R.T + t
    h = c2 @ K.T
    hint = h[1, :2] / h[1, 2] - h[0, :2] / h[0, 2]
    return rc, uv, hint


@pytest.mark.parametrize("tilt", [60.0, 65.0])
@pytest.mark.parametrize("k1", [-0.12, -0.2])
def test_steep_views_are_identified_at_every_axis_and_roll(tilt, k1):
    # foreshortened by cos 65 deg the grid's diagonal is shorter than a row's
    # step: the grown lattice is sheared (5 x 10 nodes) until reduced to the
    # plate's own axes
    for axis in range(0, 180, 30):
        for roll in range(-180, 180, 45):
            rc, uv, hint = _plate_view(tilt, axis, roll, k1)
            ident = identify_grid(uv, 5, 6, x_axis_px=hint)
            np.testing.assert_array_equal(ident.ids, rc, err_msg=f"axis {axis} roll {roll}")
            assert not ident.offset_ambiguous
            o = ident.orientation
            assert o.labellings == 2 and o.axes_from == "extent" and o.hint_angle_deg < 10


def test_plate_basis_undoes_a_shear():
    from estimate.chain.grid import plate_basis

    rc = np.array([(r, c) for r in range(5) for c in range(6)])
    sheared = np.column_stack([rc[:, 1] + rc[:, 0], rc[:, 0]])  # (col + row, row): a 5 x 10 box
    B, sides = plate_basis(sheared)
    assert sorted(sides) == [5, 6]
    g = sheared @ B.T
    assert np.ptp(g, axis=0).tolist() in ([4, 5], [5, 4])


def test_the_hint_picks_the_half_turn_and_the_result_says_so():
    rc, uv, hint = _plate_view(40.0, 30.0, 70.0, -0.12)
    right = identify_grid(uv, 5, 6, x_axis_px=hint)
    np.testing.assert_array_equal(right.ids, rc)
    # a hint 150 deg off is 30 deg from the half-turned labelling: that one is taken and reported
    c, s = np.cos(np.radians(150)), np.sin(np.radians(150))
    turned = identify_grid(uv, 5, 6, x_axis_px=(c * hint[0] - s * hint[1], s * hint[0] + c * hint[1]))
    np.testing.assert_array_equal(turned.ids, (4, 5) - rc)
    assert turned.orientation.hint_angle_deg == pytest.approx(30.0, abs=5.0)
    assert np.dot(turned.orientation.x_axis_px, right.orientation.x_axis_px) == pytest.approx(-1.0, abs=1e-9)
    assert "hint" in turned.orientation.describe()


def test_a_square_grid_takes_its_axes_from_the_hint():
    rc, uv, hint = _plate_view(30.0, 10.0, 20.0, -0.12, rows=4, cols=4)
    ident = identify_grid(uv, 4, 4, x_axis_px=hint)
    np.testing.assert_array_equal(ident.ids, rc)
    assert ident.orientation.labellings == 4 and ident.orientation.axes_from == "hint"


# --------------------------------------------------------------------------- the aperture's shape
def _lens_image(shape, centre, R, offset, lo=0.05, hi=0.9):
    """A thick plate's oblique aperture: the intersection of a disc and its
    translate by ``offset`` (box-filtered), with mild noise."""
    cu, cv = centre
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    a = rect_disc_area(u - 0.5 - cu, u + 0.5 - cu, v - 0.5 - cv, v + 0.5 - cv, R)
    b = rect_disc_area(u - 0.5 - cu - offset[0], u + 0.5 - cu - offset[0], v - 0.5 - cv - offset[1], v + 0.5 - cv - offset[1], R)
    return np.minimum(a, b)


def test_two_rim_apertures_are_kept_and_covered_or_merged_holes_rejected_with_reasons():
    rng = np.random.default_rng(3)
    shape = (140, 420)
    cover = np.zeros(shape)
    for i, f in enumerate((0.6, 0.8, 1.0, 1.2)):  # back rim offset / radius: 30-60 % hidden
        cover = np.maximum(cover, _lens_image(shape, (50.0 + 70 * i, 45.0), 18.0, (0.0, f * 18.0)))
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    half = rect_disc_area(u - 0.5 - 360, u + 0.5 - 360, v - 0.5 - 60, v + 0.5 - 60, 18.0) * (u < 360)  # cut straight
    merged = np.clip(rect_disc_area(u - 0.5 - 100, u + 0.5 - 100, v - 0.5 - 110, v + 0.5 - 110, 12.0)
                     + rect_disc_area(u - 0.5 - 122, u + 0.5 - 122, v - 0.5 - 110, v + 0.5 - 110, 12.0), 0, 1)
    img = 0.05 + 0.85 * np.clip(cover + half + merged, 0, 1) + rng.normal(0, 0.004, shape)
    det = detect_holes(img)
    assert len(det.blobs) == 4 and all(b.shape in ("ellipse", "two rims") for b in det.blobs)
    assert sum(b.shape == "two rims" for b in det.blobs) >= 3  # the narrow lenses are not one ellipse
    assert all(b.shape_rms_px < 0.2 for b in det.blobs)
    reasons = sorted(r.reason for r in det.rejected)
    assert len(reasons) == 2 and "merged" in reasons[0] and "partly covered" in reasons[1]


def test_perspective_size_gradient_is_not_an_area_outlier():
    # near holes 7x the far ones' area (beyond 1.8x and 0.4x the whole plate's
    # median): compared with their neighbours, none is an outlier
    rc, uv = perspective_grid(4, 6, np.array([[40.0, 0.0, 30.0], [0.0, 36.0, 30.0], [-0.0022, 0.0, 1.0]]))
    img = np.zeros((220, 320))
    v, u = np.mgrid[0:220, 0:320].astype(float)
    for (cu, cv) in uv:
        R = 13.0 - 0.04 * (cu - 30)  # 13 px on the left, 5 px on the right
        img += rect_disc_area(u - 0.5 - cu, u + 0.5 - cu, v - 0.5 - cv, v + 0.5 - cv, R)
    det = detect_holes(0.05 + 0.85 * np.clip(img, 0, 1))
    areas = [b.area_px for b in det.blobs]
    assert len(det.blobs) == 24 and max(areas) / np.median(areas) > 1.8 and min(areas) / np.median(areas) < 0.4, (
        len(det.blobs), [r.reason for r in det.rejected])


def test_measure_returns_the_identification_with_its_orientation():
    from estimate import Camera, Target, measure

    rc, uv = perspective_grid(3, 4)
    img = plate_image([tuple(p) for p in uv], 7.0)
    ms = measure(img, Camera(np.array([[900.0, 0, 130], [0, 900.0, 100], [0, 0, 1]]), (0, 0, 0, 0, 0), (260, 200)),
                 Target(rows=3, cols=4, pitch_x_mm=37.0, pitch_y_mm=37.0, hole_radius_mm=6.0, thickness_mm=0.0))
    o = ms.identification.orientation
    assert sorted(m.hole for m in ms) == sorted(map(tuple, rc))
    assert o.labellings == 2 and o.x_axis_px[0] > 0.9 and o.hint_angle_deg < 15


def test_without_a_hint_any_roll_gets_a_labelling_of_the_grid():
    # no hint: the labelling nearest +u, however far; a half-turned labelling is
    # the plate rotated in its plane (the same hole positions)
    for roll in (0.0, 100.0, 170.0, -120.0):
        rc, uv, hint = _plate_view(50.0, 20.0, roll, -0.12)
        ident = identify_grid(uv, 5, 6, x_axis_px=None)
        o = ident.orientation
        assert not o.hinted and o.x_axis_px[0] >= -0.05  # nearest +u
        same = np.array_equal(ident.ids, rc)
        assert same or np.array_equal(ident.ids, (4, 5) - rc)
        assert same == (np.dot(o.x_axis_px, hint) > 0)
