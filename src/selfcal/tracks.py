"""Tracks: observations of scene points across views, the one type every stage shares.

A track is one scene point seen in several views. :class:`Tracks` holds its observations in
flat form, one entry per observation (COLMAP's layout): integer ``view`` and ``point`` ids,
the pixel ``xy``, and, when the tracks come from features, the ``feature`` index of the
observation in its view. The pipeline builds them once from pairwise inlier matches
(:func:`build_tracks`); the bundle adjustment reads them as they are. Users who bring their
own observations construct them with :meth:`Tracks.from_table` (rows ``(view, point, x, y)``)
or :meth:`Tracks.from_views` (one (N, 2) array per view and a visibility mask).

Point ids are always ``0 .. num_points - 1`` and view ids ``0 .. num_views - 1``; ids given
sparsely by a caller are compacted (``point_ids`` keeps the caller's ids), so memory follows
the number of observations, not the largest id.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import InputError
from .validation import MAX_PIXEL, as_float_array, require_finite

__all__ = ["Tracks", "as_tracks", "build_tracks"]


@dataclass(frozen=True)
class Tracks:
    """Observations of ``num_points`` scene points in ``num_views`` views.

    Attributes
    ----------
    view, point : (M,) int64
        View and point id of each observation, sorted by point, then view; each
        ``(view, point)`` at most once.
    xy : (M, 2) float64
        Pixel position of each observation.
    num_views, num_points : int
    feature : (M,) int64
        Index of the observation among its view's features (-1 when not from features).
    order : (M,) int64
        Row of the caller's input that each observation came from (``arange`` when built
        here), so that per-observation results map back to the input.
    point_ids : (num_points,) int64
        The caller's id of each point (``arange`` unless ids were sparse).
    num_inconsistent : int
        Tracks dropped by :func:`build_tracks` because they hit one view twice.
    """

    view: np.ndarray = field(repr=False)
    point: np.ndarray = field(repr=False)
    xy: np.ndarray = field(repr=False)
    num_views: int
    num_points: int
    feature: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    order: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    point_ids: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    num_inconsistent: int = 0

    def __post_init__(self) -> None:
        m = len(self.view)
        if self.feature is None:
            object.__setattr__(self, "feature", np.full(m, -1, dtype=np.int64))
        if self.order is None:
            object.__setattr__(self, "order", np.arange(m, dtype=np.int64))
        if self.point_ids is None:
            object.__setattr__(self, "point_ids", np.arange(self.num_points, dtype=np.int64))

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_arrays(cls, view: np.ndarray, point: np.ndarray, xy: np.ndarray, *,
                    feature: np.ndarray | None = None, num_views: int | None = None,
                    num_inconsistent: int = 0) -> Tracks:
        """Tracks from flat observation arrays (validated, point ids compacted, sorted).

        Raises
        ------
        InputError
            Mismatched lengths, negative ids, a ``(view, point)`` observed twice, fewer than
            two views, or views without observations in ``0 .. num_views - 1``.
        """
        view = np.asarray(view, dtype=np.int64).reshape(-1)
        point = np.asarray(point, dtype=np.int64).reshape(-1)
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if not (len(view) == len(point) == len(xy)):
            raise InputError(f"observations: expected equal numbers of views, points and "
                             f"pixels, got {len(view)}, {len(point)}, {len(xy)}")
        if len(view) == 0:
            raise InputError("observations: expected at least one observation, got none")
        if not np.all(np.isfinite(xy)) or np.abs(xy).max() > MAX_PIXEL:
            raise InputError(f"observations: expected finite pixel coordinates below "
                             f"{MAX_PIXEL:g} in magnitude, got {np.abs(xy).max():.3g}")
        if view.min() < 0 or point.min() < 0:
            raise InputError("observations: expected non-negative view and point ids")
        ids, point_c = np.unique(point, return_inverse=True)
        V = int(view.max()) + 1 if num_views is None else int(num_views)
        if view.max() >= V:
            raise InputError(f"observations: view id {int(view.max())} for {V} views")
        key = point_c * V + view
        if len(np.unique(key)) != len(key):
            raise InputError("observations: expected each (view, point) pair at most once, "
                             "got duplicates")
        seen = np.bincount(view, minlength=V)
        if V < 2 or np.any(seen == 0):
            raise InputError(f"observations: expected observations in at least two views "
                             f"numbered 0..V-1 without gaps, got views "
                             f"{np.unique(view).tolist()[:10]}")
        order = np.lexsort((view, point_c))
        feat = (np.full(len(view), -1, dtype=np.int64) if feature is None
                else np.asarray(feature, dtype=np.int64).reshape(-1))
        return cls(view[order], point_c[order], xy[order], V, len(ids), feat[order], order,
                   ids.astype(np.int64), num_inconsistent)

    @classmethod
    def from_table(cls, table: Any) -> Tracks:
        """Tracks from an (M, 4) table of rows ``(view, point, x, y)`` (integer ids)."""
        arr = require_finite(as_float_array(table, "observations"), "observations")
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise InputError(f"observations: expected an (M, 4) table of (view, point, x, y) "
                             f"rows, got shape {arr.shape}")
        if len(arr) == 0:
            raise InputError("observations: expected at least one row, got an empty table")
        cols = []
        for k, name in ((0, "view"), (1, "point")):
            c = arr[:, k]
            # ids are read as floats with the coordinates: exact up to 2**53
            bad = (c != np.round(c)) | (c < 0) | (c >= 2.0 ** 53)
            if np.any(bad):
                raise InputError(f"observations: expected non-negative integer {name} ids "
                                 f"below 2**53 in the {name} column, got values such as "
                                 f"{c[bad][:3]}")
            cols.append(c.astype(np.int64))
        return cls.from_arrays(cols[0], cols[1], arr[:, 2:4])

    @classmethod
    def from_views(cls, views: Sequence[Any], visibility: Any = None) -> Tracks:
        """Tracks from per-view (N, 2) arrays (point ``j`` at row ``j`` of every view) and an
        optional (V, N) bool ``visibility`` (all observed when omitted; coordinates of
        unobserved entries are ignored but must be finite)."""
        arrays = [as_float_array(a, f"observations[{i}]") for i, a in enumerate(views)]
        if len(arrays) < 2:
            raise InputError(f"observations: expected an (M, 4) tracks table or at least two "
                             f"(N, 2) per-view arrays, got {len(arrays)} array(s)")
        n = arrays[0].shape[0] if arrays[0].ndim == 2 else -1
        for i, a in enumerate(arrays):
            if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] != n:
                raise InputError(f"observations[{i}]: expected an array of shape ({n}, 2) like "
                                 f"view 0, got shape {a.shape}")
            require_finite(a, f"observations[{i}]")
        V = len(arrays)
        if visibility is None:
            vis = np.ones((V, n), dtype=bool)
        else:
            vis = np.asarray(visibility)
            if vis.shape != (V, n) or vis.dtype != bool:
                raise InputError(f"visibility: expected a ({V}, {n}) bool array, got shape "
                                 f"{vis.shape} and dtype {vis.dtype}")
        if not vis.any():
            raise InputError("visibility: expected at least one observed entry, got none")
        view, point = np.nonzero(vis)
        return cls.from_arrays(view, point, np.stack(arrays)[view, point], num_views=V)

    # ----------------------------------------------------------------------- queries
    def __len__(self) -> int:
        """Number of tracks (scene points)."""
        return self.num_points

    @property
    def num_observations(self) -> int:
        return len(self.view)

    @property
    def lengths(self) -> np.ndarray:
        """(num_points,) number of views that see each point."""
        return np.bincount(self.point, minlength=self.num_points)

    def views_seen(self) -> np.ndarray:
        """(num_views,) bool: the views with at least one observation."""
        return np.bincount(self.view, minlength=self.num_views) > 0

    def pair(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points seen in both views ``a`` and ``b``: ``(point ids, x_a, x_b)``."""
        ia = np.full(self.num_points, -1)
        ib = np.full(self.num_points, -1)
        ma = self.view == a
        mb = self.view == b
        ia[self.point[ma]] = np.nonzero(ma)[0]
        ib[self.point[mb]] = np.nonzero(mb)[0]
        ids = np.nonzero((ia >= 0) & (ib >= 0))[0]
        return ids, self.xy[ia[ids]], self.xy[ib[ids]]

    def select_points(self, keep: np.ndarray) -> Tracks:
        """The tracks of the points where ``keep`` (bool, (num_points,)) holds, renumbered in
        order; view ids are kept (a view may be left without observations:
        :meth:`compact_views` drops those)."""
        keep = np.asarray(keep, dtype=bool)
        new_id = np.cumsum(keep) - 1
        m = keep[self.point]
        return Tracks(self.view[m], new_id[self.point[m]], self.xy[m], self.num_views,
                      int(keep.sum()), self.feature[m], self.order[m], self.point_ids[keep],
                      self.num_inconsistent)

    def without_view(self, v: int) -> Tracks:
        """These tracks without the observations of view ``v`` (its id is kept, empty)."""
        return self.select_views(np.arange(self.num_views) != v)

    def select_observations(self, keep: np.ndarray) -> Tracks:
        """These tracks with only the observations where ``keep`` (bool, (M,)) holds; view
        and point ids are kept."""
        m = np.asarray(keep, dtype=bool)
        return Tracks(self.view[m], self.point[m], self.xy[m], self.num_views, self.num_points,
                      self.feature[m], self.order[m], self.point_ids, self.num_inconsistent)

    def select_views(self, keep: np.ndarray) -> Tracks:
        """These tracks with only the observations of the views where ``keep`` (bool,
        (num_views,)) holds; view and point ids are kept (:meth:`compact_views` drops the
        empty views)."""
        return self.select_observations(np.asarray(keep, dtype=bool)[self.view])

    def compact_views(self) -> tuple[Tracks, np.ndarray]:
        """These tracks with the views that have no observation removed, and the original id
        of each remaining view."""
        seen = self.views_seen()
        kept = np.flatnonzero(seen)
        new_view = np.cumsum(seen) - 1
        return (Tracks(new_view[self.view], self.point, self.xy, len(kept), self.num_points,
                       self.feature, self.order, self.point_ids, self.num_inconsistent), kept)

    def as_table(self) -> np.ndarray:
        """(M, 4) rows ``(view, point, x, y)`` with the compacted ids."""
        return np.column_stack([self.view, self.point, self.xy]).astype(np.float64)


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
                 pair_matches: Sequence[tuple[int, int, np.ndarray, np.ndarray]], *,
                 min_length: int = 2) -> Tracks:
    """Link pairwise inlier matches into tracks (union-find over ``(view, feature)`` nodes).

    A track is a connected set of features linked by inlier matches. A track holding two
    different features of one view is inconsistent (a wrong match somewhere along the chain)
    and is dropped whole (counted in ``num_inconsistent``).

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
        Point ids ordered by decreasing track length (longest first), then by feature; every
        view of ``feature_points`` keeps its id even without observations.
    """
    V = len(feature_points)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in feature_points])]).astype(int)
    uf = _UnionFind(int(offsets[-1]))
    touched = np.zeros(int(offsets[-1]), dtype=bool)
    for i, j, ii, jj in pair_matches:
        if not (0 <= i < V and 0 <= j < V) or i == j:
            raise InputError(f"pair_matches: bad view pair ({i}, {j}) for {V} views")
        try:
            ii = np.asarray(ii, dtype=np.int64)
            jj = np.asarray(jj, dtype=np.int64)
        except (TypeError, ValueError):
            raise InputError("pair_matches: expected integer feature indices") from None
        if ii.shape != jj.shape or ii.ndim != 1:
            raise InputError("pair_matches: expected two 1-D index arrays of one length per "
                             f"pair, got shapes {ii.shape} and {jj.shape}")
        for idx, v in ((ii, i), (jj, j)):
            if idx.size and (idx.min() < 0 or idx.max() >= len(feature_points[v])):
                raise InputError(f"pair_matches: feature index out of range for view {v} "
                                 f"({len(feature_points[v])} features)")
        a = offsets[i] + ii
        b = offsets[j] + jj
        touched[a] = True
        touched[b] = True
        for u, w in zip(a.tolist(), b.tolist()):
            uf.union(u, w)
    nodes = np.flatnonzero(touched)
    empty = np.zeros(0, dtype=np.int64)
    if len(nodes) == 0:
        return Tracks(empty, empty, np.zeros((0, 2)), V, 0)
    roots = np.array([uf.find(int(n)) for n in nodes])
    view_of = np.searchsorted(offsets, nodes, side="right") - 1
    _, track_of = np.unique(roots, return_inverse=True)
    M = int(track_of.max()) + 1
    count = np.zeros((M, V), dtype=np.int64)
    np.add.at(count, (track_of, view_of), 1)
    inconsistent = np.any(count > 1, axis=1)
    length = (count > 0).sum(axis=1)
    keep_track = ~inconsistent & (length >= min_length)
    local = nodes - offsets[view_of]
    max_feature = np.full(M, -1, dtype=np.int64)
    np.maximum.at(max_feature, track_of, local)
    # longest tracks first, then by their largest feature index (deterministic)
    rank_order = np.lexsort((max_feature, -length))
    rank_order = rank_order[keep_track[rank_order]]
    new_id = np.full(M, -1, dtype=np.int64)
    new_id[rank_order] = np.arange(len(rank_order))
    obs = new_id[track_of] >= 0
    if not obs.any():
        return Tracks(empty, empty, np.zeros((0, 2)), V, 0,
                      num_inconsistent=int(inconsistent.sum()))
    view = view_of[obs]
    point = new_id[track_of[obs]]
    feature = local[obs]
    xy = np.empty((len(view), 2))
    for v in range(V):
        m = view == v
        if m.any():
            xy[m] = np.asarray(feature_points[v], dtype=np.float64)[feature[m]]
    order = np.lexsort((view, point))
    return Tracks(view[order], point[order], xy[order], V, len(rank_order), feature[order],
                  np.arange(len(view), dtype=np.int64), None, int(inconsistent.sum()))


def as_tracks(observations: Any, visibility: Any = None) -> Tracks:
    """:class:`Tracks` as given, from an (M, 4) table of ``(view, point, x, y)`` rows
    (:meth:`Tracks.from_table`), or from a sequence of (N, 2) per-view arrays with an optional
    (V, N) ``visibility`` (:meth:`Tracks.from_views`).

    Raises
    ------
    InputError
        Anything else, ``visibility`` with Tracks or a table, malformed values.
    """
    if isinstance(observations, Tracks):
        if visibility is not None:
            raise InputError("visibility: expected None with Tracks (they carry their own)")
        return observations
    if isinstance(observations, np.ndarray) and observations.ndim == 2 and (
            observations.shape[1] == 4) and visibility is None:
        return Tracks.from_table(observations)
    if isinstance(observations, (Sequence, np.ndarray)) and not isinstance(
            observations, (str, bytes)):
        return Tracks.from_views(list(observations), visibility)
    raise InputError("observations: expected Tracks, an (M, 4) array of (view, point, x, y) "
                     f"rows or a sequence of (N, 2) arrays, got {type(observations).__name__}")
