"""flexcosim run --live: a Foxglove websocket server on 127.0.0.1 streams the run while it
records; --realtime paces it. A minimal websocket client (RFC 6455 framing over a socket, no
extra dependency) subscribes to a topic and receives its messages: byte for byte the messages
of the MCAP file. The paced run is endless and ended by SIGINT once the client has what it
needs, so nothing depends on how fast the machine is; the pacing itself is checked on a clock
of the test's own."""

import base64
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from cosim.core.run_control import Pacer
from cosim.recording.reader import read_arrays, read_metadata

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = """
[run]
stop_time = 100000.0
[units.reference]
type = "sine"
parameters = { amplitude = 2.0, omega = 3.0 }
[units.pulse]
type = "pulse"
period = 5
"""


def _recv_exact(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("closed")
        data += chunk
    return data


def _recv_frame(sock):
    """(opcode, payload) of the next server frame (servers do not mask)."""
    b0, b1 = _recv_exact(sock, 2)
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack(">H", _recv_exact(sock, 2))[0]
    elif n == 127:
        n = struct.unpack(">Q", _recv_exact(sock, 8))[0]
    return b0 & 0x0F, _recv_exact(sock, n)


def _send_text(sock, text):
    payload, mask = text.encode(), os.urandom(4)
    head = bytes([0x81, 0x80 | 126]) + struct.pack(">H", len(payload)) if len(payload) > 125 \
        else bytes([0x81, 0x80 | len(payload)])
    sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))


def _connect(port):
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
                  ).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += _recv_exact(sock, 1)
    assert head.startswith(b"HTTP/1.1 101"), head
    return sock


def _serve(tmp_path, scenario_text: str, topics: set[str], topic: str, count: int,
           warmup: str | None = None):
    """Runs the scenario with --live (paced, endless), waits for ``topics`` to be advertised,
    subscribes to ``topic`` until ``count`` messages came, ends the run by SIGINT: (channel as
    advertised, {log_time: message data}, the recording, the server's info). ``warmup``: a
    topic subscribed first, until its first message: the server (foxglove-sdk 0.30.3) now
    and then answers a subscription sent right after a channel's advertisement with the status
    "Unknown channel ID" (it advertises before it registers the channel)."""
    scenario = tmp_path / "live.toml"
    scenario.write_text(scenario_text)
    out = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "run", str(scenario), "-o", str(out), "-q",
         "--live", "--port", "0", "--realtime", "1"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    watchdog = threading.Timer(120, proc.kill)
    watchdog.start()
    try:
        line = proc.stdout.readline()
        assert line.startswith("live: ws://127.0.0.1:"), line + proc.stderr.read()
        port = int(line.split()[1].rsplit(":", 1)[1])
        sock = _connect(port)
        channels, info = {}, None
        while not topics <= channels.keys():
            opcode, payload = _recv_frame(sock)
            if opcode == 1:
                msg = json.loads(payload)
                if msg["op"] == "serverInfo":
                    info = msg
                elif msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
        if warmup is not None:
            _send_text(sock, json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 6, "channelId": channels[warmup]["id"]}]}))
            while (frame := _recv_frame(sock))[0] != 2 or frame[1][0] != 1:
                pass
        _send_text(sock, json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": channels[topic]["id"]}]}))
        received = {}
        while len(received) < count:
            opcode, payload = _recv_frame(sock)
            if opcode == 2 and payload[0] == 1:  # messageData
                sub, log_time = struct.unpack_from("<IQ", payload, 1)
                assert sub in (6, 7)
                if sub == 7:
                    received[log_time] = payload[13:]
        sock.close()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stdout + stderr
    return channels[topic], received, out, info


def _recorded(out, topic):
    with open(out, "rb") as f:
        return {m.log_time: m.data for _, c, m in make_reader(f).iter_messages(topics=[topic])}


def test_live_run_serves_the_file_s_messages(tmp_path):
    ref, received, out, info = _serve(tmp_path, SCENARIO, {"/reference", "/pulse"},
                                    "/reference", 20)
    assert info["name"] == "flexcosim"
    assert ref["encoding"] == "protobuf" and ref["schemaName"] == "flexcosim.reference"
    stamps = sorted(received)
    assert all(s % 2_000_000 == 0 for s in stamps)
    # what the live view showed is what the file holds, byte for byte
    recorded = _recorded(out, "/reference")
    assert {t: recorded[t] for t in stamps} == received
    # and the file holds every step of the paced run
    n = int(read_metadata(out)["stop"]["steps"])
    data = read_arrays(out)
    np.testing.assert_array_equal(data["reference"]["k"], np.arange(n))
    np.testing.assert_array_equal(data["pulse"]["k"], np.arange(0, n, 5))
    assert json.loads(read_metadata(out)["run"]["realtime"]) == 1.0


def test_live_run_serves_the_file_s_scene(tmp_path, flexible_joint_fmu):
    """The /scene topic of a plant: advertised with foxglove's schema, the file's bytes."""
    text = ('connections = ["torque.r -> plant.u"]\n[run]\nstop_time = 100000.0\n'
            '[units.plant]\nplant = "flexible_joint"\n[units.torque]\ntype = "sine"\n'
            'parameters = { amplitude = 10.0, omega = 5.0 }\n')
    scene, received, out, _ = _serve(tmp_path, text, {"/plant", "/torque", "/scene"},
                                    "/scene", 8, warmup="/plant")
    assert scene["encoding"] == "protobuf" and scene["schemaName"] == "foxglove.SceneUpdate"
    assert all(t % 20_000_000 == 0 for t in received)  # 50 Hz at 2 ms
    recorded = _recorded(out, "/scene")
    assert {t: recorded[t] for t in received} == received


def test_pacer_waits_for_each_step_s_wall_time():
    """On a clock that only the sleeps advance (and 0.4 ms of work per step), wait(k) returns
    at t0 + k·dt/factor, sleeping only when more than 1 ms ahead."""
    now, sleeps = [100.0], []

    def sleep(seconds):
        sleeps.append(seconds)
        now[0] += seconds

    pacer = Pacer(0.002, 0.5, clock=lambda: now[0], sleep=sleep)  # a step every 4 ms
    for k in range(1, 6):
        pacer.wait(k)
        assert now[0] == pytest.approx(100.0 + k * 0.004, abs=1e-12)
        now[0] += 0.0004
    assert sleeps == pytest.approx([0.004] + [0.0036] * 4, abs=1e-12)
    fast = Pacer(0.002, 7.0, clock=lambda: now[0], sleep=sleep)  # 0.29 ms a step, no work
    sleeps.clear()
    start = now[0]
    for k in range(1, 7):
        fast.wait(k)
    # it sleeps once it is more than 1 ms ahead (at k = 4), to step 4's time
    assert sleeps == pytest.approx([4 * 0.002 / 7], abs=1e-12)
    assert now[0] == pytest.approx(start + 4 * 0.002 / 7, abs=1e-12)
