"""Security over the bus: TLS, mutual TLS, user/password, and the safe defaults.

Real processes (``cuppe router``, the workers, the recorder) with certificates that the test makes
itself with openssl: a CA, a router certificate for 127.0.0.1/localhost (subjectAltName), client
certificates, and a second CA whose certificates the router must refuse. The helpers here (PKI,
config files, process handling, listening sockets) are also used by ``test_netns.py``.
"""

from __future__ import annotations

import ipaddress
import json
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterator, Sequence

import pytest

from cuppe_runtime.logs import MissionLog
from cuppe_runtime.pytest_plugin import assert_valid_mission

from .netutil import free_endpoint, wait_for

CUPPE = str(Path(sys.executable).with_name("cuppe"))
TRAY = 3

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command to make certificates")


# --- certificates ---------------------------------------------------------------------------------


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

    def issue(self, name: str, *, server_names: Sequence[str] = (), client: bool = True) -> "Pki":
        """A certificate for ``name`` (EC P-256, 2 days): a server certificate when
        ``server_names`` (DNS names and IP addresses, its subjectAltName) are given, else a client's."""
        ext = ["basicConstraints=critical,CA:FALSE", "keyUsage=critical,digitalSignature,keyEncipherment"]
        if server_names:
            alt = ",".join(f"IP:{n}" if _is_ip(n) else f"DNS:{n}" for n in server_names)
            ext += [f"subjectAltName={alt}", "extendedKeyUsage=serverAuth,clientAuth"]
        elif client:
            ext += ["extendedKeyUsage=clientAuth"]
        (self.dir / f"{name}.ext").write_text("\n".join(ext) + "\n")
        _openssl("req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-keyout", f"{name}.key",
                 "-out", f"{name}.csr", "-subj", f"/CN={name}", cwd=self.dir)
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{self.ca_name}.pem", "-CAkey", f"{self.ca_name}.key",
                 "-CAcreateserial", "-days", "2", "-out", f"{name}.pem", "-extfile", f"{name}.ext", cwd=self.dir)
        return self


def _is_ip(text: str) -> bool:
    try:
        ipaddress.ip_address(text)
    except ValueError:
        return False
    return True


def make_ca(folder: Path, name: str = "ca") -> Pki:
    folder.mkdir(parents=True, exist_ok=True)
    _openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-keyout", f"{name}.key",
             "-out", f"{name}.pem", "-days", "2", "-subj", f"/CN=Cupp-E test {name}",
             "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=folder)
    return Pki(folder, name)


# --- zenoh config files (JSON is JSON5) ---------------------------------------------------------------


def router_config(path: Path, pki: Pki, listen: Sequence[str], *, cert: str = "router", mtls: bool = True,
                  users: Path | None = None) -> Path:
    tls: dict[str, object] = {"root_ca_certificate": str(pki.ca), "listen_certificate": str(pki.cert(cert)),
                              "listen_private_key": str(pki.key(cert)), "enable_mtls": mtls}
    conf: dict[str, object] = {"mode": "router", "listen": {"endpoints": list(listen)}, "transport": {"link": {"tls": tls}}}
    if users is not None:
        conf["transport"]["auth"] = {"usrpwd": {"dictionary_file": str(users)}}  # type: ignore[index]
    path.write_text(json.dumps(conf, indent=2))
    return path


def client_config(path: Path, ca: Path, connect: Sequence[str], *, pki: Pki | None = None, cert: str | None = None,
                  user: tuple[str, str] | None = None) -> Path:
    """A client's config: trust ``ca``; present ``pki``'s certificate ``cert`` (mutual TLS) if given."""
    tls: dict[str, object] = {"root_ca_certificate": str(ca)}
    if pki is not None and cert is not None:
        tls.update(enable_mtls=True, connect_certificate=str(pki.cert(cert)), connect_private_key=str(pki.key(cert)))
    conf: dict[str, object] = {"connect": {"endpoints": list(connect)}, "transport": {"link": {"tls": tls}}}
    if user is not None:
        conf["transport"]["auth"] = {"usrpwd": {"user": user[0], "password": user[1]}}  # type: ignore[index]
    path.write_text(json.dumps(conf, indent=2))
    return path


# --- processes and sockets ----------------------------------------------------------------------------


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


@pytest.fixture
def procs(tmp_path: Path) -> Iterator[Procs]:
    ps = Procs(tmp_path)
    try:
        yield ps
    finally:
        ps.stop_all()


def _addr(hex_addr: str) -> tuple[str, int]:
    host, port = hex_addr.split(":")
    raw = bytes.fromhex(host)
    raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))  # 32-bit words, host (little-endian) order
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
            inodes.add(link[len("socket:["):-1])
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
    st = subprocess.run([*prefix, CUPPE, "status", "--json", *zenoh_args, "--connect-timeout", "5"],
                        capture_output=True, text=True, timeout=30)
    return {w["kind"] for w in json.loads(st.stdout)} if st.returncode == 0 else set()


@lru_cache(maxsize=None)
def pure_summary(map_path: str, tray: int = TRAY) -> bytes:
    """The mission summary of the pure in-process run (no zenoh), serialised, without its timestamp."""
    from cuppe_runtime.messages import summary_msg
    from planners.maps import load_map
    from planners.metrics import CoverageJudge
    from planners.mission import GridCupSensor, LocalRoutes, MissionOptions, MissionPlan, Summary, run_mission
    from planners.pipeline import plan

    grid = load_map(map_path)
    p = plan(grid)
    events = list(run_mission(MissionPlan.from_plan(p), LocalRoutes(p.roadmap), GridCupSensor(grid), MissionOptions(tray=tray),
                              coverage=CoverageJudge(p.cspace)))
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


# --- fixtures -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TlsRouter:
    endpoint: str
    pki: Pki
    rogue: Pki
    dir: Path
    pid: int


@pytest.fixture(scope="module")
def pkis(tmp_path_factory: pytest.TempPathFactory) -> tuple[Pki, Pki]:
    d = tmp_path_factory.mktemp("pki")
    pki = make_ca(d, "ca").issue("router", server_names=("localhost", "127.0.0.1")).issue("worker")
    rogue = make_ca(d, "rogue-ca").issue("intruder")  # a certificate from another CA
    return pki, rogue


@pytest.fixture(scope="module")
def tls_router(pkis: tuple[Pki, Pki], tmp_path_factory: pytest.TempPathFactory) -> Iterator[TlsRouter]:
    """``cuppe router --zenoh-config router.json5``: mutual TLS on tls/127.0.0.1:<free port>, from the file."""
    pki, rogue = pkis
    d = tmp_path_factory.mktemp("tls-router")
    ep = "tls/" + free_endpoint().split("/", 1)[1]
    conf = router_config(d / "router.json5", pki, [ep])
    ps = Procs(d)
    try:
        router = ps.start([CUPPE, "router", "--zenoh-config", str(conf)], "router")
        port = int(ep.rsplit(":", 1)[1])
        wait_for(lambda: router.poll() is not None or ("tcp", "127.0.0.1", port) in listening(router.pid), timeout_s=20, what="the TLS router")
        assert router.poll() is None, ps.output(router)
        wait_for(lambda: ps.output(router).strip() != "", timeout_s=10, what="the router's first line")
        assert ps.output(router).strip() == f"router listening on {ep}"  # where the file says, not the default
        yield TlsRouter(ep, pki, rogue, d, router.pid)
    finally:
        ps.stop_all()


# --- tests --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_a_mission_over_mutual_tls_is_recorded_whole(tls_router: TlsRouter, procs: Procs, tmp_path: Path) -> None:
    # The router listens where its file says, and only there (no plain TCP beside it).
    port = int(tls_router.endpoint.rsplit(":", 1)[1])
    assert listening(tls_router.pid) == {("tcp", "127.0.0.1", port)}
    conf = client_config(tmp_path / "client.json5", tls_router.pki.ca, [tls_router.endpoint], pki=tls_router.pki, cert="worker")
    z = ["--zenoh-config", str(conf)]
    m = str(small_map(tmp_path))
    log = tmp_path / "tls.mcap"
    recorder = procs.start([CUPPE, "record", "-o", str(log), "--until-summary", *z], "record")
    planner = procs.start([CUPPE, "planner", "--map", m, *z], "planner")
    scanner = procs.start([CUPPE, "scanner", "--map", m, *z], "scanner")
    wait_for(lambda: alive_kinds(z) >= {"recorder", "planner", "scanner"} or any(p.poll() is not None for p in (recorder, planner, scanner)),
             timeout_s=30, what="the recorder, planner and scanner over TLS")
    for p in (recorder, planner, scanner):
        assert p.poll() is None, procs.output(p)
    stepper = procs.start([CUPPE, "stepper", "--map", m, "--tray", str(TRAY), *z], "stepper")
    assert procs.wait(stepper, 40, "the stepper") == 0, procs.output(stepper)
    assert procs.wait(recorder, 20, "the recorder") == 0, procs.output(recorder)
    mission = MissionLog.read(str(log))
    assert_valid_mission(mission)
    assert len(mission.poses) > 100
    assert strip_timestamp(mission.summary) == pure_summary(m)  # the mission that runs without any bus


REFUSED = "no zenoh router answered within 1 s"


@pytest.mark.timeout(40)
def test_mutual_tls_refuses_a_client_without_a_certificate_of_its_ca(tls_router: TlsRouter, procs: Procs, tmp_path: Path) -> None:
    ca, ep = tls_router.pki.ca, tls_router.endpoint
    m = str(small_map(tmp_path))
    cases = {
        # no client certificate at all
        "scanner": (client_config(tmp_path / "nocert.json5", ca, [ep]), ["--map", m]),
        # a client certificate signed by another CA
        "record": (client_config(tmp_path / "rogue.json5", ca, [ep], pki=tls_router.rogue, cert="intruder"), ["-o", str(tmp_path / "r.mcap")]),
        # a good client certificate, but the client does not trust the router's CA
        "planner": (client_config(tmp_path / "distrust.json5", tls_router.rogue.ca, [ep], pki=tls_router.pki, cert="worker"), ["--map", m]),
    }
    started = {cmd: procs.start([CUPPE, cmd, *args, "--zenoh-config", str(conf), "--connect-timeout", "1"], cmd)
               for cmd, (conf, args) in cases.items()}
    for cmd, p in started.items():
        assert procs.wait(p, 30, cmd) == 2
        assert procs.output(p).strip().splitlines() == [f"cuppe {cmd}: error: {ep}: {REFUSED}"]
    assert not (tmp_path / "r.mcap").exists()


@pytest.mark.timeout(40)
def test_user_and_password_right_ones_connect_wrong_ones_are_refused(pkis: tuple[Pki, Pki], procs: Procs, tmp_path: Path) -> None:
    pki, _ = pkis
    users = tmp_path / "users.txt"
    users.write_text("robot:s3cret-robot\nplanner:s3cret-planner\n")
    users.chmod(0o600)
    ep = "tls/" + free_endpoint().split("/", 1)[1]
    # TLS with server authentication only (no client certificates): the password is the client's proof.
    router = procs.start([CUPPE, "router", "--zenoh-config", str(router_config(tmp_path / "router.json5", pki, [ep], mtls=False, users=users))], "router")
    port = int(ep.rsplit(":", 1)[1])
    wait_for(lambda: router.poll() is not None or ("tcp", "127.0.0.1", port) in listening(router.pid), timeout_s=20, what="the router")
    cases = {
        "right": ("robot", "s3cret-robot"),
        "wrong": ("robot", "s3cret-planner"),
        "unknown": ("intruder", "s3cret-robot"),
        "none": None,
    }
    started = {}
    for name, user in cases.items():
        conf = client_config(tmp_path / f"{name}.json5", pki.ca, [ep], user=user)
        started[name] = procs.start([CUPPE, "status", "--json", "--zenoh-config", str(conf), "--connect-timeout", "1"], name)
    for name, p in started.items():
        rc = procs.wait(p, 30, name)
        if name == "right":
            assert rc == 0 and json.loads(procs.output(p)) == [], procs.output(p)
        else:  # refused, to the client as if no router were there
            assert rc == 1
            assert procs.output(p).strip().splitlines() == [f"cuppe status: no router answered at {ep} within 1 s"], name


def _netns_or_none() -> str | None:
    """A network namespace of its own (private loopback), if this machine allows one."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return None
    ns = f"cuppe-{os.getpid()}-dflt"
    if subprocess.run(["ip", "netns", "add", ns], capture_output=True, timeout=10).returncode != 0:
        return None
    subprocess.run(["ip", "-n", ns, "link", "set", "lo", "up"], capture_output=True, timeout=10)
    return ns


@pytest.mark.timeout(40)
def test_a_router_without_flags_listens_on_loopback_only(procs: Procs) -> None:
    # The default endpoint (tcp/127.0.0.1:7447, moved by $CUPPE_ZENOH_ENDPOINT to a port of this
    # test run's own): in a network namespace of its own it cannot meet another test's router;
    # without one, only when the port is free.
    from cuppe_runtime.bus_defaults import default_endpoint

    default = default_endpoint()
    port = int(default.rsplit(":", 1)[1])
    assert default == f"tcp/127.0.0.1:{port}"
    ns = _netns_or_none()
    try:
        if ns is None:
            import socket

            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    pytest.skip(f"{default} is in use and no network namespace can be made")
        prefix = ["ip", "netns", "exec", ns] if ns else []
        router = procs.start([*prefix, CUPPE, "router"], "router")
        wait_for(lambda: router.poll() is not None or "\n" in procs.output(router), timeout_s=20, what="the router to say where it listens")
        assert listening(router.pid) == {("tcp", "127.0.0.1", port)}
        assert procs.output(router).strip() == f"router listening on {default}"
    finally:
        procs.stop_all()
        if ns:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


@pytest.mark.timeout(50)
def test_no_worker_listens_unless_asked(procs: Procs, tmp_path: Path) -> None:
    ep = free_endpoint()
    z = ["--connect", ep]
    router = procs.start([CUPPE, "router", "--listen", ep], "router")
    wait_for(lambda: router.poll() is not None or bool(listening(router.pid)), timeout_s=20, what="the router")
    m = str(small_map(tmp_path))
    workers = {
        "recorder": procs.start([CUPPE, "record", "-o", str(tmp_path / "r.mcap"), *z], "record"),
        "planner": procs.start([CUPPE, "planner", "--map", m, *z], "planner"),
        "scanner": procs.start([CUPPE, "scanner", "--map", m, *z], "scanner"),
        "stepper": procs.start([CUPPE, "stepper", "--map", m, "--realtime", "1", *z], "stepper"),  # a slow mission: it stays up
    }
    asked = free_endpoint()
    listener = procs.start([CUPPE, "scanner", "--map", m, *z, "--listen", asked], "scanner-listen")
    wait_for(lambda: alive_kinds(z) >= set(workers) or any(p.poll() is not None for p in workers.values()),
             timeout_s=30, what="every worker up")
    wait_for(lambda: listener.poll() is not None or bool(listening(listener.pid)), timeout_s=20, what="the scanner asked to listen")
    for name, p in workers.items():
        assert p.poll() is None, procs.output(p)
        assert listening(p.pid) == set(), name
    host, port = asked.split("/", 1)[1].rsplit(":", 1)
    assert listening(listener.pid) == {("tcp", host, int(port))}  # the check sees a listener where one was asked for
