"""The thick plate in the measuring chain (:func:`estimate.measure`): the
two-rim pose of each hole with its corners masked (:func:`thick_pose`), the
rim passes that look again with the fitted rims' geometry
(:func:`refine_with_rims`), and the coplanar choice of branch across the
plate's holes with its outlier test (:func:`choose_thick_branches`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..edges.geometry import RimPair
from ..edges.image import checked_image
from ..edges.subpixel import subpixel_edges
from ..errors import EstimateError
from ..forward.geometry import Circle
from ..solver.coplanar import select_coplanar
from ..thick.pose import TwoRimFit, fit_two_rim_pose
from .recipe import RIM_PASSES, corner_mask, pinhole_rims, rim_images, support_radius_px, undistort_edges
from .results import MeasureFailure, Measurement, effective_sigma_px, with_sigma


def distorted_rims(two: TwoRimFit, K: np.ndarray, coeffs: np.ndarray) -> RimPair:
    """The images of a two-rim fit's front and back rims in the distorted image
    (:func:`estimate.chain.recipe.rim_images`)."""
    return rim_images(two.front, two.back, K, coeffs)


def thick_pose(und, K, r, t, sigma, radius_px, initial=None) -> tuple[TwoRimFit, np.ndarray]:
    """The two-rim pose of one hole's undistorted edge points ``und`` (N, 2),
    refitted without the points within ``radius_px`` of the fitted
    aperture's corners (:func:`estimate.chain.recipe.corner_mask`); and
    which points (N,) it used."""
    two = fit_two_rim_pose(und, K, r, t, initial, sigma_px=sigma)
    used = corner_mask(und, RimPair(*pinhole_rims(two.front, two.back, K)), radius_px)
    if np.count_nonzero(used) < len(und):
        two = fit_two_rim_pose(und[used], K, r, t, two.front, sigma_px=sigma)
    return two, used


def both_branches(und, K, r, t, sigma, radius_px, cands):
    """The two-rim fit refined from each closed-form branch of the single
    ellipse (``cands``), the smaller residual first with the other in its
    ``other_branch``. Each is refined explicitly from its own branch: from
    the algebraic fit's branches (:func:`fit_two_rim_pose` without a start)
    one may fail to converge at steep tilts and leave no alternative."""
    fits, errors = [], []
    for c in cands[:1] if cands[0] == cands[1] else cands:
        try:
            fits.append(thick_pose(und, K, r, t, sigma, radius_px, c))
        except EstimateError as exc:
            errors.append(exc)
    if not fits:
        raise errors[0]
    fits.sort(key=lambda f: f[0].rms_px)
    (two, used), other = fits[0], (fits[1][0] if len(fits) > 1 else None)
    if other is not None:
        two = replace(two, other_branch=other.front, other_branch_rms_px=other.rms_px)
    return two, used


def refine_with_rims(m, image, K, coeffs, r, t, detector, options, start: Circle) -> Measurement:
    """Look again with the rims' own local geometry (:class:`RimPair`), then
    refit, :data:`RIM_PASSES` times from ``start``; the second time with rims
    free of the first pass's curvature and wall biases."""
    radius_px = support_radius_px(detector, options)
    edges, und = m.edges, m.edges_undistorted
    sigma = m.sigma_px if m.sigma_source == "detector" else None  # noise-free: the residual's
    if m.two_rim is not None and start is m.two_rim.front:
        # The first pass's fit is already the optimum from this start: a refit
        # only repeats it (two of a hole's ten fits).
        two, used = m.two_rim, m.used
    else:
        two, used = thick_pose(und, K, r, t, sigma, radius_px, start)
    for _ in range(RIM_PASSES):
        edges = subpixel_edges(image, m.blob, detector, options, rims=distorted_rims(two, K, coeffs))
        und = undistort_edges(edges, K, coeffs)
        sigma = effective_sigma_px(edges)
        two, used = thick_pose(und, K, r, t, sigma, radius_px, two.front)
    return with_sigma(replace(m, edges=edges, edges_undistorted=und, selected=two.front, two_rim=two, used=used),
                      sigma, two.rms_px)


def _branch_pairs(ms: list[Measurement]) -> list[tuple[Circle, Circle]]:
    """Each thick hole's two refined branches, the better-fitting first."""
    return [(m.two_rim.front, m.two_rim.other_branch) for m in ms]


def _robust_plate_normal(ms: list[Measurement]) -> np.ndarray:
    """Component-wise median of the selected normals, renormalised: one wrong
    branch among several holes cannot move it far (a mean could)."""
    n = np.median(np.array([m.selected.normal for m in ms]), axis=0)
    return n / np.linalg.norm(n)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.rad2deg(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def choose_thick_branches(ms, image, K, coeffs, r, t, detector, options, failures):
    """The coplanar choice of branch on a thick plate, then the rim passes.

    Each hole's own choice (the branch with the smaller two-rim residual)
    fails on a thick plate where the first pass's edges are biased (one
    ellipse's geometry across the corners, the lit wall) by more than the
    residual difference between the branches: then the wrong branch's back
    rim absorbs the bias. All holes of the plate share one normal, so the
    branches are chosen together (:func:`estimate.select_coplanar` over the
    two refined branches of each hole); a hole whose plate branch is not its
    own best is refitted from that branch and reported in
    ``Measurement.branch_note``. After the rim passes a hole whose normal is
    still more than :data:`OUTLIER_SIGMAS` of its sigmas (and
    :data:`OUTLIER_MIN_DEG`) from the plate's median normal is refitted from
    the closed-form branch nearest the plate normal; if that does not bring
    it within the limit, or fits much worse, it is kept, flagged in
    ``Measurement.rejected`` and left out of :func:`plate_normal`.
    """
    image = checked_image(image)  # validated once for every hole's rim passes
    # Only holes with both branches vote: one with a single branch would drag
    # the choice to its side whichever that is (the plate's wrong branches are
    # nearly parallel too); its own branch is then tested as an outlier below.
    pick = np.zeros(len(ms), int)
    both = np.array([m.two_rim.other_branch is not None for m in ms], bool)
    if np.count_nonzero(both) >= 2:
        pick[both] = select_coplanar(_branch_pairs([m for m, b in zip(ms, both) if b])).branches
    out, first = [], []
    for m, b in zip(ms, pick):
        note = None
        start = m.two_rim.front
        if b == 1 and m.two_rim.other_branch is not None:
            start = m.two_rim.other_branch
            note = (f"branch re-assigned by coplanarity: own best fit {m.two_rim.rms_px:.4f} px rms, "
                    f"plate's branch {m.two_rim.other_branch_rms_px:.4f} px rms, "
                    f"{_angle_deg(m.two_rim.front.normal, start.normal):.1f} deg apart")
        try:
            out.append(replace(refine_with_rims(m, image, K, coeffs, r, t, detector, options, start), branch_note=note))
            first.append(m)
        except EstimateError as exc:
            if failures is None:
                raise
            failures.append(MeasureFailure(m.blob, f"{type(exc).__name__}: {exc}"))
    if len(out) < 3:
        return out  # a median of two cannot tell which one is off
    return [_check_outlier(m, m0, out, image, K, coeffs, r, t, detector, options) for m, m0 in zip(out, first)]


#: A hole's normal farther than this many of its own sigmas from the plate's
#: median normal (and than :data:`OUTLIER_MIN_DEG`) is an outlier.
OUTLIER_SIGMAS = 6.0
#: Absolute floor of the outlier test (deg): the wrong branch lies about twice
#: the tilt away, far beyond it at the tilts where the branches differ; the
#: floor keeps an edge bias of a few tenths of a degree from triggering it.
OUTLIER_MIN_DEG = 2.0
#: The refitted branch is accepted when its residual is at most this factor
#: times the original's.
OUTLIER_RMS_FACTOR = 3.0


def _outlier_limit_deg(m: Measurement) -> float:
    s = m.two_rim.sigma_normal_deg if m.two_rim is not None else np.nan
    return max(OUTLIER_SIGMAS * s, OUTLIER_MIN_DEG) if np.isfinite(s) else OUTLIER_MIN_DEG


def _check_outlier(m, m0, ms, image, K, coeffs, r, t, detector, options) -> Measurement:
    """``m`` after its rim passes, ``m0`` its first pass (whose edges do not
    depend on the branch chosen), ``ms`` all holes."""
    others = [o for o in ms if o is not m]
    ref = _robust_plate_normal(others)
    off = _angle_deg(m.selected.normal, ref)
    limit = _outlier_limit_deg(m)
    if off <= limit:
        return m
    # The single ellipse's closed-form branch nearest the plate, from the first
    # pass's edges (the rim passes' edges follow the rejected pose's rims).
    start = max(m0.candidates, key=lambda c: c.normal @ ref)
    try:
        new = refine_with_rims(m0, image, K, coeffs, r, t, detector, options, start)
    except EstimateError as exc:
        new, why = None, f"{type(exc).__name__}: {exc}"
    else:
        new_off = _angle_deg(new.selected.normal, ref)
        why = f"refit from the plate's branch: {new_off:.2f} deg off, rms {new.two_rim.rms_px:.4f} px"
        if new_off <= _outlier_limit_deg(new) and new.two_rim.rms_px <= OUTLIER_RMS_FACTOR * m.two_rim.rms_px:
            note = (f"branch re-assigned as an outlier: {off:.2f} deg from the other holes' median normal "
                    f"(limit {limit:.2f}), rms {m.two_rim.rms_px:.4f} px; {why}")
            return replace(new, branch_note=note if m.branch_note is None else f"{m.branch_note}; {note}")
    reason = f"normal {off:.2f} deg from the other holes' median normal (limit {limit:.2f} deg); {why}"
    return replace(m, rejected=reason)


__all__ = ["thick_pose", "both_branches", "refine_with_rims", "choose_thick_branches", "distorted_rims",
           "OUTLIER_SIGMAS", "OUTLIER_MIN_DEG", "OUTLIER_RMS_FACTOR"]
