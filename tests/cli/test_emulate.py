"""`dcl-gcs emulate`: help with examples, real UDP output, SIGINT stops it with a summary."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from bridges.ingest import Ingest
from cli import main as main_module
from cli.main import main
from dcl_gcs.events import RangeReport

# only this command: other commands may be mid-construction in the same checkout
ONLY_EMULATE = ("emulate",)


@pytest.fixture(autouse=True)
def _only_emulate(monkeypatch):
    monkeypatch.setattr(main_module, "COMMANDS", ONLY_EMULATE)


def test_help_has_examples(capsys):
    try:
        main(["emulate", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "udpout:127.0.0.1:14550" in out


def test_bad_connection_string_is_one_line_exit_2(capsys):
    assert main(["emulate", "--to", "nonsense", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("dcl-gcs emulate: error: connection string")


def test_bad_key_file_is_one_line_exit_2(tmp_path, capsys):
    assert main(["emulate", "--signing-key-file", str(tmp_path / "nope"), "--duration", "1"]) == 2
    assert "cannot read signing key file" in capsys.readouterr().err


def test_sends_real_datagrams_and_reports_json(capsys):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.0)
    port = sock.getsockname()[1]
    code = main(
        [
            "emulate",
            "--robots",
            "9",
            "--radius",
            "0.6",
            "--to",
            f"udpout:127.0.0.1:{port}",
            "--duration",
            "0.3",
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    ing = Ingest()
    n = 0
    try:
        while True:
            ing.feed(sock.recv(65536), 0, "u")
            n += 1
    except BlockingIOError:
        pass
    sock.close()
    assert n == summary["datagrams"] > 0
    assert sum(v.ranges for v in ing.vehicles(0)) == summary["ranges"]


def test_beyond_249_robots_through_gateways_over_real_udp(capsys):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.0)
    port = sock.getsockname()[1]
    args = ["emulate", "--robots", "400", "--formation", "random", "--side", "20"]
    args += ["--radius", "1.5", "--rate", "2", "--gateways", "2", "--duration", "0.4"]
    assert main([*args, "--to", f"udpout:127.0.0.1:{port}", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    ing = Ingest()
    ranges, nodes = 0, set()
    try:
        while True:
            for e in ing.feed(sock.recv(65536), 0, "u").events:
                if isinstance(e, RangeReport):
                    ranges += 1
                    nodes.add(e.source_id)
    except BlockingIOError:
        pass
    sock.close()
    assert ranges == summary["ranges"] > 0
    assert max(nodes) > 249 and ing.stats(0).rejected == {}


def test_sigint_stops_it_cleanly_with_a_summary():
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, cli.main as m; "
            f"m.COMMANDS = {ONLY_EMULATE!r}; "
            "sys.exit(m.main(['emulate', '--to', 'udpout:127.0.0.1:9']))",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stderr is not None
    assert proc.stderr.readline().startswith("emulating ")  # started: imports done
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert out.startswith("sent ") and "frames" in out
    assert "Traceback" not in err
