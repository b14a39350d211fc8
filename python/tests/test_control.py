"""Tests of shoal.control: scenario files load (and bad ones raise the right
error with the file and line), the Rust controllers stepped from Python on
synthetic camera frames emit the commands and events of docs/control.md,
and bad frames raise ParameterError naming the field."""

from __future__ import annotations

import _thread
import json
import math
import os
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import pytest

from shoal import control
from shoal.control import Controller, Scenario
from shoal.errors import LinkError, ParameterError, ParseError
from shoal.fish import FishController

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios" / "control"
FRAME_US = 40_000  # the camera's 25 Hz


def fish(fid: int, x: float, y: float, heading: float = 0.0, speed: float = 0.0) -> Dict[str, Any]:
    return {"id": fid, "x": x, "y": y, "heading": heading, "speed": speed}


def frame(t_us: int, fishes: List[Dict[str, Any]], obstacle: Optional[Dict[str, float]] = None) -> Dict[str, Any]:
    return {"t_us": t_us, "fish": fishes, "obstacle": obstacle}


def by_fish(commands: List[Dict[str, Any]]) -> Dict[int, Dict[str, Any]]:
    out: Dict[int, Dict[str, Any]] = {}
    for c in commands:
        assert c["fish"] not in out, commands
        out[c["fish"]] = c
    return out


def toml_load(path: Path) -> Dict[str, Any]:
    if sys.version_info < (3, 11):
        pytest.skip("tomllib needs Python 3.11")
    import tomllib

    with open(path, "rb") as f:
        return tomllib.load(f)


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_scenario_loads_and_builds(path: Path) -> None:
    sc = Scenario.load(path)
    assert sc.controller_name == path.stem.split("_")[0]
    assert sc.addresses and all(1 <= a <= 254 for a in sc.addresses)
    assert sc.rate_hz == 25.0
    # str paths work too, and the TOML round trip gives the same scenario.
    again = Scenario.from_toml(sc.to_toml())
    assert again.to_toml() == sc.to_toml()
    assert Scenario.load(str(path)).addresses == sc.addresses
    ctl = sc.controller()
    assert isinstance(ctl, Controller)
    assert ctl.name == sc.controller_name
    assert not ctl.done
    assert isinstance(ctl.summary(), dict)


def test_the_module_exports() -> None:
    assert control.__all__ == ["Controller", "PyController", "Scenario", "Setup", "run"]
    assert "Scenario.load" in (control.__doc__ or "")


def test_goto_steers_toward_the_target_at_cruise_nu() -> None:
    path = SCENARIOS / "goto.toml"
    spec = toml_load(path)
    cruise = spec["controller"]["goto"]["law"]["nu"]
    targets = {t["fish"]: t for t in spec["controller"]["goto"]["target"]}
    ctl = Scenario.load(path).controller()
    # Both fish at the far (x = 0.4) end facing +x: fish 1's target
    # (2.2, 1.4) is to its left (X < 0), fish 2's (2.2, 0.6) to its right.
    poses = {1: (0.4, 0.5, 0.0), 2: (0.4, 1.5, 0.0)}
    for k in range(5):
        cmds = by_fish(ctl.step(frame(k * FRAME_US, [fish(i, *p) for i, p in poses.items()])))
        assert set(cmds) == {1, 2}
        for i, (x, y, h) in poses.items():
            c = cmds[i]
            assert c["type"] == "gait", c
            assert c["nu"] == cruise
            t = targets[i]
            # Bearing error to the target: > 0 means the target is to the
            # left, which needs X < 0 (X > 0 turns right).
            err = math.atan2(t["y"] - y, t["x"] - x) - h
            assert err != 0.0
            assert math.copysign(1.0, c["x"]) == -math.copysign(1.0, err), (i, c, err)
            assert abs(c["x"]) <= 1.0
    assert not ctl.done
    # The same fish facing -x (target behind it, on its right for fish 1):
    # the turn reverses sign.
    ctl = Scenario.load(path).controller()
    cmds = by_fish(ctl.step(frame(0, [fish(1, 0.4, 0.5, math.pi - 0.2), fish(2, 0.4, 1.5, math.pi + 0.2)])))
    assert cmds[1]["x"] > 0.0 and cmds[2]["x"] < 0.0, cmds
    # A fish the camera does not see gets no command.
    ctl = Scenario.load(path).controller()
    cmds = by_fish(ctl.step(frame(0, [fish(1, 0.4, 0.5)])))
    assert set(cmds) == {1}


def test_goto_holds_and_ends_at_the_target() -> None:
    spec = toml_load(SCENARIOS / "goto.toml")
    law = spec["controller"]["goto"]["law"]
    targets = spec["controller"]["goto"]["target"]
    ctl = Scenario.load(SCENARIOS / "goto.toml").controller()
    fishes = [fish(t["fish"], t["x"], t["y"], t["heading"]) for t in targets]
    n = int(law["hold_s"] * 25) + 2
    events = []
    for k in range(n):
        cmds = ctl.step(frame(k * FRAME_US, fishes))
        assert all(c == {"fish": c["fish"], "type": "stop"} for c in cmds), cmds
        events += ctl.take_events()
    assert ctl.done
    assert sorted(e["fish"] for e in events if e["kind"] == "arrived") == [1, 2]
    assert ctl.take_events() == []
    s = ctl.summary()
    assert isinstance(s, dict)


def test_the_fig_3_5_sequence_follows_its_steps() -> None:
    path = SCENARIOS / "sequence_fig35.toml"
    spec = toml_load(path)["controller"]["sequence"]
    steps = spec["step"]
    duration = spec["duration"]
    ctl = Scenario.load(path).controller()
    t0 = 5_000_000  # any clock: the sequence counts from the first frame
    labels = []
    k = 0
    while True:
        t = k * FRAME_US * 1e-6
        cmds = ctl.step(frame(t0 + k * FRAME_US, [fish(1, 1.5, 1.0)]))
        assert [c["fish"] for c in cmds] == [1]
        c = cmds[0]
        if t >= duration:
            assert c["type"] == "stop" and ctl.done
            break
        step = [s for s in steps if s["t"] <= t + 1e-9][-1]
        assert c == {"fish": 1, "type": "gait", "nu": step["nu"], "x": step["x"]}, (t, c)
        assert not ctl.done
        labels += [e["text"] for e in ctl.take_events() if e["kind"] == "command"]
        k += 1
    assert k == round(duration / (FRAME_US * 1e-6))
    assert [l.split(":")[0] for l in labels] == [s["label"] for s in steps]


def obstacle_frames(
    ctl: Controller, spec: Dict[str, Any], seconds: float, start_us: int = 0
) -> List[Dict[str, Any]]:
    """Steps the obstacle task from `start_us` with every fish still at its
    start pose and the obstacle in its gap; returns the events."""
    fishes = [fish(f["address"], f["start"]["x"], f["start"]["y"]) for f in spec["fish"]]
    ob = {"x": 1.5, "y": 1.0, "heading": math.pi / 2}
    events: List[Dict[str, Any]] = []
    for k in range(round(seconds * 25)):
        cmds = ctl.step(frame(start_us + k * FRAME_US, fishes, ob))
        assert {c["fish"] for c in cmds} <= {f["id"] for f in fishes}
        events += ctl.take_events()
    return events


def test_the_obstacle_task_assigns_roles() -> None:
    path = SCENARIOS / "obstacle.toml"
    spec = toml_load(path)
    ctl = Scenario.load(path).controller()
    events = obstacle_frames(ctl, spec, 2.0)
    kinds = [e["kind"] for e in events]
    assert kinds[0] == "task_start", kinds
    roles = {e["fish"]: e["kind"] for e in events if e["kind"] in ("initiator", "follower", "free_rider")}
    assert sorted(roles) == [f["address"] for f in spec["fish"]], events
    assert list(roles.values()).count("initiator") == 1
    assert all(isinstance(e["t_us"], int) and e["text"] for e in events)
    # The same seed gives the same roles.
    again = obstacle_frames(Scenario.load(path).controller(), spec, 2.0)
    assert again == events
    # Cooperators (initiator, followers) push at push_freq, free riders stop.
    params = spec["controller"]["obstacle"]
    fishes = [fish(f["address"], f["start"]["x"], f["start"]["y"]) for f in spec["fish"]]
    cmds = by_fish(ctl.step(frame(50 * FRAME_US, fishes, {"x": 1.5, "y": 1.0, "heading": math.pi / 2})))
    for fid, role in roles.items():
        if role == "free_rider":
            assert cmds[fid] == {"fish": fid, "type": "stop"}
        else:
            assert cmds[fid]["type"] == "gait" and cmds[fid]["nu"] == params["push_freq"], cmds[fid]
    # Nobody moves the obstacle: the task times out at the limit, then the
    # controller waits for next_task.
    more = obstacle_frames(ctl, spec, params["time_limit"], start_us=51 * FRAME_US)
    timeouts = [e for e in more if e["kind"] == "timeout"]
    assert len(timeouts) == 1 and timeouts[0]["t_us"] == round(params["time_limit"] * 1e6), more
    assert timeouts[0]["fish"] == next(f for f, r in roles.items() if r == "initiator")
    s = ctl.summary()
    assert s["tasks_done"] == 1 and s["success_rate"] == 0.0 and s["state"] == "awaiting_reset", s
    assert ctl.next_task()
    # next_task is the obstacle controller's only.
    assert not Scenario.load(SCENARIOS / "goto.toml").controller().next_task()


GOTO_TEXT = (SCENARIOS / "goto.toml").read_text()


def test_bad_files_raise_parse_or_parameter_errors() -> None:
    # An unknown key: ParseError at its line.
    text = GOTO_TEXT.replace("[controller.goto]\n", "[controller.goto]\nlookahead = 0.5\n")
    line = text.splitlines().index("lookahead = 0.5") + 1
    with pytest.raises(ParseError, match=rf"^my\.toml:{line}:1:.*lookahead"):
        Scenario.from_toml(text, "my.toml")
    # Malformed TOML.
    with pytest.raises(ParseError, match=r"^<string>:\d+:\d+:"):
        Scenario.from_toml("[[fish]\naddress = 1\n")
    # Out of range: ParameterError naming the field and its line.
    text = GOTO_TEXT.replace("nu = 1.5 ", "nu = 9.0 ")
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("nu = 9.0"))
    with pytest.raises(ParameterError, match=rf"^g\.toml:{line}:1: invalid `controller\.goto\.law\.nu`"):
        Scenario.from_toml(text, "g.toml")
    with pytest.raises(ParameterError, match="appears twice"):
        Scenario.from_toml(GOTO_TEXT.replace("address = 2", "address = 1"))
    # Files: the path in the message; a missing file is a ParseError.
    with pytest.raises(ParseError, match="nonexistent"):
        Scenario.load("/nonexistent/x.toml")


def test_bad_frames_raise_parameter_errors_naming_the_field(tmp_path: Path) -> None:
    ctl = Scenario.load(SCENARIOS / "goto.toml").controller()
    good = fish(1, 0.4, 0.5)
    cases = [
        ("not a frame", r"`frame`: must be a dict"),
        ({"fish": [good]}, r"`frame\.t_us`: is missing"),
        ({"t_us": -1, "fish": [good]}, r"`frame\.t_us`"),
        ({"t_us": 1.5, "fish": [good]}, r"`frame\.t_us`"),
        ({"t_us": 0}, r"`frame\.fish`: is missing"),
        ({"t_us": 0, "fish": good}, r"`frame\.fish`: must be a list"),
        ({"t_us": 0, "fish": [good], "extra": 1}, r"`frame`: unknown key"),
        (frame(0, [good, {**good, "id": 0}]), r"`frame\.fish\[1\]\.id`"),
        (frame(0, [{**good, "id": 255}]), r"`frame\.fish\[0\]\.id`"),
        (frame(0, [{**good, "id": "1"}]), r"`frame\.fish\[0\]\.id`"),
        (frame(0, [good, good]), r"`frame\.fish\[1\]\.id`: fish 1 appears twice"),
        (frame(0, [{**good, "x": float("nan")}]), r"`frame\.fish\[0\]\.x`: must be finite"),
        (frame(0, [{**good, "heading": float("inf")}]), r"`frame\.fish\[0\]\.heading`"),
        (frame(0, [{**good, "speed": "fast"}]), r"`frame\.fish\[0\]\.speed`: must be a number"),
        (frame(0, [{"id": 1, "x": 0.4, "heading": 0.0}]), r"`frame\.fish\[0\]\.y`: is missing"),
        (frame(0, [{**good, "z": 0.0}]), r"`frame\.fish\[0\]`: unknown key"),
        (frame(0, [good], {"x": 1.0, "y": float("-inf"), "heading": 0.0}), r"`frame\.obstacle\.y`"),
        (frame(0, [good], {"x": 1.0, "y": 1.0}), r"`frame\.obstacle\.heading`: is missing"),
    ]
    for bad, msg in cases:
        with pytest.raises(ParameterError, match=msg):
            ctl.step(bad)  # type: ignore[arg-type]
    # A bad frame changes nothing: the controller still runs.
    assert ctl.step(frame(0, [good]))[0]["type"] == "gait"
    # speed and obstacle are optional.
    ctl.step({"t_us": FRAME_US, "fish": [{"id": 1, "x": 0.4, "y": 0.5, "heading": 0.0}]})


def test_obstacle_step_cost() -> None:
    spec = toml_load(SCENARIOS / "obstacle.toml")
    ctl = Scenario.load(SCENARIOS / "obstacle.toml").controller()
    fishes = [fish(f["address"], f["start"]["x"], f["start"]["y"]) for f in spec["fish"]]
    ob = {"x": 1.5, "y": 1.0, "heading": math.pi / 2}
    frames = [frame(k * FRAME_US, fishes, ob) for k in range(1000)]
    t = time.perf_counter()
    for f in frames:
        ctl.step(f)
    us = (time.perf_counter() - t) / len(frames) * 1e6
    print(f"\nobstacle controller (5 fish) from Python: {us:.2f} µs/step")
    assert us > 0.0


# ---- run: the real-time loop -------------------------------------------

ONE_FISH = """
[[fish]]
address = 1
[arena]
length = 3.0
width = 2.0
[controller.goto]
timeout = 60.0
[controller.goto.law]
nu = 1.5
[[controller.goto.target]]
fish = 1
x = 2.2
y = 1.4
"""


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port: int = s.getsockname()[1]
    s.close()
    return port


class Peers:
    """A 25 Hz UDP pose feed of fish 1 at (0.4, 0.5) facing +x, and
    optionally shoal-fish's on-board program serving a pseudo-terminal (a
    `shoal robot` in Python, ticked every 20 ms)."""

    def __init__(self, robot: bool) -> None:
        self.port = free_udp_port()
        self.stop = threading.Event()
        self.seen: List[tuple] = []
        self.threads = [threading.Thread(target=self._poses, daemon=True)]
        self.tty: Optional[str] = None
        if robot:
            import tty

            self.master, self.slave = os.openpty()
            tty.setraw(self.slave)
            self.tty = os.ttyname(self.slave)
            self.threads.append(threading.Thread(target=self._robot, daemon=True))
        for t in self.threads:
            t.start()

    def _poses(self) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k = 0
        while not self.stop.is_set():
            d = {"v": 1, "t_us": k * FRAME_US, "fish": [{"id": 1, "x": 0.4, "y": 0.5, "heading": 0.0}]}
            s.sendto(json.dumps(d).encode(), ("127.0.0.1", self.port))
            k += 1
            time.sleep(FRAME_US * 1e-6)
        s.close()

    def _robot(self) -> None:
        os.set_blocking(self.master, False)
        f = FishController(1)
        t0 = time.monotonic()
        while not self.stop.is_set():
            try:
                rx = os.read(self.master, 4096)
            except OSError:  # BlockingIOError: nothing to read
                rx = b""
            _, tx = f.tick(int((time.monotonic() - t0) * 1e6), rx)
            if tx:
                os.write(self.master, tx)
            st = f.status()
            self.seen.append((st["mode"], st["cmd_nu"], st["cmd_x"]))
            time.sleep(0.02)

    def close(self) -> None:
        time.sleep(0.1)  # the robot's last ticks after the STOP
        self.stop.set()
        for t in self.threads:
            t.join()
        if self.tty is not None:
            os.close(self.master)
            os.close(self.slave)


def test_run_dry_on_a_udp_feed() -> None:
    peers = Peers(robot=False)
    try:
        t = time.monotonic()
        r = control.run(Scenario.from_toml(ONE_FISH), poses=f"udp://127.0.0.1:{peers.port}", duration=1.0)
        assert 0.9 < time.monotonic() - t < 3.0
    finally:
        peers.close()
    assert r["schema_version"] == 1
    lp = r["loop"]
    assert lp["end"] == "max_duration" and lp["controller_name"] == "goto"
    assert 10 <= lp["cycles"] <= 30 and lp["frames"] >= 10, lp
    assert lp["commands"] >= 10 and lp["poses"]["rejected"] == {}
    assert lp["stop"]["acknowledged"] == [1]
    assert r["controller"]["fish"][0]["phase"] == "approach"
    print(f"\nloop latency p50 {lp['latency']['p50_us']} us, controller cost p50 {lp['controller_cost']['p50_us']} us")


def test_run_drives_a_fish_over_a_pseudo_terminal(tmp_path: Path) -> None:
    scenario = tmp_path / "one.toml"
    scenario.write_text(ONE_FISH)
    peers = Peers(robot=True)
    log = tmp_path / "run.mcap"
    try:
        r = control.run(scenario, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty, log=log, duration=1.5)
    finally:
        peers.close()
    # The fish swam at the cruise nu turning left (its target is to its
    # left), then got STOP, acknowledged.
    assert ("swim", 1.5, -1.0) in peers.seen, sorted(set(peers.seen))
    assert peers.seen[-1][0] == "idle"
    lp = r["loop"]
    assert lp["stop"]["acknowledged"] == [1] and lp["stop"]["unacknowledged"] == []
    link = lp["link"][0]
    assert link["fish"] == 1 and link["acks_accepted"] >= 2 and link["last_command_accepted"] is True
    assert log.stat().st_size > 0


def test_ctrl_c_stops_the_loop_and_every_fish() -> None:
    peers = Peers(robot=True)
    timer = threading.Timer(0.8, _thread.interrupt_main)
    timer.start()
    t = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            control.run(Scenario.from_toml(ONE_FISH), poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty)
        assert time.monotonic() - t < 3.0
    finally:
        timer.cancel()
        peers.close()
    assert ("swim", 1.5, -1.0) in peers.seen
    assert peers.seen[-1][0] == "idle"


def test_run_rejects_bad_settings_before_anything_moves() -> None:
    sc = Scenario.from_toml(ONE_FISH)
    with pytest.raises(ParameterError, match="udp://HOST:PORT or mcap:FILE"):
        control.run(sc, poses="tcp://127.0.0.1:1")
    with pytest.raises(ParameterError, match="duration"):
        control.run(sc, poses="udp://127.0.0.1:0", duration=-1.0)
    with pytest.raises(LinkError, match="/nonexistent/ttyX"):
        control.run(sc, poses="udp://127.0.0.1:0", radio="/nonexistent/ttyX")
    with pytest.raises(ParameterError, match="ADDR=DEVICE"):
        control.run(sc, poses="udp://127.0.0.1:0", radio="1=/dev/null,2")
    with pytest.raises(LinkError):
        control.run(sc, poses="mcap:/nonexistent/run.mcap")
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    try:
        with pytest.raises(LinkError, match="bind"):
            control.run(sc, poses=f"udp://127.0.0.1:{busy.getsockname()[1]}")
    finally:
        busy.close()


# ---- a host controller written in Python (run with controller=) ---------

from shoal.control import PyController, Setup  # noqa: E402


def protocol_grid(nu: float, x: float) -> Dict[str, float]:
    """nu and X rounded to the radio's units (1 mHz, 1e-4 rad), so that the
    fish's dequantized command equals what the controller sent."""
    return {"nu": round(nu, 3), "x": round(x, 4)}


class GoToPy(PyController):
    """A go-to written in Python: each fish steers at `nu` toward its
    target, X = clamp(-gain * bearing error, +-1) (X > 0 turns right),
    STOP within `tolerance`. `switch` maps a step index to new targets;
    `done_at` ends the run at that step. Records what it got and sent."""

    def __init__(
        self,
        targets: Dict[int, tuple],
        nu: float = 1.25,
        gain: float = 1.5,
        tolerance: float = 0.1,
        switch: Optional[Dict[int, Dict[int, tuple]]] = None,
        done_at: Optional[int] = None,
    ) -> None:
        self.targets = dict(targets)
        self.nu, self.gain, self.tolerance = nu, gain, tolerance
        self.switch = switch or {}
        self.done_at = done_at
        self.calls = 0
        self.frames: List[Dict[str, Any]] = []
        self.links: List[List[Dict[str, Any]]] = []
        self.sent: List[List[Dict[str, Any]]] = []
        self._events: List[Dict[str, Any]] = []

    def step(self, frame: Dict[str, Any], link: List[Dict[str, Any]]) -> Any:
        k = self.calls
        self.calls += 1
        if k in self.switch:
            self.targets.update(self.switch[k])
            self._events.append({"kind": "target", "text": f"new targets at step {k}"})
        self.frames.append(frame)
        self.links.append(link)
        cmds = []
        for f in frame["fish"]:
            tx, ty = self.targets[f["id"]]
            dx, dy = tx - f["x"], ty - f["y"]
            if math.hypot(dx, dy) <= self.tolerance:
                cmds.append({"fish": f["id"], "type": "stop"})
                continue
            err = math.atan2(dy, dx) - f["heading"]
            err = (err + math.pi) % (2 * math.pi) - math.pi
            x = max(-1.0, min(1.0, -self.gain * err))
            cmds.append({"fish": f["id"], "type": "gait", **protocol_grid(self.nu, x)})
        self.sent.append(cmds)
        if self.done_at is not None and k >= self.done_at:
            return cmds, True
        return cmds

    def events(self) -> List[Dict[str, Any]]:
        out, self._events = self._events, []
        return out

    def summary(self) -> Any:
        return {"calls": self.calls, "targets": {str(k): list(v) for k, v in self.targets.items()}}


LEFT = (2.2, 1.4)  # from (0.4, 0.5) facing +x: to the fish's left, X < 0
RIGHT = (2.2, 0.1)  # to its right, X > 0


def swam(peers: "Peers", cmd: Dict[str, Any]) -> bool:
    return ("swim", cmd["nu"], cmd["x"]) in peers.seen


def test_a_python_controller_drives_a_fish_over_a_pseudo_terminal(tmp_path: Path) -> None:
    peers = Peers(robot=True)
    log = tmp_path / "py.mcap"
    ctl = GoToPy({1: LEFT}, switch={15: {1: RIGHT}})
    try:
        r = control.run(
            Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty, log=log, duration=1.5
        )
    finally:
        peers.close()
    first, second = ctl.sent[0][0], ctl.sent[-1][0]
    assert first["x"] < 0.0 < second["x"], (first, second)
    # Both commands reached the fish exactly (nu and X as Python sent them),
    # and the run ended with STOP, acknowledged.
    assert swam(peers, first) and swam(peers, second), sorted(set(peers.seen))
    assert peers.seen[-1][0] == "idle"
    lp = r["loop"]
    assert lp["controller_name"] == "python" and lp["end"] == "max_duration"
    assert lp["stop"]["acknowledged"] == [1] and lp["stop"]["unacknowledged"] == []
    assert lp["frames"] == ctl.calls >= 20 and lp["commands"] == ctl.calls
    assert lp["controller_events"] == 1
    # The frames and the link as dicts; the link says the commands were accepted.
    f = ctl.frames[0]
    assert set(f) == {"t_us", "fish", "obstacle"} and f["obstacle"] is None
    assert f["fish"] == [{"id": 1, "x": 0.4, "y": 0.5, "heading": 0.0, "speed": 0.0}]
    assert [set(l[0]) for l in ctl.links[:1]] == [{"fish", "link_up", "last_command_accepted", "safe"}]
    assert ctl.links[-1][0]["fish"] == 1 and ctl.links[-1][0]["last_command_accepted"] is True
    # summary() is the report's controller; the cost is per step.
    assert r["controller"] == ctl.summary()
    assert r["python_cost"]["total"]["count"] == ctl.calls
    # The event is in the log.
    sys.path.insert(0, str(Path(__file__).parent))
    from test_link import read_mcap

    messages, _ = read_mcap(log)
    events = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/control/events"]
    assert [e["kind"] for e in events] == ["target"], events


def test_done_ends_the_run_with_every_fish_stopped() -> None:
    peers = Peers(robot=True)
    ctl = GoToPy({1: LEFT}, done_at=10)
    t = time.monotonic()
    try:
        r = control.run(Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty, duration=30.0)
        elapsed = time.monotonic() - t
    finally:
        peers.close()
    assert ctl.calls == 11 and elapsed < 5.0, (ctl.calls, elapsed)
    lp = r["loop"]
    assert lp["end"] == "done" and lp["stop"]["acknowledged"] == [1]
    assert swam(peers, ctl.sent[-1][0]) and peers.seen[-1][0] == "idle"


class Boom(Exception):
    pass


class Failing(GoToPy):
    """GoToPy whose step `at` misbehaves: raises, or returns `value`."""

    def __init__(self, at: int, value: Any = None, raises: bool = False) -> None:
        super().__init__({1: LEFT})
        self.at, self.value, self.raises = at, value, raises

    def step(self, frame: Dict[str, Any], link: List[Dict[str, Any]]) -> Any:
        if self.calls == self.at:
            self.calls += 1
            if self.raises:
                raise Boom(f"boom at t_us {frame['t_us']}")
            return self.value
        return super().step(frame, link)


def test_an_exception_in_step_stops_every_fish_and_is_raised_again(tmp_path: Path) -> None:
    peers = Peers(robot=True)
    log = tmp_path / "boom.mcap"
    ctl = Failing(at=12, raises=True)
    try:
        with pytest.raises(Boom, match="boom at t_us") as info:
            control.run(
                Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty, log=log, duration=30.0
            )
    finally:
        peers.close()
    # The step is never called again; the fish swam, then got STOP.
    assert ctl.calls == 13
    assert swam(peers, ctl.sent[-1][0]) and peers.seen[-1][0] == "idle"
    # The same exception, its traceback through Failing.step kept.
    import traceback

    frames = traceback.extract_tb(info.value.__traceback__)
    assert [f.name for f in frames][-1] == "step" and frames[-1].filename == __file__, frames
    assert "raise Boom" in (frames[-1].line or "")
    if sys.version_info >= (3, 11):
        (note,) = info.value.__notes__
        assert "step() of step 12 (frame t_us" in note and "acknowledged by [1], not by []" in note, note
    # The log is closed and readable, with the failure and the stop in it.
    sys.path.insert(0, str(Path(__file__).parent))
    from test_link import read_mcap

    messages, _ = read_mcap(log)
    events = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/control/events"]
    assert [e["kind"] for e in events] == ["python_error"] and "Boom" in events[0]["text"], events
    report = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/control/report"]
    assert report[0]["end"] == "stopped" and report[0]["stop"]["acknowledged"] == [1]


GAIT = {"fish": 1, "type": "gait", "nu": 1.0, "x": 0.0}
BAD_RETURNS = [
    (None, r"`step\(\)`: must return a list of command dicts or a \(list, bool\) tuple, got NoneType"),
    (GAIT, r"`step\(\)`: must return a list .* got dict"),
    ((GAIT,), r"`step\(\)`: must return a list .* got tuple"),
    ([GAIT], None),  # a good step: the control case
    ([{**GAIT, "fish": 9}], r"`commands\[0\]\.fish`: fish 9 is not one of the setup's fish \[1\]"),
    ([{**GAIT, "fish": "1"}], r"`commands\[0\]\.fish`: must be an integer, got str"),
    ([{**GAIT, "nu": float("nan")}], r"`commands\[0\]\.nu`: must be in \[0\.5, 3\] Hz, got NaN"),
    ([{**GAIT, "nu": 0.0}], r"`commands\[0\]\.nu`: must be in \[0\.5, 3\] Hz, got 0"),
    ([{**GAIT, "x": float("inf")}], r"`commands\[0\]\.x`: must be in \[-1, 1\] rad, got inf"),
    ([{**GAIT, "x": 1.5}], r"`commands\[0\]\.x`: must be in \[-1, 1\] rad, got 1\.5"),
    ([{**GAIT, "nu": "fast"}], r"`commands\[0\]\.nu`: must be a number, got str"),
    ([{**GAIT, "nu": True}], r"`commands\[0\]\.nu`: must be a number, got bool"),
    ([{"fish": 1, "type": "gait", "nu": 1.0}], r"`commands\[0\]\.x`: is missing"),
    ([{"type": "stop"}], r"`commands\[0\]\.fish`: is missing"),
    ([{"fish": 1}], r"`commands\[0\]\.type`: is missing"),
    ([{**GAIT, "type": "swim"}], r"`commands\[0\]\.type`: must be \"gait\" or \"stop\", got 'swim'"),
    ([{**GAIT, "speed": 1.0}], r"`commands\[0\]`: unknown key 'speed'"),
    ([{"fish": 1, "type": "stop", "nu": 1.0}], r"`commands\[0\]\.nu`: a stop command takes no"),
    ([GAIT, {"fish": 1, "type": "stop"}], r"`commands\[1\]\.fish`: fish 1 has a second command"),
    ([1], r"`commands\[0\]`: must be a command dict, got int"),
    (([GAIT], 1), r"`step\(\)\[1\]`: the done flag must be a bool, got int"),
]


@pytest.mark.parametrize("value,msg", BAD_RETURNS, ids=[str(i) for i in range(len(BAD_RETURNS))])
def test_bad_return_values_stop_the_run_with_a_parameter_error(value: Any, msg: Optional[str]) -> None:
    peers = Peers(robot=False)
    ctl = Failing(at=3, value=value)
    try:
        if msg is None:
            r = control.run(Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", duration=0.4)
            assert r["loop"]["end"] == "max_duration" and ctl.calls > 4
            return
        with pytest.raises(ParameterError, match=msg) as info:
            control.run(Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", duration=30.0)
    finally:
        peers.close()
    text = str(info.value)
    assert text.startswith("Python controller, step 3 (frame t_us "), text
    assert text.endswith("the run was stopped and every fish was sent STOP (acknowledged by [1], not by [])"), text
    assert ctl.calls == 4  # never called again


def test_a_bad_return_value_stops_a_real_fish() -> None:
    peers = Peers(robot=True)
    ctl = Failing(at=10, value=[{**GAIT, "nu": float("nan")}])
    try:
        with pytest.raises(ParameterError, match=r"step 10 .*`commands\[0\]\.nu`"):
            control.run(Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty)
    finally:
        peers.close()
    assert swam(peers, ctl.sent[-1][0]) and peers.seen[-1][0] == "idle"


class Plain:
    """A controller that does not subclass PyController (duck typing)."""

    def __init__(self, ev: Any = None, summary: Any = None, summary_raises: bool = False) -> None:
        self.calls = 0
        self.ev, self.sm, self.summary_raises = ev, summary, summary_raises

    def step(self, frame: Dict[str, Any], link: List[Dict[str, Any]]) -> Any:
        self.calls += 1
        return [{"fish": 1, "type": "stop"}]

    def events(self) -> Any:
        return self.ev if self.ev is not None else []

    def summary(self) -> Any:
        if self.summary_raises:
            raise Boom("summary failed")
        return self.sm


def test_events_and_summaries_are_checked() -> None:
    peers = Peers(robot=False)
    url = f"udp://127.0.0.1:{peers.port}"
    try:
        r = control.run(Setup([1]), controller=Plain([], {"ok": [1, 2.5]}), poses=url, duration=0.3)
        assert r["controller"] == {"ok": [1, 2.5]} and r["loop"]["controller_events"] == 0
        ev = [{"kind": "note", "fish": 1, "text": "t", "t_us": 5}, {"kind": "other", "fish": None}]
        ctl = Plain(ev)
        r = control.run(Setup([1]), controller=ctl, poses=url, duration=0.3)
        assert r["loop"]["controller_events"] == 2 * ctl.calls and r["controller"] is None
        for bad, msg in [
            ({"kind": "x"}, r"`events\(\)`: must return a list of event dicts, got dict"),
            ([{"text": "no kind"}], r"`events\(\)\[0\]\.kind`: is missing"),
            ([{"kind": ""}], r"`events\(\)\[0\]\.kind`: must be a non-empty str"),
            ([{"kind": "k", "fish": 7}], r"`events\(\)\[0\]\.fish`: fish 7 is not one of the setup's fish"),
            ([{"kind": "k", "t_us": -1}], r"`events\(\)\[0\]\.t_us`: must be an integer >= 0"),
            ([{"kind": "k", "level": 1}], r"`events\(\)\[0\]`: unknown key 'level'"),
        ]:
            with pytest.raises(ParameterError, match=msg):
                control.run(Setup([1]), controller=Plain(bad), poses=url, duration=5.0)
        with pytest.raises(ParameterError, match=r"`summary\(\)`: must return a JSON-serialisable object"):
            control.run(Setup([1]), controller=Plain(summary={"x": float("nan")}), poses=url, duration=0.2)
        with pytest.raises(ParameterError, match=r"`summary\(\)`"):
            control.run(Setup([1]), controller=Plain(summary=object()), poses=url, duration=0.2)
        with pytest.raises(Boom, match="summary failed"):
            control.run(Setup([1]), controller=Plain(summary_raises=True), poses=url, duration=0.2)
    finally:
        peers.close()


def test_ctrl_c_stops_a_python_controller_run_and_every_fish() -> None:
    peers = Peers(robot=True)
    ctl = GoToPy({1: LEFT})
    timer = threading.Timer(0.8, _thread.interrupt_main)
    timer.start()
    t = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            control.run(Setup([1]), controller=ctl, poses=f"udp://127.0.0.1:{peers.port}", radio=peers.tty)
        assert time.monotonic() - t < 3.0
    finally:
        timer.cancel()
        peers.close()
    assert ctl.calls >= 10
    assert swam(peers, ctl.sent[-1][0]) and peers.seen[-1][0] == "idle"


def test_setup_and_the_ways_run_cannot_be_misused() -> None:
    s = Setup([3, 1, 2], rate_hz=20.0, baud=57600, utilization=0.5)
    assert (s.addresses, s.rate_hz, s.baud, s.utilization) == ([3, 1, 2], 20.0, 57600, 0.5)
    assert repr(s) == "Setup(fish=[3, 1, 2], rate_hz=20, baud=57600, utilization=0.5)"
    assert Setup((1,)).rate_hz == 25.0 and Setup([1]).baud == 115200
    for kwargs, msg in [
        ({"fish": []}, r"invalid `fish`: needs 1..=254"),
        ({"fish": [0]}, r"invalid `fish\[0\]`: .* 1..=254, got 0"),
        ({"fish": [1, 255]}, r"invalid `fish\[1\]`"),
        ({"fish": [1, 2, 1]}, r"invalid `fish\[2\]`: fish 1 appears twice"),
        ({"fish": [1], "rate_hz": 0.0}, r"invalid `rate_hz`"),
        ({"fish": [1], "rate_hz": 0.05}, r"invalid `rate_hz`: must be in \[0.1, 1000\]"),
        ({"fish": [1], "rate_hz": float("nan")}, r"invalid `rate_hz`"),
        ({"fish": [1], "baud": 100}, r"invalid `baud`: must be in 1200..=10000000, got 100"),
        ({"fish": [1], "utilization": 1.5}, r"invalid `utilization`"),
        ({"fish": list(range(1, 15)), "baud": 1200}, r"invalid `baud`: .* commands per second per fish to 14 fish"),
    ]:
        with pytest.raises(ParameterError, match=msg):
            Setup(**kwargs)
    url = "udp://127.0.0.1:0"
    sc = Scenario.from_toml(ONE_FISH)
    assert sc.addresses == [1]  # a list of ints, not bytes
    with pytest.raises(ParameterError, match="a Setup has no controller"):
        control.run(Setup([1]), poses=url)
    with pytest.raises(ParameterError, match=r"\[controller\.goto\] table would go unused"):
        control.run(sc, controller=GoToPy({1: LEFT}), poses=url)
    with pytest.raises(ParameterError, match="controller table would go unused"):
        control.run(SCENARIOS / "goto.toml", controller=GoToPy({1: LEFT}), poses=url)
    with pytest.raises(ParameterError, match="takes a Python controller"):
        control.run(Setup([1]), controller=sc.controller(), poses=url)
    with pytest.raises(ParameterError, match=r"\(object\) has no step\(frame, link\) method"):
        control.run(Setup([1]), controller=object(), poses=url)
    bad = Plain()
    bad.events = 3  # type: ignore[assignment,method-assign]
    with pytest.raises(ParameterError, match="`events` must be a method"):
        control.run(Setup([1]), controller=bad, poses=url)
    with pytest.raises(TypeError):
        PyController()  # type: ignore[abstract]
    # Settings are checked as for a Rust controller, before anything moves.
    with pytest.raises(ParameterError, match="udp://HOST:PORT or mcap:FILE"):
        control.run(Setup([1]), controller=GoToPy({1: LEFT}), poses="tcp://x:1")
    with pytest.raises(ParameterError, match="duration"):
        control.run(Setup([1]), controller=GoToPy({1: LEFT}), poses=url, duration=0.0)


class Feed:
    """A 25 Hz UDP pose feed of `ids` standing in a row, from a thread."""

    def __init__(self, ids: List[int]) -> None:
        self.port = free_udp_port()
        self.ids = ids
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k = 0
        while not self.stop.is_set():
            fishes = [{"id": i, "x": 0.4, "y": 0.1 + 0.12 * n, "heading": 0.0} for n, i in enumerate(self.ids)]
            s.sendto(json.dumps({"t_us": k * FRAME_US, "fish": fishes}).encode(), ("127.0.0.1", self.port))
            k += 1
            time.sleep(FRAME_US * 1e-6)
        s.close()

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


def test_the_cost_of_a_python_controller_in_the_loop() -> None:
    ids = [1, 2, 3, 4, 5]
    feed = Feed(ids)
    ctl = GoToPy({i: LEFT for i in ids})
    try:
        r = control.run(Setup(ids), controller=ctl, poses=f"udp://127.0.0.1:{feed.port}", duration=1.0)
    finally:
        feed.close()
    cost = r["python_cost"]
    parts = ["gil_wait", "to_python", "python", "from_python"]
    assert all(cost[p]["count"] == ctl.calls == r["loop"]["frames"] for p in parts + ["total"])
    # The parts add up to the whole step (per step, hence in the mean).
    assert sum(cost[p]["mean_us"] for p in parts) == pytest.approx(cost["total"]["mean_us"], rel=1e-6)
    assert 0.0 < cost["total"]["p50_us"] <= cost["total"]["p99_us"] <= cost["total"]["max_us"]
    # The loop's own measurement of the same step (whole µs) agrees.
    assert r["loop"]["controller_cost"]["p50_us"] >= int(cost["total"]["p50_us"]) - 1
    print(
        "\nPython go-to, 5 fish, per step: "
        + ", ".join(f"{p} p50 {cost[p]['p50_us']:.1f} / p99 {cost[p]['p99_us']:.1f} us" for p in parts + ["total"])
    )


def load_example(name: str) -> Any:
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "python" / "examples" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_example_waypoint_controller(capsys: Any) -> None:
    ex = load_example("py_controller")
    feed = Feed([1, 2])  # fish 1 at (0.4, 0.1), fish 2 at (0.4, 0.22), facing +x
    url = f"udp://127.0.0.1:{feed.port}"
    try:
        # The command line, dry: it runs and prints its summary.
        assert ex.main(["--fish", "1,2", "--poses", url, "--duration", "0.5"]) == 0
        out = capsys.readouterr().out
        assert "ended: max_duration" in out and "fish 2: 0 of 4 waypoints" in out, out
        # A fish at (0.4, 1.0) facing +x, its first waypoint (0.4, 0.1) 0.9 m
        # away on its right (-y): cruise nu, X > 0 (turn right), clamped to 1.
        ctl = ex.Waypoints([1, 2], [(0.4, 0.1), (2.0, 1.5)])
        cmds, done = ctl.step(
            {"t_us": 0, "fish": [{"id": 1, "x": 0.4, "y": 1.0, "heading": 0.0, "speed": 0.0}], "obstacle": None}, []
        )
        assert cmds == [{"fish": 1, "type": "gait", "nu": 1.5, "x": 1.0}] and not done, cmds
        # One waypoint under both fish: both reach it at once, and the run ends.
        ctl = ex.Waypoints([1, 2], [(0.4, 0.16)], tolerance=0.1)
        r = control.run(Setup([1, 2]), controller=ctl, poses=url, duration=10.0)
    finally:
        feed.close()
    assert r["loop"]["end"] == "done" and r["loop"]["controller_events"] == 4
    assert r["controller"]["fish"] == [{"fish": 1, "reached": 1, "done": True}, {"fish": 2, "reached": 1, "done": True}]
    with pytest.raises(ValueError, match="slow_nu"):
        ex.Waypoints([1], nu=4.0)
