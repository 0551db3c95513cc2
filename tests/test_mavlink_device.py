"""The --mavlink device string: what is accepted, what is refused and why, and where the link binds.

Everything stays on 127.0.0.1 (and a Unix socket in the test's folder).
"""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.errors import UsageError
from cosim.sinks.mavlink_device import parse_device
from cosim.sinks.mavlink_transport import open_transport


@pytest.mark.parametrize("text, scheme, listening", [
    ("udpout:127.0.0.1:14550", "udpout", False),
    ("udpin:127.0.0.1:14550", "udpin", True),
    ("udp:127.0.0.1:14550", "udp", True),
    ("127.0.0.1:14550", "udp", True),  # pymavlink reads a bare HOST:PORT as a listening UDP link
    ("udpin:0.0.0.0:14550", "udpin", True),  # an address the user names is bound as named
    ("udpbcast:127.255.255.255:14550", "udpbcast", False),
    ("tcp:localhost:5760", "tcp", False),
    ("tcpin:127.0.0.1:5760", "tcpin", True),
])
def test_pymavlink_network_strings_are_accepted(text, scheme, listening):
    device = parse_device(text)
    assert (device.scheme, device.listening) == (scheme, listening)
    assert device.address[0].count(".") == 3  # resolved once, to an IPv4 address


def test_a_unix_socket_is_accepted_when_it_exists(tmp_path):
    path = tmp_path / "gcs.sock"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.listen(1)
    try:
        device = parse_device(f"uds:{path}")
        assert device.peer_name == f"unix:{path}"
        link = open_transport(device)
        conn, _ = server.accept()
        assert link.send(b"\xfd") and conn.recv(1) == b"\xfd"
        link.close()
        conn.close()
    finally:
        server.close()
    with pytest.raises(UsageError, match="cannot reach the Unix socket"):
        parse_device(f"unix:{tmp_path / 'missing.sock'}")


@pytest.mark.parametrize("text, reason", [
    ("/dev/ttyUSB0", "pyserial"),
    ("COM3", "pyserial"),
    ("mcast:", "multicast"),
    ("wsserver:127.0.0.1:5760", "wsproto"),
    ("ws:127.0.0.1:5760", "wsproto"),
    ("csv:flight.csv", "recording"),
    ("flight.tlog", "recording"),
    ("serial:/dev/ttyUSB0", "must be off or one of"),  # not a pymavlink scheme
    ("bogus", "must be off or one of"),
    ("", "must be off or one of"),
    ("udpout:127.0.0.1", "must be off or one of"),
    ("udpout::14550", "must be off or one of"),
    ("udpout:127.0.0.1:0", "port 0 is outside 1..65535"),
    ("udpin:127.0.0.1:70000", "port 70000 is outside 0..65535"),
    ("udpout:nonexistent.invalid:14550", "does not resolve"),
])
def test_other_strings_are_refused_in_one_line_saying_why(text, reason):
    with pytest.raises(UsageError) as info:
        parse_device(text)
    assert reason in str(info.value) and "\n" not in str(info.value)


def test_off_means_no_link():
    assert parse_device("off") is None


def test_udpout_binds_loopback_for_a_loopback_peer():
    link = open_transport(parse_device("udpout:127.0.0.1:14550"))
    try:
        assert link.local_address.startswith("127.0.0.1:")  # not 0.0.0.0: nothing else can reach it
    finally:
        link.close()


def test_an_unresolvable_host_stops_the_flight_before_it_flies(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["fly", "--plant", "paper", "--duration", "0.01", "--rerun", "off", "--json", "out.json",
            "--mavlink", "udpout:nonexistent.invalid:14550"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nonexistent.invalid" in err and "Traceback" not in err
    assert not Path("out.json").exists()  # nothing flew, nothing was written


def test_a_key_without_a_link_and_an_empty_key_file_are_bad_input(tmp_path, capsys):
    key = tmp_path / "key"
    key.write_text("  \n")
    for extra, needle in ((["--mavlink", "off"], "needs a --mavlink link"),
                          (["--mavlink", "udpout:127.0.0.1:14550"], "empty")):
        assert main(["fly", "--plant", "paper", "--rerun", "off", "--mavlink-key", str(key), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err

