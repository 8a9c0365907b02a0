"""What every benchmark shares: the machine it ran on, writing its JSON, free ports, the maps to run on."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import cuppe_maps
from planners.buildings import generate_building
from planners.maps import write_pgm


def machine() -> dict[str, object]:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from planners import _native

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "c_parts": (
            "used" if _native.ENABLED else "built, not used (CUPPE_PURE_PYTHON)" if _native.BUILT else "not built"
        ),
    }


def write_results(path: str, payload: dict[str, object]) -> None:
    """``payload`` with the machine, as JSON at ``path`` (its folder made if needed)."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as f:
        json.dump({"machine": machine(), **payload}, f, indent=1)


def free_port() -> int:
    """A free TCP port on loopback (for a router of the benchmark's own)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


COUNTER = r"""
import sys, time
from cuppe_runtime.bus import ZenohOptions, open_bus
from cuppe_runtime.keys import alive_key
endpoint, n, keyexpr, kind = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
with open_bus(ZenohOptions(connect=(endpoint,))) as bus:
    ch = bus.channel(keyexpr)
    bus.token(alive_key(kind, "0"))
    got, t0 = 0, None
    deadline = time.monotonic() + 300
    while got < n and time.monotonic() < deadline:
        s = ch.try_recv()
        if s is None:
            time.sleep(0.0005)
            continue
        if t0 is None:
            t0 = time.perf_counter()
        got += 1
    print(got, (got - 1) / (time.perf_counter() - t0))
"""
"""A subscriber process: ``python -c COUNTER ENDPOINT N KEYEXPR KIND`` drains a FifoChannel until it
has N samples (or 300 s passed), declaring ``cuppe/_/alive/KIND/0`` once it listens; prints how many
it got and their rate from the first one."""


def maps_to_bench(tmp: str, sizes: list[tuple[int, int, int]]) -> list[str]:
    """The bundled map and, written into ``tmp``, a generated building (seed 7) per
    ``(width px, height px, cups)``."""
    maps = [str(cuppe_maps.bundled())]
    for w, h, c in sizes:
        path = os.path.join(tmp, f"building-{w}x{h}.pgm")
        write_pgm(path, generate_building(w, h, cups=c, seed=7))
        maps.append(path)
    return maps


def installed_env(cache_dir: str) -> dict[str, str]:
    """The environment of a process as on a user's machine: Python keeps the compiled bytecode, in
    ``cache_dir`` (this sandbox sets PYTHONDONTWRITEBYTECODE, which would recompile the project's
    modules in every process, about 0.1 s each here). The first run writes it: warm up first."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = cache_dir
    return env
