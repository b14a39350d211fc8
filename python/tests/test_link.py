"""Tests of shoal.link: codec, golden vectors (checked by an independent
pure-Python decoder), streaming decoder, budget, MCAP logs read back with the
``mcap`` package, and a host driving a virtual robot over a pseudo-terminal."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import pytest

from shoal import link
from shoal.errors import DecodeError, LinkError, ParameterError

ROOT = Path(__file__).resolve().parents[2]
VECTORS = json.loads((ROOT / "tests" / "vectors" / "link_vectors.json").read_text())


# ---- an independent reference decoder, as firmware in another language would write it


def crc16_mcrf4xx(data: bytes, crc: int = 0xFFFF) -> int:
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def cobs_decode(block: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(block):
        code = block[i]
        if code == 0 or i + code > len(block):
            raise ValueError("bad COBS")
        out += block[i + 1 : i + code]
        i += code
        if code < 0xFF and i < len(block):
            out.append(0)
    return bytes(out)


def reference_decode(wire: bytes) -> dict:
    specs = {m["id"]: m for m in VECTORS["messages"]}
    block = wire.strip(b"\x00")
    frame = cobs_decode(block)
    # Protocol version 2: ver/flags, epoch, seq, src, dst, msg_id.
    assert frame[0] >> 4 == 2, "version"
    ver_flags, epoch, seq, src, dst, msg_id = frame[:6]
    spec = specs[msg_id]
    assert len(frame) == 6 + spec["payload_len"] + 2
    crc = crc16_mcrf4xx(frame[:-2] + bytes([spec["crc_extra"]]))
    assert crc == int.from_bytes(frame[-2:], "little"), "CRC"
    return {
        "flags": ver_flags & 15,
        "epoch": epoch,
        "seq": seq,
        "src": src,
        "dst": dst,
        "msg_id": msg_id,
        "payload": frame[6:-2],
        "crc": crc,
    }


def test_crc_and_crc_extra_are_reproducible():
    assert crc16_mcrf4xx(b"123456789") == 0x6F91 == VECTORS["crc"]["check"]
    for m in VECTORS["messages"]:
        c = crc16_mcrf4xx(m["definition"].encode())
        assert (c & 0xFF) ^ (c >> 8) == m["crc_extra"], m["name"]
    assert [m["name"] for m in link.message_specs()] == [m["name"] for m in VECTORS["messages"]]


def test_golden_vectors_with_the_reference_decoder_and_the_library():
    seen = set()
    for v in VECTORS["vectors"]:
        wire = bytes.fromhex(v["wire_hex"])
        ref = reference_decode(wire)
        assert ref["payload"].hex() == v["payload_hex"], v["name"]
        assert ref["crc"] == v["crc"]
        pkt = v["packet"]
        assert (ref["seq"], ref["src"], ref["dst"], ref["flags"], ref["epoch"]) == (
            pkt["seq"],
            pkt["src"],
            pkt["dst"],
            pkt["flags"],
            pkt["epoch"],
        )
        assert link.decode(wire) == pkt
        assert link.encode(pkt) == wire
        seen.add(pkt["message"]["type"])
    assert seen == set(link.MESSAGE_TYPES)
    # Fixed-point units, checked by hand on the acceptance vector:
    # nu = 1.5 Hz -> 1500 mHz = dc 05, X = -0.3 rad -> -3000 = 48 f4 (LE).
    acc = next(v for v in VECTORS["vectors"] if v["name"] == "set_gait_acceptance")
    assert acc["payload_hex"] == "dc0548f4"
    assert VECTORS["format"].endswith("protocol version 2")
    assert {v["packet"]["epoch"] for v in VECTORS["vectors"]} >= {0, 1, 255}
    # The version-1 form of the acceptance vector is rejected by both decoders.
    v1 = next(v for v in VECTORS["invalid"] if v["name"] == "version_1")
    assert v1["error"] == "bad_version"
    with pytest.raises(AssertionError, match="version"):
        reference_decode(bytes.fromhex(v1["wire_hex"]))
    with pytest.raises(DecodeError, match="version 1"):
        link.decode(v1["wire_hex"])


def test_encode_from_fields_and_decode_hex():
    wire = link.encode("set_gait", nu=1.5, x=-0.3, src=0, dst=3, seq=7)
    assert wire.hex() == next(
        v["wire_hex"] for v in VECTORS["vectors"] if v["name"] == "set_gait_acceptance"
    )
    p = link.decode(wire.hex())
    assert p["message"] == {"type": "set_gait", "nu": 1.5, "x": -0.3}
    assert link.decode("00 " + wire.hex()[2:]) == p
    assert p["epoch"] == 0
    assert len(link.encode({"type": "stop"})) == 11
    cpg = link.encode("set_cpg", nu=2.5, r=[0.42, 0.31, 0.4], bias=[-0.7, -1.41], x=[0, 0, 0], dst=3)
    assert len(cpg) == 29


def test_epoch_keyword_roundtrips():
    for epoch in (0, 1, 255):
        wire = link.encode("set_gait", nu=1.5, x=-0.3, src=0, dst=3, seq=7, epoch=epoch)
        assert link.decode(wire)["epoch"] == epoch
        assert reference_decode(wire)["epoch"] == epoch
        assert link.encode({"type": "stop"}, epoch=epoch) == link.encode("stop", epoch=epoch)
    want = next(v for v in VECTORS["vectors"] if v["name"] == "set_gait_epoch_1")
    assert link.encode("set_gait", nu=1.5, x=-0.3, dst=3, seq=7, epoch=1).hex() == want["wire_hex"]
    # A packet dict without an epoch encodes epoch 0; a bad epoch is an error.
    assert link.decode(link.encode({"seq": 1, "message": {"type": "stop"}}))["epoch"] == 0
    for bad in (256, -1, 1.5):
        with pytest.raises(ParameterError, match="epoch"):
            link.encode("stop", epoch=bad)


def test_errors_are_typed():
    for bad in VECTORS["invalid"]:
        with pytest.raises(DecodeError):
            link.decode(bytes.fromhex(bad["wire_hex"]))
    with pytest.raises(ParameterError):
        link.encode("set_gait", nu=70.0, x=0.0)  # above 65.535 Hz: an error, not a wrap
    with pytest.raises(ParameterError):
        link.encode("set_gait", nu=math.nan, x=0.0)
    with pytest.raises(ParameterError):
        link.encode("warp", dst=1)
    with pytest.raises(ParameterError):
        link.decode("zz")
    assert issubclass(DecodeError, ValueError)


def test_streaming_decoder_resyncs_and_counts():
    stream = bytes.fromhex(VECTORS["stream"]["wire_hex"])
    d = link.Decoder()
    got = []
    for k in range(0, len(stream), 7):  # any chunking
        got += d.feed(stream[k : k + 7])
    assert got == [v["packet"] for v in VECTORS["vectors"]]
    s = d.stats()
    assert s["frames"] == VECTORS["stream"]["frames"]
    assert s["errors"] == VECTORS["stream"]["errors"]
    assert s["bytes"] == len(stream)


def test_budget():
    b = link.budget(9600, 14)
    assert b["bytes_per_s"] == 960.0
    assert b["phase_frame_bytes"] == 14
    assert b["heartbeat_frame_bytes"] == 15
    assert b["max_phase_hz"] == pytest.approx((960 - 15 * 15) / (14 * 14), rel=1e-12)
    assert b["max_phase_hz"] == pytest.approx(3.75, rel=1e-12)
    with pytest.raises(ParameterError):
        link.budget(9600, 0)


def read_mcap(path: Path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        out = []
        for schema, channel, message in reader.iter_messages():
            out.append((schema, channel, message))
        summary = reader.get_summary()
    return out, summary


def test_simulated_session_logged_to_mcap_reads_back(tmp_path):
    path = tmp_path / "link.mcap"
    r = link.simulate(
        2,
        8.0,
        seed=3,
        schedule=[(0.5, 1.0, 0.0), (3.0, 2.0, -0.4)],
        loss=0.05,
        host_silent_after=4.0,
        mcap_path=str(path),
    )
    assert r["acked"] == 4 and r["failed"] == 0
    assert [s["mode"] for s in r["robots"]] == ["safe", "safe"]
    # The robots are shoal-fish controllers: idle -> swim -> safe, the safe
    # state 4.5 s (+ one control tick) after each last heard the host.
    for s in r["robots"]:
        assert [m for _, m in s["transitions"]] == ["idle", "swim", "safe"]
        t_safe = s["transitions"][-1][0]
        assert s["host_last_heard_ms"] < 4000
        assert s["host_last_heard_ms"] + 4500 < t_safe <= s["host_last_heard_ms"] + 4520
        assert s["t_ms"] == 8000 and not s["host_link_up"]
        assert s["commands"] == 2 and s["cmd_nu"] == 0.5
    msgs, summary = read_mcap(path)
    topics = {c.topic for _, c, _ in msgs}
    assert {"/link/rx", "/events", "/fish_1/telemetry", "/fish_2/telemetry"} <= topics
    schemas = {c.topic: s for s, c, _ in msgs}
    assert schemas["/events"].name == "foxglove.Log"
    assert schemas["/events"].encoding == "protobuf"  # Foxglove's own schema
    assert schemas["/fish_1/telemetry"].name == "shoal.Telemetry"
    json.loads(schemas["/fish_1/telemetry"].data)  # a JSON schema document
    tel = [
        (m.log_time, json.loads(m.data)) for _, c, m in msgs if c.topic == "/fish_1/telemetry"
    ]
    assert len(tel) == 81  # every 100 ms for 8 s, both ends
    t, first = tel[30]  # t = 3.0 s
    assert t == 3_000_000_000
    assert first["timestamp"] == {"sec": 3, "nsec": 0}
    assert set(first) >= {"phase", "nu", "theta", "mode", "cmd_nu"}
    # The frequency the CPG reports follows the commands: ~1 Hz before 3 s, ~2 Hz after.
    by_t = {t: d for t, d in tel}
    assert by_t[2_900_000_000]["nu"] == pytest.approx(1.0, abs=0.01)
    assert by_t[3_900_000_000]["nu"] == pytest.approx(2.0, abs=0.02)
    assert by_t[8_000_000_000]["mode"] == "safe"
    rx = [json.loads(m.data) for _, c, m in msgs if c.topic == "/link/rx"]
    kinds = {p["message"] for p in rx}
    assert {"heartbeat", "ack", "feedback", "phase"} <= kinds
    assert all(bytes.fromhex(p["wire_hex"])[0] == 0 for p in rx)
    from foxglove_schemas_protobuf.Log_pb2 import Log

    logs = [Log.FromString(m.data) for _, c, m in msgs if c.topic == "/events"]
    assert any("mode safe" in e.message for e in logs)
    assert summary is not None and summary.statistics.message_count == len(msgs)
    # Deterministic: the same inputs give the same bytes.
    path2 = tmp_path / "again.mcap"
    link.simulate(
        2,
        8.0,
        seed=3,
        schedule=[(0.5, 1.0, 0.0), (3.0, 2.0, -0.4)],
        loss=0.05,
        host_silent_after=4.0,
        mcap_path=str(path2),
    )
    assert path.read_bytes() == path2.read_bytes()


def test_virtual_robot_over_a_pty():
    with link.RobotLink.virtual(robot=2, heartbeat_ms=200, link_timeout_ms=3000) as r:
        r.set_gait(1.0, 0.2)
        nus = []
        for fb in r.telemetry(duration=60.0):
            nus.append(fb["nu"])
            if abs(fb["nu"] - 1.0) < 0.01 and fb["mode"] == "swim":
                break
        assert abs(nus[-1] - 1.0) < 0.01
        r.set_gait(2.0, 0.0)
        for fb in r.telemetry(duration=60.0):
            if abs(fb["nu"] - 2.0) < 0.01:
                break
        else:
            pytest.fail("frequency never changed")
        with pytest.raises(LinkError):
            r.set_gait(5.0, 0.0)  # outside the transition layer: rejected by the robot
        rtt, offset = r.timesync()
        assert rtt >= 0 and abs(offset) < 60_000
        assert r.link_up
        r.close()  # the host dies
        deadline = time.monotonic() + 60
        while True:
            s = r.robot_status()
            assert s is not None
            if s["mode"] == "safe":
                break
            assert time.monotonic() < deadline, s
            time.sleep(0.05)
        modes = [m for _, m in s["transitions"]]
        assert modes[:2] == ["idle", "swim"] and modes[-1] == "safe"
        # Not before the link time-out (3 s of silence on the robot's clock).
        assert s["transitions"][-1][0] >= s["host_last_heard_ms"] + 3000
        assert not s["host_link_up"] and s["commands"] >= 3
        with pytest.raises(LinkError):
            r.set_gait(1.0, 0.0)  # closed


def test_opening_a_missing_port_is_a_link_error():
    with pytest.raises(LinkError):
        link.RobotLink.open("/dev/does-not-exist-shoal", robot=1)


@pytest.mark.parametrize(
    "call",
    [
        lambda: link.encode("set_gait", nu=float("nan"), x=0.0),
        lambda: link.encode("set_cpg", nu=1.0, r=[float("inf"), 0.1, 0.1], bias=[0, 0]),
        lambda: link.encode([1, 2]),  # type: ignore[arg-type]
        lambda: link.decode(None),  # type: ignore[arg-type]
        lambda: link.decode(5),  # type: ignore[arg-type]
        lambda: link.decode([0, 300]),  # type: ignore[arg-type]
        lambda: link.budget(-1, 14),
        lambda: link.budget(10**20, 14),
        lambda: link.budget(9600, -1),
        lambda: link.budget("9600", 14),  # type: ignore[arg-type]
        lambda: link.simulate(1, 1.0, schedule=[(1.0,)]),  # type: ignore[list-item]
        lambda: link.simulate(1, 1.0, host_silent_after=float("nan")),
        lambda: link.simulate(1, 1.0, host_silent_after=-1.0),
        lambda: link.simulate(1, 1.0, latency_ms=1e300),
        lambda: link.simulate(-1, 1.0),
        lambda: link.RobotLink.virtual(robot=2, epoch=256),
        lambda: link.RobotLink.virtual(robot=2, epoch=-1),
        # Rates the robot (shoal-fish) cannot run: checked before it starts.
        lambda: link.RobotLink.virtual(robot=2, control_hz=0.0),
        lambda: link.RobotLink.virtual(robot=2, control_hz=float("nan")),
        lambda: link.RobotLink.virtual(robot=2, feedback_hz=100.0),
        lambda: link.RobotLink.virtual(robot=2, phase_hz=-1.0),
        lambda: link.RobotLink.virtual(robot=2, heartbeat_ms=2**33),
        lambda: link.simulate(1, 1.0, feedback_hz=60.0),
        lambda: link.simulate(1, 1.0, phase_hz=float("inf")),
    ],
)
def test_bad_input_is_a_shoal_value_error(call: Any) -> None:
    """Regression (audit): these raised TypeError / OverflowError /
    IndexError, a JSON parser message, or silently ran (NaN silence time)."""
    with pytest.raises(ParameterError):
        call()


def test_nan_field_names_the_field() -> None:
    with pytest.raises(ParameterError, match="'nu'"):
        link.encode("set_gait", nu=float("nan"), x=0.0)


def test_unknown_field_is_an_error_naming_it() -> None:
    """Regression: a misspelt field used to be ignored (its default used)."""
    with pytest.raises(ParameterError, match='"bogus"'):
        link.encode("set_gait", nu=1.0, x=0.0, bogus=3)
    with pytest.raises(ParameterError, match='"sqe"'):
        link.encode({"sqe": 1, "message": {"type": "stop"}})
