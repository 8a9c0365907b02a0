"""Cup scanner: the cups inside the swath that a disc sweeps from ``a`` to ``b``.

The swath of a disc of radius ``r`` moved along a segment is the capsule: every point within ``r``
of the segment. The seed approximated it by a bounding box and helper lines and scanned the image
row by row; here cups are points in an STR-tree and each query is one exact ``dwithin`` test in
GEOS, for one segment or a whole batch at once. Points exactly at distance ``r`` are inside.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import Point

from planners.cells import Decomposition
from planners.cspace import ConfigSpace
from planners.errors import ParameterError

__all__ = ["CupIndex", "distance_to_segments", "cup_access"]

XY = tuple[float, float]


def _radius(radius_m: float) -> float:
    if (
        isinstance(radius_m, bool)
        or not isinstance(radius_m, (int, float))
        or not math.isfinite(radius_m)
        or radius_m < 0
    ):
        raise ParameterError("radius_m", radius_m, "a number of metres >= 0")
    return float(radius_m)


def distance_to_segments(points: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Distance (N, M) from each point to each segment ``a[j] -> b[j]``, in plain numpy.

    >>> distance_to_segments([[1, 1]], [[0, 0]], [[2, 0]]).tolist()
    [[1.0]]
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 1, 2)
    a = np.asarray(a, dtype=np.float64).reshape(1, -1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(1, -1, 2)
    ab = b - a
    den = (ab * ab).sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(den > 0, ((p - a) * ab).sum(axis=2) / den, 0.0)
    t = np.clip(t, 0.0, 1.0)
    near = a + ab * t[..., None]
    dist: npt.NDArray[np.float64] = np.hypot(*(p - near).transpose(2, 0, 1))
    return dist


class CupIndex:
    """A spatial index over cup positions (world metres).

    >>> idx = CupIndex([(1.0, 0.5), (3.0, 3.0), (2.0, -0.4)])
    >>> idx.in_swath((0.0, 0.0), (2.0, 0.0), 0.5).tolist()
    [0, 2]
    """

    def __init__(self, cups_m: npt.ArrayLike) -> None:
        self.cups_m = np.asarray(cups_m, dtype=np.float64).reshape(-1, 2)
        self._tree = STRtree(np.asarray(shapely.points(self.cups_m), dtype=np.object_)) if len(self.cups_m) else None

    def __len__(self) -> int:
        return len(self.cups_m)

    def in_swath(self, a: XY | Sequence[float], b: XY | Sequence[float], radius_m: float) -> npt.NDArray[np.int64]:
        """Indices (ascending) of the cups within ``radius_m`` of the segment ``a -> b``."""
        _, ci = self.in_swaths(np.array([[a, b]], dtype=np.float64), radius_m)
        return ci

    def in_swaths(
        self, segments: npt.ArrayLike, radius_m: float
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """All ``(segment index, cup index)`` pairs of a batch of segments (M, 2, 2), sorted.

        One call into GEOS for the whole batch: the way to scan every segment of a path.
        """
        r = _radius(radius_m)
        segs = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
        if self._tree is None or len(segs) == 0:
            return np.empty(0, np.int64), np.empty(0, np.int64)
        degenerate = np.all(np.abs(segs[:, 0] - segs[:, 1]) < 1e-12, axis=1)  # a point: GEOS misjudges tiny lines
        geoms = np.empty(len(segs), dtype=object)
        if (~degenerate).any():
            geoms[~degenerate] = shapely.linestrings(segs[~degenerate])
        if degenerate.any():
            geoms[degenerate] = shapely.points(segs[degenerate, 0])
        si, ci = self._tree.query(geoms, predicate="dwithin", distance=r)
        order = np.lexsort((ci, si))
        return si[order].astype(np.int64), ci[order].astype(np.int64)

    def along_path(self, points: npt.ArrayLike, radius_m: float) -> npt.NDArray[np.int64]:
        """Indices of every cup within ``radius_m`` of a polyline, each once, ascending."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(p) == 1:
            return self.in_swath(tuple(p[0]), tuple(p[0]), radius_m)
        _, ci = self.in_swaths(np.stack([p[:-1], p[1:]], axis=1), radius_m)
        return np.unique(ci)


def cup_access(
    cspace: ConfigSpace, pickup_m: float, cells: Decomposition | None = None
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """Which cups the robot can pick up, and from where.

    A cup is pickable when a point of the reachable space within ``pickup_m`` sees it (no wall
    pixel on the line between them); that point is its approach point ((nan, nan) for the others).
    ``cells``: the decomposition of the reachable space, whose search tree finds the nearest point
    of it without measuring against every vertex of the building's outline.
    """
    grid = cspace.grid
    cups = grid.cups_m
    ok = np.zeros(len(cups), bool)
    approach = np.full((len(cups), 2), np.nan)
    if len(cups) == 0:
        return ok, approach
    poly = cspace.polygon
    shapely.prepare(poly)
    pts = np.asarray(shapely.points(cups), dtype=np.object_)
    if cells is not None and cells.cells:
        tree = cells.tree
        hit, cell = tree.query_nearest(pts, max_distance=pickup_m + 1e-9, all_matches=False)
        near = np.zeros(len(cups), bool)
        near[hit] = True
        idx = hit
        lines = shapely.shortest_line(tree.geometries[cell], pts[idx])
    else:
        near = shapely.distance(poly, pts) <= pickup_m + 1e-9
        idx = np.nonzero(near)[0]
        lines = shapely.shortest_line(poly, pts[idx])
    if len(idx) == 0:
        return ok, approach
    nearest = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0, :]
    seen = grid.line_of_sight(nearest, cups[idx])
    ok[idx] = seen
    approach[idx[seen]] = nearest[seen]
    for i in np.nonzero(near & ~ok)[0]:
        # The nearest point may be behind a corner: try the corners of the reachable disc.
        region = poly.intersection(Point(cups[i]).buffer(pickup_m, 32))
        cand = shapely.get_coordinates(region)
        if len(cand) == 0:
            continue
        cand = np.concatenate([cand, shapely.get_coordinates(region.representative_point())])
        d = np.hypot(*(cand - cups[i]).T)
        cand = cand[d <= pickup_m + 1e-9]
        vis = grid.line_of_sight(cand, cups[i][None, :]) if len(cand) else np.zeros(0, bool)
        if vis.any():
            ok[i] = True
            approach[i] = cand[int(np.argmax(vis))]
    return ok, approach
