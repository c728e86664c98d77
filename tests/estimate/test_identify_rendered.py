"""Detection and identification on rendered steep views (the issue's case).

The paper's 6 x 5 plate in ``render.default_scene`` (640 x 480, fx = 1900
px), seen at 60-65 deg with the tilt axis turned about the plate normal
and the camera rolled, k1 down to -0.2, 16 spp, ccd_1990 and imx264_alvium
sensors. Before the identification in the plate's own lattice basis these
views failed on both plates ("blobs span 5 x 10 grid nodes, more than the
plate's 5 x 6"), and the 6 mm plate's holes half hidden by the back rim were
rejected as not one ellipse ("solidity 0.91-0.93"). The ids are checked
against the renderer's own hole ids.
"""

from __future__ import annotations


import numpy as np
import pytest

import estimate
import render
from experiments.frame_cache import cached_render

pytestmark = pytest.mark.rendered

#: (thickness mm, tilt deg, turn of the plate about its normal deg, camera roll deg, k1, sensor)
VIEWS = (
    (6.0, 65.0, 40.0, 130.0, -0.2, "ccd_1990"),
    (6.0, 60.0, 200.0, -60.0, -0.12, "imx264_alvium"),
    (0.0, 65.0, 110.0, 20.0, -0.2, "ccd_1990"),
)


def _scene(thickness, tilt, phi, roll, k1, sensor) -> render.Scene:
    base = render.default_scene(thickness_mm=thickness, distortion=(k1,), sensor=sensor).with_light(back_margin_mm=150.0)
    return render.turned_view(base, tilt, 900.0, phi, roll)


@pytest.mark.parametrize("view", VIEWS, ids=lambda v: f"T{v[0]:g}-{v[1]:g}deg-k1{v[4]}-{v[5]}")
def test_steep_rendered_views_keep_every_hole_and_get_the_renderers_ids(view, frame_cache_root):
    scene = _scene(*view)
    frame = cached_render(scene, spp=16, seed=3, root=frame_cache_root)
    truth = frame.truth
    pts = np.concatenate([h.front_boundary_px for h in truth.holes])
    assert np.all((pts > 3) & (pts < [636, 476])), "the view must show every hole"
    det = estimate.detect_holes(frame.image, expected_count=30)
    holes = [r.reason for r in det.rejected if "border" not in r.reason]  # the light beyond the plate is cut
    assert len(det.blobs) == 30 and not holes, holes
    if view[0] > 0:
        assert sum(b.shape == "two rims" for b in det.blobs) >= 10  # lenses, not ellipses
    ident = estimate.identify_grid(det, 5, 6, x_axis_px=render.plate_x_axis_px(scene))
    centres = np.array([b.centroid for b in det.blobs])
    true_centres = np.array([h.aperture_boundary_px.mean(0) for h in truth.holes])
    nearest = np.argmin(np.linalg.norm(centres[:, None] - true_centres[None], axis=2), axis=1)
    np.testing.assert_array_equal(ident.ids, np.array([truth.holes[j].id for j in nearest]))
    assert ident.orientation.hint_angle_deg < 10 and ident.orientation.axes_from == "extent"
