"""Subpixel edges of a limb: the outline of a ball, fitted with the profile it makes.

A sphere's outline is not a step between two flat grey levels. Just inside
it the ball's surface turns away from the camera, and its radiance there
depends on how much of the light it faces: a ball silhouetted against a back
light is lit at grazing incidence by that light along its limb and darkens
inwards; a diffuse ball lit from all round is darkest at its limb, where it
faces the black field behind it, and brightens inwards. A diffuse surface's
radiance is a smooth function of its normal; along the outline's normal the
normal's tilt towards the camera is ``u = sin(theta) = sqrt(2 q - q^2)`` at
a depth ``y = q R`` inside an outline of local radius ``R`` (the sphere's
orthographic profile), so across the outline

    P(x) = B                          outside (x > 0)
    P(x) = S0 + S1 u + S2 u^2         inside (x < 0, y = -x),

``x`` the signed distance (px, > 0 outside) to the outline. On the
project's renders (Mitsuba, ``render.sphere_scene``) the step detectors of
:func:`estimate.subpixel_edges` read this outline up to 0.3 px inside (the
shading beside the step moves their gradient maximum or their area balance),
which moves a ball at 500 mm back by up to 4 mm; this detector is within a
few thousandths of a pixel of it (``bench/bench_sphere.py``).

Image model. The sensor integrates ``P`` over each pixel (a unit box)
after an optical blur (fitted): Gaussian, or a uniform disc (a thin lens's
defocus, the renderer's), of variance ``var`` along any direction (0 for a
pinhole render, whose pixels are exact area means). Across a locally
straight outline whose normal makes the angle ``phi`` with the u axis, the
box projects onto the normal as the sum of two uniform variables of widths
``|cos phi|`` and ``|sin phi|``: the box-integrated profile is the second
difference of the second antiderivative of each term (closed forms), the
step's blur is exact too (the kernel CDF's second antiderivative), and the
shading terms' blur is a quadrature average (Gauss-Hermite for the
Gaussian, Gauss-Chebyshev for the disc). The outline's curvature ``kappa``
moves the blurred level sets inwards by ``kappa (var + 1/12) / 2`` (the
kernel's tangential variance, the box's 1/12 included).

Fit. The pixels within ``band_px`` of a coarse boundary (the blob's moment
ellipse, then an ellipse through the previous pass's points; the band
widens with the fitted blur) are split into bins of ``bin_px`` of arc; each
bin has its own offset ``delta_k`` of the outline along the coarse normal
(one edge point per bin), while the levels ``B, S0, S1, S2`` vary slowly
around the outline (Fourier series of order ``harmonics`` in the polar
angle) and the blur is shared. Levenberg-Marquardt on all of them at once
(the levels enter linearly), the bins' block diagonal eliminated by its
Schur complement; the pixels are weighted by the inverse of their residual
variance pooled by distance to the outline, each residual corrected for
its pixel's leverage on its bin (a path tracer's coverage noise on the
outline's pixels and its shading noise inside differ from the sensor's
noise outside).

Noise. Each point's sd is its bin's offset's, ``1 / sqrt(D_k)`` with ``D_k``
the weighted information of the bin's pixels; the pixels of different bins
are disjoint, so the points are independent given the shared parameters
(``points_per_independent = 1``). The shared parameters' own uncertainty
moves all points together: ``Cov(delta) = D^-1 + G G^T`` with
``G = -D^-1 C^T L`` (``C`` the bins' coupling to the shared parameters,
``L L^T`` the inverse of the Schur complement), returned as
:attr:`EdgePoints.common_gain_px` with unit :attr:`EdgePoints.common_sigma`.
On renders with sensor noise the points scatter 0.93-1.08 times their sd
(16 and 64 spp).

Pixels follow ``docs/conventions.md``: ``(u, v) = (column, row)``, integer
coordinates at pixel centres.

One concept in one file (~700 lines): the limb's profile model, its basis
over the pixel box and the blur, and the joint fit of the profile with its
shared parameters and covariance are one detector; split, each part would
import the others' internals.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.special import ndtr

from ..errors import FitDidNotConvergeError, InsufficientDataError, InvalidInputError
from ..forward.conic import Conic
from ..validate import as_image, nonnegative_scalar, positive_scalar, whole_number
from .geometry import coarse_conic, ellipse_local_geometry, fit_coarse_ellipse
from .points import EdgePoints, check_count

#: Terms of the inside profile (:func:`_inside_terms`).
INSIDE_TERMS = {"limb": ("step", "u", "u2"), "flat": ("step",)}
#: Gauss-Hermite nodes of a Gaussian blur's average of the shading terms.
HERMITE_NODES = 12
#: Gauss-Chebyshev nodes of a disc blur's (a thin lens's defocus) average of them.
DISC_NODES = 16
#: Blur kernels of the model.
KERNELS = ("gaussian", "disc")
#: A box side below this (px) is treated as a line (its variance goes to the blur).
MIN_BOX_SIDE = 0.02
#: Width (px) of the distance bins in which the residual variance is pooled.
VARIANCE_BIN_PX = 0.25
#: A bin whose weighted residual RMS is this many times the median bin's is dropped
#: (another object or the image border in its pixels).
OUTLIER_RMS_RATIO = 4.0
#: A small outline keeps at least this many bins (points) ...
MIN_BINS = 24
#: ... of at least this arc (px) each.
MIN_BIN_ARC_PX = 1.5
#: Fewest pixels a bin must hold.
MIN_BIN_PIXELS = 4
#: Smallest blur sd (px) of the model: 0, a pinhole render's exact area means
#: (a floor of 0.15 px, tried to keep Gauss-Newton off the box profile's kinks,
#: left residuals of 3 % of the step beside the outline and moved it 0.01-0.03 px).
MIN_BLUR_PX = 0.0
#: Iterations after the first that re-estimate the pixels' weights (then held,
#: so that the iteration converges on one objective).
WEIGHT_UPDATES = 3
#: Iterations of a pass before the last (it only places the next pass's coarse ellipse).
COARSE_ITERATIONS = 6
#: Damping increases tried per Levenberg-Marquardt iteration.
BACKTRACKS = 10
#: The fit has converged when an iteration lowers the chi-square by less than this
#: (bins whose pixels sit on the box profile's kinks may go on trading ~1e-3 px).
CHI2_TOL = 1e-3
#: ... and has not when its last iteration still lowered it by more than this.
NOT_CONVERGED_CHI2 = 1.0
#: The pooled residual variance is floored at this fraction of its mean (a
#: noise-free region, such as the black field beside a lit ball, would otherwise
#: take all the weight).
VARIANCE_FLOOR = 0.05

_GH_Z, _GH_W = np.polynomial.hermite.hermgauss(HERMITE_NODES)
_GH_W = _GH_W / np.sqrt(np.pi)
_GH_Z = _GH_Z * np.sqrt(2.0)


@dataclass(frozen=True)
class LimbOptions:
    """Options of :func:`limb_edges`.

    Attributes
    ----------
    band_px : float
        Half-width (px) of the band of pixels about the coarse boundary; keep
        it at least 3 blur sds + 2.
    inside_fraction : float
        The band reaches at most this fraction of the coarse boundary's minor
        semi-axis inside (the shading model is the limb's).
    bin_px : float
        Arc length (px) per edge point.
    shading : {"limb", "flat"}
        Inside profile: the limb's ``S0 + S1 u + S2 u^2``, or a flat level
        (a step edge).
    harmonics : int
        Order of the Fourier series of the levels around the outline.
    blur_px : float or None
        The blur's sd along a direction (px; a disc of radius rho has
        rho / 2) if known; None fits it.
    kernel : {"gaussian", "disc"}
        The blur's shape: Gaussian, or a uniform disc (a thin lens's defocus).
    passes : int
        Passes (>= 1), each after the first on an ellipse through the
        previous pass's points.
    iterations : int
        Most Gauss-Newton iterations per pass.
    """

    band_px: float = 5.0
    inside_fraction: float = 0.4
    bin_px: float = 4.0
    shading: str = "limb"
    harmonics: int = 2
    blur_px: float | None = None
    kernel: str = "gaussian"
    passes: int = 2
    iterations: int = 25

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "band_px", positive_scalar(self.band_px, "band_px"))
        set_(self, "inside_fraction", positive_scalar(self.inside_fraction, "inside_fraction"))
        set_(self, "bin_px", positive_scalar(self.bin_px, "bin_px"))
        set_(self, "harmonics", whole_number(self.harmonics, "harmonics", 0))
        set_(self, "passes", whole_number(self.passes, "passes", 1))
        set_(self, "iterations", whole_number(self.iterations, "iterations", 1))
        if self.shading not in INSIDE_TERMS:
            raise InvalidInputError(f"shading must be one of {sorted(INSIDE_TERMS)}, got {self.shading!r}")
        if self.blur_px is not None:
            set_(self, "blur_px", nonnegative_scalar(self.blur_px, "blur_px"))
        if self.kernel not in KERNELS:
            raise InvalidInputError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")
        if self.band_px < 2.0:
            raise InvalidInputError(f"band_px must be >= 2 px (the outline's transition and a level on each side), "
                                    f"got {self.band_px}")

    @property
    def support_radius_px(self) -> float:
        """Radius (px) of the image neighbourhood one edge point depends on:
        its bin's half-length and the band's half-width."""
        return float(np.hypot(0.5 * self.bin_px, self.band_px))


def limb_options(options: "LimbOptions | dict | None" = None, **overrides) -> LimbOptions:
    """:class:`LimbOptions` from an instance, a dict of its fields or None, with overrides."""
    if isinstance(options, LimbOptions):
        fields = dict(options.__dict__)
    elif options is None:
        fields = {}
    elif isinstance(options, dict):
        fields = dict(options)
    else:
        raise InvalidInputError(f"limb options must be LimbOptions, a dict or None, got {type(options).__name__}")
    fields.update(overrides)
    known = set(LimbOptions.__dataclass_fields__)
    unknown = sorted(set(fields) - known)
    if unknown:
        raise InvalidInputError(f"unknown option {unknown[0]!r} of the limb detector; known: {sorted(known)}")
    return LimbOptions(**fields)


# -- the profile through a box pixel and a Gaussian blur ------------------------------
def _inside_terms(y: np.ndarray, R: np.ndarray, shading: tuple[str, ...]):
    """The inside terms at depth ``y >= 0`` (px) inside an outline of local
    radius R, each with its first and second antiderivative in y from 0: the
    step ``1``; the tilt ``u = sin(theta) = sqrt(w)``, ``w = q (2 - q)``,
    ``q = y / R``, of the surface normal towards the camera; and ``u^2 = w``.
    The integrals of ``u`` are written in ``phi = asin(sqrt(q / 2))``:
    ``G1 = R (phi - (1 - q) sqrt(w) / 2)`` and
    ``G2 = R^2 (sqrt(w) / 2 - w^(3/2) / 6 - (1 - q) phi)``, whose cancellation
    at small q costs about ``1e-16 / q^2`` of their value (the terms they
    lose are 1e-12 of a pixel's value at q = 1e-4). Returns three lists of
    arrays (value, G1, G2), one entry per term."""
    g, g1, g2 = [], [], []
    for term in shading:
        if term == "step":
            g.append((y > 0).astype(np.float64))
            g1.append(y)
            g2.append(0.5 * y * y)
            continue
        q = np.minimum(y / R, 1.0)
        w = q * (2.0 - q)
        if term == "u":
            root = np.sqrt(w)
            phi = np.arcsin(np.sqrt(0.5 * q))
            g.append(root)
            g1.append(R * (phi - 0.5 * (1.0 - q) * root))
            g2.append(R * R * (0.5 * root - w * root / 6.0 - (1.0 - q) * phi))
        else:  # "u2"
            g.append(w)
            g1.append(R * (q * q - q**3 / 3.0))
            g2.append(R * R * (q**3 / 3.0 - q**4 / 12.0))
    return g, g1, g2


def _box_profile(x: np.ndarray, a: np.ndarray, b: np.ndarray, R: np.ndarray,
                 shading: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Mean of each inside term over ``t = x + U_a + U_b`` (two centred
    uniforms of widths a, b; a line of width a where b < MIN_BOX_SIDE), with
    the term taken at ``y = (-t)_+``, and its derivative in x, (N, T) each:
    the second (first) difference of the term's second (first)
    antiderivative ``G2(-t)`` (``-G1(-t)``)."""
    val = np.empty((len(x), len(shading)))
    der = np.empty_like(val)
    line = b < MIN_BOX_SIDE
    for sel, is_box in ((~line, True), (line, False)):
        if not np.any(sel):
            continue
        xs, aa, bb, rr = x[sel], a[sel], b[sel], R[sel]
        if is_box:
            offsets = np.stack([0.5 * (aa + bb), 0.5 * (aa - bb), -0.5 * (aa - bb), -0.5 * (aa + bb)])
            signs, scale = np.array([1.0, -1.0, -1.0, 1.0]), 1.0 / (aa * bb)
        else:
            offsets, signs, scale = np.stack([0.5 * aa, -0.5 * aa]), np.array([1.0, -1.0]), 1.0 / aa
        g, g1, g2 = _inside_terms(np.maximum(-(xs[None, :] + offsets), 0.0), rr[None, :], shading)
        for j in range(len(shading)):
            if is_box:
                val[sel, j] = (signs @ g2[j]) * scale
                der[sel, j] = -(signs @ g1[j]) * scale
            else:
                val[sel, j] = -(signs @ g1[j]) * scale
                der[sel, j] = (signs @ g[j]) * scale
    return val, der


def _normal_antiderivatives(s: np.ndarray):
    """The normal CDF's first and second antiderivatives (the Gaussian
    kernel's), and the CDF itself, in units of its sd."""
    pdf = np.exp(-0.5 * s * s) / np.sqrt(2 * np.pi)
    cdf = ndtr(s)
    return cdf, s * cdf + pdf, 0.5 * ((s * s + 1.0) * cdf + s * pdf)


def _disc_antiderivatives(s: np.ndarray):
    """The same for a uniform disc of unit radius projected on a line (the
    semicircle law, a thin lens's defocus): ``F = 1/2 + (s sqrt(1 - s^2) +
    asin s) / pi`` on [-1, 1] and its first and second antiderivatives, in
    closed form (``G2 = s^2/2 + 1/8`` beyond 1: the kernel's variance is 1/4)."""
    c = np.clip(s, -1.0, 1.0)
    q = np.sqrt(1.0 - c * c)
    asn = np.arcsin(c)
    F = 0.5 + (c * q + asn) / np.pi
    G1 = 0.5 * c + (-(q**3) / 3.0 + c * asn + q) / np.pi
    I1 = (c * (5.0 - 2.0 * c * c) * q + 3.0 * asn) / 8.0
    I2 = ((2.0 * c * c - 1.0) * asn + c * q) / 4.0
    I3 = (c * q + asn) / 2.0
    G2 = 0.25 * c * c + (-I1 / 3.0 + I2 + I3) / np.pi + 1.0 / 16.0
    above, below = s > 1.0, s < -1.0
    F = np.where(above, 1.0, np.where(below, 0.0, F))
    G1 = np.where(above, s, np.where(below, 0.0, G1))
    G2 = np.where(above, 0.5 * s * s + 0.125, np.where(below, 0.0, G2))
    return F, G1, G2


def _blurred_step(x: np.ndarray, a: np.ndarray, b: np.ndarray, scale: np.ndarray,
                  kernel: str) -> tuple[np.ndarray, np.ndarray]:
    """Exact mean of the inside indicator ``[t < 0]`` over ``t = x + U_a + U_b
    + scale K`` (K the unit kernel: standard normal, or the unit disc's
    projection) and its derivative in x: ``F_W(-x)``, the second difference
    of the kernel CDF's second antiderivative over the box."""
    anti = _normal_antiderivatives if kernel == "gaussian" else _disc_antiderivatives

    def psi(t, order):
        F, G1, G2 = anti(t / scale)
        return (F, scale * G1, scale * scale * G2)[order]

    w = -x
    line = b < MIN_BOX_SIDE
    bb = np.where(line, 1.0, b)
    A, Bh = 0.5 * (a + bb), 0.5 * (a - bb)
    cdf2 = (psi(w + A, 2) - psi(w + Bh, 2) - psi(w - Bh, 2) + psi(w - A, 2)) / (a * bb)
    pdf2 = (psi(w + A, 1) - psi(w + Bh, 1) - psi(w - Bh, 1) + psi(w - A, 1)) / (a * bb)
    h = 0.5 * a
    cdf1 = (psi(w + h, 1) - psi(w - h, 1)) / a
    pdf1 = (psi(w + h, 0) - psi(w - h, 0)) / a
    return np.where(line, cdf1, cdf2), -np.where(line, pdf1, pdf2)


def _kernel_nodes(kernel: str) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes and weights (summing to 1) of the unit kernel:
    Gauss-Hermite for the normal, Gauss-Chebyshev of the second kind for the
    semicircle."""
    if kernel == "gaussian":
        return _GH_Z, _GH_W
    k = np.arange(1, DISC_NODES + 1)
    return np.cos(k * np.pi / (DISC_NODES + 1)), 2.0 / (DISC_NODES + 1) * np.sin(k * np.pi / (DISC_NODES + 1)) ** 2


def kernel_scale(var: float, kernel: str) -> float:
    """The unit kernel's scale for a blur of variance ``var`` (px^2) along a
    direction: the normal's sd, or the disc's radius (variance radius^2 / 4)."""
    return float(np.sqrt(var) if kernel == "gaussian" else 2.0 * np.sqrt(var))


def profile_basis(x, a, b, var: float, R, shading: tuple[str, ...] = ("step", "u", "u2"), kernel: str = "gaussian"):
    """The inside terms (:func:`_inside_terms`: the step, ``u``, ``u^2``) across
    an outline, at signed distance ``x`` (px, > 0 outside), through the pixel
    box (sides a, b along the normal) and a blur of variance ``var`` (px^2
    along any direction; ``kernel`` "gaussian" or "disc", a thin lens's
    defocus): values (N, T) and derivatives in x (N, T). The outside level's
    term is ``1 -`` the step's. A sliver of a box (``b < MIN_BOX_SIDE``) adds
    its variance to a Gaussian blur; a blur under 0.01 px is left out (it
    moves a pixel's value by less than 1e-4 of the step). The step is exact;
    the shading terms are averaged over the blur by quadrature
    (:data:`HERMITE_NODES`, :data:`DISC_NODES`)."""
    x, a, b = (np.asarray(v, dtype=np.float64) for v in (x, a, b))
    R = np.broadcast_to(np.asarray(R, dtype=np.float64), x.shape)
    if kernel == "gaussian":
        scale = np.sqrt(var + np.where(b < MIN_BOX_SIDE, b * b / 12.0, 0.0))
    else:
        scale = np.full(x.shape, kernel_scale(var, kernel))
    val, der = np.zeros((len(x), len(shading))), np.zeros((len(x), len(shading)))
    sharp = scale < 0.01
    if np.any(sharp):
        val[sharp], der[sharp] = _box_profile(x[sharp], a[sharp], b[sharp], R[sharp], shading)
    blurred = ~sharp
    if np.any(blurred):
        xb, ab, bb, sb, rb = x[blurred], a[blurred], b[blurred], scale[blurred], R[blurred]
        cols = [j for j, t in enumerate(shading) if t != "step"]
        if cols:
            z, w = _kernel_nodes(kernel)
            n, k = len(xb), len(z)
            xs = (xb[None, :] + sb[None, :] * z[:, None]).ravel()
            v, d = _box_profile(xs, np.tile(ab, k), np.tile(bb, k), np.tile(rb, k), tuple(shading[j] for j in cols))
            val[np.ix_(blurred, cols)] = np.einsum("k,knp->np", w, v.reshape(k, n, -1))
            der[np.ix_(blurred, cols)] = np.einsum("k,knp->np", w, d.reshape(k, n, -1))
        if "step" in shading:
            j = shading.index("step")
            val[blurred, j], der[blurred, j] = _blurred_step(xb, ab, bb, sb, kernel)
    return val, der


# -- the band of pixels and its geometry ----------------------------------------------
class _Band(NamedTuple):
    y: np.ndarray  # pixel values
    d: np.ndarray  # signed distance to the coarse ellipse, > 0 outside
    a: np.ndarray  # box sides along the normal
    b: np.ndarray
    kappa: np.ndarray  # curvature of the coarse ellipse at the foot
    R: np.ndarray  # distance of the foot from the ellipse's centre: the outline's local radius
    harm: np.ndarray  # (N, 2H+1) Fourier terms of the polar angle
    bins: np.ndarray  # bin index per pixel
    n_bins: int
    angle0: float


def _fourier(angle: np.ndarray, order: int) -> np.ndarray:
    cols = [np.ones_like(angle)]
    for h in range(1, order + 1):
        cols += [np.cos(h * angle), np.sin(h * angle)]
    return np.column_stack(cols)


def _band(img: np.ndarray, conic: Conic, opts: LimbOptions) -> _Band:
    e = conic.to_ellipse()
    inside = min(opts.band_px, opts.inside_fraction * min(e.a, e.b))
    reach = e.a + opts.band_px + 1
    h, w = img.shape
    u0, u1 = int(max(np.floor(e.cu - reach), 0)), int(min(np.ceil(e.cu + reach) + 1, w))
    v0, v1 = int(max(np.floor(e.cv - reach), 0)), int(min(np.ceil(e.cv + reach) + 1, h))
    if u1 - u0 < 3 or v1 - v0 < 3:
        raise InsufficientDataError("the coarse boundary lies outside the image")
    vv, uu = np.mgrid[v0:v1, u0:u1]
    pts = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):  # the centre's zero gradient
        near = np.abs(conic.sampson_distance(pts)) <= opts.band_px + 1.0
    pts = pts[near]
    g = ellipse_local_geometry(conic, pts)
    d = np.sum((pts - g.foot) * g.normals, axis=1)
    keep = (d <= opts.band_px) & (d >= -inside)
    # pixels whose band would cross the image border carry a cut profile
    keep &= (pts[:, 0] >= 1) & (pts[:, 0] <= w - 2) & (pts[:, 1] >= 1) & (pts[:, 1] <= h - 2)
    pts, d, normals, radius = pts[keep], d[keep], g.normals[keep], g.radius[keep]
    foot = g.foot[keep]
    angle = np.arctan2(foot[:, 1] - e.cv, foot[:, 0] - e.cu)
    perimeter = np.pi * (3 * (e.a + e.b) - np.sqrt((3 * e.a + e.b) * (e.a + 3 * e.b)))  # Ramanujan
    n_bins = max(int(round(perimeter / opts.bin_px)), min(MIN_BINS, int(perimeter / MIN_BIN_ARC_PX)))
    angle0 = float(-np.pi)
    bins = np.minimum(((angle - angle0) / (2 * np.pi) * n_bins).astype(np.int64), n_bins - 1)
    y = img[pts[:, 1].astype(np.int64), pts[:, 0].astype(np.int64)]
    R = np.hypot(foot[:, 0] - e.cu, foot[:, 1] - e.cv)
    return _Band(y, d, np.abs(normals[:, 0]), np.abs(normals[:, 1]), 1.0 / radius, R, _fourier(angle, opts.harmonics),
                 bins, n_bins, angle0)


# -- the fit ----------------------------------------------------------------------------
class _Model(NamedTuple):
    m: np.ndarray  # model values
    X: np.ndarray  # (N, L) columns of the linear levels
    mx: np.ndarray  # d m / d x
    mv: np.ndarray  # d m / d (sigma^2)


def _evaluate(band: _Band, coef: np.ndarray, delta: np.ndarray, var: float, shading, with_var: bool = False,
              kernel: str = "gaussian") -> _Model:
    """Model values, the levels' columns, d m / d x and (``with_var``) d m / d var (the blur's variance)."""
    x = band.d - delta[band.bins] + 0.5 * band.kappa * (var + 1.0 / 12.0)
    H = band.harm

    def columns(val):
        per_level = np.column_stack([1.0 - val[:, 0], val])  # outside level, then the inside terms
        return (per_level[:, :, None] * H[:, None, :]).reshape(len(x), -1)

    val, der = profile_basis(x, band.a, band.b, var, band.R, shading, kernel)
    X = columns(val)
    m = X @ coef
    mx = (np.column_stack([-der[:, 0], der])[:, :, None] * H[:, None, :]).reshape(len(x), -1) @ coef
    mv = None
    if with_var:
        dv = 1e-3
        val_p, _ = profile_basis(x + 0.5 * band.kappa * dv, band.a, band.b, var + dv, band.R, shading, kernel)
        mv = (columns(val_p) @ coef - m) / dv
    return _Model(m, X, mx, mv)


def _pooled_weights(band: _Band, residual: np.ndarray, delta: np.ndarray, model: "_Model",
                    w: np.ndarray) -> np.ndarray:
    """Inverse residual variance pooled in bins of distance to the outline.

    A pixel on the outline carries much of its bin's offset, which the fit
    spends on it: its residual is smaller than its noise by its leverage
    ``h = w J^2 / D_k`` on the offset, so each distance bin's variance is
    ``sum r^2 / sum (1 - h)`` (without it the outline's pixels, where a path
    tracer's coverage noise sits, look 1.5 times quieter than they are)."""
    x = band.d - delta[band.bins]
    k = np.floor(x / VARIANCE_BIN_PX).astype(np.int64)
    k -= k.min()
    J = model.mx
    D = np.bincount(band.bins, w * J * J, band.n_bins)
    h = np.clip(w * J * J / np.maximum(D[band.bins], 1e-300), 0.0, 0.9)
    n = np.bincount(k)
    dof = np.bincount(k, 1.0 - h)
    s = np.bincount(k, residual**2)
    var = np.where(n >= 8, s / np.maximum(dof, 1e-9), np.nan)
    median = np.nanmedian(var) if np.any(np.isfinite(var)) else np.mean(residual**2)
    var = np.where(np.isfinite(var), var, median)
    floor = max(VARIANCE_FLOOR * float(np.mean(var)), 1e-12 * max(float(np.mean(band.y**2)), 1e-300))
    return 1.0 / np.maximum(var[k], floor)


class _Solution(NamedTuple):
    coef: np.ndarray
    delta: np.ndarray
    var: float
    D: np.ndarray  # per-bin information
    C: np.ndarray  # (L', K) coupling
    S: np.ndarray  # Schur complement (L', L')
    weights: np.ndarray
    residual: np.ndarray
    n_shared: int


def _normal_equations(band, model, w, fit_var):
    J_s = np.column_stack([model.X, model.mv]) if fit_var else model.X
    J_d = -model.mx
    A = J_s.T @ (w[:, None] * J_s)
    C = np.stack([np.bincount(band.bins, w * J_d * J_s[:, j], band.n_bins) for j in range(J_s.shape[1])])
    D = np.bincount(band.bins, w * J_d * J_d, band.n_bins)
    return J_s, J_d, A, C, D


def _solve_small(S: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``S^-1 g`` for the small shared system (least squares if singular)."""
    try:
        return np.linalg.solve(S, g)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(S, g, rcond=None)[0]


def _gn_step(band, model, w, r, fit_var, ok, lam: float = 0.0):
    """One Levenberg-Marquardt step (damping ``lam``): shared parameters
    (levels[, blur variance]) and bin offsets, the bins' diagonal block
    eliminated by its Schur complement."""
    J_s, J_d, A, C, D = _normal_equations(band, model, w, fit_var)
    g_s = J_s.T @ (w * r)
    g_d = np.bincount(band.bins, w * J_d * r, band.n_bins)
    Dl = D * (1.0 + lam)
    Dinv = np.where(ok & (D > 0), 1.0 / np.where(D > 0, Dl, 1.0), 0.0)
    S = A + lam * np.diag(np.diag(A)) - (C * Dinv) @ C.T
    step_s = _solve_small(S, g_s - C @ (Dinv * g_d))
    step_d = Dinv * (g_d - C.T @ step_s)
    return step_s, step_d, D, C, S


def _solve(band: _Band, opts: LimbOptions, terms, active: np.ndarray, var0: float = 0.25,
           iterations: int | None = None, strict: bool = True) -> _Solution:
    """The joint fit of one pass (module docstring), from the blur variance
    ``var0``; ``strict`` raises when it has not converged in ``iterations``."""
    L = band.harm.shape[1] * (len(terms) + 1)
    fit_var = opts.blur_px is None
    var_min = MIN_BLUR_PX**2
    var = var0 if fit_var else max(opts.blur_px, MIN_BLUR_PX) ** 2
    var_max = opts.band_px**2 / 9.0
    delta = np.zeros(band.n_bins)
    # the levels first, at the coarse boundary
    kernel = opts.kernel
    X0 = _evaluate(band, np.zeros(L), delta, var, terms, kernel=kernel).X
    coef = _solve_small(X0.T @ X0, X0.T @ band.y)
    w = np.ones(len(band.y))
    lam, moved = 1e-3, np.inf
    for it in range(iterations or opts.iterations):
        model = _evaluate(band, coef, delta, var, terms, with_var=fit_var, kernel=kernel)
        r = band.y - model.m
        if it <= WEIGHT_UPDATES:
            w = _pooled_weights(band, r, delta, model, w) if it >= 1 else w
        cost = float(np.sum(w * r * r))
        for _ in range(BACKTRACKS):
            free_var = fit_var
            step_s, step_d, *_ = _gn_step(band, model, w, r, free_var, active, lam)
            new_var = var + step_s[L] if free_var else var
            if free_var and not var_min <= new_var <= var_max:  # the blur at a bound: hold it there
                free_var = False
                new_var = float(np.clip(new_var, var_min, var_max))
                step_s, step_d, *_ = _gn_step(band, model, w, r, free_var, active, lam)
            step_d = np.where(active, np.clip(step_d, -0.5, 0.5), 0.0)  # at most half a pixel per step
            new_coef, new_delta = coef + step_s[:L], delta + step_d
            new_r = band.y - _evaluate(band, new_coef, new_delta, new_var, terms, kernel=kernel).m
            new_cost = float(np.sum(w * new_r * new_r))
            if new_cost <= cost:
                break
            lam *= 4.0
        else:
            new_coef, new_delta, new_var, new_cost = coef, delta, var, cost
        moved = float(np.max(np.abs(new_delta - delta), initial=0.0))
        coef, delta, var = new_coef, new_delta, new_var
        lam = max(lam / 3.0, 1e-6)
        # the weights are inverse variances, so the cost is a chi-square: a drop below
        # CHI2_TOL leaves every parameter within a few hundredths of its sd of the minimum
        if it > WEIGHT_UPDATES and (moved < 1e-6 or cost - new_cost <= CHI2_TOL + 1e-9 * cost):
            break
    else:
        if strict and cost - new_cost > NOT_CONVERGED_CHI2:
            raise FitDidNotConvergeError(f"limb profile fit did not converge in {opts.iterations} iterations "
                                         f"(chi-square still falling by {cost - new_cost:.2g}, last step "
                                         f"{moved:.2g} px)")
    held = not fit_var or var <= var_min
    model = _evaluate(band, coef, delta, var, terms, with_var=not held, kernel=kernel)
    r = band.y - model.m
    _, _, D, C, S = _gn_step(band, model, w, r, not held, active)
    return _Solution(coef, delta, var, D, C, S, w, r, S.shape[0])


def _bin_points(conic: Conic, band: _Band, delta: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each kept bin's edge point: the coarse ellipse's point at the bin's
    middle polar angle, moved by the bin's offset along the normal there."""
    e = conic.to_ellipse()
    k = np.flatnonzero(keep)
    ang = band.angle0 + (k + 0.5) * 2 * np.pi / band.n_bins
    c, s = np.cos(e.theta), np.sin(e.theta)
    du, dv = np.cos(ang), np.sin(ang)
    x, y = c * du + s * dv, -s * du + c * dv
    t = 1.0 / np.sqrt((x / e.a) ** 2 + (y / e.b) ** 2)
    on = np.column_stack([e.cu + t * du, e.cv + t * dv])  # where the ray at that angle meets the ellipse
    g = ellipse_local_geometry(conic, on)
    return g.foot + delta[k, None] * g.normals, g.normals


def limb_edges(image, boundary, options: "LimbOptions | dict | None" = None, **kw) -> EdgePoints:
    """Subpixel edge points of a ball's outline from its limb profile (module docstring).

    Parameters
    ----------
    image : (H, W) array
        Grey-level image, pixel ``[v, u]``, as the lens forms it.
    boundary : Blob, Ellipse or Conic
        Coarse outline, within about a pixel (a ``Blob`` of
        :func:`estimate.detect_holes` with either polarity carries one).
    options : LimbOptions or dict, optional
        The detector's options; ``**kw`` override them.

    Returns
    -------
    EdgePoints
        One point per bin of ``bin_px`` of arc (``method = "limb"``), with
        each point's sd, the levels (inside at the limb, outside), the
        fitted blur sd as ``profile_sigma_px`` and the shared parameters'
        noise as ``common_gain_px`` / ``common_sigma``.

    Raises
    ------
    InvalidInputError
        Bad options or boundary.
    InsufficientDataError
        Fewer than :data:`estimate.edges.points.MIN_EDGE_POINTS` points.
    FitDidNotConvergeError
        The profile fit did not converge.
    """
    opts = limb_options(options, **kw)
    img = as_image(image)
    conic = coarse_conic(boundary)
    terms = INSIDE_TERMS[opts.shading]
    pass_opts, var0 = opts, 0.25
    for pass_ in range(opts.passes):
        last = pass_ + 1 == opts.passes
        band = _band(img, conic, pass_opts)
        counts = np.bincount(band.bins, minlength=band.n_bins)
        active = counts >= MIN_BIN_PIXELS
        # a pass before the last only places the next one's coarse ellipse: a few iterations do
        iters = None if last else min(opts.iterations, COARSE_ITERATIONS)
        sol = _solve(band, opts, terms, active, var0, iters, strict=last)
        rms = np.sqrt(np.bincount(band.bins, sol.weights * sol.residual**2, band.n_bins) / np.maximum(counts, 1))
        good = active & (sol.D > 0) & np.isfinite(sol.delta)
        good &= rms <= OUTLIER_RMS_RATIO * np.median(rms[good]) if np.any(good) else good
        if not np.all(good == active):
            sol = _solve(band, opts, terms, good, var0, iters, strict=last)
        xy, normals = _bin_points(conic, band, sol.delta, good)
        if pass_ + 1 < opts.passes:
            conic = fit_coarse_ellipse(xy)
            # the band must hold the blurred transition: 3 sds (a disc's radius) and 2 px on either side
            reach = kernel_scale(sol.var, opts.kernel) * (3.0 if opts.kernel == "gaussian" else 1.0) + 2.0
            pass_opts = dataclasses.replace(opts, band_px=max(opts.band_px, reach))
            var0 = sol.var
    Dinv = 1.0 / sol.D[good]
    try:
        Sinv = np.linalg.inv(sol.S)
        Lc = np.linalg.cholesky(0.5 * (Sinv + Sinv.T))
        gains = -(Dinv[:, None] * sol.C[:, good].T) @ Lc
    except np.linalg.LinAlgError:
        gains = None
    nh = band.harm.shape[1]
    levels = (float(sol.coef[nh]), float(sol.coef[0]))  # inside at the limb, outside (mean over the outline)
    points = EdgePoints(
        xy, normals, np.sqrt(Dinv), "limb", levels=levels, bias_correction_px=np.zeros(len(xy)),
        n_rejected=int(np.sum(~good)), profile_sigma_px=float(np.sqrt(sol.var)), points_per_independent=1.0,
        common_gain_px=gains, common_sigma=None if gains is None else np.ones(gains.shape[1]),
    )
    return check_count(points)


__all__ = ["LimbOptions", "limb_options", "limb_edges", "profile_basis", "kernel_scale", "INSIDE_TERMS", "KERNELS"]
