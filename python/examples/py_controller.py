#!/usr/bin/env python3
"""A host controller written in Python, run by shoal's real-time loop.

Every fish swims a tour of waypoints (by default a rectangle in the 3 m x
2 m tank), each fish starting at a different corner: it steers toward its
current waypoint with the bearing law of docs/control.md (X = clamp(-gain *
bearing error, +-max_offset), X > 0 turns right), slows down from ``--nu``
to ``--slow-nu`` over the last ``--slow-distance`` metres, and takes the
next waypoint within ``--tolerance``. A fish that has been through every
waypoint gets STOP; when all have, the run ends (every fish gets STOP). A
fish the camera has not seen for a second gets STOP until it is seen again.
Events (``waypoint``, ``finished``, ``link_down``, ``link_up``) go to the
log; the summary lists each fish's waypoints reached.

The loop (``shoal.control.run``) calls ``Waypoints.step`` every cycle with
a new camera frame, from its own thread and holding the GIL only for the
call, and checks the commands before the radio sends them.

    # a pose feed to try it with (fish circling the tank centre):
    python3 python/examples/pose_sender.py --demo --fish 1,2 --port 5005 &
    python3 python/examples/py_controller.py --fish 1,2 --poses udp://127.0.0.1:5005 --duration 20
    # in the pool: the camera's feed, the radio, a log
    python3 python/examples/py_controller.py --fish 1,2 --poses udp://0.0.0.0:5005 \\
        --radio /dev/ttyUSB0 -o run.mcap

Without ``--radio`` the radio is a dry one (nothing is sent). Ctrl-C stops
every fish and closes the log.
"""

import argparse
import json
import math
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

from shoal.control import PyController, Setup, run
from shoal.errors import ShoalError

#: The default tour: a rectangle 0.5 m inside the thesis's 3 m x 2 m tank.
RECTANGLE = [(0.5, 0.5), (2.5, 0.5), (2.5, 1.5), (0.5, 1.5)]


class _Fish:
    def __init__(self, start: int) -> None:
        self.next = start  # index into the tour, counting up
        self.reached = 0
        self.last_seen_us: Optional[int] = None
        self.link_up: Optional[bool] = None


class Waypoints(PyController):
    """Every fish of ``fish`` swims the tour ``waypoints`` (m) once, fish
    k starting at waypoint k (mod the tour's length)."""

    def __init__(
        self,
        fish: Sequence[int],
        waypoints: Sequence[Tuple[float, float]] = RECTANGLE,
        nu: float = 1.5,
        slow_nu: float = 0.8,
        slow_distance: float = 0.4,
        tolerance: float = 0.15,
        gain: float = 1.5,
        max_offset: float = 1.0,
        lost_after_s: float = 1.0,
    ) -> None:
        if not waypoints or not all(math.isfinite(v) for p in waypoints for v in p):
            raise ValueError("waypoints: at least one, finite (x, y) in m")
        if not (0.5 <= slow_nu <= nu <= 3.0):
            raise ValueError(f"need 0.5 <= slow_nu ({slow_nu}) <= nu ({nu}) <= 3 Hz")
        if not (0.0 < max_offset <= 1.0):
            raise ValueError(f"max_offset {max_offset}: must be in (0, 1] rad")
        for name, v in [("slow_distance", slow_distance), ("tolerance", tolerance), ("gain", gain)]:
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} {v}: must be finite and > 0")
        self.tour = [(float(x), float(y)) for x, y in waypoints]
        self.nu, self.slow_nu, self.slow_distance = nu, slow_nu, slow_distance
        self.tolerance, self.gain, self.max_offset = tolerance, gain, max_offset
        self.lost_after_us = int(lost_after_s * 1e6)
        self.fish = {a: _Fish(k % len(self.tour)) for k, a in enumerate(fish)}
        self.order = list(fish)
        self._events: List[Dict[str, Any]] = []

    def _done(self, f: _Fish) -> bool:
        return f.reached >= len(self.tour)

    def step(self, frame: Dict[str, Any], link: List[Dict[str, Any]]) -> Any:
        t = frame["t_us"]
        for ln in link:
            f = self.fish.get(ln["fish"])
            if f is not None and f.link_up is not None and ln["link_up"] != f.link_up:
                kind = "link_up" if ln["link_up"] else "link_down"
                self._events.append({"kind": kind, "fish": ln["fish"], "text": f"radio link {kind[5:]}"})
            if f is not None:
                f.link_up = ln["link_up"]
        seen = {o["id"]: o for o in frame["fish"]}
        commands = []
        for a in self.order:
            f = self.fish[a]
            o = seen.get(a)
            if o is None:
                # Unseen for longer than lost_after: stop it until it is back.
                if f.last_seen_us is not None and t - f.last_seen_us > self.lost_after_us:
                    commands.append({"fish": a, "type": "stop"})
                continue
            f.last_seen_us = t
            if not self._done(f):
                tx, ty = self.tour[f.next % len(self.tour)]
                d = math.hypot(tx - o["x"], ty - o["y"])
                if d <= self.tolerance:
                    f.reached += 1
                    f.next += 1
                    self._events.append({"kind": "waypoint", "fish": a, "text": f"reached ({tx}, {ty})"})
                    if self._done(f):
                        self._events.append({"kind": "finished", "fish": a, "text": "tour done"})
            if self._done(f):
                commands.append({"fish": a, "type": "stop"})
                continue
            tx, ty = self.tour[f.next % len(self.tour)]
            d = math.hypot(tx - o["x"], ty - o["y"])
            err = math.atan2(ty - o["y"], tx - o["x"]) - o["heading"]
            err = (err + math.pi) % (2.0 * math.pi) - math.pi
            x = max(-self.max_offset, min(self.max_offset, -self.gain * err))
            nu = self.slow_nu + (self.nu - self.slow_nu) * min(1.0, d / self.slow_distance)
            commands.append({"fish": a, "type": "gait", "nu": nu, "x": x})
        return commands, all(self._done(f) for f in self.fish.values())

    def events(self) -> List[Dict[str, Any]]:
        out, self._events = self._events, []
        return out

    def summary(self) -> Any:
        return {
            "controller": "waypoints",
            "tour": [list(p) for p in self.tour],
            "fish": [{"fish": a, "reached": self.fish[a].reached, "done": self._done(self.fish[a])} for a in self.order],
        }


def _points(text: str) -> List[Tuple[float, float]]:
    out = []
    for item in text.split(";"):
        x, y = (float(v) for v in item.split(","))
        out.append((x, y))
    return out


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fish", default="1", help="link addresses, comma separated (default 1)")
    p.add_argument("--poses", default="udp://0.0.0.0:5005", help="udp://HOST:PORT or mcap:FILE (default udp://0.0.0.0:5005)")
    p.add_argument("--radio", default=None, help="serial device shared by every fish, or ADDR=DEVICE,... (default: dry)")
    p.add_argument("-o", "--log", default=None, help="write the MCAP log here")
    p.add_argument("--duration", type=float, default=None, help="end after this many seconds")
    p.add_argument("--rate", type=float, default=25.0, help="loop rate, Hz (default 25)")
    p.add_argument("--baud", type=int, default=115200, help="radio baud rate (default 115200)")
    p.add_argument("--waypoints", default=None, help='the tour, "x,y;x,y;..." in m (default a rectangle in the 3 m x 2 m tank)')
    p.add_argument("--nu", type=float, default=1.5, help="cruise frequency, Hz (default 1.5)")
    p.add_argument("--slow-nu", type=float, default=0.8, help="frequency at a waypoint, Hz (default 0.8)")
    p.add_argument("--tolerance", type=float, default=0.15, help="waypoint radius, m (default 0.15)")
    p.add_argument("--json", action="store_true", help="print the whole report as JSON")
    args = p.parse_args(argv)
    try:
        fish = [int(v) for v in args.fish.split(",") if v.strip()]
        tour = RECTANGLE if args.waypoints is None else _points(args.waypoints)
        ctl = Waypoints(fish, tour, nu=args.nu, slow_nu=args.slow_nu, tolerance=args.tolerance)
    except ValueError as e:
        p.error(str(e))
    try:
        setup = Setup(fish, rate_hz=args.rate, baud=args.baud)
        report = run(setup, controller=ctl, poses=args.poses, radio=args.radio, log=args.log, duration=args.duration)
    except KeyboardInterrupt:
        print("stopped (every fish was sent STOP)", file=sys.stderr)
        return 130
    except ShoalError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        lp, cost = report["loop"], report["python_cost"]["total"]
        print(f"ended: {lp['end']} after {lp['duration_s']:.1f} s, {lp['frames']} frames, {lp['commands']} commands")
        print(f"step cost: p50 {cost['p50_us']:.0f} us, p99 {cost['p99_us']:.0f} us (GIL and conversions included)")
        for f in report["controller"]["fish"]:
            print(f"fish {f['fish']}: {f['reached']} of {len(tour)} waypoints")
        stop = lp["stop"]
        if stop is not None:
            print(f"STOP acknowledged by {stop['acknowledged']}, not by {stop['unacknowledged']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
