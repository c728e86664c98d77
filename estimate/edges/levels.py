"""Grey levels and noise inside and outside a blob's coarse boundary.

Levels and noise from bands of pixels on either side of the coarse ellipse
(the moment detector's inside and outside levels, the gradient detector's
noise, the wall models' face level), each band by :func:`clipped_level`:
the mean and standard deviation of its pixels after iterative clipping at
:data:`CLIP_SIGMAS` standard deviations about the mean (a neighbouring
hole's light or the edge of a lit wall stays out).

Why means and not medians: the edge models take the level as the expected
value of a pixel (the window sum is ``L_in A + L_out (N - A)``), and on an
integer image (8 bits) with a noise of a DN or less the median of the band
is a whole number of DN while the mean is not: with a black level of
8.255 DN both medians came out ~0.25 DN low, every edge ~0.01 px outward
and the thin plate's depth -0.34 to -0.43 mm off (at 8.000 DN: -0.05 mm).
A clip window symmetric about the mean leaves a symmetric noise's mean
unbiased, whatever the offset of the black level within a DN. Likewise the
median absolute deviation of integer data is itself a whole number of DN
(1 DN for any sd from ~0.8 to ~1.4 DN): 1.4826 MAD read the ccd_1990 face's
0.98 DN as 1.48 DN; the clipped standard deviation reads the pixels' own
scatter (their quantisation included, which is noise of a window sum too).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import ImageError
from ..forward.conic import Conic

#: Half-width of :func:`clipped_level`'s clip window, in standard deviations
#: (a Gaussian loses 6e-5 of its mass and 0.2 % of its sd beyond it).
CLIP_SIGMAS = 4.0
#: Clipping iterations of :func:`clipped_level` (the window moves from the
#: median to the mean, a fraction of a DN, in the first).
CLIP_ITERATIONS = 3


class Levels(NamedTuple):
    """Grey levels and noise of a blob: clipped means and standard deviations
    of its pixels inside and outside the boundary (:func:`clipped_level`),
    and how many pixels each is from."""

    inside: float
    outside: float
    sigma_inside: float
    sigma_outside: float
    n_inside: int = 0
    n_outside: int = 0

    def sigma_of_levels(self) -> tuple[float, float]:
        """Standard deviations of the two (mean) levels themselves,
        ``sigma / sqrt(n)``; inf without counts."""
        return (self.sigma_inside / np.sqrt(self.n_inside) if self.n_inside else np.inf,
                self.sigma_outside / np.sqrt(self.n_outside) if self.n_outside else np.inf)


def clipped_level(values: np.ndarray) -> tuple[float, float, int]:
    """Mean, standard deviation and count of ``values`` (1-D) within
    :data:`CLIP_SIGMAS` standard deviations of their mean, iterated
    :data:`CLIP_ITERATIONS` times from the median and 1.4826 MAD (module
    docstring). On whole-number data (integer images) the window's
    half-width is at least :data:`CLIP_SIGMAS` DN: a sub-DN noise then
    keeps all its values, and the window's place within a DN cannot
    bias the mean."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size < 2:
        return (float(v[0]) if v.size else float("nan")), 0.0, int(v.size)
    floor = 1.0 if np.all(v == np.round(v)) else 0.0
    med = float(np.median(v))
    # Deviations from the median: a constant band (a noise-free image) gives
    # its value and a zero sd exactly, not a rounding-level sd that a caller
    # would take as the noise (and weigh its points by 1e16).
    dev = v - med
    mu, sd = 0.0, 1.4826 * float(np.median(np.abs(dev)))
    keep = np.ones(v.size, bool)
    for _ in range(CLIP_ITERATIONS):
        keep = np.abs(dev - mu) <= CLIP_SIGMAS * max(sd, floor)
        if np.count_nonzero(keep) < 2:
            keep = np.ones(v.size, bool)
        kept = dev[keep]
        mu, sd = float(kept.mean()), float(kept.std(ddof=1))
    return med + mu, sd, int(np.count_nonzero(keep))


def band_pixels(image: np.ndarray, conic: Conic, inner_px: float, outer_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Grey levels of the pixels between ``inner_px`` and ``outer_px``
    (first-order distance, pixels) from a blob's coarse ellipse, inside and
    outside it; a small blob's inner band starts at half its minor semi-axis.

    The distance is first order in the elliptical radius ``rho`` (1 on the
    ellipse, homogeneous of degree 1): ``(rho - 1) / |grad rho|``, exact on
    a circle inside and out. Not the conic's own (Sampson) distance, which
    overstates the depth inside a small ellipse (at a radius r in a circle
    of radius R it reads ``(R^2 - r^2) / 2 r``): on a 10 px disc its inner
    band reached to 2.9 px of the edge, where a blur of 1.5 px still
    darkens the pixels and their mean."""
    e = conic.to_ellipse()
    r = e.a + outer_px + 1
    h, w = image.shape
    u0, u1 = max(int(e.cu - r), 0), min(int(e.cu + r) + 1, w)
    v0, v1 = max(int(e.cv - r), 0), min(int(e.cv + r) + 1, h)
    vv, uu = np.mgrid[v0:v1, u0:u1]
    c, s = np.cos(e.theta), np.sin(e.theta)
    x, y = uu.ravel() - e.cu, vv.ravel() - e.cv
    gx, gy = (c * x + s * y) / e.a**2, (c * y - s * x) / e.b**2
    rho = np.sqrt((c * x + s * y) * gx + (c * y - s * x) * gy)
    with np.errstate(divide="ignore", invalid="ignore"):  # the centre: 0 / 0
        dist = np.where(rho > 0, (rho - 1.0) * rho / np.hypot(gx, gy), -e.b)
    vals = image[v0:v1, u0:u1].ravel()
    inner_in = min(inner_px, 0.5 * e.b)  # a small blob: its central pixels
    ins = vals[(dist <= -inner_in) & (dist >= -outer_px)]
    out = vals[(dist >= inner_px) & (dist <= outer_px)]
    return ins, out


def blob_levels(image: np.ndarray, conic: Conic, inner_px: float, outer_px: float) -> Levels:
    """Grey levels inside and outside a blob, from pixels between ``inner_px``
    and ``outer_px`` (first-order distance) from the coarse ellipse on either
    side: clipped means and standard deviations (:func:`clipped_level`).

    Raises :class:`ImageError` where either band is empty or the two levels
    are equal (no contrast).
    """
    e = conic.to_ellipse()
    ins, out = band_pixels(image, conic, inner_px, outer_px)
    if ins.size < 3 or out.size < 3:
        raise ImageError(
            f"too few pixels to estimate the grey levels around the blob at ({e.cu:.1f}, {e.cv:.1f}): "
            f"{ins.size} inside, {out.size} outside"
        )
    li, si, ni = clipped_level(ins)
    lo, so, no = clipped_level(out)
    if li == lo:
        raise ImageError(f"no contrast across the blob at ({e.cu:.1f}, {e.cv:.1f}): both levels are {li}")
    return Levels(li, lo, si, so, ni, no)


__all__ = ["Levels", "band_pixels", "blob_levels", "clipped_level", "CLIP_SIGMAS", "CLIP_ITERATIONS"]
