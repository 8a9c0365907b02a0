"""Argument types and checks shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

from cuppe_runtime.errors import CuppeError, OutputExistsError, UsageError
from cuppe_runtime.keys import RESERVED, RobotNameError, check_robot

if TYPE_CHECKING:  # not at run time: no zenoh for --help
    from cuppe_runtime.bus import ZenohOptions
    from cuppe_runtime.plan_check import PlanExpectation
    from cuppe_runtime.workers import Ready
    from planners.mission import MissionOptions
    from planners.pipeline import PlanOptions

__all__ = [
    "positive_float",
    "nonneg_int",
    "point",
    "check_output",
    "map_path",
    "robot_name",
    "endpoint",
    "keyexpr",
    "default_endpoint",
]


_MAX_FLOAT = 1e12
_MAX_INT = 2**63 - 1


def _float(text: str, *, zero_ok: bool) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise argparse.ArgumentTypeError(f"{text!r} must be {'>= 0' if zero_ok else '> 0'}")
    if v > _MAX_FLOAT:  # no flag means anything near it; larger overflows nanoseconds
        raise argparse.ArgumentTypeError(f"{text!r} is too large (at most {_MAX_FLOAT:g})")
    return v


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    return _float(text, zero_ok=False)


def nonneg_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    return _float(text, zero_ok=True)


def angle(text: str) -> float:
    """An argparse type: a finite number of degrees, -360 to 360."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v) or abs(v) > 360:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number of degrees from -360 to 360")
    return v


def nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    if v > _MAX_INT:
        raise argparse.ArgumentTypeError(f"{text!r} is too large (at most 2**63 - 1)")
    return v


def point(text: str) -> tuple[float, float]:
    """An argparse type: ``X,Y`` in metres."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y (two numbers in metres, comma between)") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite point")
    return (x, y)


def robot_name(text: str) -> str:
    """An argparse type: a robot name, one chunk of a zenoh key and a Foxglove frame name, not
    one of the reserved ones (:func:`cuppe_runtime.keys.check_robot`)."""
    try:
        return check_robot(text)
    except RobotNameError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


# Zenoh's locators: <protocol>/<address>[?<metadata>][#<config>]; the IP protocols end in :port.
_ENDPOINT = re.compile(r"(?P<proto>[a-z][a-z0-9+-]*)/(?P<addr>[^?#]+)(\?[^#]*)?(#.*)?")
_IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")


def endpoint(text: str) -> str:
    """An argparse type: a zenoh endpoint such as ``tcp/127.0.0.1:7447`` (zenoh checks the rest)."""
    m = _ENDPOINT.fullmatch(text)
    if m is None:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a zenoh endpoint (<protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
        )
    if m["proto"] in _IP_PROTOCOLS:
        host, _, port = m["addr"].rpartition(":")
        if not host or not port.isdigit() or int(port) > 65535:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a zenoh endpoint: {m['proto']} needs <host>:<port>, port 0-65535"
            )
    return text


def keyexpr(text: str) -> str:
    """An argparse type: a zenoh key expression (zenoh's own check)."""
    from cuppe_runtime.bus import check_keyexpr
    from cuppe_runtime.errors import CuppeError

    try:
        return check_keyexpr(text)
    except CuppeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_output(path: str | None, force: bool) -> None:
    """Refuse to overwrite an existing file without ``--force`` (checked before any work is done)."""
    if path is None:
        return
    if os.path.isdir(path):
        raise CuppeError(f"{path}: is a directory, expected a file name")
    if os.path.exists(path) and not force:
        raise OutputExistsError(path)
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise CuppeError(f"{path}: the folder {parent} does not exist")


def map_path(text: str) -> str:
    """A map argument: a file, or the name of a bundled map (``institute``), resolved here so that
    the workers a mission starts get a path (:func:`planners.maps.resolve_map`)."""
    from planners.maps import resolve_map

    return resolve_map(text)


def add_zenoh_arguments(p: argparse.ArgumentParser, *, router: bool = False, connect_timeout_s: float = 10.0) -> None:
    """The zenoh flags of zenoh-python's examples, with the project's safe defaults."""
    from cuppe_runtime.bus_defaults import DEFAULT_CONNECT, DEFAULT_LISTEN  # not cuppe_runtime.bus: no zenoh for --help

    g = p.add_argument_group("zenoh")
    g.add_argument(
        "--mode",
        choices=("client", "peer", "router"),
        default="router" if router else "client",
        help="zenoh session mode",
    )
    g.add_argument(
        "--connect",
        action="append",
        type=endpoint,
        metavar="ENDPOINT",
        default=None,
        help=f"endpoint to connect to, repeatable (default: {'none' if router else DEFAULT_CONNECT})",
    )
    g.add_argument(
        "--listen",
        action="append",
        type=endpoint,
        metavar="ENDPOINT",
        default=None,
        help=f"endpoint to listen on, repeatable (default: {DEFAULT_LISTEN if router else 'none'}; "
        "loopback only unless asked)",
    )
    g.add_argument(
        "--zenoh-config", metavar="FILE", default=None, help="a zenoh JSON5 config file (TLS, access control, ...)"
    )
    g.add_argument(
        "--connect-timeout",
        type=positive_float,
        default=connect_timeout_s,
        metavar="S",
        help="give up when no router answers within this many seconds",
    )


def add_quiet_argument(p: argparse.ArgumentParser, what: str = "no ready line on stderr") -> None:
    p.add_argument("-q", "--quiet", action="store_true", help=what)


def print_ready(args: argparse.Namespace, options: ZenohOptions) -> Callable[[Ready], None]:
    """A worker's ``ready`` callback: its :class:`~cuppe_runtime.workers.Ready` line on stderr,
    with where it meets the bus (``options``: its session's), unless ``-q``."""

    def ready(r: Ready) -> None:
        if not args.quiet:
            print(r.line(options.where()), file=sys.stderr, flush=True)

    return ready


def default_endpoint() -> str:
    """The default endpoint (``$CUPPE_ZENOH_ENDPOINT``, else tcp/127.0.0.1:7447); a bad value of
    the variable is a :class:`UsageError` naming it."""
    from cuppe_runtime.bus_defaults import ENDPOINT_ENV
    from cuppe_runtime.bus_defaults import default_endpoint as current

    value = current()
    try:
        return endpoint(value)
    except argparse.ArgumentTypeError as exc:
        raise UsageError(ENDPOINT_ENV, value, str(exc)) from None


def zenoh_options(args: argparse.Namespace, *, router: bool = False) -> ZenohOptions:
    from cuppe_runtime.bus import ZenohOptions

    # Checked only when the flags leave the default to it: a bad variable does not stop a command
    # that names its endpoints.
    connect = tuple(args.connect) if args.connect else (() if router else (default_endpoint(),))
    listen = tuple(args.listen) if args.listen else ((default_endpoint(),) if router else ())
    return ZenohOptions(
        mode=args.mode,
        connect=connect,
        listen=listen,
        config_file=args.zenoh_config,
        connect_timeout_s=args.connect_timeout,
    )


TURN_COST_HELP = (
    "what one turn of a sweep path is worth in metres when each cell's sweep direction is chosen "
    "(>= 0; default %(default)s; 0: the shortest path, which zigzags across narrow corridors)"
)


OUTLINES = ("auto", "square", "octagon")
OUTLINE_HELP = (
    "the robot's space on an upright building: the square around its disc, the octagon (closer to the disc "
    "at obstacle corners: the nooks of a ragged scanned wall get swept, at the cost of more cells), "
    "or auto: the square, and the octagon too where the square's tour misses floor, the better plan kept"
)


FROM_PLANNER = "; default: the planner's; given, it must be the planner's (else exit 2)"


def add_plan_arguments(p: argparse.ArgumentParser, *, with_map: bool = True, from_planner: bool = False) -> None:
    """The plan's flags. ``from_planner`` (the stepper's): every default is None, the planner's;
    what is given is checked against the planner's plan (:func:`plan_expectation`)."""
    from planners.pipeline import TASKS

    if from_planner:
        p.add_argument(
            "--map",
            default=None,
            type=map_path,
            metavar="MAP",
            help="a .yaml or .pgm map, or a bundled map's name; default: the planner's; given, "
            "the planner's map must have the same files, by content (else exit 2)",
        )
        p.add_argument("--task", choices=TASKS, default=None, help="sweep the floor, or only hunt cups" + FROM_PLANNER)
        p.add_argument(
            "--robot-radius",
            type=positive_float,
            default=None,
            metavar="M",
            help="robot radius, metres (> 0)" + FROM_PLANNER,
        )
        p.add_argument(
            "--spacing",
            type=positive_float,
            default=None,
            metavar="M",
            help="sweep line spacing, metres (> 0)" + FROM_PLANNER,
        )
        p.add_argument(
            "--start", type=point, default=None, metavar="X,Y", help="start point, world metres" + FROM_PLANNER
        )
        p.add_argument(
            "--turn-cost",
            type=nonneg_float,
            default=None,
            metavar="M",
            help="what one turn of a sweep path is worth, metres (>= 0)" + FROM_PLANNER,
        )
        p.add_argument(
            "--outline", choices=OUTLINES, default=None, help="the robot's space on an upright building" + FROM_PLANNER
        )
        return
    if with_map:
        p.add_argument(
            "--map",
            default="institute",
            type=map_path,
            metavar="MAP",
            help="a .yaml or .pgm map, or a bundled map's name",
        )
    p.add_argument(
        "--task", choices=TASKS, default="sweep", help="sweep the floor, or only hunt cups (lines 2 x sight apart)"
    )
    p.add_argument("--robot-radius", type=positive_float, default=0.4, metavar="M", help="robot radius, metres (> 0)")
    p.add_argument(
        "--spacing",
        type=positive_float,
        default=None,
        metavar="M",
        help="sweep line spacing, metres (> 0); default: from --task",
    )
    p.add_argument(
        "--start", type=point, default=None, metavar="X,Y", help="start point, world metres; default: the first station"
    )
    p.add_argument("--turn-cost", type=nonneg_float, default=0.5, metavar="M", help=TURN_COST_HELP)
    p.add_argument("--outline", choices=OUTLINES, default="auto", help=OUTLINE_HELP)


def plan_expectation(args: argparse.Namespace) -> PlanExpectation:
    """What the flags of :func:`add_plan_arguments` with ``from_planner`` say of the plan."""
    from cuppe_runtime.plan_check import PlanExpectation

    return PlanExpectation(
        map_path=args.map,
        task=args.task,
        robot_radius_m=args.robot_radius,
        spacing_m=args.spacing,
        turn_cost_m=args.turn_cost,
        outline=args.outline,
        start_m=args.start,
    )


def add_mission_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        type=robot_name,
        default="r1",
        metavar="NAME",
        help="robot name, the <robot> in cuppe/<robot>/... (letters, digits, '_', '-'; not "
        f"{', '.join(sorted(RESERVED))}; default: %(default)s)",
    )
    p.add_argument("--sight", type=positive_float, default=2.0, metavar="M", help="sight radius for cups, metres (> 0)")
    p.add_argument("--pickup", type=positive_float, default=1.0, metavar="M", help="pickup radius, metres (> 0)")
    p.add_argument("--tray", type=positive_int, default=20, metavar="N", help="cups the tray holds (> 0)")
    p.add_argument("--speed-kmh", type=positive_float, default=5.0, metavar="V", help="driving speed, km/h (> 0)")
    p.add_argument(
        "--unload-s", type=nonneg_float, default=0.0, metavar="S", help="time to unload at a station, seconds (>= 0)"
    )
    p.add_argument(
        "--realtime",
        type=nonneg_float,
        default=0.0,
        metavar="X",
        help="simulated seconds per wall-clock second; 0: as fast as possible",
    )


def plan_options(args: argparse.Namespace) -> PlanOptions:
    from planners.pipeline import PlanOptions

    return PlanOptions(
        robot_radius_m=args.robot_radius,
        task=args.task,
        spacing_m=args.spacing,
        start_m=args.start,
        sight_m=getattr(args, "sight", 2.0),
        pickup_m=getattr(args, "pickup", 1.0),
        turn_cost_m=args.turn_cost,
        outline=args.outline,
    )


def mission_options(args: argparse.Namespace) -> MissionOptions:
    from planners.mission import MissionOptions

    return MissionOptions(
        sight_m=args.sight, pickup_m=args.pickup, tray=args.tray, speed_kmh=args.speed_kmh, unload_s=args.unload_s
    )


def positive_int(text: str) -> int:
    """An argparse type: a whole number > 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def add_mission_start_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--mission-start",
        type=nonneg_int,
        default=None,
        metavar="NS",
        help="log time of the mission start, ns since the Unix epoch (cuppe mission gives the planner "
        "and the stepper the same one); default: now",
    )
