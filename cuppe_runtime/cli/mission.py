"""``cuppe mission``: the whole mission in one command, every worker its own process.

The launcher opens a zenoh router (on ``--listen``, else the tools' default endpoint when it is
free, else a free loopback port; it says which on stderr), starts the recorder, the planner, the
scanner and the stepper as separate processes (each the standalone command, so ``ps`` shows
``cuppe scanner ...``), connected to it as clients, waits for their liveliness tokens, shows the
progress, and prints the summary and the log's path.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO, TYPE_CHECKING

from cuppe_runtime import __version__
from cuppe_runtime import keys as key_space
from cuppe_runtime.cli._summary import print_summary, summary_fields
from cuppe_runtime.cli._args import (
    add_mission_arguments,
    add_plan_arguments,
    check_output,
    default_endpoint,
    endpoint as endpoint_type,
    mission_options,
    plan_options,
    positive_float,
)
from cuppe_runtime.errors import CuppeError, UsageError

if TYPE_CHECKING:
    from cuppe_runtime.bus import Bus

SUMMARY = "run the whole mission: workers over zenoh, recorded to MCAP"
DESCRIPTION = """\
Run a whole mission on a map: a zenoh router (on --listen; by default on the tools' default
endpoint when it is free, so that cuppe status and cuppe echo reach the mission without flags,
else on a free loopback port; the first line on stderr says where); the recorder, planner,
scanner and stepper as separate processes connected to it, each saying on stderr when it is
ready; the progress while it runs; then the summary and, on the last line, the path of the MCAP
log (one new file per run under --out, named after the map and the start time in UTC, never
overwriting one). Ctrl-C (SIGINT) or SIGTERM stops every worker and still leaves a finished log
(exit 130 or 143). A start that fails (a worker that exits before it is up) leaves no log; with
--foxglove, a busy --port or a bad --host is refused before anything starts."""
EPILOG = """\
examples:
  cuppe mission                                  the bundled institute map
  cuppe mission --map building.pgm --task cups --tray 10 --json summary.json
  cuppe mission --realtime 120                   two minutes of mission per second
  cuppe mission --listen tcp/127.0.0.1:7450      the router there (cuppe status --connect tcp/127.0.0.1:7450)
  cuppe mission --foxglove --realtime 30         watch it in the Foxglove app (ws://127.0.0.1:8765)
"""

WORKERS = ("planner", "scanner", "stepper")
MAX_RESTARTS = 3
"""How often the launcher starts a new planner or scanner after one died during a mission."""
SUMMARY_WAIT_S = 10.0
"""After the stepper and the recorder are done, how long the summary may still take to arrive."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plan_arguments(p)
    add_mission_arguments(p)
    p.add_argument("--out", default="runs", metavar="DIR", help="folder for the MCAP log (made if missing)")
    p.add_argument("--json", default=None, metavar="SUMMARY.json", help="also write the summary as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    p.add_argument("--startup-timeout", type=positive_float, default=60.0, metavar="S", help="seconds to wait for the workers to come up (> 0)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines, no ready lines of the workers, no line saying where the router listens")
    from cuppe_runtime.bus_defaults import DEFAULT_LISTEN  # not cuppe_runtime.bus: no zenoh for --help

    p.add_argument("--listen", type=endpoint_type, default=None, metavar="ENDPOINT",
                   help=f"where the mission's router listens, tcp/<host>:<port> (port 0: a free one); default: {DEFAULT_LISTEN} "
                        "when it is free, so that cuppe status, cuppe echo and the zenoh tools reach the mission without flags, "
                        "else a free loopback port; printed on stderr at the start either way")
    g = p.add_argument_group("live view")
    g.add_argument("--foxglove", action="store_true",
                   help="also serve the mission to the Foxglove app (cuppe foxglove: WebSocket on loopback); try it with --realtime")
    from cuppe_runtime.cli.foxglove import add_bridge_arguments

    add_bridge_arguments(g, prefix="")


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
        raise UsageError("--listen", text, f"{text!r}: the mission's router listens on tcp/<host>:<port> (its workers connect there)")
    host, _, port = text[len("tcp/"):].rpartition(":")
    if port == "0":
        return f"tcp/{host}:{_free_port(avoid=avoid)}"
    return text


def _reach(listen: str) -> str:
    """Where the workers connect to reach a router listening on ``listen``: on loopback when it
    listens on every interface."""
    host, _, port = listen[len("tcp/"):].rpartition(":")
    host = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}.get(host, host)
    return f"tcp/{host}:{port}"


def _open_router(stack: contextlib.ExitStack, listen: str | None, preferred: str, *, avoid: int | None,
                 quiet: bool) -> "tuple[Bus, str]":
    """The launcher's router session, entered into ``stack``, and the endpoint it listens on.

    With ``--listen``: there, or exit 2 when its port is taken. Without: ``preferred`` (the tools'
    default endpoint, where ``cuppe status``, ``cuppe echo`` and the zenoh CLI look without flags)
    when it is free, else a free loopback port. Either way the endpoint goes to stderr at once
    (unless ``quiet``): it is how anyone else reaches the running mission."""
    from cuppe_runtime.bus import EndpointInUse, ZenohOptions, open_bus

    def say(line: str) -> None:
        if not quiet:
            print(f"cuppe mission: {line}", file=sys.stderr, flush=True)

    def opened(ep: str) -> "Bus":
        return stack.enter_context(open_bus(ZenohOptions(mode="router", listen=(ep,), connect=()), "launcher"))

    def taken(ep: str) -> bool:
        return avoid is not None and ep.rpartition(":")[2] == str(avoid)  # the live view's port

    if listen is not None:
        try:
            bus = opened(listen)
        except EndpointInUse:
            raise UsageError("--listen", listen, f"{listen} is in use by another process; give another port, or 0 for a free one") from None
        note = "cuppe status, cuppe echo and zenoh tools reach it without flags" if listen == preferred else f"reach it with --connect {_reach(listen)}"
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


def _flags(args: argparse.Namespace) -> list[str]:
    out = ["--map", args.map, "--task", args.task, "--robot-radius", repr(args.robot_radius), "--turn-cost", repr(args.turn_cost),
           "--outline", args.outline]
    if args.spacing is not None:
        out += ["--spacing", repr(args.spacing)]
    if args.start is not None:
        out += ["--start", f"{args.start[0]!r},{args.start[1]!r}"]
    return out


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.workers import PARENT_ENV
    from planners.maps import load_map

    check_output(args.json, args.force)
    if not args.foxglove and (args.port != 8765 or args.host != "127.0.0.1"):
        raise CuppeError("--port and --host are the live view's: add --foxglove")
    load_map(args.map)  # a bad map is the user's error: say so before any process starts
    plan_opts = plan_options(args)
    mission_opts = mission_options(args)
    if args.foxglove and args.port == 0:
        args.port = _free_port()  # chosen here, so that the launcher can say where to connect
    if args.foxglove:
        from cuppe_runtime.live import check_listen

        check_listen(args.host, args.port)  # a busy --port or a bad --host: exit 2 before any process starts
    listen = _listen_endpoint(args.listen, avoid=args.port if args.foxglove else None) if args.listen else None
    preferred = default_endpoint()  # a bad $CUPPE_ZENOH_ENDPOINT is refused before anything starts
    log = _log_path(args.out, args.map)
    cuppe = _cuppe()
    connect: list[str] = []
    """The workers' flags to reach the router, once it listens."""
    start = ["--mission-start", str(time.time_ns())]  # one start for the map's messages and the mission's

    def recorder(path: str, part: int) -> list[str]:
        return [*cuppe, "record", "-o", path, "--until-summary", "-k", key_space.ALL, *connect, "--meta", f"part={part}",
                "--meta", f"robot={args.robot}", "--meta", f"map={os.path.abspath(args.map)}",
                "--meta", f"mission_options={json.dumps(dataclasses.asdict(mission_opts), sort_keys=True)}",
                "--meta", f"plan_options={json.dumps(dataclasses.asdict(plan_opts), sort_keys=True)}",
                "--meta", f"software=cuppe {__version__}"]

    procs: dict[str, subprocess.Popen[bytes]] = {}
    parts = [log]
    """The log's files: a recorder that dies is replaced by one that writes the next part."""
    stepper_failed = ""
    errs: dict[str, "tempfile._TemporaryFileWrapper[bytes] | IO[bytes]"] = {}
    interrupted = threading.Event()
    got_signal = [signal.SIGINT]
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def on_signal(signum: int, frame: object) -> None:
        got_signal[0] = signal.Signals(signum)
        interrupted.set()

    for s in previous:
        signal.signal(s, on_signal)
    summary: dict[str, float] = {}
    last_state: dict[str, float] = {}
    workers_up = False
    """Whether every worker came up: a start that fails before leaves no log behind."""
    try:
        with contextlib.ExitStack() as opened:
            bus, endpoint = _open_router(opened, listen, preferred, avoid=args.port if args.foxglove else None, quiet=args.quiet)
            connect += ["--connect", _reach(endpoint), "--connect-timeout", "10"]
            commands = {
                "recorder": recorder(log, 1),
                "planner": [*cuppe, "planner", *_flags(args), *start, *connect],
                "scanner": [*cuppe, "scanner", "--map", args.map, *connect],
                "foxglove": [*cuppe, "foxglove", "--port", str(args.port), "--host", args.host, *connect],
                "stepper": [*cuppe, "stepper", *_flags(args), "--robot", args.robot, "--sight", repr(args.sight), "--pickup", repr(args.pickup),
                            "--tray", str(args.tray), "--speed-kmh", repr(args.speed_kmh), "--unload-s", repr(args.unload_s),
                            "--realtime", repr(args.realtime), *start, *connect],
            }
            try:

                def on_summary(sample) -> None:  # type: ignore[no-untyped-def]
                    from schemas.cuppe.v1 import mission_pb2

                    m = mission_pb2.MissionSummary()
                    m.ParseFromString(sample.payload)
                    summary.update(summary_fields(m))

                def read_state() -> None:
                    from schemas.cuppe.v1 import mission_pb2

                    sample = states.try_recv()
                    if sample is not None:
                        m = mission_pb2.MissionState()
                        m.ParseFromString(sample.payload)
                        last_state.update(cells=m.cells_done, total=m.cells_total, cups=m.cups_collected, distance=m.distance_m, t=m.sim_time_s)

                bus.subscribe(key_space.robot_key(args.robot, "summary"), on_summary)
                # Only the newest state, read once a second: the stepper publishes tens of thousands.
                states = bus.latest(key_space.robot_key(args.robot, "state"))

                def start(name: str) -> None:
                    # Each worker in its own process group: Ctrl-C reaches the launcher only, which
                    # then stops the workers in order so the recorder can finish the log. Their stderr
                    # goes to a file, never a pipe that could fill up while nobody reads it.
                    err = tempfile.TemporaryFile()
                    errs[name] = err
                    env = {**os.environ, PARENT_ENV: str(os.getpid())}  # they stop if the launcher dies
                    procs[name] = subprocess.Popen(commands[name], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                                   stderr=err, start_new_session=True, env=env)

                announced: set[int] = set()

                def relay_ready() -> None:
                    """Each worker's ready line (recorder, planner, scanner, stepper: what it serves,
                    for which map, where), once per process, as it comes."""
                    if args.quiet:
                        return
                    for n, proc in list(procs.items()):
                        if n != "foxglove" and proc.pid not in announced:
                            line = _ready_line(errs.get(n))
                            if line is not None:
                                announced.add(proc.pid)
                                print(line, file=sys.stderr, flush=True)

                def wait_up(names: list[str]) -> None:
                    deadline = time.monotonic() + args.startup_timeout
                    while True:
                        relay_ready()
                        alive = {kind for kind, _ in filter(None, map(key_space.parse_alive, bus.alive()))}
                        missing = [n for n in names if n not in alive]
                        if not missing:
                            return
                        for n in missing:
                            if procs[n].poll() is not None:
                                raise CuppeError(f"the {n} exited with status {procs[n].returncode} before it came up: {_last_line(errs.get(n))}")
                        if interrupted.is_set():
                            raise KeyboardInterrupt
                        if time.monotonic() > deadline:
                            raise CuppeError(f"{', '.join(missing)} did not come up within {args.startup_timeout:g} s")
                        time.sleep(0.05)

                # The recorder, planner and scanner start together; the stepper as soon as the
                # recorder listens (it waits for the planner's plan itself, retrying its queries).
                first = ["recorder", "foxglove"] if args.foxglove else ["recorder"]
                for name in (*first, "planner", "scanner"):
                    start(name)
                wait_up(first)
                if args.foxglove:
                    print(f"live view: in the Foxglove app, Open connection -> Foxglove WebSocket -> ws://{args.host}:{args.port}",
                          file=sys.stderr, flush=True)
                start("stepper")
                wait_up(["planner", "scanner"])
                workers_up = True
                wall0 = time.monotonic()
                next_report = wall0
                restarts = {"planner": 0, "scanner": 0, "recorder": 0}
                while procs["stepper"].poll() is None:
                    relay_ready()
                    if interrupted.is_set():
                        raise KeyboardInterrupt
                    for n in ("planner", "scanner", "recorder", *(("foxglove",) if args.foxglove else ())):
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
                                    part = f"{log[:-len('.mcap')]}-part{len(parts) + 1}.mcap"
                                    parts.append(part)
                                    commands[n] = recorder(part, len(parts))
                                    why += f"; the log continues in {part}"
                                print(f"cuppe mission: {why}; starting a new one ({restarts[n]} of {MAX_RESTARTS})", file=sys.stderr, flush=True)
                                start(n)
                                continue
                            raise CuppeError(f"{why}: {_last_line(errs.get(n))}")
                    now = time.monotonic()
                    if not args.quiet and now >= next_report:
                        read_state()
                        if last_state:
                            s = last_state
                            print(f"  {s['cells']:.0f}/{s['total']:.0f} cells, {s['cups']:.0f} cups, {s['distance']:.0f} m, "
                                  f"{s['t'] / 60:.0f} min simulated, {now - wall0:.1f} s", file=sys.stderr, flush=True)
                            next_report = now + 1.0
                    time.sleep(0.05)
                relay_ready()
                if procs["stepper"].returncode != 0:
                    # The mission cannot go on without it: stop the others (the recorder finishes
                    # the log), say why, exit 1 (no summary); the log holds the mission so far.
                    stepper_failed = f"the stepper exited with status {procs['stepper'].returncode}: {_last_line(errs.get('stepper'))}"
                deadline = time.monotonic() + (0 if stepper_failed else 30)
                while procs["recorder"].poll() is None and time.monotonic() < deadline and not interrupted.is_set():
                    time.sleep(0.05)
                if procs["recorder"].poll() is None:
                    procs["recorder"].send_signal(signal.SIGINT)
                    procs["recorder"].wait(timeout=30)
                if procs["recorder"].returncode != 0:
                    raise CuppeError(f"the recorder exited with status {procs['recorder'].returncode}: {_last_line(errs.get('recorder'))}")
                # The summary reaches the recorder through this process (the router) while its own
                # subscriber may not have had it yet (seen once under load, when the states still
                # came through a callback here: the recorder had the summary and was gone).
                deadline = time.monotonic() + SUMMARY_WAIT_S
                while not stepper_failed and not summary and time.monotonic() < deadline and not interrupted.is_set():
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
        print(f"cuppe mission: stopped by {got_signal[0].name}; the log is {log}", file=sys.stderr)
        print(log)
        return 128 + int(got_signal[0])
    finally:
        _stop_all(procs)
        for f in errs.values():
            f.close()
        for s, h in previous.items():
            signal.signal(s, h)
    _recover_parts(parts)
    if stepper_failed:
        print(f"cuppe mission: {stepper_failed}; the log is {log}", file=sys.stderr)
        print(log)
        return 1
    if not summary:
        raise CuppeError("the mission ended without a summary")
    print_summary(summary)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({**summary, "log": log}, f, indent=1)
            f.write("\n")
    print(log)
    return 0


def _recover_parts(parts: list[str]) -> None:
    """Make every part but the last, left by a killed recorder, a valid file in place (what
    ``cuppe recover`` does), saying so."""
    from cuppe_runtime.recover import recover_file

    for part in parts[:-1]:
        try:
            st = recover_file(part, part)
            print(f"cuppe mission: recovered {part}: {st.messages} messages ({st.stopped_by})", file=sys.stderr, flush=True)
        except CuppeError as exc:  # LogError too
            print(f"cuppe mission: cannot recover {part}: {exc}", file=sys.stderr, flush=True)


def _remove_parts(parts: list[str]) -> None:
    """Remove the log's files of a mission that did not start (the recorder is stopped by now)."""
    for part in parts:
        with contextlib.suppress(FileNotFoundError):
            os.remove(part)


def _err_text(err: "IO[bytes] | None") -> str:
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


def _ready_line(err: "IO[bytes] | None") -> str | None:
    """A worker's ready line (:class:`cuppe_runtime.workers.Ready`), once it has written it."""
    text = _err_text(err)
    if not text.endswith("\n"):  # a line being written: take it when it is whole
        text = text[: text.rfind("\n") + 1]
    return next((ln for ln in text.splitlines() if _is_ready(ln)), None)


def _last_line(err: "IO[bytes] | None") -> str:
    """The last thing a worker said on stderr that is not its ready line: why it stopped."""
    lines = [ln for ln in _err_text(err).strip().splitlines() if ln.strip() and not _is_ready(ln)]
    return lines[-1] if lines else "(no message)"


def _stop_all(procs: "dict[str, subprocess.Popen[bytes]]") -> None:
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
