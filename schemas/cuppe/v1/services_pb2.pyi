from schemas.cuppe.v1 import geometry_pb2 as _geometry_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RouteRequest(_message.Message):
    __slots__ = ("start", "goal")
    START_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    start: _geometry_pb2.Point2
    goal: _geometry_pb2.Point2
    def __init__(self, start: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., goal: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ...) -> None: ...

class Route(_message.Message):
    __slots__ = ("ok", "error", "points", "length_m", "cells")
    OK_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    CELLS_FIELD_NUMBER: _ClassVar[int]
    ok: bool
    error: str
    points: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    length_m: float
    cells: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, ok: _Optional[bool] = ..., error: _Optional[str] = ..., points: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ..., length_m: _Optional[float] = ..., cells: _Optional[_Iterable[int]] = ...) -> None: ...

class ScanRequest(_message.Message):
    __slots__ = ("start", "end", "radius_m", "line_of_sight", "path", "paths")
    START_FIELD_NUMBER: _ClassVar[int]
    END_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    LINE_OF_SIGHT_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    PATHS_FIELD_NUMBER: _ClassVar[int]
    start: _geometry_pb2.Point2
    end: _geometry_pb2.Point2
    radius_m: float
    line_of_sight: bool
    path: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    paths: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Polyline]
    def __init__(self, start: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., end: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., radius_m: _Optional[float] = ..., line_of_sight: _Optional[bool] = ..., path: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ..., paths: _Optional[_Iterable[_Union[_geometry_pb2.Polyline, _Mapping]]] = ...) -> None: ...

class SeenCup(_message.Message):
    __slots__ = ("id", "position", "distance_m", "along", "visible")
    ID_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    ALONG_FIELD_NUMBER: _ClassVar[int]
    VISIBLE_FIELD_NUMBER: _ClassVar[int]
    id: int
    position: _geometry_pb2.Point2
    distance_m: float
    along: float
    visible: bool
    def __init__(self, id: _Optional[int] = ..., position: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., distance_m: _Optional[float] = ..., along: _Optional[float] = ..., visible: _Optional[bool] = ...) -> None: ...

class SegmentCups(_message.Message):
    __slots__ = ("cups",)
    CUPS_FIELD_NUMBER: _ClassVar[int]
    cups: _containers.RepeatedCompositeFieldContainer[SeenCup]
    def __init__(self, cups: _Optional[_Iterable[_Union[SeenCup, _Mapping]]] = ...) -> None: ...

class ScanReply(_message.Message):
    __slots__ = ("cups", "segments")
    CUPS_FIELD_NUMBER: _ClassVar[int]
    SEGMENTS_FIELD_NUMBER: _ClassVar[int]
    cups: _containers.RepeatedCompositeFieldContainer[SeenCup]
    segments: _containers.RepeatedCompositeFieldContainer[SegmentCups]
    def __init__(self, cups: _Optional[_Iterable[_Union[SeenCup, _Mapping]]] = ..., segments: _Optional[_Iterable[_Union[SegmentCups, _Mapping]]] = ...) -> None: ...

class PlanRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class Cell(_message.Message):
    __slots__ = ("id", "polygon")
    ID_FIELD_NUMBER: _ClassVar[int]
    POLYGON_FIELD_NUMBER: _ClassVar[int]
    id: int
    polygon: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    def __init__(self, id: _Optional[int] = ..., polygon: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ...) -> None: ...

class Edge(_message.Message):
    __slots__ = ("soft", "a", "b", "cells")
    SOFT_FIELD_NUMBER: _ClassVar[int]
    A_FIELD_NUMBER: _ClassVar[int]
    B_FIELD_NUMBER: _ClassVar[int]
    CELLS_FIELD_NUMBER: _ClassVar[int]
    soft: bool
    a: _geometry_pb2.Point2
    b: _geometry_pb2.Point2
    cells: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, soft: _Optional[bool] = ..., a: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., b: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., cells: _Optional[_Iterable[int]] = ...) -> None: ...

class CoveragePath(_message.Message):
    __slots__ = ("cell", "points")
    CELL_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    cell: int
    points: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    def __init__(self, cell: _Optional[int] = ..., points: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ...) -> None: ...

class Plan(_message.Message):
    __slots__ = ("map", "robot_radius_m", "spacing_m", "task", "cells", "edges", "visit_order", "coverage", "stations", "start", "cups", "cups_reachable", "transit_m", "transit_dfs_m", "cup_approach", "cup_cell", "map_path", "transits", "map_sha256", "plan_options_json")
    MAP_FIELD_NUMBER: _ClassVar[int]
    ROBOT_RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    SPACING_M_FIELD_NUMBER: _ClassVar[int]
    TASK_FIELD_NUMBER: _ClassVar[int]
    CELLS_FIELD_NUMBER: _ClassVar[int]
    EDGES_FIELD_NUMBER: _ClassVar[int]
    VISIT_ORDER_FIELD_NUMBER: _ClassVar[int]
    COVERAGE_FIELD_NUMBER: _ClassVar[int]
    STATIONS_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    CUPS_FIELD_NUMBER: _ClassVar[int]
    CUPS_REACHABLE_FIELD_NUMBER: _ClassVar[int]
    TRANSIT_M_FIELD_NUMBER: _ClassVar[int]
    TRANSIT_DFS_M_FIELD_NUMBER: _ClassVar[int]
    CUP_APPROACH_FIELD_NUMBER: _ClassVar[int]
    CUP_CELL_FIELD_NUMBER: _ClassVar[int]
    MAP_PATH_FIELD_NUMBER: _ClassVar[int]
    TRANSITS_FIELD_NUMBER: _ClassVar[int]
    MAP_SHA256_FIELD_NUMBER: _ClassVar[int]
    PLAN_OPTIONS_JSON_FIELD_NUMBER: _ClassVar[int]
    map: str
    robot_radius_m: float
    spacing_m: float
    task: str
    cells: _containers.RepeatedCompositeFieldContainer[Cell]
    edges: _containers.RepeatedCompositeFieldContainer[Edge]
    visit_order: _containers.RepeatedScalarFieldContainer[int]
    coverage: _containers.RepeatedCompositeFieldContainer[CoveragePath]
    stations: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    start: _geometry_pb2.Point2
    cups: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    cups_reachable: _containers.RepeatedScalarFieldContainer[bool]
    transit_m: float
    transit_dfs_m: float
    cup_approach: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Point2]
    cup_cell: _containers.RepeatedScalarFieldContainer[int]
    map_path: str
    transits: _containers.RepeatedCompositeFieldContainer[_geometry_pb2.Polyline]
    map_sha256: str
    plan_options_json: str
    def __init__(self, map: _Optional[str] = ..., robot_radius_m: _Optional[float] = ..., spacing_m: _Optional[float] = ..., task: _Optional[str] = ..., cells: _Optional[_Iterable[_Union[Cell, _Mapping]]] = ..., edges: _Optional[_Iterable[_Union[Edge, _Mapping]]] = ..., visit_order: _Optional[_Iterable[int]] = ..., coverage: _Optional[_Iterable[_Union[CoveragePath, _Mapping]]] = ..., stations: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ..., start: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., cups: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ..., cups_reachable: _Optional[_Iterable[bool]] = ..., transit_m: _Optional[float] = ..., transit_dfs_m: _Optional[float] = ..., cup_approach: _Optional[_Iterable[_Union[_geometry_pb2.Point2, _Mapping]]] = ..., cup_cell: _Optional[_Iterable[int]] = ..., map_path: _Optional[str] = ..., transits: _Optional[_Iterable[_Union[_geometry_pb2.Polyline, _Mapping]]] = ..., map_sha256: _Optional[str] = ..., plan_options_json: _Optional[str] = ...) -> None: ...

class MapFile(_message.Message):
    __slots__ = ("name", "data")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    name: str
    data: bytes
    def __init__(self, name: _Optional[str] = ..., data: _Optional[bytes] = ...) -> None: ...

class MapFiles(_message.Message):
    __slots__ = ("map", "files", "description", "plan_options_json")
    MAP_FIELD_NUMBER: _ClassVar[int]
    FILES_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    PLAN_OPTIONS_JSON_FIELD_NUMBER: _ClassVar[int]
    map: str
    files: _containers.RepeatedCompositeFieldContainer[MapFile]
    description: str
    plan_options_json: str
    def __init__(self, map: _Optional[str] = ..., files: _Optional[_Iterable[_Union[MapFile, _Mapping]]] = ..., description: _Optional[str] = ..., plan_options_json: _Optional[str] = ...) -> None: ...
