"""The plate-level choices, made so that one bad hole cannot sway them.

A hole that is dirty, half covered or otherwise not the target's clean
circle still passes detection when its blob is convex (a half-covered hole's
blob is), and its edges then follow the occluder: its ellipse fit has a
large residual, its blob an odd size or shape. Left in the plate-level
choices it can flip the coplanar branch of every hole (its two normals may
lie nearer the other holes' wrong branches than their right ones), and it
drags the plate's pose. So, before anything is chosen for the whole plate:

* :func:`screen_holes` flags each hole whose fit residual, blob area (per
  mm^2 of hole, so mixed radii compare) or shape (blob area over the fitted
  ellipse's, which perspective leaves at 1) is an outlier against the
  plate's own median, or whose residual is many times its own edge noise;
  each flag says why. Flagged holes take no part in the branch choice or
  the plate's pose, and are reported ``rejected`` with their reason.
* :func:`choose_thin_branches` (thin plate): the unflagged holes vote for
  the candidate normal most of them agree with, each hole's squared angle
  capped (:func:`robust_reference`: a bad hole that the screen missed costs
  the same whichever branch the plate takes, so it cannot carry the
  choice); the coplanar choice (:func:`estimate.select_coplanar`) over the
  holes that agree with it, then the hole farthest from the common normal
  dropped while it is an outlier against the others' spread; every hole
  then takes its branch nearest the common normal. With fewer than two voting holes no
  branch is chosen (one image of one circle cannot choose: both are
  reported by the caller).
* :func:`refit_flagged` (thick plate): a flagged hole is refitted with the
  rim passes from its closed-form branch nearest the other holes' normal,
  and kept ``rejected``; the unflagged holes go through
  :func:`estimate.chain.thick.choose_thick_branches` as before.
* :func:`check_blob_count`: an image holding many more hole-like blobs than
  the target has holes is a wrong target, not a target with extras.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from ..errors import EstimateError, FeatureNotFoundError
from ..solver.coplanar import select_coplanar
from .detect import Detections
from .results import Measurement
from .thick import refine_with_rims

#: A hole's fit residual is an outlier above this many times the plate's
#: median (and :data:`RESIDUAL_FLOOR_PX` above it): noise moves the RMS of ~80
#: points by ~10 %, a half-covered hole's was 80 times the others'.
RESIDUAL_FACTOR = 4.0
#: Absolute floor (px) of the residual test, for noise-free images.
RESIDUAL_FLOOR_PX = 0.02
#: A residual above this many times the hole's own edge noise (``sigma_px``,
#: which the neighbouring points' overlap already inflates: clean holes stay
#: below 1) is an outlier even on a plate too small for a median.
RESIDUAL_SIGMAS = 5.0
#: Blob area per mm^2 of hole outside this factor of the plate's median
#: (perspective across a plate changes it by ~1.5 at most at 60 degrees).
SIZE_FACTOR = 1.6
#: Largest |log| of (blob area / fitted-ellipse area) over the plate's
#: median: the threshold's pixels follow the ellipse within ~1 % on a clean hole.
FILL_TOLERANCE = 0.12
#: Fewest holes for the median tests.
MIN_HOLES_FOR_MEDIAN = 3
#: A thin hole's branch is an outlier when its angle to the common normal is
#: above this many robust sds (1.4826 MAD) of the others' angles ...
OUTLIER_MADS = 6.0
#: ... and above this floor (deg).
OUTLIER_FLOOR_DEG = 2.0
#: A hole's squared angle to a candidate plate normal counts up to this
#: angle (deg) in the robust choice of the reference: beyond it a hole is off
#: whichever branch the plate takes (the wrong branches of a plate's holes
#: spread by a few degrees; their right ones by the edge noise, ~0.1 deg).
TRUNCATION_DEG = 2.0
#: The image holds too many blobs for the target when the surplus exceeds
#: this many times its holes (and one).
SURPLUS_FACTOR = 1.0


def _residual_px(m: Measurement) -> float:
    """The residual of the fit that decides the hole's pose: the two-rim fit's
    (thick plate), else the single ellipse's."""
    return float(m.two_rim.rms_px if m.two_rim is not None else m.fit.rms_px)


def _size(m: Measurement) -> float:
    return m.blob.area_px / m.candidates[0].radius ** 2


def _fill(m: Measurement) -> float:
    e = m.fit.ellipse
    return m.blob.area_px / (np.pi * e.a * e.b)


def screen_holes(ms: Sequence[Measurement]) -> list[str | None]:
    """Per hole, None or why it is an outlier (module docstring): its fit
    residual against the plate's median and its own edge noise, its blob's
    area per mm^2 of hole and its blob's area over its fitted ellipse's
    against the plate's medians (the median tests need
    :data:`MIN_HOLES_FOR_MEDIAN` holes)."""
    res = np.array([_residual_px(m) for m in ms])
    sigma = np.array([m.sigma_px for m in ms])
    reasons: list[list[str]] = [[] for _ in ms]
    for i in np.flatnonzero(np.isfinite(sigma) & (res > RESIDUAL_SIGMAS * sigma)):
        reasons[i].append(f"fit residual {res[i]:.3f} px rms, {res[i] / sigma[i]:.0f} x its edge noise "
                          f"{sigma[i]:.3f} px (limit {RESIDUAL_SIGMAS:g} x)")
    if len(ms) >= MIN_HOLES_FOR_MEDIAN:
        med = float(np.median(res))
        for i in np.flatnonzero((res > RESIDUAL_FACTOR * med) & (res > med + RESIDUAL_FLOOR_PX)):
            if not reasons[i]:
                reasons[i].append(f"fit residual {res[i]:.3f} px rms, {res[i] / med:.0f} x the plate's median "
                                  f"{med:.3f} px (limit {RESIDUAL_FACTOR:g} x)")
        size = np.array([_size(m) for m in ms])
        rel = size / np.median(size)
        for i in np.flatnonzero(np.abs(np.log(rel)) > np.log(SIZE_FACTOR)):
            reasons[i].append(f"blob area {rel[i]:.2f} x the plate's median per mm^2 of hole "
                              f"(limit 1/{SIZE_FACTOR:g} to {SIZE_FACTOR:g})")
        fill = np.array([_fill(m) for m in ms])
        med_fill = float(np.median(fill))
        for i in np.flatnonzero(np.abs(np.log(fill / med_fill)) > FILL_TOLERANCE):
            reasons[i].append(f"shape: blob area / fitted-ellipse area {fill[i]:.3f}, the plate's median "
                              f"{med_fill:.3f}")
    return ["; ".join(r) if r else None for r in reasons]


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.rad2deg(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def _robust_limit_deg(angles: np.ndarray) -> float:
    mad = 1.4826 * float(np.median(np.abs(angles - np.median(angles))))
    return max(OUTLIER_MADS * mad, OUTLIER_FLOOR_DEG)


def robust_reference(ms: Sequence[Measurement], voters: Sequence[int]) -> np.ndarray:
    """The candidate normal that the most voting holes agree with: each
    hole's nearest branch to it costs its squared angle capped at
    :data:`TRUNCATION_DEG` (a hole far off both ways costs the same
    whichever the plate's branch is; :func:`estimate.select_coplanar`'s
    uncapped sum lets one such hole outweigh all the others)."""
    normals = np.array([[c.normal for c in ms[i].candidates] for i in voters])  # (M, 2, 3)
    refs = normals.reshape(-1, 3)
    ang = np.rad2deg(np.arccos(np.clip(np.einsum("rk,mbk->rmb", refs, normals), -1.0, 1.0))).min(axis=2)
    capped = np.minimum(ang, TRUNCATION_DEG) ** 2
    cost = capped.sum(axis=1) + 1e-9 * (ang ** 2).sum(axis=1)  # ties: the plain sum
    return refs[int(np.argmin(cost))]


def common_normal(ms: Sequence[Measurement], voters: Sequence[int]) -> tuple[np.ndarray | None, list[int], dict]:
    """The voting holes' common normal (module docstring): the coplanar
    choice (:func:`estimate.select_coplanar`) over the holes whose nearest
    branch lies near the robust reference (:func:`robust_reference`; within
    :data:`OUTLIER_MADS` robust sds of the holes' angles to it, at least
    :data:`OUTLIER_FLOOR_DEG`), then the farthest hole dropped while it is an
    outlier against the others' spread. Returns ``(normal or None, dropped,
    {hole index: reason})``; None with fewer than two voters."""
    voters = list(voters)
    dropped, why = [], {}
    if len(voters) >= MIN_HOLES_FOR_MEDIAN:
        ref = robust_reference(ms, voters)
        off = np.array([min(float(_angle_deg(c.normal, ref)) for c in ms[i].candidates) for i in voters])
        limit = _robust_limit_deg(off)
        for i, a in zip(list(voters), off):
            if a > limit:
                voters.remove(i)
                dropped.append(i)
                why[i] = f"normal {a:.2f} deg from the plate's common normal either way (limit {limit:.2f} deg)"
    while len(voters) >= 2:
        sel = select_coplanar([ms[i].candidates for i in voters])
        if len(voters) < MIN_HOLES_FOR_MEDIAN:
            return sel.common_normal, dropped, why
        k = int(np.argmax(sel.angles_deg))
        others = np.delete(sel.angles_deg, k)
        limit = _robust_limit_deg(others)
        if sel.angles_deg[k] <= limit:
            return sel.common_normal, dropped, why
        i = voters.pop(k)
        dropped.append(i)
        why[i] = (f"normal {sel.angles_deg[k]:.2f} deg from the other holes' common normal "
                  f"(limit {limit:.2f} deg)")
    return None, dropped, why


def choose_thin_branches(ms: Sequence[Measurement], flags: Sequence[str | None]) -> list[Measurement]:
    """Each thin hole's branch (module docstring): ``selected`` the candidate
    nearest the unflagged holes' common normal, ``rejected`` the flag (or
    why the hole's normal is an outlier); ``selected`` None for all when
    fewer than two holes may vote."""
    voters = [i for i, f in enumerate(flags) if f is None]
    normal, _, why = common_normal(ms, voters)
    out = []
    for i, (m, flag) in enumerate(zip(ms, flags)):
        reason = flag if flag is not None else why.get(i)
        if normal is None:
            out.append(replace(m, rejected=reason))
            continue
        pick = max(m.candidates, key=lambda c: float(c.normal @ normal))
        out.append(replace(m, selected=pick, rejected=reason))
    return out


def plate_median_normal(ms: Sequence[Measurement]) -> np.ndarray | None:
    """Component-wise median of the unrejected selected normals, renormalised
    (None when there is none)."""
    n = [m.selected.normal for m in ms if m.selected is not None and m.rejected is None]
    if not n:
        return None
    v = np.median(np.array(n), axis=0)
    return v / np.linalg.norm(v)


def refit_flagged(m: Measurement, reason: str, reference: np.ndarray | None, image, K, coeffs, t, detector,
                  options) -> Measurement:
    """A flagged thick hole refitted with the rim passes from its closed-form
    branch nearest ``reference`` (the other holes' normal; its own best fit's
    branch without one), and kept ``rejected`` with ``reason``."""
    start = m.two_rim.front if reference is None else max(m.candidates, key=lambda c: float(c.normal @ reference))
    try:
        new = refine_with_rims(m, image, K, coeffs, m.candidates[0].radius, t, detector, options, start)
    except EstimateError as exc:
        return replace(m, selected=m.two_rim.front, rejected=f"{reason}; rim passes failed: {exc}")
    return replace(new, rejected=reason)


def check_blob_count(detections: Detections, n_holes: int) -> None:
    """Raise :class:`estimate.FeatureNotFoundError` when the image holds many
    more hole-like blobs than the target's ``n_holes`` (the surplus the
    detector left out is over :data:`SURPLUS_FACTOR` times ``n_holes``, and
    over one): the target file describes another target."""
    surplus = sum(1 for r in detections.rejected if r.reason.startswith("surplus"))
    if surplus > max(1, SURPLUS_FACTOR * n_holes):
        raise FeatureNotFoundError(
            f"the image holds {surplus + len(detections.blobs)} hole-like blobs, the target {n_holes} "
            f"hole{'s' if n_holes != 1 else ''}: is it the right target?")


__all__ = ["screen_holes", "robust_reference", "common_normal", "choose_thin_branches", "plate_median_normal", "refit_flagged",
           "check_blob_count", "RESIDUAL_FACTOR", "RESIDUAL_FLOOR_PX", "RESIDUAL_SIGMAS", "SIZE_FACTOR",
           "FILL_TOLERANCE", "OUTLIER_MADS", "OUTLIER_FLOOR_DEG", "TRUNCATION_DEG"]
