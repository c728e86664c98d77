"""Which hole of the plate is each blob: identification by the known grid.

The blob centres are the perspective (and lens-distorted) image of a
rows x cols lattice. From a seed blob near the centroid and its two nearest
non-parallel neighbours (the local lattice vectors), lattice coordinates are
grown breadth-first: each assigned node predicts its neighbours one and two
steps away by the local affine map of the assigned nodes nearest to it, and
a blob within ``tol`` of a prediction is assigned; blobs beyond gaps are
then reached by the same local maps, run backwards from the image. The
local maps follow the perspective's change of scale and the distortion, which
one plate-to-image homography does not (k1 = -0.2 puts the corners of a
640 x 480 view several px off any homography).

The grown coordinates are in the basis of the seed's two vectors, which at
steep views is not the plate's: foreshortened by cos 60 deg, a diagonal of
the grid can be shorter than a row's step, and the lattice comes out sheared
(a 5 x 6 plate spans 5 x 10 nodes in such a basis). The plate's axes are
recovered as the unimodular change of basis (integer, determinant +-1:
the same lattice) that puts the nodes in the smallest box
(:func:`plate_basis`): for any other basis the box of a rows x cols grid
is larger.

Which of the box's axes is the plate's x (columns) and which way it
points is then a choice among the labellings the grid itself allows: two
(a half turn apart) where the box's sides tell the axes apart (a full
rows != cols grid), four where they do not (a square plate, or a partial
view). The plate's two faces are alike, so the face the camera sees is the
front (``docs/conventions.md``) and the hand of the plate frame fixes +y
once +x is chosen (+y "up" in the image when +x points right). The
caller's hint ``x_axis_px`` (the rough image direction of the plate's +x,
which the set-up knows: an approximate pose projects it) picks the labelling
whose +x is nearest to it; the result says which it chose and by how much
(:class:`GridOrientation`). Indices are shifted so that the smallest
observed ones are 0: with a whole border row or column missing, which one is
missing is unknown, and ``offset_ambiguous`` says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import cv2
import numpy as np

from ..errors import FeatureNotFoundError, InsufficientDataError, InvalidInputError

#: The hint must lie within this angle (deg) of the +x it picks: it states
#: which way the plate's x points in the image, roughly.
MAX_HINT_DEG = 40.0
#: ... and be this much (deg) nearer to it than to any other labelling's +x.
MIN_HINT_MARGIN_DEG = 15.0
#: Largest entry of the change of basis :func:`plate_basis` searches: the
#: seed's vectors are the two shortest in the image, whose plate coordinates
#: stay small at any view that still resolves the grid.
MAX_SHEAR = 3
#: Assigned nodes per local affine map.
LOCAL_NODES = 6


@dataclass(frozen=True)
class GridOrientation:
    """How the plate frame was laid on the image's lattice.

    ``x_axis_px`` (2,): unit image direction of the plate's +x (increasing
    column) at the centre of the identified holes; ``y_axis_px`` the same
    for +y (increasing row), fixed by the hand of the frame.
    ``hint_angle_deg``: angle between the caller's ``x_axis_px`` hint and
    that +x. ``labellings``: how many labellings the grid alone allows (2:
    the half turn of a rectangular grid; 4: a square grid, or too few
    rows or columns seen to tell the axes apart), among which the hint
    chose; ``runner_up_deg``: the hint's angle to the nearest other
    labelling's +x. ``axes_from``: ``"extent"`` where the numbers of holes
    along the axes told which is x, ``"hint"`` where the hint did.
    """

    x_axis_px: tuple[float, float]
    y_axis_px: tuple[float, float]
    hint_angle_deg: float
    runner_up_deg: float
    labellings: int
    axes_from: str
    hinted: bool = True

    def describe(self) -> str:
        """One line: the chosen +x and +y, and what decided them."""
        x, y = self.x_axis_px, self.y_axis_px
        hint = "the hint" if self.hinted else "no hint, the image's +u"
        why = ("the numbers of holes along the lattice axes" if self.axes_from == "extent"
               else f"{hint} (the grid alone does not tell its axes apart)")
        return (f"+x along image ({x[0]:+.2f}, {x[1]:+.2f}), {self.hint_angle_deg:.0f} deg from {hint} "
                f"(next labelling {self.runner_up_deg:.0f} deg); x axis chosen by {why}, its sign by {hint} "
                f"among {self.labellings} labellings; +y along ({y[0]:+.2f}, {y[1]:+.2f}) by the front face's hand")

    def to_dict(self) -> dict:
        return {"x_axis_px": list(self.x_axis_px), "y_axis_px": list(self.y_axis_px),
                "hint_angle_deg": self.hint_angle_deg, "runner_up_deg": self.runner_up_deg,
                "labellings": self.labellings, "axes_from": self.axes_from, "hinted": self.hinted}


@dataclass(frozen=True, eq=False)
class GridIdentification:
    """``ids`` (N, 2) int (row, col) per blob of the input, -1 where the blob
    is not on the grid (its reason in ``unassigned``); ``homography`` maps
    (col, row, 1) to (u, v, 1); ``offset_ambiguous`` is True when fewer rows
    or columns were seen than the plate has; ``orientation`` how the plate
    frame was laid on the lattice (None for a single hole)."""

    ids: np.ndarray
    homography: np.ndarray
    unassigned: tuple[tuple[int, str], ...]
    offset_ambiguous: bool
    orientation: GridOrientation | None = None


def _centres(detections) -> np.ndarray:
    blobs = getattr(detections, "blobs", detections)
    c = np.array([getattr(b, "centroid", b) for b in blobs], dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(c)):
        raise InvalidInputError("blob centres must be finite")
    return c


def _seed_basis(c: np.ndarray):
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    np.fill_diagonal(d, np.inf)
    seed = int(np.argmin(np.linalg.norm(c - c.mean(0), axis=1)))
    order = np.argsort(d[seed])
    e1 = c[order[0]] - c[seed]
    for j in order[1:]:
        e2 = c[j] - c[seed]
        cos = abs(e1 @ e2) / (np.linalg.norm(e1) * np.linalg.norm(e2))
        if cos < 0.5:
            return seed, e1, e2, float(np.median(d.min(axis=1)))
    raise InsufficientDataError("blob centres are collinear: cannot find a second lattice direction")


def _affine(src: np.ndarray, dst: np.ndarray):
    """Least-squares affine map (3, 2) ``[src, 1] @ A = dst``, or None where
    the points do not span the plane."""
    S = np.column_stack([src, np.ones(len(src))])
    if len(src) < 3 or np.linalg.matrix_rank(S) < 3:
        return None
    return np.linalg.lstsq(S, dst, rcond=None)[0]


def _nearest(points: np.ndarray, at: np.ndarray, k: int = LOCAL_NODES) -> np.ndarray:
    return np.argsort(np.abs(points - at).sum(1))[:k]


def _grow(c: np.ndarray, seed: int, e1: np.ndarray, e2: np.ndarray, tol_px: float) -> dict[int, tuple[int, int]]:
    """Lattice coordinates (in the seed's basis) of the blobs reachable from
    the seed by steps of one or two nodes (module docstring)."""
    lat: dict[int, tuple[int, int]] = {seed: (0, 0)}
    taken = {(0, 0)}
    frontier = [seed]
    while frontier:
        nxt = []
        for i in frontier:
            idx = np.fromiter(lat, int)
            L = np.array([lat[j] for j in idx], dtype=np.float64)
            here = np.array(lat[i], dtype=np.float64)
            near = idx[_nearest(L, here)]
            A = _affine(np.array([lat[j] for j in near], float), c[near])
            for step in ((1, 0), (-1, 0), (0, 1), (0, -1), (2, 0), (-2, 0), (0, 2), (0, -2)):
                node = (lat[i][0] + step[0], lat[i][1] + step[1])
                if node in taken:
                    continue
                pred = c[i] + step[0] * e1 + step[1] * e2 if A is None else np.append(node, 1.0) @ A
                dist = np.linalg.norm(c - pred, axis=1)
                j = int(np.argmin(dist))
                if dist[j] < tol_px and j not in lat:
                    lat[j] = node
                    taken.add(node)
                    nxt.append(j)
        frontier = nxt
    return lat


def _bridge(c: np.ndarray, lat: dict[int, tuple[int, int]], tol_px: float) -> dict[int, tuple[int, int]]:
    """Blobs the growth did not reach: each one's node from the local affine
    map (image -> lattice) of its nearest assigned blobs, kept where that
    node is free and its predicted image lies within ``tol_px``; repeated
    while blobs are added."""
    lat = dict(lat)
    while True:
        added = False
        taken = set(lat.values())
        for i in range(len(c)):
            if i in lat or len(lat) < 3:
                continue
            idx = np.fromiter(lat, int)
            near = idx[np.argsort(np.linalg.norm(c[idx] - c[i], axis=1))[:LOCAL_NODES]]
            L = np.array([lat[j] for j in near], dtype=np.float64)
            back = _affine(c[near], L)
            fwd = _affine(L, c[near])
            if back is None or fwd is None:
                continue
            node = tuple(int(x) for x in np.rint(np.append(c[i], 1.0) @ back))
            if node not in taken and np.linalg.norm(np.append(node, 1.0) @ fwd - c[i]) < tol_px:
                lat[i] = node
                taken.add(node)
                added = True
        if not added:
            return lat


def _unimodular(max_entry: int) -> np.ndarray:
    """Every integer 2 x 2 matrix with entries in [-max_entry, max_entry] and
    determinant +-1, (n, 2, 2)."""
    r = range(-max_entry, max_entry + 1)
    M = np.array(list(product(r, r, r, r)), dtype=np.int64).reshape(-1, 2, 2)
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    return M[np.abs(det) == 1]


_BASES = _unimodular(MAX_SHEAR)


def plate_basis(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The change of lattice basis (2, 2, integer, determinant +-1) that puts
    the nodes (N, 2, integer lattice coordinates in any basis) in the box of
    fewest nodes, and that box's sides (2,). The plate's rows x cols grid,
    fully or partly seen, is the smallest box in its own axes; any sheared
    basis of the same lattice spreads it over a larger one."""
    g = np.einsum("bij,nj->bni", _BASES, np.asarray(nodes, dtype=np.int64))
    sides = g.max(axis=1) - g.min(axis=1) + 1
    best = int(np.argmin(sides[:, 0] * sides[:, 1]))
    return _BASES[best], sides[best]


def _axis_directions(G: np.ndarray, img: np.ndarray) -> np.ndarray:
    """Unit image directions (2, 2) of the grid's two axes (rows of the
    result) at the centre of the nodes: the local affine map there."""
    centre = G.mean(axis=0)
    near = _nearest(G.astype(float), centre, max(LOCAL_NODES, 9))
    A = _affine(G[near].astype(float), img[near])
    if A is None:
        A = _affine(G.astype(float), img)
    axes = A[:2]
    return axes / np.linalg.norm(axes, axis=1)[:, None]


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def _orient(G: np.ndarray, img: np.ndarray, sides: np.ndarray, rows: int, cols: int, x_axis_px):
    """(row, col) of each node and the :class:`GridOrientation`: the
    labelling allowed by the box ``sides`` whose +x is nearest the hint
    (module docstring); with no hint (None) the one nearest +u, however far."""
    hinted = x_axis_px is not None
    hint = np.asarray((1.0, 0.0) if x_axis_px is None else x_axis_px, dtype=np.float64).reshape(-1)
    if hint.shape != (2,) or not np.all(np.isfinite(hint)) or np.linalg.norm(hint) == 0:
        raise InvalidInputError(f"x_axis_px must be a finite non-zero image direction (du, dv), got {x_axis_px!r}")
    fits = [k for k in (0, 1) if sides[k] <= cols and sides[1 - k] <= rows]
    if not fits:
        raise FeatureNotFoundError(
            f"blobs span {sides[0]} x {sides[1]} grid nodes in the plate's own axes, more than its {rows} x {cols} "
            "either way: they are not one plate's holes"
        )
    axes = _axis_directions(G, img)
    cands = [(k, s) for k in fits for s in (1, -1)]
    angles = np.array([_angle_deg(s * axes[k], hint) for k, s in cands])
    order = np.argsort(angles)
    (kx, sx), best = cands[order[0]], float(angles[order[0]])
    runner = float(angles[order[1]])
    if hinted and (best > MAX_HINT_DEG or runner - best < MIN_HINT_MARGIN_DEG):
        listed = ", ".join(f"{a:.0f}" for a in angles)
        raise FeatureNotFoundError(
            f"x_axis_px {tuple(float(h) for h in hint)} is {listed} deg from the +x of the {len(cands)} labellings the grid "
            f"allows: it must lie within {MAX_HINT_DEG:.0f} deg of one and {MIN_HINT_MARGIN_DEG:.0f} deg nearer to it "
            "than to the others; give a closer hint"
        )
    x_img = sx * axes[kx]
    y_img = axes[1 - kx]
    # right-handed (x, y, z towards the camera) with v pointing down: x_img cross y_img < 0
    sy = -1 if x_img[0] * y_img[1] - x_img[1] * y_img[0] > 0 else 1
    ids = np.column_stack([sy * G[:, 1 - kx], sx * G[:, kx]])
    orientation = GridOrientation(
        tuple(float(v) for v in x_img), tuple(float(v) for v in sy * y_img), best, runner, len(cands),
        "extent" if len(fits) == 1 else "hint", hinted,
    )
    return ids, orientation


def identify_grid(
    detections, rows: int, cols: int, *, tol: float = 0.3, x_axis_px=(1.0, 0.0)
) -> GridIdentification:
    """Assign each blob its (row, col) on a plate of rows x cols holes.

    Parameters
    ----------
    detections : Detections, sequence of Blob, or (N, 2) centres (u, v)
    rows, cols : int
        Holes along a column (y of the plate) and along a row (x).
    tol : float
        A blob is matched to a predicted node within ``tol`` times the median
        nearest-neighbour spacing.
    x_axis_px : (du, dv) or None
        Rough image direction of the plate's +x axis (along a row of holes),
        which the caller knows from the set-up (an approximate pose projects
        it: ``K @ R @ e_x``), within :data:`MAX_HINT_DEG`. It picks, among
        the labellings the grid allows (a half turn of a rectangular grid
        always looks the same), the one whose +x is nearest; the default,
        +u, is a camera upright in front of the plate. None: no hint, the
        labelling nearest +u however far (where any of the grid's
        symmetric labellings will do, e.g. for calibrating the intrinsics:
        they differ by a rigid motion of the plate in its plane). The face
        the camera sees is the plate's front (the hand of the grid is then
        fixed).

    Returns
    -------
    GridIdentification
        With its ``orientation``: the chosen +x and +y in the image, the
        hint's angle to them and what decided the choice.

    Raises
    ------
    InsufficientDataError
        Fewer than 4 blobs, or collinear ones, on a plate that has two axes.
    FeatureNotFoundError
        The blobs span more rows or columns than the plate has (in its own
        axes, either way round), or ``x_axis_px`` does not clearly pick one
        labelling.
    """
    rows, cols = int(rows), int(cols)
    if rows < 1 or cols < 1:
        raise InvalidInputError(f"rows and cols must be >= 1, got {rows} x {cols}")
    c = _centres(detections)
    n = len(c)
    if n == 1 and rows * cols == 1:
        return GridIdentification(np.zeros((1, 2), int), np.eye(3), (), False)
    if rows == 1 or cols == 1:
        return _identify_line(c, rows, cols, x_axis_px)
    if n < 4:
        raise InsufficientDataError(f"grid identification needs at least 4 blobs, got {n}")
    seed, e1, e2, spacing = _seed_basis(c)
    tol_px = tol * spacing
    lat = _bridge(c, _grow(c, seed, e1, e2, tol_px), tol_px)
    if len(lat) < 4:
        raise InsufficientDataError(f"only {len(lat)} blobs form a lattice; need 4 for a homography")
    idx = np.fromiter(lat, int)
    B, sides = plate_basis(np.array([lat[j] for j in idx]))
    G = np.array([lat[j] for j in idx]) @ B.T
    ids_on, orientation = _orient(G, c[idx], sides, rows, cols, x_axis_px)
    ids_on -= ids_on.min(axis=0)
    ids = np.full((n, 2), -1)
    ids[idx] = ids_on
    ok = np.zeros(n, bool)
    ok[idx] = True
    unassigned = tuple((int(i), "not on the plate's grid") for i in np.flatnonzero(~ok))
    src = ids[ok][:, ::-1].astype(np.float64)  # (col, row)
    H, _ = cv2.findHomography(src, c[ok], 0)
    extent = ids_on.max(axis=0) + 1
    return GridIdentification(ids, H, unassigned, bool(extent[0] < rows or extent[1] < cols), orientation)


def _identify_line(c, rows, cols, x_axis_px) -> GridIdentification:
    """A single row (or column): order the blobs along their principal
    direction, oriented along the plate's +x (a row) or +y (a column: the
    hint turned by -90 degrees in the image, as the hand of the frame says)."""
    n = len(c)
    if n > rows * cols:
        raise FeatureNotFoundError(f"{n} blobs for a plate of {rows} x {cols} holes")
    if n == 1:
        return GridIdentification(np.zeros((1, 2), int), np.eye(3), (), rows * cols > 1)
    m = c - c.mean(0)
    direction = np.linalg.svd(m, full_matrices=False)[2][0]
    hint = np.asarray((1.0, 0.0) if x_axis_px is None else x_axis_px, dtype=np.float64).reshape(2)
    along = hint if cols > 1 else np.array([hint[1], -hint[0]])
    if abs(direction @ along) < 1e-6 * np.linalg.norm(along):
        raise FeatureNotFoundError("x_axis_px is perpendicular to the row of holes: cannot orient it")
    direction *= np.sign(direction @ along)
    t = m @ direction
    spacing = np.median(np.diff(np.sort(t)))
    k = np.rint((t - t.min()) / spacing).astype(int)
    ids = np.column_stack([k, np.zeros(n, int)]) if cols == 1 else np.column_stack([np.zeros(n, int), k])
    return GridIdentification(ids, np.full((3, 3), np.nan), (), bool(n < rows * cols))


__all__ = ["GridIdentification", "GridOrientation", "identify_grid", "plate_basis", "MAX_HINT_DEG",
           "MIN_HINT_MARGIN_DEG"]
