import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from schemas.cuppe.v1 import geometry_pb2 as _geometry_pb2
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CupEvent(_message.Message):
    __slots__ = ("timestamp", "robot", "kind", "cup_id", "position", "tray")
    class Kind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        KIND_UNSPECIFIED: _ClassVar[CupEvent.Kind]
        DETECTED: _ClassVar[CupEvent.Kind]
        COLLECTED: _ClassVar[CupEvent.Kind]
        UNLOADED: _ClassVar[CupEvent.Kind]
        UNREACHABLE: _ClassVar[CupEvent.Kind]
    KIND_UNSPECIFIED: CupEvent.Kind
    DETECTED: CupEvent.Kind
    COLLECTED: CupEvent.Kind
    UNLOADED: CupEvent.Kind
    UNREACHABLE: CupEvent.Kind
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    CUP_ID_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    TRAY_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    robot: str
    kind: CupEvent.Kind
    cup_id: int
    position: _geometry_pb2.Point2
    tray: int
    def __init__(self, timestamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., robot: _Optional[str] = ..., kind: _Optional[_Union[CupEvent.Kind, str]] = ..., cup_id: _Optional[int] = ..., position: _Optional[_Union[_geometry_pb2.Point2, _Mapping]] = ..., tray: _Optional[int] = ...) -> None: ...

class MissionState(_message.Message):
    __slots__ = ("timestamp", "robot", "behaviour", "cell", "cells_done", "cells_total", "tray", "tray_capacity", "cups_collected", "cups_unloaded", "distance_m", "coverage_distance_m", "transit_distance_m", "detour_distance_m", "unload_distance_m", "sim_time_s")
    class Behaviour(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        BEHAVIOUR_UNSPECIFIED: _ClassVar[MissionState.Behaviour]
        SELECT_DESTINATION: _ClassVar[MissionState.Behaviour]
        GO_TO_DESTINATION: _ClassVar[MissionState.Behaviour]
        COVER_CELL: _ClassVar[MissionState.Behaviour]
        UNLOAD: _ClassVar[MissionState.Behaviour]
        DONE: _ClassVar[MissionState.Behaviour]
    BEHAVIOUR_UNSPECIFIED: MissionState.Behaviour
    SELECT_DESTINATION: MissionState.Behaviour
    GO_TO_DESTINATION: MissionState.Behaviour
    COVER_CELL: MissionState.Behaviour
    UNLOAD: MissionState.Behaviour
    DONE: MissionState.Behaviour
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    BEHAVIOUR_FIELD_NUMBER: _ClassVar[int]
    CELL_FIELD_NUMBER: _ClassVar[int]
    CELLS_DONE_FIELD_NUMBER: _ClassVar[int]
    CELLS_TOTAL_FIELD_NUMBER: _ClassVar[int]
    TRAY_FIELD_NUMBER: _ClassVar[int]
    TRAY_CAPACITY_FIELD_NUMBER: _ClassVar[int]
    CUPS_COLLECTED_FIELD_NUMBER: _ClassVar[int]
    CUPS_UNLOADED_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    COVERAGE_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    TRANSIT_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    DETOUR_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    UNLOAD_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    SIM_TIME_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    robot: str
    behaviour: MissionState.Behaviour
    cell: int
    cells_done: int
    cells_total: int
    tray: int
    tray_capacity: int
    cups_collected: int
    cups_unloaded: int
    distance_m: float
    coverage_distance_m: float
    transit_distance_m: float
    detour_distance_m: float
    unload_distance_m: float
    sim_time_s: float
    def __init__(self, timestamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., robot: _Optional[str] = ..., behaviour: _Optional[_Union[MissionState.Behaviour, str]] = ..., cell: _Optional[int] = ..., cells_done: _Optional[int] = ..., cells_total: _Optional[int] = ..., tray: _Optional[int] = ..., tray_capacity: _Optional[int] = ..., cups_collected: _Optional[int] = ..., cups_unloaded: _Optional[int] = ..., distance_m: _Optional[float] = ..., coverage_distance_m: _Optional[float] = ..., transit_distance_m: _Optional[float] = ..., detour_distance_m: _Optional[float] = ..., unload_distance_m: _Optional[float] = ..., sim_time_s: _Optional[float] = ...) -> None: ...

class MissionSummary(_message.Message):
    __slots__ = ("timestamp", "robot", "map", "task", "distance_m", "coverage_distance_m", "transit_distance_m", "detour_distance_m", "unload_distance_m", "cups_total", "cups_reachable", "cups_unreachable", "cups_collected", "cups_unloaded", "unload_trips", "sim_duration_s", "coverage_ratio", "cells_covered", "cells_total")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    MAP_FIELD_NUMBER: _ClassVar[int]
    TASK_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    COVERAGE_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    TRANSIT_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    DETOUR_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    UNLOAD_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    CUPS_TOTAL_FIELD_NUMBER: _ClassVar[int]
    CUPS_REACHABLE_FIELD_NUMBER: _ClassVar[int]
    CUPS_UNREACHABLE_FIELD_NUMBER: _ClassVar[int]
    CUPS_COLLECTED_FIELD_NUMBER: _ClassVar[int]
    CUPS_UNLOADED_FIELD_NUMBER: _ClassVar[int]
    UNLOAD_TRIPS_FIELD_NUMBER: _ClassVar[int]
    SIM_DURATION_S_FIELD_NUMBER: _ClassVar[int]
    COVERAGE_RATIO_FIELD_NUMBER: _ClassVar[int]
    CELLS_COVERED_FIELD_NUMBER: _ClassVar[int]
    CELLS_TOTAL_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    robot: str
    map: str
    task: str
    distance_m: float
    coverage_distance_m: float
    transit_distance_m: float
    detour_distance_m: float
    unload_distance_m: float
    cups_total: int
    cups_reachable: int
    cups_unreachable: int
    cups_collected: int
    cups_unloaded: int
    unload_trips: int
    sim_duration_s: float
    coverage_ratio: float
    cells_covered: int
    cells_total: int
    def __init__(self, timestamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., robot: _Optional[str] = ..., map: _Optional[str] = ..., task: _Optional[str] = ..., distance_m: _Optional[float] = ..., coverage_distance_m: _Optional[float] = ..., transit_distance_m: _Optional[float] = ..., detour_distance_m: _Optional[float] = ..., unload_distance_m: _Optional[float] = ..., cups_total: _Optional[int] = ..., cups_reachable: _Optional[int] = ..., cups_unreachable: _Optional[int] = ..., cups_collected: _Optional[int] = ..., cups_unloaded: _Optional[int] = ..., unload_trips: _Optional[int] = ..., sim_duration_s: _Optional[float] = ..., coverage_ratio: _Optional[float] = ..., cells_covered: _Optional[int] = ..., cells_total: _Optional[int] = ...) -> None: ...
