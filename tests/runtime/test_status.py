"""`cuppe status` and the default endpoint: no router told apart from a router without workers."""

from __future__ import annotations

import json

import pytest

from cuppe_runtime.bus import ZenohOptions, open_bus
from cuppe_runtime.bus_defaults import BUILTIN_ENDPOINT, ENDPOINT_ENV, default_endpoint
from tests.helpers import Router, error_line, free_endpoint, run, wait_for


def test_the_default_endpoint_is_7447_unless_the_environment_moves_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(ENDPOINT_ENV, raising=False)
    assert default_endpoint() == BUILTIN_ENDPOINT == "tcp/127.0.0.1:7447"
    assert ZenohOptions().connect == ("tcp/127.0.0.1:7447",)
    monkeypatch.setenv(ENDPOINT_ENV, "")
    assert default_endpoint() == "tcp/127.0.0.1:7447"
    monkeypatch.setenv(ENDPOINT_ENV, "tcp/127.0.0.1:17447")
    assert default_endpoint() == "tcp/127.0.0.1:17447"
    assert ZenohOptions().connect == ("tcp/127.0.0.1:17447",)


@pytest.mark.parametrize("command", [["status"], ["mission"], ["router"]])
def test_a_bad_default_endpoint_in_the_environment_is_one_line_naming_it(
    command: list[str], monkeypatch: pytest.MonkeyPatch, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv(ENDPOINT_ENV, "127.0.0.1:7447")
    argv = [*command, "--out", str(tmp_path / "runs")] if command == ["mission"] else command
    code, _, err = run(argv, capsys)
    assert code == 2
    assert error_line(err) == (
        f"cuppe {command[0]}: error: {ENDPOINT_ENV}: '127.0.0.1:7447' is not a zenoh endpoint "
        "(<protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
    )
    assert not (tmp_path / "runs").exists()


@pytest.mark.timeout(60)
def test_status_tells_no_router_from_a_router_without_workers(
    router: Router, capsys: pytest.CaptureFixture[str]
) -> None:
    nobody = free_endpoint()
    code, out, err = run(["status", "--connect", nobody, "--connect-timeout", "0.5"], capsys)
    assert (code, out, err) == (1, "", f"cuppe status: no router answered at {nobody} within 0.5 s\n")
    code, out, err = run(["status", "--json", "--connect", nobody, "--connect-timeout", "0.5"], capsys)
    assert (code, out, err) == (1, "", f"cuppe status: no router answered at {nobody} within 0.5 s\n")
    ep = router.endpoint
    code, out, err = run(["status", "--connect", ep, "--wait", "0.2"], capsys)
    assert (code, out, err) == (0, f"router up at {ep}; no worker is alive\n", "")
    code, out, err = run(["status", "--json", "--connect", ep, "--wait", "0.2"], capsys)
    assert (code, json.loads(out), err) == (0, [], "")
    with open_bus(ZenohOptions(connect=(ep,))) as worker, open_bus(ZenohOptions(connect=(ep,))) as other:
        worker.token("cuppe/_/alive/scanner/42-abcdef")
        wait_for(lambda: other.alive() == ["cuppe/_/alive/scanner/42-abcdef"], what="the token at the router")
        code, out, err = run(["status", "--connect", ep], capsys)
        assert (code, out, err) == (0, "scanner    42-abcdef\n", "")


def test_status_waits_2_s_for_a_router_by_default(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["status", "--help"], capsys)
    assert code == 0
    assert "give up when no router answers within this many seconds (default: 2.0)" in " ".join(out.split())
