#!/usr/bin/env python3
"""The per-step cost of a controller written in Python in shoal's real-time
loop, against the Rust goto controller in the same session.

For each fish count (default 5 and 14) and each round, three runs of the
25 Hz loop on the same UDP pose feed (``pose_sender.py --demo`` in a child
process: fish circling the tank, every fish in every frame), with the dry
radio:

- ``rust goto``: the Rust goto controller of a scenario (``run(scenario)``);
- ``python null``: a Python controller whose ``step`` returns a list of N
  gait commands built once, i.e. the overhead alone: the GIL, the frame and
  link dicts, the call, and checking and converting the commands;
- ``python waypoints``: the example controller of ``py_controller.py``
  (a bearing law per fish, written as a lab would).

The loop measures every step (``loop.controller_cost``, whole µs); the
Python runs also report ``python_cost`` at ns resolution, split into
``gil_wait``, ``to_python``, ``python`` (the call) and ``from_python``.
Prints one row per run, median and p99 in µs, and the load average.

    python3 python/examples/py_controller_cost.py                 # 5 and 14 fish, 2 rounds of 30 s
    python3 python/examples/py_controller_cost.py --fish 5 --seconds 10 --rounds 1 --json
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List

from shoal import control
from shoal.control import PyController, Scenario, Setup

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from py_controller import Waypoints  # noqa: E402


class Null(PyController):
    """Returns the same N gait commands every step: only the overhead."""

    def __init__(self, fish: List[int]) -> None:
        self.commands = [{"fish": a, "type": "gait", "nu": 1.5, "x": 0.1} for a in fish]

    def step(self, frame: Dict[str, Any], link: List[Dict[str, Any]]) -> Any:
        return self.commands


def goto_scenario(fish: List[int]) -> Scenario:
    """The Rust goto controller, one target per fish across the far end."""
    n = len(fish)
    parts = [f"[[fish]]\naddress = {a}\n" for a in fish]
    parts.append("[arena]\nlength = 3.0\nwidth = 2.0\n[controller.goto]\ntimeout = 3600.0\n")
    for k, a in enumerate(fish):
        parts.append(f"[[controller.goto.target]]\nfish = {a}\nx = 2.5\ny = {0.1 + 1.8 * (k + 0.5) / n:.4f}\n")
    return Scenario.from_toml("".join(parts), "goto_cost.toml")


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port: int = s.getsockname()[1]
    s.close()
    return port


def one_run(name: str, fish: List[int], seconds: float) -> Dict[str, Any]:
    port = free_port()
    sender = subprocess.Popen(
        [sys.executable, str(HERE / "pose_sender.py"), "--demo", "--port", str(port),
         "--fish", ",".join(map(str, fish)), "--radius", "0.6"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    poses = f"udp://127.0.0.1:{port}"
    load0 = os.getloadavg()[0]
    try:
        if name == "rust goto":
            r = control.run(goto_scenario(fish), poses=poses, duration=seconds)
        elif name == "python null":
            r = control.run(Setup(fish), controller=Null(fish), poses=poses, duration=seconds)
        else:
            ctl = Waypoints(fish)
            r = control.run(Setup(fish), controller=ctl, poses=poses, duration=seconds)
    finally:
        sender.terminate()
        sender.wait()
    lp = r["loop"]
    row: Dict[str, Any] = {
        "fish": len(fish), "controller": name, "frames": lp["frames"],
        "overruns": lp["overruns"], "load": [round(load0, 2), round(os.getloadavg()[0], 2)],
        "loop_cost_us": {k: lp["controller_cost"][k] for k in ("p50_us", "p99_us", "max_us")},
    }
    if "python_cost" in r:
        row["python_cost_us"] = {
            part: {k: round(v[k], 2) for k in ("p50_us", "p99_us", "max_us")}
            for part, v in r["python_cost"].items()
        }
    return row


def main(argv: Any = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fish", default="5,14", help="fish counts, comma separated (default 5,14)")
    p.add_argument("--seconds", type=float, default=30.0, help="length of each run, s (default 30)")
    p.add_argument("--rounds", type=int, default=2, help="rounds of the three runs (default 2)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = p.parse_args(argv)
    rows = []
    for n in (int(v) for v in args.fish.split(",")):
        fish = list(range(1, n + 1))
        for rnd in range(args.rounds):
            for name in ("rust goto", "python null", "python waypoints"):
                row = one_run(name, fish, args.seconds)
                row["round"] = rnd
                rows.append(row)
                if not args.json:
                    lc = row["loop_cost_us"]
                    line = (f"{n:>3} fish  {name:<17} round {rnd}  frames {row['frames']:>5}  "
                            f"loop cost p50 {lc['p50_us']:>4} p99 {lc['p99_us']:>5} max {lc['max_us']:>6} us")
                    if "python_cost_us" in row:
                        pc = row["python_cost_us"]
                        line += "  | " + "  ".join(
                            f"{k} {pc[k]['p50_us']:.1f}/{pc[k]['p99_us']:.1f}"
                            for k in ("total", "gil_wait", "to_python", "python", "from_python")
                        )
                    line += f"  load {row['load'][0]}-{row['load'][1]}"
                    print(line, flush=True)
                time.sleep(0.5)
    if args.json:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
