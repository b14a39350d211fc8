"""The controller's and the link's MCAP logs decoded with Foxglove's official
schemas, and the controller's live view over Foxglove's WebSocket protocol
(issue 13): every protobuf channel's schema is a FileDescriptorSet that
`google.protobuf` parses and every message decodes with `mcap_protobuf`'s
decoder and the `foxglove-schemas-protobuf` class to the same message; every
JSON channel's schema is a valid JSON schema (`Draft7Validator.check_schema`)
and every message validates against it (`jsonschema`). The logs: a
`shoal.control.run` against shoal-fish on a pseudo-terminal, `shoal link
monitor --log` reading a pseudo-terminal, and `shoal.link.simulate`. The
live view: `shoal control --live 0` against the same robot, read by a
WebSocket client that subscribes and decodes what it receives."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Tuple

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from shoal import control, link  # noqa: E402
from shoal.control import Scenario  # noqa: E402

jsonschema = pytest.importorskip("jsonschema")
pytest.importorskip("foxglove_schemas_protobuf")
pytest.importorskip("mcap_protobuf")

from google.protobuf import descriptor_pb2, descriptor_pool, json_format  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from test_control import ONE_FISH, Peers  # noqa: E402
from test_cpg import shoal_binary  # noqa: E402

CONTROL_JSON = {
    "/control/frame": "shoal.control.Frame",
    "/control/commands": "shoal.control.Commands",
    "/control/link_events": "shoal.control.LinkEvent",
    "/control/link_state": "shoal.control.LinkState",
    "/control/events": "shoal.control.Event",
    "/control/timing": "shoal.control.CycleTiming",
    "/control/report": "shoal.control.LoopReport",
}
CONTROL_PROTOBUF = {"/tf": "foxglove.FrameTransform", "/events": "foxglove.Log"}


def _official(name: str) -> Any:
    """The class of foxglove-schemas-protobuf for `foxglove.X`."""
    assert name.startswith("foxglove."), name
    short = name.split(".", 1)[1]
    module = __import__(f"foxglove_schemas_protobuf.{short}_pb2", fromlist=[short])
    return getattr(module, short)


def decode_log(path: Path, allow_truncated: bool = False) -> Tuple[Dict[str, List[Any]], Dict[str, Tuple[str, str]]]:
    """Decodes every message of the MCAP at `path`; returns the decoded
    messages by topic (protobuf: the official class's message; JSON: the
    value) and each topic's (schema name, message encoding)."""
    factory = DecoderFactory()
    decoders: Dict[int, Any] = {}
    validators: Dict[int, Any] = {}
    out: Dict[str, List[Any]] = {}
    kinds: Dict[str, Tuple[str, str]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "shoal"
        for schema, channel, message in reader.iter_messages():
            assert schema is not None, channel.topic
            kinds[channel.topic] = (schema.name, channel.message_encoding)
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf" and schema.name.startswith("foxglove."), schema.name
                if channel.id not in decoders:
                    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                    pool = descriptor_pool.DescriptorPool()
                    for fd in fds.file:
                        pool.Add(fd)
                    pool.FindMessageTypeByName(schema.name)
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                decoded = decoders[channel.id](message.data)
                official = _official(schema.name)()
                official.ParseFromString(message.data)
                assert json_format.MessageToDict(decoded) == json_format.MessageToDict(official)
                # Nothing unknown to the official schema.
                assert official.SerializeToString() == message.data, channel.topic
                value: Any = official
            else:
                assert channel.message_encoding == "json", channel.topic
                assert schema.encoding == "jsonschema", channel.topic
                if channel.id not in validators:
                    s = json.loads(schema.data)
                    jsonschema.Draft7Validator.check_schema(s)
                    assert s.get("type") == "object" and isinstance(s.get("properties"), dict), schema.name
                    assert "$ref" not in schema.data.decode(), schema.name
                    validators[channel.id] = jsonschema.Draft7Validator(s)
                value = json.loads(message.data)
                validators[channel.id].validate(value)
            out.setdefault(channel.topic, []).append(value)
    return out, kinds


def test_control_log_decodes_with_the_official_schemas(tmp_path: Path) -> None:
    peers = Peers(robot=True)
    log = tmp_path / "control.mcap"
    try:
        r = control.run(
            Scenario.from_toml(ONE_FISH),
            poses=f"udp://127.0.0.1:{peers.port}",
            radio=peers.tty,
            log=log,
            duration=1.5,
        )
    finally:
        peers.close()
    msgs, kinds = decode_log(log)
    for topic, name in {**CONTROL_JSON, **CONTROL_PROTOBUF}.items():
        if topic == "/control/events":
            continue  # the go-to controller reports no event this soon
        assert topic in msgs, (topic, sorted(msgs))
        assert kinds[topic][0] == name, (topic, kinds[topic])
    for topic in CONTROL_PROTOBUF:
        assert kinds[topic][1] == "protobuf"
    lp = r["loop"]
    assert len(msgs["/control/frame"]) == lp["frames"] >= 20
    assert len(msgs["/control/report"]) == 1 and msgs["/control/report"][0]["end"] == "max_duration"
    assert len(msgs["/tf"]) == lp["frames"]
    tf = msgs["/tf"][0]
    assert (tf.parent_frame_id, tf.child_frame_id) == ("tank", "fish_1")
    assert tf.translation.x == pytest.approx(0.4) and tf.translation.y == pytest.approx(0.5)
    assert {e["event"] for e in msgs["/control/link_events"]} >= {"link_up", "acked"}
    assert all(set(e["timestamp"]) == {"sec", "nsec"} for e in msgs["/control/link_events"])
    assert any(c["commands"] for c in msgs["/control/commands"])
    names = {e.name for e in msgs["/events"]}
    assert "loop.stop" in names and "link" in names, names
    # The frames replay: the same JSON the controller saw.
    f = msgs["/control/frame"][0]
    assert set(f) == {"t_us", "fish", "obstacle"} and f["fish"][0]["fish"] == 1


def test_link_monitor_log_decodes_with_the_official_schemas(tmp_path: Path) -> None:
    import tty

    log = tmp_path / "monitor.mcap"
    master, slave = os.openpty()
    tty.setraw(slave)
    port = os.ttyname(slave)
    proc = subprocess.Popen(
        [shoal_binary(), "link", "monitor", "--port", port, "--json", "--duration", "2.5", "--output", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        sent = 0
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            os.write(master, link.encode("heartbeat", mode="idle", status=sent % 256, battery=7.4, rx_errors=0, dst=0, src=3, seq=sent % 256))
            os.write(master, link.encode("set_gait", nu=1.5, x=-0.3, dst=3, seq=sent % 256, epoch=1))
            sent += 1
            time.sleep(0.03)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
        os.close(slave)
    assert proc.returncode == 0, err
    reported = [json.loads(line) for line in out.decode().splitlines() if line.startswith("{")]
    msgs, kinds = decode_log(log)
    assert set(msgs) == {"/link/rx"}, sorted(msgs)
    assert kinds["/link/rx"] == ("shoal.link.Packet", "json")
    rx = msgs["/link/rx"]
    assert len(rx) == len(reported) > 20
    assert {p["message"] for p in rx} == {"heartbeat", "set_gait"}
    for p, line in zip(rx, reported):
        assert p["seq"] == line["seq"] and p["message"] == line["message"]["type"]
        fields = {k: v for k, v in line["message"].items() if k != "type"}
        assert p["fields"] == fields
        assert bytes.fromhex(p["wire_hex"])[-1] == 0  # the frame's delimiter
    gait = next(p for p in rx if p["message"] == "set_gait")
    assert gait["fields"] == {"nu": 1.5, "x": pytest.approx(-0.3, abs=1e-3)} and gait["epoch"] == 1


def test_link_simulate_log_decodes_with_the_official_schemas(tmp_path: Path) -> None:
    path = tmp_path / "sim.mcap"
    # The host falls silent at 1 s: the fish are safe 4.5 s after they last heard it.
    link.simulate(2, 7.0, seed=3, schedule=[(0.5, 1.0, 0.0)], host_silent_after=1.0, mcap_path=str(path))
    msgs, kinds = decode_log(path)
    assert kinds["/events"] == ("foxglove.Log", "protobuf")
    assert kinds["/fish_1/telemetry"] == ("shoal.Telemetry", "json")
    assert kinds["/link/rx"] == ("shoal.link.Packet", "json")
    assert len(msgs["/fish_1/telemetry"]) == 71  # every 100 ms, both ends
    assert any(e.message == "mode safe" and e.level == 3 for e in msgs["/events"])


def test_control_live_view_serves_the_channels(tmp_path: Path) -> None:
    import foxglove_ws

    scenario = tmp_path / "one.toml"
    scenario.write_text(ONE_FISH)
    peers = Peers(robot=True)
    proc = subprocess.Popen(
        [
            shoal_binary(),
            "control",
            str(scenario),
            "--poses",
            f"udp://127.0.0.1:{peers.port}",
            "--radio",
            str(peers.tty),
            "--live",
            "0",
            "--duration",
            "20",
            "--json",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline().decode()
        assert line.startswith("live view: ws://127.0.0.1:") and line.rstrip().endswith(
            "(Foxglove: open connection)"
        ), line
        url = line.split()[2]
        topics = ["/control/timing", "/control/frame", "/tf"]
        s = foxglove_ws.receive(url, topics, count=10, timeout=15.0)
        proc.terminate()  # SIGTERM: the loop stops every fish and ends
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        peers.close()
    assert proc.returncode == 0, err
    advertised = {c.topic: c for c in s.channels.values()}
    for topic, name in {**CONTROL_JSON, **CONTROL_PROTOBUF}.items():
        if topic in advertised:
            assert advertised[topic].schema_name == name, topic
    for topic in topics:
        got = s.on(topic)
        assert len(got) >= 10, (topic, len(got))
        for ch, t, payload in got:
            m = foxglove_ws.decode(ch, payload)
            if topic == "/control/timing":
                assert isinstance(m["cycle"], int)
            elif topic == "/tf":
                assert m.child_frame_id == "fish_1"
        # Log times never go backwards.
        times = [t for _, t, _ in got]
        assert times == sorted(times)
    # The server told the client the loop's clock.
    assert s.times and s.times == sorted(s.times)
    summary = json.loads(out)
    assert summary["loop"]["end"] == "stopped"
