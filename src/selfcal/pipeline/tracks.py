"""Multi-view tracks from pairwise matches (union-find over ``(view, feature)`` nodes).

A track is a connected set of features linked by inlier matches. Tracks that contain two
different features of the same view are inconsistent (a wrong match somewhere along the
chain) and are dropped whole.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

__all__ = ["Tracks", "build_tracks"]


@dataclass(frozen=True)
class Tracks:
    """Observations of scene points across views.

    Attributes
    ----------
    points : (M, V, 2) pixel positions, NaN where the point is not seen.
    visible : (M, V) bool.
    features : (M, V) int index into each view's features, -1 where not seen.
    num_inconsistent : tracks dropped because they hit one view twice.
    """

    points: np.ndarray = field(repr=False)
    visible: np.ndarray = field(repr=False)
    features: np.ndarray = field(repr=False)
    num_inconsistent: int = 0

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def num_views(self) -> int:
        return int(self.points.shape[1])

    @property
    def lengths(self) -> np.ndarray:
        """(M,) number of views that see each track."""
        return self.visible.sum(axis=1)

    def select(self, mask: np.ndarray) -> Tracks:
        return Tracks(self.points[mask], self.visible[mask], self.features[mask],
                      self.num_inconsistent)

    def observations(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flat form: ``(view_index, point_index, xy)`` of every observation."""
        p, v = np.nonzero(self.visible)
        return v, p, self.points[p, v]

    def pair(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Positions in views ``i`` and ``j`` of the tracks seen in both."""
        both = self.visible[:, i] & self.visible[:, j]
        return self.points[both, i], self.points[both, j]


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = np.arange(n)

    def find(self, a: int) -> int:
        parent = self.parent
        root = a
        while parent[root] != root:
            root = parent[root]
        while parent[a] != root:
            parent[a], a = root, parent[a]
        return int(root)

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def build_tracks(feature_points: Sequence[np.ndarray],
                 pair_matches: Sequence[tuple[int, int, np.ndarray, np.ndarray]],
                 min_length: int = 2) -> Tracks:
    """Link pairwise inlier matches into tracks.

    Parameters
    ----------
    feature_points : sequence of (n_v, 2) arrays
        Feature positions of every view (full-resolution pixels).
    pair_matches : sequence of ``(i, j, index_i, index_j)``
        For each pair of views, the feature indices of its inlier matches.
    min_length : int
        Keep tracks seen in at least this many views.

    Returns
    -------
    Tracks
        Sorted by decreasing length, then by first feature.
    """
    V = len(feature_points)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in feature_points])]).astype(int)
    uf = _UnionFind(int(offsets[-1]))
    touched = np.zeros(int(offsets[-1]), dtype=bool)
    for i, j, ii, jj in pair_matches:
        if not (0 <= i < V and 0 <= j < V) or i == j:
            raise InputError(f"pair_matches: bad view pair ({i}, {j}) for {V} views")
        ii = np.asarray(ii, dtype=np.int64)
        jj = np.asarray(jj, dtype=np.int64)
        if ii.shape != jj.shape:
            raise InputError("pair_matches: index arrays of one pair differ in length")
        a = offsets[i] + ii
        b = offsets[j] + jj
        touched[a] = True
        touched[b] = True
        for u, w in zip(a.tolist(), b.tolist()):
            uf.union(u, w)
    nodes = np.flatnonzero(touched)
    if len(nodes) == 0:
        empty = np.zeros((0, V))
        return Tracks(np.zeros((0, V, 2)), empty.astype(bool), empty.astype(np.int64), 0)
    roots = np.array([uf.find(int(n)) for n in nodes])
    view_of = np.searchsorted(offsets, nodes, side="right") - 1
    uniq, track_of = np.unique(roots, return_inverse=True)
    M = len(uniq)
    features = np.full((M, V), -1, dtype=np.int64)
    count = np.zeros((M, V), dtype=np.int64)
    np.add.at(count, (track_of, view_of), 1)
    features[track_of, view_of] = nodes - offsets[view_of]
    inconsistent = np.any(count > 1, axis=1)
    visible = (count == 1) & ~inconsistent[:, None]
    features[~visible] = -1
    keep = ~inconsistent & (visible.sum(axis=1) >= min_length)
    features, visible = features[keep], visible[keep]
    points = np.full(features.shape + (2,), np.nan)
    for v in range(V):
        m = visible[:, v]
        points[m, v] = np.asarray(feature_points[v])[features[m, v]]
    order = np.lexsort((features.max(axis=1), -visible.sum(axis=1)))
    return Tracks(points[order], visible[order], features[order], int(inconsistent.sum()))
