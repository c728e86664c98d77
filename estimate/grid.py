"""Which hole of the plate is each blob: identification by the known grid.

The blob centres are the perspective image of a rows x cols lattice. From a
seed blob near the centroid and its two nearest non-parallel neighbours
(the local lattice vectors), lattice coordinates are grown breadth-first:
each assigned node predicts its four neighbours by the local affine map of
the assigned nodes nearest to it, and a blob within ``tol`` of a prediction
is assigned. A homography (``cv2.findHomography``, least squares) from all
assigned lattice nodes to their centres then predicts every node of the
grid, which bridges missing holes and re-checks every assignment. The
lattice is finally oriented so that column indices grow towards +u and row
indices towards +v, and shifted so that the smallest observed indices are
0 (an image alone cannot tell a symmetric plate's 180-degree rotation, nor,
with a whole border row missing, which row is missing: ``offset_ambiguous``
says so).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._errors import FeatureNotFoundError, InsufficientDataError, InvalidInputError


@dataclass(frozen=True, eq=False)
class GridIdentification:
    """``ids`` (N, 2) int (row, col) per blob of the input, -1 where the blob
    is not on the grid (its reason in ``unassigned``); ``homography`` maps
    (col, row, 1) to (u, v, 1); ``offset_ambiguous`` is True when fewer rows
    or columns were seen than the plate has."""

    ids: np.ndarray
    homography: np.ndarray
    unassigned: tuple[tuple[int, str], ...]
    offset_ambiguous: bool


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


def _local_affine(lat: np.ndarray, img: np.ndarray, at: np.ndarray, k: int = 6):
    """Affine map lattice -> image fitted to the k assigned nodes nearest ``at``."""
    near = np.argsort(np.abs(lat - at).sum(1))[:k]
    L = np.column_stack([lat[near], np.ones(len(near))])
    if np.linalg.matrix_rank(L) < 3:
        return None
    return np.linalg.lstsq(L, img[near], rcond=None)[0]


def _grow(c, seed, e1, e2, tol):
    lat = {seed: np.array([0, 0])}
    frontier = [seed]
    while frontier:
        nxt = []
        for i in frontier:
            idx = np.array(list(lat))
            L = np.array([lat[j] for j in idx], dtype=np.float64)
            A = _local_affine(L, c[idx], lat[i].astype(np.float64))
            for step in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                node = lat[i] + step
                if A is None:
                    pred = c[i] + step[0] * e1 + step[1] * e2
                else:
                    pred = np.append(node, 1.0) @ A
                dist = np.linalg.norm(c - pred, axis=1)
                j = int(np.argmin(dist))
                if dist[j] < tol and j not in lat and not any(np.array_equal(node, v) for v in lat.values()):
                    lat[j] = node
                    nxt.append(j)
        frontier = nxt
    return lat


def identify_grid(detections, rows: int, cols: int, *, tol: float = 0.3) -> GridIdentification:
    """Assign each blob its (row, col) on a plate of rows x cols holes.

    Parameters
    ----------
    detections : Detections, sequence of Blob, or (N, 2) centres (u, v)
    rows, cols : int
        Holes along a column (y of the plate) and along a row (x).
    tol : float
        A blob is matched to a predicted node within ``tol`` times the median
        nearest-neighbour spacing.

    Returns
    -------
    GridIdentification

    Raises
    ------
    InsufficientDataError
        Fewer than 4 blobs, or collinear ones, on a plate that has two axes.
    FeatureNotFoundError
        The blobs span more rows or columns than the plate has.
    """
    rows, cols = int(rows), int(cols)
    if rows < 1 or cols < 1:
        raise InvalidInputError(f"rows and cols must be >= 1, got {rows} x {cols}")
    c = _centres(detections)
    n = len(c)
    if n == 1 and rows * cols == 1:
        return GridIdentification(np.zeros((1, 2), int), np.eye(3), (), False)
    if rows == 1 or cols == 1:
        return _identify_line(c, rows, cols)
    if n < 4:
        raise InsufficientDataError(f"grid identification needs at least 4 blobs, got {n}")
    seed, e1, e2, spacing = _seed_basis(c)
    lat = _grow(c, seed, e1, e2, tol * spacing)
    idx = np.array(list(lat))
    L = np.array([lat[j] for j in idx], dtype=np.float64)
    if len(idx) < 4:
        raise InsufficientDataError(f"only {len(idx)} blobs form a lattice; need 4 for a homography")
    H, _ = cv2.findHomography(L, c[idx], 0)
    # Re-assign every blob to its nearest predicted node (bridges gaps).
    span = [(int(L[:, k].min()) - max(rows, cols), int(L[:, k].max()) + max(rows, cols)) for k in range(2)]
    gi, gj = np.meshgrid(np.arange(span[0][0], span[0][1] + 1), np.arange(span[1][0], span[1][1] + 1), indexing="ij")
    nodes = np.column_stack([gi.ravel(), gj.ravel()]).astype(np.float64)
    pred = cv2.perspectiveTransform(nodes[None], H)[0]
    d = np.linalg.norm(c[:, None] - pred[None], axis=2)
    best = np.argmin(d, axis=1)
    ok = d[np.arange(n), best] < tol * spacing
    lat_all = nodes[best].astype(int)
    # Orient: the lattice axis closer to +u is the column index.
    Hl = H / H[2, 2]
    a1, a2 = Hl[:2, 0], Hl[:2, 1]
    col_axis = 0 if abs(a1[0]) / np.linalg.norm(a1) >= abs(a2[0]) / np.linalg.norm(a2) else 1
    colv, rowv = (a1, a2) if col_axis == 0 else (a2, a1)
    col_idx = lat_all[:, col_axis] * (1 if colv[0] >= 0 else -1)
    row_idx = lat_all[:, 1 - col_axis] * (1 if rowv[1] >= 0 else -1)
    ids = np.column_stack([row_idx, col_idx])
    ids[ok] -= ids[ok].min(axis=0)
    extent = ids[ok].max(axis=0) + 1
    if extent[0] > rows or extent[1] > cols:
        raise FeatureNotFoundError(f"blobs span {extent[0]} x {extent[1]} grid nodes, more than the plate's {rows} x {cols}")
    dup = _duplicates(ids, ok)
    unassigned = tuple((int(i), "not on the plate's grid") for i in np.flatnonzero(~ok)) + tuple(
        (int(i), "two blobs on one grid node") for i in dup
    )
    ok[list(dup)] = False
    ids[~ok] = -1
    # The homography in our (col, row) orientation.
    src = ids[ok][:, ::-1].astype(np.float64)
    Hf, _ = cv2.findHomography(src, c[ok], 0)
    return GridIdentification(ids, Hf, unassigned, bool(extent[0] < rows or extent[1] < cols))


def _duplicates(ids, ok) -> list[int]:
    seen, dup = {}, []
    for i in np.flatnonzero(ok):
        key = tuple(ids[i])
        if key in seen:
            dup += [i, seen[key]]
        seen[key] = i
    return sorted(set(dup))


def _identify_line(c, rows, cols) -> GridIdentification:
    """A single row (or column): order the blobs along their principal direction."""
    n = len(c)
    if n > rows * cols:
        raise FeatureNotFoundError(f"{n} blobs for a plate of {rows} x {cols} holes")
    if n == 1:
        return GridIdentification(np.zeros((1, 2), int), np.eye(3), (), rows * cols > 1)
    m = c - c.mean(0)
    direction = np.linalg.svd(m, full_matrices=False)[2][0]
    if abs(direction[0]) >= abs(direction[1]):
        direction *= np.sign(direction[0])
    else:
        direction *= np.sign(direction[1])
    t = m @ direction
    spacing = np.median(np.diff(np.sort(t)))
    k = np.rint((t - t.min()) / spacing).astype(int)
    ids = np.column_stack([k, np.zeros(n, int)]) if cols == 1 else np.column_stack([np.zeros(n, int), k])
    return GridIdentification(ids, np.full((3, 3), np.nan), (), bool(n < rows * cols))


__all__ = ["GridIdentification", "identify_grid"]
