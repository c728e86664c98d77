"""The block structure of the bundle's Jacobian, and its normal matrix.

Every residual of the bundle (``bundle.py``) depends on the camera's
parameters (the columns every row shares) and on the pose of its own view's
pose group (six columns of its own). ``JᵀJ`` and ``Jᵀr`` are therefore sums
of small blocks: the shared block over all rows, each group's own block and
its coupling to the shared columns over that group's rows. Computed so, they
cost O(M (n_shared + 6)^2) instead of O(M n^2) for n = n_shared + 6 G, and
each BLAS call is small: one product of a 54,000 x 66 Jacobian took 0.02 s
on one core but 0.5-2.7 s with OpenBLAS's threads on a loaded 2-core
machine, its blocks 1 ms either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BlockStructure:
    """``n`` columns; ``shared`` (the columns every row depends on); per
    group, its ``rows`` and its own ``cols`` (disjoint from ``shared`` and
    from the other groups'). Rows depend on nothing else."""

    n: int
    shared: np.ndarray
    rows: tuple[np.ndarray, ...]
    cols: tuple[np.ndarray, ...]

    @classmethod
    def of_bundle(cls, n_shared: int, row_group: np.ndarray, n_groups: int, per_group: int = 6) -> "BlockStructure":
        """The bundle's structure: ``n_shared`` camera columns first, then
        ``per_group`` columns per group; ``row_group`` (M,) the group of each row."""
        rows = tuple(np.flatnonzero(row_group == g) for g in range(n_groups))
        cols = tuple(n_shared + per_group * g + np.arange(per_group) for g in range(n_groups))
        return cls(n_shared + per_group * n_groups, np.arange(n_shared), rows, cols)

    def restrict(self, keep: np.ndarray) -> "BlockStructure":
        """The structure of ``J[:, keep]`` (``keep`` a boolean mask of columns)."""
        keep = np.asarray(keep, bool)
        new = np.cumsum(keep) - 1

        def kept(c: np.ndarray) -> np.ndarray:
            return new[c[keep[c]]]

        return BlockStructure(int(keep.sum()), kept(self.shared), self.rows, tuple(kept(c) for c in self.cols))

    def gram(self, J: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        """``Jᵀ diag(weights) J`` (n, n) from the blocks."""
        J = np.asarray(J)
        H = np.zeros((self.n, self.n))
        Js = J[:, self.shared]
        Jw = Js if weights is None else Js * weights[:, None]
        H[np.ix_(self.shared, self.shared)] = Js.T @ Jw
        for rows, cols in zip(self.rows, self.cols):
            if len(rows) == 0 or len(cols) == 0:
                continue
            Jg = J[np.ix_(rows, cols)]
            Jgw = Jg if weights is None else Jg * weights[rows, None]
            H[np.ix_(cols, cols)] += Jg.T @ Jgw
            C = Jw[rows].T @ Jg
            H[np.ix_(self.shared, cols)] += C
            H[np.ix_(cols, self.shared)] += C.T
        return H

    def gradient(self, J: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``Jᵀ r`` (n,) from the blocks."""
        J = np.asarray(J)
        g = np.zeros(self.n)
        g[self.shared] = J[:, self.shared].T @ r
        for rows, cols in zip(self.rows, self.cols):
            if len(rows) and len(cols):
                g[cols] += J[np.ix_(rows, cols)].T @ r[rows]
        return g


def normal_equations(J: np.ndarray, r: np.ndarray, structure: BlockStructure | None) -> tuple[np.ndarray, np.ndarray]:
    """``(JᵀJ, Jᵀr)``, from the blocks where the structure is known."""
    if structure is None:
        return J.T @ J, J.T @ r
    return structure.gram(J), structure.gradient(J, r)


__all__ = ["BlockStructure", "normal_equations"]
