"""The live view (issue 13, acceptance 1, second half): `shoal sim --live`
and `shoal robot --live` serve their channels over the Foxglove WebSocket
protocol while they run; a client subscribes as the Foxglove app does and
every message it receives decodes with the advertised schema (protobuf with
the official `foxglove-schemas-protobuf` classes, JSON against the JSON
schema)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest

pytest.importorskip("websockets")
pytest.importorskip("jsonschema")
pytest.importorskip("foxglove_schemas_protobuf")

import foxglove_ws  # noqa: E402
from test_cpg import shoal_binary  # noqa: E402

URL = re.compile(r"live view: (ws://[0-9.]+:\d+)")


def _url(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    """The URL the process prints on stderr (port 0: the one it chose)."""
    end = time.monotonic() + timeout
    assert proc.stderr is not None
    seen = []
    while time.monotonic() < end:
        line = proc.stderr.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        m = URL.search(line)
        if m:
            return m.group(1)
    raise AssertionError(f"no live view URL; stderr: {seen}")


def _stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_sim_live_scene_decodes() -> None:
    proc = subprocess.Popen(
        [shoal_binary(), "sim", "formation", "--duration", "60", "--quiet", "--live", "127.0.0.1:0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = _url(proc)
        s = foxglove_ws.receive(
            url, ["/scene", "/fish_0/state", "/tf", "/formation/phases"], count=10, timeout=60
        )
    finally:
        code = _stop(proc)
    # Ended by SIGTERM: the run stops early, status 130.
    assert code == 130
    assert s.server_info.get("name") == "shoal sim"
    assert "time" in s.server_info.get("capabilities", [])
    topics = {c.topic for c in s.channels.values()}
    assert {"/scene", "/tf", "/events", "/fish_0/state", "/fish_0/camera", "/link/tx"} <= topics
    scenes = [foxglove_ws.decode(ch, p) for ch, _, p in s.on("/scene")]
    assert len(scenes) >= 10
    for scene in scenes:
        ids = {e.id for e in scene.entities}
        # The tank and the fish's body (head, links, fin; joints) in every scene.
        assert {"tank", "fish_0"} <= ids, ids
        body = next(e for e in scene.entities if e.id == "fish_0")
        assert len(body.lines) == 3 and len(body.spheres) == 3
    states = [foxglove_ws.decode(ch, p) for ch, _, p in s.on("/fish_0/state")]
    assert len(states) >= 10 and all(len(x["joints"]) == 3 for x in states)
    # Simulated time goes on, paced to the wall clock: log times increase,
    # the broadcast clock too.
    t = [lt for _, lt, _ in s.on("/scene")]
    assert t == sorted(t) and t[-1] > t[0]
    assert s.times and s.times == sorted(s.times)
    for ch, _, p in s.on("/tf"):
        assert foxglove_ws.decode(ch, p).parent_frame_id == "tank"
    # The formation's phase differences, one per neighbour pair.
    for ch, _, p in s.on("/formation/phases"):
        m = foxglove_ws.decode(ch, p)
        assert len(m["differences"]) == len(m["pairs"]) > 0


def test_robot_live_state_decodes() -> None:
    master, slave = os.openpty()
    try:
        proc = subprocess.Popen(
            [
                shoal_binary(),
                "robot",
                "--port",
                os.ttyname(slave),
                "--duration",
                "60",
                "--live",
                "127.0.0.1:0",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            url = _url(proc)
            s = foxglove_ws.receive(url, ["/robot/state", "/scene", "/robot/link"], count=2, timeout=60)
            s2 = foxglove_ws.receive(url, ["/robot/state"], count=20, timeout=60)
        finally:
            code = _stop(proc)
    finally:
        os.close(master)
        os.close(slave)
    assert code == 0
    assert s.server_info.get("name") == "shoal robot 1"
    states = [foxglove_ws.decode(ch, p) for ch, _, p in s2.on("/robot/state")]
    assert len(states) >= 20
    # No host: the robot idles (or falls to its safe state), joints still.
    assert {x["mode"] for x in states} <= {"idle", "safe"}
    assert all(x["theta"] == [0.0, 0.0, 0.0] for x in states)
    scene = foxglove_ws.decode(*s.on("/scene")[0][::2])
    assert [e.id for e in scene.entities] == ["robot_1"]
    assert len(scene.entities[0].lines) == 3
    link = foxglove_ws.decode(*s.on("/robot/link")[0][::2])
    assert link["host_frames"] == 0 and link["host_silent_s"] is None


def test_served_tank_live_scene_decodes(tmp_path) -> None:
    # Software in the loop: the tank behind a pty, its camera to a UDP port
    # nobody reads; the live view shows the tank as it is served, and the
    # log written along with it is complete after SIGTERM.
    import socket

    from mcap.reader import make_reader

    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    log = tmp_path / "served.mcap"
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    proc = subprocess.Popen(
        [
            shoal_binary(),
            "sim",
            "serve",
            os.path.join(root, "scenarios", "control", "goto.toml"),
            "--poses-to",
            f"udp://127.0.0.1:{sink.getsockname()[1]}",
            "--duration",
            "60",
            "--live",
            "127.0.0.1:0",
            "--mcap",
            str(log),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = _url(proc)
        s = foxglove_ws.receive(url, ["/scene", "/fish_0/camera"], count=10, timeout=60)
    finally:
        code = _stop(proc)
        sink.close()
    assert code == 0
    for ch, _, p in s.on("/scene"):
        ids = {e.id for e in foxglove_ws.decode(ch, p).entities}
        assert {"tank", "fish_0"} <= ids, ids
    for ch, _, p in s.on("/fish_0/camera"):
        assert set(foxglove_ws.decode(ch, p)) >= {"x", "y", "heading"}
    with open(log, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["shoal"]["scenario"] == "serve goto"
        assert sum(1 for _ in reader.iter_messages(topics=["/scene"])) >= 10
