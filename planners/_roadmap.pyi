"""Types of the C road-map search (``_roadmap.c``); :meth:`planners.roadmap.RoadMap._search` is its
reference."""

from collections.abc import Sequence

from _typeshed import ReadableBuffer

class Graph:
    def __init__(
        self,
        xs: Sequence[float],
        ys: Sequence[float],
        point_edge: Sequence[int],
        edge_cells: Sequence[Sequence[int]],
        cell_points: Sequence[Sequence[int]],
    ) -> None: ...
    @property
    def size(self) -> tuple[int, int, int]:
        """(points, edges, cells)."""
    def route(
        self,
        sx: float,
        sy: float,
        start_cells: Sequence[int],
        tx: float,
        ty: float,
        goal_points: Sequence[int],
        goal_costs: Sequence[float],
        /,
    ) -> tuple[float, list[int]]:
        """(cost, the road-map points of the best route from the last one back to the first)."""
    def entry(
        self,
        sx: float,
        sy: float,
        start_cells: Sequence[int],
        bound: float,
        within: ReadableBuffer | None,
        box: tuple[float, float, float, float] | None,
        todo: ReadableBuffer,
        entry_span: ReadableBuffer,
        entry_xy: ReadableBuffer,
        /,
    ) -> tuple[float, int, int, int]:
        """(cost, point, cell, variant) of the nearest entry cheaper than ``bound``."""
    def tree(self, sx: float, sy: float, start_cells: Sequence[int], /) -> tuple[list[float], list[int]]:
        """(costs, parents) of every road-map point."""
