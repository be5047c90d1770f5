# Checks the `fiberflow view` command line without a browser: a busy port is refused with a clear
# one-line message and a non-zero exit (viser alone would silently move to the next port), bad
# arguments and unknown scenes fail the same way, and only loopback addresses count as local.
from __future__ import annotations

import argparse
import socket
import subprocess
import sys

import pytest

pytest.importorskip("viser")
fiberflow = pytest.importorskip("fiberflow")

from fiberflow import viewer  # noqa: E402
from fiberflow.viewer.app import PortInUseError, Viewer, check_port_free, is_loopback  # noqa: E402


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="fiberflow view")
    viewer.add_arguments(parser)
    return parser.parse_args(argv)


@pytest.fixture()
def busy_port():
    """A port on 127.0.0.1 held by a listening socket for the test's duration."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(1)
    yield sock.getsockname()[1]
    sock.close()


def test_busy_port_is_refused_with_one_line_message(busy_port: int, capsys: pytest.CaptureFixture[str]) -> None:
    code = viewer.main(_parse(["hair-in-current", "--port", str(busy_port)]))
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert len(err.splitlines()) == 1, err
    assert f"port {busy_port}" in err and "already in use" in err and "--port" in err


def test_busy_port_refused_by_a_second_viewer_process(busy_port: int) -> None:
    # the same through a fresh interpreter, as a user typing the command twice would see it
    code = (
        "import argparse, sys; from fiberflow import viewer; p = argparse.ArgumentParser(); "
        f"viewer.add_arguments(p); sys.exit(viewer.main(p.parse_args(['--port', '{busy_port}'])))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "already in use" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_viewer_refuses_a_port_another_viewer_holds() -> None:
    sim = fiberflow.load("hair-in-current")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    first = Viewer(sim, scene_name="hair-in-current", port=port, playing=False)
    try:
        with pytest.raises(PortInUseError, match=f"port {port} on 127.0.0.1 is already in use"):
            Viewer(fiberflow.load("hair-in-current"), scene_name="hair-in-current", port=port, playing=False)
        assert first.server.get_port() == port
    finally:
        first.server.stop()


def test_free_port_passes_the_check() -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    check_port_free("127.0.0.1", port)  # no exception


def test_unknown_scene_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    code = viewer.main(_parse(["no-such-scene-anywhere", "--port", str(port)]))
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "no-such-scene-anywhere" in err, err


def test_invalid_port_is_rejected(capsys: pytest.CaptureFixture[str]) -> None:
    assert viewer.main(_parse(["--port", "70000"])) == 2
    assert "--port 70000" in capsys.readouterr().err


def test_only_loopback_hosts_count_as_local() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5") and not is_loopback("::")
