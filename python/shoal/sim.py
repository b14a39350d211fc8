"""The simulated tank (crate ``shoal-sim2d``; thesis ch. 2, 3 and 6).

Build a scenario (TOML text, or one of the helpers below), run it, and get
trajectories, camera observations, obstacle tasks and events as numpy arrays.

>>> from shoal import sim
>>> r = sim.run(sim.swim(freq=2.5, duration=10.0))
>>> r.summary["speed_cm_s"]  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, List, Optional, Sequence, Tuple, TypedDict

import numpy as np

from . import _shoal
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import JsonObject, TunedRow

__all__ = [
    "batch",
    "tune",
    "Measurement",
    "SimResult",
    "default_scenario",
    "formation",
    "formation_scenario",
    "load",
    "measure",
    "normalize",
    "obstacle",
    "run",
    "swim",
    "turn",
]


@dataclass
class SimResult:
    """Everything a run produced.

    ``pose`` is (frames, fish, 3) = head x, y (m), heading (rad); ``com``
    (frames, fish, 2); ``joints`` (measured), ``targets`` (the servo targets
    the fish's controller, shoal-fish, output) and ``phases`` (its CPG
    phases) (frames, fish, 3); ``command`` (frames, fish, 2) = the (nu, X)
    in force on the fish, (0, 0) when it is stopped (the host's commands
    reach it as radio frames); ``obstacle`` (n, 4) = t, x, y,
    heading; ``camera`` (n, 6) = t, fish, x, y, heading, speed; ``tasks``
    (n, 6) = index, initiator (-1: none), n_C, n_B, success, time;
    ``events`` a list of (t, kind, fish, text). ``summary["link"]`` counts
    the radio traffic (commands sent, accepted, retried, air time).

    Formation scenario (section 4.3): ``pairs`` (E, 2) the neighbour pairs
    (i < j); ``antiphase_error`` (frames,) the max over pairs of
    ``|(phi_i1 - phi_j1) mod 2 pi - pi|``; ``phase_differences`` (frames, E)
    ``(phi_i1 - phi_j1) mod 2 pi``; the first-joint phases are
    ``phases[:, :, 0]``. Empty for the other kinds.
    """

    summary: "JsonObject"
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
    pairs: np.ndarray
    antiphase_error: np.ndarray
    phase_differences: np.ndarray


def swim(freq: Optional[float] = None, offset: Optional[float] = None,
         duration: Optional[float] = None, seed: Optional[int] = None,
         dt: Optional[float] = None) -> str:
    """A one-fish swimming scenario in open water (Fig. 3.2b), as TOML.

    Built by the simulator (``Scenario::single``); every setting left at
    None keeps the native default: 2.5 Hz, offset 0, 20 s (as ``shoal sim
    swim``), seed 1, dt 1 ms."""
    return _shoal.sim_single_scenario(
        "swim", freq=freq, offset=offset, duration=duration, seed=seed, dt=dt
    )


def turn(freq: Optional[float] = None, offset: Optional[float] = None,
         duration: Optional[float] = None, seed: Optional[int] = None,
         dt: Optional[float] = None) -> str:
    """A one-fish turning scenario in open water (Fig. 3.7), as TOML (see
    :func:`swim`); defaults 1 Hz, offset 1 rad, 30 s, seed 1, dt 1 ms."""
    return _shoal.sim_single_scenario(
        "turn", freq=freq, offset=offset, duration=duration, seed=seed, dt=dt
    )


def obstacle(fish: Optional[int] = None, number: Optional[int] = None,
             tasks: Optional[int] = None, seed: Optional[int] = None,
             fixed_pushers: Optional[int] = None, dt: Optional[float] = None) -> str:
    """The obstacle experiment of section 6.3 (Table 6.3), as TOML.

    Built by the simulator (``Scenario::obstacle``: the 3 m x 2 m tank, 5
    fish, obstacle 1, 100 tasks, seed 1 unless given); ``dt`` defaults to
    2 ms (``shoal_sim2d::scenario::OBSTACLE_DT``), as ``shoal sim obstacle``."""
    return _shoal.sim_obstacle_scenario(
        fish=fish, number=number, tasks=tasks, seed=seed, fixed_pushers=fixed_pushers, dt=dt
    )


def formation(diamond: Optional[Sequence[int]] = None, gamma: Optional[float] = None,
              duration: Optional[float] = None, freq: Optional[float] = None,
              bits: Optional[int] = None, delay: Optional[float] = None,
              rate: Optional[float] = None, coupling: Optional[bool] = None,
              coupling_start: Optional[float] = None, loss: Optional[float] = None,
              estimator: Optional[str] = None,
              initial_phases: Optional[Sequence[float]] = None,
              tank_length: Optional[float] = None, seed: Optional[int] = None,
              dt: Optional[float] = None, log_period: Optional[float] = None) -> str:
    """A diamond formation swimming forward with CPGs coupled by the
    antiphase law through the simulated radio (section 4.3), as TOML. The
    radio (115200 baud) carries the host's commands and the PHASE frames.

    Built by the simulator (``Scenario::formation``); every setting not
    given keeps its default there: diamond 2-3-2, gamma 1.5, 20 s, 1 Hz,
    16-bit phases, 20 ms delay, 5 Hz, coupling from 2 s, no loss, the
    ``"sample"`` estimator, a 10 m x 2 m flume (``tank_length`` 3.0 is the
    thesis tank, where the run ends at the far wall after ~5 s), seed 1,
    dt 1 ms, log period 40 ms.
    """
    return _shoal.sim_formation_scenario_toml(
        diamond=None if diamond is None else [int(c) for c in diamond],
        gamma=gamma, duration=duration, freq=freq, bits=bits, delay=delay, rate=rate,
        coupling=coupling, coupling_start=coupling_start, loss=loss, estimator=estimator,
        initial_phases=None if initial_phases is None else [float(p) for p in initial_phases],
        tank_length=tank_length, seed=seed, dt=dt, log_period=log_period,
    )


def normalize(scenario: str) -> str:
    """Parses and validates scenario TOML and writes it back with every
    default spelled out (equal texts <=> equal scenarios)."""
    return _shoal.sim_normalize_scenario(scenario)


def formation_scenario() -> str:
    """The shipped formation scenario (scenarios/formation.toml)."""
    return _shoal.sim_formation_scenario()


def default_scenario() -> str:
    """The scenario `cargo run --release` runs (scenarios/default.toml)."""
    return _shoal.sim_default_scenario()


def load(path: str) -> str:
    """Reads a scenario file (validated when run)."""
    with open(path, encoding="utf-8") as f:
        return f.read()


def _scenario_text(scenario: str) -> Tuple[str, str]:
    """(TOML text, file name for messages) of TOML text or a ``.toml`` path."""
    if scenario.endswith(".toml") and os.path.exists(scenario):
        return load(scenario), scenario
    return scenario, "<string>"


def run(
    scenario: str, mcap: Optional[str] = None, png: Optional[str] = None, seed: Optional[int] = None
) -> SimResult:
    """Runs a scenario: TOML text, or the path of a ``.toml`` file.

    Unknown keys and bad values raise :class:`shoal.errors.ParseError` naming
    the line. ``mcap``/``png`` write the log and the render; ``seed``
    replaces the scenario's ``seed``.
    """
    scenario, file = _scenario_text(scenario)
    d = _shoal.sim_run(scenario, file, mcap, png, seed)
    return SimResult(
        summary=d["summary"],
        t=d["t"], pose=d["pose"], com=d["com"], joints=d["joints"],
        targets=d["targets"], phases=d["phases"], command=d["command"],
        obstacle=d["obstacle"], camera=d["camera"], tasks=d["tasks"],
        events=list(d["events"]),
        pairs=d["pairs"], antiphase_error=d["antiphase_error"],
        phase_differences=d["phase_differences"],
    )


def batch(
    scenarios: Sequence[str],
    seeds: Sequence[int],
    *,
    client: Optional[Any] = None,
    store: Optional[str] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> List[List["JsonObject"]]:
    """Summaries of every scenario run with every seed: ``out[i][j]`` is
    ``run(scenarios[i], seed=seeds[j]).summary`` (e.g. the simulated Table
    6.3 over many seeds). Runs on a Dask ``client``'s workers, or on
    ``threads`` threads here; with ``store``, stored per run and resumable
    (:func:`shoal.distributed.sim_batch`)."""
    from .distributed import sim_batch

    return sim_batch(scenarios, seeds, client=client, store=store, threads=threads, progress=progress)


def tune(
    freqs: Optional[Sequence[float]] = None,
    particles: Optional[int] = None,
    iterations: Optional[int] = None,
    duration: Optional[float] = None,
    seed: Optional[int] = None,
    servo_tracking: Optional[float] = None,
    servo_limit_freq: Optional[float] = None,
    *,
    client: Optional[Any] = None,
    store: Optional[str] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> List["TunedRow"]:
    """APSO gait tuning on the simulator (section 3.2), as ``shoal tune``:
    one row per frequency (``freq``, ``amplitudes`` R1-R3, ``biases``
    phi12, phi13, the best ``speed`` m/s and its ``history`` per
    iteration). Settings left at None keep ``shoal tune``'s: 0.5 to 3.0 Hz
    in 0.25 steps, 10 particles, 12 iterations, 8 s per evaluation (half
    settling), seed 1, servo limit 0.85 at 2.5 Hz.

    With ``client`` (a ``dask.distributed.Client``) or ``store``, every
    particle evaluation is a unit run on the cluster (or on ``threads``
    threads here), stored and resumable (:func:`shoal.distributed.tune`,
    same bits). Without either, one native call (parallel over the
    frequencies)."""
    freq_list = None if freqs is None else [float(f) for f in freqs]
    if client is not None or store is not None:
        from .distributed import tune as distributed_tune

        return distributed_tune(freq_list, particles, iterations, duration, seed, servo_tracking,
                                servo_limit_freq, client=client, store=store, threads=threads, progress=progress)
    if threads is not None:
        raise ParameterError("threads needs a client or a store (it sizes the pool of a distributed tune)")
    return _shoal.sim_tune(freqs=freq_list, particles=particles, iterations=iterations, duration=duration,
                           seed=seed, servo_tracking=servo_tracking, servo_limit_freq=servo_limit_freq)


class Measurement(TypedDict):
    """What :func:`measure` returns."""

    speed_cm_s: float
    #: None when the path has no finite turning radius (a fish swimming
    #: straight, or one that does not move): the circle fit has none.
    radius_cm: Optional[float]
    yaw_rate_rad_s: float
    joint_amplitudes: np.ndarray


def measure(freq: float, offset: Optional[float] = None, duration: Optional[float] = None,
            settle: Optional[float] = None, dt: Optional[float] = None) -> Measurement:
    """Speed (cm/s), turning radius (cm), yaw rate and joint amplitudes of
    one fish under a constant command (section 3.3.3). The fish's controller
    (shoal-fish) is commanded on board, without the radio. Settings left at
    None keep the native defaults: offset 0, 12 s, settle 6 s, dt 1 ms.
    ``radius_cm`` is None where the path has no finite radius (straight)."""
    speed, radius, yaw, amps = _shoal.sim_measure(
        freq, offset, duration=duration, settle=settle, dt=dt
    )
    radius_cm = radius * 100.0 if math.isfinite(radius) else None
    return {"speed_cm_s": speed * 100.0, "radius_cm": radius_cm,
            "yaw_rate_rad_s": yaw, "joint_amplitudes": np.asarray(amps)}
