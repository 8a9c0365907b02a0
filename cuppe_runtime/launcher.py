"""The launcher: the whole mission, every worker its own process (what ``cuppe mission`` runs).

:class:`Launcher` opens a zenoh router (on ``listen``, else the tools' default endpoint when it
is free, else a free loopback port; it says which on stderr), starts the recorder, the planner,
the scanner and the stepper as separate processes (each the standalone command, so ``ps`` shows
``cuppe scanner ...``), connected to it as clients, waits for their liveliness tokens, shows the
progress, restarts a planner, scanner or recorder that dies, and hands back the summary and the
log's path (:class:`LaunchResult`). :class:`LaunchOptions` says what to run.

Only the standard library and the option types are imported with this module; zenoh when a
mission starts.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from cuppe_runtime import __version__
from cuppe_runtime import keys as key_space
from cuppe_runtime.errors import CuppeError, OptionError, UsageError
from planners.mission import MissionOptions
from planners.pipeline import PlanOptions

if TYPE_CHECKING:
    from cuppe_runtime.bus import Bus

__all__ = ["LaunchOptions", "LaunchResult", "Launcher", "WORKERS", "MAX_RESTARTS", "SUMMARY_WAIT_S"]

WORKERS = ("planner", "scanner", "stepper")
MAX_RESTARTS = 3
"""How often the launcher starts a new planner or scanner after one died during a mission."""
SUMMARY_WAIT_S = 10.0
"""After the stepper and the recorder are done, how long the summary may still take to arrive."""


@dataclass(frozen=True, kw_only=True)
class LaunchOptions:
    """What to run; every field is checked when the options are made (:class:`OptionError` naming
    the field and the value; the robot's name a :class:`~cuppe_runtime.keys.RobotNameError`).

    >>> LaunchOptions(startup_timeout_s=0)
    Traceback (most recent call last):
    ...
    cuppe_runtime.errors.OptionError: startup_timeout_s must be a number of seconds > 0, got 0
    """

    map_path: str = "institute"
    """A ``.yaml`` or ``.pgm`` map, or a bundled map's name."""
    plan: PlanOptions = field(default_factory=PlanOptions)
    """The planner's options; its ``sight_m`` and ``pickup_m`` are the mission's."""
    mission: MissionOptions = field(default_factory=MissionOptions)
    """The stepper's options."""
    robot: str = "r1"
    """The ``<robot>`` in ``cuppe/<robot>/...``."""
    realtime: float = 0.0
    """Simulated seconds per wall-clock second; 0: as fast as possible."""
    out_dir: str = "runs"
    """The folder for the log (made if missing): one new file per run, named after the map and the
    start time in UTC, never overwriting one."""
    startup_timeout_s: float = 60.0
    """How long the workers may take to come up."""
    quiet: bool = False
    """No progress lines, no ready lines of the workers, no line saying where the router listens."""
    listen: str | None = None
    """Where the router listens, ``tcp/<host>:<port>`` (port 0: a free one); None: the tools'
    default endpoint when it is free, else a free loopback port."""
    foxglove: bool = False
    """Also serve the mission to the Foxglove app (``cuppe foxglove``) on ``host``:``port``."""
    host: str = "127.0.0.1"
    """The live view's address."""
    port: int = 8765
    """The live view's WebSocket port (0: a free one)."""

    def __post_init__(self) -> None:
        if not isinstance(self.map_path, str):
            raise OptionError("map_path", self.map_path, "a map file or a bundled map's name")
        if not isinstance(self.plan, PlanOptions):
            raise OptionError("plan", self.plan, "a planners.pipeline.PlanOptions")
        if not isinstance(self.mission, MissionOptions):
            raise OptionError("mission", self.mission, "a planners.mission.MissionOptions")
        key_space.check_robot(self.robot)
        for name, zero_ok in (("realtime", True), ("startup_timeout_s", False)):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v < 0
                or (v == 0 and not zero_ok)
            ):
                raise OptionError(name, v, "a number of seconds >= 0" if zero_ok else "a number of seconds > 0")
        if not isinstance(self.out_dir, str):
            raise OptionError("out_dir", self.out_dir, "a folder")
        for name in ("quiet", "foxglove"):
            if not isinstance(getattr(self, name), bool):
                raise OptionError(name, getattr(self, name), "True or False")
        # What an endpoint or an address may be, the run checks (zenoh and the socket layer say).
        if self.listen is not None and not isinstance(self.listen, str):
            raise OptionError("listen", self.listen, "None or an endpoint, tcp/<host>:<port>")
        if not isinstance(self.host, str):
            raise OptionError("host", self.host, "an address to listen on")
        if isinstance(self.port, bool) or not isinstance(self.port, int) or not 0 <= self.port <= 65535:
            raise OptionError("port", self.port, "a port number, 0-65535")


@dataclass(frozen=True)
class LaunchResult:
    """How a mission launched by :meth:`Launcher.run` ended."""

    exit_status: int
    """0: the mission ended with its summary; 1: the stepper failed (the log holds the mission so
    far); 128 + the signal's number: stopped by SIGINT or SIGTERM."""
    log: str
    """The log's path (its first part)."""
    parts: tuple[str, ...]
    """The log's files: the log and the parts written by the recorders that replaced a dead one."""
    summary: dict[str, float] | None
    """The mission's summary (:func:`cuppe_runtime.cli._summary.summary_fields`); None unless the
    exit status is 0."""


class Launcher:
    """Runs one mission with ``options`` (None: the defaults); :meth:`run` does it, once.

    What it says while it runs goes to stderr: where the router listens, the workers' ready lines
    and the progress (none with ``quiet``), a worker restarted, how it was stopped. The summary
    and the log's path are the caller's to print (:class:`LaunchResult`).
    """

    def __init__(self, options: LaunchOptions | None = None) -> None:
        self.options = LaunchOptions() if options is None else options
        self._procs: dict[str, subprocess.Popen[bytes]] = {}
        self._errs: dict[str, tempfile._TemporaryFileWrapper[bytes] | IO[bytes]] = {}
        self._commands: dict[str, list[str]] = {}
        self._announced: set[int] = set()
        self._interrupted = threading.Event()
        self._signal = signal.SIGINT
        self._summary: dict[str, float] = {}
        self._last_state: dict[str, float] = {}
        self._states: Any = None
        self._bus: Bus | None = None

    def run(self) -> LaunchResult:
        """Check what can be checked before any process starts (the map, the live view's port
        and host, ``listen``, the log's folder), then run the mission to its end, or until SIGINT
        or SIGTERM (handlers set for the run, the previous ones back after it).

        Raises :class:`~planners.errors.PlannerError` for a bad map and :class:`CuppeError` for
        a start that fails (then no log is left behind), a worker that died for good, or a
        mission that ended without a summary."""
        from cuppe_runtime.cli._args import default_endpoint
        from cuppe_runtime.workers import PARENT_ENV
        from planners.maps import load_map

        o = self.options
        load_map(o.map_path)  # a bad map is the user's error: say so before any process starts
        port = o.port
        if o.foxglove and port == 0:
            port = _free_port()  # chosen here, so that the launcher can say where to connect
        if o.foxglove:
            from cuppe_runtime.live import check_listen

            check_listen(o.host, port)  # a busy port or a bad host: refused before any process starts
        avoid = port if o.foxglove else None
        listen = _listen_endpoint(o.listen, avoid=avoid) if o.listen else None
        preferred = default_endpoint()  # a bad $CUPPE_ZENOH_ENDPOINT is refused before anything starts
        log = _log_path(o.out_dir, o.map_path)
        cuppe = _cuppe()
        connect: list[str] = []
        """The workers' flags to reach the router, once it listens."""
        start = ["--mission-start", str(time.time_ns())]  # one start for the map's messages and the mission's

        def recorder(path: str, part: int) -> list[str]:
            return [
                *cuppe,
                "record",
                "-o",
                path,
                "--until-summary",
                "-k",
                key_space.ALL,
                *connect,
                "--meta",
                f"part={part}",
                "--meta",
                f"robot={o.robot}",
                "--meta",
                f"map={os.path.abspath(o.map_path)}",
                "--meta",
                f"mission_options={json.dumps(dataclasses.asdict(o.mission), sort_keys=True)}",
                "--meta",
                f"plan_options={json.dumps(dataclasses.asdict(o.plan), sort_keys=True)}",
                "--meta",
                f"software=cuppe {__version__}",
            ]

        parts = [log]
        """The log's files: a recorder that dies is replaced by one that writes the next part."""
        stepper_failed = ""
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def on_signal(signum: int, frame: object) -> None:
            self._signal = signal.Signals(signum)
            self._interrupted.set()

        for s in previous:
            signal.signal(s, on_signal)
        workers_up = False
        """Whether every worker came up: a start that fails before leaves no log behind."""
        procs, env = self._procs, {**os.environ, PARENT_ENV: str(os.getpid())}  # they stop if the launcher dies
        try:
            with contextlib.ExitStack() as opened:
                bus, endpoint = _open_router(opened, listen, preferred, avoid=avoid, quiet=o.quiet)
                self._bus = bus
                connect += ["--connect", _reach(endpoint), "--connect-timeout", "10"]
                m = o.mission
                self._commands = {
                    "recorder": recorder(log, 1),
                    "planner": [*cuppe, "planner", *self._plan_flags(), *start, *connect],
                    "scanner": [*cuppe, "scanner", "--map", o.map_path, *connect],
                    "foxglove": [*cuppe, "foxglove", "--port", str(port), "--host", o.host, *connect],
                    "stepper": [
                        *cuppe,
                        "stepper",
                        *self._plan_flags(),
                        "--robot",
                        o.robot,
                        "--sight",
                        repr(m.sight_m),
                        "--pickup",
                        repr(m.pickup_m),
                        "--tray",
                        str(m.tray),
                        "--speed-kmh",
                        repr(m.speed_kmh),
                        "--unload-s",
                        repr(m.unload_s),
                        "--realtime",
                        repr(o.realtime),
                        *start,
                        *connect,
                    ],
                }
                try:
                    bus.subscribe(key_space.robot_key(o.robot, "summary"), self._on_summary)
                    # Only the newest state, read once a second: the stepper publishes tens of thousands.
                    self._states = bus.latest(key_space.robot_key(o.robot, "state"))
                    # The recorder, planner and scanner start together; the stepper as soon as the
                    # recorder listens (it waits for the planner's plan itself, retrying its queries).
                    first = ["recorder", "foxglove"] if o.foxglove else ["recorder"]
                    for name in (*first, "planner", "scanner"):
                        self._start(name, env)
                    self._wait_up(first)
                    if o.foxglove:
                        print(
                            f"live view: in the Foxglove app, Open connection -> Foxglove WebSocket -> ws://{o.host}:{port}",
                            file=sys.stderr,
                            flush=True,
                        )
                    self._start("stepper", env)
                    self._wait_up(["planner", "scanner"])
                    workers_up = True
                    self._supervise(log, parts, recorder, env)
                    self._relay_ready()
                    if procs["stepper"].returncode != 0:
                        # The mission cannot go on without it: stop the others (the recorder finishes
                        # the log), say why, exit 1 (no summary); the log holds the mission so far.
                        status, last = procs["stepper"].returncode, _last_line(self._errs.get("stepper"))
                        stepper_failed = f"the stepper exited with status {status}: {last}"
                    deadline = time.monotonic() + (0 if stepper_failed else 30)
                    while (
                        procs["recorder"].poll() is None
                        and time.monotonic() < deadline
                        and not self._interrupted.is_set()
                    ):
                        time.sleep(0.05)
                    if procs["recorder"].poll() is None:
                        procs["recorder"].send_signal(signal.SIGINT)
                        procs["recorder"].wait(timeout=30)
                    if procs["recorder"].returncode != 0:
                        status, last = procs["recorder"].returncode, _last_line(self._errs.get("recorder"))
                        raise CuppeError(f"the recorder exited with status {status}: {last}")
                    # The summary reaches the recorder through this process (the router) while its own
                    # subscriber may not have had it yet (seen once under load, when the states still
                    # came through a callback here: the recorder had the summary and was gone).
                    deadline = time.monotonic() + SUMMARY_WAIT_S
                    while (
                        not stepper_failed
                        and not self._summary
                        and time.monotonic() < deadline
                        and not self._interrupted.is_set()
                    ):
                        time.sleep(0.02)
                finally:
                    # Workers stop while the router still runs, so their last queries and samples get
                    # through; the recorder goes last and finishes the file.
                    _stop_all(procs)
        except CuppeError:
            if not workers_up:
                _remove_parts(parts)  # it holds the map and no mission: nobody would look for it
            raise
        except KeyboardInterrupt:
            _recover_parts(parts)
            print(f"cuppe mission: stopped by {self._signal.name}; the log is {log}", file=sys.stderr)
            return LaunchResult(128 + int(self._signal), log, tuple(parts), None)
        finally:
            _stop_all(procs)
            for f in self._errs.values():
                f.close()
            for s, h in previous.items():
                signal.signal(s, h)
        _recover_parts(parts)
        if stepper_failed:
            print(f"cuppe mission: {stepper_failed}; the log is {log}", file=sys.stderr)
            return LaunchResult(1, log, tuple(parts), None)
        if not self._summary:
            raise CuppeError("the mission ended without a summary")
        return LaunchResult(0, log, tuple(parts), dict(self._summary))

    def _plan_flags(self) -> list[str]:
        """The plan's flags for the planner and the stepper, as the user gave them."""
        p = self.options.plan
        out = [
            "--map",
            self.options.map_path,
            "--task",
            p.task,
            "--robot-radius",
            repr(p.robot_radius_m),
            "--turn-cost",
            repr(p.turn_cost_m),
            "--outline",
            p.outline,
        ]
        if p.spacing_m is not None:
            out += ["--spacing", repr(p.spacing_m)]
        if p.start_m is not None:
            out += ["--start", f"{p.start_m[0]!r},{p.start_m[1]!r}"]
        return out

    def _on_summary(self, sample: Any) -> None:
        from cuppe_runtime.cli._summary import summary_fields
        from schemas.cuppe.v1 import mission_pb2

        m = mission_pb2.MissionSummary()
        m.ParseFromString(sample.payload)
        self._summary.update(summary_fields(m))

    def _read_state(self) -> None:
        from schemas.cuppe.v1 import mission_pb2

        sample = self._states.try_recv()
        if sample is not None:
            m = mission_pb2.MissionState()
            m.ParseFromString(sample.payload)
            self._last_state.update(
                cells=m.cells_done, total=m.cells_total, cups=m.cups_collected, distance=m.distance_m, t=m.sim_time_s
            )

    def _start(self, name: str, env: dict[str, str]) -> None:
        # Each worker in its own process group: Ctrl-C reaches the launcher only, which then stops
        # the workers in order so the recorder can finish the log. Their stderr goes to a file,
        # never a pipe that could fill up while nobody reads it.
        err = tempfile.TemporaryFile()
        self._errs[name] = err
        self._procs[name] = subprocess.Popen(
            self._commands[name],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
            env=env,
        )

    def _relay_ready(self) -> None:
        """Each worker's ready line (recorder, planner, scanner, stepper: what it serves, for which
        map, where), once per process, as it comes."""
        if self.options.quiet:
            return
        for n, proc in list(self._procs.items()):
            if n != "foxglove" and proc.pid not in self._announced:
                line = _ready_line(self._errs.get(n))
                if line is not None:
                    self._announced.add(proc.pid)
                    print(line, file=sys.stderr, flush=True)

    def _wait_up(self, names: list[str]) -> None:
        assert self._bus is not None
        procs = self._procs
        deadline = time.monotonic() + self.options.startup_timeout_s
        while True:
            self._relay_ready()
            alive = {kind for kind, _ in filter(None, map(key_space.parse_alive, self._bus.alive()))}
            missing = [n for n in names if n not in alive]
            if not missing:
                return
            for n in missing:
                if procs[n].poll() is not None:
                    status, last = procs[n].returncode, _last_line(self._errs.get(n))
                    raise CuppeError(f"the {n} exited with status {status} before it came up: {last}")
            if self._interrupted.is_set():
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                raise CuppeError(f"{', '.join(missing)} did not come up within {self.options.startup_timeout_s:g} s")
            time.sleep(0.05)

    def _supervise(self, log: str, parts: list[str], recorder: Any, env: dict[str, str]) -> None:
        """Until the stepper ends: restart a planner, scanner or recorder that died (at most
        :data:`MAX_RESTARTS` times each), show the progress once a second."""
        procs, o = self._procs, self.options
        wall0 = time.monotonic()
        next_report = wall0
        restarts = {"planner": 0, "scanner": 0, "recorder": 0}
        while procs["stepper"].poll() is None:
            self._relay_ready()
            if self._interrupted.is_set():
                raise KeyboardInterrupt
            for n in ("planner", "scanner", "recorder", *(("foxglove",) if o.foxglove else ())):
                if n == "recorder" and procs[n].poll() == 0:
                    continue  # --until-summary: it stops by itself once the summary is written
                if procs[n].poll() is not None:
                    why = f"the {n} exited with status {procs[n].returncode} during the mission"
                    if n in restarts and restarts[n] < MAX_RESTARTS:
                        # The planner and the scanner hold no state the mission needs: a new
                        # one answers the same; the stepper's queries wait for it and retry.
                        # A new recorder writes the next part of the log (the map's topics
                        # come from the caches; what was sent while none listened is lost).
                        restarts[n] += 1
                        if n == "recorder":
                            part = f"{log[: -len('.mcap')]}-part{len(parts) + 1}.mcap"
                            parts.append(part)
                            self._commands[n] = recorder(part, len(parts))
                            why += f"; the log continues in {part}"
                        print(
                            f"cuppe mission: {why}; starting a new one ({restarts[n]} of {MAX_RESTARTS})",
                            file=sys.stderr,
                            flush=True,
                        )
                        self._start(n, env)
                        continue
                    raise CuppeError(f"{why}: {_last_line(self._errs.get(n))}")
            now = time.monotonic()
            if not o.quiet and now >= next_report:
                self._read_state()
                if self._last_state:
                    s = self._last_state
                    print(
                        f"  {s['cells']:.0f}/{s['total']:.0f} cells, {s['cups']:.0f} cups, {s['distance']:.0f} m, "
                        f"{s['t'] / 60:.0f} min simulated, {now - wall0:.1f} s",
                        file=sys.stderr,
                        flush=True,
                    )
                    next_report = now + 1.0
            time.sleep(0.05)


def _free_port(avoid: int | None = None) -> int:
    """A free loopback port, not ``avoid`` (the live view's, which the user chose and which the
    system, not knowing it, may hand out)."""
    while True:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        if port != avoid:
            return port


def _listen_endpoint(text: str, *, avoid: int | None) -> str:
    """``--listen``: a tcp endpoint; port 0 becomes a free one (the workers must know the port)."""
    if not text.startswith("tcp/"):
        raise UsageError(
            "--listen", text, f"{text!r}: the mission's router listens on tcp/<host>:<port> (its workers connect there)"
        )
    host, _, port = text[len("tcp/") :].rpartition(":")
    if port == "0":
        return f"tcp/{host}:{_free_port(avoid=avoid)}"
    return text


def _reach(listen: str) -> str:
    """Where the workers connect to reach a router listening on ``listen``: on loopback when it
    listens on every interface."""
    host, _, port = listen[len("tcp/") :].rpartition(":")
    host = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}.get(host, host)
    return f"tcp/{host}:{port}"


def _open_router(
    stack: contextlib.ExitStack, listen: str | None, preferred: str, *, avoid: int | None, quiet: bool
) -> tuple[Bus, str]:
    """The launcher's router session, entered into ``stack``, and the endpoint it listens on.

    With ``--listen``: there, or exit 2 when its port is taken. Without: ``preferred`` (the tools'
    default endpoint, where ``cuppe status``, ``cuppe echo`` and the zenoh CLI look without flags)
    when it is free, else a free loopback port. Either way the endpoint goes to stderr at once
    (unless ``quiet``): it is how anyone else reaches the running mission."""
    from cuppe_runtime.bus import EndpointInUse, ZenohOptions, open_bus

    def say(line: str) -> None:
        if not quiet:
            print(f"cuppe mission: {line}", file=sys.stderr, flush=True)

    def opened(ep: str) -> Bus:
        return stack.enter_context(open_bus(ZenohOptions(mode="router", listen=(ep,), connect=()), "launcher"))

    def taken(ep: str) -> bool:
        return avoid is not None and ep.rpartition(":")[2] == str(avoid)  # the live view's port

    if listen is not None:
        try:
            bus = opened(listen)
        except EndpointInUse:
            raise UsageError(
                "--listen", listen, f"{listen} is in use by another process; give another port, or 0 for a free one"
            ) from None
        note = (
            "cuppe status, cuppe echo and zenoh tools reach it without flags"
            if listen == preferred
            else f"reach it with --connect {_reach(listen)}"
        )
        say(f"router listening on {listen} ({note})")
        return bus, listen
    if preferred.startswith("tcp/") and not taken(preferred):
        try:
            bus = opened(preferred)
        except EndpointInUse:
            pass
        else:
            say(f"router listening on {preferred} (cuppe status, cuppe echo and zenoh tools reach it without flags)")
            return bus, preferred
    while True:
        ep = f"tcp/127.0.0.1:{_free_port(avoid=avoid)}"
        try:
            bus = opened(ep)
        except EndpointInUse:  # taken between the look and the bind: another one
            continue
        say(f"{preferred} is in use; router listening on {ep} (reach it with --connect {ep})")
        return bus, ep


def _cuppe() -> list[str]:
    exe = Path(sys.executable).with_name("cuppe")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("cuppe")
    return [found] if found else [sys.executable, "-m", "cuppe_runtime.cli"]


def _log_path(out: str, map_path: str) -> str:
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise CuppeError(f"{out}: cannot make the folder for the log: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise CuppeError(f"{out}: the folder for the log is not writable")
    stem = Path(map_path).stem
    base = f"{stem}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    path = os.path.join(out, f"{base}.mcap")
    n = 1
    while os.path.exists(path):
        n += 1
        path = os.path.join(out, f"{base}-{n}.mcap")
    return path


def _recover_parts(parts: list[str]) -> None:
    """Make every part but the last, left by a killed recorder, a valid file in place (what
    ``cuppe recover`` does), saying so."""
    from cuppe_runtime.recover import recover_file

    for part in parts[:-1]:
        try:
            st = recover_file(part, part)
            print(
                f"cuppe mission: recovered {part}: {st.messages} messages ({st.stopped_by})",
                file=sys.stderr,
                flush=True,
            )
        except CuppeError as exc:  # LogError too
            print(f"cuppe mission: cannot recover {part}: {exc}", file=sys.stderr, flush=True)


def _remove_parts(parts: list[str]) -> None:
    """Remove the log's files of a mission that did not start (the recorder is stopped by now)."""
    for part in parts:
        with contextlib.suppress(FileNotFoundError):
            os.remove(part)


def _err_text(err: IO[bytes] | None) -> str:
    """What a worker wrote to its stderr file so far. Read with pread: the worker shares the
    file's offset, and a seek here would make it write over what it wrote."""
    if err is None:
        return ""
    try:
        fd = err.fileno()
        return os.pread(fd, os.fstat(fd).st_size, 0).decode("utf-8", "replace")
    except (OSError, ValueError):
        return ""


def _is_ready(line: str) -> bool:
    return line.startswith("cuppe ") and ": ready on " in line


def _ready_line(err: IO[bytes] | None) -> str | None:
    """A worker's ready line (:class:`cuppe_runtime.workers.Ready`), once it has written it."""
    text = _err_text(err)
    if not text.endswith("\n"):  # a line being written: take it when it is whole
        text = text[: text.rfind("\n") + 1]
    return next((ln for ln in text.splitlines() if _is_ready(ln)), None)


def _last_line(err: IO[bytes] | None) -> str:
    """The last thing a worker said on stderr that is not its ready line: why it stopped."""
    lines = [ln for ln in _err_text(err).strip().splitlines() if ln.strip() and not _is_ready(ln)]
    return lines[-1] if lines else "(no message)"


def _stop_all(procs: dict[str, subprocess.Popen[bytes]]) -> None:
    """The workers together, then the recorder (it finishes the file with what they sent)."""
    for group in (("stepper", "planner", "scanner", "foxglove"), ("recorder",)):
        running = [p for p in (procs.get(n) for n in group) if p is not None and p.poll() is None]
        for p in running:
            p.send_signal(signal.SIGINT)
        for p in running:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
