"""Tests of shoal.fish: the on-board controller scripted from Python gives
the same numbers as shoal-cpg (bit for bit in float64), talks the link
protocol (a SET_GAIT frame in, its ACK and FEEDBACK out), goes safe on link
loss and rejects bad settings with ParameterError."""

from __future__ import annotations

import numpy as np
import pytest

from shoal import cpg, link
from shoal.errors import ParameterError, ParseError
from shoal.fish import FishController

PERIOD_US = 20_000


def frames(data: bytes) -> list[dict]:
    """Splits wire bytes at the zero delimiters and decodes every frame."""
    out = []
    for chunk in data.split(b"\x00"):
        if chunk:
            out.append(link.decode(b"\x00" + chunk + b"\x00"))
    return out


def test_angles_are_bit_identical_to_the_linear_cpg() -> None:
    layer = cpg.TransitionLayer()
    lo = layer.freq_range[0]
    idle = layer.command(lo, 0.0)
    ref = cpg.LinearCpg(lo, [0.0, 0.0, 0.0], idle["biases"], idle["offsets"])
    fish = FishController(1)
    for k in range(1, 201):
        ref.step(PERIOD_US * 1e-6)
        angles, _ = fish.tick(k * PERIOD_US)
        np.testing.assert_array_equal(angles, ref.theta)
        if k == 20:
            assert fish.command_gait(1.5, 0.2) == "accepted"
            c = layer.command(1.5, 0.2)
            ref.set_command(c["freq"], c["amplitudes"], c["biases"], c["offsets"])
    s = fish.status()
    assert s["mode"] == "swim"
    assert abs(s["nu"] - 1.5) < 1e-6


def test_a_set_gait_frame_is_applied_acknowledged_and_fed_back() -> None:
    fish = FishController(3, feedback_period_us=100_000)
    cmd = link.encode("set_gait", nu=2.0, x=-0.3, src=0, dst=3, seq=5, epoch=7)
    out = b""
    for k in range(1, 101):
        _, tx = fish.tick(k * PERIOD_US, cmd if k == 1 else None)
        out += tx
    got = frames(out)
    acks = [p for p in got if p["message"]["type"] == "ack"]
    assert len(acks) == 1
    assert acks[0]["message"]["seq"] == 5 and acks[0]["message"]["result"] == "accepted"
    assert acks[0]["dst"] == 0 and acks[0]["src"] == 3
    fb = [p["message"] for p in got if p["message"]["type"] == "feedback"]
    assert len(fb) >= 19
    assert abs(fb[-1]["nu"] - 2.0) < 0.01
    assert fish.status()["cmd_x"] == pytest.approx(-0.3)
    # A duplicate of the command is re-acknowledged, not re-applied.
    _, tx = fish.tick(101 * PERIOD_US, cmd)
    again = [p for p in frames(tx) if p["message"]["type"] == "ack"]
    assert len(again) == 1
    assert fish.status()["link"]["duplicates"] == 1


def test_link_loss_leads_to_the_safe_gait() -> None:
    fish = FishController(2, link_timeout_ms=1000, heartbeat_ms=200, safe=(1.0, 0.0))
    hb = link.encode("heartbeat", mode="host", status=0, battery=0.0, rx_errors=0, src=0, dst=255)
    fish.tick(PERIOD_US, hb)
    modes = []
    for k in range(2, 80):
        fish.tick(k * PERIOD_US)
        modes.append(fish.status()["mode"])
    assert modes[-1] == "safe"
    first = modes.index("safe") + 2
    # Heard at 20 ms; safe once the silence exceeds 1 s (at 1.04 s).
    assert first * PERIOD_US == 1_040_000
    assert fish.status()["cmd_nu"] == 1.0


@pytest.mark.parametrize(
    "kw",
    [
        {"id": 255},
        {"id": 1, "host": 1},
        {"id": 1, "control_period_us": 0},
        {"id": 1, "battery_v": float("nan")},
        {"id": 1, "safe": (9.0, 0.0)},
        {"id": 1, "phase_bits": 0},
        {"id": 1, "link_timeout_ms": 10, "heartbeat_ms": 100},
    ],
)
def test_bad_settings_raise_parameter_error(kw: dict) -> None:
    with pytest.raises(ParameterError):
        FishController(**kw)


def test_bad_setters_and_table() -> None:
    fish = FishController(1)
    with pytest.raises(ParameterError):
        fish.set_coupling(-1.0, [2])
    with pytest.raises(ParameterError):
        fish.set_coupling(1.0, list(range(2, 10)))
    with pytest.raises(ParameterError):
        fish.set_battery(float("inf"))
    with pytest.raises(ParameterError):
        fish.shift_phases(float("nan"))
    assert fish.command_gait(float("nan"), 0.0) == "rejected"
    with pytest.raises(ParseError):
        FishController(1, speed_table="not = [toml")
    # Garbage bytes are counted, never raised.
    fish.tick(PERIOD_US, bytes(range(256)) * 3)
    assert fish.status()["link"]["decode_errors"] > 0


def test_lagged_coupling_locks_two_fish_at_the_lag() -> None:
    """Two fish exchanging PHASE frames lock phi_2 - phi_1 at the lag they
    are given (issue 18); lags of pi are eq. (4.9), tick for tick."""

    def run(couple) -> list[FishController]:
        fishes = [
            FishController(i, phase_period_us=100_000, phase_offset_us=(i - 1) * 20_000)
            for i in (1, 2)
        ]
        for f, p in zip(fishes, (0.2, 2.0)):
            f.shift_phases(p)
            assert f.command_gait(1.0, 0.0) == "accepted"
        couple(fishes)
        air = b""
        for k in range(1, 1501):
            rx, air = air, b""
            for f in fishes:
                _, tx = f.tick(k * PERIOD_US, rx)
                air += tx
        return fishes

    lag = 0.9
    a, b = run(lambda f: (f[0].set_lagged_coupling(1.5, [2], [lag], 0),
                          f[1].set_lagged_coupling(1.5, [1], [-lag], 0)))
    err = (b.status()["phase"] - a.status()["phase"] - lag + np.pi) % (2 * np.pi) - np.pi
    assert abs(err) < 0.05
    assert a.lags() == pytest.approx([lag], abs=1e-15)
    p, q = run(lambda f: (f[0].set_coupling(1.5, [2], 0), f[1].set_coupling(1.5, [1], 0)))
    r, s = run(lambda f: (f[0].set_lagged_coupling(1.5, [2], [np.pi], 0),
                          f[1].set_lagged_coupling(1.5, [1], [np.pi], 0)))
    assert p.status() == r.status() and q.status() == s.status()
    with pytest.raises(ParameterError):
        a.set_lagged_coupling(1.5, [2], [0.1, 0.2])
    with pytest.raises(ParameterError):
        a.set_lagged_coupling(1.5, [2], [float("nan")])


def test_heading_hold_steers_from_the_heading_input_and_set_heading_frames() -> None:
    fish = FishController(1)
    assert fish.status()["heading_hold"] is False
    assert fish.command_gait(1.0, 0.2) == "accepted"
    with pytest.raises(ParameterError):
        fish.set_heading(float("nan"))
    with pytest.raises(ParameterError):
        fish.set_heading_hold(0.0, 0.0)
    with pytest.raises(ParameterError):
        fish.set_heading_hold(0.0, 1.0, limit=2.0)
    # Heading -3 rad, target 3 rad: the short way is clockwise through pi,
    # error 6 - 2 pi, so the offset is positive (turn right).
    fish.set_heading(-3.0)
    fish.set_heading_hold(3.0, 1.0)
    fish.tick(PERIOD_US)
    s = fish.status()
    assert s["heading_hold"] is True
    assert s["heading_error"] == pytest.approx(6.0 - 2.0 * np.pi, abs=1e-12)
    assert s["steer_x"] == pytest.approx(2.0 * np.pi - 6.0, abs=1e-12)
    assert s["cmd_x"] == pytest.approx(0.2)
    fish.clear_heading_hold()
    assert fish.status()["heading_hold"] is False
    # The same hold from the host: a SET_HEADING frame, acknowledged.
    wire = link.encode("set_heading", hold=True, target=3.0, gain=1.0, limit=1.0, src=0, dst=1, seq=5)
    _, tx = fish.tick(2 * PERIOD_US, wire)
    acks = [f for f in frames(tx) if f["message"]["type"] == "ack"]
    assert acks and acks[0]["message"]["result"] == "accepted"
    assert fish.status()["heading_hold"] is True
