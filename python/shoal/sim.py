"""The simulated tank (crate ``shoal-sim2d``; thesis ch. 2, 3 and 6).

Build a scenario (TOML text, or one of the helpers below), run it, and get
trajectories, camera observations, obstacle tasks and events as numpy arrays.

>>> from shoal import sim
>>> r = sim.run(sim.swim(freq=2.5, duration=10.0))
>>> r.summary["speed_cm_s"]  # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _shoal

__all__ = [
    "SimResult",
    "default_scenario",
    "load",
    "measure",
    "obstacle",
    "run",
    "swim",
    "turn",
]


@dataclass
class SimResult:
    """Everything a run produced.

    ``pose`` is (frames, fish, 3) = head x, y (m), heading (rad); ``com``
    (frames, fish, 2); ``joints``/``targets``/``phases`` (frames, fish, 3);
    ``command`` (frames, fish, 2) = (nu, X); ``obstacle`` (n, 4) = t, x, y,
    heading; ``camera`` (n, 6) = t, fish, x, y, heading, speed; ``tasks``
    (n, 6) = index, initiator (-1: none), n_C, n_B, success, time;
    ``events`` a list of (t, kind, fish, text).
    """

    summary: Dict[str, Any]
    t: np.ndarray
    pose: np.ndarray
    com: np.ndarray
    joints: np.ndarray
    targets: np.ndarray
    phases: np.ndarray
    command: np.ndarray
    obstacle: np.ndarray
    camera: np.ndarray
    tasks: np.ndarray
    events: List[Tuple[float, str, int, str]]


def _commands(cmds: List[Tuple[float, float, float]]) -> str:
    return "".join(
        f"\n[[command]]\nt = {float(t)!r}\nfreq = {float(f)!r}\noffset = {float(x)!r}\n"
        for t, f, x in cmds
    )


def swim(freq: float = 2.5, offset: float = 0.0, duration: float = 20.0,
         seed: int = 1, dt: float = 0.001) -> str:
    """A one-fish swimming scenario in open water (Fig. 3.2b), as TOML."""
    return (f'kind = "swim"\nseed = {int(seed)}\ndt = {float(dt)!r}\n'
            f"duration = {float(duration)!r}\n" + _commands([(0.0, freq, offset)]))


def turn(freq: float = 1.0, offset: float = 1.0, duration: float = 30.0,
         seed: int = 1, dt: float = 0.001) -> str:
    """A one-fish turning scenario in open water (Fig. 3.7), as TOML."""
    return (f'kind = "turn"\nseed = {int(seed)}\ndt = {float(dt)!r}\n'
            f"duration = {float(duration)!r}\n" + _commands([(0.0, freq, offset)]))


def obstacle(fish: int = 5, number: int = 1, tasks: int = 100, seed: int = 1,
             fixed_pushers: Optional[int] = None, dt: float = 0.002) -> str:
    """The obstacle experiment of section 6.3 (Table 6.3), as TOML."""
    extra = f"fixed_pushers = {int(fixed_pushers)}\n" if fixed_pushers is not None else ""
    return (f'kind = "obstacle"\nseed = {int(seed)}\ndt = {float(dt)!r}\nlog_period = 0.2\n'
            "[tank]\nlength = 3.0\nwidth = 2.0\n"
            f"[obstacle]\nnumber = {int(number)}\nfish = {int(fish)}\ntasks = {int(tasks)}\n"
            + extra)


def default_scenario() -> str:
    """The scenario `cargo run --release` runs (scenarios/default.toml)."""
    return _shoal.sim_default_scenario()


def load(path: str) -> str:
    """Reads a scenario file (validated when run)."""
    with open(path, encoding="utf-8") as f:
        return f.read()


def run(scenario: str, mcap: Optional[str] = None, png: Optional[str] = None) -> SimResult:
    """Runs a scenario: TOML text, or the path of a ``.toml`` file.

    Unknown keys and bad values raise :class:`shoal.errors.ParseError` naming
    the line. ``mcap``/``png`` write the log and the render.
    """
    file = "<string>"
    if scenario.endswith(".toml") and os.path.exists(scenario):
        file = scenario
        scenario = load(scenario)
    d = _shoal.sim_run(scenario, file, mcap, png)
    return SimResult(
        summary=json.loads(d["summary_json"]),
        t=d["t"], pose=d["pose"], com=d["com"], joints=d["joints"],
        targets=d["targets"], phases=d["phases"], command=d["command"],
        obstacle=d["obstacle"], camera=d["camera"], tasks=d["tasks"],
        events=list(d["events"]),
    )


def measure(freq: float, offset: float = 0.0, duration: float = 12.0,
            settle: float = 6.0, dt: float = 0.001) -> Dict[str, Any]:
    """Speed (cm/s), turning radius (cm), yaw rate and joint amplitudes of
    one fish under a constant command (section 3.3.3)."""
    speed, radius, yaw, amps = _shoal.sim_measure(freq, offset, duration, settle, dt)
    return {"speed_cm_s": speed * 100.0, "radius_cm": radius * 100.0,
            "yaw_rate_rad_s": yaw, "joint_amplitudes": np.asarray(amps)}
