"""Helpers shared by the tests (one module, so that no test module imports another).

=====================  ============================================================================
processes              :data:`CUPPE`, :func:`run` and :func:`error_line` (``cuppe`` in process),
                       :func:`alive` (``cuppe status``), :func:`env_with_endpoint`,
                       :func:`ready_lines`
waiting                :func:`wait_for` (a predicate polled until a deadline), :class:`Lines` (a
                       process's lines as they come), :func:`logged_so_far` (what a recorder has
                       written to its file so far)
routers                :func:`free_endpoint`, :class:`Router` and :func:`running_router` (behind the
                       ``router`` fixture of ``tests/runtime/conftest.py``)
npm                    :data:`NETWORK_ERRORS`, :func:`npm_reason`
TLS                    certificates (:func:`make_ca`, :class:`Pki`), zenoh config files, processes
                       with their output in files (:class:`Procs`), listening sockets
=====================  ============================================================================
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import IO

import pytest

CUPPE = str(Path(sys.executable).with_name("cuppe"))
"""The ``cuppe`` command of the interpreter that runs the tests."""
TRAY = 3


@dataclass(frozen=True)
class SmallMission:
    map: Path
    log: Path
    summary_json: Path


# --- the command line -----------------------------------------------------------------------------


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """``main(argv)`` as the shell sees it: exit status, stdout, stderr."""
    from cuppe_runtime.cli import main

    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's errors, --help and --version
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str) -> str:
    """The one line of an error on stderr; argparse's usage block may come before it."""
    assert "Traceback" not in err
    lines = err.splitlines()
    if lines and lines[0].startswith("usage:"):
        i = 1
        while i < len(lines) and lines[i].startswith(" "):
            i += 1
        lines = lines[i:]
    assert len(lines) == 1, err
    return lines[0]


def alive(ep: str, kind: str) -> bool:
    """Whether ``cuppe status`` at ``ep`` lists a worker of ``kind``."""
    proc = subprocess.run([CUPPE, "status", "--json", "--connect", ep], capture_output=True, text=True, timeout=30)
    return proc.returncode == 0 and any(w["kind"] == kind for w in json.loads(proc.stdout))


def env_with_endpoint(default: str) -> dict[str, str]:
    """The environment with ``default`` as every command's default endpoint."""
    return {**os.environ, "CUPPE_ZENOH_ENDPOINT": default}


def ready_lines(m: Path, ep: str, log: str, tray: int) -> list[str]:
    """The four ready lines a mission on ``m`` relays, sorted."""
    from planners.maps import load_map
    from planners.pipeline import plan

    grid = load_map(str(m))
    cells = len(plan(grid).decomposition.cells)
    return sorted(
        [
            f"cuppe record: ready on {ep}: recording cuppe/** to {log} (with the map from cuppe/_/planner/map)",
            f"cuppe planner: ready on {ep}: cuppe/_/planner/route, /plan, /map and cuppe/_/map/grid, /scene for {m.name} ({cells} cells, task sweep)",
            f"cuppe scanner: ready on {ep}: cuppe/_/scanner/scan for {m.name} ({len(grid.cups_m)} cups)",
            f"cuppe stepper: ready on {ep}: robot r1, publishing cuppe/r1/pose, /tf, /scene, /state, /cups, /log, /summary "
            f"for {m.name} ({cells} cells, task sweep, tray {tray})",
        ]
    )


# --- waiting on conditions ------------------------------------------------------------------------


def wait_for(
    condition: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition", poll_s: float = 0.01
) -> None:
    """Poll ``condition`` every ``poll_s`` until it holds; past ``timeout_s`` fail, naming ``what``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(poll_s)


class Lines:
    """The lines a process writes to a pipe, gathered by a thread as they come (a test waits on
    them with :func:`wait_for` instead of blocking on a read)."""

    def __init__(self, stream: IO[str]) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self.lines.append(line.rstrip("\n"))

    def starting(self, prefix: str) -> list[str]:
        return [ln for ln in list(self.lines) if ln.startswith(prefix)]

    def rest(self, timeout_s: float = 30.0) -> list[str]:
        """Every line, once the stream has ended (the process exited)."""
        self._thread.join(timeout_s)
        return list(self.lines)


@dataclass(frozen=True)
class Logged:
    """What an MCAP file being written holds so far (its complete records)."""

    messages: int
    topics: tuple[str, ...]
    """The topic of each message, in file order."""
    attachments: tuple[str, ...]
    metadata: tuple[str, ...]


def logged_so_far(path: Path | str) -> Logged:
    """The complete records of the MCAP file at ``path``, which a recorder may still be writing
    (it ends a chunk at least every second): read up to where the file ends or a record is cut."""
    from mcap.records import Attachment, Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    topics: list[str] = []
    channels: dict[int, str] = {}
    names: list[str] = []
    meta: list[str] = []
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return Logged(0, (), (), ())
    try:
        for rec in StreamReader(io.BytesIO(data), skip_magic=False, validate_crcs=True).records:
            if isinstance(rec, Channel):
                channels[rec.id] = rec.topic
            elif isinstance(rec, Message):
                topics.append(channels[rec.channel_id])
            elif isinstance(rec, Attachment):
                names.append(rec.name)
            elif isinstance(rec, Metadata):
                meta.append(rec.name)
    except Exception:  # the file ends inside a record (or before the magic): it is still being written
        pass
    return Logged(len(topics), tuple(topics), tuple(names), tuple(meta))


# --- routers --------------------------------------------------------------------------------------


def free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@dataclass(frozen=True)
class Router:
    """A ``cuppe router`` that answers on ``endpoint`` (tcp/127.0.0.1:<port>)."""

    endpoint: str
    pid: int
    ready_line: str
    """What it printed first: ``router listening on <endpoint>``."""


@contextlib.contextmanager
def running_router(*, attempts: int = 3, timeout_s: float = 30.0) -> Iterator[Router]:
    """``cuppe router --listen`` a free loopback port, once it is ready: it has said where it
    listens, and a zenoh client session opens on it (the router answers zenoh's handshake). A port
    taken between choosing and binding it is chosen again, up to ``attempts`` times. The router is
    stopped on the way out (SIGTERM, then SIGKILL after 10 s)."""
    from cuppe_runtime.bus import ZenohOptions, open_bus

    for attempt in range(attempts):
        ep = free_endpoint()
        proc = subprocess.Popen(
            [CUPPE, "router", "--listen", ep],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            assert proc.stdout is not None
            out = Lines(proc.stdout)
            wait_for(
                lambda out=out, proc=proc: bool(out.lines) or proc.poll() is not None,
                timeout_s=timeout_s,
                what=f"the router on {ep} to say where it listens",
            )
            if proc.poll() is not None:
                lines = out.rest()
                if "Address already in use" in "\n".join(lines) and attempt + 1 < attempts:
                    continue
                raise AssertionError(f"cuppe router --listen {ep} exited with {proc.returncode}: {lines}")
            assert out.lines[0] == f"router listening on {ep}", out.lines
            with open_bus(ZenohOptions(connect=(ep,), connect_timeout_s=timeout_s)):
                pass
            yield Router(ep, proc.pid, out.lines[0])
            return
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=10)
    raise AssertionError(
        f"no free port for a router in {attempts} attempts"
    )  # pragma: no cover - the loop returns or raises


# --- npm ------------------------------------------------------------------------------------------

NETWORK_ERRORS = (
    "ENOTFOUND",
    "EAI_AGAIN",
    "ECONNREFUSED",
    "ECONNRESET",
    "ETIMEDOUT",
    "ESOCKETTIMEDOUT",
    "ENETUNREACH",
    "EHOSTUNREACH",
    "npm error network",
    "request to ",
)
"""What npm's stderr says when the registry cannot be reached (then the tests skip, not fail)."""


def npm_reason(stderr: str) -> str:
    """The line of npm's stderr that says what went wrong (its last line only names its debug log)."""
    lines = [ln.strip() for ln in stderr.splitlines()]
    lines = [ln for ln in lines if ln not in ("", "npm error") and "complete log of this run" not in ln]
    for ln in lines:  # where the request went and why it failed, if npm says so
        if "request to " in ln and "failed" in ln:
            return ln
    return lines[-1] if lines else "(npm printed nothing on stderr)"


# --- TLS: certificates, zenoh config files, processes and sockets ---------------------------------


def _openssl(*args: str, cwd: Path) -> None:
    proc = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, f"openssl {' '.join(args)}: {proc.stderr}"


@dataclass(frozen=True)
class Pki:
    """A CA and certificates signed by it, in one folder: ``<name>.pem`` and ``<name>.key``."""

    dir: Path
    ca_name: str = "ca"

    @property
    def ca(self) -> Path:
        return self.dir / f"{self.ca_name}.pem"

    def cert(self, name: str) -> Path:
        return self.dir / f"{name}.pem"

    def key(self, name: str) -> Path:
        return self.dir / f"{name}.key"

    def issue(self, name: str, *, server_names: Sequence[str] = (), client: bool = True) -> Pki:
        """A certificate for ``name`` (EC P-256, 2 days): a server certificate when
        ``server_names`` (DNS names and IP addresses, its subjectAltName) are given, else a client's."""
        ext = ["basicConstraints=critical,CA:FALSE", "keyUsage=critical,digitalSignature,keyEncipherment"]
        if server_names:
            alt = ",".join(f"IP:{n}" if _is_ip(n) else f"DNS:{n}" for n in server_names)
            ext += [f"subjectAltName={alt}", "extendedKeyUsage=serverAuth,clientAuth"]
        elif client:
            ext += ["extendedKeyUsage=clientAuth"]
        (self.dir / f"{name}.ext").write_text("\n".join(ext) + "\n")
        _openssl(
            "req",
            "-new",
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:P-256",
            "-nodes",
            "-keyout",
            f"{name}.key",
            "-out",
            f"{name}.csr",
            "-subj",
            f"/CN={name}",
            cwd=self.dir,
        )
        _openssl(
            "x509",
            "-req",
            "-in",
            f"{name}.csr",
            "-CA",
            f"{self.ca_name}.pem",
            "-CAkey",
            f"{self.ca_name}.key",
            "-CAcreateserial",
            "-days",
            "2",
            "-out",
            f"{name}.pem",
            "-extfile",
            f"{name}.ext",
            cwd=self.dir,
        )
        return self


def _is_ip(text: str) -> bool:
    try:
        ipaddress.ip_address(text)
    except ValueError:
        return False
    return True


def make_ca(folder: Path, name: str = "ca") -> Pki:
    folder.mkdir(parents=True, exist_ok=True)
    _openssl(
        "req",
        "-x509",
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:P-256",
        "-nodes",
        "-keyout",
        f"{name}.key",
        "-out",
        f"{name}.pem",
        "-days",
        "2",
        "-subj",
        f"/CN=Cupp-E test {name}",
        "-addext",
        "basicConstraints=critical,CA:TRUE",
        "-addext",
        "keyUsage=critical,keyCertSign,cRLSign",
        cwd=folder,
    )
    return Pki(folder, name)


# zenoh config files (JSON is JSON5)


def router_config(
    path: Path, pki: Pki, listen: Sequence[str], *, cert: str = "router", mtls: bool = True, users: Path | None = None
) -> Path:
    tls: dict[str, object] = {
        "root_ca_certificate": str(pki.ca),
        "listen_certificate": str(pki.cert(cert)),
        "listen_private_key": str(pki.key(cert)),
        "enable_mtls": mtls,
    }
    conf: dict[str, object] = {
        "mode": "router",
        "listen": {"endpoints": list(listen)},
        "transport": {"link": {"tls": tls}},
    }
    if users is not None:
        conf["transport"]["auth"] = {"usrpwd": {"dictionary_file": str(users)}}  # type: ignore[index]
    path.write_text(json.dumps(conf, indent=2))
    return path


def client_config(
    path: Path,
    ca: Path,
    connect: Sequence[str],
    *,
    pki: Pki | None = None,
    cert: str | None = None,
    user: tuple[str, str] | None = None,
) -> Path:
    """A client's config: trust ``ca``; present ``pki``'s certificate ``cert`` (mutual TLS) if given."""
    tls: dict[str, object] = {"root_ca_certificate": str(ca)}
    if pki is not None and cert is not None:
        tls.update(enable_mtls=True, connect_certificate=str(pki.cert(cert)), connect_private_key=str(pki.key(cert)))
    conf: dict[str, object] = {"connect": {"endpoints": list(connect)}, "transport": {"link": {"tls": tls}}}
    if user is not None:
        conf["transport"]["auth"] = {"usrpwd": {"user": user[0], "password": user[1]}}  # type: ignore[index]
    path.write_text(json.dumps(conf, indent=2))
    return path


# processes and sockets


class Procs:
    """Processes started by a test, each stopped at teardown (SIGTERM, then SIGKILL)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.started: list[subprocess.Popen[bytes]] = []
        self.errs: dict[int, Path] = {}

    def start(self, argv: Sequence[str], name: str) -> subprocess.Popen[bytes]:
        err = self.folder / f"{name}-{len(self.started)}.err"
        with open(err, "wb") as f:  # a file, never a pipe that fills up while nobody reads it
            p = subprocess.Popen(list(argv), stdin=subprocess.DEVNULL, stdout=f, stderr=subprocess.STDOUT)
        self.started.append(p)
        self.errs[p.pid] = err
        return p

    def output(self, p: subprocess.Popen[bytes]) -> str:
        return self.errs[p.pid].read_text(errors="replace")

    def wait(self, p: subprocess.Popen[bytes], timeout_s: float, what: str) -> int:
        try:
            return p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{what} still running after {timeout_s} s: {self.output(p)[-2000:]}") from None

    def stop_all(self) -> None:
        """Stop the processes in reverse order (the workers before their router), each within 10 s."""
        for p in reversed(self.started):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=10)


def _addr(hex_addr: str) -> tuple[str, int]:
    host, port = hex_addr.split(":")
    raw = bytes.fromhex(host)
    raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))  # 32-bit words, host (little-endian) order
    return str(ipaddress.ip_address(raw)), int(port, 16)


def listening(pid: int) -> set[tuple[str, str, int]]:
    """The sockets of process ``pid`` that wait for others: TCP in LISTEN, UDP bound to a port;
    as (protocol, address, port), from /proc (the process's own network namespace)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[len("socket:[") : -1])
    out = set()
    for table, state in (("tcp", "0A"), ("tcp6", "0A"), ("udp", "07"), ("udp6", "07")):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == state and f[9] in inodes:
                host, port = _addr(f[1])
                if port:
                    out.add((table.rstrip("6"), host, port))
    return out


def alive_kinds(zenoh_args: Sequence[str], prefix: Sequence[str] = ()) -> set[str]:
    """The kinds of the workers alive (``cuppe status``), over the given zenoh flags."""
    st = subprocess.run(
        [*prefix, CUPPE, "status", "--json", *zenoh_args, "--connect-timeout", "5"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    return {w["kind"] for w in json.loads(st.stdout)} if st.returncode == 0 else set()


@cache
def pure_summary(map_path: str, tray: int = TRAY) -> bytes:
    """The mission summary of the pure in-process run (no zenoh), serialised, without its timestamp."""
    from cuppe_runtime.messages import summary_msg
    from planners.maps import load_map
    from planners.metrics import CoverageJudge
    from planners.mission import GridCupSensor, LocalRoutes, MissionOptions, MissionPlan, Summary, run_mission
    from planners.pipeline import plan

    grid = load_map(map_path)
    p = plan(grid)
    events = list(
        run_mission(
            MissionPlan.from_plan(p),
            LocalRoutes(p.roadmap),
            GridCupSensor(grid),
            MissionOptions(tray=tray),
            coverage=CoverageJudge(p.cspace),
        )
    )
    assert isinstance(events[-1], Summary)
    return strip_timestamp(summary_msg(events[-1], 0, "r1", os.path.basename(map_path), "sweep"))


def strip_timestamp(msg) -> bytes:  # type: ignore[no-untyped-def]
    msg.ClearField("timestamp")
    return msg.SerializeToString()


def small_map(folder: Path) -> Path:
    """The generated 40 x 20 m building of the session's small mission (12 cups)."""
    from planners.buildings import generate_building
    from planners.maps import write_pgm

    m = folder / "small.pgm"
    if not m.exists():
        write_pgm(m, generate_building(400, 200, cups=12, seed=3))
    return m
