"""Which circle of a ``kind = "circles"`` target is each blob: identification
by the target's own layout (any positions, mixed radii, one circle).

Across a plate the perspective image of its front face is close to an affine
map, so three blobs and three circles fix one hypothesis: every ordered
triple of circles is tried against a few well-spread triples of blobs
(vectorised), and a hypothesis is scored by how many circles it maps onto a
blob (within ``tol`` times the blobs' median nearest-neighbour spacing) and
whose blob area agrees with the circle's radius (the image area is
``|det A| pi r^2`` to first order). Only maps that keep the hand of the
target frame are tried: seen from its front, the map from the target's
(x, y) to the image's (u, v) has a negative determinant (+y points "up" when
+x points right; :mod:`estimate.chain.grid`). Where the layout is symmetric
(several maps fit as well), ``x_axis_px`` (the rough image direction of the
target's +x) picks one. A homography from all matched pairs (``cv2``, at
least four) then re-assigns the blobs one to one (``scipy``'s assignment).

With two blobs there is no affine map: the similarity of the same hand
through the two points is used instead, with the same tie-breaks (radii,
then the hint); one blob is identified only on a one-circle target.

Pixels: ``docs/conventions.md``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import FeatureNotFoundError, InvalidInputError

#: Largest log-ratio between a blob's area and the one a hypothesis predicts
#: for its circle (perspective across a plate changes it by far less).
MAX_LOG_AREA_RATIO = 0.6
#: Blob triples tried as the base of the affine hypotheses.
BASE_TRIPLES = 4
#: Hypotheses scored at once (memory: chunk x circles x blobs floats).
CHUNK = 4096
#: Circles a hypothesis is first scored on (all of them when there are few).
PROBE = 8
#: Hypotheses whose mean residual is within this factor of the best one's
#: (and as many matches) fit equally well: the hint picks among them.
TIE_FACTOR = 2.0


@dataclass(frozen=True, eq=False)
class LayoutIdentification:
    """``labels`` per blob of the input: the circle's id, or None where the
    blob is not one of the target's circles (its reason in ``unassigned``);
    ``homography`` maps target (x, y, 1) in mm to image (u, v, 1) (NaN with
    fewer than four matches); ``ambiguous`` says the layout left a choice the
    hint had to make."""

    labels: tuple
    homography: np.ndarray
    unassigned: tuple[tuple[int, str], ...]
    ambiguous: bool


def _hint(x_axis_px) -> np.ndarray:
    h = np.asarray(x_axis_px, dtype=np.float64).reshape(-1)
    if h.shape != (2,) or not np.all(np.isfinite(h)) or np.linalg.norm(h) == 0:
        raise InvalidInputError(f"x_axis_px must be a finite non-zero image direction (du, dv), got {x_axis_px!r}")
    return h / np.linalg.norm(h)


def _blob_arrays(detections) -> tuple[np.ndarray, np.ndarray]:
    blobs = getattr(detections, "blobs", detections)
    c = np.array([b.centroid for b in blobs], dtype=np.float64).reshape(-1, 2)
    a = np.array([b.area_px for b in blobs], dtype=np.float64)
    return c, a


def _spread_triples(c: np.ndarray, k: int) -> list[tuple[int, int, int]]:
    """Up to ``k`` blob triples of large area: the largest triangle on the
    convex hull first, then the largest ones through other hull points."""
    hull = cv2.convexHull(c.astype(np.float32), returnPoints=False).ravel()
    pts = hull if len(hull) >= 3 else np.arange(len(c))
    if len(pts) > 12:
        pts = pts[np.linspace(0, len(pts) - 1, 12).astype(int)]
    tri = np.array(list(itertools.combinations(pts.tolist(), 3)))
    p = c[tri]
    a, b = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    order = np.argsort(-area)
    chosen, used = [], set()
    for t in order:
        key = frozenset(tri[t].tolist())
        if area[t] <= 0 or key in used:
            continue
        chosen.append(tuple(int(i) for i in tri[t]))
        used.add(key)
        if len(chosen) == k:
            break
    return chosen


def _affines(P: np.ndarray, q: np.ndarray, perms: np.ndarray) -> np.ndarray:
    """Affine maps (H, 2, 3) taking target points P[perms[h]] (3 each) to the
    image points q (3, 2); NaN where the target triple is degenerate."""
    X = np.concatenate([P[perms], np.ones(perms.shape + (1,))], axis=2)  # (H, 3, 3)
    det = np.linalg.det(X)
    ok = np.abs(det) > 1e-9 * np.max(np.abs(P)) ** 2 + 1e-12
    A = np.full((len(perms), 2, 3), np.nan)
    A[ok] = np.transpose(np.linalg.solve(X[ok], np.broadcast_to(q, (int(ok.sum()), 3, 2))), (0, 2, 1))
    return A


def _score(A, P, r, c, area, tol):
    """(matches, mean residual) of each hypothesis (H, 2, 3)."""
    pred = np.einsum("hij,nj->hni", A[:, :, :2], P) + A[:, None, :, 2]  # (H, N, 2)
    d = np.linalg.norm(pred[:, :, None] - c[None, None], axis=3)  # (H, N, M)
    j = np.argmin(d, axis=2)
    dist = np.take_along_axis(d, j[..., None], axis=2)[..., 0]
    scale = np.abs(np.linalg.det(A[:, :, :2]))  # px^2 per mm^2
    with np.errstate(divide="ignore", invalid="ignore"):
        area_ok = np.abs(np.log(area[j] / (scale[:, None] * np.pi * r[None] ** 2))) < MAX_LOG_AREA_RATIO
    hit = (dist < tol) & area_ok
    n = hit.sum(axis=1)
    mean = np.where(n > 0, np.where(hit, dist, 0).sum(axis=1) / np.maximum(n, 1), np.inf)
    return n, mean


def _best_affine(P, r, c, area, hint, tol):
    """The affine hypothesis with the most matches (module docstring)."""
    n_c = len(P)
    perms = np.array(list(itertools.permutations(range(n_c), 3)))
    probe = np.linspace(0, n_c - 1, min(n_c, PROBE)).astype(int)
    best = []  # (matches, mean, alignment, A)
    for base in _spread_triples(c, BASE_TRIPLES):
        q = c[list(base)]
        for s in range(0, len(perms), CHUNK):
            A = _affines(P, q, perms[s:s + CHUNK])
            good = np.all(np.isfinite(A), axis=(1, 2))
            good[good] = np.linalg.det(A[good, :, :2]) < 0
            if not np.any(good):
                continue
            A = A[good]
            if n_c > PROBE:
                # score on a few spread circles first; only the hypotheses near the best on those go on
                n, _ = _score(A, P[probe], r[probe], c, area, tol)
                A = A[n >= n.max() - 1]
            n, mean = _score(A, P, r, c, area, tol)
            x_img = A[:, :, 0] / np.linalg.norm(A[:, :, 0], axis=1, keepdims=True)
            align = x_img @ hint
            top = np.flatnonzero(n == n.max())
            best += [(int(n[i]), float(mean[i]), float(align[i]), A[i]) for i in top]
    if not best:
        raise FeatureNotFoundError("no map of the target's layout onto the blobs keeps the target's front side "
                                   "towards the camera")
    n_max = max(b[0] for b in best)
    tied = [b for b in best if b[0] == n_max]
    m_min = min(b[1] for b in tied)
    tied = [b for b in tied if b[1] <= TIE_FACTOR * m_min + 1e-9]
    pick = max(tied, key=lambda b: b[2])
    distinct = {tuple(np.round(b[3][:, 2] / tol).astype(int)) for b in tied}
    return pick[3], len(distinct) > 1


def _similarity(P2, c2):
    """The similarity of the target frame's hand (determinant < 0) taking two
    target points to two image points: (2, 3)."""
    # (x, y) -> s R diag(1, -1) (x, y) + t: in complex numbers z -> a conj(z) + b.
    z = P2[:, 0] + 1j * P2[:, 1]
    w = c2[:, 0] + 1j * c2[:, 1]
    a = (w[1] - w[0]) / np.conj(z[1] - z[0])
    b = w[0] - a * np.conj(z[0])
    return np.array([[a.real, a.imag, b.real], [a.imag, -a.real, b.imag]])


def _two_blobs(P, r, labels, c, area, hint):
    """Two blobs: every assignment to two circles, by radius agreement, then
    the hint (module docstring); and whether that left a tie."""
    options = []
    for pick in itertools.permutations(range(len(P)), 2):
        pick = list(pick)
        A = _similarity(P[pick], c)
        misfit = float(np.max(np.abs(np.log(area / (abs(np.linalg.det(A[:, :2])) * np.pi * r[pick] ** 2)))))
        align = float(A[:, 0] @ hint / np.linalg.norm(A[:, 0]))
        options.append((round(misfit, 1), -align, pick))
    options.sort(key=lambda o: (o[0], o[1]))
    best = options[0]
    ambiguous = len(options) > 1 and options[1][0] == best[0] and abs(options[1][1] - best[1]) < 0.2
    return [labels[i] for i in best[2]], ambiguous


def identify_layout(detections, target, *, x_axis_px=(1.0, 0.0), tol: float = 0.3) -> LayoutIdentification:
    """Assign each blob its circle of a :class:`estimate.CircleTarget`.

    Parameters
    ----------
    detections : Detections or sequence of Blob
        The blobs (centroids and areas, px).
    target : CircleTarget
        The layout (target frame, mm).
    x_axis_px : (du, dv)
        Rough image direction of the target's +x; it decides between maps
        that fit a symmetric layout equally well.
    tol : float
        A circle is matched to a blob within ``tol`` times the blobs' median
        nearest-neighbour spacing (with three or more blobs).

    Returns
    -------
    LayoutIdentification

    Raises
    ------
    FeatureNotFoundError
        More blobs than circles, or no map of the layout onto the blobs.
    InvalidInputError
        A bad ``x_axis_px``.
    """
    hint = _hint(x_axis_px)
    c, area = _blob_arrays(detections)
    labels = target.labels
    P = target.hole_centers()[:, :2]
    r = target.hole_radii()
    if len(c) > len(P):
        raise FeatureNotFoundError(f"{len(c)} blobs for a target of {len(P)} circles")
    if len(c) == 1:
        # one blob: only a one-circle target says which circle it is
        if len(P) == 1:
            return LayoutIdentification((labels[0],), np.full((3, 3), np.nan), (), False)
        return LayoutIdentification((None,), np.full((3, 3), np.nan),
                                    ((0, f"one blob cannot say which of the target's {len(P)} circles it is"),), True)
    if len(c) == 2 or len(P) == 2:
        found, ambiguous = _two_blobs(P, r, labels, c, area, hint)
        return LayoutIdentification(tuple(found), np.full((3, 3), np.nan), (), ambiguous)
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    np.fill_diagonal(d, np.inf)
    gate = tol * float(np.median(d.min(axis=1)))
    A, ambiguous = _best_affine(P, r, c, area, hint, gate)
    pred = P @ A[:, :2].T + A[:, 2]
    H = None
    for _ in range(2):
        cost = np.linalg.norm(c[:, None] - pred[None], axis=2)  # (blobs, circles)
        rows, cols = linear_sum_assignment(np.where(cost < gate, cost, 1e6))
        keep = cost[rows, cols] < gate
        rows, cols = rows[keep], cols[keep]
        if len(rows) < 4:
            break
        H, _ = cv2.findHomography(P[cols], c[rows], 0)
        if H is None:
            break
        pred = cv2.perspectiveTransform(P[None], H)[0]
    found: list = [None] * len(c)
    for i, k in zip(rows, cols):
        found[int(i)] = labels[int(k)]
    unassigned = tuple((int(i), "not one of the target's circles") for i in range(len(c)) if found[i] is None)
    return LayoutIdentification(tuple(found), np.full((3, 3), np.nan) if H is None else H, unassigned, ambiguous)


__all__ = ["LayoutIdentification", "identify_layout"]
